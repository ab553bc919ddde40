"""MuJoCo's warnings into the run folder's log, not onto stderr or into ``MUJOCO_LOG.TXT``.

MuJoCo's default warning handler prints each warning to stderr and appends it to
``MUJOCO_LOG.TXT`` in the working folder. The runner already turns the warnings that matter
(bad qacc, qpos, qvel, ctrl) into ``status="diverged"`` with a cause, so inside a run the
handler is replaced (``mujoco.set_mju_user_warning``) by one that appends each warning to the
run folder's ``mujoco.log``; a run's summary then counts them.
"""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

__all__ = ["warnings_to"]


@contextlib.contextmanager
def warnings_to(path: Path):
    """``with warnings_to(path) as count:`` MuJoCo's warnings are appended to ``path``;
    ``count[0]`` is how many there were. The previous handler is restored on exit."""
    import mujoco  # here, not at the top: the CLI imports this module at start-up

    count = [0]

    def handler(message: str) -> None:
        count[0] += 1
        with open(path, "a") as f:
            f.write(f"{time.strftime('%Y-%m-%dT%H:%M:%S')} WARNING: {message}\n")

    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(handler)
    try:
        yield count
    finally:
        mujoco.set_mju_user_warning(previous)
