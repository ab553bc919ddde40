"""The testbed's Hill muscle: its parameters and their place in a compiled MuJoCo model.

A muscle is a MuJoCo ``general`` actuator with ``dyntype="user" gaintype="user"``, an
``actdim`` given by its mechanisms (3 with all optional mechanisms off) and a joint (or tendon)
transmission whose ``gear`` is the moment arm, so the actuator force is the tendon force in
newtons and ``actuator_length = gear * q``. The muscle-tendon length relative to the reference
posture is ``L_mt = -actuator_length`` (a flexor with positive gear shortens as the joint
flexes), and its lengthening rate ``L_mt' = -actuator_velocity``.

The law itself, its mechanisms (Hill damping and series tendon, short-range stiffness,
reflexes, force-length) and the layout of the act states are in :mod:`humanarm.muscle_law`;
this module holds what a user sets (:class:`HillMuscle`) and where it goes in a model.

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
dynprm[9]      ``MUSCLE_TAG``, which marks the actuator as a testbed muscle
user[0]        stretch-reflex length gain ``g_len`` (excitation per metre per unit ``u``)
user[1]        stretch-reflex velocity gain ``g_vel`` (excitation per m/s per unit ``u``)
user[2]        Golgi tendon organ gain ``g_gto`` (excitation per unit ``F / F_max``)
=============  ==========================================================================

The ``user`` entries are read only when reflexes are
on; a model with reflexes must declare ``nuser_actuator >= 3`` (the testbed's limb models do).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from humanarm.catalog import ECCENTRIC_READINGS, TENDON_LAWS
from humanarm.dynamics import ACT_UPDATES, filter_pole
from humanarm.muscle_law import (
    MUSCLE_ACTDIM,
    MUSCLE_NUSER,
    MUSCLE_TAG,
    act_layout,
    is_testbed_muscle_row,
)

__all__ = [
    "MECHANISMS",
    "HillMuscle",
    "is_testbed_muscle",
    "muscle_act_layout",
    "muscle_mechanisms",
    "write_muscle",
    "fit_keyframes",
]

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

    The optional mechanisms (:mod:`humanarm.muscle_law`) are off by default; each is switched by one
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


def is_testbed_muscle(model, actuator_id: int) -> bool:
    """Whether actuator ``actuator_id`` of a compiled model is a testbed Hill muscle.

    It must carry :data:`humanarm.muscle_law.MUSCLE_TAG`, have user dynamics and gain, an
    ``actdim`` that matches the mechanisms its parameters switch on and, with reflexes, room for
    their ``user`` gains.
    """
    i = actuator_id
    return bool(is_testbed_muscle_row(int(model.actuator_dyntype[i]),
                                   int(model.actuator_gaintype[i]), model.actuator_gainprm[i],
                                   model.actuator_dynprm[i], int(model.actuator_actnum[i]),
                                   int(model.nuser_actuator)))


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
        Name (:func:`humanarm.muscle_law.act_layout`) -> index into ``data.act``
        (``actuator_actadr`` added).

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
    ``nuser_actuator`` to :data:`humanarm.muscle_law.MUSCLE_NUSER` if needed). Keyframes whose
    ``act`` no longer fits are reset to zero act (call :func:`fit_keyframes` after the last
    muscle).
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
