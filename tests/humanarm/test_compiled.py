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
import functools
from pathlib import Path

import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from humanarm import ElbowPreset, HillMuscleCallbacks, compiled, elbow_model, mjstruct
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


# --- the muscle glue over randomised layouts and parameters ----------------------------------

@functools.cache
def _layout_model(limb: str, mechanisms: tuple, tendon: str, integrator: str, exact: bool,
                  force_length: bool = False):
    preset = with_mechanisms(default_preset(limb), mechanisms)
    if force_length:
        preset = preset.with_muscles(force_length=True)
    if tendon == "quartic":
        preset = preset.with_muscles(tendon="quartic", tendon_k=1e9)
    if exact:
        preset = preset.with_muscles(act_update="exact")
    timestep = {"timestep_s": 0.004} if exact else {}
    return limb_model(limb, preset, integrator=integrator, **timestep)


@st.composite
def muscle_cases(draw):
    """A muscle layout, the force-length relation on or off, its reflex gains, ctrlranges
    (limited or not) and excitations."""
    limb = draw(st.sampled_from(["wrist", "finger"]))
    # force-length is implemented neither with SRS nor in the exact act update
    force_length = draw(st.booleans())
    exact = not force_length and draw(st.booleans()) and draw(st.booleans())
    mechanisms = () if exact else tuple(m for m in ALL_MECHANISMS
                                        if not (force_length and m == "srs")
                                        and draw(st.booleans()))
    tendon = "linear" if exact else draw(st.sampled_from(["linear", "quartic"]))
    integrator = draw(st.sampled_from(["euler", "implicitfast"] if exact
                                      else ["rk4", "euler", "implicitfast"]))
    model = _layout_model(limb, mechanisms, tendon, integrator, exact, force_length)
    gains = st.floats(1.0, 200.0).flatmap(lambda g: st.sampled_from([g, -g]))
    user = [[draw(gains), draw(gains), draw(st.floats(0.1, 3.0))] for _ in range(model.nu)]
    ranges = []
    for _ in range(model.nu):
        lo = draw(st.floats(-0.5, 0.6))
        ranges.append((draw(st.booleans()), lo, lo + draw(st.floats(0.05, 1.2))))
    seed = draw(st.integers(0, 2**16))
    return limb, mechanisms, tendon, integrator, exact, user, ranges, seed, force_length


def _configured(case):
    limb, mechanisms, tendon, integrator, exact, user, ranges, _, force_length = case
    model = _layout_model(limb, mechanisms, tendon, integrator, exact, force_length)
    if model.nuser_actuator >= 3:
        model.actuator_user[:, :3] = user
    for i, (limited, lo, hi) in enumerate(ranges):
        model.actuator_ctrllimited[i] = limited
        model.actuator_ctrlrange[i] = (lo, hi)
    return model


@settings(max_examples=24, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=muscle_cases())
def test_muscle_glue_bit_identical_over_random_layouts(case):
    """Every layout with random reflex gains (length, velocity, GTO), ctrlranges that clamp
    and excitations outside [0, 1]: the compiled callbacks step like the Python ones."""
    model = _configured(case)
    mechanisms, ranges = case[1], case[6]
    event(f"mechanisms: {'+'.join(mechanisms) or 'seed'}{' exact' if case[4] else ''}")
    event(f"force_length: {case[8]}")
    if any(limited for limited, _, _ in ranges):
        event("a ctrlrange clamps")
    steps = 240
    python = _trajectory(model, "python", steps, seed=case[7])
    fast = _trajectory(model, "compiled", steps, seed=case[7])
    assert np.all(np.isfinite(python))
    diff = np.flatnonzero(np.any(python != fast, axis=1))
    assert diff.size == 0, f"first difference at step {diff[0]}"


# --- struct offsets: MuJoCo's headers against a scan of the live structs --------------------

def _slots(address: int, nbytes: int, dtype) -> np.ndarray:
    return np.frombuffer(ctypes.string_at(address, nbytes), dtype=dtype)


_MODEL_ARRAYS = ("actuator_dyntype", "actuator_gaintype", "actuator_dynprm",
                 "actuator_gainprm", "actuator_actadr", "actuator_actnum",
                 "actuator_ctrllimited", "actuator_ctrlrange", "actuator_user")
_DATA_ARRAYS = ("ctrl", "act", "act_dot", "actuator_length", "actuator_velocity", "qpos",
                "qvel", "userdata")

_PROBE = """<mujoco><size nuser_actuator="{nuser}" nuserdata="{nuserdata}"/><worldbody>
<body><joint name="j"/><geom size="0.1" mass="1"/></body></worldbody><actuator>
<general joint="j" dyntype="user" gaintype="user" actdim="2" ctrllimited="true"
ctrlrange="0 1"/></actuator></mujoco>"""


def _slots(address: int, nbytes: int, dtype) -> np.ndarray:
    return np.frombuffer(ctypes.string_at(address, nbytes), dtype=dtype)


def _pointer_offsets(address: int, arrays: dict[str, np.ndarray], what: str) -> dict[str, int]:
    # The struct's pointer fields are 8-byte aligned; read 8 bytes at a time until all are
    # found, so nothing past the last one is read. MuJoCo lays its arrays out in field order,
    # so empty arrays just before a field share its address in a run of adjacent slots: the
    # field is the run's last slot. (The buffer's own start pointer, earlier in the struct,
    # may equal its first array's address; both read the same memory.)
    wanted = {int(a.ctypes.data): name for name, a in arrays.items()}
    if len(wanted) != len(arrays) or 0 in wanted:
        raise RuntimeError(f"{what}: probe arrays are empty or alias; cannot locate fields")
    found: dict[str, int] = {}
    offset, previous = 0, None
    while len(found) < len(wanted) or previous in wanted:
        if offset > 1 << 20:
            missing = sorted(set(arrays) - set(found))
            raise RuntimeError(f"{what}: fields {missing} not found in the first 1 MiB")
        value = int(_slots(address + offset, 8, np.uint64)[0])
        if previous in wanted and value != previous:
            previous = None
        if value in wanted:
            name = wanted[value]
            found[name], previous = offset, value
        offset += 8
    return found


def _scalar_offset(structs: list[tuple[int, float]], nbytes: int, dtype, what: str) -> int:
    """The one slot of ``dtype`` that holds each probe's value (``(address, value)`` pairs)."""
    match = None
    for address, value in structs:
        hit = _slots(address, nbytes, dtype) == value
        match = hit if match is None else match & hit
    where = np.flatnonzero(match)
    if where.size != 1:
        raise RuntimeError(f"{what}: {where.size} candidate slots, expected exactly one")
    return int(where[0]) * np.dtype(dtype).itemsize


def _scanned_offsets() -> dict[str, int]:
    """Byte offsets, in this process's MuJoCo, of the fields the compiled callbacks read.

    Keys: the model arrays ``m_<name>``, the data arrays ``d_<name>``, and the scalars
    ``m_nuser_actuator`` and ``m_nuserdata`` (int32), ``m_timestep`` (float64,
    ``opt.timestep``) and ``d_time`` (float64). :mod:`phantom.servo.compiled` reads through
    them too.
    """
    models = [mujoco.MjModel.from_xml_string(_PROBE.format(nuser=n, nuserdata=2 * n + 5))
              for n in (13, 17, 29)]
    datas = [mujoco.MjData(m) for m in models]
    m, d = models[0], datas[0]
    offsets = {f"m_{k}": v for k, v in _pointer_offsets(
        m._address, {n: getattr(m, n) for n in _MODEL_ARRAYS}, "mjModel").items()}
    offsets.update({f"d_{k}": v for k, v in _pointer_offsets(
        d._address, {n: getattr(d, n) for n in _DATA_ARRAYS}, "mjData").items()})
    # Scalars sit before the pointer block; search only there.
    head = min(v for k, v in offsets.items() if k.startswith("m_"))
    for model, step in zip(models, (1.2345678901e-4, 9.87654321e-4, 3.3e-3), strict=True):
        model.opt.timestep = step
    offsets["m_nuser_actuator"] = _scalar_offset(
        [(x._address, x.nuser_actuator) for x in models], head, np.int32,
        "mjModel.nuser_actuator")
    offsets["m_nuserdata"] = _scalar_offset(
        [(x._address, x.nuserdata) for x in models], head, np.int32, "mjModel.nuserdata")
    for data, t in zip(datas, (1.25e3, 7.5e2, 3.375e1), strict=True):
        data.time = t
    data_head = min(v for k, v in offsets.items() if k.startswith("d_"))
    offsets["d_time"] = _scalar_offset([(x._address, x.time) for x in datas], data_head,
                                       np.float64, "mjData.time")
    offsets["m_timestep"] = _scalar_offset(
        [(x._address, x.opt.timestep) for x in models], head, np.float64,
        "mjModel.opt.timestep")
    for model in models:  # each probe's value read back through its offset
        if (_slots(model._address + offsets["m_timestep"], 8, np.float64)[0]
                != model.opt.timestep):
            raise RuntimeError("mjModel.opt.timestep: offset does not read back")
    return offsets




def test_header_offsets_equal_a_scan_of_the_live_structs():
    """The offsets parsed from mjmodel.h / mjdata.h (what the callbacks use) are where the
    running MuJoCo keeps each field: found independently by scanning the structs' memory for
    the bindings' array addresses and for probe values of the scalars."""
    assert mjstruct.struct_offsets() == _scanned_offsets()


def _read(address: int, offset: int, dtype, n: int) -> np.ndarray:
    return np.frombuffer(ctypes.string_at(address + offset, n * np.dtype(dtype).itemsize),
                         dtype=dtype)


def test_struct_offsets_read_fields_of_other_models():
    """The header's offsets point at the right fields of a model and data they were not
    checked on, with the header's types (``mjtSize`` sizes are int64)."""
    offsets = mjstruct.struct_offsets()
    model = coupling.coupled_model("finger", pad_stiffness_n_m=None)
    model.opt.timestep = 0.000321
    data = mujoco.MjData(model)
    data.ctrl[:] = np.arange(model.nu) + 0.5
    data.time = 12.625
    assert _read(model._address, offsets["m_timestep"], np.float64, 1)[0] == 0.000321
    assert _read(data._address, offsets["d_time"], np.float64, 1)[0] == 12.625
    for name in ("nuser_actuator", "nuserdata"):
        assert _read(model._address, offsets[f"m_{name}"], np.int64, 1)[0] == getattr(model, name)
    for name, dtype in (("actuator_gainprm", np.float64), ("actuator_actadr", np.int32),
                        ("actuator_ctrllimited", np.uint8)):
        pointer = int(_read(model._address, offsets[f"m_{name}"], np.uint64, 1)[0])
        assert pointer == getattr(model, name).ctypes.data
        assert getattr(model, name).dtype.itemsize == np.dtype(dtype).itemsize
    for name in ("ctrl", "act", "act_dot", "actuator_length", "actuator_velocity", "qpos",
                 "qvel", "userdata"):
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
