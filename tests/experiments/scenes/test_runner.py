"""``experiments.scenes.runner.simulate`` (``mujoco.rollout`` in chunks) against a plain step loop.

The reference is written out here: set ``ctrl``, ``mj_step``, record every ``record_every``-th
step. The runner must reproduce it to the bit, across chunk boundaries and on a scene with
equality constraints (the solver's warm start must carry over between chunks).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from experiments.scenes import runner
from humanarm import HillMuscleCallbacks, elbow_model
from phantom import coupling


def _loop(model, controls, record_every):
    data = mujoco.MjData(model)
    rows = []
    with HillMuscleCallbacks():
        for k in range(controls.shape[0]):
            if k % record_every == 0:
                rows.append(np.concatenate([[data.time], data.qpos, data.qvel, data.act]))
            data.ctrl[:] = controls[k]
            mujoco.mj_step(model, data)
    rows.append(np.concatenate([[data.time], data.qpos, data.qvel, data.act]))
    return np.array(rows), data


@pytest.mark.parametrize("scene, record_every", [("elbow", 1), ("elbow", 7), ("wrist", 3)])
def test_simulate_equals_a_step_loop(scene, record_every):
    if scene == "elbow":
        model = elbow_model()
    else:
        model = coupling.coupled_model("wrist", pad_stiffness_n_m=200.0)
    nstep = int(round(0.6 / model.opt.timestep)) + 5  # > two chunks, and a ragged end
    rng = np.random.default_rng(2)
    controls = np.repeat(rng.uniform(0.0, 0.6, (nstep // 50 + 1, model.nu)), 50, axis=0)[:nstep]
    expected, end = _loop(model, controls, record_every)
    rec = runner.simulate(model, controls, record_every=record_every)
    got = np.column_stack([rec.time_s, rec.qpos, rec.qvel, rec.act])
    assert rec.status == "ok" and rec.steps == nstep
    assert got.shape == expected.shape
    assert np.array_equal(got, expected)
    assert np.array_equal(rec.ctrl[:-1], controls[::record_every][:rec.ctrl.shape[0] - 1])
