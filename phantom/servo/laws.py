"""The servo tick's laws, written once: encoder, velocity estimate, delay line, saturation.

One tick ``k`` of the sampled-data servo (docs/design.md, "the servo loop")::

    x_k = floor((q_k - q_z) / D) D               encoder zeroed at q_z, resolution D (0: off)
    v_k = a v_{k-1} + (1 - a) (x_k - x_{k-1}) / T   backward difference, first-order low-pass
    c_k = law(t_k, x_k, v_k, state, params)       the controller (phantom.controllers.law)
    u_k = clip(c_{k-d}, lo, hi)                  d samples of delay, motor saturation

Each line is a function here, registered with :func:`numba.extending.register_jitable`: from
Python they are plain functions (:class:`phantom.servo.loop.DiscreteServo` calls them tick by tick),
and numba compiles the same source into the servo's ``mjcb_control`` callback
(:mod:`phantom.servo.compiled`). That is what makes the two routes bit-identical.

:func:`quantise`, :func:`low_pass` and :func:`saturate` work elementwise on numpy arrays in
Python and on floats in numba; :func:`delay_push` works on one channel's ring.
"""

from __future__ import annotations

import numpy as np

__all__ = ["jitable", "quantise", "encoder", "velocity_estimate", "low_pass", "delay_push",
           "saturate"]

try:
    from numba.extending import register_jitable as jitable
except ImportError:  # pragma: no cover - numba is a dependency; the Python route still runs
    def jitable(function=None, **_options):
        """Without numba: the function itself."""
        return function if function is not None else (lambda f: f)


@jitable
def quantise(x, resolution):
    """Encoder reading ``floor(x / D) D`` of position ``x`` for the quantum ``D > 0``; ``x``
    for ``D = 0``.

    An incremental encoder counts edges, so the reading is rounded down to a whole count; a
    position that is a whole number of counts reads back exactly, which makes ``x = 0``
    (a wall's surface at a count boundary) reachable.

    Examples
    --------
    >>> quantise(np.array([0.0, 0.7e-5, 1.0e-5, -0.2e-5]), 1e-5).tolist()
    [0.0, 0.0, 1e-05, -1e-05]
    """
    if resolution > 0.0:
        return np.floor(x / resolution) * resolution
    return x


@jitable
def encoder(q, zero, resolution):
    """Encoder reading ``floor((q - q_z) / D) D`` of the joint at ``q``, zeroed at ``q_z``.

    The PHANToM's encoders are incremental: they count from wherever they were reset, and a
    PHANToM Premium is calibrated by resetting them with the arm held at a known pose
    (OpenHaptics' ``HD_CALIBRATION_ENCODER_RESET``). ``q_z`` is that pose in the model's joint
    coordinate, so a controller sees its joint's position from the calibration point.
    ``q_z = 0`` reads ``q`` itself (``q - 0.0`` is ``q`` to the bit), which is what the
    built-in controllers use.

    Examples
    --------
    >>> float(encoder(0.25, 0.25, 0.0)), float(encoder(0.3, 0.25, 0.02))
    (0.0, 0.04)
    """
    return quantise(q - zero, resolution)


@jitable
def low_pass(previous, raw, alpha):
    """First-order low-pass ``a v_{k-1} + (1 - a) r_k`` (``a = 0``: no filtering)."""
    return alpha * previous + (1.0 - alpha) * raw


@jitable
def velocity_estimate(x, x_previous, v_previous, period_s, alpha):
    """``v_k = a v_{k-1} + (1 - a) (x_k - x_{k-1}) / T``.

    On the first tick the caller passes ``x_previous = x`` and ``v_previous = 0`` (no previous
    sample), which gives ``v_0 = 0``.
    """
    return low_pass(v_previous, (x - x_previous) / period_s, alpha)


@jitable
def delay_push(ring, head, value):
    """Push ``value`` into the delay ring ``ring[0:d]`` at ``head``; ``(the value pushed d
    calls ago, the next head)``. An empty ring (``d = 0``) returns ``value`` itself."""
    n = ring.shape[0]
    if n == 0:
        return value, head
    out = ring[head]
    ring[head] = value
    return out, (head + 1) % n


@jitable
def saturate(u, lower, upper):
    """The command clipped to the motor limits, ``min(max(u, lower), upper)`` (elementwise).

    Examples
    --------
    >>> saturate(np.array([-3.0, 0.5, 7.0]), -1.0, 2.0).tolist()
    [-1.0, 0.5, 2.0]
    """
    return np.minimum(np.maximum(u, lower), upper)
