"""The coupled PHANToM and splinted limb as a ``dm_env`` environment.

A controller under test sees what the real device would give it and acts as the real device
would let it:

``action``
    the three motor torques (N m at the motor shafts), held over one servo period (zero-order
    hold) and clipped to the motors' range;
``observation``
    ``encoder_counts`` (the three joints' counters, as the device's encoders report them),
    ``joint_angles_rad`` (the same counts converted to joint angles: quantised) and
    ``time_s`` (the servo clock).

The limb holds its co-contraction (torque-balanced excitations, :func:`humanarm.limbs.
cocontraction_ctrl`) from an operating point settled once at construction. Reward is 0 and
discount 1 throughout: the environment is a plant to control, not a task; an episode lasts
``duration_s`` of simulated time. Usage::

    env = HapticEnv(limb="wrist", cocontraction=0.8)
    step = env.reset()
    while not step.last():
        step = env.step(my_controller(step.observation))
"""

from __future__ import annotations

import dm_env
import mujoco
import numpy as np
from dm_env import specs

from experiments.scenes.operating_point import STATE, excitations, settle
from humanarm.callbacks import HillMuscleCallbacks
from phantom import coupling, device
from phantom.encoder import counts_per_rad
from phantom.params import PhantomParams
from phantom.servo import substeps_per_period

__all__ = ["HapticEnv"]


class HapticEnv(dm_env.Environment):
    """``dm_env`` view of :func:`phantom.coupling.coupled_model` (module docstring).

    Parameters
    ----------
    limb : str
        ``"wrist"``, ``"finger"`` or ``"elbow"``.
    cocontraction : float
        Co-contraction level in [0, 1].
    pad_stiffness_n_m, pad_damping_ns_m : float or None
        The pad between thimble and limb (``None``: the rigid weld).
    period_s : float
        Servo period (the environment's step); a whole number of physics steps.
    duration_s : float
        Length of an episode (s).
    settle_s : float
        Settling of the operating point at construction (s).
    integrator, timestep_s : str, float
        The physics; the default, RK4 at 1 ms, is the one the onset experiment found converged
        for the closed loop (``experiments.studies.onset``: a first-order integrator's numerical
        damping moves a loop's stability boundary).

    Raises
    ------
    ValueError
        For a co-contraction outside [0, 1], a non-positive period or duration, or a period
        that is not a whole number of physics steps.
    """

    def __init__(self, limb: str = "wrist", *, cocontraction: float = 0.0,
                 pad_stiffness_n_m: float | None = 200.0, pad_damping_ns_m: float = 0.5,
                 period_s: float = 1e-3, duration_s: float = 5.0, settle_s: float = 0.5,
                 integrator: str = "rk4", timestep_s: float = 1e-3):
        if not 0.0 <= cocontraction <= 1.0:
            raise ValueError(f"cocontraction={cocontraction!r}: must be in [0, 1]")
        if not duration_s > 0:
            raise ValueError(f"duration_s={duration_s!r}: must be > 0")
        self._model = coupling.coupled_model(limb, pad_stiffness_n_m=pad_stiffness_n_m,
                                             pad_damping_ns_m=pad_damping_ns_m,
                                             integrator=integrator, timestep_s=timestep_s)
        self._substeps = substeps_per_period(period_s, self._model.opt.timestep)
        self._period_s, self._duration_s = float(period_s), float(duration_s)
        self._motors = [self._model.actuator(name).id for name in device.MOTOR_JOINTS]
        self._qpos = [self._model.joint(name).qposadr[0] for name in device.MOTOR_JOINTS]
        self._range = self._model.actuator_ctrlrange[self._motors].copy()
        params = PhantomParams()
        self._counts_per_rad = np.array([counts_per_rad(r) for r in params.capstan_ratio])
        excitation = excitations(self._model, cocontraction, coupling.LIMB_PREFIX)
        self._ctrl = np.zeros(self._model.nu)
        for i, u in excitation.items():
            self._ctrl[i] = u
        self._state, _ = settle(self._model, self._ctrl, excitation, settle_s,
                                reset=coupling.reset_coupled)
        self._data = mujoco.MjData(self._model)
        self._ticks = 0
        self._ended = True

    @property
    def model(self) -> mujoco.MjModel:
        return self._model

    @property
    def data(self) -> mujoco.MjData:
        return self._data

    def _observation(self) -> dict:
        q = self._data.qpos[self._qpos]
        counts = np.floor(q * self._counts_per_rad).astype(np.int64)
        return {"encoder_counts": counts, "joint_angles_rad": counts / self._counts_per_rad,
                "time_s": np.float64(self._ticks * self._period_s)}

    def reset(self) -> dm_env.TimeStep:
        mujoco.mj_setState(self._model, self._data, self._state, STATE)
        self._data.ctrl[:] = self._ctrl
        mujoco.mj_forward(self._model, self._data)
        self._ticks = 0
        self._ended = False
        return dm_env.restart(self._observation())

    def step(self, action) -> dm_env.TimeStep:
        if self._ended:
            return self.reset()
        torque = np.clip(np.asarray(action, dtype=float), self._range[:, 0], self._range[:, 1])
        if torque.shape != (3,) or not np.all(np.isfinite(torque)):
            raise ValueError(f"action={action!r}: expected 3 finite motor torques (N m)")
        self._data.ctrl[self._motors] = torque
        with HillMuscleCallbacks():
            mujoco.mj_step(self._model, self._data, nstep=self._substeps)
        self._ticks += 1
        observation = self._observation()
        if self._ticks * self._period_s >= self._duration_s - 1e-12:
            self._ended = True
            return dm_env.truncation(0.0, observation)
        return dm_env.transition(0.0, observation)

    def action_spec(self) -> specs.BoundedArray:
        return specs.BoundedArray((3,), np.float64, self._range[:, 0], self._range[:, 1],
                                  name="motor_torques_nm")

    def observation_spec(self) -> dict:
        return {"encoder_counts": specs.Array((3,), np.int64, name="encoder_counts"),
                "joint_angles_rad": specs.Array((3,), np.float64, name="joint_angles_rad"),
                "time_s": specs.Array((), np.float64, name="time_s")}
