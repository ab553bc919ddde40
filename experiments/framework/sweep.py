"""Sweeps: many independent runs, serially or in a process pool, resumable after interruption.

A sweep is a list of jobs, each with a key (a short file-name-safe string such as
``linear_rk4_h0.001``). :func:`run_jobs` computes ``fn(job)`` for each, serially
(``workers=1``), in a fork-context :class:`~concurrent.futures.ProcessPoolExecutor`, or on a
Dask distributed cluster (:mod:`experiments.framework.executors`), and
returns the results in the order of the jobs whatever order they complete in. With a
:class:`Checkpoints` store, every result is saved as soon as it arrives and jobs already in the
store are loaded instead of run, so an interrupted sweep picks up where it stopped. A job's
result is a ``(record, trace)`` pair: a JSON-able dict and a
:class:`~experiments.framework.trace.Trace` (or ``None``).

Store layout, beside the run folder ``runs/study`` (see :func:`checkpoint_folder`)::

    runs/.study.partial/
        .testbed-partial     the testbed's mark: a folder without it is never used or removed
        <config_key>/        one configuration (a hash of everything that changes the results);
                             sub-folders of any other configuration are removed on opening
            <key>.npz        the point's trace, written first
            <key>.json       the point's record, written last: it marks the point done

Each file is written to a temporary name in the same folder, flushed to disk and moved into
place with :func:`os.replace`, so a point is either absent or whole whatever stops the process
(SIGINT, SIGKILL, a full disk); a stray temporary file is ignored and goes with the store.
Only the main process writes to the store: workers return their results to it.

Workers ignore SIGINT (Ctrl-C reaches the main process, which stops them) and, on Linux, are
killed when the main process dies, so a ``kill -9`` of a sweep leaves no orphans computing.

A run of several sweeps (the stability map's operating points, then its grid; a population's
persons) keeps one set of workers for all of them inside ``with worker_pool(n):``
(:func:`worker_pool`): each ``run_jobs`` there with ``workers=n`` on the local executor uses
that pool, started at its first job, instead of forking and starting workers of its own, and
the results are the same (a job's result depends on its arguments only).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import hashlib
import json
import os
import re
import shutil
import sys
import tempfile
import zipfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from experiments.framework import executors
from experiments.framework.children import fork_pool, stop_pool
from experiments.framework.config import config_to_dict
from experiments.framework.outpath import STORE_MARKER, check_store, is_store
from experiments.framework.progress import progress as _progress
from experiments.framework.trace import Trace

__all__ = ["RUN_ONLY_FIELDS", "Checkpoints", "CorruptCheckpoint", "checkpoint_folder",
           "checkpoint_key", "config_key", "run_jobs", "worker_pool"]

RUN_ONLY_FIELDS = ("workers", "scene_rate_hz")
"""Config fields that change how a run is carried out but not its results, so not its key."""

_KEY = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+-]*")
_STORE_NAME = _KEY  # a configuration's sub-folder; nothing else in the store is touched


class CorruptCheckpoint(ValueError):
    """A stored point that cannot be read back (truncated, foreign or of another format)."""


def checkpoint_folder(out: str | Path) -> Path:
    """The checkpoint store of the run folder ``out``: ``.<name>.partial`` beside it."""
    out = Path(os.path.abspath(out))  # links not followed, as in experiments.framework.outpath
    return out.with_name(f".{out.name}.partial")


def config_key(data: dict) -> str:
    """SHA-256 (hex) of ``data`` as canonical JSON: the same parameters, the same key."""
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=True,
                      default=_json_default)
    return hashlib.sha256(text.encode()).hexdigest()


def checkpoint_key(experiment: str, config, *, extra: dict | None = None) -> str:
    """The key of a resumable experiment's points: :func:`config_key` of its name, its resolved
    config less :data:`RUN_ONLY_FIELDS`, and ``extra`` (anything else its results depend on).

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class Demo:
    ...     gain: float = 1.0
    ...     workers: int = 1
    >>> checkpoint_key("demo", Demo(workers=4)) == checkpoint_key("demo", Demo())
    True
    >>> checkpoint_key("demo", Demo(gain=2.0)) == checkpoint_key("demo", Demo())
    False
    """
    data = {k: v for k, v in config_to_dict(config).items() if k not in RUN_ONLY_FIELDS}
    return config_key({"experiment": experiment, **data, **(extra or {})})


def _json_default(value):
    if hasattr(value, "tolist"):  # numpy scalars and arrays (numpy floats are floats already)
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON-serialisable")


def _check_key(key: str) -> str:
    if not isinstance(key, str) or not _KEY.fullmatch(key):
        raise ValueError(f"checkpoint key {key!r}: must match {_KEY.pattern}")
    return key


def _replace_atomically(path: Path, write: Callable[[Path], None]) -> None:
    """``write(tmp)`` to a temporary sibling, flush it to disk, then move it onto ``path``."""
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
    os.close(fd)
    tmp = Path(name)
    try:
        write(tmp)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


class Checkpoints:
    """The finished points of one sweep configuration, kept in ``folder / config_key``.

    Parameters
    ----------
    folder : path
        The store (created if missing, with the testbed's mark
        :data:`~experiments.framework.outpath.STORE_MARKER`). Sub-folders for other
        configurations are removed. An existing folder without the mark is not the testbed's:
        :class:`~experiments.framework.outpath.OutputError` (exit 2), and it is left alone.
    config_key : str
        What the points depend on, e.g. :func:`config_key` of the resolved config.

    Examples
    --------
    >>> import tempfile, numpy as np
    >>> store = Checkpoints(Path(tempfile.mkdtemp()) / ".run.partial", "abc123")
    >>> store.save("a", {"x": 1.5}, Trace(np.arange(3.0), {"y": np.ones(3)}, {"y": "m"}))
    >>> store.done("a"), store.done("b")
    (True, False)
    >>> record, trace = store.load("a")
    >>> record, trace["y"].tolist()
    ({'x': 1.5}, [1.0, 1.0, 1.0])
    >>> store.clear(); store.done("a")
    False
    """

    def __init__(self, folder: str | Path, config_key: str):
        self.folder = Path(folder)
        self.config_key = _check_key(config_key)
        self.path = self.folder / self.config_key
        check_store(self.folder)
        if not os.path.lexists(self.folder):
            self.folder.mkdir(parents=True)
            (self.folder / STORE_MARKER).write_text("haptic testbed checkpoint store\n")
        self.path.mkdir(exist_ok=True)
        for other in self.folder.iterdir():  # stale: another configuration's points
            if other != self.path and _STORE_NAME.fullmatch(other.name) and other.is_dir() \
                    and not other.is_symlink():
                shutil.rmtree(other, ignore_errors=True)

    def __repr__(self) -> str:
        return f"Checkpoints({str(self.folder)!r}, {self.config_key!r})"

    def keys(self) -> list[str]:
        """Keys of the finished points, sorted."""
        if not self.path.is_dir():
            return []
        return sorted(p.stem for p in self.path.glob("*.json") if _KEY.fullmatch(p.stem))

    def done(self, key: str) -> bool:
        """Whether point ``key`` is in the store."""
        return (self.path / f"{_check_key(key)}.json").is_file()

    def save(self, key: str, record: dict, trace: Trace | None = None) -> None:
        """Store point ``key``: ``record`` (JSON-able; NaN and inf kept) and its trace."""
        _check_key(key)
        self.path.mkdir(parents=True, exist_ok=True)
        text = json.dumps(record, allow_nan=True, default=_json_default, indent=1) + "\n"
        npz = self.path / f"{key}.npz"
        if trace is not None:
            _replace_atomically(npz, trace.save)
        else:
            npz.unlink(missing_ok=True)
        _replace_atomically(self.path / f"{key}.json", lambda p: p.write_text(text))

    def load(self, key: str) -> tuple[dict, Trace | None]:
        """``(record, trace)`` of point ``key`` as saved (``trace`` ``None`` if there was none)."""
        path = self.path / f"{_check_key(key)}.json"
        npz = self.path / f"{key}.npz"
        try:
            record = json.loads(path.read_text())
            if not isinstance(record, dict):
                raise ValueError(f"a {type(record).__name__}, not a record")
            return record, Trace.load(npz) if npz.is_file() else None
        except (ValueError, OSError, KeyError, EOFError, zipfile.BadZipFile) as exc:
            raise CorruptCheckpoint(f"{path}: {' '.join(str(exc).split())[:200]}") from None

    def discard(self, key: str) -> None:
        """Remove point ``key`` (its record first: the point is then no longer done)."""
        (self.path / f"{_check_key(key)}.json").unlink(missing_ok=True)
        (self.path / f"{key}.npz").unlink(missing_ok=True)

    def clear(self) -> None:
        """Remove the whole store (every configuration), if it is still the testbed's."""
        if is_store(self.folder):
            shutil.rmtree(self.folder, ignore_errors=True)


def run_jobs(fn: Callable, jobs: Sequence, keys: Sequence[str], *, workers: int = 1,
             checkpoints: Checkpoints | None = None, order: Sequence[int] | None = None,
             initializer: Callable | None = None, initargs: tuple = (),
             desc: str = "sweep", progress: bool = True, executor: str | None = None,
             scheduler: str | None = None) -> list:
    """``[fn(job) for job in jobs]``, in parallel and resumable.

    Parameters
    ----------
    fn : callable
        ``fn(job) -> (record, trace)``; a module-level function (it runs in worker processes).
    jobs, keys : sequences
        The jobs and their unique, file-name-safe keys (the names of their checkpoints).
    workers : int
        1: run in this process; more: a fork-context process pool of that size (or, with one
        job left to run, this process).
    checkpoints : Checkpoints, optional
        Jobs found here are loaded, not run; each job run is saved here as it finishes, and its
        result is then read back, so a resumed sweep returns exactly what an uninterrupted one
        does (the store's JSON keeps NaN and inf; it turns tuples and numpy numbers into lists
        and Python numbers).
    order : sequence of int, optional
        Order in which to start the jobs (e.g. long ones first to keep the pool busy); it does
        not change the order of the results.
    initializer, initargs
        Called once in each worker before its first job, or once here when ``workers=1``.
    executor, scheduler : str, optional
        Where the jobs run (:mod:`experiments.framework.executors`): ``"local"`` (``workers``
        processes), ``"serial"`` (this process, ``workers`` ignored) or ``"dask"`` (the
        cluster whose scheduler is at ``scheduler``). Default: the current choice of
        :func:`experiments.framework.executors.current` (``"local"`` unless the command line said
        otherwise). The results are the same whatever the executor.
    desc, progress
        Label of the progress display (:mod:`experiments.framework.progress`: a bar on a terminal, a
        line every few seconds elsewhere) and of the one-line note on stderr saying how many
        points were loaded from the store; ``progress=False``: no display.

    Returns
    -------
    list
        One result per job, in the order of ``jobs``.

    Raises
    ------
    BaseException
        Whatever a job raised, or ``KeyboardInterrupt``, after stopping the workers; the points
        finished before are in the store.
    """
    n = len(jobs)
    keys = [_check_key(k) for k in keys]
    if len(keys) != n or len(set(keys)) != n:
        raise ValueError(f"{len(keys)} keys for {n} jobs: need one unique key per job")
    order = list(range(n)) if order is None else list(order)
    if sorted(order) != list(range(n)):
        raise ValueError("order: must be a permutation of range(len(jobs))")
    if workers < 1:
        raise ValueError(f"workers={workers}: must be >= 1")
    choice = (executors.current() if executor is None and scheduler is None
              else executors.ExecutorChoice(executor or "local", scheduler))
    results: list = [None] * n
    todo = []
    for i in order:
        if checkpoints is not None and checkpoints.done(keys[i]):
            try:
                results[i] = checkpoints.load(keys[i])
                continue
            except CorruptCheckpoint as exc:
                print(f"{desc}: warning: unreadable checkpoint, recomputed: {exc}",
                      file=sys.stderr, flush=True)
                checkpoints.discard(keys[i])
        todo.append(i)
    if checkpoints is not None and len(todo) < n:
        print(f"{desc}: {n - len(todo)} of {n} points loaded from {checkpoints.path}",
              file=sys.stderr, flush=True)
    with _progress(desc, n, unit="point", initial=n - len(todo), enabled=progress) as bar:
        def finish(i: int, result) -> None:
            if checkpoints is not None:
                checkpoints.save(keys[i], *result)
                result = checkpoints.load(keys[i])
            results[i] = result
            bar.update()

        if not todo:
            pass
        elif choice.name == "dask":
            try:
                executors.run_dask(fn, [(i, jobs[i]) for i in todo], choice.scheduler,
                                   initializer, initargs, finish)
            except executors.SchedulerLost as exc:
                done = sum(r is not None for r in results)
                kept = (f"{done} of {n} points kept in {checkpoints.path}, rerun the same "
                        "command with a live scheduler to resume" if checkpoints is not None
                        else f"{done} of {n} points finished, not kept (no checkpoint store)")
                raise executors.SchedulerLost(f"{exc}; {kept}") from None
        elif workers == 1 or choice.name == "serial" or len(todo) == 1:  # no pool for one
            if initializer is not None:
                initializer(*initargs)
            for i in todo:
                finish(i, fn(jobs[i]))
        elif _shared is not None and _shared.workers == workers and initializer is None:
            _shared.run(fn, [(i, jobs[i]) for i in todo], finish)
        else:
            _run_pool(fn, [(i, jobs[i]) for i in todo], min(workers, len(todo)), initializer,
                      initargs, finish)
    return results


def _submit_all(pool: cf.ProcessPoolExecutor, fn, items, finish) -> None:
    futures = {pool.submit(fn, job): i for i, job in items}
    for fut in cf.as_completed(futures):
        finish(futures[fut], fut.result())


def _run_pool(fn, items, workers, initializer, initargs, finish) -> None:
    pool = fork_pool(workers, initializer, initargs)
    try:
        _submit_all(pool, fn, items, finish)
    except BaseException:
        stop_pool(pool)
        raise
    pool.shutdown()


class _SharedPool:
    """The pool of :func:`worker_pool`: started at its first job, ended with the block (or at
    once, with its pending jobs, when a sweep fails or is interrupted)."""

    def __init__(self, workers: int):
        self.workers = workers
        self.pool: cf.ProcessPoolExecutor | None = None
        self.sweeps = 0

    def run(self, fn, items, finish) -> None:
        if self.pool is None:
            self.pool = fork_pool(self.workers)
        self.sweeps += 1
        try:
            _submit_all(self.pool, fn, items, finish)
        except BaseException:
            self.close(stop=True)
            raise

    def close(self, *, stop: bool = False) -> None:
        if self.pool is not None:
            stop_pool(self.pool) if stop else self.pool.shutdown()
            self.pool = None


_shared: _SharedPool | None = None


@contextlib.contextmanager
def worker_pool(workers: int) -> Iterator[_SharedPool | None]:
    """``with worker_pool(n):`` the sweeps inside share one pool of ``n`` workers.

    Every :func:`run_jobs` in the block with ``workers=n``, the local executor and no
    ``initializer`` runs on the same fork-context pool, started when the
    first of them submits its jobs (so the workers are forked from the process as it is then)
    and ended when the block ends; any other ``run_jobs`` runs as it would outside. Yields the
    pool (``None`` for ``n = 1``, which runs serially anyway); blocks do not nest (the outer
    pool is kept). A sweep that fails or is interrupted stops the pool's workers at once, and
    the next sweep of the block starts a new pool.

    Examples
    --------
    >>> with worker_pool(1) as pool:
    ...     pool is None
    True
    """
    global _shared
    if workers < 1:
        raise ValueError(f"workers={workers}: must be >= 1")
    if workers == 1 or _shared is not None:
        yield _shared if workers > 1 else None
        return
    _shared = _SharedPool(workers)
    try:
        yield _shared
    finally:
        shared, _shared = _shared, None
        shared.close()
