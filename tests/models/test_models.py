"""Menagerie-style checks of every model under ``models/``.

* every ``scene*.xml`` compiles, steps for one simulated second with random controls inside
  ``ctrlrange`` (seeded) while the testbed's muscle callbacks are installed, raises no MuJoCo
  warning and ends in a finite state;
* every model folder (a directory holding an ``.xml``) has a ``README.md`` and a
  ``CHANGELOG.md``.

Both are parametrised over the files present when the tests are collected, so a new model is
checked as soon as its folder appears.
"""

from __future__ import annotations

import zlib
from pathlib import Path

import mujoco
import numpy as np
import pytest

from humanarm import HillMuscleCallbacks

MODELS_DIR = Path(__file__).resolve().parents[2] / "models"
SCENES = sorted(MODELS_DIR.glob("**/scene*.xml"))
MODEL_FOLDERS = sorted({p.parent for p in MODELS_DIR.glob("**/*.xml")})
DURATION_S = 1.0
#: Control range used for actuators without ``ctrlrange`` (``ctrllimited="false"``).
UNLIMITED_CTRL = (-1.0, 1.0)


def _rel(path: Path) -> str:
    return path.relative_to(MODELS_DIR).as_posix()


def _ctrl_bounds(model):
    lo = np.full(model.nu, UNLIMITED_CTRL[0])
    hi = np.full(model.nu, UNLIMITED_CTRL[1])
    limited = model.actuator_ctrllimited.astype(bool)
    lo[limited] = model.actuator_ctrlrange[limited, 0]
    hi[limited] = model.actuator_ctrlrange[limited, 1]
    return lo, hi


def test_models_are_found():
    assert SCENES, f"no scene*.xml under {MODELS_DIR}"
    assert MODELS_DIR / "human_elbow" in MODEL_FOLDERS


@pytest.mark.parametrize("scene", SCENES, ids=_rel)
def test_scene_compiles_and_steps_without_warnings(scene):
    # compile before installing the Python callbacks (docs/design.md section 3.3)
    model = mujoco.MjModel.from_xml_path(str(scene))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(zlib.crc32(_rel(scene).encode()))
    lo, hi = _ctrl_bounds(model)
    n_steps = int(np.ceil(DURATION_S / model.opt.timestep))
    with HillMuscleCallbacks():
        for _ in range(n_steps):
            if model.nu:
                data.ctrl[:] = rng.uniform(lo, hi)
            mujoco.mj_step(model, data)
    for name, value in mujoco.mjtWarning.__members__.items():
        if name == "mjNWARNING":
            continue
        assert data.warning[int(value)].number == 0, (
            f"{_rel(scene)}: MuJoCo warning {name} raised {data.warning[int(value)].number} "
            "times")
    assert data.time == pytest.approx(n_steps * model.opt.timestep)
    for field in ("qpos", "qvel", "act", "qacc", "actuator_force"):
        assert np.all(np.isfinite(getattr(data, field))), f"{_rel(scene)}: {field} not finite"


@pytest.mark.parametrize("folder", MODEL_FOLDERS, ids=_rel)
@pytest.mark.parametrize("doc", ["README.md", "CHANGELOG.md"])
def test_model_folder_has_docs(folder, doc):
    path = folder / doc
    assert path.is_file(), f"models/{_rel(folder)} has no {doc}"
    assert path.read_text(encoding="utf-8").strip(), f"models/{_rel(folder)}/{doc} is empty"
