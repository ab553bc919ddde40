"""Rerun recordings: open one (a file, optionally streamed to a native viewer), replay, read back.

:func:`open_recording` gives each run its own :class:`rerun.RecordingStream` writing an
``.rrd`` file (and, with ``spawn=True``, a viewer on :data:`VIEWER_PORT`); :func:`replay` opens
a saved file in the native viewer when this machine has a display and a viewer binary
(:func:`viewer_problem` says why not); :func:`read_recording` counts what a file holds, per
entity. What is logged into a recording (traces, a MuJoCo scene, a layout) is
:mod:`experiments.framework.rerun_log`'s.

Written for rerun-sdk 0.41: a file read back with ``rerun.chunk.RrdReader``.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import RrdReader

from experiments.framework.errors import BadInput

__all__ = [
    "VIEWER_PORT",
    "viewer_problem",
    "viewer_executable",
    "open_recording",
    "replay",
    "read_recording",
]

#: Port of a viewer spawned by :func:`open_recording` (Rerun's default).
VIEWER_PORT = 9876

#: First bytes of a Rerun recording file (the stream header's magic, "RRF" and a version).
_RRD_MAGIC = b"RRF"


def _recording_file(path) -> Path:
    """``path`` as a Path (a run folder stands for its ``recording.rrd``);
    ``FileNotFoundError`` if there is no such file, ``ValueError``
    (:class:`experiments.framework.errors.BadInput`) if it is not a Rerun recording."""
    path = Path(path)
    if path.is_dir():
        if not (path / "recording.rrd").is_file():
            raise FileNotFoundError(f"{path} is a folder without a recording.rrd")
        path = path / "recording.rrd"
    if not path.is_file():
        raise FileNotFoundError("no such file")
    with open(path, "rb") as f:
        if f.read(len(_RRD_MAGIC)) != _RRD_MAGIC:
            raise BadInput(f"replay {path}: not a Rerun recording (.rrd files start with "
                           f"{_RRD_MAGIC.decode()})")
    return path


def viewer_problem() -> str | None:
    """Why a native viewer cannot be spawned here (no display, no binary), or ``None``."""
    problem = _display_problem()
    if problem is None and viewer_executable() is None:
        problem = "no `rerun` viewer executable found (beside Python, in rerun_cli, or PATH)"
    return problem


def viewer_executable() -> str | None:
    """The ``rerun`` viewer binary: beside this Python, bundled with rerun-sdk, or on PATH."""
    suffix = ".exe" if sys.platform.startswith("win") else ""
    beside = Path(sys.executable).parent / f"rerun{suffix}"
    if beside.is_file():
        return str(beside)
    try:
        import rerun_cli
    except ImportError:
        bundled = None
    else:
        bundled = Path(rerun_cli.__file__).parent / f"rerun{suffix}"
    if bundled is not None and bundled.is_file():
        return str(bundled)
    return shutil.which("rerun")


def _display_problem() -> str | None:
    """Why no native viewer window can open here, or ``None`` if one can."""
    if sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return "no display available (DISPLAY and WAYLAND_DISPLAY are unset)"
    return None


def _port_open(port: int, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                return True
        except OSError:
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.2)


def open_recording(path: str | Path, *, application_id: str = "haptic_testbed",
                   recording_name: str | None = None, spawn: bool = False,
                   default_blueprint: rrb.Blueprint | None = None) -> rr.RecordingStream:
    """A new recording that always writes to the ``.rrd`` file ``path``.

    Each call gets a fresh random recording id, so two runs from one process stay two
    recordings in the viewer (Rerun's default id is shared by the whole process).

    Parameters
    ----------
    path : str or pathlib.Path
        The ``.rrd`` file to write (overwritten; parent folders are created).
    application_id : str
        Rerun application id; the viewer keeps one blueprint per application.
    recording_name : str, optional
        Human-readable name shown in the viewer's recording list.
    spawn : bool
        Also spawn (or connect to an already running) native viewer on port
        :data:`VIEWER_PORT` and stream to it and to the file at once.
    default_blueprint : rerun.blueprint.Blueprint, optional
        Layout used until the user changes it (see :func:`blueprint`).

    Returns
    -------
    rerun.RecordingStream
        Call ``rec.disconnect()`` (or drop it) when done, so the file is complete.

    Raises
    ------
    RuntimeError
        ``spawn=True`` and there is no viewer binary, no display, or the viewer did not start.
    """
    path = Path(path)
    exe = None
    if spawn:
        problem = viewer_problem()
        exe = viewer_executable()
        if problem is not None:
            raise RuntimeError(f"cannot spawn a Rerun viewer: {problem}; use spawn=False and "
                               f"open {path} later with `rerun {path}`")
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(application_id, recording_id=uuid.uuid4())
    sinks: list = [rr.FileSink(str(path))]
    if spawn:
        try:
            rr.spawn(port=VIEWER_PORT, connect=False, executable_path=exe, recording=rec)
        except Exception as exc:  # the bindings raise various types; say what happened
            raise RuntimeError(f"cannot spawn a Rerun viewer ({exe}): {exc}") from exc
        # rr.spawn returns even when the viewer dies at once (e.g. no X server): check it.
        if not _port_open(VIEWER_PORT, timeout_s=2.0):
            raise RuntimeError(f"the Rerun viewer ({exe}) did not start listening on port "
                               f"{VIEWER_PORT} (see its messages above); open {path} later "
                               f"with `rerun {path}`")
        sinks.append(rr.GrpcSink(f"rerun+http://127.0.0.1:{VIEWER_PORT}/proxy"))
    rec.set_sinks(*sinks, default_blueprint=default_blueprint)
    if recording_name is not None:
        rec.send_recording_name(recording_name)
    return rec


def replay(path: str | Path) -> int:
    """Open a saved ``.rrd`` (or a run folder's ``recording.rrd``) in the native Rerun viewer
    (launched detached).

    Returns
    -------
    int
        0 when the viewer was launched; 1 when it cannot be here (no display, no viewer
        binary), after printing one line to stderr saying how to view the file elsewhere.

    Raises
    ------
    FileNotFoundError
        ``path`` does not exist, or is a folder without a ``recording.rrd``.
    """
    path = _recording_file(path)
    exe = viewer_executable()
    problem = _display_problem()
    if problem is None and exe is None:
        problem = "no `rerun` viewer executable found (install rerun-sdk)"
    if problem is not None:
        print(f"replay: {problem}; view the recording on a machine with a display with "
              f"`rerun {path}`, or in a browser with `rerun --web-viewer {path}`",
              file=sys.stderr)
        return 1
    subprocess.Popen([exe, str(path)], stdin=subprocess.DEVNULL, start_new_session=True)
    return 0


def read_recording(path: str | Path, *, static: bool = False) -> dict[str, int]:
    """Entity path -> number of rows logged, read back from an ``.rrd`` file.

    Read with ``rerun.chunk.RrdReader(path).stream().collect()`` (the first recording in the
    file). Paths are as given to the loggers (no leading ``/``); Rerun's own ``__properties``
    entities are left out.

    Parameters
    ----------
    path : str or pathlib.Path
    static : bool
        ``False``: count the rows on a timeline (samples, frames); entities with only static
        data map to 0. ``True``: count the static rows instead (styling, geoms).

    Raises
    ------
    FileNotFoundError
        ``path`` does not exist, or is a folder without a ``recording.rrd``.
    """
    path = _recording_file(path)
    counts: dict[str, int] = {}
    for chunk in RrdReader(path).stream().collect().stream():
        entity = chunk.entity_path.lstrip("/")
        if entity.startswith("__"):
            continue
        counts.setdefault(entity, 0)
        if chunk.is_static == static:
            counts[entity] += chunk.num_rows
    return counts
