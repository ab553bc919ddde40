"""The controller under test: one interface, a compiled route and a Python route.

A controller is anything with ``reset()`` and ``__call__(t, position, velocity) -> force``
(:class:`phantom.servo.ServoController`); :class:`phantom.servo.ServoLoop` runs it once per
servo tick in Python. A :class:`ControlLaw` is such a controller whose force is a *law*, a
plain function numba can compile::

    force = law(t, x, v, state, params)

``t`` the tick time (s), ``x`` the encoder position and ``v`` the estimated velocity of one
joint (floats, joint units), ``state`` the law's own float64 vector (it may update it in
place; it starts as ``initial_state`` at every reset), ``params`` its float64 parameter
vector. The same function then runs both ways: called from Python for each joint at each tick
of a ``ServoLoop`` (a ``ControlLaw`` is an ordinary controller), or compiled by
:class:`phantom.compiled_servo.CompiledServo` into the servo's ``mjcb_control`` callback, with
no Python per tick. The two give bit-identical trajectories (``tests/phantom/test_control_law.py``).

A user's controller, in its own file::

    from phantom.control_law import ControlLaw

    def spring_law(t, x, v, state, params):
        return -params[0] * x - params[1] * v

    class MySpring(ControlLaw):
        def __init__(self, stiffness, damping=0.0):
            super().__init__(spring_law, params=(stiffness, damping))

and :func:`load_controller` finds it by name, ``load_controller("mymodule:MySpring",
stiffness=900.0)``, from the working folder or the installed environment. The built-in laws
(:mod:`phantom.controllers`) are written the same way.
"""

from __future__ import annotations

import hashlib
import importlib
import inspect
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from phantom.laws import jitable

__all__ = ["ControlLaw", "load_controller", "accepts_keyword", "compilable", "law_stamp",
           "Linearisation", "linearise_controller"]


class ControlLaw:
    """A controller given by a numba-compatible law (module docstring).

    Parameters
    ----------
    law : callable
        ``law(t, x, v, state, params) -> float``, scalar in ``x`` and ``v``; plain Python
        that numba can compile (no Python objects, no exceptions it cannot type).
    params : array_like
        The law's parameters, a flat float vector.
    initial_state : array_like
        The law's state at a reset, a flat float vector (empty for a stateless law).
    sources : tuple of str, optional
        Files the law's source is spread over besides its own module (for a law built from
        other laws); they key the compiled callback's on-disk cache.

    Notes
    -----
    Run from Python, each joint has its own state row; :attr:`state` is ``(n_joints, n)``
    once the controller has been called.
    """

    def __init__(self, law, params: ArrayLike = (), initial_state: ArrayLike = (),
                 sources: tuple[str, ...] = ()):
        if not callable(law):
            raise TypeError(f"law={law!r}: must be a function (t, x, v, state, params)")
        self.law = law
        self.params = _vector(params, "params")
        self.initial_state = _vector(initial_state, "initial_state")
        self.sources = tuple(sources)
        self.reset()

    def reset(self) -> None:
        """Every joint's state back to :attr:`initial_state` (at its next call)."""
        self.state: NDArray | None = None

    def __call__(self, t: float, position: ArrayLike, velocity: ArrayLike) -> NDArray:
        x = np.atleast_1d(np.asarray(position, dtype=float))
        v = np.broadcast_to(np.asarray(velocity, dtype=float), x.shape)
        if self.state is None or self.state.shape[0] != x.size:
            self.state = np.tile(self.initial_state, (x.size, 1))
        out = np.empty(x.size)
        for j in range(x.size):
            out[j] = self.law(float(t), x.flat[j], v.flat[j], self.state[j], self.params)
        return out.reshape(x.shape)


def _vector(values: ArrayLike, name: str) -> NDArray:
    out = np.array(values, dtype=float)
    if out.ndim > 1:
        raise ValueError(f"{name}={values!r}: must be a flat vector of floats")
    return np.ascontiguousarray(out.reshape(-1))


_REGISTERED: dict = {}


def compilable(law):
    """``law`` made callable from numba code (registered once); from Python it is unchanged."""
    if law not in _REGISTERED:
        _REGISTERED[law] = jitable(law)
    return _REGISTERED[law]


def law_stamp(controller: ControlLaw) -> int:
    """A hash of the files the law's source lives in (its module and ``sources``) and of the
    servo's own laws (:mod:`phantom.laws`, compiled into the same callback); the compiled
    callback closes over it, so numba's on-disk cache follows edits of either (numba's cache
    watches only the file a function is defined in)."""
    from phantom import laws

    digest = hashlib.sha256()
    files = [inspect.getsourcefile(controller.law) or "", *controller.sources, laws.__file__]
    for name in files:
        path = Path(name)
        digest.update(path.read_bytes() if path.is_file() else name.encode())
    return int.from_bytes(digest.digest()[:7], "little")


def load_controller(spec: str, **kwargs):
    """The controller ``spec`` names (``"package.module:Name"``) constructed with ``kwargs``.

    ``Name`` is a class or factory; the module is imported from the working folder first,
    then from the installed environment. The result must be a :class:`ControlLaw` (compiled
    into the servo where the servo can) or any object with ``reset()`` and ``__call__(t, x,
    v)`` (run through :class:`phantom.servo.ServoLoop`).

    Raises
    ------
    ValueError
        One line naming what is wrong: a malformed name, a module or attribute that does not
        exist, keyword arguments the constructor does not take, or an object that is not a
        controller.
    """
    target = _resolve(spec)
    try:
        inspect.signature(target).bind(**kwargs)
    except TypeError as error:
        raise ValueError(f"controller {spec!r}: {error} (given: "
                         f"{', '.join(sorted(kwargs)) or 'no parameters'})") from None
    except ValueError:  # no signature to check (a builtin); the call below will tell
        pass
    try:
        controller = target(**kwargs)
    except Exception as error:  # the constructor refused its arguments
        raise ValueError(f"controller {spec!r}: {spec.partition(':')[2]}"
                         f"({_shown_kwargs(kwargs)}) failed: "
                         f"{type(error).__name__}: {_first_line(error)}") from None
    if not (callable(controller) and callable(getattr(controller, "reset", None))):
        raise ValueError(f"controller {spec!r}: {type(controller).__name__} has no reset() "
                         f"and __call__(t, position, velocity)")
    return controller


def _resolve(spec: str):
    """The class or factory ``spec`` names (:func:`load_controller`'s look-up)."""
    module_name, sep, attribute = spec.partition(":")
    if not (sep and module_name and attribute):
        raise ValueError(f"controller {spec!r}: expected 'package.module:Name'")
    cwd = os.getcwd()
    added = cwd not in sys.path
    if added:
        sys.path.insert(0, cwd)
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as error:
        raise ValueError(f"controller {spec!r}: no module {error.name!r} in {cwd} or the "
                         f"installed environment") from None
    except Exception as error:  # the user's module failed on import: say where, in one line
        raise ValueError(f"controller {spec!r}: importing {module_name!r} failed: "
                         f"{type(error).__name__}: {_first_line(error)}") from None
    finally:
        if added:
            sys.path.remove(cwd)
    target = module
    for part in attribute.split("."):
        if not hasattr(target, part):
            raise ValueError(f"controller {spec!r}: module {module_name!r} has no "
                             f"{attribute!r}")
        target = getattr(target, part)
    if not callable(target):
        raise ValueError(f"controller {spec!r}: {attribute!r} is not a class or function")
    return target


def accepts_keyword(spec: str, name: str) -> bool:
    """Whether the constructor ``spec`` names takes the keyword argument ``name`` (by name, or
    through ``**kwargs``); ``ValueError`` as :func:`load_controller` if ``spec`` does not
    resolve."""
    target = _resolve(spec)
    try:
        parameters = inspect.signature(target).parameters.values()
    except (TypeError, ValueError):
        return True  # no signature to read: the constructor will tell
    return any(p.kind is p.VAR_KEYWORD or (p.name == name and p.kind in (
        p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)) for p in parameters)


def _first_line(error: BaseException) -> str:
    text = str(error).strip()
    return text.splitlines()[0] if text else ""


def _shown_kwargs(kwargs: dict) -> str:
    return ", ".join(f"{k}={v!r}" for k, v in sorted(kwargs.items()))


@dataclass(frozen=True)
class Linearisation:
    """A controller's law linearised at ``x = x0, v = v0`` (:func:`linearise_controller`).

    ``force`` is ``F(x0, v0)`` and ``dforce_dx``, ``dforce_dv`` its slopes, all in the
    controller's units (actuator ctrl units per joint unit); ``stateful``: the law's state
    changed under the probe, so the slopes are its instantaneous response from its initial
    state only, not its state's dynamics (an integrator, a filter, a passivity observer).
    """

    force: float
    dforce_dx: float
    dforce_dv: float
    stateful: bool


def linearise_controller(controller, *, t: float = 0.0, x0: float = 0.0, v0: float = 0.0,
                         x_step: float = 1e-6, v_step: float = 1e-4) -> Linearisation:
    """The slopes of ``controller``'s force at ``x = x0, v = v0`` by central differences.

    ``dF/dx = (F(x0 + h, v0) - F(x0 - h, v0)) / 2h`` and ``dF/dv = (F(x0, v0 + g) - F(x0,
    v0 - g)) / 2g`` (``h = x_step``, ``g = v_step``; exact for a linear law up to rounding,
    ``O(h^2)`` for a smooth one; at a kink such as a wall's surface it is the mean of the two
    sides, so a start point inside a wall wants ``h`` below its depth). ``x0`` is the
    operating point in the controller's own coordinates (the encoder's reading there), e.g.
    a static equilibrium against a steady push. Each
    probe starts from the controller's initial state: a :class:`ControlLaw`'s law is called
    on a copy of :attr:`ControlLaw.initial_state` (``stateful`` if the law changed it); any
    other controller is ``reset()`` and called twice with the same input (``stateful`` if the
    two forces differ), and ``reset()`` again after.

    Raises
    ------
    ValueError
        When the law's force is not a finite number.

    Examples
    --------
    >>> lin = linearise_controller(ControlLaw(lambda t, x, v, s, p: -p[0] * x - p[1] * v,
    ...                                       params=(900.0, 2.0)))
    >>> round(lin.dforce_dx, 9), round(lin.dforce_dv, 9), lin.stateful
    (-900.0, -2.0, False)
    """
    changed = False

    def force(x: float, v: float) -> float:
        nonlocal changed
        if isinstance(controller, ControlLaw):
            state = controller.initial_state.copy()
            out = controller.law(float(t), float(x), float(v), state, controller.params)
            changed |= not np.array_equal(state, controller.initial_state)
        else:
            controller.reset()
            out = _first(controller(float(t), np.array([x]), np.array([v])))
            changed |= _first(controller(float(t), np.array([x]), np.array([v]))) != out
            controller.reset()
        value = float(_first(out))
        if not math.isfinite(value):
            raise ValueError(f"controller {type(controller).__name__}: force {value} at "
                             f"x={x:g}, v={v:g}: not a finite number")
        return value

    x0, v0 = float(x0), float(v0)
    f0 = force(x0, v0)
    dx = (force(x0 + x_step, v0) - force(x0 - x_step, v0)) / (2.0 * x_step)
    dv = (force(x0, v0 + v_step) - force(x0, v0 - v_step)) / (2.0 * v_step)
    return Linearisation(f0, dx, dv, changed)


def _first(value) -> float:
    return float(np.asarray(value, dtype=float).reshape(-1)[0])
