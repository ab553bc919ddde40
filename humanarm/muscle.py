"""The testbed's Hill muscle: parameters, their place in a compiled MuJoCo model, and its law.

A muscle is a MuJoCo ``general`` actuator with ``dyntype="user" gaintype="user"``, an
``actdim`` given by its mechanisms (3 with all optional mechanisms off) and a joint (or tendon)
transmission whose ``gear`` is the moment arm, so the actuator force is the tendon force in
newtons and ``actuator_length = gear * q``. The muscle-tendon length relative to the reference
posture is ``L_mt = -actuator_length`` (a flexor with positive gear shortens as the joint
flexes), and its lengthening rate ``L_mt' = -actuator_velocity``.

Mechanisms, each switchable from :class:`HillMuscle` and stored in the compiled model:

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
    loop is not left to the integrator, and not broken by a lag: acting on a lagged length
    (the seed's filter state ``w1``, or a dedicated few-ms lag) makes a lagged spring, i.e. a
    negative damping ``-K tau`` that outgrows the wrist's small passive damping and
    destabilises its mode (measured: +0.5 1/s at 15 Hz with a 5 ms lag). Instead the two
    springs in series are solved exactly inside the pure force function,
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
    (:func:`fl_contractile_length`), not lagged: the filter's lagged length (``w1``, 0.13 s
    behind at the seed's 5 rad/s) makes a lagged spring, and with a physiological tendon that
    negative damping destabilised the elbow at co-contraction 0.5 (measured). ``F - a G f_L(L_mt
    - stretch(F))`` is increasing in ``F`` on the ascending limb, where the root is unique; a
    bracketing Newton-bisection finds it. Without the relation the model's force at rest does
    not depend on length, so its static stiffness is the passive KP at every co-contraction;
    with it, on the ascending limb (``l_ref < 1``), each muscle adds its force-length slope
    ``a F_max f_L'(l) / L0`` in series with its tendon. Not combined with SRS.

State, in ``act`` (MuJoCo multiplies the gain by the *last* act element, so every extra state
goes before activation)::

    act = [w1, w2, (r_s), (z_1 .. z_n), a]

``()`` parts exist only when their mechanism is on; with all of them off ``act = [w1, w2, a]``
and the law and its arithmetic are exactly the seed's. :func:`act_layout` gives the offsets
from the parameters, :func:`muscle_act_layout` the indices into ``data.act`` from a compiled
model.

Parameters live in the compiled model, so the callbacks need nothing but ``(model, data, id)``:

=============  ==========================================================================
gainprm[0]     ``F_max``: maximal isometric force (N)
gainprm[1]     ``vmax``: maximal shortening speed (m/s)
gainprm[2]     ``af``: Hill constant
gainprm[3]     ``p``: shaping parameter of the lengthening branch
gainprm[4]     eccentric reading code (:data:`humanarm.hill.ECCENTRIC_READINGS`)
gainprm[5]     SRS stiffness ``k_srs`` at full activation (N/m); 0: SRS off
gainprm[6]     SRS yield stretch ``delta`` (m)
gainprm[7]     SRS reference adaptation time constant ``tau_adapt`` (s)
gainprm[8]     SRS slip time constant ``tau_slip`` beyond the yield (s)
gainprm[9]     force-length width ``gamma L0**2`` (m^2); 0: force-length off (the seed)
dynprm[0]      velocity-filter double pole (rad/s)
dynprm[1]      activation time constant (s)
dynprm[2]      deactivation time constant (s)
dynprm[3]      tendon law code (:data:`humanarm.tendon.TENDON_LAWS`)
dynprm[4]      tendon stiffness ``k`` (N/m or N/m^4)
dynprm[5]      act update code (:data:`humanarm.dynamics.ACT_UPDATES`)
dynprm[6]      number ``n`` of lags of the reflex delay; 0: reflexes off
dynprm[7]      reflex delay ``tau_d`` (s)
dynprm[8]      force-length offset ``(1 - l_ref) L0`` (m) of the reference posture
dynprm[9]      :data:`MUSCLE_TAG`, which marks the actuator as a testbed muscle
user[0]        stretch-reflex length gain ``g_len`` (excitation per metre per unit ``u``)
user[1]        stretch-reflex velocity gain ``g_vel`` (excitation per m/s per unit ``u``)
user[2]        Golgi tendon organ gain ``g_gto`` (excitation per unit ``F / F_max``)
=============  ==========================================================================

The ``user`` entries are read only when reflexes are
on; a model with reflexes must declare ``nuser_actuator >= 3`` (the testbed's limb models do).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from humanarm.dynamics import (
    ACT_UPDATES,
    activation_derivative,
    activation_exact_step,
    filter_derivative,
    filter_exact_step,
    filter_pole,
    filter_velocity,
)
from humanarm.hill import ECCENTRIC_READINGS, force_length_factor, hill_factor
from humanarm.tendon import TENDON_LAWS, tendon_stretch_scalar

__all__ = [
    "MUSCLE_TAG",
    "MUSCLE_ACTDIM",
    "MUSCLE_NUSER",
    "MECHANISMS",
    "HillMuscle",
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
    "muscle_act_layout",
    "muscle_mechanisms",
    "is_testbed_muscle",
    "write_muscle",
]

#: Value of ``actuator_dynprm[9]`` that marks a testbed Hill muscle.
MUSCLE_TAG = 4817.0
#: Act states of a muscle with every optional mechanism off: two filter states and activation.
MUSCLE_ACTDIM = 3
#: ``user`` entries a muscle with reflexes reads (``nuser_actuator`` must be at least this).
MUSCLE_NUSER = 3
#: The switchable mechanisms, by name (``hill`` and ``tendon``, the seed's, are always on).
MECHANISMS = ("hill", "tendon", "srs", "stretch_reflex", "gto")


@dataclass(frozen=True)
class HillMuscle:
    """Parameters of one Hill muscle (SI units); defaults from the seed's Table 1.

    ``max_force_n`` is not given by the seed; at 5 kN its Fig 3 Euler artefact appears (at the
    seed's 5 rad/s filter it needs 3.2 kN or more), but the co-contracted elbow then stiffens
    12-17x, not "a small amount": ``testbed run seed-map`` maps where each of the seed's
    statements holds. A physiological elbow flexor group at a 0.059 m moment arm is about
    1.2-1.5 kN (70-90 Nm).

    The optional mechanisms (module docstring) are off by default; each is switched by one
    flag (``srs``, ``stretch_reflex``, ``gto``) and parametrised in units normalised by the
    optimal fibre length ``L0`` so that one set of values carries across limbs:

    * SRS: ``k_srs = srs_gamma F_max / L0`` (Cui et al. 2008: gamma about 23.4,
      *recollection*), yield at ``srs_yield_strain L0`` (testbed choice, the order of the
      short-range elastic limit of Rack and Westbury 1974), reference adaptation
      ``srs_adapt_s``, slip beyond the yield ``srs_slip_s``;
    * stretch reflex: ``g_len = stretch_gain / L0`` (excitation per unit fibre strain, per
      unit background excitation), ``g_vel = stretch_velocity_gain_s / L0``;
    * Golgi tendon organ: ``gto_gain`` (excitation per unit ``F / F_max``);
    * both reflexes: delay ``reflex_delay_s`` as ``reflex_lags`` first-order lags;
    * force-length (``force_length``): Thelen's (2003) shape factor ``fl_width`` (gamma, 0.45)
      and the normalised fibre length at the reference posture, ``fl_rest_length`` (a testbed
      choice: 0.9, on the ascending limb, where the relation gives a positive stiffness).
    """

    max_force_n: float = 5000.0
    vmax_m_s: float = 2.64
    hill_af: float = 0.25
    eccentric_p: float = 0.2
    eccentric: str = "plateau"
    filter_cutoff_rad_s: float = 5.0
    tau_act_s: float = 0.010
    tau_deact_s: float = 0.040
    tendon: str = "linear"
    tendon_k: float = 2000.0
    act_update: str = "explicit"
    optimal_fibre_length_m: float = 0.12
    srs: bool = False
    srs_gamma: float = 23.4
    srs_yield_strain: float = 0.01
    srs_adapt_s: float = 1.0
    srs_slip_s: float = 0.005
    stretch_reflex: bool = False
    stretch_gain: float = 0.2
    stretch_velocity_gain_s: float = 0.0
    gto: bool = False
    gto_gain: float = 0.5
    reflex_delay_s: float = 0.025
    reflex_lags: int = 4
    force_length: bool = False
    fl_width: float = 0.45
    fl_rest_length: float = 0.9

    def __post_init__(self):
        for name in ("max_force_n", "vmax_m_s", "hill_af", "eccentric_p", "filter_cutoff_rad_s",
                     "tau_act_s", "tau_deact_s", "tendon_k", "optimal_fibre_length_m",
                     "srs_gamma", "srs_yield_strain", "srs_adapt_s", "srs_slip_s",
                     "reflex_delay_s", "fl_width", "fl_rest_length"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name}={value!r}: must be a finite number > 0")
        for name in ("stretch_gain", "stretch_velocity_gain_s", "gto_gain"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name}={value!r}: must be a finite number >= 0")
        for name in ("srs", "stretch_reflex", "gto", "force_length"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name}={getattr(self, name)!r}: must be True or False")
        if (isinstance(self.reflex_lags, bool) or not isinstance(self.reflex_lags, int)
                or not 1 <= self.reflex_lags <= 16):
            raise ValueError(f"reflex_lags={self.reflex_lags!r}: must be an integer in [1, 16]")
        for name, allowed in (("eccentric", ECCENTRIC_READINGS), ("tendon", TENDON_LAWS),
                              ("act_update", ACT_UPDATES)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name}={getattr(self, name)!r}: allowed {sorted(allowed)}")
        if self.act_update == "exact" and (self.srs or self.reflexes or self.force_length):
            raise ValueError("act_update='exact' is implemented for the seed's mechanisms only;"
                             " switch srs, stretch_reflex, gto and force_length off or use "
                             "'explicit'")
        if self.srs and self.force_length:
            raise ValueError("srs=True with force_length=True: not implemented together; "
                             "switch one off")

    @property
    def reflexes(self) -> bool:
        """Whether the reflex chain exists (stretch reflex or Golgi tendon organ on)."""
        return self.stretch_reflex or self.gto

    @property
    def mechanisms(self) -> tuple[str, ...]:
        """Names of the mechanisms that are on, in :data:`MECHANISMS` order."""
        on = {"hill": True, "tendon": True, "srs": self.srs,
              "stretch_reflex": self.stretch_reflex, "gto": self.gto}
        return tuple(name for name in MECHANISMS if on[name])

    @property
    def srs_stiffness_n_m(self) -> float:
        """``k_srs = gamma F_max / L0`` (N/m at full activation)."""
        return self.srs_gamma * self.max_force_n / self.optimal_fibre_length_m

    @property
    def srs_yield_m(self) -> float:
        return self.srs_yield_strain * self.optimal_fibre_length_m

    @property
    def actdim(self) -> int:
        return MUSCLE_ACTDIM + self.srs + (self.reflex_lags if self.reflexes else 0)

    def gainprm(self) -> np.ndarray:
        g = np.zeros(10)
        g[:5] = (self.max_force_n, self.vmax_m_s, self.hill_af, self.eccentric_p,
                 ECCENTRIC_READINGS[self.eccentric])
        if self.srs:
            g[5:9] = (self.srs_stiffness_n_m, self.srs_yield_m, self.srs_adapt_s,
                      self.srs_slip_s)
        if self.force_length:
            g[9] = self.fl_width * self.optimal_fibre_length_m**2
        return g

    def dynprm(self) -> np.ndarray:
        d = np.zeros(10)
        d[:6] = (filter_pole(self.filter_cutoff_rad_s), self.tau_act_s, self.tau_deact_s,
                 TENDON_LAWS[self.tendon], self.tendon_k, ACT_UPDATES[self.act_update])
        if self.reflexes:
            d[6:8] = (self.reflex_lags, self.reflex_delay_s)
        if self.force_length:
            d[8] = (1.0 - self.fl_rest_length) * self.optimal_fibre_length_m
        d[9] = MUSCLE_TAG
        return d

    def userprm(self) -> np.ndarray:
        """``actuator_user[0:3]``: the reflex gains (zero for a reflex that is off)."""
        u = np.zeros(MUSCLE_NUSER)
        if self.stretch_reflex:
            u[0] = self.stretch_gain / self.optimal_fibre_length_m
            u[1] = self.stretch_velocity_gain_s / self.optimal_fibre_length_m
        if self.gto:
            u[2] = self.gto_gain
        return u

    def as_dict(self) -> dict:
        return asdict(self)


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
    """:func:`is_testbed_muscle` on one actuator's values (jitable: the compiled callbacks
    call it on values read from the raw struct)."""
    if not (dynprm[9] == MUSCLE_TAG and dyntype == _DYN_USER and gaintype == _GAIN_USER):
        return False
    lags = dynprm[6]
    if lags != 0.0 and not (lags == math.floor(lags) and lags > 0 and nuser >= MUSCLE_NUSER):
        return False
    srs = 1 if gainprm[5] > 0.0 else 0
    return actnum == MUSCLE_ACTDIM + srs + int(lags)


def is_testbed_muscle(model, actuator_id: int) -> bool:
    """Whether actuator ``actuator_id`` of a compiled model is a testbed Hill muscle.

    It must carry :data:`MUSCLE_TAG`, have user dynamics and gain, an ``actdim`` that matches
    the mechanisms its parameters switch on and, with reflexes, room for their ``user`` gains.
    """
    i = actuator_id
    return bool(is_testbed_muscle_row(int(model.actuator_dyntype[i]),
                                   int(model.actuator_gaintype[i]), model.actuator_gainprm[i],
                                   model.actuator_dynprm[i], int(model.actuator_actnum[i]),
                                   int(model.nuser_actuator)))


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


def _muscle_id(model, actuator) -> int:
    if isinstance(actuator, str):
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, actuator)
        if i < 0:
            raise ValueError(f"model has no actuator {actuator!r}")
    else:
        i = int(actuator)
        if not 0 <= i < model.nu:
            raise ValueError(f"actuator id {i}: model has {model.nu} actuators")
    if not is_testbed_muscle(model, i):
        raise ValueError(f"actuator {actuator!r} is not a testbed Hill muscle")
    return i


def muscle_act_layout(model, actuator) -> dict[str, int]:
    """Indices into ``data.act`` of a muscle's act states in a compiled model.

    Parameters
    ----------
    model : mujoco.MjModel
    actuator : int or str
        Actuator id or name.

    Returns
    -------
    dict of str to int
        Name (:func:`act_layout`) -> index into ``data.act`` (``actuator_actadr`` added).

    Raises
    ------
    ValueError
        The actuator does not exist or is not a testbed muscle.

    Examples
    --------
    >>> from humanarm import elbow_model
    >>> muscle_act_layout(elbow_model(), "extensor")
    {'w1': 3, 'w2': 4, 'activation': 5}
    """
    i = _muscle_id(model, actuator)
    adr = int(model.actuator_actadr[i])
    return {name: adr + k for name, k in
            act_layout(model.actuator_gainprm[i], model.actuator_dynprm[i]).items()}


def muscle_mechanisms(model, actuator) -> tuple[str, ...]:
    """Names of the mechanisms (:data:`MECHANISMS`) a compiled muscle has switched on."""
    i = _muscle_id(model, actuator)
    user = model.actuator_user[i] if model.nuser_actuator >= MUSCLE_NUSER else np.zeros(3)
    reflex = model.actuator_dynprm[i, 6] > 0
    on = {"hill": True, "tendon": True, "srs": model.actuator_gainprm[i, 5] > 0,
          "stretch_reflex": bool(reflex and (user[0] != 0 or user[1] != 0)),
          "gto": bool(reflex and user[2] != 0)}
    return tuple(name for name in MECHANISMS if on[name])


def write_muscle(spec: mujoco.MjSpec, name: str, muscle: HillMuscle, gear: float) -> None:
    """Write ``muscle`` and its moment arm ``gear`` (signed, m) into actuator ``name`` of a spec.

    Sets ``gainprm``, ``dynprm`` and ``actdim``; with reflexes also the ``user`` gains (raising
    ``nuser_actuator`` to :data:`MUSCLE_NUSER` if needed). Keyframes whose ``act`` no longer
    fits are reset to zero act (call :func:`fit_keyframes` after the last muscle).
    """
    act = spec.actuator(name)
    if act is None:
        raise ValueError(f"spec has no actuator {name!r}")
    act.gear[0] = gear
    act.gainprm = muscle.gainprm()
    act.dynprm = muscle.dynprm()
    act.actdim = muscle.actdim
    if muscle.reflexes:
        if spec.nuser_actuator < MUSCLE_NUSER:
            spec.nuser_actuator = MUSCLE_NUSER
        act.userdata = muscle.userprm()
    elif spec.nuser_actuator >= MUSCLE_NUSER:
        act.userdata = np.zeros(spec.nuser_actuator)


def fit_keyframes(spec: mujoco.MjSpec) -> None:
    """Give every keyframe an ``act`` of the spec's current size (zeros: muscles at rest)."""
    na = sum(int(a.actdim) if a.actdim > 0 else (1 if int(a.dyntype) else 0)
             for a in spec.actuators)
    for key in spec.keys:
        if len(key.act) not in (0, na):
            key.act = np.zeros(na)
