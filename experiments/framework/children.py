"""A run's forked child processes: what each does first (leave Ctrl-C to its parent and die
with it), pools of them (:func:`fork_pool`, :func:`stop_pool`) and work beside the run in one
(:func:`beside`).

The sweep's workers (:mod:`experiments.framework.sweep`), the early work and the checks beside
the onset's run (:func:`beside`) and the writers run beside the recording
(:mod:`experiments.framework.outputs`) are forked from the run's process. A Ctrl-C
reaches the whole process group; the children ignore it, and the parent, which catches it,
ends them. On Linux a child also asks the kernel to kill it when its parent dies
(``prctl(PR_SET_PDEATHSIG, SIGKILL)``), so a ``kill -9`` of a run leaves no orphan computing.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
from collections.abc import Callable, Iterator

__all__ = ["Beside", "become_child", "beside", "can_fork", "fork_pool", "stop_pool"]


def can_fork() -> bool:
    """Whether child processes can be forked here: ``fork`` exists, and this is not a
    daemonic process (a :class:`multiprocessing.Pool`'s worker), which may have none."""
    return ("fork" in multiprocessing.get_all_start_methods()
            and not multiprocessing.current_process().daemon)


def become_child(parent_pid: int) -> None:
    """In a child forked from ``parent_pid``: ignore SIGINT and die with the parent; exit at
    once if the parent died before the request took effect."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:  # prctl(PR_SET_PDEATHSIG, SIGKILL)
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))
        except (OSError, AttributeError):
            pass
        if os.getppid() != parent_pid:
            os._exit(1)


def fork_pool(workers: int, initializer=None, initargs: tuple = ()) -> cf.ProcessPoolExecutor:
    """A pool of ``workers`` processes forked from this one, each :func:`become_child` and then
    ``initializer(*initargs)``."""
    return cf.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"),
                                  initializer=_init_worker,
                                  initargs=(os.getpid(), initializer, initargs))


class Beside:
    """What :func:`beside` yields: calling it waits for ``fn(*args)`` and returns it (or raises
    what ``fn`` raised); :meth:`submit` sends later work to the same worker. Without a
    ``pool``, ``fn(*args)`` is computed here, once, at the first call."""

    def __init__(self, pool: cf.ProcessPoolExecutor | None, fn: Callable, args: tuple):
        self._pool = pool
        self._futures: list[cf.Future] = []
        self._fn, self._args, self._done = fn, args, []
        if pool is not None:
            self.submit(fn, *args)

    def __call__(self):
        if self._pool is not None:
            return self._futures[0].result()
        if not self._done:
            self._done.append(self._fn(*self._args))
        return self._done[0]

    @property
    def parallel(self) -> bool:
        """Whether ``fn`` runs in a worker process (else it is computed here)."""
        return self._pool is not None

    def submit(self, fn: Callable, *args, **kwargs) -> cf.Future:
        """``fn(*args, **kwargs)`` in the worker, after ``fn``: a process that keeps what the
        first job imported and loaded (the onset's figures start there after python-control's
        import for its predictions); pickled as the first job is. Only when :attr:`parallel`."""
        if self._pool is None:
            raise RuntimeError("beside(..., parallel=False) has no worker to submit to")
        future = self._pool.submit(fn, *args, **kwargs)
        self._futures.append(future)
        return future

    def _all_done(self) -> bool:
        return all(f.done() for f in self._futures)


@contextlib.contextmanager
def beside(fn: Callable, *args, parallel: bool = True) -> Iterator[Beside]:
    """``with beside(fn, *args) as result:`` ``fn(*args)`` is computed in a forked worker
    process while the block runs, and ``result()`` waits for it and returns it (or raises what
    it raised there).

    For work that does not need what the block computes (the onset's predictions during its
    sweep, its theory bisection and checks during the simulation's): the block and ``fn`` use
    two cores. ``fn`` is a module-level function and its arguments and result are pickled
    (a MuJoCo model is, by value); the worker starts as a forked copy of this
    process (what is cached here is cached there) and ignores Ctrl-C like the sweep's. Later
    jobs may be sent to the same worker (``result.submit``, :class:`Beside`). With
    ``parallel=False``, or where no process can be forked, ``result()`` computes ``fn(*args)``
    here at its first call: the same result, one core (and ``result.parallel`` is false).
    Leaving the block before ``result()`` and every later job have returned, or by an
    exception, ends the worker at once.

    Examples
    --------
    >>> with beside(sum, [1, 2, 3], parallel=False) as result:
    ...     result(), result.parallel
    (6, False)
    """
    if not parallel or not can_fork():
        yield Beside(None, fn, args)
        return
    pool = fork_pool(1)
    result = Beside(pool, fn, args)
    try:
        yield result
    except BaseException:
        stop_pool(pool)
        raise
    if result._all_done():
        pool.shutdown()
    else:
        stop_pool(pool)


def stop_pool(pool: cf.ProcessPoolExecutor) -> None:
    """Drop the pending jobs and end the workers now, not after their current job."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        p.terminate()
    for p in processes:
        p.join(timeout=5.0)


def _init_worker(parent_pid: int, initializer, initargs) -> None:
    become_child(parent_pid)
    if initializer is not None:
        initializer(*initargs)
