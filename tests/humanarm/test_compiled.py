"""The compiled (numba) muscle callbacks against the Python reference: bit-identical steps.

Both backends of :class:`humanarm.HillMuscleCallbacks` are stepped through the same random
excitations (inside and outside ``[0, 1]`` and ``ctrlrange``) from the same random act states,
for every muscle layout the testbed has (the seed's three states, with the exact act update,
with short-range stiffness, with the reflex chain, with all of them), every integrator, the
1-DOF limbs and the coupled PHANToM scene; trajectories must be equal to the last bit. The
struct offsets the compiled code reads through are checked against the bindings' own view of
models and data they were not found from.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import mujoco
import numpy as np
import pytest

from humanarm import ElbowPreset, HillMuscleCallbacks, compiled, elbow_model
from humanarm.limbs import default_preset, limb_model, with_mechanisms
from phantom import coupling

pytestmark = pytest.mark.skipif(not compiled.available(), reason="numba is not installed")

ALL_MECHANISMS = ("srs", "stretch", "gto")


def _trajectory(model, backend: str, steps: int, seed: int = 3) -> np.ndarray:
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    mujoco.mj_resetData(model, data)
    data.act[:] = rng.uniform(0.0, 0.02, model.na)
    rows = []
    with HillMuscleCallbacks(backend) as block:
        assert block.backend == backend
        for k in range(steps):
            if k % 20 == 0:
                data.ctrl[:] = rng.uniform(-0.3, 1.3, model.nu)
            mujoco.mj_step(model, data)
            rows.append(np.concatenate([data.qpos, data.qvel, data.act, data.act_dot,
                                        data.actuator_force]))
    return np.array(rows)


def _assert_bit_identical(model, steps: int = 400):
    python = _trajectory(model, "python", steps)
    fast = _trajectory(model, "compiled", steps)
    assert np.all(np.isfinite(python))
    assert np.any(python[:, model.nq + model.nv:] != 0.0)  # the muscles did act
    diff = np.flatnonzero(np.any(python != fast, axis=1))
    assert diff.size == 0, (f"first difference at step {diff[0]}: "
                            f"{np.max(np.abs(python[diff[0]] - fast[diff[0]])):.3g}")


@pytest.mark.parametrize("integrator", ["rk4", "euler", "implicitfast", "implicit"])
@pytest.mark.parametrize("tendon", ["linear", "quartic"])
def test_elbow_bit_identical(integrator, tendon):
    preset = ElbowPreset().with_muscle(tendon=tendon)
    if tendon == "quartic":
        from humanarm.tendon import quartic_k_matching

        preset = preset.with_muscle(tendon_k=quartic_k_matching(2000.0, 5000.0))
    _assert_bit_identical(elbow_model(preset, integrator=integrator))


@pytest.mark.parametrize("integrator", ["euler", "implicitfast"])
def test_exact_act_update_bit_identical(integrator):
    preset = ElbowPreset().with_muscle(act_update="exact", eccentric="intercept")
    _assert_bit_identical(elbow_model(preset, integrator=integrator, timestep_s=0.004))


@pytest.mark.parametrize("mechanisms", [("srs",), ("stretch",), ("gto",),
                                        ALL_MECHANISMS])
@pytest.mark.parametrize("limb", ["wrist", "finger"])
def test_limb_mechanisms_bit_identical(limb, mechanisms):
    preset = with_mechanisms(default_preset(limb), mechanisms)
    _assert_bit_identical(limb_model(limb, preset, integrator="rk4"))


def test_quartic_srs_bit_identical():
    """The quartic tendon with SRS takes the safeguarded Newton branch of the series solve."""
    preset = with_mechanisms(default_preset("wrist"), ALL_MECHANISMS)
    preset = preset.with_muscles(tendon="quartic", tendon_k=1e9)
    _assert_bit_identical(limb_model("wrist", preset, integrator="rk4"))


def test_coupled_phantom_scene_bit_identical():
    model = coupling.coupled_model("wrist", pad_stiffness_n_m=200.0)
    _assert_bit_identical(model, steps=600)


def _read(address: int, offset: int, dtype, n: int) -> np.ndarray:
    return np.frombuffer(ctypes.string_at(address + offset, n * np.dtype(dtype).itemsize),
                         dtype=dtype)


def test_struct_offsets_read_fields_of_other_models():
    """Offsets found from the probes point at the right fields of an unrelated model."""
    offsets = compiled.struct_offsets()
    model = coupling.coupled_model("finger", pad_stiffness_n_m=None)
    model.opt.timestep = 0.000321
    data = mujoco.MjData(model)
    data.ctrl[:] = np.arange(model.nu) + 0.5
    assert _read(model._address, offsets["m_timestep"], np.float64, 1)[0] == 0.000321
    assert (_read(model._address, offsets["m_nuser_actuator"], np.int32, 1)[0]
            == model.nuser_actuator)
    for name, dtype in (("actuator_gainprm", np.float64), ("actuator_actadr", np.int32),
                        ("actuator_ctrllimited", np.uint8)):
        pointer = int(_read(model._address, offsets[f"m_{name}"], np.uint64, 1)[0])
        assert pointer == getattr(model, name).ctypes.data
        assert getattr(model, name).dtype.itemsize == np.dtype(dtype).itemsize
    for name in ("ctrl", "act", "act_dot", "actuator_length", "actuator_velocity"):
        pointer = int(_read(data._address, offsets[f"d_{name}"], np.uint64, 1)[0])
        assert pointer == getattr(data, name).ctypes.data, name


def test_source_stamp_follows_the_law_and_mujoco(tmp_path, monkeypatch):
    """The compiled functions close over this stamp, which keys numba's on-disk cache: an edit
    of the law's source must change it (measured: the next process recompiles, 4.7 s, instead
    of loading the stale build, 0.8 s)."""
    from humanarm import hill

    stamp = compiled._source_stamp()
    assert stamp == compiled._source_stamp() != 0
    edited = tmp_path / "hill.py"
    edited.write_bytes(Path(hill.__file__).read_bytes() + b"# an edit\n")
    monkeypatch.setattr(hill, "__file__", str(edited))
    assert compiled._source_stamp() != stamp
    monkeypatch.undo()
    monkeypatch.setattr(compiled.mujoco, "__version__", "0.0.0")
    assert compiled._source_stamp() != stamp
