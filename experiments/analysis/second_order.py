"""Two continuous poles and a gain read as a mechanical impedance (the seed's Fig 1 readings).

The seed ("Results and Analysis") reads the continuous poles of its ARX fits
(:mod:`experiments.analysis.arx`) with two models: a mass-spring-damper, and, when one pole
sits near the origin, its equation (1)

.. math::

    \\frac{\\theta}{T}(s) = \\frac{K}{s (s \\tau + 1)} .

The two continuous poles define ``G(s) = c / ((s - s1)(s - s2))``, ``c = G0 s1 s2`` for the DC
gain ``G0`` (a zero-order hold preserves it, so the discrete ``G0 = B(1) / A(1)`` is also the
continuous ``G(0)``). As a mass-spring-damper ``J th'' + B th' + k th = T``: ``J = 1 / c``,
``B = -(s1 + s2) / c``, ``k = s1 s2 / c = 1 / G0``, natural frequency ``sqrt(s1 s2)`` and
damping ratio ``-(s1 + s2) / (2 sqrt(s1 s2))``. With ``s1`` near the origin, equation (1)
holds with ``tau = -1 / s2`` and ``K = c tau = -G0 s1`` (``s G(s)`` at low frequency).
Near an integrator ``G0`` is huge and ``A(1) = 1 + a1 + a2`` a difference of nearly equal
numbers, so :func:`experiments.analysis.identification.identify` computes ``c`` in the
well-conditioned form ``c = B(1) prod_i ln(z_i) / (z_i - 1) / T^2`` (each factor tends to 1
as ``z_i -> 1``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from experiments.analysis.arx import REAL_TOLERANCE
from experiments.framework.checks import is_real
from experiments.framework.jsonvalues import complex_pairs, finite_or_none

__all__ = ["MODELS", "SecondOrderParameters", "second_order_parameters"]

MODELS = ("mass_spring_damper", "integrator_lag", "unphysical")
"""The readings :attr:`SecondOrderParameters.model` takes."""


@dataclass(frozen=True, eq=False)
class SecondOrderParameters:
    """A pair of continuous poles and a DC gain read as a mechanical impedance.

    Units are those of the data: for torque (N m) and angle (rad), inertia in kg m^2, damping in
    N m s/rad, stiffness in N m/rad, ``integrator_gain`` in rad/(N m s); for force and position,
    kg, N s/m, N/m and m/(N s).

    Parameters
    ----------
    model : {"mass_spring_damper", "integrator_lag", "unphysical"}
        The reading that applies: ``"integrator_lag"`` (the seed's equation (1)) when both poles
        are real and the smaller is within ``origin_ratio`` of the larger in magnitude,
        ``"unphysical"`` when the poles are neither real nor a conjugate pair (a negative real
        discrete pole, see :func:`experiments.analysis.arx.continuous_poles`), else
        ``"mass_spring_damper"``.
    poles : tuple of complex
        The two continuous poles (rad/s), the one nearer the origin first.
    natural_frequency_rad_s, damping_ratio : float
        ``sqrt(s1 s2)`` and ``-(s1 + s2) / (2 sqrt(s1 s2))``; nan unless ``s1 s2 > 0``.
    inertia, damping, stiffness : float
        ``J = 1 / c``, ``B = -(s1 + s2) / c``, ``k = s1 s2 / c`` of
        ``J th'' + B th' + k th = T``, ``c = G0 s1 s2`` being the high-frequency gain.
        Given whenever defined, also for ``"integrator_lag"`` (where the stiffness is nearly 0
        and may be negative).
    integrator_gain, time_constant_s : float
        ``K = -G0 s1`` and ``tau = -1 / s2`` of ``K / (s (s tau + 1))``. Given whenever both
        poles are real, so that a sweep can follow the second pole across trials (the seed's
        Fig 1); nan for a complex pair.
    """

    model: str
    poles: tuple[complex, complex]
    natural_frequency_rad_s: float
    damping_ratio: float
    inertia: float
    damping: float
    stiffness: float
    integrator_gain: float
    time_constant_s: float

    def __post_init__(self):
        if self.model not in MODELS:
            raise ValueError(f"model must be one of {MODELS}, got {self.model!r}")

    def as_dict(self) -> dict:
        """The parameters as a JSON-friendly dict; poles as ``{"real", "imag"}`` pairs.

        Examples
        --------
        >>> p = second_order_parameters([-2.0, -10.0], 1.0)
        >>> d = p.as_dict()
        >>> d["model"], d["poles"][0], d["stiffness"]
        ('mass_spring_damper', {'real': -2.0, 'imag': 0.0}, 1.0)
        """
        out = {"model": self.model, "poles": complex_pairs(self.poles)}
        for key in ("natural_frequency_rad_s", "damping_ratio", "inertia", "damping",
                    "stiffness", "integrator_gain", "time_constant_s"):
            out[key] = finite_or_none(getattr(self, key))
        return out



def second_order_parameters(poles, dc_gain=None, *, high_frequency_gain=None,
                            origin_ratio=0.1) -> SecondOrderParameters:
    """Read two continuous poles and a gain as a mass-spring-damper or as ``K/(s (s tau + 1))``.

    The model is ``G(s) = c / ((s - s1)(s - s2))`` (no finite zeros), ``c`` being its
    high-frequency gain ``lim s^2 G(s)`` (``1 / J``), given directly or as ``c = G0 s1 s2``
    from the DC gain ``G0``. Then ``J = 1 / c``, ``B = -(s1 + s2) / c``, ``k = s1 s2 / c``
    (``= 1 / G0``) of ``J th'' + B th' + k th = T``, and for equation (1) ``tau = -1 / s2``
    and ``K = -c / s2`` (``= -G0 s1``).

    Parameters
    ----------
    poles : array_like of complex, shape (2,)
        The continuous poles (rad/s), in any order.
    dc_gain : float, optional
        ``G0 = G(0)``. Near an integrator ``G0`` is huge and ill-determined (``sum(a)`` of the
        ARX model is a difference of nearly equal numbers), and with a pole exactly at 0 it is
        infinite and gives nothing but ``tau``: pass ``high_frequency_gain`` instead, as
        :func:`experiments.analysis.identification.identify` does.
    high_frequency_gain : float, optional
        ``c``; exactly one of ``dc_gain`` and ``high_frequency_gain`` must be given.
    origin_ratio : float, optional
        A real pole whose magnitude is at most this fraction of the other's counts as "near
        the origin", making ``model == "integrator_lag"``. Default 0.1: the integrator then
        differs from the true pole only more than a decade below the lag's corner.

    Returns
    -------
    SecondOrderParameters

    Raises
    ------
    ValueError
        If ``poles`` does not hold two finite numbers, not exactly one of ``dc_gain`` and
        ``high_frequency_gain`` is a number (``dc_gain`` may be infinite,
        ``high_frequency_gain`` must be finite), or ``origin_ratio`` is not in ``[0, 1)``.

    Examples
    --------
    A mass-spring-damper ``J = 3e-3``, ``B = 0.05``, ``K = 1``:

    >>> J, B, K = 3e-3, 0.05, 1.0
    >>> p = second_order_parameters(np.roots([J, B, K]), 1.0 / K)
    >>> p.model, round(p.inertia, 9), round(p.damping, 9), round(p.stiffness, 9)
    ('mass_spring_damper', 0.003, 0.05, 1.0)

    The seed's equation (1), ``K = 20``, ``tau = 0.05`` s, i.e. ``c = K / tau = 400``, with its
    integrator exactly at 0:

    >>> q = second_order_parameters([0.0, -20.0], high_frequency_gain=400.0)
    >>> q.model, round(q.integrator_gain, 9), round(q.time_constant_s, 9), q.stiffness
    ('integrator_lag', 20.0, 0.05, 0.0)
    """
    p = np.asarray(poles, dtype=complex).ravel()
    if p.size != 2 or not np.all(np.isfinite(p)):
        raise ValueError(f"poles must hold two finite numbers, got {poles!r}")
    if (dc_gain is None) == (high_frequency_gain is None):
        raise ValueError(f"give exactly one of dc_gain and high_frequency_gain, got "
                         f"dc_gain={dc_gain!r} and high_frequency_gain={high_frequency_gain!r}")
    if dc_gain is not None and not is_real(dc_gain):
        raise ValueError(f"dc_gain must be a number (inf allowed), got {dc_gain!r}")
    if high_frequency_gain is not None and not (is_real(high_frequency_gain)
                                                and math.isfinite(high_frequency_gain)):
        raise ValueError(f"high_frequency_gain must be a finite number, got "
                         f"{high_frequency_gain!r}")
    if not (is_real(origin_ratio) and 0.0 <= origin_ratio < 1.0):
        raise ValueError(f"origin_ratio must be a number in [0, 1), got {origin_ratio!r}")
    p = p[np.argsort(np.abs(p), kind="stable")]
    near, far = complex(p[0]), complex(p[1])
    product, total = near * far, near + far
    nan = math.nan
    scale = max(abs(far), 1e-300)
    if abs(product.imag) > REAL_TOLERANCE * scale**2 or abs(total.imag) > REAL_TOLERANCE * scale:
        return SecondOrderParameters("unphysical", (near, far), nan, nan, nan, nan, nan, nan,
                                     nan)
    P, S = product.real + 0.0, total.real + 0.0         # no -0.0 stiffness
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if high_frequency_gain is not None:
            c = np.float64(high_frequency_gain)
        else:
            c = np.float64(dc_gain) * np.float64(P) if P != 0.0 else np.float64(nan)
        wn = np.sqrt(np.float64(P)) if P > 0.0 else np.float64(nan)
        zeta = -S / (2.0 * wn)
        inertia, damping, stiffness = 1.0 / c, -S / c, P / c
        both_real = (abs(near.imag) <= REAL_TOLERANCE * scale
                     and abs(far.imag) <= REAL_TOLERANCE * scale)
        if both_real and far.real != 0.0:
            tau = -1.0 / far.real
            gain = -c / far.real
            near_origin = abs(near.real) <= origin_ratio * abs(far.real)
        else:
            tau = gain = nan
            near_origin = False
    model = "integrator_lag" if near_origin else "mass_spring_damper"
    return SecondOrderParameters(model, (near, far), float(wn), float(zeta), float(inertia),
                                 float(damping), float(stiffness), float(gain), float(tau))
