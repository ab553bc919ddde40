"""Built-in controllers: virtual environments and the passivity controller that guards them.

Each is a :class:`phantom.controllers.law.ControlLaw`: a law ``force = law(t, x, v, state,
params)`` of one joint's encoder position ``x`` and velocity estimate ``v``, written once and
run either tick by tick from Python (:class:`phantom.servo.loop.ServoLoop`) or compiled into the
servo's callback (:class:`phantom.servo.compiled.CompiledServo`). Forces are on the device,
positive along the joint axis.

:class:`VirtualSpringDamper`
    ``F = -K (x - x_0) - B v``: holds a point (a position servo, a haptic "detent").
:class:`VirtualWall`
    unilateral: ``F = -(K p + B v)`` while penetrating (``p = x - x_wall > 0``, into the wall),
    0 outside. With ``v`` the backward difference this is the wall of Colgate and Schenkel
    (1997) and of Gil et al. (2004) and Hulin et al. (2008):
    ``F_k = -(K x_k + B (x_k - x_{k-1}) / T)``. The damping term acts whenever the device is
    inside, so on the way out it can pull (``K p + B v < 0``); that is the linear wall the
    stability theory assumes (docs/design.md, "the sampled-data wall").
:class:`PassivityController`
    Hannaford and Ryu (2002): a passivity observer measures the energy the wrapped environment
    has exchanged with the device; when the environment has generated energy (the observed
    energy is negative) an adaptive damper dissipates it.
:class:`PassiveWall`
    the wall inside the passivity controller, built from plain keyword arguments, so an
    experiment takes it by name (``--set controller=phantom.controllers.builtin:PassiveWall
    --set controller.stiffness=3.6``).
:class:`MovingTarget`
    any law rendered in a frame moving with a sinusoidal target ``r(t)``: the wrapped law sees
    ``x - r(t)`` and ``v - r'(t)`` (a wall or a spring that moves slowly with the task).

References
----------
- J. E. Colgate and G. G. Schenkel, "Passivity of a class of sampled-data systems: application
  to haptic interfaces", J. Robotic Systems 14(1), 1997.
- J. J. Gil, A. Avello, A. Rubio and J. Florez, "Stability analysis of a 1 DOF haptic interface
  using the Routh-Hurwitz criterion", IEEE Trans. Control Systems Technology 12(4), 2004.
- T. Hulin, C. Preusche and G. Hirzinger, "Stability boundary for haptic rendering: influence
  of physical damping", IROS 2006; "... of human operator", IROS 2008.
- B. Hannaford and J.-H. Ryu, "Time-domain passivity control of haptic interfaces", IEEE Trans.
  Robotics and Automation 18(1), 2002.
- J.-H. Ryu, Y. S. Kim and B. Hannaford, "Sampled- and continuous-time passivity and stability
  of virtual environments", IEEE Trans. Robotics 20(4), 2004 (the observer over the held force).
"""

from __future__ import annotations

import functools
import inspect
import math

import numpy as np

from phantom.controllers.law import ControlLaw, compilable

__all__ = ["VirtualSpringDamper", "VirtualWall", "PassivityController", "PassiveWall",
           "MovingTarget", "OBSERVERS", "spring_damper_law", "wall_law", "passivity_law",
           "moving_law", "target_position"]

OBSERVERS = ("held_force", "instantaneous")
"""Energy observers of :class:`PassivityController` (their code in its parameters: 0, 1)."""


def spring_damper_law(t, x, v, state, params):
    """``F = -K (x - x_0) - B v`` with ``params = (K, B, x_0)``; stateless."""
    return -params[0] * (x - params[2]) - params[1] * v


def wall_law(t, x, v, state, params):
    """``F = -(K p + B v)`` for ``p = x - x_wall > 0``, else 0; ``params = (K, B, x_wall)``."""
    p = x - params[2]
    if p > 0.0:
        return -(params[0] * p + params[1] * v)
    return 0.0


def _scalar(value, name: str) -> float:
    array = np.asarray(value, dtype=float)
    if array.size != 1:
        raise ValueError(f"{name}={value!r}: must be one number (one law per joint)")
    return float(array.reshape(-1)[0])


class VirtualSpringDamper(ControlLaw):
    """A virtual spring-damper holding the point ``anchor``: ``F = -K (x - x_0) - B v``.

    Parameters
    ----------
    stiffness : float
        ``K`` (N/m, or N m/rad on a hinge).
    damping : float
        ``B`` (N s/m), acting on the servo's velocity estimate.
    anchor : float
        ``x_0``, the point held.

    Examples
    --------
    >>> spring = VirtualSpringDamper(stiffness=500.0, damping=2.0, anchor=0.01)
    >>> float(spring(0.0, np.array([0.012]), np.array([0.1]))[0])
    -1.2
    """

    def __init__(self, stiffness: float, damping: float = 0.0, anchor: float = 0.0):
        self.stiffness, self.damping = float(stiffness), float(damping)
        self.anchor = _scalar(anchor, "anchor")
        super().__init__(spring_damper_law, (self.stiffness, self.damping, self.anchor))


class VirtualWall(ControlLaw):
    """A unilateral virtual wall at ``position``, occupying ``x > position``.

    ``F = -(K p + B v)`` for ``p = x - x_wall > 0`` (penetrating), ``F = 0`` for ``p <= 0``.
    With the servo's backward-difference velocity this is
    ``F_k = -(K x_k + B (x_k - x_{k-1}) / T)`` inside the wall (Colgate and Schenkel 1997).

    Parameters
    ----------
    stiffness : float
        ``K`` (N/m).
    damping : float
        ``B`` (N s/m), on the estimated velocity; may be negative (to study the bounds).
    position : float
        ``x_wall`` (m): the wall's surface.

    Examples
    --------
    >>> wall = VirtualWall(stiffness=1000.0, damping=1.0)
    >>> wall(0.0, np.array([-0.001, 0.002]), np.array([0.5, 0.5])).tolist()
    [0.0, -2.5]
    """

    def __init__(self, stiffness: float, damping: float = 0.0, position: float = 0.0):
        self.stiffness, self.damping = float(stiffness), float(damping)
        self.position = _scalar(position, "position")
        super().__init__(wall_law, (self.stiffness, self.damping, self.position))


# passivity observer/controller: its state and parameters ahead of the environment's
(_STARTED, _T_PREVIOUS, _X_PREVIOUS, _F_PREVIOUS, _ENERGY, _ALPHA, _PO_STATE) = range(7)
(_MAX_DAMPING, _OBSERVER, _PO_PARAMS) = range(3)


@functools.cache
def passivity_law(environment_law):
    """The Hannaford-Ryu law around ``environment_law`` (:class:`PassivityController`).

    ``state = (started, t_{k-1}, x_{k-1}, F_{k-1}, W_{k-1}, alpha_{k-1}, *environment's)``,
    ``params = (max_damping, observer code, *environment's)``.
    """
    environment = compilable(environment_law)

    def law(t, x, v, state, params):
        force = environment(t, x, v, state[_PO_STATE:], params[_PO_PARAMS:])
        if state[_STARTED] == 0.0:  # the first tick only initialises
            state[_STARTED], state[_T_PREVIOUS], state[_X_PREVIOUS] = 1.0, t, x
            state[_F_PREVIOUS], state[_ENERGY], state[_ALPHA] = force, 0.0, 0.0
            return force
        period = t - state[_T_PREVIOUS]
        held_force = params[_OBSERVER] == 0.0
        if held_force:
            energy = state[_ENERGY] - state[_F_PREVIOUS] * (x - state[_X_PREVIOUS])
        else:
            energy = state[_ENERGY] - force * v * period
        needed = 0.0
        if energy < 0.0 and v != 0.0:
            needed = -energy / (period * v * v)
        alpha = min(needed, params[_MAX_DAMPING])
        force = force - alpha * v
        if not held_force:
            energy = energy + alpha * v * v * period
        state[_T_PREVIOUS], state[_X_PREVIOUS], state[_F_PREVIOUS] = t, x, force
        state[_ENERGY], state[_ALPHA] = energy, alpha
        return force

    law.__qualname__ = f"passivity_law({environment_law.__qualname__})"
    return law


class PassivityController(ControlLaw):
    """Hannaford-Ryu passivity observer and controller around a :class:`ControlLaw`.

    The one-port is the virtual environment: it receives the device's velocity and returns a
    force ``F`` on the device, so the power it *absorbs* is ``-F v``. It is passive when the
    energy it has absorbed since the start, ``W``, never goes negative. Each tick:

    1. **Observer.** ``W_k = W_{k-1} + dW_k`` with, by default (``observer="held_force"``),
       the energy of the last hold interval, ``dW_k = -F_{k-1} (x_k - x_{k-1})``: the force
       actually held over ``[t_{k-1}, t_k)`` times the displacement measured over it, which is
       exact for a zero-order hold without delay (Ryu, Kim and Hannaford 2004). The original
       form (``observer="instantaneous"``, Hannaford and Ryu 2002, Eq. 9) is
       ``dW_k = -F_k v_k T`` with ``F_k`` the force computed this tick; with a backward
       difference it counts the discretised spring as dissipative and misses the hold's
       activity, so it does not stabilise a wall whose instability is that activity.
    2. **Controller.** ``F_k = F_env`` (the wrapped controller's force); if ``W_k < 0`` and
       ``v_k != 0`` an adaptive damper ``alpha_k = min(-W_k / (T v_k^2), max_damping)`` adds
       ``-alpha_k v_k``, enough to dissipate the observed active energy over one period. With
       the instantaneous observer its dissipation ``alpha_k v_k^2 T`` is added to ``W_k`` at
       once (Hannaford and Ryu's Eq. 12); with the held-force observer it is measured at the
       next tick like any other force.

    ``T`` is the time between ticks (from ``t``); the first tick only initialises. Per joint
    for several joints. Compiled like any other law, so it runs in the compiled servo too.

    Parameters
    ----------
    environment : ControlLaw
        The controller whose activity is observed, e.g. :class:`VirtualWall`.
    max_damping : float
        Upper bound on ``alpha`` (N s/m): when ``v_k`` is nearly 0 the damper needed is huge and
        the force would saturate the motor; default unbounded.
    observer : {"held_force", "instantaneous"}

    Attributes
    ----------
    energy : numpy.ndarray
        ``W_k`` (J) per joint, energy absorbed by the environment plus controller so far.
    alpha : numpy.ndarray
        The last adaptive damping (N s/m) per joint.

    Examples
    --------
    Pressed 1 mm into a 1000 N/m wall and let out again in two ticks, the held force did more
    work on the way out (2 N over 1 mm) than it absorbed on the way in (1 N over 1 mm): the
    observer sees -1 mJ and the damper cancels the outward push:

    >>> pc = PassivityController(VirtualWall(1000.0))
    >>> pc.reset()
    >>> [float(pc(k * 1e-3, np.array([x]), np.array([v]))[0])
    ...  for k, (x, v) in enumerate([(0.001, 0.0), (0.002, 1.0), (0.001, -1.0)])]
    [-1.0, -2.0, 0.0]
    >>> float(pc.energy[0]), float(pc.alpha[0])
    (-0.001, 1.0)
    """

    def __init__(self, environment: ControlLaw, *, max_damping: float = math.inf,
                 observer: str = "held_force"):
        if observer not in OBSERVERS:
            raise ValueError(f"observer={observer!r}: must be one of {', '.join(OBSERVERS)}")
        if not max_damping >= 0.0:
            raise ValueError(f"max_damping={max_damping!r}: must be >= 0")
        if not isinstance(environment, ControlLaw):
            raise ValueError(f"environment {type(environment).__name__}: the passivity "
                             f"controller wraps a ControlLaw (phantom.controllers.law)")
        self.environment = environment
        self.max_damping = float(max_damping)
        self.observer = observer
        super().__init__(
            passivity_law(environment.law),
            (self.max_damping, float(OBSERVERS.index(observer)), *environment.params),
            (*np.zeros(_PO_STATE), *environment.initial_state),
            sources=(inspect.getsourcefile(environment.law), *environment.sources))

    def _column(self, i: int) -> np.ndarray:
        return np.zeros(1) if self.state is None else self.state[:, i].copy()

    @property
    def energy(self) -> np.ndarray:
        return self._column(_ENERGY)

    @property
    def alpha(self) -> np.ndarray:
        return self._column(_ALPHA)


class PassiveWall(PassivityController):
    """:class:`VirtualWall` guarded by the Hannaford-Ryu :class:`PassivityController`, from
    keyword arguments only (numbers and a name), so that ``load_controller`` and the
    experiments' ``controller=phantom.controllers.builtin:PassiveWall`` build it.

    ``PassiveWall(k, b, x_w, max_damping=a, observer=o)`` is
    ``PassivityController(VirtualWall(k, b, x_w), max_damping=a, observer=o)``.

    Parameters
    ----------
    stiffness, damping, position : float
        The wall's ``K``, ``B`` and surface (:class:`VirtualWall`; joint units).
    max_damping, observer
        The passivity controller's (:class:`PassivityController`).

    Examples
    --------
    >>> ticks = [(0.001, 0.0), (0.002, 1.0), (0.001, -1.0)]
    >>> def run(c):
    ...     return [float(c(k * 1e-3, np.array([x]), np.array([v]))[0])
    ...             for k, (x, v) in enumerate(ticks)]
    >>> run(PassiveWall(1000.0)) == run(PassivityController(VirtualWall(1000.0)))
    True
    """

    def __init__(self, stiffness: float, damping: float = 0.0, position: float = 0.0, *,
                 max_damping: float = math.inf, observer: str = "held_force"):
        super().__init__(VirtualWall(stiffness, damping, position), max_damping=max_damping,
                         observer=observer)


# moving target: its parameters ahead of the wrapped law's; no state of its own
(_AMPLITUDE, _OMEGA, _TARGET_PARAMS) = (0, 1, 2)


def target_position(t, amplitude: float, frequency_hz: float):
    """The target's displacement ``r(t) = A sin(2 pi f t)`` (joint units; ``t`` array or float).

    >>> float(target_position(0.25, 0.02, 1.0))
    0.02
    """
    return amplitude * np.sin(2.0 * math.pi * frequency_hz * np.asarray(t, dtype=float))


@functools.cache
def moving_law(inner_law):
    """``inner_law`` in the frame of the target ``r(t) = A sin(w t)`` (:class:`MovingTarget`).

    ``params = (A, w, *inner's)``, ``state = inner's``.
    """
    inner = compilable(inner_law)

    def law(t, x, v, state, params):
        a, w = params[_AMPLITUDE], params[_OMEGA]
        r = a * math.sin(w * t)
        return inner(t, x - r, v - a * w * math.cos(w * t), state, params[_TARGET_PARAMS:])

    law.__qualname__ = f"moving_law({inner_law.__qualname__})"
    return law


class MovingTarget(ControlLaw):
    """A :class:`ControlLaw` rendered around a target moving as ``r(t) = A sin(2 pi f t)``.

    The wrapped law is given ``x - r(t)`` and ``v - r'(t)`` (the target's exact velocity, not
    a difference), so a wall or spring whose surface or anchor is ``x_0`` renders it at
    ``x_0 + r(t)``; ``t`` is the servo's tick time. With ``A = 0`` the force is the wrapped
    law's, bit for bit. The wrapped law's state is this law's state (no state of its own), so
    a strategy's own read-outs of its state (e.g. ``TankWall.gains``) apply unchanged to
    :attr:`inner`.

    Parameters
    ----------
    inner : ControlLaw
        The law moved, e.g. :class:`VirtualWall`.
    amplitude : float
        ``A`` (joint units).
    frequency_hz : float
        ``f`` (Hz), >= 0.

    Examples
    --------
    A 1000 N/m wall at 0 moved 2 mm up at t = 0.25 s (quarter period of 1 Hz): 3 mm of
    encoder reading is 1 mm inside it:

    >>> moved = MovingTarget(VirtualWall(1000.0), amplitude=0.002, frequency_hz=1.0)
    >>> round(float(moved(0.25, np.array([0.003]), np.array([0.0]))[0]), 12)
    -1.0
    """

    def __init__(self, inner: ControlLaw, *, amplitude: float, frequency_hz: float):
        if not isinstance(inner, ControlLaw):
            raise ValueError(f"inner {type(inner).__name__}: MovingTarget moves a ControlLaw "
                             f"(phantom.controllers.law)")
        if not (math.isfinite(amplitude) and math.isfinite(frequency_hz) and frequency_hz >= 0):
            raise ValueError(f"amplitude={amplitude!r}, frequency_hz={frequency_hz!r}: must be "
                             f"finite, the frequency >= 0")
        self.inner = inner
        self.amplitude, self.frequency_hz = float(amplitude), float(frequency_hz)
        super().__init__(moving_law(inner.law),
                         (self.amplitude, 2.0 * math.pi * self.frequency_hz, *inner.params),
                         inner.initial_state,
                         sources=(inspect.getsourcefile(inner.law), *inner.sources))
