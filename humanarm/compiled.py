"""Compiled (numba ``cfunc``) act callbacks of the testbed's Hill muscles.

The Python callbacks of :mod:`humanarm.callbacks` cost a trip through the interpreter per
muscle per call, several times a step under RK4. This module compiles *the same source* (the
scalar laws of :mod:`humanarm.hill`, :mod:`humanarm.tendon`, :mod:`humanarm.dynamics` and
:mod:`humanarm.muscle_law`, down to the callbacks' glue ``muscle_excitation``,
``muscle_act_dot_into``, ``muscle_gain`` and ``is_testbed_muscle_row``, registered with
:func:`numba.extending.register_jitable`, so they stay plain Python when called from Python)
into two C functions with MuJoCo's ``mjfAct`` signature, ``mjtNum f(const mjModel* m, const
mjData* d, int id)``, installed with ``mujoco.set_mjcb_act_dyn`` / ``set_mjcb_act_gain``. What
is left here is reading the values from the raw structs; the Python callbacks read the same
values through the bindings. ``tests/humanarm/test_compiled.py`` steps every muscle layout with both
and requires bit-identical trajectories.

A compiled callback reads every parameter from the compiled model, so one pair of C functions
serves every model in the process; the fields' byte offsets come from MuJoCo's own headers
(:func:`humanarm.mjstruct.struct_offsets`). Testbed muscles get the law; any other user
actuator gets MuJoCo's defaults (act_dot 0, gain 1). Chaining to a *Python* callback
installed before cannot happen from C; ``HillMuscleCallbacks`` falls back to the Python path
in that case.

The first use in a process compiles the functions; numba caches them on disk beside this file
(or in ``NUMBA_CACHE_DIR``), keyed by a hash of the laws' sources and MuJoCo's version
(:func:`_source_stamp`), so later processes load them. See docs/design.md ("compiled
callbacks").
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import mujoco
import numpy as np

from humanarm import dynamics, hill, muscle_law, tendon
from humanarm.mjstruct import struct_offsets

__all__ = ["available", "compiled_callbacks"]

try:
    import numba
    from numba import types
    from numba.extending import register_jitable

    from humanarm.mjstruct import read_array, read_scalar
except ImportError:  # pragma: no cover - numba is a dependency; keep the Python path usable
    numba = None


def available() -> bool:
    """Whether numba is importable (the compiled callbacks can be built)."""
    return numba is not None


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
_LAW_MODULES = ("hill", "tendon", "dynamics", "muscle_law")


def _register_laws() -> None:
    """Make the reference's scalar laws callable from numba code (they stay plain Python)."""
    for module, names in (
            (hill, ("hill_factor", "force_length_factor")),
            (tendon, ("tendon_stretch_scalar",)),
            (dynamics, ("filter_derivative", "filter_velocity", "filter_exact_step",
                        "activation_time_constant", "activation_derivative",
                        "activation_exact_step")),
            (muscle_law, ("muscle_force", "_contractile_length", "muscle_act_dot",
                      "muscle_act_exact", "_clip", "_hill_gain", "srs_contractile_length",
                      "muscle_gain_state", "muscle_act_dot_state", "is_testbed_muscle_row",
                      "muscle_excitation", "muscle_act_dot_into", "muscle_gain",
                      "fl_contractile_length", "uses_state_law"))):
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
    @numba.njit(inline="always")
    def _rows(o, m, i):
        gainprm = read_array(m, o[_GAINPRM], _NGAIN * (i + 1), np.float64)[_NGAIN * i:]
        dynprm = read_array(m, o[_DYNPRM], _NDYN * (i + 1), np.float64)[_NDYN * i:]
        return gainprm, dynprm

    @numba.njit(inline="always")
    def _is_muscle(o, m, i, gainprm, dynprm):
        return muscle_law.is_testbed_muscle_row(
            read_array(m, o[_DYNTYPE], i + 1, np.int32)[i],
            read_array(m, o[_GAINTYPE], i + 1, np.int32)[i], gainprm, dynprm,
            read_array(m, o[_ACTNUM], i + 1, np.int32)[i],
            read_scalar(m, o[_NUSER], np.int64))

    @numba.njit(inline="always")
    def _act(o, m, d, i, which):
        adr = read_array(m, o[_ACTADR], i + 1, np.int32)[i]
        n = read_array(m, o[_ACTNUM], i + 1, np.int32)[i]
        return read_array(d, o[which], adr + n, np.float64)[adr:adr + n]

    @numba.njit(inline="always")
    def _act_dyn(o, m, d, i):
        """``callbacks.muscle_act_dyn`` behind the dispatch, on raw pointers."""
        gainprm, dynprm = _rows(o, m, i)
        if not _is_muscle(o, m, i, gainprm, dynprm):
            return 0.0
        lo_hi = read_array(m, o[_CTRLRANGE], 2 * (i + 1), np.float64)
        u = muscle_law.muscle_excitation(read_array(d, o[_CTRL], i + 1, np.float64)[i],
                                     read_array(m, o[_CTRLLIMITED], i + 1, np.uint8)[i],
                                     lo_hi[2 * i], lo_hi[2 * i + 1])
        user = np.zeros(3)
        if dynprm[6] > 0.0:
            nuser = read_scalar(m, o[_NUSER], np.int64)
            src = read_array(m, o[_USER], nuser * (i + 1), np.float64)
            for k in range(3):
                user[k] = src[nuser * i + k]
        muscle_law.muscle_act_dot_into(
            _act(o, m, d, i, _ACT_DOT), gainprm, dynprm, user,
            -read_array(d, o[_LENGTH], i + 1, np.float64)[i],
            -read_array(d, o[_VELOCITY], i + 1, np.float64)[i], u, _act(o, m, d, i, _ACT),
            read_scalar(m, o[_TIMESTEP], np.float64))
        return 0.0

    @numba.njit(inline="always")
    def _act_gain(o, m, d, i):
        """``callbacks.muscle_act_gain`` behind the dispatch (MuJoCo's default gain 1)."""
        gainprm, dynprm = _rows(o, m, i)
        if not _is_muscle(o, m, i, gainprm, dynprm):
            return 1.0
        return muscle_law.muscle_gain(gainprm, dynprm, _act(o, m, d, i, _ACT),
                                  -read_array(d, o[_LENGTH], i + 1, np.float64)[i])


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
