"""The tasks of the haptic suite: the person's schedule, the action, the observation, rewards.

:class:`CoupledTask` is what both tasks of :mod:`experiments.haptic_suite` share; its
subclasses :class:`HoldWall` and :class:`TrackTarget` give the reference and the reward. In both
the person's co-contraction follows a :class:`CocontractionSchedule` (torque-balanced
excitations, :func:`humanarm.limbs.cocontraction_ctrl`, held over each control step).

Action and observation
----------------------
The action is the three motor torques (N m at the motor shafts, the ``yaw``, ``shoulder`` and
``elbow`` actuators' ``ctrlrange``), held over one control step (zero-order hold); an action of
another shape, not finite or outside the spec raises a one-line ``ValueError``. The observation
is what the device's electronics give: ``encoder_counts`` (the three joint counters, ``floor(q
counts_per_rad)``, :mod:`phantom.servo.encoder`), ``joint_angles_rad`` (the same, converted:
quantised),
``time_s``; and the task's reference (``wall_rad`` or ``target_rad``, in ``q1``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from dm_control.suite import base
from dm_control.utils import rewards
from dm_env import specs

from experiments.scenes.suite_physics import HapticPhysics

__all__ = ["CocontractionSchedule", "CoupledTask", "HoldWall", "TrackTarget", "motor_torques"]


def motor_torques(action, physics: HapticPhysics) -> np.ndarray:
    """``action`` as the three motor torques (N m), checked against the motors' ``ctrlrange``
    (one-line ``ValueError`` naming the bad action and what is allowed)."""
    spec = physics.action_spec
    torque = np.asarray(action, dtype=float)
    if torque.shape != spec.shape:
        raise ValueError(f"action of shape {torque.shape}: expected {spec.shape}, the "
                         "three motor torques (N m)")
    if not (np.all(np.isfinite(torque)) and np.all(torque >= spec.minimum)
            and np.all(torque <= spec.maximum)):
        raise ValueError(f"action={torque.tolist()}: each motor torque must be finite and "
                         f"in [{spec.minimum[0]:g}, {spec.maximum[0]:g}] N m")
    return torque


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


# --- the tasks ------------------------------------------------------------------------------


class CoupledTask(base.Task):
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
        physics.data.ptr.ctrl[physics.motor_actuators] = motor_torques(action, physics)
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


class HoldWall(CoupledTask):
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


class TrackTarget(CoupledTask):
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
