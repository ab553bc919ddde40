"""The testbed's Hill muscle law: pure functions of a muscle's parameters and act states.

Both routes call these functions: the Python callbacks (:mod:`humanarm.callbacks`) directly, and
the compiled ones (:mod:`humanarm.compiled`) through numba, which compiles each of them
(``register_jitable``). The parameters are the rows ``gainprm``, ``dynprm`` and ``user`` of a
compiled model, laid out as :mod:`humanarm.muscle` says; ``L_mt`` is the muscle-tendon
lengthening from the reference posture (``-actuator_length``).

Mechanisms, each switchable from :class:`humanarm.muscle.HillMuscle` and stored in the compiled
model:

(a) the seed's Hill damping and series tendon (always on)::

        v     = pole (w1 - w2)                       filtered contraction velocity
        F     = a G(x)                               tendon force, G the gain below
        G     = F_max max(f_hill(v), 0)              (+ the SRS term when (b) is on)
        L_ce  = L_mt - stretch(F)                    contractile length behind the tendon
        w1'   = pole (L_ce - w1),  w2' = pole (w1 - w2)
        a'    = (u_tot - a) / tau(u_tot, a)          u_tot = u with (c) off

(b) short-range stiffness (``srs``): a spring in parallel with the contractile element whose
    stiffness is proportional to activation, ``k_srs = gamma F_max / L0`` at ``a = 1``
    (Cui et al. 2008 report SRS = gamma F / L0 with gamma about 23), stretched from a slowly
    adapting reference length ``r_s`` and yielding beyond ``+-delta``::

        e      = L_ce - r_s,      y = clip(e, -delta, delta)
        G      = max(F_max max(f_hill(v), 0) + k_srs y, 0)
        F      = a G,   L_ce = L_mt - stretch(F)          (solved together, see below)
        r_s'   = y / tau_adapt + (e - y) / tau_slip

    The spring is in series with the tendon, so ``F`` and ``L_ce`` depend on each other. The
    loop is not left to the integrator, and not broken by a lag (a lagged spring is a negative
    damping, docs/design.md section 3.3). Instead the two springs in series are solved
    exactly inside the pure force function,
    :func:`srs_contractile_length`: ``F - max(a G_hill + a k_srs clip(L_mt - stretch(F) - r_s),
    0)`` is strictly increasing in ``F``, so the root is unique; it is in closed form for the
    linear tendon (piecewise linear) and found by safeguarded Newton for the quartic one. The
    force is then a function of the act states and ``L_mt`` only: no algebraic loop reaches
    MuJoCo or the reference integrators. The reference ``r_s`` follows the length slowly
    (``tau_adapt``, about a second: stiffness is short-range, it holds no posture) and is
    dragged along beyond the yield, where the bonds slip (``tau_slip``, a few ms): the force
    then stays at ``a k_srs delta`` above the Hill force while the stretch goes on, and
    relaxes once it stops. Seen through the tendon, the short-range force relaxes with
    ``tau_adapt (1 + a k_srs / k_t)``.

(c) reflexes (``stretch_reflex``, ``gto``) with a neural delay. The neural signal::

        s = u (g_len L_mt + g_vel L_mt') - g_gto F / F_max

    (stretch reflex: excitation added in proportion to the lengthening of the muscle-tendon
    unit from the reference posture, as the spindles signal it under alpha-gamma
    co-activation, with a gain that scales with the background excitation ``u``, the
    automatic gain scaling of Marsden et al. 1976 and Matthews 1986, so that a relaxed muscle
    has no tonic stretch reflex; Golgi tendon organ: inhibition in proportion to the tendon
    force) passes through ``n`` first-order lags of ``tau_d / n`` each, and the excitation
    becomes ``u_tot = clip(u + z_n, 0, 1)``::

        z_1' = (s - z_1) n / tau_d,   z_k' = (z_(k-1) - z_k) n / tau_d

    The chain's impulse response is the Erlang density of mean ``tau_d``: a delay of
    ``tau_d`` on average, with phase ``-n atan(w tau_d / n)`` against a pure delay's
    ``-w tau_d``. ``n = 4`` (the default) is within 2 % in phase and 12 % in gain of a pure
    delay up to ``w tau_d = 1`` (5 Hz at 30 ms) and keeps the chain's poles (``n / tau_d``,
    133 1/s at 30 ms) slow enough for explicit Euler at 1 ms. One chain carries both reflexes:
    the lags are linear, so the delayed sum is the sum of the delayed signals.

(d) an active force-length relation (``force_length``), off in the seed's configuration:
    the Hill gain is multiplied by Thelen's (2003) Gaussian
    (:func:`humanarm.hill.force_length_factor`) of the contractile length itself,
    ``l = l_ref + L_ce / L0``::

        F = a G_hill f_L(L_ce),     L_ce = L_mt - stretch(F)       (solved together)

    As with SRS the loop through the tendon is solved exactly inside the pure force function
    (:func:`fl_contractile_length`), not lagged (docs/design.md section 3.3). ``F - a G f_L(L_mt
    - stretch(F))`` is increasing in ``F`` on the ascending limb, where the root is unique; a
    bracketing Newton-bisection finds it. Without the relation the model's force at rest does
    not depend on length, so its static stiffness is the passive KP at every co-contraction;
    with it, on the ascending limb (``l_ref < 1``), each muscle adds its force-length slope ``a
    F_max f_L'(l) / L0`` in series with its tendon. Not combined with SRS.

State, in ``act`` (MuJoCo multiplies the gain by the *last* act element, so every extra state
goes before activation)::

    act = [w1, w2, (r_s), (z_1 .. z_n), a]

``()`` parts exist only when their mechanism is on; with all of them off ``act = [w1, w2, a]``
and the law and its arithmetic are exactly the seed's. :func:`act_layout` gives the offsets
from the parameters, :func:`humanarm.muscle.muscle_act_layout` the indices into ``data.act``
from a compiled model.
"""

from __future__ import annotations

import math

import mujoco

from humanarm.dynamics import (
    activation_derivative,
    activation_exact_step,
    filter_derivative,
    filter_exact_step,
    filter_velocity,
)
from humanarm.hill import force_length_factor, hill_factor
from humanarm.tendon import tendon_stretch_scalar

__all__ = [
    "MUSCLE_TAG",
    "MUSCLE_ACTDIM",
    "MUSCLE_NUSER",
    "muscle_force",
    "muscle_act_dot",
    "muscle_act_exact",
    "muscle_gain_state",
    "srs_contractile_length",
    "fl_contractile_length",
    "muscle_force_state",
    "muscle_act_dot_state",
    "is_testbed_muscle_row",
    "muscle_excitation",
    "muscle_act_dot_into",
    "muscle_gain",
    "act_layout",
    "muscle_actdim",
    "uses_state_law",
]

#: Value of ``actuator_dynprm[9]`` that marks a testbed Hill muscle.
MUSCLE_TAG = 4817.0
#: Act states of a muscle with every optional mechanism off: two filter states and activation.
MUSCLE_ACTDIM = 3
#: ``user`` entries a muscle with reflexes reads (``nuser_actuator`` must be at least this).
MUSCLE_NUSER = 3


# --- the seed's three-state muscle (all optional mechanisms off) --------------------------------

def muscle_force(gainprm, dynprm, w1: float, w2: float, a: float) -> float:
    """Tendon force (N) from the muscle's act states; ``gainprm * a`` in MuJoCo's terms."""
    v = filter_velocity(w1, w2, dynprm[0])
    f = hill_factor(v, gainprm[1], gainprm[2], gainprm[3], int(gainprm[4]))
    return gainprm[0] * a * max(f, 0.0)


def _contractile_length(gainprm, dynprm, length_mt, w1, w2, a):
    force = muscle_force(gainprm, dynprm, w1, w2, a)
    return length_mt - tendon_stretch_scalar(force, int(dynprm[3]), dynprm[4])


def muscle_act_dot(gainprm, dynprm, length_mt: float, u: float, w1: float, w2: float, a: float):
    """Time derivative ``(w1', w2', a')`` of the act states (continuous dynamics)."""
    l_ce = _contractile_length(gainprm, dynprm, length_mt, w1, w2, a)
    dw1, dw2 = filter_derivative(w1, w2, l_ce, dynprm[0])
    return dw1, dw2, activation_derivative(u, a, dynprm[1], dynprm[2])


def muscle_act_exact(gainprm, dynprm, length_mt, u, w1, w2, a, h: float):
    """Act states after ``h`` seconds with ``L_ce`` and ``u`` held (exact zero-order hold)."""
    l_ce = _contractile_length(gainprm, dynprm, length_mt, w1, w2, a)
    n1, n2 = filter_exact_step(w1, w2, l_ce, dynprm[0], h)
    return n1, n2, activation_exact_step(u, a, dynprm[1], dynprm[2], h)


# --- any muscle: the act vector as a whole ------------------------------------------------------

def act_layout(gainprm, dynprm) -> dict[str, int]:
    """Offsets of a muscle's act states from its parameters: name -> offset from ``actadr``.

    Names: ``w1``, ``w2``, (``srs_reference``), (``reflex_1`` .. ``reflex_n``),
    ``activation`` (always last).
    """
    names = ["w1", "w2"]
    if gainprm[5] > 0.0:
        names.append("srs_reference")
    names += [f"reflex_{k + 1}" for k in range(int(dynprm[6]))]
    names.append("activation")
    return {name: k for k, name in enumerate(names)}


def uses_state_law(gainprm, dynprm, actnum: int) -> bool:
    """Whether a muscle needs the general law (:func:`muscle_gain_state`,
    :func:`muscle_act_dot_state`) rather than the seed's three-state arithmetic: more act
    states than three, or the force-length relation on (``gainprm[9] > 0``)."""
    return actnum != MUSCLE_ACTDIM or gainprm[9] > 0.0


def muscle_actdim(gainprm, dynprm) -> int:
    """Number of act states the parameters call for."""
    return MUSCLE_ACTDIM + (1 if gainprm[5] > 0.0 else 0) + int(dynprm[6])


def _clip(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


def _hill_gain(gainprm, dynprm, x) -> float:
    v = filter_velocity(x[0], x[1], dynprm[0])
    f = hill_factor(v, gainprm[1], gainprm[2], gainprm[3], int(gainprm[4]))
    return gainprm[0] * max(f, 0.0)


def srs_contractile_length(gainprm, dynprm, hill_gain: float, a: float, length_mt: float,
                           reference: float) -> float:
    """Contractile length ``L_ce`` where the tendon and the SRS-and-Hill element carry one force.

    Solves ``F = max(a G_hill + a k clip(L_ce - r, -delta, delta), 0)`` with
    ``L_ce = L_mt - stretch(F)`` (module docstring, (b)); ``hill_gain`` is ``G_hill``, ``a``
    the activation, ``reference`` the SRS reference ``r``.
    """
    k, delta = gainprm[5], gainprm[6]
    law, k_t = int(dynprm[3]), dynprm[4]

    def drive(l_ce):
        return max(a * hill_gain + a * k * _clip(l_ce - reference, -delta, delta), 0.0)

    if drive(length_mt) <= 0.0:          # slack: no force, no stretch
        return length_mt
    if law == 0:
        # linear tendon: try the elastic branch, then the two yielded branches
        force = a * (hill_gain + k * (length_mt - reference)) / (1.0 + a * k / k_t)
        e = length_mt - force / k_t - reference
        if -delta <= e <= delta and force > 0.0:
            return length_mt - force / k_t
        force = a * (hill_gain + k * delta) if e > delta else max(a * (hill_gain - k * delta),
                                                                  0.0)
        return length_mt - force / k_t
    # quartic tendon: phi(F) = F - drive(L_mt - stretch(F)) is increasing; bracket and bisect
    # with Newton steps where they stay inside the bracket
    lo, hi = 0.0, max(a * (hill_gain + k * delta), 0.0)
    force = hi
    for _ in range(100):
        stretch = tendon_stretch_scalar(force, law, k_t)
        phi = force - drive(length_mt - stretch)
        if phi > 0.0:
            hi = force
        else:
            lo = force
        slope = 1.0
        e = length_mt - stretch - reference
        if force > 0.0 and -delta < e < delta and a * hill_gain + a * k * e > 0.0:
            slope = 1.0 + a * k * stretch / (4.0 * force)
        step = force - phi / slope
        force = step if lo < step < hi else 0.5 * (lo + hi)
        if hi - lo <= 1e-13 * max(hi, 1.0):
            break
    return length_mt - tendon_stretch_scalar(force, law, k_t)


def fl_contractile_length(gainprm, dynprm, hill_gain: float, a: float,
                          length_mt: float) -> float:
    """Contractile length ``L_ce`` where the tendon carries ``a G_hill f_L(L_ce)``.

    Solves ``F = a G_hill f_L(L_mt - stretch(F))`` (module docstring, (d)) on ``[0, a G_hill]``
    (``f_L <= 1``) by Newton steps kept inside a shrinking bracket, as
    :func:`srs_contractile_length`.
    """
    width, offset = gainprm[9], dynprm[8]
    law, k_t = int(dynprm[3]), dynprm[4]
    top = a * hill_gain
    if top <= 0.0:
        return length_mt
    lo, hi = 0.0, top
    force = top
    for _ in range(100):
        stretch = tendon_stretch_scalar(force, law, k_t)
        l_ce = length_mt - stretch
        fl = force_length_factor(l_ce, width, offset)
        phi = force - top * fl
        if phi > 0.0:
            hi = force
        else:
            lo = force
        if force > 0.0:
            dstretch = 1.0 / k_t if law == 0 else stretch / (4.0 * force)
            slope = 1.0 - top * fl * 2.0 * (l_ce - offset) / width * dstretch
        else:
            slope = 1.0
        step = force - phi / slope if slope > 0.0 else -1.0
        force = step if lo < step < hi else 0.5 * (lo + hi)
        if hi - lo <= 1e-13 * max(hi, 1.0):
            break
    return length_mt - tendon_stretch_scalar(force, law, k_t)


def muscle_gain_state(gainprm, dynprm, x, length_mt: float = 0.0) -> float:
    """Force per unit activation (N), MuJoCo's gain, from the act vector ``x`` of any layout.

    ``length_mt`` (the muscle-tendon lengthening, m) matters only with SRS or the force-length
    relation on.
    """
    gain = _hill_gain(gainprm, dynprm, x)
    if gainprm[5] > 0.0:
        a = x[len(x) - 1]
        l_ce = srs_contractile_length(gainprm, dynprm, gain, a, length_mt, x[2])
        delta = gainprm[6]
        gain = max(gain + gainprm[5] * _clip(l_ce - x[2], -delta, delta), 0.0)
    elif gainprm[9] > 0.0:
        l_ce = fl_contractile_length(gainprm, dynprm, gain, x[len(x) - 1], length_mt)
        gain = gain * force_length_factor(l_ce, gainprm[9], dynprm[8])
    return gain


def muscle_force_state(gainprm, dynprm, x, length_mt: float = 0.0) -> float:
    """Tendon force (N) from the act vector ``x``: activation times the gain."""
    return x[len(x) - 1] * muscle_gain_state(gainprm, dynprm, x, length_mt)


def muscle_act_dot_state(gainprm, dynprm, userprm, length_mt: float, velocity_mt: float,
                         u: float, x) -> list:
    """Time derivative of the whole act vector ``x`` (module docstring, any layout).

    ``length_mt`` and ``velocity_mt`` are the muscle-tendon lengthening from the reference
    posture (m) and its rate (m/s); ``u`` the excitation, already clamped to [0, 1]; ``userprm``
    the reflex gains (read only when ``dynprm[6] > 0``).
    """
    n = len(x)
    a = x[n - 1]
    force = a * muscle_gain_state(gainprm, dynprm, x, length_mt)
    l_ce = length_mt - tendon_stretch_scalar(force, int(dynprm[3]), dynprm[4])
    out = [0.0] * n
    out[0], out[1] = filter_derivative(x[0], x[1], l_ce, dynprm[0])
    i = 2
    if gainprm[5] > 0.0:
        delta = gainprm[6]
        e = l_ce - x[2]
        y = _clip(e, -delta, delta)
        out[2] = y / gainprm[7] + (e - y) / gainprm[8]
        i = 3
    lags = int(dynprm[6])
    u_total = u
    if lags > 0:
        rate = lags / dynprm[7]
        prev = (u * (userprm[0] * length_mt + userprm[1] * velocity_mt)
                - userprm[2] * force / gainprm[0])
        for k in range(lags):
            out[i + k] = rate * (prev - x[i + k])
            prev = x[i + k]
        u_total = _clip(u + prev, 0.0, 1.0)
    out[n - 1] = activation_derivative(u_total, a, dynprm[1], dynprm[2])
    return out


_DYN_USER = int(mujoco.mjtDyn.mjDYN_USER)
_GAIN_USER = int(mujoco.mjtGain.mjGAIN_USER)


def is_testbed_muscle_row(dyntype: int, gaintype: int, gainprm, dynprm, actnum: int,
                       nuser: int) -> bool:
    """:func:`humanarm.muscle.is_testbed_muscle` on one actuator's values (jitable: the
    compiled callbacks call it on values read from the raw struct)."""
    if not (dynprm[9] == MUSCLE_TAG and dyntype == _DYN_USER and gaintype == _GAIN_USER):
        return False
    lags = dynprm[6]
    if lags != 0.0 and not (lags == math.floor(lags) and lags > 0 and nuser >= MUSCLE_NUSER):
        return False
    srs = 1 if gainprm[5] > 0.0 else 0
    return actnum == MUSCLE_ACTDIM + srs + int(lags)


def muscle_excitation(u: float, limited, lower: float, upper: float) -> float:
    """The excitation a muscle's callback uses: ``ctrl`` clamped to ``ctrlrange`` when the
    actuator is ``ctrllimited`` (as MuJoCo would; the callbacks see ``ctrl`` raw), then to
    [0, 1]."""
    if limited:
        u = min(max(u, lower), upper)
    return min(max(u, 0.0), 1.0)


def muscle_act_dot_into(out, gainprm, dynprm, userprm, length_mt: float, velocity_mt: float,
                        u: float, x, timestep_s: float) -> None:
    """The act callback's law: writes ``act_dot`` of one muscle into ``out`` (``len(x)``).

    Any layout other than the seed's, or the force-length relation on
    (:func:`uses_state_law`), goes through :func:`muscle_act_dot_state`; the seed's three
    states through the seed's own arithmetic (:func:`muscle_act_dot`), or in the ``"exact"``
    act update (``dynprm[5] == 1``) as ``(x_next - x) / h``, so that MuJoCo's explicit-Euler
    act update lands on the exact zero-order-hold step :func:`muscle_act_exact`.
    """
    n = len(x)
    if uses_state_law(gainprm, dynprm, n):
        dx = muscle_act_dot_state(gainprm, dynprm, userprm, length_mt, velocity_mt, u, x)
        for k in range(n):
            out[k] = dx[k]
        return
    w1, w2, a = x[0], x[1], x[2]
    if dynprm[5] == 1.0:
        h = timestep_s
        n1, n2, na = muscle_act_exact(gainprm, dynprm, length_mt, u, w1, w2, a, h)
        out[0], out[1], out[2] = (n1 - w1) / h, (n2 - w2) / h, (na - a) / h
    else:
        out[0], out[1], out[2] = muscle_act_dot(gainprm, dynprm, length_mt, u, w1, w2, a)


def muscle_gain(gainprm, dynprm, x, length_mt: float) -> float:
    """The gain callback's law: force per unit activation (N) of one muscle in state ``x``."""
    if uses_state_law(gainprm, dynprm, len(x)):
        return muscle_gain_state(gainprm, dynprm, x, length_mt)
    return muscle_force(gainprm, dynprm, x[0], x[1], 1.0)
