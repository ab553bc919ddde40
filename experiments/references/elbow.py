"""Reference solution of the seed's elbow: the same equations, integrated by scipy.

The state ``[th, w, act_f..., act_e...]`` obeys (seed, Figure 2 and Table 1)::

    J w' = T(t) - KP th - BP w + r (F_f - F_e)
    act' = muscle_act_dot(...)        per muscle, with L_mt = -r th (flexor), +r th (extensor)

With the seed's mechanisms only it is ``[th, w, w1_f, w2_f, a_f, w1_e, w2_e, a_e]``; with
short-range stiffness or reflexes each muscle's act block is longer, in the layout of
:func:`humanarm.muscle.muscle_act_layout` read from the compiled elbow model (the same order as
MuJoCo's ``data.act``), and follows :func:`humanarm.muscle.muscle_act_dot_state`.

integrated by ``scipy.integrate.solve_ivp`` at tight tolerance piece by piece between
the protocol's breakpoints, so the corners of the torque ramp and the co-contraction steps never
fall inside a step. This is the testbed's independent check of MuJoCo's integration, transmission
and callback plumbing; the muscle law itself is checked against the seed's equations in
``tests/humanarm/test_hill.py``.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from experiments.analysis.protocols import ElbowProtocol
from humanarm.catalog import MUSCLES
from humanarm.elbow import ElbowPreset, elbow_model
from humanarm.muscle import muscle_act_layout
from humanarm.muscle_law import (
    MUSCLE_ACTDIM,
    muscle_act_dot,
    muscle_act_dot_state,
    muscle_force,
    muscle_force_state,
)

__all__ = ["solve_piecewise", "elbow_reference", "elbow_rhs", "elbow_state_slices"]


def elbow_state_slices(preset: ElbowPreset) -> dict[str, slice]:
    """Each muscle's act block in the reference state (after ``th, w``), from the compiled
    model's act layout."""
    model = elbow_model(preset)
    out = {}
    for name in MUSCLES:
        idx = list(muscle_act_layout(model, name).values())
        out[name] = slice(2 + idx[0], 2 + idx[-1] + 1)
    return out


def elbow_rhs(preset: ElbowPreset, protocol: ElbowProtocol):
    """Right-hand side ``f(t, y, u)`` of the elbow ODE; ``u`` is the excitation of the piece."""
    g = preset.muscle.gainprm().tolist()
    p = preset.muscle.dynprm().tolist()
    r, inertia = preset.moment_arm_m, preset.inertia_kg_m2
    kp, bp = preset.stiffness_nm_rad, preset.damping_nms_rad
    if preset.muscle.actdim != MUSCLE_ACTDIM or preset.muscle.force_length:
        return _elbow_rhs_state(preset, protocol)

    def rhs(t, y, u):
        th, w = y[0], y[1]
        f_flex = muscle_force(g, p, y[2], y[3], y[4])
        f_ext = muscle_force(g, p, y[5], y[6], y[7])
        torque = float(protocol.torque(t))
        dw = (torque - kp * th - bp * w + r * (f_flex - f_ext)) / inertia
        flex = muscle_act_dot(g, p, -r * th, u, y[2], y[3], y[4])
        ext = muscle_act_dot(g, p, r * th, u, y[5], y[6], y[7])
        return [w, dw, *flex, *ext]

    return rhs


def _elbow_rhs_state(preset: ElbowPreset, protocol: ElbowProtocol):
    g = preset.muscle.gainprm().tolist()
    p = preset.muscle.dynprm().tolist()
    user = preset.muscle.userprm().tolist()
    r, inertia = preset.moment_arm_m, preset.inertia_kg_m2
    kp, bp = preset.stiffness_nm_rad, preset.damping_nms_rad
    flex, ext = (elbow_state_slices(preset)[m] for m in MUSCLES)

    def rhs(t, y, u):
        th, w = y[0], y[1]
        xf, xe = list(y[flex]), list(y[ext])
        f_flex = muscle_force_state(g, p, xf, -r * th)
        f_ext = muscle_force_state(g, p, xe, r * th)
        torque = float(protocol.torque(t))
        dw = (torque - kp * th - bp * w + r * (f_flex - f_ext)) / inertia
        out = np.empty(len(y))
        out[0], out[1] = w, dw
        out[flex] = muscle_act_dot_state(g, p, user, -r * th, -r * w, u, xf)
        out[ext] = muscle_act_dot_state(g, p, user, r * th, r * w, u, xe)
        return out

    return rhs


def elbow_reference(preset: ElbowPreset, protocol: ElbowProtocol, *, rtol: float = 1e-10,
                    atol: float = 1e-12, method: str = "DOP853", stop_s: float | None = None):
    """Solve from rest over the protocol; returns ``state(time_s) -> (n, 2 + na)`` (dense
    output; ``na = 6`` with the seed's mechanisms).

    Integrated piece by piece between the protocol's breakpoints. ``method`` is any
    ``solve_ivp`` method; the default DOP853 (explicit, order 8) is 5-10x faster than Radau here
    and agrees with it to 1e-9 rad on the linear tendon. Radau cannot integrate the quartic
    tendon: its Newton iteration needs ``d stretch / d F``, which is infinite at zero force
    (``stretch = (F / k)**(1/4)``) whenever a muscle's activation starts from zero.

    Raises
    ------
    RuntimeError
        If the integrator fails on a piece.
    """
    rhs = elbow_rhs(preset, protocol)
    stop_s = protocol.duration_s if stop_s is None else stop_s
    edges = np.unique(np.concatenate([[0.0], protocol.breakpoints(), [stop_s]]))
    # The excitation steps on piece boundaries: each piece holds its own value, also at t1.
    return solve_piecewise(
        rhs, edges[edges <= stop_s], np.zeros(2 + 2 * preset.muscle.actdim),
        args_for=lambda t0, t1: (float(protocol.excitation(0.5 * (t0 + t1))),),
        rtol=rtol, atol=atol, method=method)


def solve_piecewise(rhs, edges, y0, *, args_for=None, rtol: float = 1e-10, atol: float = 1e-12,
                    method: str = "DOP853"):
    """``solve_ivp`` from ``edges[0]`` to ``edges[-1]``, restarted at every edge.

    An input with a step or a corner inside a step ruins an adaptive integrator's error
    control; restarting at the input's breakpoints keeps every piece smooth. ``args_for(t0,
    t1)`` gives the extra arguments of ``rhs(t, y, *args)`` on each piece. Returns
    ``state(time_s) -> (n, len(y0))`` evaluating the pieces' dense output.

    Raises
    ------
    RuntimeError
        If the integrator fails on a piece.
    ValueError
        (from ``state``) for times outside ``[edges[0], edges[-1]]``.
    """
    edges = np.asarray(edges, dtype=float)
    pieces = []
    y = np.asarray(y0, dtype=float)
    for t0, t1 in zip(edges[:-1], edges[1:], strict=True):
        args = args_for(t0, t1) if args_for is not None else ()
        sol = solve_ivp(rhs, (t0, t1), y, method=method, rtol=rtol, atol=atol,
                        dense_output=True, args=args)
        if not sol.success:
            raise RuntimeError(f"reference integration failed on [{t0}, {t1}] s: {sol.message}")
        pieces.append(sol.sol)
        y = sol.y[:, -1]
    starts = edges[:-1]
    lo, hi = edges[0], edges[-1]

    def state(time_s) -> np.ndarray:
        time_s = np.atleast_1d(np.asarray(time_s, dtype=float))
        if time_s.min() < lo - 1e-9 or time_s.max() > hi + 1e-9:
            raise ValueError(f"times outside the reference's [{lo}, {hi}] s")
        which = np.clip(np.searchsorted(starts, time_s, side="right") - 1, 0, len(pieces) - 1)
        out = np.empty((time_s.size, y.size))
        for k in np.unique(which):
            sel = which == k
            out[sel] = pieces[k](time_s[sel]).T
        return out

    return state
