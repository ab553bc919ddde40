"""The coupled PHANToM and splinted limb as a dm_control suite: ``Physics``, ``Task``\\ s, ``load``.

A controller under test drives the device as it would drive the real one, through the
interface dm_control users know::

    from experiments.scenes import haptic_suite
    env = haptic_suite.load("phantom_wrist", "hold_wall",
                            task_kwargs={"time_limit_s": 2.0, "random": 0})
    step = env.reset()
    while not step.last():
        step = env.step(policy(step.observation))
    env.physics.muscle_activations()          # named accessors (HapticPhysics)

Domains and tasks
-----------------
A domain is the scene of :func:`phantom.coupling.coupled_spec` for one limb: ``phantom_wrist``,
``phantom_finger``, ``phantom_elbow`` (:data:`DOMAINS`). Each has two tasks (:data:`TASKS`):

``hold_wall``
    :class:`HoldWall`: the person pushes into a virtual wall whose surface is at the settled
    base angle ``q1_0`` while co-contracting; the controller renders the wall.
``track``
    :class:`TrackTarget`: the controller moves the thimble (and the limb with it) along a slow
    sinusoidal target in ``q1`` while the person co-contracts and stiffens against it.

In both the person's co-contraction follows a :class:`CocontractionSchedule` (torque-balanced
excitations, :func:`humanarm.limbs.cocontraction_ctrl`, held over each control step), part of
the task.

Action and observation
----------------------
The action is the three motor torques (N m at the motor shafts, the ``yaw``, ``shoulder`` and
``elbow`` actuators' ``ctrlrange``), held over one control step (zero-order hold); an action of
another shape, not finite or outside the spec raises a one-line ``ValueError``. The observation
is what the device's electronics give: ``encoder_counts`` (the three joint counters, ``floor(q
counts_per_rad)``, :mod:`phantom.encoder`), ``joint_angles_rad`` (the same, converted: quantised),
``time_s``; and the task's reference (``wall_rad`` or ``target_rad``, in ``q1``).

Time
----
The control step is a whole number of physics steps (``environment_kwargs={"control_timestep":
...}``, default the 1 kHz servo period, 1 ms; dm_control's ``compute_n_steps`` refuses a step
that is not a multiple). The physics default, RK4 at 1 ms, is the step the onset experiment
found converged for this closed loop (``experiments.studies.onset``). The episode lasts the task's
``time_limit_s``, a whole number of control steps.

The muscles
-----------
The Hill muscles are MuJoCo act callbacks (:class:`humanarm.callbacks.HillMuscleCallbacks`,
process-global). :class:`HapticPhysics` installs them around each ``step`` and ``forward`` and
removes them after, so the rest of the process sees MuJoCo untouched. The compiled (numba)
backend is used; compiling a model while it is installed is fine, unlike the Python backend
(MuJoCo's compile trap: ``docs/dm_control.md``).

What of dm_control works with MuJoCo 4 here is written in ``docs/dm_control.md``: the scene is
composed with ``MjSpec`` (``dm_control.mjcf`` cannot parse it) and wrapped with
``Physics.from_model``; ``physics.named.data.act`` is wrong for muscles with several act states
(use :meth:`HapticPhysics.muscle_activations`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import wrapper
from dm_control.rl import control
from dm_control.suite import base
from dm_control.utils import rewards
from dm_env import specs

from experiments.scenes.operating_point import STATE, settle
from humanarm.callbacks import HillMuscleCallbacks
from humanarm.limbs import cocontraction_ctrl
from phantom import coupling, device
from phantom.encoder import counts_per_rad, encoder_counts
from phantom.params import PhantomParams

__all__ = [
    "DOMAINS",
    "TASKS",
    "ALL_TASKS",
    "DEFAULT_CONTROL_TIMESTEP_S",
    "CocontractionSchedule",
    "HapticPhysics",
    "HoldWall",
    "TrackTarget",
    "hold_wall",
    "track",
    "load",
]

#: Domain name -> limb of :func:`phantom.coupling.coupled_spec`.
DOMAINS = {f"phantom_{limb}": limb for limb in coupling.available_limbs()}
DEFAULT_CONTROL_TIMESTEP_S = 1e-3
"""The servo period of the PHANToM's 1 kHz loop: one action per servo tick."""

_MUSCLES = tuple(coupling.LIMB_PREFIX + m for m in coupling.MUSCLES)


# --- the schedule of the person -------------------------------------------------------------


@dataclass(frozen=True)
class CocontractionSchedule:
    """Piecewise-linear co-contraction level against time, held after the last point.

    ``level(t) = interp(t, times_s, levels)``; level 0 is relaxed, 1 the weaker muscle group at
    full excitation (:func:`humanarm.limbs.cocontraction_ctrl`).

    Parameters
    ----------
    times_s : tuple of float
        Increasing times (s), the first 0.
    levels : tuple of float
        Levels in [0, 1] at those times.

    Raises
    ------
    ValueError
        Lengths differ, times do not start at 0 or do not increase, or a level is outside
        [0, 1].

    Examples
    --------
    >>> CocontractionSchedule((0.0, 2.0), (0.0, 0.8)).level(1.0)
    0.4
    """

    times_s: tuple[float, ...] = (0.0,)
    levels: tuple[float, ...] = (0.0,)

    def __post_init__(self):
        t, u = np.asarray(self.times_s, float), np.asarray(self.levels, float)
        if t.ndim != 1 or t.shape != u.shape or t.size == 0:
            raise ValueError(f"times_s={self.times_s!r}, levels={self.levels!r}: need equal, "
                             "non-empty lengths")
        if t[0] != 0.0 or np.any(np.diff(t) <= 0):
            raise ValueError(f"times_s={self.times_s!r}: must start at 0 and increase")
        if not np.all((u >= 0.0) & (u <= 1.0)):
            raise ValueError(f"levels={self.levels!r}: each must be in [0, 1]")

    @classmethod
    def ramp(cls, start: float, end: float, duration_s: float) -> CocontractionSchedule:
        """From ``start`` at 0 to ``end`` at ``duration_s``, linearly."""
        return cls((0.0, float(duration_s)), (float(start), float(end)))

    def level(self, time_s: float) -> float:
        """Co-contraction level at ``time_s``."""
        return float(np.interp(time_s, self.times_s, self.levels))


# --- the physics ----------------------------------------------------------------------------


class HapticPhysics(dm_mujoco.Physics):
    """dm_control ``Physics`` of a coupled scene, with the muscle callbacks and named accessors.

    Build with :meth:`coupled`. ``step`` and ``forward`` run inside
    :class:`humanarm.callbacks.HillMuscleCallbacks`; everything else is dm_control's (named
    indexing ``physics.named.data.qpos["yaw"]``, ``PhysicsError`` on a MuJoCo warning such as a
    diverging ``qacc``, ``get_state``/``set_state``, ``copy``, rendering).
    """

    @classmethod
    def coupled(cls, limb: str, **scene) -> HapticPhysics:
        """The scene :func:`phantom.coupling.coupled_model` ``(limb, **scene)``, wrapped.

        ``Physics.from_model`` on the compiled ``MjModel``: dm_control's own XML path
        (``dm_control.mjcf``) cannot read the scene (``docs/dm_control.md``).
        """
        physics = cls.from_model(wrapper.MjModel(coupling.coupled_model(limb, **scene)))
        physics._setup()
        return physics

    def _setup(self) -> None:
        model = self.model.ptr
        self.layout = coupling.CoupledLayout.from_model(model)
        self._yaw_joint = model.joint(device.MOTOR_JOINTS[0]).id
        self._motors = np.array([model.actuator(n).id for n in device.MOTOR_JOINTS])
        rng = model.actuator_ctrlrange[self._motors]
        self.action_spec = specs.BoundedArray((3,), np.float64, rng[:, 0], rng[:, 1],
                                              name="motor_torques_nm")
        self._motor_qpos = np.array([model.joint(n).qposadr[0] for n in device.MOTOR_JOINTS])
        self._counts_per_rad = np.array([counts_per_rad(r)
                                         for r in PhantomParams().capstan_ratio])
        self._muscles = np.array([model.actuator(n).id for n in _MUSCLES])
        self._unit_excitation = cocontraction_ctrl(model, 1.0, _MUSCLES)
        self._settled: dict[tuple[float, float], np.ndarray] = {}

    # stepping with the muscles acting

    def step(self, nstep: int = 1) -> None:
        with HillMuscleCallbacks():
            super().step(nstep)

    def forward(self) -> None:
        with HillMuscleCallbacks():
            super().forward()

    # named accessors

    @property
    def motor_actuators(self) -> np.ndarray:
        """Actuator ids of the three motors (``yaw``, ``shoulder``, ``elbow``)."""
        return self._motors

    @property
    def muscle_actuators(self) -> np.ndarray:
        """Actuator ids of ``(flexor, extensor)``."""
        return self._muscles

    @property
    def counts_per_rad(self) -> np.ndarray:
        """Encoder resolution of the three joints (counts/rad, :mod:`phantom.encoder`)."""
        return self._counts_per_rad

    def base_angle_rad(self) -> float:
        """True base (yaw) angle ``q1`` (rad)."""
        return float(self.data.ptr.qpos[self.layout.yaw_qpos])

    def device_joint_angles_rad(self) -> np.ndarray:
        """True device joint angles ``(q1, q2, q3)`` (rad)."""
        return self.data.ptr.qpos[self._motor_qpos].copy()

    def limb_joint_angle_rad(self) -> float:
        """Angle of the limb's studied hinge (rad)."""
        return float(self.data.ptr.qpos[self.layout.limb_qpos])

    def encoder_counts(self) -> np.ndarray:
        """The three encoder counters, ``floor(q counts_per_rad)`` (:mod:`phantom.encoder`)."""
        return encoder_counts(self.device_joint_angles_rad(), self._counts_per_rad)

    def encoder_angles_rad(self) -> np.ndarray:
        """The encoder counts as joint angles (quantised, at most one count below the truth)."""
        return self.encoder_counts() / self._counts_per_rad

    def thimble_position_m(self) -> np.ndarray:
        """World position of the thimble site (m)."""
        return self.data.ptr.site_xpos[self.layout.thimble_site].copy()

    def thimble_radius_m(self) -> float:
        """Distance of the thimble from the base's yaw axis (m): ``q1``'s lever arm."""
        data = self.data.ptr
        arm = data.site_xpos[self.layout.thimble_site] - data.xanchor[self._yaw_joint]
        axis = data.xaxis[self._yaw_joint]
        return float(np.linalg.norm(arm - (arm @ axis) * axis))

    def pad_force_n(self) -> np.ndarray:
        """Force the pad exerts on the limb (N, world frame).

        ``F = R (-k d - b d')``: ``d`` the displacement of the three pad slides (thimble frame,
        ``R`` its orientation), ``k`` their stiffness, ``b`` their damping
        (:mod:`phantom.coupling`, "Pad"). Current after ``forward`` or a step.

        Raises
        ------
        ValueError
            The scene has no pad (``pad_stiffness_n_m=None``, a rigid weld).
        """
        if self.layout.rigid:
            raise ValueError("pad_force_n: this scene has no pad (pad_stiffness_n_m=None)")
        model, data = self.model.ptr, self.data.ptr
        dofs = np.array(self.layout.pad_dofs)
        joints = model.dof_jntid[dofs]
        local = (-model.jnt_stiffness[joints] * data.qpos[model.jnt_qposadr[joints]]
                 - model.dof_damping[dofs] * data.qvel[dofs])
        thimble = model.body(device.TIP_SITE).id
        return data.xmat[thimble].reshape(3, 3) @ local

    def muscle_excitations(self) -> np.ndarray:
        """Excitations (``ctrl``) of ``(flexor, extensor)``."""
        return self.data.ptr.ctrl[self._muscles].copy()

    def muscle_activations(self) -> np.ndarray:
        """Activations of ``(flexor, extensor)``: each muscle's last act state.

        Not ``physics.named.data.act[name]``: dm_control gives every actuator one act row,
        while a testbed muscle has three or more (layout in :mod:`humanarm.muscle`).
        """
        m = self.model.ptr
        return self.data.ptr.act[m.actuator_actadr[self._muscles]
                             + m.actuator_actnum[self._muscles] - 1].copy()

    def muscle_forces_n(self) -> np.ndarray:
        """Tendon forces of ``(flexor, extensor)`` (N, ``actuator_force``; current after a
        step, 0 right after a reset: ``docs/dm_control.md``)."""
        return self.data.ptr.actuator_force[self._muscles].copy()

    def cocontraction_excitations(self, level: float) -> np.ndarray:
        """Torque-balanced excitations of ``(flexor, extensor)`` at ``level``
        (:func:`humanarm.limbs.cocontraction_ctrl`, linear in the level)."""
        if not 0.0 <= level <= 1.0:
            raise ValueError(f"level={level!r}: must be in [0, 1]")
        return level * self._unit_excitation

    # the operating point

    def reset_to_operating_point(self, level: float, settle_s: float) -> None:
        """Put the scene at rest at co-contraction ``level``, time 0, motors off.

        The state is :func:`experiments.scenes.operating_point.settle` from the ``home``
        keyframe at constant excitations for ``settle_s`` (cached per level and duration).
        """
        key = (float(level), float(settle_s))
        if key not in self._settled:
            model = self.model.ptr
            ctrl = np.zeros(model.nu)
            ctrl[self._muscles] = self.cocontraction_excitations(level)
            excitation = dict(zip(self._muscles.tolist(), ctrl[self._muscles].tolist(),
                                  strict=True))
            state, info = settle(model, ctrl, excitation, settle_s,
                                 reset=coupling.reset_coupled)
            if info["status"] != "ok":
                raise control.PhysicsError(f"settling at co-contraction {level}: "
                                           f"{info['status']} ({info.get('cause')})")
            self._settled[key] = state
        self.set_state(self._settled[key], STATE)
        self.data.ctrl[:] = 0.0
        self.data.ctrl[self._muscles] = self.cocontraction_excitations(level)


# --- the tasks ------------------------------------------------------------------------------


class _CoupledTask(base.Task):
    """What both tasks share: the schedule, the action's validation, the device's observation.

    Subclasses give ``_reference(physics)`` (the observed reference, rad in ``q1``), its
    observation name ``_reference_name``, ``_start(physics)`` and ``get_reward``.
    """

    _reference_name = "reference_rad"

    def __init__(self, cocontraction: CocontractionSchedule, *, settle_s: float = 0.5,
                 random=None):
        if not isinstance(cocontraction, CocontractionSchedule):
            raise TypeError(f"cocontraction={cocontraction!r}: need a CocontractionSchedule")
        if not (np.isfinite(settle_s) and settle_s >= 0):
            raise ValueError(f"settle_s={settle_s!r}: must be >= 0")
        super().__init__(random=random)
        self.cocontraction = cocontraction
        self.settle_s = float(settle_s)
        self.q1_0 = math.nan

    def initialize_episode(self, physics: HapticPhysics) -> None:
        physics.reset_to_operating_point(self.cocontraction.level(0.0), self.settle_s)
        self.q1_0 = physics.base_angle_rad()
        self._start(physics)

    def _start(self, physics: HapticPhysics) -> None:
        """Task-specific start of an episode (after the operating point is set)."""

    def _person(self, physics: HapticPhysics) -> None:
        """The person's commands for the coming control step (excitations, applied torque)."""
        data = physics.data.ptr
        data.ctrl[physics.muscle_actuators] = physics.cocontraction_excitations(
            self.cocontraction.level(data.time))

    def action_spec(self, physics: HapticPhysics) -> specs.BoundedArray:
        """The three motor torques (N m) within the motors' ``ctrlrange``."""
        return physics.action_spec

    def before_step(self, action, physics: HapticPhysics) -> None:
        spec = physics.action_spec
        torque = np.asarray(action, dtype=float)
        if torque.shape != spec.shape:
            raise ValueError(f"action of shape {torque.shape}: expected {spec.shape}, the "
                             "three motor torques (N m)")
        if not (np.all(np.isfinite(torque)) and np.all(torque >= spec.minimum)
                and np.all(torque <= spec.maximum)):
            raise ValueError(f"action={torque.tolist()}: each motor torque must be finite and "
                             f"in [{spec.minimum[0]:g}, {spec.maximum[0]:g}] N m")
        physics.data.ptr.ctrl[physics.motor_actuators] = torque
        self._person(physics)

    def get_observation(self, physics: HapticPhysics) -> dict:
        counts = physics.encoder_counts()
        return {"encoder_counts": counts,
                "joint_angles_rad": counts / physics.counts_per_rad,
                "time_s": np.float64(physics.data.ptr.time),
                self._reference_name: np.float64(self._reference(physics))}

    def observation_spec(self, physics: HapticPhysics) -> dict:
        return {"encoder_counts": specs.Array((3,), np.int64, name="encoder_counts"),
                "joint_angles_rad": specs.Array((3,), np.float64, name="joint_angles_rad"),
                "time_s": specs.Array((), np.float64, name="time_s"),
                self._reference_name: specs.Array((), np.float64, name=self._reference_name)}

    def _reference(self, physics: HapticPhysics) -> float:
        raise NotImplementedError


class HoldWall(_CoupledTask):
    """Render a virtual wall against a person who pushes into it while co-contracting.

    The wall's surface is at the settled base angle ``q1_0``; it fills ``q1 > q1_0``. The person
    pushes towards it with ``push_torque_nm`` at the limb's hinge (the ``applied_torque``
    actuator), from the first step. Each episode starts at rest at the operating point with
    ``q1`` moved by a draw from ``U(-max_offset_rad, 0)`` (out of the wall).

    Reward, in [0, 1], the product of two ``dm_control.utils.rewards.tolerance`` terms
    (Gaussian tails, 0.1 at the margin):

    - penetration ``p = r max(q1 - q1_0, 0)`` (m at the thimble, ``r`` its lever arm about the
      yaw axis): 1 for ``p <= penetration_tolerance_m``, 0.1 at ``penetration_tolerance_m +
      penetration_margin_m``;
    - outside the wall (``q1 < q1_0``), the force the device commands at the thimble
      ``f = gear_1 tau_1 / r`` (free space should feel free): 1 for ``|f| <=
      free_force_tolerance_n``, 0.1 at ``free_force_tolerance_n + free_force_margin_n``;
      inside, 1.

    Parameters
    ----------
    cocontraction : CocontractionSchedule
        The person's co-contraction.
    push_torque_nm : float
        Torque of the person at the limb's hinge, towards the wall (N m, >= 0).
    penetration_tolerance_m, penetration_margin_m, free_force_tolerance_n, free_force_margin_n
        Reward shape (all > 0 but the tolerances, >= 0).
    max_offset_rad : float
        Largest initial displacement of ``q1`` out of the wall (rad, >= 0).
    settle_s : float
        Settling of the operating point (s).
    random : int, numpy.random.RandomState or None
        The task's random source.
    """

    _reference_name = "wall_rad"

    def __init__(self, cocontraction: CocontractionSchedule, *, push_torque_nm: float = 0.1,
                 penetration_tolerance_m: float = 1e-3, penetration_margin_m: float = 5e-3,
                 free_force_tolerance_n: float = 0.05, free_force_margin_n: float = 0.5,
                 max_offset_rad: float = 2e-3, settle_s: float = 0.5, random=None):
        super().__init__(cocontraction, settle_s=settle_s, random=random)
        for name, value, low in (("push_torque_nm", push_torque_nm, 0.0),
                                 ("penetration_tolerance_m", penetration_tolerance_m, 0.0),
                                 ("free_force_tolerance_n", free_force_tolerance_n, 0.0),
                                 ("max_offset_rad", max_offset_rad, 0.0)):
            if not (np.isfinite(value) and value >= low):
                raise ValueError(f"{name}={value!r}: must be >= {low:g}")
        for name, value in (("penetration_margin_m", penetration_margin_m),
                            ("free_force_margin_n", free_force_margin_n)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name}={value!r}: must be > 0")
        self.push_torque_nm = float(push_torque_nm)
        self.penetration_tolerance_m = float(penetration_tolerance_m)
        self.penetration_margin_m = float(penetration_margin_m)
        self.free_force_tolerance_n = float(free_force_tolerance_n)
        self.free_force_margin_n = float(free_force_margin_n)
        self.max_offset_rad = float(max_offset_rad)

    def _start(self, physics: HapticPhysics) -> None:
        physics.data.ptr.qpos[physics.layout.yaw_qpos] += self.random.uniform(
            -self.max_offset_rad, 0.0)

    def _person(self, physics: HapticPhysics) -> None:
        super()._person(physics)
        physics.data.ptr.ctrl[physics.layout.applied_torque_actuator] = self.push_torque_nm

    def _reference(self, physics: HapticPhysics) -> float:
        return self.q1_0

    def penetration_m(self, physics: HapticPhysics) -> float:
        """``r max(q1 - q1_0, 0)`` (m)."""
        return physics.thimble_radius_m() * max(physics.base_angle_rad() - self.q1_0, 0.0)

    def get_reward(self, physics: HapticPhysics) -> float:
        inside = physics.base_angle_rad() >= self.q1_0
        depth = rewards.tolerance(self.penetration_m(physics),
                                  bounds=(0.0, self.penetration_tolerance_m),
                                  margin=self.penetration_margin_m, sigmoid="gaussian")
        if inside:
            return float(depth)
        lay = physics.layout
        force = (lay.yaw_gear * physics.data.ptr.ctrl[lay.yaw_actuator]
                 / physics.thimble_radius_m())
        free = rewards.tolerance(abs(float(force)), bounds=(0.0, self.free_force_tolerance_n),
                                 margin=self.free_force_margin_n, sigmoid="gaussian")
        return float(depth * free)


class TrackTarget(_CoupledTask):
    """Move the thimble along a slow target while the person co-contracts against it.

    Target ``q1*(t) = q1_0 + A sin(2 pi f t + phi)``, ``phi`` drawn from ``U(0, 2 pi)`` each
    episode. Reward ``rewards.tolerance(r |q1 - q1*|, bounds=(0, tolerance_m),
    margin=margin_m)`` (Gaussian, 0.1 at the margin; ``r`` the thimble's lever arm about the
    yaw axis): 1 within ``tolerance_m`` of the target at the thimble.

    Parameters
    ----------
    cocontraction : CocontractionSchedule
        The person's co-contraction.
    amplitude_rad, frequency_hz : float
        The target's amplitude (rad in ``q1``, > 0) and frequency (Hz, > 0).
    tolerance_m, margin_m : float
        Reward shape (>= 0 and > 0).
    settle_s : float
        Settling of the operating point (s).
    random : int, numpy.random.RandomState or None
        The task's random source.
    """

    _reference_name = "target_rad"

    def __init__(self, cocontraction: CocontractionSchedule, *, amplitude_rad: float = 0.05,
                 frequency_hz: float = 0.5, tolerance_m: float = 1e-3, margin_m: float = 1e-2,
                 settle_s: float = 0.5, random=None):
        super().__init__(cocontraction, settle_s=settle_s, random=random)
        for name, value in (("amplitude_rad", amplitude_rad), ("frequency_hz", frequency_hz),
                            ("margin_m", margin_m)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name}={value!r}: must be > 0")
        if not (np.isfinite(tolerance_m) and tolerance_m >= 0):
            raise ValueError(f"tolerance_m={tolerance_m!r}: must be >= 0")
        self.amplitude_rad = float(amplitude_rad)
        self.frequency_hz = float(frequency_hz)
        self.tolerance_m = float(tolerance_m)
        self.margin_m = float(margin_m)
        self.phase_rad = 0.0

    def _start(self, physics: HapticPhysics) -> None:
        self.phase_rad = float(self.random.uniform(0.0, 2.0 * math.pi))

    def target_rad(self, time_s: float) -> float:
        """``q1*(t)`` (rad)."""
        return self.q1_0 + self.amplitude_rad * math.sin(
            2.0 * math.pi * self.frequency_hz * time_s + self.phase_rad)

    def _reference(self, physics: HapticPhysics) -> float:
        return self.target_rad(physics.data.ptr.time)

    def get_reward(self, physics: HapticPhysics) -> float:
        error = physics.base_angle_rad() - self._reference(physics)
        return float(rewards.tolerance(physics.thimble_radius_m() * abs(error),
                                       bounds=(0.0, self.tolerance_m), margin=self.margin_m,
                                       sigmoid="gaussian"))


# --- the suite ------------------------------------------------------------------------------


_SCENE_DEFAULTS = {"pad_stiffness_n_m": 200.0, "pad_damping_ns_m": 0.5, "integrator": "rk4",
                   "timestep_s": 1e-3}


def _environment(limb: str, task: _CoupledTask, time_limit_s: float, scene: dict,
                 environment_kwargs: dict | None) -> control.Environment:
    """``control.Environment`` of ``task`` on the ``limb`` scene; the episode ``time_limit_s``."""
    kwargs = dict(environment_kwargs or {})
    if "time_limit" in kwargs:
        raise ValueError("environment_kwargs: time_limit is the task's time_limit_s "
                         "(task_kwargs={'time_limit_s': ...})")
    if "n_sub_steps" not in kwargs:
        kwargs.setdefault("control_timestep", DEFAULT_CONTROL_TIMESTEP_S)
    physics = HapticPhysics.coupled(limb, **{**_SCENE_DEFAULTS, **scene})
    n = (kwargs["n_sub_steps"] if "n_sub_steps" in kwargs else
         control.compute_n_steps(kwargs["control_timestep"], physics.timestep()))
    dt = n * physics.timestep()
    steps = round(time_limit_s / dt)
    if not (np.isfinite(time_limit_s) and steps >= 1
            and abs(steps * dt - time_limit_s) <= 1e-9 * max(1.0, time_limit_s)):
        raise ValueError(f"time_limit_s={time_limit_s!r}: must be a positive whole number of "
                         f"control steps ({dt:g} s)")
    # dm_control ends the episode at step_count >= time_limit / control step; half a step
    # below the whole number keeps its float division from adding a step.
    return control.Environment(physics, task, time_limit=(steps - 0.5) * dt, **kwargs)


def hold_wall(limb: str = "wrist", *, time_limit_s: float = 2.0,
              cocontraction: CocontractionSchedule | None = None, random=None,
              environment_kwargs: dict | None = None, push_torque_nm: float = 0.1,
              penetration_tolerance_m: float = 1e-3, penetration_margin_m: float = 5e-3,
              free_force_tolerance_n: float = 0.05, free_force_margin_n: float = 0.5,
              max_offset_rad: float = 2e-3, settle_s: float = 0.5, **scene
              ) -> control.Environment:
    """The :class:`HoldWall` task on the ``limb`` scene.

    ``cocontraction`` defaults to a ramp from 0 to 1 over the episode. ``scene`` goes to
    :func:`phantom.coupling.coupled_model` (defaults: a 200 N/m, 0.5 N s/m pad and RK4 at 1 ms,
    the onset experiment's). ``environment_kwargs`` go to ``control.Environment``
    (``control_timestep``, ``n_sub_steps``, ``flat_observation``, ``legacy_step``).
    """
    schedule = cocontraction or CocontractionSchedule.ramp(0.0, 1.0, time_limit_s)
    task = HoldWall(schedule, push_torque_nm=push_torque_nm,
                    penetration_tolerance_m=penetration_tolerance_m,
                    penetration_margin_m=penetration_margin_m,
                    free_force_tolerance_n=free_force_tolerance_n,
                    free_force_margin_n=free_force_margin_n, max_offset_rad=max_offset_rad,
                    settle_s=settle_s, random=random)
    return _environment(limb, task, time_limit_s, scene, environment_kwargs)


def track(limb: str = "wrist", *, time_limit_s: float = 4.0,
          cocontraction: CocontractionSchedule | None = None, random=None,
          environment_kwargs: dict | None = None, amplitude_rad: float = 0.05,
          frequency_hz: float = 0.5, tolerance_m: float = 1e-3, margin_m: float = 1e-2,
          settle_s: float = 0.5, **scene) -> control.Environment:
    """The :class:`TrackTarget` task on the ``limb`` scene.

    ``cocontraction`` defaults to a ramp from 0 to 0.8 over the episode; ``scene`` and
    ``environment_kwargs`` as for :func:`hold_wall`.
    """
    schedule = cocontraction or CocontractionSchedule.ramp(0.0, 0.8, time_limit_s)
    task = TrackTarget(schedule, amplitude_rad=amplitude_rad, frequency_hz=frequency_hz,
                       tolerance_m=tolerance_m, margin_m=margin_m, settle_s=settle_s,
                       random=random)
    return _environment(limb, task, time_limit_s, scene, environment_kwargs)


#: Task name -> factory ``(limb, **task_kwargs)``.
TASKS = {"hold_wall": hold_wall, "track": track}
#: Every ``(domain_name, task_name)`` pair :func:`load` accepts.
ALL_TASKS = tuple((domain, task) for domain in DOMAINS for task in TASKS)


def load(domain_name: str, task_name: str, task_kwargs: dict | None = None,
         environment_kwargs: dict | None = None) -> control.Environment:
    """A suite environment, as ``dm_control.suite.load``.

    Parameters
    ----------
    domain_name : str
        One of :data:`DOMAINS` (``"phantom_wrist"``, ``"phantom_finger"``, ``"phantom_elbow"``).
    task_name : str
        One of :data:`TASKS` (``"hold_wall"``, ``"track"``).
    task_kwargs : dict, optional
        Keywords of the task's factory (:func:`hold_wall`, :func:`track`): ``time_limit_s``,
        ``random`` (a seed), ``cocontraction``, the reward's shape, the scene's keywords.
    environment_kwargs : dict, optional
        Keywords of ``dm_control.rl.control.Environment``.

    Raises
    ------
    ValueError
        An unknown domain or task.
    """
    if domain_name not in DOMAINS:
        raise ValueError(f"domain_name={domain_name!r}: allowed {', '.join(DOMAINS)}")
    if task_name not in TASKS:
        raise ValueError(f"task_name={task_name!r}: allowed {', '.join(TASKS)}")
    return TASKS[task_name](DOMAINS[domain_name], environment_kwargs=environment_kwargs,
                            **(task_kwargs or {}))
