"""Compiled (numba ``cfunc``) act callbacks of the testbed's Hill muscles.

The Python callbacks of :mod:`humanarm.callbacks` cost a trip through the interpreter per
muscle per call, several times a step under RK4. This module compiles *the same source* (the
scalar laws of :mod:`humanarm.hill`, :mod:`humanarm.tendon`, :mod:`humanarm.dynamics` and
:mod:`humanarm.muscle`, registered with :func:`numba.extending.register_jitable`, so they stay
plain Python when called from Python) into two C functions with MuJoCo's ``mjfAct``
signature, ``mjtNum f(const mjModel* m, const mjData* d, int id)``, and installs them with
``mujoco.set_mjcb_act_dyn`` / ``set_mjcb_act_gain``. The Python implementation stays the
reference: ``tests/test_compiled.py`` steps every muscle layout with both and requires
bit-identical trajectories.

Reading the model from C
------------------------
A compiled callback gets raw ``mjModel*`` and ``mjData*``. Like the Python callbacks it reads
every parameter from the compiled model, so one pair of C functions serves every model in the
process. It needs the byte offsets of a few fields inside MuJoCo's ``mjModel`` and ``mjData``
structs; rather than hard-coding a header's layout, :func:`struct_offsets` finds them once per
process from the running MuJoCo: an array field's offset is where the struct holds the address
of the array the bindings expose (``model.actuator_gainprm.ctypes.data``), and a scalar's is
the one slot that follows the value across probe models (``nuser_actuator``,
``opt.timestep``). The search reads the struct only below the last field it looks for and
fails loudly if a field is not found exactly once.

The callbacks reproduce the dispatch of :class:`humanarm.callbacks.HillMuscleCallbacks`:
testbed muscles (:func:`humanarm.muscle.is_testbed_muscle`, the same tests, in C) get the
law; any other user actuator gets MuJoCo's defaults (act_dot 0, gain 1). Chaining to a
*Python* callback installed before cannot happen from C; ``HillMuscleCallbacks`` falls back to
the Python path in that case (and says so in its docstring).

The first use in a process compiles the functions (about 5 s; numba caches them on disk
beside this file, or in ``NUMBA_CACHE_DIR``, so later processes load them in well under a
second).
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
from pathlib import Path

import mujoco
import numpy as np

from humanarm import dynamics, hill, muscle, tendon

__all__ = ["available", "struct_offsets", "compiled_callbacks"]

try:
    import numba
    from numba import types
    from numba.core import cgutils
    from numba.extending import intrinsic, register_jitable
except ImportError:  # pragma: no cover - numba is a dependency; keep the Python path usable
    numba = None


def available() -> bool:
    """Whether numba is importable (the compiled callbacks can be built)."""
    return numba is not None


# --- where the fields are --------------------------------------------------------------------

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


@functools.cache
def struct_offsets() -> dict[str, int]:
    """Byte offsets, in this process's MuJoCo, of the fields the compiled callbacks read.

    Keys: the model arrays ``m_<name>``, the data arrays ``d_<name>``, and the scalars
    ``m_nuser_actuator`` and ``m_nuserdata`` (int32), ``m_timestep`` (float64,
    ``opt.timestep``) and ``d_time`` (float64). :mod:`phantom.compiled_servo` reads through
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


# --- the compiled functions ------------------------------------------------------------------

# Positions of the offsets in the tuple the compiled functions close over.
_FIELDS = ("m_actuator_dyntype", "m_actuator_gaintype", "m_actuator_dynprm",
           "m_actuator_gainprm", "m_actuator_actadr", "m_actuator_actnum",
           "m_actuator_ctrllimited", "m_actuator_ctrlrange", "m_actuator_user",
           "m_nuser_actuator", "m_timestep", "d_ctrl", "d_act", "d_act_dot",
           "d_actuator_length", "d_actuator_velocity")
(_DYNTYPE, _GAINTYPE, _DYNPRM, _GAINPRM, _ACTADR, _ACTNUM, _CTRLLIMITED, _CTRLRANGE, _USER,
 _NUSER, _TIMESTEP, _CTRL, _ACT, _ACT_DOT, _LENGTH, _VELOCITY) = range(len(_FIELDS))
_NDYN, _NGAIN = int(mujoco.mjNDYN), int(mujoco.mjNGAIN)
_DYN_USER, _GAIN_USER = int(mujoco.mjtDyn.mjDYN_USER), int(mujoco.mjtGain.mjGAIN_USER)
_LAW_MODULES = ("hill", "tendon", "dynamics", "muscle")


def _register_laws() -> None:
    """Make the reference's scalar laws callable from numba code (they stay plain Python)."""
    for module, names in (
            (hill, ("hill_factor", "force_length_factor")),
            (tendon, ("tendon_stretch_scalar",)),
            (dynamics, ("filter_derivative", "filter_velocity", "filter_exact_step",
                        "activation_time_constant", "activation_derivative",
                        "activation_exact_step")),
            (muscle, ("muscle_force", "_contractile_length", "muscle_act_dot",
                      "muscle_act_exact", "_clip", "_hill_gain", "srs_contractile_length",
                      "muscle_gain_state", "muscle_act_dot_state", "fl_contractile_length",
                      "uses_state_law"))):
        for name in names:
            register_jitable(getattr(module, name))


def _source_stamp() -> int:
    """A hash of the law's sources and of MuJoCo's version.

    The compiled functions close over it, so numba's on-disk cache (which by itself only
    watches this file) recompiles whenever the reference law or MuJoCo changes.
    """
    digest = hashlib.sha256(mujoco.__version__.encode())
    for name in _LAW_MODULES:
        digest.update(Path(globals()[name].__file__).read_bytes())
    return int.from_bytes(digest.digest()[:7], "little")


if numba is not None:
    @intrinsic
    def _as_pointer(typingctx, address):
        """``(void*) address`` for an integer address."""
        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], cgutils.voidptr_t)
        return types.voidptr(address), codegen

    @numba.njit(inline="always")
    def _scalar(struct, offset, dtype):
        return numba.carray(_as_pointer(struct + offset), 1, dtype)[0]

    @numba.njit(inline="always")
    def _array(struct, offset, n, dtype):
        """The first ``n`` entries of the array a struct's pointer field at ``offset`` holds."""
        return numba.carray(_as_pointer(_scalar(struct, offset, np.int64)), n, dtype)

    @numba.njit(inline="always")
    def _rows(o, m, i):
        gainprm = _array(m, o[_GAINPRM], _NGAIN * (i + 1), np.float64)[_NGAIN * i:]
        dynprm = _array(m, o[_DYNPRM], _NDYN * (i + 1), np.float64)[_NDYN * i:]
        return gainprm, dynprm

    @numba.njit(inline="always")
    def _is_muscle(o, m, i, gainprm, dynprm):
        """:func:`humanarm.muscle.is_testbed_muscle`, read through the struct."""
        if not (dynprm[9] == muscle.MUSCLE_TAG
                and _array(m, o[_DYNTYPE], i + 1, np.int32)[i] == _DYN_USER
                and _array(m, o[_GAINTYPE], i + 1, np.int32)[i] == _GAIN_USER):
            return False
        lags = dynprm[6]
        if lags != 0.0 and not (lags == np.floor(lags) and lags > 0 and _scalar(
                m, o[_NUSER], np.int32) >= muscle.MUSCLE_NUSER):
            return False
        srs = 1 if gainprm[5] > 0.0 else 0
        return _array(m, o[_ACTNUM], i + 1, np.int32)[i] == muscle.MUSCLE_ACTDIM + srs + int(lags)

    @numba.njit(inline="always")
    def _act(o, m, d, i, which):
        adr = _array(m, o[_ACTADR], i + 1, np.int32)[i]
        n = _array(m, o[_ACTNUM], i + 1, np.int32)[i]
        return _array(d, o[which], adr + n, np.float64)[adr:adr + n]

    @numba.njit(inline="always")
    def _excitation(o, m, d, i):
        """``ctrl`` clamped as MuJoCo would, and to [0, 1] (``callbacks._excitation``)."""
        u = _array(d, o[_CTRL], i + 1, np.float64)[i]
        if _array(m, o[_CTRLLIMITED], i + 1, np.uint8)[i]:
            lo_hi = _array(m, o[_CTRLRANGE], 2 * (i + 1), np.float64)
            u = min(max(u, lo_hi[2 * i]), lo_hi[2 * i + 1])
        return min(max(u, 0.0), 1.0)

    @numba.njit(inline="always")
    def _act_dyn(o, m, d, i):
        """``callbacks.muscle_act_dyn`` behind the dispatch, on raw pointers."""
        gainprm, dynprm = _rows(o, m, i)
        if not _is_muscle(o, m, i, gainprm, dynprm):
            return 0.0
        x = _act(o, m, d, i, _ACT)
        out = _act(o, m, d, i, _ACT_DOT)
        length_mt = -_array(d, o[_LENGTH], i + 1, np.float64)[i]
        u = _excitation(o, m, d, i)
        if muscle.uses_state_law(gainprm, dynprm, x.size):
            user = np.zeros(3)
            if dynprm[6] > 0.0:
                nuser = _scalar(m, o[_NUSER], np.int32)
                src = _array(m, o[_USER], nuser * (i + 1), np.float64)
                for k in range(3):
                    user[k] = src[nuser * i + k]
            velocity_mt = -_array(d, o[_VELOCITY], i + 1, np.float64)[i]
            dx = muscle.muscle_act_dot_state(gainprm, dynprm, user, length_mt, velocity_mt,
                                             u, x)
            for k in range(x.size):
                out[k] = dx[k]
            return 0.0
        w1, w2, a = x[0], x[1], x[2]
        if dynprm[5] == 1.0:
            h = _scalar(m, o[_TIMESTEP], np.float64)
            n1, n2, na = muscle.muscle_act_exact(gainprm, dynprm, length_mt, u, w1, w2, a, h)
            out[0], out[1], out[2] = (n1 - w1) / h, (n2 - w2) / h, (na - a) / h
        else:
            out[0], out[1], out[2] = muscle.muscle_act_dot(gainprm, dynprm, length_mt, u, w1,
                                                           w2, a)
        return 0.0

    @numba.njit(inline="always")
    def _act_gain(o, m, d, i):
        """``callbacks.muscle_act_gain`` behind the dispatch (MuJoCo's default gain 1)."""
        gainprm, dynprm = _rows(o, m, i)
        if not _is_muscle(o, m, i, gainprm, dynprm):
            return 1.0
        x = _act(o, m, d, i, _ACT)
        if muscle.uses_state_law(gainprm, dynprm, x.size):
            length_mt = -_array(d, o[_LENGTH], i + 1, np.float64)[i]
            return muscle.muscle_gain_state(gainprm, dynprm, x, length_mt)
        return muscle.muscle_force(gainprm, dynprm, x[0], x[1], 1.0)


@functools.cache
def compiled_callbacks():
    """``(act_dyn, act_gain)``: the compiled callbacks as numba ``CFunc`` objects.

    Install them through :class:`humanarm.callbacks.HillMuscleCallbacks` (which also restores
    the previous callbacks), or by hand with ``mujoco.set_mjcb_act_dyn(act_dyn.ctypes)``.
    """
    if numba is None:
        raise RuntimeError("numba is not installed: the compiled muscle callbacks need it "
                           "(pip install numba), or use HillMuscleCallbacks(backend='python')")
    _register_laws()
    offsets = struct_offsets()
    o = tuple(offsets[name] for name in _FIELDS)
    stamp = _source_stamp()
    sig = types.float64(types.int64, types.int64, types.int32)

    # ``m`` and ``d`` arrive as integers: MuJoCo passes pointers, which the x86-64 and
    # AArch64 calling conventions pass exactly like 64-bit integers.
    @numba.cfunc(sig, cache=True, error_model="numpy")
    def act_dyn(m, d, i):
        if stamp == 0:  # never; makes the stamp part of the cache key
            return 0.0
        return _act_dyn(o, m, d, i)

    @numba.cfunc(sig, cache=True, error_model="numpy")
    def act_gain(m, d, i):
        if stamp == 0:
            return 1.0
        return _act_gain(o, m, d, i)

    return act_dyn, act_gain
