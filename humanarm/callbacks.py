"""MuJoCo user-actuator callbacks that make testbed Hill muscles act.

MuJoCo's act callbacks are process-global, so :class:`HillMuscleCallbacks` is a context manager
that installs them for a block of stepping and puts back whatever was installed before::

    model = mujoco.MjModel.from_xml_path(path)     # compile first (see below)
    data = mujoco.MjData(model)
    with HillMuscleCallbacks():
        mujoco.mj_step(model, data)

Two backends compute the same law: ``"compiled"`` (the default) installs the numba ``cfunc``
callbacks of :mod:`humanarm.compiled`, built from the same source as the Python functions below
(the laws and the glue of :mod:`humanarm.muscle`) and bit-identical to them (speed:
``bench/bench.py``);
``"python"`` installs the functions below, the readable reference. The compiled callbacks
cannot chain to a *Python* callback installed before them, so when one is, the block falls
back to the Python backend (``HillMuscleCallbacks.backend`` tells which one is active).

Each callback is a pure function of ``(model, data, id)``: every parameter is read from the
compiled model (layout in :mod:`humanarm.muscle_law`). Actuators that are not testbed muscles are
left as MuJoCo treats them: handed to the callback installed before, or, when there was none,
given MuJoCo's own defaults (act_dot 0, gain 1, bias 0).

Compile trap (MuJoCo 4): while a Python act callback is installed, compiling any model fails
with "engine error: Python exception raised". Compile before entering the block; outside it the
process compiles and steps every other model exactly as if the testbed had never been imported.
(The compiled callbacks do not have the trap, but code that must also run on the Python
backend should not rely on that.)

With ``actdim > 1`` MuJoCo ignores the dyn callback's return value: the callback writes every
``act_dot`` entry of the muscle (three with the seed's mechanisms only, more with short-range
stiffness and reflexes: layout in :mod:`humanarm.muscle_law`). A three-state muscle is evaluated
by exactly the seed's arithmetic, so switching the new mechanisms off changes no bit.
In the ``"exact"`` act update (seed's mechanisms only) it writes ``(x_next - x) / h`` so that
MuJoCo's explicit-Euler act update lands on the exact zero-order-hold solution; that is only
meaningful for integrators that advance act by one Euler step (Euler, implicit, implicitfast).
"""

from __future__ import annotations

import importlib.util

import mujoco

from humanarm.muscle import is_testbed_muscle
from humanarm.muscle_law import muscle_act_dot_into, muscle_excitation, muscle_gain

__all__ = ["BACKENDS", "DEFAULT_BACKEND", "HillMuscleCallbacks", "muscle_act_dyn",
           "muscle_act_gain", "callbacks_installed"]

#: The implementations of the law: numba-compiled (default when numba imports) and Python.
BACKENDS = ("compiled", "python")
DEFAULT_BACKEND = "compiled" if importlib.util.find_spec("numba") else "python"


def muscle_act_dyn(model, data, i: int) -> float:
    """``mjcb_act_dyn`` for testbed muscle ``i``: writes ``act_dot[adr:adr+actdim]``
    (:func:`humanarm.muscle_law.muscle_act_dot_into` on the model's and data's values)."""
    adr = int(model.actuator_actadr[i])
    n = int(model.actuator_actnum[i])
    gainprm = model.actuator_gainprm[i].tolist()
    dynprm = model.actuator_dynprm[i].tolist()
    lower, upper = model.actuator_ctrlrange[i].tolist()
    u = muscle_excitation(float(data.ctrl[i]), model.actuator_ctrllimited[i], lower, upper)
    user = model.actuator_user[i].tolist() if dynprm[6] > 0.0 else (0.0, 0.0, 0.0)
    out = [0.0] * n
    muscle_act_dot_into(out, gainprm, dynprm, user, -float(data.actuator_length[i]),
                        -float(data.actuator_velocity[i]), u, data.act[adr:adr + n].tolist(),
                        float(model.opt.timestep))
    data.act_dot[adr:adr + n] = out
    return 0.0


def muscle_act_gain(model, data, i: int) -> float:
    """``mjcb_act_gain`` for testbed muscle ``i``: force per unit activation (N),
    :func:`humanarm.muscle.muscle_gain`.

    ``F_max max(f_hill(v), 0)``, plus the short-range spring ``k_srs clip(L_ce - r_s)`` when
    it is on (clipped at zero: a muscle pulls, it never pushes).
    """
    adr = int(model.actuator_actadr[i])
    n = int(model.actuator_actnum[i])
    return muscle_gain(model.actuator_gainprm[i].tolist(), model.actuator_dynprm[i].tolist(),
                       data.act[adr:adr + n].tolist(), -float(data.actuator_length[i]))


_MUJOCO_DEFAULT = {"dyn": 0.0, "gain": 1.0, "bias": 0.0}
_GETTERS = {"dyn": mujoco.get_mjcb_act_dyn, "gain": mujoco.get_mjcb_act_gain,
            "bias": mujoco.get_mjcb_act_bias}
_SETTERS = {"dyn": mujoco.set_mjcb_act_dyn, "gain": mujoco.set_mjcb_act_gain,
            "bias": mujoco.set_mjcb_act_bias}


def _dispatch(kind: str, own, previous):
    default = _MUJOCO_DEFAULT[kind]

    def callback(model, data, i):
        if own is not None and is_testbed_muscle(model, i):
            return own(model, data, i)
        if previous is not None:
            return previous(model, data, i)
        return default

    callback.__name__ = f"testbed_act_{kind}"
    return callback


class HillMuscleCallbacks:
    """Install the testbed's act callbacks for a ``with`` block; restore the previous ones after.

    Parameters
    ----------
    backend : {"compiled", "python"}
        Which implementation of the law to install (module docstring). ``"compiled"`` falls
        back to ``"python"`` when a Python act callback is already installed, so that
        actuators which are not testbed muscles still reach it.

    Re-entrant: nested blocks chain to the outer callbacks and restore them on exit.
    """

    def __init__(self, backend: str = DEFAULT_BACKEND):
        if backend not in BACKENDS:
            raise ValueError(f"backend={backend!r}: must be one of {', '.join(BACKENDS)}")
        self.requested = backend
        self.backend: str | None = None
        self._previous: dict | None = None

    def __enter__(self) -> HillMuscleCallbacks:
        if self._previous is not None:
            raise RuntimeError("HillMuscleCallbacks is already active; use a new instance")
        self._previous = {kind: get() for kind, get in _GETTERS.items()}
        # The testbed's muscles have no user bias; mjcb_act_bias is left untouched.
        if self.requested == "compiled" and self._compiled_can_chain():
            from humanarm import compiled  # numba loads on first use only

            dyn, gain = compiled.compiled_callbacks()
            mujoco.set_mjcb_act_dyn(dyn.ctypes)
            mujoco.set_mjcb_act_gain(gain.ctypes)
            self.backend = "compiled"
            return self
        own = {"dyn": muscle_act_dyn, "gain": muscle_act_gain}
        for kind in own:
            _SETTERS[kind](_dispatch(kind, own[kind], self._previous[kind]))
        self.backend = "python"
        return self

    def _compiled_can_chain(self) -> bool:
        """No previous dyn/gain callback, or only the compiled ones themselves."""
        from humanarm import compiled

        if not compiled.available():
            return False
        mine = compiled.compiled_callbacks()
        return all(self._previous[kind] in (None, own.ctypes)
                   for kind, own in zip(("dyn", "gain"), mine, strict=True))

    def __exit__(self, *exc) -> None:
        for kind, set_ in _SETTERS.items():
            set_(self._previous[kind])
        self._previous = None
        self.backend = None


def callbacks_installed() -> bool:
    """Whether any Python or native act callback is installed in this process."""
    return any(get() is not None for get in _GETTERS.values())
