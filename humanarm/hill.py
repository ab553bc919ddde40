"""Hill force-velocity law of the seed's elbow model.

The seed ("Modelling human dynamics in-situ for rehabilitation and therapy robots") scales the
Hill hyperbola by activation. With ``v`` the contraction velocity of the contractile element
(negative when shortening, m/s) the normalised force ``f = F / F_act`` is

* shortening, ``v <= 0``::

      f(v) = 1 + (1 + af) v / (Bh - v),      Bh = |Vmax| af

  which falls to zero at ``v = -Vmax`` and has ``f'(0) = (1 + af) / Bh`` and
  ``f''(0) = 2 (1 + af) / Bh**2``;

* lengthening, ``v > 0``: a cubic ``f(v) = 1 + f'(0) v + f''(0) v**2 / 2 + c3 v**3`` that is
  continuous in value, first and second derivative at zero. The single free coefficient ``c3``
  is set by the shaping parameter ``p`` (the seed uses 0.2) under one of two readings of the
  text "forces an intercept on the positive x axis at |Vmax| p":

  ``"intercept"`` (literal)
      the cubic crosses zero force at ``v = p Vmax``; past its maximum the force falls (negative
      damping at fast lengthening) and is zero beyond the intercept.
  ``"plateau"`` (physiological)
      the cubic has zero slope at ``v = p Vmax`` and the force stays at that eccentric maximum,
      ``1 + 2/3 f'(0) vp + 1/6 f''(0) vp**2`` (1.93 with Table 1's numbers), for faster
      lengthening.

Below ``-Vmax`` the hyperbola would go negative; the muscle cannot push, so
:func:`hill_force_velocity` returns the raw curve and :func:`hill_force_factor` the curve
clipped at zero, which is what the actuators use.
"""

from __future__ import annotations

import math

import numpy as np

from humanarm.catalog import ECCENTRIC_READINGS

__all__ = ["hill_slope_at_zero", "hill_force_velocity", "hill_force_factor", "hill_factor",
           "eccentric_cubic_coefficient", "force_length", "force_length_factor"]



def hill_slope_at_zero(vmax: float, af: float) -> float:
    """``f'(0) = (1 + af) / Bh`` with ``Bh = vmax af`` (s/m)."""
    return (1.0 + af) / (vmax * af)


def eccentric_cubic_coefficient(vmax: float, af: float, p: float, reading: str) -> float:
    """Cubic coefficient ``c3`` (s^3/m^3) of the lengthening branch for a reading of ``p``."""
    if reading not in ECCENTRIC_READINGS:
        raise ValueError(f"eccentric reading {reading!r}: allowed {sorted(ECCENTRIC_READINGS)}")
    bh = vmax * af
    s1 = (1.0 + af) / bh
    half_s2 = (1.0 + af) / bh**2
    vp = p * vmax
    if reading == "intercept":
        return -(1.0 + s1 * vp + half_s2 * vp**2) / vp**3
    return -(s1 + 2.0 * half_s2 * vp) / (3.0 * vp**2)


def hill_factor(v: float, vmax: float, af: float, p: float, reading_code: int) -> float:
    """Scalar core of :func:`hill_force_velocity` in plain arithmetic (numba-compilable).

    ``reading_code`` is ``ECCENTRIC_READINGS[reading]``. The muscle callbacks and the reference
    integrator both evaluate the law through this function. Powers are written as products:
    Python's ``x**3`` calls ``pow`` while compiled code multiplies, and the compiled callbacks
    (:mod:`humanarm.compiled`) must reproduce this function to the bit.
    """
    bh = vmax * af
    if v <= 0.0:
        return 1.0 + (1.0 + af) * v / (bh - v)
    vp = p * vmax
    s1 = (1.0 + af) / bh
    half_s2 = (1.0 + af) / (bh * bh)
    if reading_code == 0:  # intercept: zero force at and beyond vp
        if v >= vp:
            return 0.0
        c3 = -(1.0 + s1 * vp + half_s2 * vp * vp) / (vp * vp * vp)
    else:  # plateau: zero slope at vp, constant beyond
        c3 = -(s1 + 2.0 * half_s2 * vp) / (3.0 * vp * vp)
        v = min(v, vp)
    return 1.0 + s1 * v + half_s2 * v * v + c3 * v * v * v


_hill_factor_array = np.vectorize(hill_factor, otypes=[float])


def hill_force_velocity(v, vmax: float, af: float, p: float, reading: str = "plateau"):
    """Normalised Hill force ``F / F_act`` at contraction velocity ``v`` (m/s), unclipped.

    Parameters
    ----------
    v : float or array_like
        Contraction velocity of the contractile element; negative when shortening.
    vmax : float
        Maximum shortening speed ``|Vmax|`` (m/s); Table 1: ``Bh / af = 0.66 / 0.25 = 2.64``.
    af : float
        Hill constant ``a_fact`` (dimensionless); Table 1: 0.25.
    p : float
        Shaping parameter of the lengthening branch (dimensionless); the seed: 0.2.
    reading : {"plateau", "intercept"}
        How ``p`` shapes the lengthening branch (module docstring).

    Returns
    -------
    numpy.ndarray or float
        ``f(v)``; 1 at ``v = 0``, 0 at ``v = -vmax``.

    Examples
    --------
    >>> round(float(hill_force_velocity(-2.64, 2.64, 0.25, 0.2)), 12)
    0.0
    >>> round(float(hill_force_velocity(0.528, 2.64, 0.25, 0.2, "intercept")), 12)
    0.0
    """
    eccentric_cubic_coefficient(vmax, af, p, reading)  # validates the reading
    out = _hill_factor_array(v, vmax, af, p, ECCENTRIC_READINGS[reading])
    return out if np.ndim(out) else float(out)


def hill_force_factor(v, vmax: float, af: float, p: float, reading: str = "plateau"):
    """:func:`hill_force_velocity` clipped at zero: a muscle pulls, it never pushes."""
    return np.maximum(hill_force_velocity(v, vmax, af, p, reading), 0.0)


def force_length(normalised_length, width):
    """Active force-length relation ``f_L = exp(-(l - 1)**2 / width)`` (dimensionless).

    ``l = L_fibre / L0`` is the fibre length normalised by the optimal fibre length; ``width``
    is the shape factor ``gamma`` of Thelen (2003, J Biomech Eng 125:70, eq. 4: ``gamma = 0.45``),
    a Gaussian fit of the Gordon-Huxley-Julian active curve. ``f_L(1) = 1``; it halves at
    ``l = 1 +- sqrt(gamma ln 2)``. Its slope ``-2 (l - 1) / gamma f_L`` is positive on the
    ascending limb (``l < 1``), where a stretched muscle pulls harder: a static stiffness.
    """
    x = np.asarray(normalised_length, dtype=float) - 1.0
    out = np.exp(-x * x / width)
    return out if np.ndim(out) else float(out)


def force_length_factor(w1: float, width_m2: float, offset_m: float) -> float:
    """Scalar core of :func:`force_length` as the muscle uses it (numba-compilable).

    ``w1`` is the contractile length relative to the reference posture as the seed's velocity
    filter holds it (its first lag, m); ``offset_m = (1 - l_ref) L0`` is how far the fibre sits
    below its optimum at the reference posture and ``width_m2 = gamma L0**2``, so that
    ``l - 1 = (w1 - offset_m) / L0``. ``width_m2 <= 0`` switches the relation off (factor 1),
    which is the seed's configuration.
    """
    if width_m2 <= 0.0:
        return 1.0
    x = w1 - offset_m
    return math.exp(-x * x / width_m2)
