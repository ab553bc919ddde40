"""In-situ identification of a splinted limb through the PHANToM (the seed's Fig 1), with truth.

``testbed run sysid`` repeats the seed's experiment ("Experimental Method", "Results and
Analysis") on a simulated person whose dynamics are known, and says how well the method finds
them.

Set-up
    :func:`phantom.coupling.coupled_spec`: the limb splinted so only its studied hinge moves,
    its ``contact`` site on the thimble at the workspace centre, the base motor (q1) pushing it
    along the hinge's arc. By default the splint is welded to the thimble, the seed's "rigidly
    attached"; ``pad_stiffness_n_m`` and ``pad_damping_ns_m`` put a compliant pad between them
    instead. A pad adds the device-on-pad mode (about 24 Hz at 2000 N/m) and a pair of zeros
    to the q1 response, which no second-order model has: with the default 2000 N/m pad the
    relaxed wrist's fits are off by 14 % before any measurement error (``linearised_arx``
    below), against 0.02 % rigid.

Operating point
    Per co-contraction level ``u``, the muscles get the torque-balanced excitations of
    :func:`humanarm.limbs.cocontraction_ctrl` (equal to ``u`` for the seed's elbow), their act
    states start at the isometric equilibrium (activation, contractile length behind the
    stretched tendon, SRS and reflex states) and the scene settles for ``settle_s`` with no
    perturbation. Every trial of the level starts from that settled state.

Perturbation and measurement (per trial)
    Random torque steps every ``step_period_s`` (0.1 s, the seed's) from a normal distribution
    of standard deviation ``perturbation_std_nm`` at the motor shaft
    (:func:`experiments.perturbation.random_torque_steps`; trial ``j`` draws from
    ``SeedSequence([seed, j])`` at every level and magnitude, a paired design: the levels see
    the same perturbations, and the magnitudes the same ones scaled), commanded through the
    yaw motor and held by the servo (zero-order hold at
    ``servo_period_s``); commands beyond the motor's stall torque are saturated there and the
    saturated value is the one used below. q1 is recorded at the servo rate through the base
    encoder (:func:`phantom.encoder.quantise`, 4096 counts per motor revolution through the
    13.3 capstan: 1.15e-4 rad), zeroed at the first step.

Torque estimate (``device_compensation``), as in the seed from the internal command and a model
of the device:
    ``none``: ``T = gear * ctrl``, the commanded motor torque through the capstan; the model
    identified is then the device, pad and limb together as seen at q1.
    ``friction``: ``T = gear * ctrl - f_c sign(v)``, the device model's Coulomb friction at q1
    (``device_friction_nm``) subtracted, ``v`` the encoder's backward difference over 10 ms
    (0 within one count: sticking, no estimate). The identified model is still device + pad +
    limb, without the friction.
    ``full``: as ``friction``, and the device's own q1 inertia (``M[q1, q1]`` of the device alone
    at the pose, rotor included) and viscous damping are then subtracted from the identified
    mass-spring-damper, ``J_limb = J - J_dev``, ``B_limb = B - b_dev`` (``K`` is all the
    limb's): the reported poles are the limb's own, in q1 coordinates (poles do not depend on
    coordinates; ``K`` does: the limb's compliance about its hinge is ``K (R_d / R_l)^2``). It is
    done on the parameters rather than by differentiating the quantised angle twice. Exact for
    a rigid coupling; with a pad it neglects the pad's own dynamics.

Identification (per trial, level and window)
    :func:`experiments.arx.identify`: ARX(2, 2) by least squares (``nk = 1``: the zero-order-hold
    structure) over ``window_s`` from the first torque step, with the model sampled at
    ``arx_sample_time_s`` (auto: the largest whole number of servo periods not above
    ``min(10 ms, window / 50)``: 2 ms for 0.1 s, 10 ms for 1 s; at the servo rate the
    quantisation biases the poles badly, see ``tests/test_arx.py``), continuous poles
    ``s = ln(z) / T``, and the seed's equation (1) ``theta / T = K / (s (s tau + 1))`` read from
    them (``K``, ``tau``; defined when both poles are real), with the mass-spring-damper reading
    (``J``, ``B``, ``k``, natural frequency, damping ratio) beside it.

Truth (per level)
    ``mujoco.mjd_transitionFD`` of the same coupled scene at the settled state (centred
    differences, muscle callbacks installed), with the device's Coulomb friction removed (at
    rest MuJoCo's friction loss is a stiff constraint: it has no linearisation that means
    anything for motion), mapped with ``s = ln(z) / h``. The dominant pair is the one the
    perturbation excites most in q1 over the longest window: each mode's
    ``|R_i| sum_k |z_i|^k`` (residue ``R_i`` of the torque-to-q1 transfer function, summed over
    the window), a complex pair or the best two real modes, whichever weighs more. For
    ``full`` the truth is the limb alone, linearised the same way from its ``applied_torque``
    motor to its hinge angle. Beside the eigenvalues, ``linearised_arx`` is the same ARX fit
    of the linearised model's own response to the trial's torque (no quantisation, no
    friction, no nonlinearity): the difference between it and the eigenvalues is the error of
    reading a higher-order system as second order (the pad's mode, the muscles' states); the
    difference between it and the trial's fit is nonlinearity, friction and quantisation.

Perturbation magnitude (the seed's finger: "Regions 2 and 3 display the variation in the
mechanical parameters of the system with the magnitude of the perturbations")
    ``perturbation_std_nm`` may list several magnitudes: every (co-contraction, magnitude) pair
    is then a condition (levels in order, each level's magnitudes in the order given; one
    settled operating point and one linearisation per level, so the truth is the same for
    every magnitude). What moves with the magnitude is the fits, and in this model the cause is
    the measurement, not the limb. Measured (rigid weld, 1 s window, medians of 6 trials, std
    0.002 / 0.0075 / 0.03 N m at the shaft, i.e. 0.027 / 0.1 / 0.4 N m at q1; no step
    saturated):

    - Device Coulomb friction (0.01 N m at q1, 37 / 10 / 2.5 % of the perturbation) is read as
      damping. Relaxed wrist (truth -3.8 +- 15.5j, damping ratio 0.24): fitted damping ratio
      0.60 / 0.29 / 0.24, pole error 39 / 5.1 / 1.3 %. Tensed wrist: the apparent stiffness at
      q1 rises 109 / 130 / 157 N m/rad, the natural frequency 37.6 / 42.9 / 50.0 rad/s and the
      damping falls 6.2 / 2.0 / 1.5 N m s/rad: the seed's "increase in ... stiffness with
      increasing force". Without the friction (``device_friction_nm=0``) and fitting the
      unquantised q1 the same trials give 164.6 / 164.7 / 165.1 N m/rad: flat. The finger
      behaves alike (tensed: natural frequency 46.9 / 57.0 / 58.5 rad/s with friction, 57.8 /
      57.8 / 58.0 without). ``device_compensation=friction`` halves the relaxed wrist's small-
      perturbation error (39 -> 17 %) but not the tensed one's: a tensed limb moving a few
      counts sticks, and the friction model's ``sign(v)`` is 0 within one count.
    - Encoder quantisation (1.15e-4 rad): the tensed wrist moves 9-13 counts at 0.002 N m; its
      friction-free fit reads 136 N m/rad from the encoder against 164.6 from the true q1.
    - At large magnitudes, the coupling's geometry (device and limb arcs curving opposite ways,
      taken up by q2 and q3; ``phantom.coupling``): friction-free, unquantised, the relaxed
      wrist's pole error is 0.01 / 0.11 / 1.6 % at q1 amplitudes 0.010 / 0.039 / 0.138 rad,
      quadratic in the amplitude, with the stiffness at q1 8.22 / 8.26 / 8.80 N m/rad.
    - The muscles' own nonlinearity (Hill force-velocity, tendon) is not what moves the fits
      at these amplitudes: the tensed wrist's friction-free unquantised stiffness changes by
      0.3 % over a 15-fold range of amplitude (its stiffness is the tendons', linear here, and
      the Hill damper sees the contractile velocity behind them and the velocity filter).

    ``summary.json`` then carries ``magnitude_effect`` (per level and window, the median fit
    at each magnitude and the largest-to-smallest ratios) and ``second_pole_shift_by_magnitude``
    (``second_pole_shift`` is over the first magnitude's conditions). A single value behaves
    exactly as before.

Grey-box fit (``greybox=true``)
    :mod:`experiments.greybox`: the studied joint's stiffness, damping and inertia fitted with
    ``mujoco.sysid`` to each condition's first ``greybox_trials`` trials (commanded torque in,
    encoder q1 out) with the coupled scene as the model, from each of ``greybox_starts``;
    written per condition under ``greybox`` (values, 95 % half-widths, errors against the
    preset when it is the truth, the fitted scene's poles, the limb's linearised effective
    stiffness and damping), with the extra wall time in ``greybox.wall_time_s``. Off by
    default: on the wrist it adds about 3 s a relaxed condition and 10 s a tensed one
    (``passive`` structure, 2 trials of 1 s, two starts: 13 s on top of the default run's
    6 s); ``greybox_structure=muscles`` rolls out 4.5 times slower (Python muscle callbacks:
    29 against 6.5 us a step).

``truth_is_second_order`` says whether the dominant pair carries at least 90 % of the response
(it does not for the co-contracted wrist and finger, whose tendons and Hill damping add a slow
creep mode beside the stiffened resonance: their fits are a compromise between the two).

Outputs: ``summary.json`` (per condition, keyed by ``cocontraction`` and
``perturbation_std_nm``: every pole, K and tau per trial, their spread over trials, the truth
and the agreement; the second pole's shift from the lowest level to the highest, the coupling
residuals), ``pole_map.png`` (the seed's Fig 1: one panel per window, colour by level, marker
by magnitude, each condition's poles with its region drawn from the data, the truth marked),
``trace.npz`` (torque, encoder and true q1, limb angle, pad deflection per trial) and
``recording.rrd`` (those traces and the 3D coupled scene of each level's first trial).
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import mujoco
import numpy as np
import scipy.linalg

from experiments.arx import first_step_time, identify, second_order_parameters
from experiments.config import Size, param, run_sizes
from experiments.perturbation import random_torque_steps
from experiments.runner import simulate
from experiments.trace import Trace
from humanarm.callbacks import HillMuscleCallbacks
from humanarm.elbow import INTEGRATORS
from humanarm.limbs import cocontraction_ctrl, limb_ids, limb_model
from humanarm.muscle import muscle_act_layout
from humanarm.tendon import tendon_stretch_scalar
from phantom import coupling, device
from phantom.encoder import counts_per_rad, quantise

__all__ = ["COMPENSATIONS", "SysidConfig", "Truth", "TrialResult", "ConditionResult",
           "SysidResult", "dominant_modes", "limb_alone_linearised", "linearise", "settle",
           "run_condition", "simulate_sysid", "summarise", "run_sysid"]

COMPENSATIONS = ("none", "friction", "full")
#: Grey-box model structures (:mod:`experiments.greybox`).
GREYBOX_STRUCTURES = ("passive", "muscles")
# The base motor's stall torque (Maxon RE25, phantom.params): the largest sensible step std.
_STALL_NM = 0.129
_STATE = mujoco.mjtState.mjSTATE_INTEGRATION
_VELOCITY_WINDOW_S = 0.01
_FD_EPS = 1e-6
# Below this share of the response in its dominant pair, no second-order model can match the
# truth, and the fits are compared with a pair that is only part of it.
_SECOND_ORDER_SHARE = 0.9


def _default_limb() -> str:
    limbs = coupling.available_limbs()
    return "wrist" if "wrist" in limbs else limbs[0]


@dataclass(frozen=True)
class SysidConfig:
    """Every parameter of the identification experiment (SI units; module docstring)."""

    limb: str = param(_default_limb(), "limb splinted to the thimble",
                      choices=coupling.available_limbs())
    cocontraction: tuple[float, ...] = param((0.0, 1.0), "co-contraction levels (torque-"
                                             "balanced excitations)", ge=0, le=1)
    perturbation_std_nm: tuple[float, ...] = param(
        (0.0075,), "standard deviation of the torque steps at the base motor shaft (x13.3 at "
        "q1), each in (0, 0.129]; several: one condition per (co-contraction, magnitude)",
        unit="N m")
    step_period_s: float = param(0.1, "period of the random torque steps", unit="s", gt=0)
    trials: int = param(10, "trials per condition (co-contraction level and magnitude)", ge=1,
                        le=1000)
    seed: int = param(0, "seed; trial j draws its steps from SeedSequence([seed, j])", ge=0)
    window_s: tuple[float, ...] = param((0.1, 1.0), "analysis windows from the first torque "
                                        "step", unit="s", gt=0)
    duration_s: float = param(2.0, "perturbation per trial (>= the longest window)", unit="s",
                              gt=0, le=600)
    settle_s: float = param(1.0, "settling before the first step (operating point)", unit="s",
                            ge=0, le=60)
    servo_period_s: float = param(0.001, "servo and sample period (zero-order hold)", unit="s",
                                  gt=0, le=0.01)
    timestep_s: float = param(coupling.DEFAULT_TIMESTEP_S, "physics timestep (divides the "
                              "servo period)", unit="s", gt=0, le=0.001)
    integrator: str = param("implicitfast", "MuJoCo integrator", choices=INTEGRATORS)
    pad_stiffness_n_m: float | None = param(
        None, "pad stiffness between thimble and limb (none: a stiff weld, the seed's rigid "
        "attachment)", unit="N/m", gt=0)
    pad_damping_ns_m: float = param(coupling.DEFAULT_PAD_DAMPING_NS_M, "pad damping",
                                    unit="N s/m", ge=0)
    pad_mass_kg: float = param(coupling.DEFAULT_PAD_MASS_KG, "mass of the pad (moves with the "
                               "limb)", unit="kg", gt=0)
    device_friction_nm: float = param(0.01, "Coulomb friction of each device joint",
                                      unit="N m", ge=0)
    device_compensation: str = param("none", "what the torque estimate subtracts: none, "
                                     "friction, full (friction, then the device's inertia and "
                                     "damping)", choices=COMPENSATIONS)
    arx_sample_time_s: tuple[float, ...] | None = param(
        None, "ARX model period per window (auto: min(10 ms, window/50) in servo periods)",
        unit="s", gt=0)
    scene_rate_hz: float = param(30.0, "rate of the 3D scene in the Rerun recording",
                                 unit="Hz", gt=0)
    greybox: bool = param(False, "also fit the studied joint's stiffness, damping and inertia "
                          "with mujoco.sysid (experiments/greybox.py; needs mujoco[sysid])")
    greybox_structure: str = param("passive", "grey-box model: passive (the limb's muscles "
                                   "left out: co-contraction is absorbed into K, B, J) or "
                                   "muscles (driven as recorded)", choices=GREYBOX_STRUCTURES)
    greybox_trials: int = param(2, "trials per condition fitted together (the first ones)",
                                ge=1, le=1000)
    greybox_duration_s: float = param(1.0, "of each trial, from its start, fitted", unit="s",
                                      gt=0, le=600)
    greybox_starts: tuple[float, ...] = param(
        (0.5, 2.0), "initial guesses, as multiples of the preset's values (one fit each; "
        "the bounds are x0.01 and x100)", gt=0.01, lt=100)
    greybox_max_iters: int = param(50, "iterations per grey-box fit", ge=1, le=1000)

    def sizes(self) -> list[Size]:
        """Steps, trials and memory of the identification (:func:`check_sizes`)."""
        steps = (self.settle_s + self.duration_s) / self.timestep_s
        runs = len(self.cocontraction) * len(self.perturbation_std_nm) * self.trials
        return [*run_sizes(steps, steps, runs, ("settle_s", "duration_s", "timestep_s"),
                           point_keys=("cocontraction", "perturbation_std_nm", "trials")),
                Size("samples", self.duration_s / self.servo_period_s,
                     ("duration_s", "servo_period_s"), "servo samples per trial"),
                Size("samples", self.duration_s * self.scene_rate_hz,
                     ("duration_s", "scene_rate_hz"), "3D scene frames")]

    def __post_init__(self):
        magnitudes = self.perturbation_std_nm
        if isinstance(magnitudes, int | float) and not isinstance(magnitudes, bool):
            magnitudes = (float(magnitudes),)
        magnitudes = tuple(float(m) for m in magnitudes)
        object.__setattr__(self, "perturbation_std_nm", magnitudes)
        shown = ",".join(f"{m:g}" for m in magnitudes)
        if not magnitudes:
            raise ValueError("perturbation_std_nm: needs at least 1 value")
        if not all(math.isfinite(m) and 0.0 < m <= _STALL_NM for m in magnitudes):
            what = "value" if len(magnitudes) == 1 else "each value"
            raise ValueError(f"perturbation_std_nm={shown}: {what} must be in (0, {_STALL_NM}]")
        if len(set(magnitudes)) != len(magnitudes):
            raise ValueError(f"perturbation_std_nm={shown}: values must be distinct")
        if self.limb not in coupling.available_limbs():
            raise ValueError(f"limb={self.limb}: must be one of "
                             f"{', '.join(coupling.available_limbs())}")
        if max(self.window_s) > self.duration_s + 1e-12:
            raise ValueError(f"window_s={','.join(map(str, self.window_s))}: each window must "
                             f"be <= duration_s={self.duration_s}")
        if not _whole(self.servo_period_s, self.timestep_s):
            raise ValueError(f"timestep_s={self.timestep_s}: must divide servo_period_s="
                             f"{self.servo_period_s}")
        if not _whole(self.step_period_s, self.servo_period_s):
            raise ValueError(f"step_period_s={self.step_period_s}: must be a whole number of "
                             f"servo periods ({self.servo_period_s} s)")
        if self.arx_sample_time_s is not None:
            if len(self.arx_sample_time_s) not in (1, len(self.window_s)):
                raise ValueError(f"arx_sample_time_s: give one value or one per window "
                                 f"({len(self.window_s)})")
            for T in self.arx_sample_time_s:
                if not _whole(T, self.servo_period_s):
                    raise ValueError(f"arx_sample_time_s={T}: must be a whole number of servo "
                                     f"periods ({self.servo_period_s} s)")
        if self.greybox:
            if self.greybox_duration_s > self.duration_s + 1e-12:
                raise ValueError(f"greybox_duration_s={self.greybox_duration_s}: must be <= "
                                 f"duration_s={self.duration_s}")
            if self.greybox_trials > self.trials:
                raise ValueError(f"greybox_trials={self.greybox_trials}: must be <= trials="
                                 f"{self.trials}")
            from experiments.greybox import require_sysid
            require_sysid()

    @property
    def magnitudes(self) -> tuple[float, ...]:
        """The perturbation magnitudes (N m at the motor shaft), in the order given."""
        return self.perturbation_std_nm

    def sample_times(self) -> tuple[float, ...]:
        """The ARX model period of each window (s)."""
        if self.arx_sample_time_s is not None:
            values = self.arx_sample_time_s
            return tuple(values) * len(self.window_s) if len(values) == 1 else tuple(values)
        out = []
        for w in self.window_s:
            n = max(1, int(math.floor(min(0.01, w / 50.0) / self.servo_period_s + 1e-9)))
            out.append(n * self.servo_period_s)
        return tuple(out)

    def resolved(self) -> SysidConfig:
        """This config with the automatic ARX model periods written in."""
        return replace(self, arx_sample_time_s=self.sample_times())

    def coupled_model(self) -> mujoco.MjModel:
        return coupling.coupled_model(
            self.limb, pad_stiffness_n_m=self.pad_stiffness_n_m,
            pad_damping_ns_m=self.pad_damping_ns_m, pad_mass_kg=self.pad_mass_kg,
            integrator=self.integrator, timestep_s=self.timestep_s,
            device_friction_nm=self.device_friction_nm)


def _whole(big: float, small: float) -> bool:
    n = big / small
    return abs(n - round(n)) < 1e-6 * max(1.0, n) and round(n) >= 1


# --- operating point and linearisation ------------------------------------------------------


def _isometric_act(model: mujoco.MjModel, data: mujoco.MjData, excitation: dict) -> None:
    """Act states of each testbed muscle at its isometric equilibrium at the current pose.

    ``v = 0`` so ``f_hill = 1``; activation ``a`` solves ``a = clip(u - g_gto a, 0, 1)`` (the
    Golgi tendon organ's steady inhibition, when on; the stretch reflex is silent at the
    reference posture); the filter and SRS lengths sit at ``L_ce = L_mt - stretch(F_max a)``;
    the reflex lags carry their steady input. Simulation settles whatever this misses.
    """
    mujoco.mj_forward(model, data)
    for i, u in excitation.items():
        layout = muscle_act_layout(model, i)
        gain, dyn = model.actuator_gainprm[i], model.actuator_dynprm[i]
        g_gto = model.actuator_user[i, 2] if dyn[6] > 0 and model.nuser_actuator >= 3 else 0.0
        a = min(max(u / (1.0 + g_gto), 0.0), 1.0)           # a = u - g_gto a
        force = gain[0] * a
        l_ce = -float(data.actuator_length[i]) - tendon_stretch_scalar(force, int(dyn[3]), dyn[4])
        for name, index in layout.items():
            if name in ("w1", "w2", "srs_length", "srs_reference"):
                data.act[index] = l_ce
            elif name.startswith("reflex_"):
                data.act[index] = -g_gto * a
        data.act[layout["activation"]] = a


def _excitations(model: mujoco.MjModel, level: float, prefix: str = "") -> dict[int, float]:
    names = tuple(prefix + m for m in coupling.MUSCLES)
    ids = [model.actuator(n).id for n in names]
    return dict(zip(ids, cocontraction_ctrl(model, level, names).tolist(), strict=True))


def settle(model: mujoco.MjModel, ctrl: np.ndarray, excitation: dict, settle_s: float, *,
           reset=None) -> tuple[np.ndarray, dict]:
    """Settle ``model`` at constant ``ctrl`` from the isometric act guess; its state and checks.

    ``reset(model, data)`` puts the initial pose (default ``mujoco.mj_resetData``). Returns the
    ``mjSTATE_INTEGRATION`` state (time set to 0) and ``{"status", "max_abs_qvel",
    "act_rate_max"}``: how stationary the operating point is.
    """
    data = mujoco.MjData(model)
    (reset or (lambda m, d: mujoco.mj_resetData(m, d)))(model, data)
    data.ctrl[:] = ctrl
    _isometric_act(model, data, excitation)
    n = int(round(settle_s / model.opt.timestep))
    info = {"status": "ok"}
    if n:
        rec = simulate(model, np.tile(ctrl, (n, 1)), data=data, record_every=max(1, n))
        if rec.diverged:
            info.update(status="diverged", cause=rec.cause)
    data.time = 0.0
    mujoco.mj_forward(model, data)
    with HillMuscleCallbacks():
        mujoco.mj_forward(model, data)
        act_dot = data.act_dot.copy()
    info["max_abs_qvel"] = float(np.max(np.abs(data.qvel))) if model.nv else 0.0
    info["act_rate_max"] = float(np.max(np.abs(act_dot))) if model.na else 0.0
    state = np.empty(mujoco.mj_stateSize(model, _STATE))
    mujoco.mj_getState(model, data, state, _STATE)
    return state, info


def linearise(model: mujoco.MjModel, state: np.ndarray, ctrl: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """Discrete-time ``(A, B)`` of one physics step at ``state``, Coulomb friction removed.

    ``mujoco.mjd_transitionFD`` with centred differences, on a copy of the model whose
    ``dof_frictionloss`` is zero, with the muscle callbacks installed. State ``x = (dq, dqvel,
    dact)`` (``2 nv + na``), input ``ctrl``.
    """
    smooth = copy.copy(model)
    smooth.dof_frictionloss[:] = 0.0
    data = mujoco.MjData(smooth)
    mujoco.mj_setState(smooth, data, state, _STATE)
    data.ctrl[:] = ctrl
    mujoco.mj_forward(smooth, data)
    nx = 2 * smooth.nv + smooth.na
    a = np.zeros((nx, nx))
    b = np.zeros((nx, smooth.nu))
    with HillMuscleCallbacks():
        if smooth.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4:
            _transition_fd_rk4(smooth, data, a, b)
        else:
            mujoco.mjd_transitionFD(smooth, data, _FD_EPS, True, a, b, None, None)
    return a, b


def _transition_fd_rk4(model: mujoco.MjModel, data: mujoco.MjData, a: np.ndarray,
                       b: np.ndarray) -> None:
    """``mjd_transitionFD``'s centred differences of one ``mj_step``, for RK4 (which MuJoCo's
    own function refuses): the same state ``(dq, dqvel, dact)`` and step ``_FD_EPS``; positions
    are perturbed in the tangent space (``mj_integratePos``, ``mj_differentiatePos``)."""
    nv, na = model.nv, model.na
    start = np.empty(mujoco.mj_stateSize(model, _STATE))
    mujoco.mj_getState(model, data, start, _STATE)
    qpos0, qvel0, act0 = data.qpos.copy(), data.qvel.copy(), data.act.copy()
    ctrl0 = data.ctrl.copy()
    work = mujoco.MjData(model)

    def step(dx: np.ndarray, du: np.ndarray) -> np.ndarray:
        mujoco.mj_setState(model, work, start, _STATE)
        qpos = qpos0.copy()
        mujoco.mj_integratePos(model, qpos, dx[:nv], 1.0)
        work.qpos[:] = qpos
        work.qvel[:] = qvel0 + dx[nv:2 * nv]
        work.act[:] = act0 + dx[2 * nv:]
        work.ctrl[:] = ctrl0 + du
        mujoco.mj_step(model, work)
        out = np.empty(2 * nv + na)
        mujoco.mj_differentiatePos(model, out[:nv], 1.0, qpos0, work.qpos)
        out[nv:2 * nv] = work.qvel
        out[2 * nv:] = work.act
        return out

    nx = 2 * nv + na
    zero_u = np.zeros(model.nu)
    for j in range(nx):
        e = np.zeros(nx)
        e[j] = _FD_EPS
        a[:, j] = (step(e, zero_u) - step(-e, zero_u)) / (2.0 * _FD_EPS)
    zero_x = np.zeros(nx)
    for j in range(model.nu):
        e = np.zeros(model.nu)
        e[j] = _FD_EPS
        b[:, j] = (step(zero_x, e) - step(zero_x, -e)) / (2.0 * _FD_EPS)


def dominant_modes(a: np.ndarray, b: np.ndarray, c: np.ndarray, timestep_s: float,
                   horizon_s: float) -> dict:
    """Eigenvalues of ``(A, b, c)`` as continuous poles, each weighted by how much it shows.

    Weight of mode ``i``: ``|R_i| sum_{k < N} |z_i|^k`` with ``R_i = (c v_i)(w_i^H b) /
    (w_i^H v_i)`` its residue in ``c (zI - A)^-1 b`` and ``N = horizon_s / timestep_s``: the
    envelope of its share of the impulse response summed over the horizon. The dominant pair
    is the heavier of the heaviest complex-conjugate pair and the two heaviest real modes.

    Returns
    -------
    dict
        ``eigenvalues_1_s`` (all, heaviest first, ``[re, im]``), ``weights``, ``dominant``
        (the pair, ``[re, im]``, nearer the origin first), ``dominant_share`` (their part of
        the total weight).
    """
    z, left, right = scipy.linalg.eig(a, left=True, right=True)
    norm = np.einsum("ij,ij->j", left.conj(), right)
    residue = (c @ right) * (left.conj().T @ b) / norm
    n = max(1, int(round(horizon_s / timestep_s)))
    mod = np.abs(z)
    with np.errstate(divide="ignore", invalid="ignore"):
        envelope = np.where(np.abs(1.0 - mod) < 1e-12, float(n), (1.0 - mod**n) / (1.0 - mod))
    weight = np.abs(residue) * envelope
    with np.errstate(divide="ignore"):
        s = np.log(z.astype(complex)) / timestep_s
    order = np.argsort(-weight)
    s, weight = s[order], weight[order]
    real = np.abs(s.imag) <= 1e-9 * np.maximum(np.abs(s), 1.0)
    pair_candidates = [i for i in range(s.size) if not real[i] and s[i].imag > 0]
    best_pair = None
    if pair_candidates:
        i = pair_candidates[0]
        j = int(np.argmin(np.abs(s - np.conj(s[i])) + np.where(np.arange(s.size) == i, 1e30, 0)))
        best_pair = ([i, j], weight[i] + weight[j])
    reals = [i for i in range(s.size) if real[i]][:2]
    best_real = (reals, weight[reals].sum()) if len(reals) == 2 else None
    choice = max((c_ for c_ in (best_pair, best_real) if c_ is not None), key=lambda c_: c_[1])
    pick = sorted(choice[0], key=lambda k: (abs(s[k]), -s[k].imag))
    total = float(weight[np.isfinite(weight)].sum())
    return {"eigenvalues_1_s": _pairs(s), "weights": weight.tolist(),
            "dominant": _pairs(s[pick]), "dominant_share": float(choice[1]) / total if total
            else math.nan}


def _pairs(values) -> list[list[float]]:
    return [[float(complex(v).real), float(complex(v).imag)] for v in np.atleast_1d(values)]


def _complex(pairs) -> np.ndarray:
    return np.array([complex(re, im) for re, im in pairs])


@dataclass
class Truth:
    """MuJoCo's linearisation at one operating point: the reference for the identified poles.

    ``coupled`` and ``limb_alone`` are :func:`dominant_modes` dicts; ``a``, ``b`` the coupled
    scene's discrete transition matrices (``b`` the column of the yaw motor, per N m at q1).
    """

    coupled: dict
    limb_alone: dict
    a: np.ndarray = field(repr=False)
    b: np.ndarray = field(repr=False)
    output_index: int = 0

    def reference(self, compensation: str) -> np.ndarray:
        """The dominant pair the fits are compared with (``limb_alone`` for ``full``)."""
        modes = self.limb_alone if compensation == "full" else self.coupled
        return _complex(modes["dominant"])

    def linear_response(self, torque_nm: np.ndarray, every: int) -> np.ndarray:
        """q1 of the linearised scene under ``torque_nm`` per physics step (N m at q1), sampled
        before step ``0, every, 2 every, ...`` and after the last (as the runner records)."""
        x = np.zeros(self.a.shape[0])
        out = []
        for k, u in enumerate(torque_nm):
            if k % every == 0:
                out.append(x[self.output_index])
            x = self.a @ x + self.b * u
        out.append(x[self.output_index])
        return np.asarray(out)


def limb_alone_linearised(config: SysidConfig, level: float):
    """The limb model alone, settled at co-contraction ``level`` and linearised.

    Returns ``(model, ids, a, b)``: the compiled limb, its :func:`humanarm.limbs.limb_ids` and
    the discrete-time ``mjd_transitionFD`` matrices.
    """
    model = limb_model(config.limb, integrator=config.integrator, timestep_s=config.timestep_s)
    ids = limb_ids(model, config.limb)
    excitation = _excitations(model, level)
    ctrl = np.zeros(model.nu)
    for i, u in excitation.items():
        ctrl[i] = u
    state, _ = settle(model, ctrl, excitation, config.settle_s)
    a, b = linearise(model, state, ctrl)
    return model, ids, a, b


def _limb_alone_truth(config: SysidConfig, level: float, horizon_s: float) -> dict:
    """Dominant modes of the limb alone (its ``applied_torque`` to its hinge angle)."""
    model, ids, a, b = limb_alone_linearised(config, level)
    c = np.zeros(a.shape[0])
    c[ids["dof"]] = 1.0
    gear = float(model.actuator_gear[ids["torque"], 0])
    return dominant_modes(a, b[:, ids["torque"]] / gear, c, model.opt.timestep, horizon_s)


# --- trials -----------------------------------------------------------------------------------


@dataclass
class TrialResult:
    """One trial: its record, the fit per window, and the coupling residuals."""

    seed: list[int]
    status: str
    time_s: np.ndarray = field(repr=False)
    torque_command_nm: np.ndarray = field(repr=False)
    torque_estimate_nm: np.ndarray = field(repr=False)
    q1_rad: np.ndarray = field(repr=False)
    q1_encoder_rad: np.ndarray = field(repr=False)
    limb_angle_rad: np.ndarray = field(repr=False)
    pad_deflection_m: np.ndarray = field(repr=False)
    qpos: np.ndarray = field(repr=False)
    activation: dict = field(repr=False)
    saturated_steps: int = 0
    fits: list = field(default_factory=list)
    residuals: dict = field(default_factory=dict)
    cause: str = ""


@dataclass
class ConditionResult:
    """One (co-contraction, perturbation magnitude) condition: its operating point, truth and
    trials. ``state`` is the settled ``mjSTATE_INTEGRATION`` state every trial starts from and
    ``ctrl`` the controls held there (the muscles' excitations); ``greybox`` the
    :mod:`experiments.greybox` fit when one was asked for."""

    level: float
    excitation: list[float]
    operating_point: dict
    truth: Truth
    trials: list[TrialResult]
    perturbation_std_nm: float = math.nan
    state: np.ndarray | None = field(default=None, repr=False)
    ctrl: np.ndarray | None = field(default=None, repr=False)
    greybox: dict | None = None

    @property
    def label(self) -> str:
        return condition_label(self.level, self.perturbation_std_nm)


def condition_label(level: float, magnitude: float) -> str:
    """``"u=<level> std=<magnitude>"``: how files and recordings name a condition."""
    return f"u={level:g} std={magnitude:g}"


@dataclass
class OperatingPoint:
    """What every magnitude of one co-contraction level shares: the settled state, the controls
    held there, the checks of :func:`settle`, and MuJoCo's linearisation (the truth)."""

    level: float
    excitation: dict[int, float]
    ctrl: np.ndarray = field(repr=False)
    state: np.ndarray = field(repr=False)
    info: dict
    truth: Truth


@dataclass
class SysidResult:
    config: SysidConfig
    conditions: list[ConditionResult]
    device_q1_inertia_kgm2: float
    device_q1_damping_nms: float
    wall_time_s: float
    model: mujoco.MjModel = field(repr=False)
    greybox_wall_time_s: float | None = None


def device_q1_model(config: SysidConfig) -> tuple[float, float]:
    """The device model's q1 inertia (kg m^2, rotor included) and damping (N m s/rad) at q = 0.

    ``M[q1, q1]`` of the device alone (no pad, no limb) from ``mj_fullM``: at the nominal pose
    the yaw direction is decoupled from the arm's plane, so it is the inertia a tangential push
    of the thimble meets.
    """
    spec = device.phantom_spec(scene=False, friction_nm=config.device_friction_nm)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    yaw = int(model.joint(device.MOTOR_JOINTS[0]).dofadr[0])
    return float(full[yaw, yaw]), float(model.dof_damping[yaw])


def _torque_estimate(command_nm: np.ndarray, encoder_rad: np.ndarray, servo_s: float,
                     friction_nm: float, cpr: float, compensation: str) -> np.ndarray:
    if compensation == "none" or friction_nm == 0.0:
        return command_nm.copy()
    lag = max(1, int(round(_VELOCITY_WINDOW_S / servo_s)))
    moved = np.zeros_like(encoder_rad)
    moved[lag:] = encoder_rad[lag:] - encoder_rad[:-lag]
    sign = np.where(np.abs(moved) > 1.5 / cpr, np.sign(moved), 0.0)
    return command_nm - friction_nm * sign


def _fit(t, torque, angle, window, sample_time, compensation, device_jb):
    """One window's ARX fit as a JSON-friendly dict (poles nearer the origin first)."""
    try:
        with np.errstate(divide="ignore", invalid="ignore"):   # z = 0 or a Nyquist pole
            idn = identify(t, torque, angle, window_s=window, sample_time_s=sample_time)
    except ValueError as exc:
        return {"status": "failed", "cause": str(exc)}
    poles = np.asarray(idn.continuous_poles)
    so = idn.second_order
    out = {"status": "ok", "window_s": list(idn.window_s), "sample_time_s": idn.sample_time_s,
           "identified_poles": _pairs(poles), "fit": idn.fit.as_dict()}
    if compensation == "full" and so is not None and np.isfinite(so.inertia):
        j_limb = so.inertia - device_jb[0]
        b_limb = so.damping - device_jb[1]
        if j_limb > 0:
            poles = np.roots([j_limb, b_limb, so.stiffness]).astype(complex)
            so = second_order_parameters(poles, high_frequency_gain=1.0 / j_limb)
        else:
            so = None
            poles = np.array([complex(math.nan, math.nan)] * 2)
    if np.all(np.isfinite(poles)):
        poles = np.array(sorted(poles, key=lambda p: (abs(p), -p.imag)))
    out["poles"] = _pairs(poles)
    params = so.as_dict() if so is not None else {}
    for key in ("model", "natural_frequency_rad_s", "damping_ratio", "inertia", "damping",
                "stiffness", "integrator_gain", "time_constant_s"):
        out[key] = params.get(key)
    out["model"] = out["model"] or "unphysical"
    out["K"] = out.pop("integrator_gain")
    out["tau_s"] = out.pop("time_constant_s")
    return out


def _relative_error(poles: np.ndarray, truth: np.ndarray) -> float:
    """Largest relative distance of two poles from two true ones, best pairing."""
    if poles.size != 2 or not np.all(np.isfinite(poles)):
        return math.nan
    errors = [max(abs(poles[0] - truth[i]) / abs(truth[i]),
                  abs(poles[1] - truth[1 - i]) / abs(truth[1 - i])) for i in (0, 1)]
    return float(min(errors))


def _kinematics(model, layout, qpos):
    """Per sample: tangential pad deflection (m) and the worst coupling residuals."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos[0]
    mujoco.mj_kinematics(model, data)
    yaw = model.joint(device.MOTOR_JOINTS[0]).id
    tangent = np.cross(data.xaxis[yaw], data.site_xpos[layout.thimble_site] - data.xanchor[yaw])
    tangent /= np.linalg.norm(tangent)
    deflection = np.empty(qpos.shape[0])
    worst: dict[str, float] = {}
    for k, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        deflection[k] = coupling.pad_deflection(model, data, layout) @ tangent
        for key, value in coupling.coupling_residuals(model, data, layout).items():
            worst[key] = max(worst.get(key, 0.0), value)
    return deflection, worst


def operating_point(config: SysidConfig, model: mujoco.MjModel, level: float
                    ) -> OperatingPoint:
    """Settle the coupled ``model`` at co-contraction ``level`` and linearise it there."""
    layout = coupling.CoupledLayout.from_model(model)
    h = model.opt.timestep
    excitation = _excitations(model, level, coupling.LIMB_PREFIX)
    ctrl0 = np.zeros(model.nu)
    for i, u in excitation.items():
        ctrl0[i] = u
    state, op = settle(model, ctrl0, excitation, config.settle_s, reset=coupling.reset_coupled)
    horizon = max(config.window_s)
    a, b = linearise(model, state, ctrl0)
    c = np.zeros(a.shape[0])
    c[layout.yaw_dof] = 1.0
    b_q1 = b[:, layout.yaw_actuator] / layout.yaw_gear
    truth = Truth(coupled=dominant_modes(a, b_q1, c, h, horizon),
                  limb_alone=_limb_alone_truth(config, level, horizon), a=a, b=b_q1,
                  output_index=layout.yaw_dof)
    return OperatingPoint(level, excitation, ctrl0, state, op, truth)


def run_condition(config: SysidConfig, model: mujoco.MjModel, level: float, *,
                  device_jb: tuple[float, float], progress: str | None = None,
                  magnitude: float | None = None, point: OperatingPoint | None = None
                  ) -> ConditionResult:
    """Run and fit every trial at co-contraction ``level`` and perturbation ``magnitude``.

    ``magnitude`` (N m at the motor shaft) defaults to the config's first; ``point`` (from
    :func:`operating_point`, shared by every magnitude of the level) is computed when not
    given.
    """
    magnitude = config.magnitudes[0] if magnitude is None else float(magnitude)
    point = point if point is not None else operating_point(config, model, level)
    layout = coupling.CoupledLayout.from_model(model)
    h = model.opt.timestep
    every = int(round(config.servo_period_s / h))
    excitation, ctrl0, state, op, truth = (point.excitation, point.ctrl, point.state,
                                           point.info, point.truth)
    reference = truth.reference(config.device_compensation)
    cpr = counts_per_rad(layout.yaw_gear)
    limit = float(model.actuator_ctrlrange[layout.yaw_actuator, 1])
    friction = float(model.dof_frictionloss[layout.yaw_dof])
    muscles = {name: model.actuator(coupling.LIMB_PREFIX + name).id for name in coupling.MUSCLES}
    act_index = {name: muscle_act_layout(model, i)["activation"] for name, i in muscles.items()}
    n = int(round(config.duration_s / h))
    t_mid = (np.arange(n) + 0.5) * h
    trials = []
    for j in range(config.trials):
        seed = [config.seed, j]
        steps = random_torque_steps(config.duration_s, period_s=config.step_period_s,
                                    std=magnitude, seed=np.random.SeedSequence(seed))
        command = steps(t_mid)
        saturated = int(np.count_nonzero(np.abs(steps.levels) > limit))
        command = np.clip(command, -limit, limit)
        controls = np.tile(ctrl0, (n, 1))
        controls[:, layout.yaw_actuator] = command
        data = mujoco.MjData(model)
        mujoco.mj_setState(model, data, state, _STATE)
        mujoco.mj_forward(model, data)
        rec = simulate(model, controls, data=data, record_every=every,
                       progress=f"{progress} trial {j + 1}/{config.trials}" if progress else None)
        t = rec.time_s
        q1 = rec.qpos[:, layout.yaw_qpos]
        encoder = quantise(q1, cpr)
        encoder = encoder - encoder[0]
        tau_cmd = rec.ctrl[:, layout.yaw_actuator] * layout.yaw_gear
        tau_est = _torque_estimate(tau_cmd, encoder, config.servo_period_s, friction, cpr,
                                   config.device_compensation)
        deflection, residuals = _kinematics(model, layout, rec.qpos)
        trial = TrialResult(
            seed=seed, status=rec.status, cause=rec.cause, time_s=t,
            torque_command_nm=tau_cmd, torque_estimate_nm=tau_est, q1_rad=q1,
            q1_encoder_rad=encoder, limb_angle_rad=rec.qpos[:, layout.limb_qpos],
            pad_deflection_m=deflection, qpos=rec.qpos,
            activation={name: rec.act[:, k] for name, k in act_index.items()},
            saturated_steps=saturated, residuals=residuals)
        if not rec.diverged:
            linear = truth.linear_response(command * layout.yaw_gear, every)
            t1 = first_step_time(t, tau_cmd)
            for window, sample_time in zip(config.window_s, config.sample_times(), strict=True):
                span = (t1, t1 + window)
                fit = _fit(t, tau_est, encoder, span, sample_time, config.device_compensation,
                           device_jb)
                lin = _fit(t, tau_cmd, linear, span, sample_time,
                           "full" if config.device_compensation == "full" else "none",
                           device_jb)
                fit["window"] = window
                fit["linearised_arx_poles"] = lin.get("poles")
                fit["relative_error"] = _relative_error(_complex(fit["poles"]), reference) \
                    if fit["status"] == "ok" else None
                fit["linearised_arx_relative_error"] = _relative_error(
                    _complex(lin["poles"]), reference) if lin["status"] == "ok" else None
                trial.fits.append(fit)
        trials.append(trial)
    return ConditionResult(level=level, excitation=[excitation[i] for i in sorted(excitation)],
                           operating_point=op, truth=truth, trials=trials,
                           perturbation_std_nm=magnitude, state=state.copy(),
                           ctrl=ctrl0.copy())


def simulate_sysid(config: SysidConfig, *, progress: bool = False) -> SysidResult:
    """Every condition and trial of ``config`` (module docstring); no files written.

    Conditions run level by level, each level's magnitudes in the order given (one settled
    operating point and linearisation per level). With ``greybox`` on, each condition is then
    fitted by :func:`experiments.greybox.fit_condition`; its wall time is the result's
    ``greybox_wall_time_s`` (included in ``wall_time_s``).
    """
    config = config.resolved()
    start = time.perf_counter()
    model = config.coupled_model()
    device_jb = device_q1_model(config)
    several = len(config.magnitudes) > 1
    conditions = []
    for level in config.cocontraction:
        point = operating_point(config, model, level)
        for magnitude in config.magnitudes:
            label = condition_label(level, magnitude) if several else f"u={level:g}"
            conditions.append(run_condition(config, model, level, device_jb=device_jb,
                                            progress=label if progress else None,
                                            magnitude=magnitude, point=point))
    greybox_s = None
    if config.greybox:
        from experiments.greybox import fit_condition

        t0 = time.perf_counter()
        for cond in conditions:
            cond.greybox = fit_condition(config, cond, model=model).as_dict()
        greybox_s = time.perf_counter() - t0
    return SysidResult(config, conditions, device_jb[0], device_jb[1],
                       time.perf_counter() - start, model, greybox_wall_time_s=greybox_s)


# --- summary ----------------------------------------------------------------------------------


def _stats(values) -> dict:
    v = np.asarray([x for x in values if x is not None], dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"n": 0, "median": None, "mean": None, "std": None, "min": None, "max": None}
    return {"n": int(v.size), "median": float(np.median(v)), "mean": float(np.mean(v)),
            "std": float(np.std(v, ddof=1)) if v.size > 1 else 0.0, "min": float(v.min()),
            "max": float(v.max())}


def _window_summary(fits: list[dict], truth: np.ndarray) -> dict:
    ok = [f for f in fits if f["status"] == "ok"]
    out = {"trials_fitted": len(ok), "trials_failed": len(fits) - len(ok)}
    for k, name in enumerate(("pole_1", "pole_2")):
        out[name] = {"real": _stats(f["poles"][k][0] for f in ok),
                     "imag": _stats(f["poles"][k][1] for f in ok),
                     "modulus": _stats(math.hypot(*f["poles"][k]) for f in ok)}
    for key in ("K", "tau_s", "natural_frequency_rad_s", "damping_ratio", "inertia",
                "damping", "stiffness"):
        out[key] = _stats(f[key] for f in ok)
    models = [f["model"] for f in ok]
    out["readings"] = {m: models.count(m) for m in sorted(set(models), key=str)}
    out["unstable_fits"] = sum(any(p[0] > 0 for p in f["poles"]) for f in ok)
    errors = [f["relative_error"] for f in ok]
    lin_errors = [f["linearised_arx_relative_error"] for f in ok]
    out["agreement"] = {
        "truth_poles": _pairs(truth),
        "relative_error": _stats(errors),
        "linearised_arx_relative_error": _stats(lin_errors),
        "reading": "relative_error: max over the two poles of |s_fit - s_true| / |s_true| "
                   "(best pairing); linearised_arx_relative_error: the same for the ARX fit of "
                   "the linearised scene's response to the same torque (model-order part)",
    }
    return out


def _second_pole_shift(conditions: list[dict], windows) -> dict | None:
    """How the pole farther from the origin moves from the lowest level to the highest."""
    if len(conditions) < 2:
        return None
    lo = min(conditions, key=lambda c: c["cocontraction"])
    hi = max(conditions, key=lambda c: c["cocontraction"])
    truth_lo = _complex(lo["truth_poles"])[1]
    truth_hi = _complex(hi["truth_poles"])[1]
    out = {"from_cocontraction": lo["cocontraction"], "to_cocontraction": hi["cocontraction"],
           "truth": {"from": _pairs(truth_lo)[0], "to": _pairs(truth_hi)[0],
                     "modulus_change_1_s": float(abs(truth_hi) - abs(truth_lo)),
                     "real_part_change_1_s": float(truth_hi.real - truth_lo.real)},
           "windows": []}
    for k, w in enumerate(windows):
        m_lo = lo["windows"][k]["pole_2"]["modulus"]["median"]
        m_hi = hi["windows"][k]["pole_2"]["modulus"]["median"]
        r_lo = lo["windows"][k]["pole_2"]["real"]["median"]
        r_hi = hi["windows"][k]["pole_2"]["real"]["median"]
        entry = {"window_s": w, "modulus_from": m_lo, "modulus_to": m_hi,
                 "real_from": r_lo, "real_to": r_hi}
        if None not in (m_lo, m_hi):
            entry["modulus_change_1_s"] = m_hi - m_lo
            entry["same_direction_as_truth"] = bool(
                np.sign(m_hi - m_lo) == np.sign(abs(truth_hi) - abs(truth_lo)))
        out["windows"].append(entry)
    return out


def _share(truth: Truth, compensation: str) -> float:
    modes = truth.limb_alone if compensation == "full" else truth.coupled
    return float(modes["dominant_share"])


def summarise(result: SysidResult) -> dict:
    """The headline numbers of a run as a JSON-friendly dict (``summary.json``)."""
    cfg = result.config
    status = "ok"
    conditions = []
    worst: dict[str, float] = {}
    for cond in result.conditions:
        reference = cond.truth.reference(cfg.device_compensation)
        trials = []
        for trial in cond.trials:
            if trial.status != "ok":
                status = "diverged"
            for key, value in trial.residuals.items():
                worst[key] = max(worst.get(key, 0.0), value)
            trials.append({"seed": trial.seed, "status": trial.status, "cause": trial.cause,
                           "saturated_steps": trial.saturated_steps,
                           "max_abs_q1_rad": float(np.max(np.abs(trial.q1_rad - trial.q1_rad[0]))),
                           "max_abs_pad_deflection_m": float(np.max(np.abs(
                               trial.pad_deflection_m))),
                           "residuals": trial.residuals, "fits": trial.fits})
        windows = []
        for k, w in enumerate(cfg.window_s):
            fits = [t.fits[k] for t in cond.trials if len(t.fits) > k]
            windows.append({"window_s": w, "sample_time_s": cfg.sample_times()[k],
                            **_window_summary(fits, reference)})
        entry = {
            "cocontraction": cond.level, "perturbation_std_nm": cond.perturbation_std_nm,
            "label": cond.label, "excitation": cond.excitation,
            "operating_point": cond.operating_point,
            "truth": {"compared_with": "limb_alone" if cfg.device_compensation == "full"
                      else "coupled", "coupled": cond.truth.coupled,
                      "limb_alone": cond.truth.limb_alone},
            "truth_poles": _pairs(reference),
            "truth_is_second_order": bool(_share(cond.truth, cfg.device_compensation)
                                          >= _SECOND_ORDER_SHARE),
            "windows": windows, "trials": trials}
        if cond.greybox is not None:
            entry["greybox"] = cond.greybox
        conditions.append(entry)
    first = [c for c in conditions if c["perturbation_std_nm"] == cfg.magnitudes[0]]
    out = {
        "status": status,
        "limb": cfg.limb,
        "device_compensation": cfg.device_compensation,
        "coupling": "rigid weld" if cfg.pad_stiffness_n_m is None else
        f"pad {cfg.pad_stiffness_n_m:g} N/m, {cfg.pad_damping_ns_m:g} N s/m",
        "arx_sample_time_s": list(cfg.sample_times()),
        "device_q1_inertia_kgm2": result.device_q1_inertia_kgm2,
        "device_q1_damping_nms": result.device_q1_damping_nms,
        "encoder_resolution_rad": 1.0 / counts_per_rad(
            float(result.model.actuator(device.MOTOR_JOINTS[0]).gear[0])),
        "coupling_residuals_max": worst,
        "perturbation_std_nm": list(cfg.magnitudes),
        "second_pole_shift": _second_pole_shift(first, cfg.window_s),
        "conditions": conditions,
        "wall_time_s": result.wall_time_s,
        "units": {"poles": "1/s, [real, imag]", "K": "rad/(N m s) at q1", "tau_s": "s",
                  "inertia": "kg m^2 at q1", "damping": "N m s/rad at q1",
                  "stiffness": "N m/rad at q1", "perturbation_std_nm": "N m at the motor shaft"},
    }
    if len(cfg.magnitudes) > 1:
        out["second_pole_shift_reading"] = (
            f"over the co-contraction levels at perturbation_std_nm={cfg.magnitudes[0]:g}; "
            "second_pole_shift_by_magnitude has every magnitude")
        out["second_pole_shift_by_magnitude"] = [
            {"perturbation_std_nm": m, **(_second_pole_shift(
                [c for c in conditions if c["perturbation_std_nm"] == m], cfg.window_s) or {})}
            for m in cfg.magnitudes]
        out["magnitude_effect"] = _magnitude_effect(conditions, cfg)
    if result.greybox_wall_time_s is not None:
        out["greybox"] = {"structure": cfg.greybox_structure, "trials": cfg.greybox_trials,
                          "duration_s": cfg.greybox_duration_s,
                          "starts": list(cfg.greybox_starts),
                          "wall_time_s": result.greybox_wall_time_s,
                          "units": {"stiffness": "N m/rad", "damping": "N m s/rad",
                                    "inertia": "kg m^2", "reading": "about the studied hinge"}}
    return out


_MAGNITUDE_KEYS = ("natural_frequency_rad_s", "damping_ratio", "stiffness", "damping",
                   "inertia", "K", "tau_s")


def _magnitude_effect(conditions: list[dict], cfg: SysidConfig) -> list[dict]:
    """Per level and window: the median fit at each magnitude, and smallest-to-largest ratios.

    The truth (a linearisation at the operating point) is the same for every magnitude; what
    moves is the fits: friction, quantisation, saturation and the limb's nonlinearity.
    """
    out = []
    for level in dict.fromkeys(c["cocontraction"] for c in conditions):
        rows = sorted((c for c in conditions if c["cocontraction"] == level),
                      key=lambda c: c["perturbation_std_nm"])
        windows = []
        for k, w in enumerate(cfg.window_s):
            by = []
            for c in rows:
                win = c["windows"][k]
                entry = {"perturbation_std_nm": c["perturbation_std_nm"],
                         "pole_2_modulus": win["pole_2"]["modulus"]["median"],
                         "pole_2_real": win["pole_2"]["real"]["median"],
                         "relative_error": win["agreement"]["relative_error"]["median"],
                         "saturated_steps": sum(t["saturated_steps"] for t in c["trials"]),
                         "max_abs_q1_rad": max(t["max_abs_q1_rad"] for t in c["trials"])}
                entry.update({key: win[key]["median"] for key in _MAGNITUDE_KEYS})
                by.append(entry)
            ratios = {}
            for key in ("pole_2_modulus", "natural_frequency_rad_s", "stiffness", "damping",
                        "inertia"):
                lo, hi = by[0][key], by[-1][key]
                ratios[key] = hi / lo if lo not in (None, 0) and hi is not None else None
            windows.append({"window_s": w, "by_magnitude": by,
                            "largest_over_smallest": ratios})
        out.append({"cocontraction": level, "truth_poles": rows[0]["truth_poles"],
                    "windows": windows})
    return out


# --- files --------------------------------------------------------------------------------------


def sysid_trace(result: SysidResult) -> Trace:
    """Every trial's channels on one time base (``c<i>_t<j>_<channel>``, ``i`` the condition:
    the level, or with several magnitudes the (level, magnitude) pair in run order)."""
    first = result.conditions[0].trials[0]
    n = min(t.time_s.size for c in result.conditions for t in c.trials)
    trace = Trace(first.time_s[:n])
    several = len(result.config.magnitudes) > 1
    for i, cond in enumerate(result.conditions):
        size = f", perturbation std {cond.perturbation_std_nm:g} N m" if several else ""
        for j, trial in enumerate(cond.trials):
            tag = f"c{i}_t{j}"
            what = f"(co-contraction {cond.level:g}{size}, trial {j}, seed {trial.seed})"
            trace.add(f"{tag}_torque", trial.torque_command_nm[:n], "N m",
                      f"commanded q1 torque, gear x motor command {what}")
            trace.add(f"{tag}_torque_estimate", trial.torque_estimate_nm[:n], "N m",
                      f"torque estimate the fit used {what}")
            trace.add(f"{tag}_q1_encoder", trial.q1_encoder_rad[:n], "rad",
                      f"q1 as the encoder reads it, zeroed at the first step {what}")
            trace.add(f"{tag}_q1", trial.q1_rad[:n], "rad", f"true q1 {what}")
            trace.add(f"{tag}_limb_angle", trial.limb_angle_rad[:n], "rad",
                      f"studied hinge angle {what}")
            trace.add(f"{tag}_pad_deflection", trial.pad_deflection_m[:n], "m",
                      f"pad stretch along the yaw tangent, contact minus thimble {what}")
        for name, act in cond.trials[0].activation.items():
            trace.add(f"c{i}_{name}_activation", act[:n], "1",
                      f"{name} activation, trial 0 (co-contraction {cond.level:g}{size})")
    return trace


def log_sysid_recording(result: SysidResult, trace: Trace, path: Path, *,
                        spawn: bool = False) -> None:
    """Traces grouped per level, and the 3D coupled scene of each level's first trial."""
    from experiments import rerun_log

    groups: dict[str, list[str]] = {}
    several = len(result.config.magnitudes) > 1
    labels = [cond.label if several else f"u={cond.level:g}" for cond in result.conditions]
    for i, cond in enumerate(result.conditions):
        label = labels[i]
        for group, channels in (("torque", ("torque", "torque_estimate")),
                                ("q1", ("q1_encoder", "q1")), ("limb angle", ("limb_angle",)),
                                ("pad deflection", ("pad_deflection",))):
            groups[f"{label} {group}"] = [f"c{i}_t{j}_{channel}" for j in range(len(cond.trials))
                                          for channel in channels]
        groups[f"{label} activation"] = [f"c{i}_{m}_activation" for m in coupling.MUSCLES]
    model = result.model
    lines = []
    for muscle in coupling.MUSCLES:
        a, b = (coupling.LIMB_PREFIX + f"{muscle}_{end}" for end in ("origin", "insertion"))
        if all(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, s) >= 0 for s in (a, b)):
            lines.append((muscle, a, b))
    shown = [g for g in groups if g.startswith(labels[0] + " ")]
    rec = rerun_log.open_recording(path, recording_name="sysid", spawn=spawn)
    rec.send_blueprint(rerun_log.blueprint(shown, scene_root="scene/c0"))
    rerun_log.log_trace(rec, trace, groups=groups)
    n = trace.time_s.size
    for i, cond in enumerate(result.conditions):
        trial = cond.trials[0]
        values = {name: trial.activation[name][:n] for name, _, _ in lines}
        rerun_log.log_mujoco_scene(rec, model, trace.time_s, trial.qpos[:n],
                                   root=f"scene/c{i}", rate_hz=result.config.scene_rate_hz,
                                   lines=lines, line_values=values)
    rec.flush()


def run_sysid(config: SysidConfig, folder: Path, *, spawn: bool = False) -> dict:
    """Simulate, fit, and write trace, pole map and recording into ``folder``; the summary."""
    from experiments.plots_sysid import pole_map_figure

    result = simulate_sysid(config, progress=True)
    summary = summarise(result)
    trace = sysid_trace(result)
    trace.save(folder / "trace.npz")
    pole_map_figure(summary, folder / "pole_map.png")
    log_sysid_recording(result, trace, folder / "recording.rrd", spawn=spawn)
    return summary

