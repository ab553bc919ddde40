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
import os
import sys
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from phantom.laws import jitable

__all__ = ["ControlLaw", "load_controller", "compilable", "law_stamp"]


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
    """A hash of the files the law's source lives in (its module and ``sources``); the
    compiled callback closes over it, so numba's on-disk cache follows edits of the law."""
    digest = hashlib.sha256()
    files = [inspect.getsourcefile(controller.law) or "", *controller.sources]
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
    try:
        inspect.signature(target).bind(**kwargs)
    except TypeError as error:
        raise ValueError(f"controller {spec!r}: {error} (given: "
                         f"{', '.join(sorted(kwargs)) or 'no parameters'})") from None
    except ValueError:  # no signature to check (a builtin); the call below will tell
        pass
    controller = target(**kwargs)
    if not (callable(controller) and callable(getattr(controller, "reset", None))):
        raise ValueError(f"controller {spec!r}: {type(controller).__name__} has no reset() "
                         f"and __call__(t, position, velocity)")
    return controller
