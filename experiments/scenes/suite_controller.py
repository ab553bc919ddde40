"""A servo controller as a policy of the haptic suite (:mod:`experiments.haptic_suite`).

The experiments run a controller (:mod:`phantom.controllers.law`: a
:class:`~phantom.controllers.law.
ControlLaw` or any object with ``reset()`` and ``__call__(t, x, v)``) inside the servo loop;
:class:`ControllerPolicy` runs the same controller against the suite's environment, as a
dm_control policy ``time_step -> action``, one control step a servo tick::

    env = haptic_suite.load("phantom_wrist", "hold_wall", task_kwargs={"random": 0})
    policy = ControllerPolicy.for_environment(env, "my_controllers:MyWall", stiffness=0.9)
    step = env.reset()
    while not step.last():
        step = env.step(policy(step))

What the controller sees at the control step ``k``, from the observation alone, as the
servo (:mod:`phantom.servo.discrete`) gives it:

- the tick time ``t_k = t_0 + k T``, ``t_0`` the episode's first ``time_s`` (the servo's
  clock, not the accumulated physics time);
- ``x_k = joint_angles_rad[0] - reference`` (rad): the base joint's encoder angle (the
  device's counts, quantised) from the task's reference, ``wall_rad`` (the wall's surface,
  the settled ``q1_0``) in ``hold_wall`` and ``target_rad`` (the moving target) in ``track``;
  the same zero at the operating point the onset experiment gives a user's controller. With
  ``reference=None`` no reference is subtracted: ``x_k`` is the encoder's reading from its own
  zero, what :class:`phantom.servo.compiled.CompiledServo` gives a law with
  ``encoder_offset=0`` (the ``adaptive_compliance`` task, whose strategies are built at the
  scene's absolute angles);
- ``v_k = (x_k - x_{k-1}) / T``, the servo's backward difference (:func:`phantom.servo.laws.
  velocity_estimate`, optionally low-passed at ``velocity_cutoff_hz``), ``v_0 = 0``;

and its force ``c_k`` is the base motor's torque command (N m at the motor shaft, ``gear``
13.3 at ``q1``). The action is ``u_k = clip(c_{k-d}, lo, hi)``: ``d = delay_samples`` ticks of
computation delay (:func:`phantom.servo.laws.delay_push`, the line starting at 0; default none),
then
the motor's range (:func:`phantom.servo.laws.saturate`), as the servo does (the environment refuses
an action outside its spec), applied over the coming control step (the zero-order hold). The
two other motors are commanded 0. On the episode's first step (``time_step.first()``) the
controller and the delay line are reset.
"""

from __future__ import annotations

import math

import numpy as np

from phantom.controllers.law import load_controller
from phantom.servo import laws

__all__ = ["ControllerPolicy"]

_REFERENCES = ("wall_rad", "target_rad")


class ControllerPolicy:
    """A controller of ``q1`` as a policy ``time_step -> action`` (module docstring).

    Parameters
    ----------
    controller : str or object
        ``"package.module:Name"`` (built with ``controller_kwargs`` by
        :func:`phantom.controllers.law.load_controller`, from the working folder or the installed
        environment) or a controller object (``reset()`` and ``__call__(t, x, v)``).
    action_spec : dm_env.specs.BoundedArray
        The environment's action spec (three motor torques, N m).
    period_s : float
        The control step ``T`` (s), the environment's ``control_timestep()``.
    velocity_cutoff_hz : float, optional
        First-order low-pass of the velocity estimate, ``a = exp(-2 pi f_c T)``; none: off.
    delay_samples : int
        Ticks between a command and its action (the servo's computation delay ``d``, >= 0).
    reference : str or None
        The observation subtracted from the encoder's angle: ``"auto"`` the task's
        ``wall_rad`` or ``target_rad``; another observation's name; ``None`` none.
    **controller_kwargs
        The constructor's keyword arguments of a ``package.module:Name`` controller.

    Raises
    ------
    ValueError
        One line: a controller that cannot be loaded or built, keyword arguments beside a
        controller object, a bad period, cut-off or delay.
    """

    def __init__(self, controller, action_spec, *, period_s: float,
                 velocity_cutoff_hz: float | None = None, delay_samples: int = 0,
                 reference: str | None = "auto", **controller_kwargs):
        if isinstance(controller, str):
            controller = load_controller(controller, **controller_kwargs)
        elif controller_kwargs:
            raise ValueError(f"controller keyword arguments {sorted(controller_kwargs)}: only "
                             f"for a 'package.module:Name' controller, not for a "
                             f"{type(controller).__name__} object")
        elif not (callable(controller) and callable(getattr(controller, "reset", None))):
            raise ValueError(f"controller {type(controller).__name__}: has no reset() and "
                             f"__call__(t, position, velocity)")
        if not (isinstance(period_s, int | float) and math.isfinite(period_s)
                and period_s > 0):
            raise ValueError(f"period_s={period_s!r}: must be > 0")
        if velocity_cutoff_hz is not None and not (math.isfinite(velocity_cutoff_hz)
                                                   and velocity_cutoff_hz > 0):
            raise ValueError(f"velocity_cutoff_hz={velocity_cutoff_hz!r}: must be > 0 (or "
                             f"None: no filter)")
        if isinstance(delay_samples, bool) or not isinstance(delay_samples, int) \
                or delay_samples < 0:
            raise ValueError(f"delay_samples={delay_samples!r}: must be a whole number >= 0")
        if reference is not None and not isinstance(reference, str):
            raise ValueError(f"reference={reference!r}: must be 'auto', an observation's "
                             f"name or None")
        self.controller = controller
        self.reference = reference
        self._delay = np.zeros(int(delay_samples))
        self._head = 0
        self._t0 = math.nan
        self._ticks = 0
        self.period_s = float(period_s)
        self.alpha = (0.0 if velocity_cutoff_hz is None
                      else math.exp(-2.0 * math.pi * velocity_cutoff_hz * self.period_s))
        self.shape = tuple(action_spec.shape)
        self.lower = float(np.asarray(action_spec.minimum).reshape(-1)[0])
        self.upper = float(np.asarray(action_spec.maximum).reshape(-1)[0])
        self._x_previous = math.nan
        self._v_previous = 0.0

    @classmethod
    def for_environment(cls, env, controller, *, velocity_cutoff_hz: float | None = None,
                        delay_samples: int = 0, reference: str | None = "auto",
                        **controller_kwargs) -> ControllerPolicy:
        """The policy for ``env``: its action spec and control step."""
        return cls(controller, env.action_spec(), period_s=env.control_timestep(),
                   velocity_cutoff_hz=velocity_cutoff_hz, delay_samples=delay_samples,
                   reference=reference, **controller_kwargs)

    def reset(self) -> None:
        """The controller's, the velocity estimate's, the clock's and the delay line's state
        back to the start."""
        self.controller.reset()
        self._x_previous = math.nan
        self._v_previous = 0.0
        self._delay[:] = 0.0
        self._head = 0
        self._t0 = math.nan
        self._ticks = 0

    def _reference(self, obs) -> float:
        if self.reference is None:
            return 0.0
        if self.reference != "auto":
            if self.reference not in obs:
                raise ValueError(f"reference={self.reference!r}: not an observation (keys "
                                 f"{', '.join(sorted(obs))})")
            return float(obs[self.reference])
        reference = next((obs[name] for name in _REFERENCES if name in obs), None)
        if reference is None:
            raise ValueError(f"observation keys {sorted(obs)}: need one of "
                             f"{', '.join(_REFERENCES)} (a haptic_suite task's reference; "
                             f"flat_observation is not supported), or reference=None")
        return float(reference)

    def __call__(self, time_step) -> np.ndarray:
        if time_step.first():
            self.reset()
        obs = time_step.observation
        if not (isinstance(obs, dict) and "joint_angles_rad" in obs):
            keys = sorted(obs) if isinstance(obs, dict) else type(obs).__name__
            raise ValueError(f"observation {keys}: needs joint_angles_rad (a haptic_suite "
                             f"task's; flat_observation is not supported)")
        x = float(obs["joint_angles_rad"][0]) - self._reference(obs)
        first = math.isnan(self._x_previous)
        v = laws.velocity_estimate(x, x if first else self._x_previous,
                                   0.0 if first else self._v_previous, self.period_s,
                                   self.alpha)
        self._x_previous, self._v_previous = x, v
        if math.isnan(self._t0):
            self._t0 = float(obs["time_s"])
        t = self._t0 + self._ticks * self.period_s
        self._ticks += 1
        force = float(np.asarray(self.controller(t, np.array([x]), np.array([v])),
                                 dtype=float).reshape(-1)[0])
        if not math.isfinite(force):
            raise ValueError(f"controller {type(self.controller).__name__}: force {force} at "
                             f"t={t:g} s, x={x:g} rad, v={v:g} rad/s: not a finite number")
        command, self._head = laws.delay_push(self._delay, self._head, force)
        action = np.zeros(self.shape)
        action[0] = laws.saturate(command, self.lower, self.upper)
        return action
