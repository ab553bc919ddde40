"""At which co-contraction does a servo-rendered spring on the PHANToM start to oscillate?

``testbed run onset`` couples the PHANToM to a splinted limb (:func:`phantom.coupling.
coupled_spec`, ``limb`` wrist, finger or elbow; a compliant pad by default) and renders, on the
1 kHz sampled servo (backward-difference velocity, ``d`` samples of delay, saturation at the
motor's ``ctrlrange``, zero-order hold; compiled into MuJoCo's control callback by
:class:`phantom.compiled_servo.CompiledServo`, bit-identical to :class:`phantom.servo.ServoLoop`,
which runs it for the RK4 integrator), a controller on the base joint ``q1``:

``controller=spring`` (default)
    :class:`phantom.controllers.VirtualSpringDamper` anchored at the settled ``q1``:
    ``tau = -K (q1 - q1_0) - B v`` (``K`` in N m/rad, ``B`` in N m s/rad at ``q1``; the motor
    command is ``tau / gear``). Joint space rather than ``J^T F`` at the thimble: with motors 2
    and 3 idle only ``q1`` is actuated and the studied limb joint moves along the thimble's yaw
    tangent (:mod:`phantom.coupling`), so a Cartesian spring along that tangent is this spring
    with ``K = k r^2`` (``r`` the thimble's distance from the yaw axis), and the linear theory
    needs no Jacobian.
``controller=wall``
    :class:`phantom.controllers.VirtualWall`, the same law while ``q1 > q1_0`` and zero outside
    (a unilateral wall whose surface is at the operating point). The theory is the engaged
    side's (the spring's); each run starts inside the wall. With the surface at the operating
    point the loop is engaged half of each cycle only, and it is not the theory's: the wall
    can stay stable where the engaged linear loop is unstable (``onset_theory`` is then an
    engaged-side bound, not a prediction).

The device (``device``):

``realistic`` (default)
    the PHANToM with its published nonlinearities: Coulomb friction 0.01 N m and viscous
    damping 0.0005 N m s/rad at each joint (the model's own values, Cavusoglu et al. 2002 as
    transcribed in :class:`phantom.params.PhantomParams`); the encoders' 4096 counts a motor
    revolution (Sensable's 1024-line quadrature encoders) through the 13.3 capstan, a count of
    ``2 pi / (4096 x 13.3)`` = 1.153e-4 rad at ``q1``, read as the incremental counter does
    (rounded down, the servo's ``encoder_resolution``); the motor's torque limit, the model's
    ``ctrlrange`` of 0.129 N m (the Maxon RE25's stall torque: the peak the amplifier drives in
    a tick; the continuous 0.0286 N m is a thermal rating over minutes, settable through
    ``motor_torque_limit_nm``). A run starts 0.05 rad off.
``ideal``
    the linear device the theory describes, as before this key existed: the same viscous
    damping and motor limit, no friction, an exact encoder, a start 2 mrad off.

``device_friction_nm``, ``encoder_counts_per_rev``, ``motor_torque_limit_nm`` and
``initial_offset_rad`` override the device's value one by one (``none``: the device's).

Why the realistic device starts 0.05 rad off: friction makes the onset depend on how large the
disturbance is. Friction's describing function is a damper ``4 f_c / (pi w A)`` that weakens as
the amplitude ``A`` grows, so above the linear onset an oscillation decays below a threshold
amplitude and grows above it (to the motor limit's stable cycle); the threshold falls with the
co-contraction (DF: 73 mrad at 0.7, 48 mrad at 1 for the default wrist). From 2 mrad no onset
is found up to co-contraction 1 (small disturbances stick); 0.05 rad (about 11 mm at the
thimble) is the smallest of :data:`DF_OFFSETS_RAD` from which the default wrist shows one. The
summary gives the describing functions' onset for each of :data:`DF_OFFSETS_RAD`, and the
simulated verdict at the top level from 2 mrad, so the offset's effect is in every run.

The person co-contracts at ``level`` in [0, 1] (``humanarm.limbs.cocontraction_ctrl``, torque
balanced, so the posture does not change). Each level is settled without the servo
(:func:`experiments.scenes.operating_point.settle`, the spring exerts nothing there) and then

theory
    the scene is linearised at the settled state
    (:func:`experiments.scenes.operating_point.linearise`, centred differences of one physics step
    ``h``, friction removed), held over the servo period (``Phi = A^n``, ``Gamma = sum_{i<n} A^i
    b``, ``n = T / h``: the zero-order hold of the simulator itself, integrator included), closed
    with the sampled controller (``c_k = -(K y_k + B (y_k - y_{k-1}) / T) / gear``, applied at ``k +
    d``) and the spectral radius of the closed loop taken; ``onset_theory`` is the level where it
    crosses 1 (bisection on the linear model, to ``tolerance``).
simulation
    the closed loop is run for ``duration_s`` from the settled state with ``q1`` displaced by
    ``initial_offset_rad``; :func:`experiments.analysis.limit_cycle.detect_limit_cycle` on ``q1``
    over ``[verdict_settle_s, duration_s]`` gives the verdict (unstable: ``limit_cycle`` or
    ``diverged``, i.e. not decaying faster than ``growth_rate_tolerance_per_s``), amplitude,
    growth rate and
    frequency. A coarse sweep over ``points`` levels (parallel jobs of
    :func:`experiments.framework.sweep.run_jobs`) then bisection between the last stable and the
    first unstable level to ``tolerance`` give ``onset_sim``.

Why an onset exists (docs/design.md section 5): behind a compliant pad a relaxed limb moves with
the device and its damping adds to the device's; once the muscles are much stiffer than the
pad the limb acts as ground, its damping is hidden, and the critical stiffness falls. The
defaults (wrist, 200 N/m / 0.5 N s/m pad, ``d = 1``, ``K = 17`` N m/rad) were chosen from the
theory: its critical ``K`` is 18.1 N m/rad relaxed, rises to 25.6 at level 0.5 (the wrist's
own damping grows), and past 0.6 a second mode takes over at 16.4, falling to 14.8 at level 1.
Measured with the defaults: ``onset_theory`` = ``onset_sim`` = 0.578 (the same bracket),
oscillation at 11.9 Hz in both, in about 3 s on 2 cores.

The physics step: RK4 at 1 ms (one step a servo tick) is converged for the onset, which is a
balance of small dampings: the theory's onset is 0.5771 at 1, 0.5 and 0.25 ms alike. A
first-order integrator is not: implicitfast, whose numerical damping ``w^2 h / 2`` (1.4 1/s at
12 Hz and 0.5 ms) outweighs the loop's margin, hides this onset altogether at 0.5 ms (the
coupled scene's default step) and gives 0.681, 0.616 and 0.595 at 0.25, 0.125 and 0.0625 ms,
converging at first order to RK4's value (``tests/experiments/studies/test_onset.py``).

Beside the simulation the summary reports, for the spring, what theory predicts: the ideal
device's linear onset by MuJoCo's linearisation (``onset_theory``, above) and by the independent
model of :mod:`experiments.references.phantom` (Cavusoglu's PHANToM and the limb's analytic
linearisation, no MuJoCo: ``onset_independent``), and the describing functions of the device
that runs on that independent loop (:func:`experiments.analysis.describing.device_radius`:
friction, encoder and motor limit together): the onset for the run's start (``onset_df``), at
each sweep level whether the start grows (``df_existence`` against the simulated verdicts) and
the predicted cycles, and (``cycle_check``) the stable cycle at the top level against a run of
``cycle_check_s`` started beside it.

Files: ``summary.json``, ``onset.png`` (verdict and amplitude against co-contraction with the
onsets, the describing functions' cycles, the spectral radius), ``trace.npz`` (the two runs
bracketing the onset),
``recording.rrd``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np

from experiments.analysis import describing as dfm
from experiments.analysis.limit_cycle import LimitCycleVerdict, detect_limit_cycle
from experiments.framework.config import Size, config_to_dict, param, run_sizes
from experiments.framework.headline import Row
from experiments.framework.plots import loop_figures, save_figure
from experiments.framework.progress import progress as _progress
from experiments.framework.sweep import Checkpoints, config_key, run_jobs
from experiments.framework.trace import Trace
from experiments.references.phantom import LoopModel, independent_onset
from experiments.scenes.operating_point import STATE, excitations, linearise, settle
from humanarm.callbacks import HillMuscleCallbacks
from humanarm.elbow import INTEGRATORS
from phantom import coupling
from phantom.compiled_servo import make_servo
from phantom.controllers import VirtualSpringDamper, VirtualWall
from phantom.encoder import counts_per_rad
from phantom.params import PhantomParams
from phantom.servo import substeps_per_period

__all__ = ["CONTROLLERS", "DEVICES", "DEVICE_DEFAULTS", "OnsetConfig", "device_of",
           "device_text", "OperatingPoint", "operating_point", "closed_loop",
           "spectral_radius", "open_loop", "theory_at", "loop_model", "nonlinearities",
           "predictions", "cycle_check", "start_closed_loop", "simulate_level",
           "run_onset",
           "headline"]

CONTROLLERS = ("spring", "wall")
DEVICES = ("realistic", "ideal")

_P = PhantomParams()
DEVICE_DEFAULTS = {
    "realistic": {"device_friction_nm": _P.joint_friction_nm,
                  "encoder_counts_per_rev": _P.encoder_counts_per_rev,
                  "initial_offset_rad": 0.05},
    "ideal": {"device_friction_nm": 0.0, "encoder_counts_per_rev": 0,
              "initial_offset_rad": 0.002},
}
"""What ``device`` sets, key by key, where the key itself is ``none`` (module docstring):
friction and encoder from :class:`phantom.params.PhantomParams` (Cavusoglu et al. 2002;
Sensable's 1024-line encoders), the start's offset chosen per device (docs/theory.md)."""


def _device_value(config, key: str):
    value = getattr(config, key)
    return DEVICE_DEFAULTS[config.device][key] if value is None else value


def _default_limb() -> str:
    limbs = coupling.available_limbs()
    return "wrist" if "wrist" in limbs else limbs[0]


@dataclass(frozen=True)
class OnsetConfig:
    """Every parameter of the onset experiment (SI units; module docstring)."""

    limb: str = param(_default_limb(), "limb splinted to the thimble",
                      choices=coupling.available_limbs())
    controller: str = param("spring", "virtual spring-damper or unilateral wall on q1",
                            choices=CONTROLLERS)
    stiffness_nm_rad: float = param(17.0, "controller stiffness K at q1", unit="N m/rad", gt=0)
    damping_nms_rad: float = param(0.0, "controller damping B at q1, on the estimated "
                                   "velocity", unit="N m s/rad")
    period_s: float = param(1e-3, "servo period T", unit="s", gt=0, le=0.01)
    delay_samples: int = param(1, "computation delay d in servo periods", ge=0, le=20)
    pad_stiffness_n_m: float | None = param(200.0, "pad stiffness between thimble and limb "
                                            "(none: a stiff weld)", unit="N/m", gt=0)
    pad_damping_ns_m: float = param(0.5, "pad damping", unit="N s/m", ge=0)
    pad_mass_kg: float = param(coupling.DEFAULT_PAD_MASS_KG, "mass of the pad", unit="kg",
                               gt=0)
    device: str = param("realistic", "the PHANToM: realistic (its published Coulomb friction, "
                        "4096-count encoders, motor torque limit) or ideal (frictionless, "
                        "exact encoder: the linear device of the theory)", choices=DEVICES)
    device_friction_nm: float | None = param(None, "Coulomb friction of each device joint "
                                             "(none: the device's, 0.01 realistic, 0 ideal)",
                                             unit="N m", ge=0, le=10)
    encoder_counts_per_rev: int | None = param(None, "encoder counts a motor revolution (0: "
                                               "exact; none: the device's, 4096 realistic, "
                                               "0 ideal)", ge=0, le=2**31)
    motor_torque_limit_nm: float | None = param(None, "limit of the motor command (none: "
                                                "the model's ctrlrange, 0.129 N m, the motor's "
                                                "peak torque, on both devices)", unit="N m",
                                                gt=0, le=100)
    timestep_s: float = param(1e-3, "physics timestep (divides period_s); the default is "
                              "converged with rk4 (module docstring)", unit="s", gt=0, le=0.001)
    integrator: str = param("rk4", "MuJoCo integrator", choices=INTEGRATORS)
    points: int = param(11, "levels of the coarse sweep over [0, 1]", ge=2, le=201)
    tolerance: float = param(0.01, "co-contraction bracket width at which both bisections "
                             "stop", gt=0, lt=0.5)
    settle_s: float = param(0.5, "settling of each level's operating point (no servo)",
                            unit="s", ge=0, le=60)
    duration_s: float = param(3.0, "length of each closed-loop run", unit="s", gt=0, le=600)
    verdict_settle_s: float = param(1.0, "start of each run left out of the verdict",
                                    unit="s", ge=0)
    initial_offset_rad: float | None = param(None, "initial displacement of q1 from the "
                                             "operating point, into the wall (none: the "
                                             "device's, 0.05 realistic, 0.002 ideal)",
                                             unit="rad", gt=0, le=0.2)
    cycle_check_s: float = param(8.0, "length of the run at co-contraction 1 started beside "
                                 "the predicted limit cycle, to check its amplitude and "
                                 "frequency (0: none)", unit="s", ge=0, le=600)
    growth_rate_tolerance_per_s: float = param(0.001, "largest |growth rate| of an oscillation "
                                               "still counted as sustained (0.001 1/s: a "
                                               "spectral radius within 1e-6 of 1 per 1 ms "
                                               "tick)", unit="1/s", gt=0)
    min_amplitude_rad: float = param(1e-6, "smallest oscillation counted as motion",
                                     unit="rad", gt=0)
    workers: int = param(2, "parallel processes of the coarse sweep", ge=1, le=64)
    scene_rate_hz: float = param(30.0, "frame rate of the 3D scene in the recording",
                                 unit="Hz", gt=0)

    def __post_init__(self):
        substeps_per_period(self.period_s, self.timestep_s)
        if self.verdict_settle_s >= self.duration_s:
            raise ValueError(f"verdict_settle_s={self.verdict_settle_s}: must be < "
                             f"duration_s={self.duration_s}")

    def sizes(self) -> list[Size]:
        """Steps, runs (coarse sweep and both bisections) and memory (:func:`check_sizes`)."""
        steps = (self.settle_s + max(self.duration_s, self.cycle_check_s)) / self.timestep_s
        runs = self.points + 2 * math.ceil(math.log2(max(2.0, 1.0 / self.tolerance)))
        return [*run_sizes(steps, steps, runs, ("settle_s", "duration_s", "timestep_s"),
                           workers=self.workers, point_keys=("points", "tolerance")),
                Size("samples", self.duration_s * self.scene_rate_hz,
                     ("duration_s", "scene_rate_hz"), "3D scene frames")]

    def model(self) -> mujoco.MjModel:
        return coupling.coupled_model(
            self.limb, pad_stiffness_n_m=self.pad_stiffness_n_m,
            pad_damping_ns_m=self.pad_damping_ns_m, pad_mass_kg=self.pad_mass_kg,
            integrator=self.integrator, timestep_s=self.timestep_s,
            device_friction_nm=self.friction_nm)

    @property
    def friction_nm(self) -> float:
        """Coulomb friction of each device joint (N m): ``device_friction_nm``, else the
        device's (:data:`DEVICE_DEFAULTS`)."""
        return _device_value(self, "device_friction_nm")

    @property
    def counts_per_rev(self) -> int:
        """Encoder counts a motor revolution (0: exact)."""
        return int(_device_value(self, "encoder_counts_per_rev"))

    @property
    def offset_rad(self) -> float:
        """Initial displacement of ``q1`` (rad)."""
        return _device_value(self, "initial_offset_rad")


# --- operating point and linear theory -----------------------------------------------------


@dataclass
class OperatingPoint:
    """The coupled scene settled at co-contraction ``level`` and its one-step linearisation."""

    level: float
    state: np.ndarray
    ctrl: np.ndarray
    a: np.ndarray
    b_q1: np.ndarray
    q1_rad: float
    info: dict


def operating_point(config: OnsetConfig, model: mujoco.MjModel, level: float) -> OperatingPoint:
    """Settle ``model`` at ``level`` (no servo) and linearise one physics step there; ``b_q1``
    is the input column of the base motor's command (ctrl units)."""
    layout = coupling.CoupledLayout.from_model(model)
    excitation = excitations(model, level, coupling.LIMB_PREFIX)
    ctrl = np.zeros(model.nu)
    for i, u in excitation.items():
        ctrl[i] = u
    state, info = settle(model, ctrl, excitation, config.settle_s, reset=coupling.reset_coupled)
    a, b = linearise(model, state, ctrl)
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, state, STATE)
    return OperatingPoint(float(level), state, ctrl, a, b[:, layout.yaw_actuator].copy(),
                          float(data.qpos[layout.yaw_qpos]), info)


def closed_loop(a: np.ndarray, b: np.ndarray, output: int, *, substeps: int, gear: float,
                stiffness: float, damping: float, period_s: float, delay_samples: int
                ) -> np.ndarray:
    """The servo-period map of the linearised scene closed by the sampled spring-damper.

    State ``(x_k, y_{k-1}, c_{k-1}, ..., c_{k-d})``: ``x`` the scene's, ``y = x[output]`` (q1),
    ``c_k = -(K y_k + B (y_k - y_{k-1}) / T) / gear`` the command computed at tick ``k`` and
    applied, held, over ``[k + d, k + d + 1)``.
    """
    nx = a.shape[0]
    phi = np.linalg.matrix_power(a, substeps)
    gamma = np.zeros(nx)
    power = np.eye(nx)
    for _ in range(substeps):
        gamma += power @ b
        power = a @ power
    c = np.zeros(nx)
    c[output] = 1.0
    kc = -(stiffness + damping / period_s) / gear * c
    kp = damping / period_s / gear
    d = int(delay_samples)
    n = nx + 1 + d
    m = np.zeros((n, n))
    m[nx, :nx] = c
    if d == 0:
        m[:nx, :nx] = phi + np.outer(gamma, kc)
        m[:nx, nx] = gamma * kp
        return m
    m[:nx, :nx] = phi
    m[:nx, nx + d] = gamma
    m[nx + 1, :nx] = kc
    m[nx + 1, nx] = kp
    for j in range(1, d):
        m[nx + 1 + j, nx + j] = 1.0
    return m


def open_loop(config: OnsetConfig, model: mujoco.MjModel, point: OperatingPoint):
    """The sampled open loop ``L(z) = C(z) P(z)`` at ``point``, a discrete ``control`` system.

    ``P``: the linearised scene over one servo period, from the held motor command (ctrl
    units) to ``q1`` (``Phi = A^n``, ``Gamma = sum A^i b``, ``n`` physics steps per period);
    ``C(z) = z^-d (K + B (1 - z^-1) / T) / gear``, the controller with its delay. The closed
    loop ``1 / (1 + L)`` is the map of :func:`closed_loop`.
    """
    import control

    layout = coupling.CoupledLayout.from_model(model)
    n = substeps_per_period(config.period_s, model.opt.timestep)
    a, b = point.a, point.b_q1
    phi = np.linalg.matrix_power(a, n)
    gamma = sum(np.linalg.matrix_power(a, i) @ b for i in range(n))
    c = np.zeros((1, a.shape[0]))
    c[0, layout.yaw_dof] = 1.0
    plant = control.ss(phi, gamma[:, None], c, [[0.0]], config.period_s)
    z = control.tf([1.0, 0.0], [1.0], config.period_s)
    k, b_d, T = config.stiffness_nm_rad, config.damping_nms_rad, config.period_s
    controller = (k + b_d * (1 - z ** -1) / T) * z ** (-int(config.delay_samples)) / (
        layout.yaw_gear)
    # kept in state space: the product as one transfer function of this order (~30) has
    # polynomial coefficients too ill-conditioned to evaluate on the unit circle
    return control.ss(controller) * plant


def spectral_radius(config: OnsetConfig, model: mujoco.MjModel, point: OperatingPoint
                    ) -> tuple[float, float]:
    """Spectral radius of the closed sampled loop at ``point`` and the frequency (Hz) of its
    largest eigenvalue."""
    layout = coupling.CoupledLayout.from_model(model)
    m = closed_loop(point.a, point.b_q1, layout.yaw_dof,
                    substeps=substeps_per_period(config.period_s, model.opt.timestep),
                    gear=layout.yaw_gear, stiffness=config.stiffness_nm_rad,
                    damping=config.damping_nms_rad, period_s=config.period_s,
                    delay_samples=config.delay_samples)
    eig = np.linalg.eigvals(m)
    z = eig[np.argmax(np.abs(eig))]
    return float(abs(z)), float(abs(np.angle(z)) / (2.0 * math.pi * config.period_s))


def theory_at(config: OnsetConfig, model: mujoco.MjModel, level: float) -> dict:
    """The linear theory at ``level``: spectral radius, its frequency, the operating point."""
    point = operating_point(config, model, level)
    rho, freq = spectral_radius(config, model, point)
    return {"spectral_radius": rho, "frequency_theory_hz": freq, "q1_rad": point.q1_rad,
            "settle_status": point.info["status"],
            "settle_max_abs_qvel": point.info["max_abs_qvel"]}


# --- the independent theory and the describing functions -----------------------------------

#: start offsets (rad) at which the describing functions' onset is reported: where the
#: simulated onset (at one offset) holds and where not
DF_OFFSETS_RAD = (0.002, 0.01, 0.02, 0.05, 0.1, 0.2)


def loop_model(config: OnsetConfig) -> LoopModel:
    """The independent loop (:mod:`experiments.references.phantom`, no MuJoCo) with the
    experiment's servo, pad and the device's joint damping."""
    return LoopModel(stiffness_nm_rad=config.stiffness_nm_rad,
                     damping_nms_rad=config.damping_nms_rad, period_s=config.period_s,
                     delay_samples=config.delay_samples,
                     pad_stiffness_n_m=config.pad_stiffness_n_m,
                     pad_damping_ns_m=config.pad_damping_ns_m, pad_mass_kg=config.pad_mass_kg)


def nonlinearities(device: dict) -> dfm.DeviceNonlinearities:
    """The describing functions' device (joint side of q1) from :func:`device_of`."""
    return dfm.DeviceNonlinearities(friction_nm=device["joint_friction_nm"],
                                    torque_limit_nm=device["joint_torque_limit_nm"],
                                    resolution_rad=device["encoder_resolution_rad"])


def predictions(config: OnsetConfig, device: dict, levels) -> dict:
    """What theory says without simulating, for the summary.

    ``independent``: the onset of the ideal device's linear loop built from the published
    equations (:func:`experiments.references.phantom.independent_onset`, no MuJoCo).
    ``describing``: the describing functions of the device that runs (friction, encoder, motor
    limit together, :func:`experiments.analysis.describing.device_radius`) on the same
    independent loop: the onset for a start of ``offset_rad`` (``onset``) and for each of
    :data:`DF_OFFSETS_RAD` (``onset_by_offset``), and at each sweep level whether that start
    lasts (grows, or decays onto a stable cycle: :func:`experiments.analysis.describing.
    start_oscillates`) and the predicted cycles (unstable: friction's threshold; stable: the
    motor limit's).
    The theory is the spring's (for ``controller=wall``: its engaged side, a bound).
    """
    loop = loop_model(config)
    nl = nonlinearities(device)
    start = time.perf_counter()
    independent = independent_onset(loop, config.limb, tolerance=1e-4)
    independent = {k: independent[k] for k in ("onset", "bracket", "frequency_hz", "reason")}
    onset = dfm.device_onset(loop, config.limb, nl, config.offset_rad, tolerance=1e-3)
    by_offset = [{"offset_rad": a, **{k: v for k, v in dfm.device_onset(
        loop, config.limb, nl, a, tolerance=1e-3).items() if k in ("onset", "reason")}}
        for a in DF_OFFSETS_RAD]
    per_level = []
    for x in levels:
        limb = loop.limb(config.limb, x)
        rho, freq = dfm.device_radius(loop, limb, config.offset_rad, nl)
        cycles = dfm.device_cycles(loop, limb, nl)
        lasts = rho > 1.0 or any(c["amplitude_rad"] < config.offset_rad for c in cycles)
        per_level.append({"level": x, "start_lasts": bool(lasts),
                          "start_radius": rho, "start_frequency_hz": freq, "cycles": cycles})
    return {"independent": independent,
            "describing": {"nonlinearities": {"friction_nm": nl.friction_nm,
                                              "torque_limit_nm": nl.torque_limit_nm,
                                              "resolution_rad": nl.resolution_rad},
                           "offset_rad": config.offset_rad, **onset,
                           "onset_by_offset": by_offset, "levels": per_level},
            "wall_time_s": time.perf_counter() - start}


def cycle_check(config: OnsetConfig, model: mujoco.MjModel, describing: dict) -> dict:
    """The describing functions' stable cycle at the sweep's top level against the simulation.

    The run starts ``q1`` 10 % beyond the predicted amplitude (so it settles onto the cycle
    within the run) and lasts ``cycle_check_s``; the simulated amplitude is half the
    peak-to-peak of ``q1`` over the last second (and the second before, to show it has
    settled), the frequency from the mean crossings of the last three seconds.
    """
    top = describing["levels"][-1]
    stable = [c for c in top["cycles"] if c["stable"]]
    out = {"level": top["level"], "checked": False, "reason": None}
    if config.cycle_check_s <= 0:
        return {**out, "reason": "cycle_check_s = 0"}
    if not stable:
        return {**out, "reason": f"no stable cycle predicted at co-contraction "
                                 f"{top['level']:g}"}
    df = stable[-1]
    offset = min(0.2, 1.1 * df["amplitude_rad"])
    cfg = replace(config, initial_offset_rad=offset, duration_s=config.cycle_check_s,
                  verdict_settle_s=0.5 * config.cycle_check_s)
    run = simulate_level(cfg, model, top["level"])
    rec = run.pop("record")
    t, y = rec.time_s, rec.position[:, 0] - run["q1_0"]
    end = float(t[-1])
    amp = dfm.envelope(t, y, end - 1.0, end + 1.0)[0]
    freq = dfm.crossing_frequency(t, y, max(0.0, end - 3.0), end + 1.0)
    return {**out, "checked": run["status"] != "diverged", "offset_rad": offset,
            "duration_s": config.cycle_check_s, "status": run["status"],
            "df_amplitude_rad": df["amplitude_rad"], "df_frequency_hz": df["frequency_hz"],
            "sim_amplitude_rad": amp,
            "sim_previous_amplitude_rad": dfm.envelope(t, y, end - 2.0, end - 1.0)[0],
            "sim_frequency_hz": freq,
            "amplitude_error": df["amplitude_rad"] / amp - 1.0,
            "frequency_error": df["frequency_hz"] / freq - 1.0}


# --- simulation ----------------------------------------------------------------------------


def _controller(config: OnsetConfig, model, q1_0: float):
    gear = coupling.CoupledLayout.from_model(model).yaw_gear
    k, b = config.stiffness_nm_rad / gear, config.damping_nms_rad / gear
    if config.controller == "wall":
        return VirtualWall(k, b, position=q1_0)
    return VirtualSpringDamper(k, b, anchor=q1_0)


def start_closed_loop(config: OnsetConfig, model: mujoco.MjModel, point: OperatingPoint
                      ) -> tuple[mujoco.MjData, dict, object]:
    """Data at ``point`` with ``q1`` displaced by ``initial_offset_rad``; the servo's joint,
    actuator, period and delay (keywords of :func:`phantom.compiled_servo.make_servo` and of
    ``CompiledServo``); the controller."""
    layout = coupling.CoupledLayout.from_model(model)
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, point.state, STATE)
    data.ctrl[:] = point.ctrl
    data.qpos[layout.yaw_qpos] += config.offset_rad
    mujoco.mj_forward(model, data)
    joint = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT,
                              int(model.dof_jntid[layout.yaw_dof]))
    device = device_of(config, model)
    limit = device["motor_torque_limit_nm"]
    servo = dict(joint=joint, actuator=layout.yaw_actuator, period_s=config.period_s,
                 delay_samples=config.delay_samples,
                 encoder_resolution=device["encoder_resolution_rad"],
                 force_limits=None if config.motor_torque_limit_nm is None else (-limit, limit))
    return data, servo, _controller(config, model, point.q1_rad)


def device_of(config: OnsetConfig, model: mujoco.MjModel) -> dict:
    """The device that runs, as read back from ``model`` and the servo's settings (SI, at
    ``q1`` unless named for the motor).

    ``joint_friction_nm`` and ``joint_damping_nms_rad``: the model's ``dof_frictionloss`` and
    ``dof_damping`` of ``q1`` (Cavusoglu et al. 2002 as transcribed: 0.01 N m, 0.0005 N m
    s/rad, on both devices for the damping, which is linear); ``encoder_resolution_rad``:
    one count at the joint, ``2 pi / (counts x gear)`` (Sensable: 1024-line encoders, 4096
    counts a motor turn, through the 13.3 capstan: 1.153e-4 rad), 0 for an exact encoder;
    ``motor_torque_limit_nm``: the command's clamp, by default the actuator's ``ctrlrange``
    (0.129 N m, the Maxon RE25's stall torque, the peak the amplifier can drive; the
    continuous rating, 0.0286 N m, is thermal, a limit over minutes, not per tick), and
    ``joint_torque_limit_nm`` the same times the gear.
    """
    layout = coupling.CoupledLayout.from_model(model)
    gear = float(layout.yaw_gear)
    counts = config.counts_per_rev
    limit = (float(model.actuator_ctrlrange[layout.yaw_actuator, 1])
             if config.motor_torque_limit_nm is None else float(config.motor_torque_limit_nm))
    return {"device": config.device,
            "joint_friction_nm": float(model.dof_frictionloss[layout.yaw_dof]),
            "joint_damping_nms_rad": float(model.dof_damping[layout.yaw_dof]),
            "encoder_counts_per_rev": counts,
            "encoder_resolution_rad": 1.0 / counts_per_rad(gear, counts) if counts else 0.0,
            "motor_torque_limit_nm": limit, "joint_torque_limit_nm": limit * gear,
            "gear": gear, "initial_offset_rad": config.offset_rad}


def simulate_level(config: OnsetConfig, model: mujoco.MjModel, level: float,
                   point: OperatingPoint | None = None) -> dict:
    """One closed-loop run at ``level``: the verdict on ``q1`` and the record."""
    point = point if point is not None else operating_point(config, model, level)
    data, servo, controller = start_closed_loop(config, model, point)
    loop = make_servo(model, controller, **servo)
    start = time.perf_counter()
    with HillMuscleCallbacks():
        rec = loop.run(data, config.duration_s, max_abs_position=math.pi)
    wall = time.perf_counter() - start
    t = rec.time_s
    if rec.status != "ok" or t.size < 32 or config.verdict_settle_s >= t[-1]:
        verdict = LimitCycleVerdict("diverged", math.nan, math.nan, math.nan,
                                    rec.cause or "run too short to analyse")
    else:
        verdict = detect_limit_cycle(t, rec.position[:, 0] - point.q1_rad,
                                     window=(config.verdict_settle_s, float(t[-1])),
                                     min_amplitude=config.min_amplitude_rad,
                                     divergence_amplitude=1.0,
                                     rate_tolerance_per_s=config.growth_rate_tolerance_per_s,
                                     unit="rad")
    v = verdict.as_dict()
    return {"level": float(level), "status": v["status"],
            "unstable": v["status"] in ("limit_cycle", "diverged"),
            "amplitude_rad": v["amplitude"], "frequency_hz": v["frequency_hz"],
            "growth_ratio": v["growth_ratio"], "growth_rate_per_s": v["growth_rate_per_s"],
            "growth_rate_se_per_s": v["growth_rate_se_per_s"], "cause": v["cause"],
            "amplitude_end_rad": _end_amplitude(rec, point.q1_rad),
            "saturated_ticks": int(np.count_nonzero(np.abs(rec.applied[:, 0]) >= device_of(
                config, model)["motor_torque_limit_nm"] * (1 - 1e-9))),
            "wall_time_s": wall, "record": rec, "q1_0": point.q1_rad}


def _end_amplitude(rec, q1_0: float) -> float:
    """Half the peak-to-peak of q1 over the last 10 % of the run (rad)."""
    y = rec.position[:, 0] - q1_0
    tail = y[int(0.9 * y.size):]
    return float(0.5 * np.ptp(tail)) if tail.size else math.nan


def _point_job(job) -> tuple[dict, Trace]:
    """One level of the coarse sweep: theory and simulation (in a worker)."""
    config, level = job
    model = config.model()
    point = operating_point(config, model, level)
    rho, freq = spectral_radius(config, model, point)
    run = simulate_level(config, model, level, point)
    rec = run.pop("record")
    record = {**run, "spectral_radius": rho, "frequency_theory_hz": freq,
              "theory_unstable": rho > 1.0, "settle_status": point.info["status"]}
    return record, _run_trace(rec, run["q1_0"])


def _run_trace(rec, q1_0: float, suffix: str = "") -> Trace:
    tr = Trace(rec.time_s)
    tr.add(f"q1{suffix}", rec.position[:, 0] - q1_0, "rad", "base joint from the operating point")
    tr.add(f"command{suffix}", rec.applied[:, 0], "N m", "motor command held (motor shaft)")
    return tr


# --- the bisections ------------------------------------------------------------------------


def _bracket(levels, unstable) -> tuple[float, float] | None:
    """``(last stable, first unstable)`` of the coarse sweep, or None if no such pair."""
    for i in range(1, len(levels)):
        if not unstable[i - 1] and unstable[i]:
            return levels[i - 1], levels[i]
    return None


def _no_onset_reason(unstable, what: str) -> str:
    if not any(unstable):
        return f"{what}: stable up to co-contraction 1"
    if all(unstable):
        return f"{what}: unstable already at co-contraction 0"
    return f"{what}: no stable-to-unstable transition on the sweep"


def _bisect(fn, lo: float, hi: float, tol: float) -> tuple[float, float, list]:
    tried = []
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        bad = fn(mid)
        tried.append((mid, bad))
        if bad:
            hi = mid
        else:
            lo = mid
    return lo, hi, tried


def run_onset(config: OnsetConfig, folder: Path, *, spawn: bool = False,
              checkpoint_dir: Path | None = None) -> dict:
    """Coarse sweep, both bisections, figure, traces and recording into ``folder``."""
    start = time.perf_counter()
    folder = Path(folder)
    levels = [float(x) for x in np.linspace(0.0, 1.0, config.points)]
    store = None
    if checkpoint_dir is not None:
        data = {k: v for k, v in config_to_dict(config).items()
                if k not in ("workers", "scene_rate_hz")}
        store = Checkpoints(checkpoint_dir, config_key({"experiment": "onset", **data}))
    results = run_jobs(_point_job, [(config, x) for x in levels],
                       [f"level_{i:03d}" for i in range(len(levels))], workers=config.workers,
                       checkpoints=store, desc="onset sweep")
    points = [r for r, _ in results]
    sweep_s = time.perf_counter() - start
    model = config.model()

    with _progress("onset bisections", unit="run") as bar:
        # theory: bisection on the spectral radius
        t0 = time.perf_counter()
        th_unstable = [p["spectral_radius"] > 1.0 for p in points]
        th_bracket = _bracket(levels, th_unstable)
        theory = {"onset": None, "bracket": None, "reason": None, "evaluations": []}
        if th_bracket is None:
            theory["reason"] = _no_onset_reason(th_unstable, "linear theory")
        else:
            def th_bad(x):
                r = theory_at(config, model, x)
                bar.update()
                theory["evaluations"].append({"level": x, **r})
                return r["spectral_radius"] > 1.0
            lo, hi, _ = _bisect(th_bad, *th_bracket, config.tolerance)
            theory.update(onset=0.5 * (lo + hi), bracket=[lo, hi],
                          spectral_radius_bracket=[theory_at(config, model, lo)["spectral_radius"],
                                                   theory_at(config, model, hi)["spectral_radius"]])
        theory["wall_time_s"] = time.perf_counter() - t0

        # simulation: bisection on the verdict
        t0 = time.perf_counter()
        sim_unstable = [p["unstable"] for p in points]
        sim_bracket = _bracket(levels, sim_unstable)
        sim = {"onset": None, "bracket": None, "reason": None, "runs": []}
        runs = {levels[i]: None for i in range(len(levels))}
        below = above = None
        if sim_bracket is None:
            sim["reason"] = _no_onset_reason(sim_unstable, "simulation")
        else:
            def sim_bad(x):
                r = simulate_level(config, model, x)
                bar.update()
                runs[x] = r
                sim["runs"].append({k: v for k, v in r.items() if k != "record"})
                return r["unstable"]
            lo, hi, _ = _bisect(sim_bad, *sim_bracket, config.tolerance)
            sim.update(onset=0.5 * (lo + hi), bracket=[lo, hi])
            below = runs.get(lo) or simulate_level(config, model, lo)
            above = runs.get(hi) or simulate_level(config, model, hi)
        sim["wall_time_s"] = time.perf_counter() - t0

    if below is None:                       # no onset: keep the ends of the sweep
        below = simulate_level(config, model, levels[0])
        above = simulate_level(config, model, levels[-1])
    device = device_of(config, model)
    predicted = predictions(config, device, levels)
    describing = predicted["describing"]
    t0 = time.perf_counter()
    check = cycle_check(config, model, describing)
    small = None
    if config.offset_rad != DF_OFFSETS_RAD[0]:   # the same top level from a small start
        run = simulate_level(replace(config, initial_offset_rad=DF_OFFSETS_RAD[0]), model,
                             levels[-1])
        small = {"level": levels[-1], "offset_rad": DF_OFFSETS_RAD[0], "status": run["status"],
                 "unstable": run["unstable"], "growth_rate_per_s": run["growth_rate_per_s"],
                 "df_start_lasts": _df_lasts(config, device, levels[-1], DF_OFFSETS_RAD[0])}
    checks_s = time.perf_counter() - t0
    trace = _pair_trace(below, above)
    trace.save(folder / "trace.npz")
    onset_figure(config, points, theory, sim, folder / "onset.png",
                 predicted=predicted, device=device)
    shown = sorted({levels[0], levels[-1], *(theory["bracket"] or [])[:1]})
    loop_figures({f"co-contraction {x:.3g}": open_loop(config, model,
                                                        operating_point(config, model, x))
                  for x in shown}, folder,
                 f"onset: sampled open loop L = C P at q1 ({config.controller}, "
                 f"K = {config.stiffness_nm_rad:g} N m/rad)")
    _log_recording(config, model, trace, above, folder / "recording.rrd", spawn=spawn)
    onset_sim, onset_theory = sim["onset"], theory["onset"]
    both = onset_sim is not None and onset_theory is not None
    reasons = [r for r in (theory["reason"], sim["reason"]) if r]
    onset_df = describing["onset"]
    return {
        "status": "ok" if both else "no_onset",
        "device": device,
        "onset_sim": onset_sim,
        "onset_theory": onset_theory,
        "onset_independent": predicted["independent"]["onset"],
        "onset_df": onset_df,
        "onset_difference": onset_sim - onset_theory if both else None,
        "onset_df_difference": (onset_sim - onset_df if onset_sim is not None
                                and onset_df is not None else None),
        "reason": "; ".join(reasons) or None,
        "controller": config.controller,
        "limb": config.limb,
        "points": points,
        "theory": theory,
        "independent": predicted["independent"],
        "describing": describing,
        "df_existence": _existence(points, describing),
        "cycle_check": check,
        "small_start": small,
        "simulation": sim,
        "trace_runs": {"below": below["level"], "above": above["level"]},
        "figure": "onset.png",
        "timings_s": {"sweep": sweep_s, "theory_bisection": theory["wall_time_s"],
                      "sim_bisection": sim["wall_time_s"],
                      "predictions": predicted["wall_time_s"], "checks": checks_s,
                      "total": time.perf_counter() - start},
        "wall_time_s": time.perf_counter() - start,
    }


def headline(summary: dict) -> list[Row]:
    """The simulated and predicted onsets, their difference and the brackets."""
    sim = summary["simulation"]
    device, df = summary["device"], summary["describing"]
    offset = device["initial_offset_rad"]
    rows: list[Row] = [
        ("limb, controller", f"{summary['limb']}, {summary['controller']}", ""),
        ("device", device_text(device), ""),
        (f"onset, simulated on this device (start {offset:g} rad)", summary["onset_sim"],
         "co-contraction"),
        ("onset, ideal device, MuJoCo linearisation", summary["onset_theory"],
         "co-contraction"),
        ("onset, ideal device, independent theory (Cavusoglu)", summary["onset_independent"],
         "co-contraction"),
        (f"onset, describing functions (this device, start {offset:g} rad)",
         summary["onset_df"] if summary["onset_df"] is not None else f"none ({df['reason']})",
         "co-contraction"),
        ("difference (simulated - linearisation)", summary["onset_difference"],
         "co-contraction"),
        ("simulated bracket", _bracket_text(sim["bracket"]), "co-contraction"),
        ("describing-function onset by start",
         ", ".join(f"{o['offset_rad']:g}: " + ("none" if o["onset"] is None
                                               else f"{o['onset']:.3g}")
                   for o in df["onset_by_offset"]), "rad: co-contraction"),
        ("sweep points unstable (simulated)",
         f"{sum(p['unstable'] for p in summary['points'])} of {len(summary['points'])}", ""),
        ("start lasts or not: describing functions agree",
         f"{summary['df_existence']['agreed']} of {summary['df_existence']['levels']} levels",
         ""),
    ]
    check = summary["cycle_check"]
    if check["checked"]:
        rows += [(f"cycle at {check['level']:g}: amplitude, DF / simulated",
                  f"{check['df_amplitude_rad']:.4g} / {check['sim_amplitude_rad']:.4g} "
                  f"({100 * check['amplitude_error']:+.1f} %)", "rad"),
                 (f"cycle at {check['level']:g}: frequency, DF / simulated",
                  f"{check['df_frequency_hz']:.4g} / {check['sim_frequency_hz']:.4g} "
                  f"({100 * check['frequency_error']:+.2f} %)", "Hz")]
    else:
        rows.append(("cycle check", check["reason"] or check.get("status"), ""))
    small = summary.get("small_start")
    if small:
        rows.append((f"at {small['level']:g} from {small['offset_rad']:g} rad: simulated, DF",
                     f"{'unstable' if small['unstable'] else 'stable'}, "
                     f"{'lasts' if small['df_start_lasts'] else 'decays'}", ""))
    if summary.get("reason"):
        rows.append(("no onset", summary["reason"], ""))
    return rows


def device_text(device: dict) -> str:
    enc = (f"{device['encoder_counts_per_rev']} counts/rev" if device["encoder_counts_per_rev"]
           else "exact encoder")
    return (f"{device['device']}: friction {device['joint_friction_nm']:g} N m, {enc}, "
            f"motor limit {device['motor_torque_limit_nm']:g} N m")


def _df_lasts(config: OnsetConfig, device: dict, level: float, offset_rad: float) -> bool:
    loop = loop_model(config)
    return dfm.start_oscillates(loop, loop.limb(config.limb, level), offset_rad,
                                nonlinearities(device))


def _existence(points: list[dict], describing: dict) -> dict:
    """The describing functions' verdict on the start (lasts or not) against the simulation's
    (unstable or not) at each sweep level."""
    pairs = [(p["unstable"], d["start_lasts"]) for p, d in zip(points, describing["levels"],
                                                               strict=True)]
    return {"agreed": sum(a == b for a, b in pairs), "levels": len(pairs),
            "disagreeing_levels": [p["level"] for p, (a, b) in zip(points, pairs, strict=True)
                                   if a != b]}


def _bracket_text(bracket) -> str:
    return "-" if bracket is None else f"[{bracket[0]:.4g}, {bracket[1]:.4g}]"


def _pair_trace(below: dict, above: dict) -> Trace:
    rb, ra = below["record"], above["record"]
    n = max(rb.time_s.size, ra.time_s.size)
    time_s = ra.time_s if ra.time_s.size == n else rb.time_s
    out = Trace(time_s)
    for run, suffix in ((below, "_below"), (above, "_above")):
        tr = _run_trace(run["record"], run["q1_0"], suffix)
        for name in tr.names:
            values = np.full(n, np.nan)
            values[: tr.time_s.size] = tr[name]
            out.add(name, values, tr.units[name],
                    f"{tr.descriptions[name]} (co-contraction {run['level']:.4g})")
    return out


# --- figure and recording ------------------------------------------------------------------


def _finite(value) -> float:
    return float(value) if value is not None and math.isfinite(value) else math.nan


def onset_figure(config: OnsetConfig, points: list[dict], theory: dict, sim: dict,
                 path: Path, *, predicted: dict | None = None, device: dict | None = None
                 ) -> Path:
    """Verdict and amplitude against co-contraction with the simulated onset, the ideal
    device's linear onsets (MuJoCo's linearisation, the independent theory) and the
    describing functions' (with their predicted cycles: the motor limit's stable one, the
    friction threshold); the spectral radius of the ideal linear loop."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    x = [p["level"] for p in points]
    amp = [_finite(p["amplitude_end_rad"]) for p in points]
    colours = ["C3" if p["unstable"] else "C0" for p in points]
    ax.scatter(x, np.maximum(amp, 1e-9), c=colours, zorder=3)
    extra = sim["runs"]
    if extra:
        ax.scatter([r["level"] for r in extra],
                   np.maximum([_finite(r["amplitude_end_rad"]) for r in extra], 1e-9),
                   c=["C3" if r["unstable"] else "C0" for r in extra], marker="x", zorder=3)
    ax.set_yscale("log")
    ax.set_xlabel("co-contraction level")
    ax.set_ylabel("q1 amplitude, last 10 % of the run [rad]")
    ax.set_title("blue: stable, red: oscillating (o sweep, x bisection)", fontsize=9)
    df = predicted["describing"] if predicted else None
    if df is not None:
        lv = [d["level"] for d in df["levels"]]
        for stable, style, label in ((True, "-", "DF stable cycle (motor limit)"),
                                     (False, "--", "DF threshold (friction)")):
            amp = [max((c["amplitude_rad"] for c in d["cycles"] if c["stable"] == stable),
                       default=math.nan) for d in df["levels"]]
            if np.any(np.isfinite(amp)):
                ax.plot(lv, amp, style, color="C1", lw=1.2, zorder=2, label=label)
        ax.axhline(df["offset_rad"], color="0.4", ls=":", lw=1,
                   label=f"start offset {df['offset_rad']:g} rad")
    ind = predicted["independent"]["onset"] if predicted else None
    lines = [(theory["onset"], dict(color="C2", lw=5, alpha=0.45, zorder=1),
              "linear theory, ideal (MuJoCo)"),
             (ind, dict(color="C4", lw=1.5, ls="-.", zorder=2), "linear theory, ideal (indep.)"),
             (df["onset"] if df else None, dict(color="C1", lw=2.5, alpha=0.8, zorder=2),
              "describing functions"),
             (sim["onset"], dict(color="C3", ls="--", lw=1.5, zorder=3), "simulation")]
    for a in (ax, ax2):  # theory wide and pale under the simulation's thin dashes: both show
        for value, style, label in lines:
            if value is not None:
                a.axvline(value, label=f"onset, {label} {value:.3f}", **style)
        a.grid(alpha=0.3)
    ax2.plot(x, [p["spectral_radius"] for p in points], "o-", color="k")
    ax2.axhline(1.0, color="0.5", ls=":")
    ax2.set_xlabel("co-contraction level")
    ax2.set_ylabel("spectral radius, ideal device's sampled loop")
    ax.legend(fontsize=7, loc="center left", framealpha=0.9)
    pad = ("weld" if config.pad_stiffness_n_m is None
           else f"pad {config.pad_stiffness_n_m:g} N/m, {config.pad_damping_ns_m:g} N s/m")
    title = (f"{config.limb}, {pad}: {config.controller} K={config.stiffness_nm_rad:g} "
             f"N m/rad, B={config.damping_nms_rad:g}, T={config.period_s * 1e3:g} ms, "
             f"d={config.delay_samples}")
    if device is not None:
        title += f"\ndevice {device_text(device)}"
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)


GROUPS = {"q1": ["q1_below", "q1_above"], "command": ["command_below", "command_above"]}


def _log_recording(config: OnsetConfig, model, trace: Trace, above: dict, path: Path, *,
                   spawn: bool = False) -> None:
    from experiments.framework import rerun_log

    rec = rerun_log.open_recording(path, recording_name="onset", spawn=spawn)
    rec.send_blueprint(rerun_log.blueprint(GROUPS))
    rerun_log.log_trace(rec, trace, groups=GROUPS)
    r = above["record"]
    rerun_log.log_mujoco_scene(rec, model, r.time_s, r.qpos, rate_hz=config.scene_rate_hz)
    rec.flush()
