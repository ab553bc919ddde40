"""Linear stability of the seed's elbow at an isometric equilibrium.

At angle 0 with no applied torque and both muscles at activation ``u`` the equilibrium is
``w1 = w2 = -stretch(u F_max)`` (isometric: ``v = 0``, ``F = u F_max``). The equations of
:mod:`experiments.references.elbow` are linearised there by central differences over the states
``[th, w, w1_f, w2_f, w1_e, w2_e]`` with activation held: activation's own poles, ``-1/tau``,
are real, stable and decoupled (``a' = (u - a) / tau`` depends on nothing else), and its
equation is not differentiable at equilibrium (different time constants up and down).

Two readings of the eigenvalues:

* ``max_real_part_1_s > 0``: the model's continuous equations are unstable at this
  co-contraction; a simulated oscillation that grows there is no integrator artefact. Those
  equations include the seed's velocity filter, a numerical device: the quartic tendon's 4 Hz
  growth is the filter's lag turning the Hill damping negative (``testbed run seed-map``).
* ``euler_max_timestep_s``: the largest step for which explicit Euler, ``x += h f(x)``, keeps
  the real (overdamped, muscle) eigenvalues inside its stability disc ``|1 + h lambda| < 1``,
  i.e. ``h < 2 / |lambda|``. MuJoCo advances user act states by explicit Euler under its Euler
  and implicit integrators, so past this step they grow a spurious oscillation at the Nyquist
  frequency (the sign flips every step). The joint's oscillatory modes are left out: MuJoCo
  integrates position and velocity semi-implicitly (symplectic Euler), for which the explicit
  disc does not apply. The estimate treats the modes as separate; the integrator study checks
  it.
"""

from __future__ import annotations

import numpy as np

from experiments.analysis.protocols import ElbowProtocol
from experiments.references.elbow import elbow_rhs
from humanarm.elbow import ElbowPreset
from humanarm.hill import force_length_factor
from humanarm.tendon import tendon_stretch

__all__ = ["elbow_jacobian", "linear_stability", "isometric_force_n", "static_stiffness"]

_STATES = [0, 1, 2, 3, 5, 6]   # th, w, w1_f, w2_f, w1_e, w2_e in the reference's state


def _check_seed_mechanisms(preset: ElbowPreset) -> None:
    if preset.muscle.actdim != 3:
        raise ValueError("linear_stability holds activation and covers the seed's mechanisms "
                         "only; for short-range stiffness and reflexes use "
                         "experiments.references.limb.LimbEquations.linearise")


def isometric_force_n(muscle, level: float) -> float:
    """Tendon force (N) of a muscle held at the reference posture at activation ``level``.

    ``level F_max`` without the force-length relation; with it the root of
    ``F = level F_max f_L(w1)`` with ``w1 = -stretch(F)`` (the fibre shortens by the tendon's
    stretch), unique because the right-hand side's value lies in ``[0, level F_max]``.
    """
    from scipy.optimize import brentq

    top = level * muscle.max_force_n
    if not muscle.force_length or top <= 0:
        return top
    g, p = muscle.gainprm(), muscle.dynprm()

    def gap(force):
        w1 = -float(tendon_stretch(force, muscle.tendon, muscle.tendon_k))
        return force - top * force_length_factor(w1, g[9], p[8])

    return float(brentq(gap, 0.0, top, xtol=1e-12, rtol=1e-14)) if gap(top) > 0 else top


def elbow_jacobian(preset: ElbowPreset, level: float, *, eps: float = 1e-7) -> np.ndarray:
    """6x6 Jacobian at the isometric equilibrium with both activations at ``level``."""
    _check_seed_mechanisms(preset)
    m = preset.muscle
    s = float(tendon_stretch(isometric_force_n(m, level), m.tendon, m.tendon_k))
    y0 = np.array([0.0, 0.0, -s, -s, level, -s, -s, level])
    rhs = elbow_rhs(preset, ElbowProtocol(cocontraction=(level,), torque_amplitude_nm=0.0))
    jac = np.empty((6, 6))
    for col, k in enumerate(_STATES):
        step = eps * max(1.0, abs(y0[k]))
        e = np.zeros(8)
        e[k] = step
        diff = (np.asarray(rhs(0.0, y0 + e, level)) - np.asarray(rhs(0.0, y0 - e, level)))
        jac[:, col] = diff[_STATES] / (2 * step)
    return jac


def linear_stability(preset: ElbowPreset, level: float) -> dict:
    """Eigenvalues and what they imply (module docstring), JSON-friendly."""
    ev = np.linalg.eigvals(elbow_jacobian(preset, level))
    ev = ev[np.argsort(-ev.real)]
    osc = ev[ev.imag > 1e-9]
    least = osc[np.argmax(osc.real)] if osc.size else None
    stable = bool(np.all(ev.real < 0))
    real = ev[np.abs(ev.imag) <= 1e-9].real
    euler = float(2.0 / np.max(-real)) if stable and real.size else None
    return {
        "eigenvalues_1_s": [[float(z.real), float(z.imag)] for z in ev],
        "max_real_part_1_s": float(ev.real.max()),
        "stable": stable,
        "oscillatory_mode_hz": None if least is None else float(abs(least.imag) / (2 * np.pi)),
        "oscillatory_mode_damping_ratio": None if least is None
        else float(-least.real / abs(least)),
        "euler_max_timestep_s": euler,
    }


def static_stiffness(preset: ElbowPreset, level: float) -> float:
    """Static (zero-frequency) joint stiffness ``1 / G(0)`` of the linearised elbow (N m/rad).

    ``G(s)`` is the transfer function from applied torque to angle at the isometric
    equilibrium. Without a force-length relation the isometric force does not depend on length,
    so this is the passive ``KP`` at every co-contraction; with it each muscle adds its
    force-length slope in series with its tendon (``tests/test_force_length.py`` checks the
    closed form).
    """
    jac = elbow_jacobian(preset, level)
    b = np.zeros(len(jac))
    b[1] = 1.0 / preset.inertia_kg_m2
    return float(1.0 / np.linalg.solve(-jac, b)[0])
