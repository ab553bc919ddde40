"""Run folders: written in a temporary sibling folder and renamed into place when complete.

A run that fails or is interrupted leaves no half-written folder behind: the temporary folder
is removed, and an earlier complete folder at the same path is only replaced once the new one
is whole. A run killed outright (SIGKILL, power loss) cannot clean up after itself, so each
temporary folder ``.NAME.tmp-XXXX`` has a lock file ``.NAME.tmp-XXXX.lock`` beside it, held
(``flock``) for as long as its run lives; the next run into the same path removes the
temporary folders whose lock nobody holds.
"""

from __future__ import annotations

import glob
import json
import math
import os
import shutil
import tempfile
from pathlib import Path

try:
    import fcntl
except ImportError:  # not POSIX: no stale-folder clean-up
    fcntl = None

__all__ = ["RunFolder", "write_json", "jsonable"]


def jsonable(value):
    """``value`` with NaN/inf as ``None`` and numpy scalars/arrays as Python numbers/lists."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if hasattr(value, "tolist"):
        return jsonable(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(path: Path, data) -> Path:
    path.write_text(json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n")
    return path


def _remove_stale(parent: Path, name: str) -> None:
    """Remove the temporary folders of runs into ``parent / name`` that died unfinished."""
    for lock in parent.glob(f".{glob.escape(name)}.tmp-*.lock"):
        try:
            fd = os.open(lock, os.O_RDWR)
        except FileNotFoundError:  # its run just finished
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:  # its run is alive
            os.close(fd)
            continue
        try:
            shutil.rmtree(lock.with_suffix(""), ignore_errors=True)
            lock.unlink(missing_ok=True)
        finally:
            os.close(fd)


class RunFolder:
    """``with RunFolder(path) as tmp:`` write into ``tmp``; on success it becomes ``path``."""

    def __init__(self, path: str | Path):
        self.path = Path(path).resolve()
        self.tmp: Path | None = None
        self._lock_fd: int | None = None

    def __enter__(self) -> Path:
        parent, name = self.path.parent, self.path.name
        parent.mkdir(parents=True, exist_ok=True)
        if fcntl is None:
            self.tmp = Path(tempfile.mkdtemp(prefix=f".{name}.tmp-", dir=parent))
            return self.tmp
        _remove_stale(parent, name)
        self._lock_fd, lock = tempfile.mkstemp(prefix=f".{name}.tmp-", suffix=".lock",
                                               dir=parent)
        fcntl.flock(self._lock_fd, fcntl.LOCK_EX)
        self.tmp = Path(lock).with_suffix("")
        self.tmp.mkdir()
        return self.tmp

    def __exit__(self, exc_type, exc, tb) -> None:
        assert self.tmp is not None
        try:
            if exc_type is not None:
                shutil.rmtree(self.tmp, ignore_errors=True)
                return
            old = None
            if self.path.exists():
                old = self.path.with_name(f".{self.path.name}.old-{os.getpid()}")
                os.replace(self.path, old)
            os.replace(self.tmp, self.path)
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
        finally:
            if self._lock_fd is not None:
                Path(f"{self.tmp}.lock").unlink(missing_ok=True)
                os.close(self._lock_fd)
                self._lock_fd = None
