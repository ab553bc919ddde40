"""Where a run may write: the checks on ``--out`` and the lock on a run folder's name.

A run never deletes or moves anything it did not create. ``--out`` may therefore name only

- a path that does not exist yet (its missing parents are created, and removed again if the
  run fails), or
- a previous run folder of the testbed, recognised by the marker file :data:`MARKER` that the
  testbed writes into every run folder it creates.

Anything else is refused with :class:`OutputError` (exit 2): the working folder or one of its
parents, an empty string, an existing folder without the marker, a file, and a symbolic link
(to anything: the path is checked as written, links are not followed).

:class:`OutputLock` holds ``.NAME.lock`` beside the run folder (``flock``) for as long as a run
into ``NAME`` lives; it covers the run folder, its temporary siblings and its checkpoint store
``.NAME.partial``. A second run into the same ``--out`` is refused with :class:`OutputBusy`
naming the holder's pid (exit 1). A lock whose holder died is released by the kernel and
simply taken over.
"""

from __future__ import annotations

import os
from pathlib import Path

from experiments.framework.errors import BadInput, Busy

try:
    import fcntl
except ImportError:  # not POSIX: no locking
    fcntl = None

__all__ = ["MARKER", "OutputError", "OutputBusy", "OutputLock", "check_out", "is_run_folder"]

#: File in every run folder the testbed writes; only such folders may be replaced.
MARKER = ".testbed-run"


class OutputError(BadInput):
    """``--out`` names something a run must not replace (one line, exit 2)."""


class OutputBusy(Busy):
    """Another live run writes the same ``--out`` (one line naming its pid, exit 1)."""


def is_run_folder(path: Path) -> bool:
    """Whether ``path`` is a real folder (not a link) holding the testbed's :data:`MARKER`."""
    return (not path.is_symlink() and path.is_dir() and (path / MARKER).is_file()
            and not (path / MARKER).is_symlink())


def check_out(out: str | os.PathLike) -> Path:
    """The absolute path of ``out`` (links not followed), or :class:`OutputError`.

    Raises
    ------
    OutputError
        ``out`` is empty, the working folder or one of its parents, a symbolic link, a file or
        an existing folder that is not a testbed run folder.
    """
    text = os.fspath(out)
    shown = f"--out {text!r}"
    if not text.strip():
        raise OutputError(f"{shown}: empty; name a new folder or a previous run folder")
    if "\0" in text:
        raise OutputError(f"{shown}: contains a NUL character")
    path = Path(os.path.abspath(text))
    cwd = Path(os.getcwd())
    real, real_cwd = Path(os.path.realpath(path)), Path(os.path.realpath(cwd))
    if cwd.is_relative_to(path) or real_cwd.is_relative_to(real):
        raise OutputError(f"{shown}: is the working folder or one of its parents; name a new "
                          "folder for the run")
    if path.is_symlink():
        raise OutputError(f"{shown}: is a symbolic link; name the run folder itself or a new "
                          "path (links are not followed)")
    if path.exists():
        if not path.is_dir():
            raise OutputError(f"{shown}: is an existing file; name a new folder or a previous "
                              "run folder")
        if not is_run_folder(path):
            raise OutputError(f"{shown}: is an existing folder that is not a testbed run folder "
                              f"(no {MARKER} file); its files are kept, name a new folder")
    return path


class OutputLock:
    """``with OutputLock(path):`` hold the lock on the run folder name ``path``.

    The lock file ``.NAME.lock`` (holding the pid) is removed when the lock is released.
    """

    def __init__(self, path: Path):
        self.path = Path(path)
        self.file = self.path.with_name(f".{self.path.name}.lock")
        self._fd: int | None = None

    def __enter__(self) -> OutputLock:
        if fcntl is None:
            return self
        while True:
            fd = os.open(self.file, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.read(fd, 32).decode(errors="replace").strip() or "unknown"
                os.close(fd)
                raise OutputBusy(f"--out {self.path}: another run (pid {holder}) is writing it; "
                                 "wait for it to finish or choose another --out") from None
            try:  # the holder may have removed the file between our open and flock
                same = os.stat(self.file).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd
        return self

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            try:
                self.file.unlink(missing_ok=True)
            finally:
                os.close(self._fd)
                self._fd = None
