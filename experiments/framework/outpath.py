"""Where a run may write: the checks on ``--out`` and the lock on a run folder's name.

A run never deletes or moves anything it did not create. ``--out`` may therefore name only

- a path that does not exist yet (its missing parents are created, and removed again if the
  run fails), or
- a previous run folder of the testbed, recognised by the marker file :data:`MARKER` that the
  testbed writes into every run folder it creates.

Anything else is refused with :class:`OutputError` (exit 2): the working folder or one of its
parents, an empty string, an existing folder without the marker, a file, and a symbolic link
(to anything: the path is checked as written, links are not followed).

The marker is also the run folder's manifest: when a run is complete it lists every file the
run wrote (:func:`write_manifest`; ``testbed export`` and ``results.md`` add theirs with
:func:`add_to_manifest`). A previous run folder is replaced only when it holds nothing else
(:func:`foreign_files`); a file of the user's inside it (``notes.txt``) makes the run refuse, in
one line naming it, before anything is written. A run folder written before the manifest
existed (its marker holds no list) counts as the testbed's only the files a run of the
experiment named in its ``summary.json`` writes (:data:`LEGACY_FILES`, and the
``trace*.npz``/``trace*.csv`` pairs of ``testbed export``); anything else in it is foreign.

The checkpoint store ``.NAME.partial`` and the lock file ``.NAME.lock`` are the testbed's only
when they carry its mark: the store a :data:`STORE_MARKER` file, the lock file a first line
starting :data:`LOCK_TAG`. A folder or file of the user's at either path makes the run refuse
(:func:`check_store`, :class:`OutputLock`), exit 2; it is never deleted or overwritten.

:class:`OutputLock` holds ``.NAME.lock`` beside the run folder (``flock``) for as long as a run
into ``NAME`` lives; it covers the run folder, its temporary siblings and its checkpoint store
``.NAME.partial``. A second run into the same ``--out`` is refused with :class:`OutputBusy`
naming the holder's pid (exit 1). A lock whose holder died is released by the kernel and
simply taken over.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

from experiments.framework.errors import BadInput, Busy

try:
    import fcntl
except ImportError:  # not POSIX: no locking
    fcntl = None

__all__ = ["MARKER", "MARKER_TEXT", "STORE_MARKER", "LOCK_TAG", "LEGACY_FILES", "OutputError",
           "OutputBusy", "OutputLock", "check_out", "check_store", "check_lock_file",
           "is_run_folder", "is_store", "write_manifest", "add_to_manifest", "has_manifest",
           "own_files", "foreign_files", "remove_own"]

#: File in every run folder the testbed writes; only such folders may be replaced. When the run
#: is complete it holds the manifest: JSON, ``{"written_by": ..., "files": [...]}``.
MARKER = ".testbed-run"
MARKER_TEXT = "haptic testbed run folder\n"
"""The marker's text while a run folder is being written (and in run folders of versions
before the manifest)."""
_WRITTEN_BY = "haptic testbed run folder"

#: File in every checkpoint store the testbed creates (``.NAME.partial``).
STORE_MARKER = ".testbed-partial"

#: First characters of the testbed's lock file ``.NAME.lock`` (then the holder's pid).
LOCK_TAG = "haptic testbed lock, pid "

#: Run folders written before the manifest: the files a run writes, by experiment (frozen at
#: the version that introduced the manifest; newer runs list their own). Every run folder
#: also had :data:`_LEGACY_COMMON`, and ``trace*.npz`` with the CSV ``testbed export`` wrote
#: beside each.
LEGACY_FILES = {
    "adaptive-compliance": ("adaptive_compliance.png", "recording.rrd", "trace.npz"),
    "arx-noise-study": ("noise_study.png",),
    "elbow-cocontraction": ("elbow.png", "recording.rrd", "trace.npz"),
    "integrator-study": ("answer.txt", "integrator_study.png", "recording.rrd", "rows.json",
                         "table.md"),
    "limb-stiffness": ("recording.rrd", "stiffness.png", "table.md"),
    "onset": ("bode.png", "nyquist.png", "onset.png", "recording.rrd", "trace.npz"),
    "pole-direction": ("pole_direction.png",),
    "seed-map": ("map.npz", "report.md", "seed_map.png"),
    "stability-map": ("recording.rrd", "stability_map.npz", "stability_map.png"),
    "sysid": ("pole_map.png", "recording.rrd", "trace.npz"),
    "virtual-wall": ("bode.png", "nyquist.png", "recording.rrd", "trace.npz",
                     "virtual_wall.png"),
}
_LEGACY_COMMON = (MARKER, "config.toml", "summary.json", "mujoco.log")
_LEGACY_PAPER = (MARKER, "summary.json", "results.md")


class OutputError(BadInput):
    """``--out`` names something a run must not replace (one line, exit 2)."""


class OutputBusy(Busy):
    """Another live run writes the same ``--out`` (one line naming its pid, exit 1)."""


def is_run_folder(path: Path) -> bool:
    """Whether ``path`` is a real folder (not a link) holding the testbed's :data:`MARKER`."""
    return (not path.is_symlink() and path.is_dir() and (path / MARKER).is_file()
            and not (path / MARKER).is_symlink())


def _entries(folder: Path) -> list[str]:
    """Every file, link and empty folder under ``folder`` (links not followed), as relative
    POSIX paths, empty folders with a trailing ``/``; sorted."""
    out = []
    for dirpath, dirnames, filenames in os.walk(folder):
        rel = Path(dirpath).relative_to(folder)
        links = [d for d in dirnames if os.path.islink(os.path.join(dirpath, d))]
        out += [(rel / n).as_posix() for n in filenames + links]
        if not filenames and not dirnames and rel != Path("."):
            out.append(rel.as_posix() + "/")
    return sorted(out)


def _read_manifest(folder: Path) -> list[str] | None:
    """The files the marker of ``folder`` lists, or ``None`` (a folder being written, or one
    written before the manifest)."""
    try:
        data = json.loads((folder / MARKER).read_text())
    except (OSError, ValueError):
        return None
    if not (isinstance(data, dict) and data.get("written_by") == _WRITTEN_BY
            and isinstance(data.get("files"), list)
            and all(isinstance(f, str) for f in data["files"])):
        return None
    return data["files"]


def has_manifest(folder: Path) -> bool:
    """Whether the run folder ``folder`` is complete: its marker lists its files."""
    return _read_manifest(Path(folder)) is not None


def _write_manifest_files(folder: Path, files) -> None:
    text = json.dumps({"written_by": _WRITTEN_BY, "files": sorted(set(files) - {MARKER})},
                      indent=1) + "\n"
    tmp = folder / f"{MARKER}.tmp-{os.getpid()}"
    tmp.write_text(text)
    os.replace(tmp, folder / MARKER)


def write_manifest(folder: Path) -> None:
    """Record every file now under the run folder ``folder`` as written by the testbed."""
    _write_manifest_files(Path(folder), [e for e in _entries(Path(folder)) if e != MARKER])


def add_to_manifest(folder: Path, paths) -> None:
    """Add ``paths`` (files now in the run folder ``folder``) to its manifest; nothing for a
    folder that is not a run folder or has no manifest yet."""
    folder = Path(folder)
    files = _read_manifest(folder) if is_run_folder(folder) else None
    if files is None:
        return
    rel = [Path(os.path.abspath(p)).relative_to(os.path.abspath(folder)).as_posix()
           for p in paths]
    _write_manifest_files(folder, [*files, *rel])


def own_files(folder: Path) -> set[str]:
    """What in the run folder ``folder`` the testbed wrote: its manifest, or for a folder
    written before the manifest, the files of :data:`LEGACY_FILES` (module docstring)."""
    folder = Path(folder)
    files = _read_manifest(folder)
    if files is not None:
        return {MARKER, *files}
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        summary = None
    if not isinstance(summary, dict):
        return {MARKER, *(n for n in _LEGACY_COMMON if n != "summary.json")}
    if "experiment" not in summary and isinstance(summary.get("runs"), dict):  # a paper
        own = set(_LEGACY_PAPER)
        for sub in summary["runs"]:
            if isinstance(sub, str) and "/" not in sub and is_run_folder(folder / sub):
                own |= {f"{sub}/{f}" for f in own_files(folder / sub)}
        return own
    own = set(_LEGACY_COMMON) | set(LEGACY_FILES.get(summary.get("experiment"), ()))
    for npz in folder.glob("trace*.npz"):
        own |= {npz.name, npz.with_suffix(".csv").name}
    return own


def foreign_files(folder: Path) -> list[str]:
    """The files (and empty folders) in the run folder ``folder`` that the testbed did not
    write (:func:`own_files`)."""
    own = own_files(folder)
    return [e for e in _entries(Path(folder)) if e not in own]


def _named(entries: list[str], limit: int = 4) -> str:
    shown = ", ".join(entries[:limit])
    return shown + (f" and {len(entries) - limit} more" if len(entries) > limit else "")


def remove_own(folder: Path) -> list[str]:
    """Remove what the testbed wrote in the run folder ``folder`` (:func:`own_files`), then
    the folders left empty; ``folder`` itself goes if nothing else is left. What is left."""
    folder = Path(folder)
    own = own_files(folder)
    for rel in sorted(own - {MARKER}) + [MARKER]:
        p = folder / rel
        if p.is_symlink() or p.is_file():
            p.unlink()
    for dirpath, _, _ in os.walk(folder, topdown=False):
        if Path(dirpath) != folder and not os.listdir(dirpath) and any(
                o.startswith(Path(dirpath).relative_to(folder).as_posix() + "/") for o in own):
            os.rmdir(dirpath)
    left = _entries(folder)
    if not left and not os.listdir(folder):
        os.rmdir(folder)
    return left


def is_store(folder: Path) -> bool:
    """Whether ``folder`` is a real folder holding the testbed's :data:`STORE_MARKER`."""
    return (not folder.is_symlink() and folder.is_dir() and (folder / STORE_MARKER).is_file()
            and not (folder / STORE_MARKER).is_symlink())


def check_store(folder: Path) -> None:
    """:class:`OutputError` unless the checkpoint store ``folder`` is missing or the
    testbed's (:func:`is_store`)."""
    if os.path.lexists(folder) and not is_store(folder):
        raise OutputError(f"{folder}: exists and is not a checkpoint store of the testbed (no "
                          f"{STORE_MARKER} file); it is kept: move it or choose another --out")


def _is_lock_text(data: bytes) -> bool:
    """Whether ``data`` is what the testbed writes into a lock file: :data:`LOCK_TAG` and a
    pid, or (versions before the tag) a pid alone."""
    text = data.decode(errors="replace")
    return text.startswith(LOCK_TAG) or re.fullmatch(r"[0-9]+\n?", text) is not None


def _foreign_lock(file: Path) -> OutputError:
    return OutputError(f"{file}: exists and is not a lock file of the testbed (it does not "
                       f"start {LOCK_TAG.strip()!r}); it is kept: move it or choose another "
                       "--out")


def check_lock_file(path: Path) -> None:
    """:class:`OutputError` unless the lock file of the run folder ``path`` is missing or the
    testbed's (:func:`_is_lock_text`); a link, a folder or a user's file there is refused."""
    file = Path(path).with_name(f".{Path(path).name}.lock")
    if not os.path.lexists(file):
        return
    if file.is_symlink() or not file.is_file():
        raise _foreign_lock(file)
    try:
        data = file.read_bytes()[:200]
    except OSError:
        raise _foreign_lock(file) from None
    if not _is_lock_text(data):
        raise _foreign_lock(file)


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
        foreign = foreign_files(path)
        if foreign:
            raise OutputError(f"{shown}: the previous run folder holds files the testbed did "
                              f"not write ({_named(foreign)}); nothing was changed: move them "
                              "out or name a new folder")
    return path


class OutputLock:
    """``with OutputLock(path):`` hold the lock on the run folder name ``path``.

    The lock file ``.NAME.lock`` (:data:`LOCK_TAG` and the pid) is removed when the lock is
    released. A file at that path that is not the testbed's is refused
    (:func:`check_lock_file`) and kept. The file is created whole, with its tag, so a lock of
    the testbed is never seen without it.
    """

    def __init__(self, path: Path):
        self.path = Path(path)
        self.file = self.path.with_name(f".{self.path.name}.lock")
        self._fd: int | None = None

    def __enter__(self) -> OutputLock:
        if fcntl is None:
            return self
        text = f"{LOCK_TAG}{os.getpid()}\n".encode()
        while True:
            self._create(text)
            check_lock_file(self.path)
            try:
                fd = os.open(self.file, os.O_RDWR | getattr(os, "O_NOFOLLOW", 0))
            except FileNotFoundError:  # its holder removed it since: try again
                continue
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                held = os.read(fd, 200).decode(errors="replace")
                holder = held.removeprefix(LOCK_TAG).strip() or "unknown"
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
        os.pwrite(fd, text, 0)  # over the previous holder's: never without the tag
        os.ftruncate(fd, len(text))
        self._fd = fd
        return self

    def _create(self, text: bytes) -> None:
        """Create the lock file whole, with ``text``, if there is none (a link of a complete
        temporary file: the name never shows an empty file)."""
        if os.path.lexists(self.file):
            return
        tmp = self.file.with_name(f"{self.file.name}.tmp-{os.getpid()}")
        tmp.write_bytes(text)
        try:
            os.link(tmp, self.file)
        except FileExistsError:
            pass
        finally:
            tmp.unlink(missing_ok=True)

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            try:
                self.file.unlink(missing_ok=True)
            finally:
                os.close(self._fd)
                self._fd = None
