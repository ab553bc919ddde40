"""The files a run draws from results it already has: written after its answer, or not at all.

An experiment that answers first (:attr:`experiments.framework.experiment.Experiment.
answer_first`) gets an :class:`Outputs` as its run function's ``outputs`` keyword. It computes
its summary, and instead of drawing its figures and writing its recording there and then it
queues each writer with :meth:`Outputs.later`; the session
(:func:`experiments.framework.session.run_experiment`) then prints the answer (the status and
headline table) and only after that calls :meth:`Outputs.finish`, which runs the writers into
the run's temporary folder. The run folder is moved into place (and its manifest written) only
once they have all finished, so a run stopped while its figures are drawn leaves no run
folder, as any interrupted run.

The writers are independent (each writes its own files from results it is given), so with
``processes`` above 1 :meth:`Outputs.finish` runs them side by side: shared out in the order
queued over up to ``processes`` groups of consecutive writers, the last group in this process
(the last one queued among them: the onset's recording, which may stream to a viewer; the
group one longer when the writers do not divide evenly), the others in forked child
processes, started before it. A writer that fails fails :meth:`~Outputs.finish` with its own
exception, as it would in this process (a child's is sent back; one that cannot be pickled
becomes a :class:`WriterFailed` naming it, as does a child that ends without a word); the children
still running are then ended before it is raised, so nothing writes into the temporary
folder once it is removed. The children ignore Ctrl-C (this process ends them) and, on Linux,
die with it. Without ``fork`` (Windows), or in a daemonic process, the writers run here, one
after another.

A ``helper`` (:class:`experiments.framework.children.Beside`: the worker that did the run's early
work, which has imported what it needed, python-control and matplotlib for the onset's
predictions) takes the first group instead of a new child, and then the last writer alone
stays here: the writers before it are shared out over the helper and ``processes - 2``
children. Its writers and their arguments are pickled to it; a failure there fails
:meth:`~Outputs.finish` as a child's does, and its owner ends it (the session's ``beside``
block, left by the exception, ends its worker before the temporary folder is removed).

``Outputs(folder, write=False)`` (``testbed run NAME --no-figures``) runs none of them: it
records the files they would have written (:attr:`Outputs.skipped`), which the summary lists
as ``skipped_files``; the manifest lists what was written, so neither claims the skipped ones.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import time
import traceback
from collections.abc import Callable
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from experiments.framework.children import become_child, can_fork

__all__ = ["Outputs", "WriterFailed"]


class WriterFailed(RuntimeError):
    """A writer in a child process failed with an exception that could not be sent back, or
    its process ended without reporting (exit 1); the message names the writer."""

    one_line_for_user = True


_Writer = tuple[str, Callable, tuple, dict]


class Outputs:
    """Writers of a run's figures and recording, run after its answer (module docstring).

    Parameters
    ----------
    folder : path
        The folder the writers write into (the run's temporary folder).
    write : bool
        ``False``: the writers are not run; :attr:`skipped` lists their files.
    processes : int
        How many processes :meth:`finish` may run the writers in at once (this one included);
        1 runs them here, in the order queued.
    helper : Beside, optional
        A worker already running that may take the first group (module docstring), counted
        among ``processes``.

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> out = Outputs(folder)
    >>> out.later("notes", ("a.txt",), (folder / "a.txt").write_text, "drawn")
    True
    >>> (folder / "a.txt").exists()
    False
    >>> out.finish(); (folder / "a.txt").read_text(), sorted(out.timings)
    ('drawn', ['notes'])
    >>> skip = Outputs(folder, write=False)
    >>> skip.later("figures", ("b.png",), print, "never"), skip.skipped
    (False, ['b.png'])
    """

    def __init__(self, folder: str | Path, *, write: bool = True, processes: int = 1,
                 helper=None):
        if int(processes) < 1:
            raise ValueError(f"processes={processes!r}: must be >= 1")
        self.folder = Path(folder)
        self.write = bool(write)
        self.processes = int(processes)
        self.helper = helper if helper is not None and helper.parallel else None
        self.skipped: list[str] = []
        #: wall time (s) of the writers run by :meth:`finish`, each in its own process,
        #: summed by label (side by side, they add up to more than :attr:`wall_s`)
        self.timings: dict[str, float] = {}
        #: wall time (s) of :meth:`finish`, all its writers
        self.wall_s = 0.0
        #: processes the last :meth:`finish` ran its writers in (1: here, one after another)
        self.used_processes = 1
        self._pending: list[_Writer] = []

    def later(self, label: str, files: tuple[str, ...], fn: Callable, *args, **kwargs) -> bool:
        """Queue ``fn(*args, **kwargs)``, which writes ``files`` (names in :attr:`folder`);
        ``label`` names it in :attr:`timings` (``"figures"``, ``"recording"``). Whether it will
        be written."""
        if self.write:
            self._pending.append((label, fn, args, kwargs))
        else:
            self.skipped.extend(files)
        return self.write

    def finish(self) -> None:
        """Run the queued writers, each once: side by side in up to :attr:`processes`
        processes, else in order here (module docstring)."""
        pending, self._pending = self._pending, []
        start = time.perf_counter()
        try:
            helped = self.helper is not None and self.processes > 1 and len(pending) > 1
            groups = (_share_out(pending[:-1], self.processes - 1) + [pending[-1:]] if helped
                      else _share_out(pending, self.processes))
            if len(groups) < 2 or not can_fork():
                self.used_processes = 1
                for writer in pending:
                    self._add(_run(writer))
            else:
                self.used_processes = len(groups)
                helper_group = groups.pop(0) if helped else None
                self._side_by_side(groups[:-1], groups[-1], helper_group)
        finally:
            self.wall_s += time.perf_counter() - start

    def _add(self, timings: list[tuple[str, float]]) -> None:
        for label, seconds in timings:
            self.timings[label] = self.timings.get(label, 0.0) + seconds

    def _side_by_side(self, groups: list[list[_Writer]], here: list[_Writer],
                      helper_group: list[_Writer] | None = None) -> None:
        context = multiprocessing.get_context("fork")
        children = []
        helped = None if helper_group is None else self.helper.submit(_reply, helper_group)
        try:
            for group in groups:
                receive, send = context.Pipe(duplex=False)
                child = context.Process(target=_child, args=(group, send, os.getpid()),
                                        name=f"testbed writer ({group[0][0]})", daemon=True)
                child.start()
                send.close()
                children.append((group, child, receive))
            for writer in here:
                self._add(_run(writer))
            failure = None
            if helped is not None:
                failure = self._helped(helper_group, helped)
            for group, child, receive in children:
                reply = _receive(receive)
                child.join()
                if reply is not None and reply[0] == "done":
                    self._add(reply[1])
                elif failure is None:  # the first failure in the order queued
                    failure = _failure(group, reply, child.exitcode)
            if failure is not None:
                raise failure
        finally:
            for _, child, receive in children:
                _end(child)
                receive.close()

    def _helped(self, group: list[_Writer], future) -> BaseException | None:
        """The helper's writers: their timings added, or the failure to raise."""
        try:
            reply = future.result()
        except BrokenProcessPool:  # the helper ended without a word
            return WriterFailed(f"the helper process writing the {_labels(group)} ended "
                                "before it had written them")
        if reply[0] == "done":
            self._add(reply[1])
            return None
        return _failure(group, reply, None, "the run's helper process")


def _run(writer: _Writer) -> list[tuple[str, float]]:
    label, fn, args, kwargs = writer
    start = time.perf_counter()
    fn(*args, **kwargs)
    return [(label, time.perf_counter() - start)]


def _share_out(writers: list[_Writer], processes: int) -> list[list[_Writer]]:
    """``writers`` in up to ``processes`` groups of consecutive writers, as even as can be,
    the last groups one longer when they do not divide evenly (the last is this process's,
    which starts at once while the children are forked).

    >>> [len(g) for g in _share_out(list("abc"), 2)], [len(g) for g in _share_out(list("ab"), 4)]
    ([1, 2], [1, 1])
    """
    n = min(processes, len(writers))
    if n < 1:
        return []
    size, extra = divmod(len(writers), n)
    groups, at = [], 0
    for i in range(n):
        step = size + (i >= n - extra)
        groups.append(writers[at:at + step])
        at += step
    return groups


def _child(group: list[_Writer], send, parent_pid: int) -> None:
    """A child process's writers, in order, and :func:`_reply` sent back."""
    become_child(parent_pid)  # Ctrl-C: the parent ends this process
    send.send(_reply(group))
    send.close()


def _reply(group: list[_Writer]) -> tuple:
    """``group``'s writers run in order: ``("done", timings)`` or ``("failed", label,
    exception or None, traceback text, its last line)``, which can be pickled (a child's sent
    back, the helper's returned)."""
    timings, label = [], group[0][0]
    try:
        for writer in group:
            label = writer[0]
            timings += _run(writer)
        reply = ("done", timings)
    except BaseException as exc:  # sent back: the parent raises it
        text = traceback.format_exc()
        last = text.strip().splitlines()[-1]
        try:
            pickle.loads(pickle.dumps(exc))
        except Exception:  # noqa: BLE001 - any failure to pickle: sent as text
            exc = None
        reply = ("failed", label, exc, text, last)
    return reply


def _receive(receive):
    try:
        return receive.recv()
    except (EOFError, OSError):  # the child ended without a word
        return None


def _labels(group: list[_Writer]) -> str:
    return " and ".join(dict.fromkeys(w[0] for w in group))


def _failure(group: list[_Writer], reply, exitcode, where: str = "a child process"
             ) -> BaseException:
    labels = _labels(group)
    if reply is None:
        return WriterFailed(f"the process writing the {labels} ended (exit code {exitcode}) "
                            "before it had written them")
    _, label, exc, text, last = reply
    if exc is None:
        return WriterFailed(f"writing the {label} failed: {last}")
    exc.add_note(f"raised while writing the {label}, in {where}:\n{text}")
    return exc


def _end(child) -> None:
    """End ``child`` if still running (SIGTERM, then SIGKILL) and reap it."""
    if child.is_alive():
        child.terminate()
        child.join(timeout=2.0)
        if child.is_alive():
            child.kill()
    child.join()
