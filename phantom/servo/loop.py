"""The sampled-data servo loop over a MuJoCo model's physics steps.

Every ``period_s`` (1 kHz by default) the servo reads the encoder, estimates the velocity,
computes a force, and the amplifier holds that force until the next tick (zero-order hold),
possibly after a computation delay of whole samples (docs/design.md section 5).

The tick on numbers (encoder, velocity estimate, controller, delay, saturation: the sequence
of equations, the controller protocol) is :class:`~phantom.servo.discrete.DiscreteServo` in
:mod:`phantom.servo.discrete` (import its names from there).
:class:`ServoLoop` binds a :class:`DiscreteServo` to any MuJoCo model: positions from named
joints, forces to named actuators (``data.ctrl``), split like dm_control's ``composer`` into a
control timestep (the servo period) and a physics timestep (``model.opt.timestep``, which must
divide the period); :meth:`ServoLoop.before_substep` is the hook to call before every physics
step, and :meth:`ServoLoop.run` the fast path that ticks and then takes the period's physics
steps in one ``mj_step(..., nstep)`` call, recording each tick in a :class:`ServoRecord`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from phantom.catalog import substeps_per_period
from phantom.servo.discrete import (
    DiscreteServo,
)

__all__ = ["ServoRecord", "ServoLoop", "object_ids", "SERVO_NUSERDATA"]

#: ``nuserdata`` a model needs to run :class:`phantom.servo.compiled.CompiledServo` (the
#: testbed's coupled scenes reserve it).
SERVO_NUSERDATA = 2


@dataclass
class ServoRecord:
    """Per-tick samples of a :meth:`ServoLoop.run`; row ``k`` is tick ``k`` at ``time_s[k]``.

    ``qpos`` and ``qvel`` are the model's full state at the tick (before the tick's physics
    steps); ``position`` is the true position of the servo's joints, ``measured`` the encoder
    reading, ``velocity`` the estimate, ``command`` the controller output and ``applied`` the
    delayed, saturated command held until the next tick. ``status`` is ``"ok"`` or
    ``"diverged"`` (a non-finite state or a joint beyond ``max_abs_position``; the record then
    stops at the last good tick).
    """

    time_s: NDArray
    qpos: NDArray
    qvel: NDArray
    position: NDArray
    measured: NDArray
    velocity: NDArray
    command: NDArray
    applied: NDArray
    status: str = "ok"
    cause: str = ""


def object_ids(model, obj, names, what: str) -> list[int]:
    """Ids of the model's joints or actuators (``obj``) named or numbered in ``names``;
    ``ValueError`` naming the first that does not exist."""
    out = []
    for name in names:
        if isinstance(name, int | np.integer):
            count = model.njnt if obj == mujoco.mjtObj.mjOBJ_JOINT else model.nu
            if not 0 <= int(name) < count:
                raise ValueError(f"{what} index {name}: the model has {count}")
            out.append(int(name))
            continue
        i = mujoco.mj_name2id(model, obj, name)
        if i < 0:
            raise ValueError(f"the model has no {what} {name!r}")
        out.append(i)
    return out


class ServoLoop:
    """A :class:`DiscreteServo` ticking every ``period_s`` over a MuJoCo model's physics steps.

    Parameters
    ----------
    model : mujoco.MjModel
        Any model; ``model.opt.timestep`` must divide ``period_s``.
    controller : ServoController
        See the module docstring for the protocol.
    joints : sequence of str or int
        1-DOF joints (slide or hinge) whose ``qpos`` the encoder reads.
    actuators : sequence of str or int
        Actuators whose ``ctrl`` receives the commands (one per command).
    period_s, delay_samples, encoder_resolution, velocity_cutoff_hz, encoder_offset
        As in :class:`DiscreteServo`.
    force_limits : (array_like, array_like), optional
        Motor limits ``(lower, upper)``; default: each actuator's ``ctrlrange`` if it is
        ``ctrllimited``, else unlimited.

    Notes
    -----
    Two ways to drive it, which give identical trajectories:

    * your own physics loop, calling :meth:`before_substep` before every ``mj_step`` (the
      dm_control ``before_substep`` pattern): it ticks on every ``substeps``-th call and
      otherwise rewrites the held command;
    * :meth:`run`, which ticks and then calls ``mujoco.mj_step(model, data, nstep=substeps)``
      so that the hold costs no Python per physics step.

    Examples
    --------
    >>> import mujoco
    >>> xml = ('<mujoco><option timestep="0.0002"/><worldbody><body><joint name="x" '
    ...        'type="slide" axis="1 0 0"/><geom size="0.01" mass="0.1"/></body></worldbody>'
    ...        '<actuator><motor name="m" joint="x" ctrlrange="-5 5"/></actuator></mujoco>')
    >>> model = mujoco.MjModel.from_xml_string(xml)
    >>> data = mujoco.MjData(model)
    >>> data.qpos[0] = 0.01
    >>> loop = ServoLoop(model, lambda t, x, v: -200.0 * x - 2.0 * v, joints=["x"],
    ...                  actuators=["m"])
    >>> loop.substeps
    5
    >>> rec = loop.run(data, 0.5)
    >>> rec.time_s.size, abs(float(rec.position[-1, 0])) < 1e-3
    (500, True)
    """

    def __init__(self, model: mujoco.MjModel, controller, *, joints: Sequence, actuators:
                 Sequence, period_s: float = 1e-3, delay_samples: int = 0,
                 encoder_resolution: float = 0.0, velocity_cutoff_hz: float | None = None,
                 force_limits: tuple[ArrayLike, ArrayLike] | None = None,
                 encoder_offset: ArrayLike = 0.0):
        self.model = model
        self.substeps = substeps_per_period(period_s, model.opt.timestep)
        self.joint_ids = object_ids(model, mujoco.mjtObj.mjOBJ_JOINT, joints, "joint")
        for j in self.joint_ids:
            if int(model.jnt_type[j]) not in (int(mujoco.mjtJoint.mjJNT_SLIDE),
                                              int(mujoco.mjtJoint.mjJNT_HINGE)):
                raise ValueError(f"joint {joints[self.joint_ids.index(j)]!r}: the servo reads "
                                 f"slide and hinge joints only")
        self.qpos_adr = np.array([model.jnt_qposadr[j] for j in self.joint_ids])
        self.actuator_ids = np.array(object_ids(model, mujoco.mjtObj.mjOBJ_ACTUATOR, actuators,
                                          "actuator"))
        if force_limits is None:
            limited = model.actuator_ctrllimited[self.actuator_ids].astype(bool)
            ranges = model.actuator_ctrlrange[self.actuator_ids]
            force_limits = (np.where(limited, ranges[:, 0], -np.inf),
                            np.where(limited, ranges[:, 1], np.inf))
        self.servo = DiscreteServo(controller, period_s=period_s, delay_samples=delay_samples,
                                   encoder_resolution=encoder_resolution,
                                   velocity_cutoff_hz=velocity_cutoff_hz,
                                   encoder_offset=encoder_offset,
                                   force_lower=force_limits[0], force_upper=force_limits[1])
        self._substep = 0
        self.t0 = 0.0

    @property
    def period_s(self) -> float:
        return self.servo.period_s

    def joint_positions(self, data: mujoco.MjData) -> NDArray:
        """True positions of the servo's joints."""
        return data.qpos[self.qpos_adr].copy()

    def reset(self, data: mujoco.MjData, initial_command: ArrayLike = 0.0) -> None:
        """Reset the servo (controller, estimator, delay line) and hold ``initial_command``.

        The next physics step is a tick; ``data.time`` is the time of tick 0.
        """
        self.servo.reset(np.broadcast_to(np.asarray(initial_command, dtype=float),
                                         self.actuator_ids.shape))
        self._substep = 0
        self.t0 = float(data.time)
        data.ctrl[self.actuator_ids] = self.servo.applied

    def tick(self, data: mujoco.MjData) -> NDArray:
        """Tick now: read the encoder, compute, and write the held command into ``data.ctrl``."""
        t = self.t0 + self.servo.ticks * self.servo.period_s
        u = self.servo.tick(t, self.joint_positions(data))
        data.ctrl[self.actuator_ids] = u
        return u

    def before_substep(self, data: mujoco.MjData) -> None:
        """Call before every physics step: ticks on every ``substeps``-th call, otherwise
        re-applies the held command (zero-order hold)."""
        if self._substep % self.substeps == 0:
            self.tick(data)
        else:
            data.ctrl[self.actuator_ids] = self.servo.applied
        self._substep += 1

    def run(self, data: mujoco.MjData, duration_s: float, *, reset: bool = True,
            initial_command: ArrayLike = 0.0, max_abs_position: float = np.inf) -> ServoRecord:
        """Tick for ``duration_s`` (whole periods), stepping the physics; the per-tick record.

        With ``reset`` the servo is reset first (:meth:`reset` with ``initial_command``).
        """
        if reset:
            self.reset(data, initial_command)
        n = int(round(duration_s / self.servo.period_s))
        m, na, nj = self.model, self.actuator_ids.size, len(self.joint_ids)
        rec = ServoRecord(np.empty(n), np.empty((n, m.nq)), np.empty((n, m.nv)),
                          np.empty((n, nj)), np.empty((n, nj)), np.empty((n, nj)),
                          np.empty((n, na)), np.empty((n, na)))
        k = 0
        for k in range(n):
            rec.time_s[k] = data.time
            rec.qpos[k], rec.qvel[k] = data.qpos, data.qvel
            rec.position[k] = data.qpos[self.qpos_adr]
            self.tick(data)
            s = self.servo
            rec.measured[k], rec.velocity[k] = s.position, s.velocity
            rec.command[k], rec.applied[k] = np.broadcast_to(s.command, (na,)), s.applied
            mujoco.mj_step(m, data, nstep=self.substeps)
            self._substep += self.substeps
            if not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
                rec.status, rec.cause = "diverged", f"non-finite state after t={data.time:.4f} s"
                break
            if np.any(np.abs(data.qpos[self.qpos_adr]) > max_abs_position):
                rec.status = "diverged"
                rec.cause = f"|position| beyond {max_abs_position:g} after t={data.time:.4f} s"
                break
        else:
            k = n
        if rec.status != "ok":
            k += 1
        for name in ("time_s", "qpos", "qvel", "position", "measured", "velocity", "command",
                     "applied"):
            setattr(rec, name, getattr(rec, name)[:k])
        return rec
