"""ARX identification of a joint's impedance from torque and angle, and its continuous poles.

The seed ("Results and Analysis") fits "a second order discrete time ARMA model" (with an
exogenous input, i.e. an ARX model) relating the estimated torque input to the measured
angle, converts it to continuous time, plots the poles (Fig 1) and reads them with two models:
a mass-spring-damper, and, when one pole sits near the origin, its equation (1)

.. math::

    \\frac{\\theta}{T}(s) = \\frac{K}{s (s \\tau + 1)} .

This module does each step as a small pure function.

1. :func:`fit_arx`: equation-error least squares of the ARX model

   .. math::

       y_k + a_1 y_{k-1} + \\dots + a_{n_a} y_{k-n_a}
       = b_1 u_{k-n_k} + \\dots + b_{n_b} u_{k-n_k-n_b+1} + e_k ,

   i.e. ``A(q) y = B(q) u + e`` with ``A = 1 + a1 q^-1 + ...`` and
   ``B = q^-nk (b1 + b2 q^-1 + ...)``. The default ``na = nb = 2, nk = 1`` is exactly the
   structure of a second-order continuous system with no finite zeros sampled with a
   zero-order hold: ``(b1 z + b2) / (z^2 + a1 z + a2)``, ``b2 / b1`` being the sampling zero.
2. :func:`discrete_poles`: the roots ``z_i`` of ``z^na + a1 z^(na-1) + ... + a_na``.
3. :func:`continuous_poles`: ``s_i = ln(z_i) / T``, the exact inverse of the zero-order-hold
   pole map ``z = exp(s T)`` (python-control has no ``d2c``). The principal branch of the
   complex logarithm is used, so ``|Im s| <= pi / T``: a pole pair above the Nyquist frequency
   cannot be told from its alias. A negative real ``z`` has no real logarithm: it maps to
   ``ln|z| / T + i pi / T``, an oscillation at exactly the Nyquist frequency whose conjugate is
   not among the poles. No zero-order-hold-sampled continuous system has such a pole, so in a
   fit it is a sign of noise being fitted, or of a model order or sample rate that does not
   suit the data. ``z = 0`` maps to ``-inf``.
4. :func:`second_order_parameters`: the two continuous poles define
   ``G(s) = c / ((s - s1)(s - s2))``, ``c = G0 s1 s2`` for the DC gain ``G0`` (a zero-order
   hold preserves it, so the discrete ``G0 = B(1) / A(1)`` is also the continuous ``G(0)``).
   As a mass-spring-damper ``J th'' + B th' + k th = T``: ``J = 1 / c``,
   ``B = -(s1 + s2) / c``, ``k = s1 s2 / c = 1 / G0``, natural frequency ``sqrt(s1 s2)`` and
   damping ratio ``-(s1 + s2) / (2 sqrt(s1 s2))``. With ``s1`` near the origin, equation (1)
   holds with ``tau = -1 / s2`` and ``K = c tau = -G0 s1`` (``s G(s)`` at low frequency).
   Near an integrator ``G0`` is huge and ``A(1) = 1 + a1 + a2`` a difference of nearly equal
   numbers, so :func:`identify` computes ``c`` in the well-conditioned form
   ``c = B(1) prod_i ln(z_i) / (z_i - 1) / T^2`` (each factor tends to 1 as ``z_i -> 1``).
5. :func:`identify`: the chain on a record ``(t, torque, angle)``, over a time window, e.g. the
   seed's 0.1 s and 1 s windows from the first torque step (:func:`first_step_time`).

Equation-error least squares is unbiased only when the equation error is white. Measurement
noise on the angle is not (it enters as ``A(q) v``), and at a high sample rate, where the poles
crowd toward ``z = 1`` and the regressors are nearly collinear (see
:attr:`ArxFit.condition_number`), a little noise or encoder quantisation biases the poles a
lot. Decimating (``identify(..., sample_time_s=...)``) and longer records help; the measured
figures are in ``tests/experiments/analysis/test_arx.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from experiments.analysis.estimators import ESTIMATORS, fit_iv, fit_oe, regressor
from experiments.framework.checks import is_real, positive

__all__ = [
    "MODELS",
    "ArxFit",
    "ArxIdentification",
    "SecondOrderParameters",
    "continuous_poles",
    "discrete_poles",
    "first_step_time",
    "fit_arx",
    "fit_model",
    "identify",
    "second_order_parameters",
]

MODELS = ("mass_spring_damper", "integrator_lag", "unphysical")
"""The readings :attr:`SecondOrderParameters.model` takes."""

_SAMPLING_JITTER = 1e-6        # largest accepted |dt - median dt| / median dt
_ROWS_PER_PARAMETER = 2        # fewest regression rows per estimated coefficient
_REAL_TOL = 1e-9               # relative imaginary part below which a pole product/sum is real


@dataclass(frozen=True, eq=False)
class ArxFit:
    """An ARX model ``A(q) y = B(q) u + e`` fitted by least squares (:func:`fit_arx`).

    Parameters
    ----------
    a : numpy.ndarray, shape (na + 1,)
        Denominator coefficients ``[1, a1, ..., a_na]``.
    b : numpy.ndarray, shape (nb,)
        Numerator coefficients ``[b1, ..., b_nb]`` of ``u[k-nk], ..., u[k-nk-nb+1]``.
    nk : int
        Input delay (samples).
    residual_rms : float
        Root mean square of the equation error ``e`` over the regression rows (units of y).
    condition_number : float
        2-norm condition number of the regressor matrix after each column is scaled to unit
        Euclidean norm, so that it does not depend on the units of ``u`` and ``y``. It measures
        how nearly collinear the lagged signals are: at high sample rates consecutive outputs
        differ by about ``w T`` of their size, and it grows about as ``1 / (w T)`` (measured: 230
        for a 3 Hz joint under the seed's steps at 1 kHz, 22 at 100 Hz); ``inf`` when the columns
        are dependent.
    rank : int
        Numerical rank of the regressor; below ``na + nb`` the coefficients are not all
        determined (e.g. ``b1`` and ``b2`` when the input is constant over the rows) and the
        minimum-norm solution is returned.
    n_rows : int
        Regression rows (equations) used.
    """

    a: np.ndarray
    b: np.ndarray
    nk: int
    residual_rms: float
    condition_number: float
    rank: int
    n_rows: int

    @property
    def na(self) -> int:
        return self.a.size - 1

    @property
    def nb(self) -> int:
        return self.b.size

    @property
    def dc_gain(self) -> float:
        """Static gain ``B(1) / A(1) = sum(b) / sum(a)``; ``+-inf`` for a pole at ``z = 1``.

        Examples
        --------
        >>> ArxFit(np.array([1.0, -0.5]), np.array([1.0]), 1, 0.0, 1.0, 2, 10).dc_gain
        2.0
        """
        den = float(np.sum(self.a))
        num = float(np.sum(self.b))
        if den == 0.0:
            return math.copysign(math.inf, num) if num != 0.0 else math.nan
        return num / den

    def discrete_poles(self) -> np.ndarray:
        """The roots of ``A`` (see :func:`discrete_poles`)."""
        return discrete_poles(self.a)

    def continuous_poles(self, sample_time_s: float) -> np.ndarray:
        """``ln(z) / T`` of the roots of ``A`` (see :func:`continuous_poles`)."""
        return continuous_poles(self.a, sample_time_s)

    def transfer_function(self, sample_time_s: float):
        """The model as a discrete-time ``control.TransferFunction`` in positive powers of z.

        Examples
        --------
        >>> fit = ArxFit(np.array([1.0, -0.5]), np.array([1.0]), 1, 0.0, 1.0, 2, 10)
        >>> g = fit.transfer_function(0.01)
        >>> float(g.dcgain()), g.dt
        (2.0, 0.01)
        """
        import control

        order = max(self.na, self.nk + self.nb - 1)
        num = np.zeros(order + 1)
        num[self.nk:self.nk + self.nb] = self.b
        den = np.zeros(order + 1)
        den[:self.na + 1] = self.a
        return control.tf(num, den, positive("sample_time_s", sample_time_s))

    def as_dict(self) -> dict:
        """The fit as a JSON-friendly dict; non-finite numbers become ``None``.

        Examples
        --------
        >>> d = ArxFit(np.array([1.0, -0.5]), np.array([1.0]), 1, 0.0, math.inf, 1, 10).as_dict()
        >>> d["a"], d["condition_number"], d["dc_gain"]
        ([1.0, -0.5], None, 2.0)
        """
        return {"a": _floats(self.a), "b": _floats(self.b), "nk": self.nk,
                "residual_rms": _finite(self.residual_rms),
                "condition_number": _finite(self.condition_number), "rank": self.rank,
                "n_rows": self.n_rows, "dc_gain": _finite(self.dc_gain)}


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
        discrete pole, see :func:`continuous_poles`), else ``"mass_spring_damper"``.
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
        out = {"model": self.model, "poles": _complex_list(self.poles)}
        for key in ("natural_frequency_rad_s", "damping_ratio", "inertia", "damping",
                    "stiffness", "integrator_gain", "time_constant_s"):
            out[key] = _finite(getattr(self, key))
        return out


@dataclass(frozen=True, eq=False)
class ArxIdentification:
    """What :func:`identify` found in one trial.

    Parameters
    ----------
    fit : ArxFit
        The fitted discrete-time model.
    sample_time_s : float
        Sample period of the model (s), after any decimation.
    window_s : (float, float)
        Times of the first and last equations (samples of ``y[k]``) used (s).
    discrete_poles : numpy.ndarray of complex
        Roots of ``A``, largest modulus first.
    continuous_poles : numpy.ndarray of complex
        ``ln(z) / T`` of each, in the same order (rad/s).
    dc_gain : float
        ``B(1) / A(1)`` of the discrete model (units of y per unit of u).
    second_order : SecondOrderParameters or None
        The mechanical reading of the poles (:func:`second_order_parameters` given the
        high-frequency gain ``c``); None unless ``na == 2`` and the poles and ``c`` are
        finite.
    """

    fit: ArxFit
    sample_time_s: float
    window_s: tuple[float, float]
    discrete_poles: np.ndarray
    continuous_poles: np.ndarray
    dc_gain: float
    second_order: SecondOrderParameters | None

    def as_dict(self) -> dict:
        """The trial as a JSON-friendly dict: every pole, the fit, and the mechanical reading.

        Examples
        --------
        >>> t = np.arange(0.0, 1.0, 1e-3)
        >>> u = np.where(t >= 0.1, 1.0, 0.0)
        >>> y = np.zeros_like(t)
        >>> for k in range(1, t.size):
        ...     y[k] = 0.99 * y[k - 1] + 0.01 * u[k - 1]
        >>> d = identify(t, u, y, na=1, nb=1).as_dict()
        >>> d["continuous_poles"][0]["real"] < 0, d["second_order"]
        (True, None)
        """
        return {"sample_time_s": self.sample_time_s, "window_s": list(self.window_s),
                "fit": self.fit.as_dict(),
                "discrete_poles": _complex_list(self.discrete_poles),
                "continuous_poles": _complex_list(self.continuous_poles),
                "dc_gain": _finite(self.dc_gain),
                "second_order": None if self.second_order is None
                else self.second_order.as_dict()}


def fit_arx(u, y, *, na=2, nb=2, nk=1) -> ArxFit:
    """Least-squares ARX fit ``y[k] + a1 y[k-1] + ... = b1 u[k-nk] + ... + e[k]``.

    One equation per ``k`` from ``max(na, nk + nb - 1)`` to the end; the earlier samples serve
    only as lags. Solved with ``numpy.linalg.lstsq`` on the regressor with unit-norm columns.

    Parameters
    ----------
    u, y : array_like, shape (n,)
        Input (e.g. torque) and output (e.g. angle), uniformly sampled, finite.
    na : int, optional
        Denominator order, ``>= 0``. Default 2.
    nb : int, optional
        Number of numerator coefficients, ``>= 1``. Default 2.
    nk : int, optional
        Input delay in samples, ``>= 0``. Default 1 (a zero-order-hold input reaches the
        output one sample later).

    Returns
    -------
    ArxFit
        Coefficients, residual RMS, regressor condition number and rank.

    Raises
    ------
    ValueError
        If ``u`` and ``y`` are not finite 1-D arrays of one length, an order is not an integer
        in range, there are fewer than ``2 (na + nb)`` equations, or ``u`` is identically 0.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(200)
    >>> y = np.zeros(200)
    >>> for k in range(2, 200):
    ...     y[k] = 1.5 * y[k - 1] - 0.7 * y[k - 2] + 0.5 * u[k - 1] + 0.25 * u[k - 2]
    >>> fit = fit_arx(u, y)
    >>> np.round(fit.a, 12).tolist(), np.round(fit.b, 12).tolist()
    ([1.0, -1.5, 0.7], [0.5, 0.25])
    >>> fit.residual_rms < 1e-12
    True
    """
    u = _signal("u", u)
    y = _signal("y", y)
    if u.size != y.size:
        raise ValueError(f"u and y must have one length, got len(u)={u.size} and "
                         f"len(y)={y.size}")
    na = _order("na", na, 0)
    nb = _order("nb", nb, 1)
    nk = _order("nk", nk, 0)
    lag = max(na, nk + nb - 1)
    rows = y.size - lag
    n_par = na + nb
    if rows < _ROWS_PER_PARAMETER * n_par:
        raise ValueError(f"{y.size} samples give {max(rows, 0)} equations for {n_par} "
                         f"coefficients (na={na}, nb={nb}, nk={nk}); at least "
                         f"{_ROWS_PER_PARAMETER * n_par} are needed")
    if not np.any(u):
        raise ValueError("u is identically 0: there is no input to identify a model from")
    phi = regressor(u, y, na, nb, nk)
    target = y[lag:]
    norms = np.linalg.norm(phi, axis=0)
    scale = np.where(norms > 0.0, norms, 1.0)
    theta, _, rank, sv = np.linalg.lstsq(phi / scale, target, rcond=None)
    theta = theta / scale
    condition = float(sv[0] / sv[-1]) if sv[-1] > 0.0 and rank == n_par else math.inf
    residual = target - phi @ theta
    return ArxFit(a=np.concatenate([[1.0], theta[:na]]), b=theta[na:].copy(), nk=nk,
                  residual_rms=float(np.sqrt(np.mean(residual**2))),
                  condition_number=condition, rank=int(rank), n_rows=int(rows))


def fit_model(estimator: str, u, y, *, na=2, nb=2, nk=1) -> ArxFit:
    """Fit ``A(q) y = B(q) u`` with ``estimator`` (``"ls"``, ``"iv"`` or ``"oe"``).

    Parameters
    ----------
    estimator : {"ls", "iv", "oe"}
        Least squares (:func:`fit_arx`), instrumental variables
        (:func:`experiments.analysis.estimators.fit_iv`) or output error
        (:func:`experiments.analysis.estimators.fit_oe`), the last two started from the
        least-squares fit.
    u, y, na, nb, nk
        As :func:`fit_arx`.

    Returns
    -------
    ArxFit

    Raises
    ------
    ValueError
        If ``estimator`` is not one of :data:`experiments.analysis.estimators.ESTIMATORS`, or
        as :func:`fit_arx`.
    """
    if estimator not in ESTIMATORS:
        raise ValueError(f"estimator must be one of {', '.join(ESTIMATORS)}, got {estimator!r}")
    start = fit_arx(u, y, na=na, nb=nb, nk=nk)
    if estimator == "ls":
        return start
    return (fit_iv if estimator == "iv" else fit_oe)(u, y, start)


def discrete_poles(a) -> np.ndarray:
    """Roots of the ARX denominator ``z^na + a1 z^(na-1) + ... + a_na``.

    Parameters
    ----------
    a : array_like, shape (na + 1,)
        Denominator coefficients ``[1, a1, ..., a_na]`` (any non-zero leading coefficient).

    Returns
    -------
    numpy.ndarray of complex, shape (na,)
        The poles, largest modulus first (the slowest first for stable poles), and within a
        conjugate pair the one with positive imaginary part first. Real poles have imaginary
        part ``+0.0``.

    Raises
    ------
    ValueError
        If ``a`` is not a finite 1-D array with a non-zero first element.

    Examples
    --------
    >>> discrete_poles([1.0, -1.5, 0.56])
    array([0.8+0.j, 0.7+0.j])
    """
    a = np.asarray(a, dtype=float)
    if a.ndim != 1 or a.size < 1 or not np.all(np.isfinite(a)):
        raise ValueError(f"a must be a finite 1-D array of denominator coefficients, got {a!r}")
    if a[0] == 0.0:
        raise ValueError(f"a[0] must be non-zero (the coefficient of y[k]), got {a!r}")
    z = np.roots(a).astype(complex)
    if z.size == 0:
        return z
    real = np.abs(z.imag) <= _REAL_TOL * np.maximum(np.abs(z), 1.0)
    z = np.where(real, z.real + 0.0j, z)
    order = np.lexsort((-z.imag, -np.abs(z)))
    return z[order]


def continuous_poles(a, sample_time_s) -> np.ndarray:
    """Continuous-time poles ``s = ln(z) / T`` of an ARX denominator (the inverse of ``exp(sT)``).

    The principal branch of the logarithm is used: ``-pi / T < Im s <= pi / T``. A negative
    real ``z`` gives ``ln|z| / T + i pi / T`` (an oscillation at the Nyquist frequency, with no
    conjugate among the poles); ``z = 0`` gives ``-inf``.

    Parameters
    ----------
    a : array_like, shape (na + 1,)
        Denominator coefficients ``[1, a1, ..., a_na]``.
    sample_time_s : float
        Sample period ``T`` (s).

    Returns
    -------
    numpy.ndarray of complex, shape (na,)
        Poles (rad/s), in the order of :func:`discrete_poles`.

    Raises
    ------
    ValueError
        If ``a`` is invalid (see :func:`discrete_poles`) or ``sample_time_s`` is not a positive
        finite number.

    Examples
    --------
    >>> T = 1e-3
    >>> s = np.array([-8.0 + 15.0j, -8.0 - 15.0j])
    >>> a = np.poly(np.exp(s * T)).real
    >>> np.round(continuous_poles(a, T), 9)
    array([-8.+15.j, -8.-15.j])
    >>> continuous_poles([1.0, 0.5], 0.01)
    array([-69.31471806+314.15926536j])
    """
    T = positive("sample_time_s", sample_time_s)
    z = discrete_poles(a)
    with np.errstate(divide="ignore"):
        return np.log(z) / T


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
        :func:`identify` does.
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
    if abs(product.imag) > _REAL_TOL * scale**2 or abs(total.imag) > _REAL_TOL * scale:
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
        both_real = abs(near.imag) <= _REAL_TOL * scale and abs(far.imag) <= _REAL_TOL * scale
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


def first_step_time(t, torque) -> float:
    """Time of the first torque step: the first sample differing from the one before.

    The torque before the record is taken as 0, so a record that starts with a non-zero torque
    has its first step at ``t[0]``.

    Parameters
    ----------
    t, torque : array_like, shape (n,)
        Sample times (s) and torque.

    Returns
    -------
    float
        The time (s).

    Raises
    ------
    ValueError
        If the arrays differ in length or the torque never changes from 0.

    Examples
    --------
    >>> first_step_time([0.0, 0.1, 0.2, 0.3], [0.0, 0.0, 0.4, -0.1])
    0.2
    """
    t = np.asarray(t, dtype=float)
    torque = np.asarray(torque, dtype=float)
    if t.shape != torque.shape or t.ndim != 1:
        raise ValueError(f"t and torque must be 1-D arrays of one length, got shapes "
                         f"{t.shape} and {torque.shape}")
    changes = np.flatnonzero(np.diff(torque, prepend=0.0) != 0.0)
    if changes.size == 0:
        raise ValueError("torque is 0 throughout the record: there is no step")
    return float(t[changes[0]])


def identify(t, torque, angle, *, window_s=None, na=2, nb=2, nk=1, sample_time_s=None,
             origin_ratio=0.1, estimator="ls") -> ArxIdentification:
    """Fit an ARX model of angle against torque over a window and read its poles.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times (s): finite, strictly increasing and uniform to 1e-6 relative (ARX assumes
        a fixed sample period; resample a variable-step record onto a uniform grid first).
    torque, angle : array_like, shape (n,)
        Input (N m) and output (rad), finite.
    window_s : (float, float), optional
        ``(start, stop)`` (s): equations whose output sample ``y[k]`` lies in
        ``start <= t <= stop`` are used; lagged samples before ``start`` serve as their
        history when the record has them. The seed uses 0.1 s and 1 s windows from the first
        torque step, e.g. ``(t1, t1 + 1.0)`` with ``t1 = first_step_time(t, torque)``.
        Default: the whole record.
    na, nb, nk : int, optional
        ARX orders (see :func:`fit_arx`). Default 2, 2, 1.
    sample_time_s : float, optional
        Sample period of the model: an integer multiple ``m`` of the record's, the record
        being decimated by keeping every ``m``-th sample from the window's start (no
        anti-alias filter: a zero-order-hold torque held over whole model periods is
        sampled exactly, and a filter would change the model's structure). Default: the
        record's period. A slower rate spreads the poles away from ``z = 1`` and lowers the
        sensitivity to measurement noise.
    origin_ratio : float, optional
        Passed to :func:`second_order_parameters`.
    estimator : {"ls", "iv", "oe"}, optional
        How the model is fitted (:mod:`experiments.analysis.estimators`): equation-error
        least squares (:func:`fit_arx`, default), instrumental variables, or output error.
        Noise on the angle biases least squares; the other two are consistent.

    Returns
    -------
    ArxIdentification
        The fit, discrete and continuous poles, DC gain and (for ``na == 2``) the second-order
        parameters.

    Raises
    ------
    ValueError
        If the arrays are not finite 1-D arrays of one length, ``t`` is not strictly
        increasing and uniform, ``window_s`` is not an ordered pair overlapping the record,
        ``sample_time_s`` is not a positive integer multiple of the record's period, the window
        holds too few samples, the torque is 0 throughout it, or an order is out of range.

    Examples
    --------
    A mass-spring-damper sampled with a zero-order hold, driven by the seed's perturbation:

    >>> import control
    >>> from experiments.analysis.perturbation import random_torque_steps
    >>> J, B, K, T = 3e-3, 0.05, 1.0, 1e-3
    >>> plant = control.sample_system(control.tf([1.0], [J, B, K]), T, method="zoh")
    >>> steps = random_torque_steps(2.0, std=0.1, seed=7, dt=T)
    >>> angle = control.forced_response(plant, steps.sample_times_s, steps.samples).outputs
    >>> result = identify(steps.sample_times_s, steps.samples, angle)
    >>> np.round(result.continuous_poles, 6)
    array([-8.333333+16.244657j, -8.333333-16.244657j])
    >>> so = result.second_order
    >>> round(so.inertia, 9), round(so.damping, 9), round(so.stiffness, 9)
    (0.003, 0.05, 1.0)
    """
    if not (is_real(origin_ratio) and 0.0 <= origin_ratio < 1.0):
        raise ValueError(f"origin_ratio must be a number in [0, 1), got {origin_ratio!r}")
    if estimator not in ESTIMATORS:
        raise ValueError(f"estimator must be one of {', '.join(ESTIMATORS)}, got {estimator!r}")
    t = _signal("t", t)
    torque = _signal("torque", torque)
    angle = _signal("angle", angle)
    if not t.size == torque.size == angle.size:
        raise ValueError(f"t, torque and angle must have one length, got {t.size}, "
                         f"{torque.size} and {angle.size}")
    if t.size < 3:
        raise ValueError(f"the record has {t.size} samples; at least 3 are needed")
    dt = np.diff(t)
    if np.any(dt <= 0.0):
        i = int(np.flatnonzero(dt <= 0.0)[0])
        raise ValueError(f"t must be strictly increasing, got t[{i}]={t[i]} and "
                         f"t[{i + 1}]={t[i + 1]}")
    step = float(np.median(dt))
    jitter = np.abs(dt - step) / step
    if np.max(jitter) > _SAMPLING_JITTER:
        i = int(np.argmax(jitter))
        raise ValueError(f"t must be uniformly sampled (to {_SAMPLING_JITTER:g} relative): "
                         f"t[{i + 1}]-t[{i}]={dt[i]:.9g} s against the median {step:.9g} s; "
                         f"resample onto a uniform grid first")
    record_dt = float((t[-1] - t[0]) / (t.size - 1))
    if sample_time_s is None:
        m = 1
    else:
        T = positive("sample_time_s", sample_time_s)
        m = round(T / record_dt)
        if m < 1 or abs(m * record_dt - T) > 1e-6 * T:
            raise ValueError(f"sample_time_s must be a positive integer multiple of the "
                             f"record's sample period {record_dt:.9g} s, got "
                             f"{sample_time_s!r}")
    T = m * record_dt
    start, stop = _window(t, window_s)
    inside = np.flatnonzero((t >= start - 1e-9 * record_dt) & (t <= stop + 1e-9 * record_dt))
    if inside.size == 0:
        raise ValueError(f"window_s {window_s!r} holds no samples of the record "
                         f"[{t[0]:.9g}, {t[-1]:.9g}] s")
    na = _order("na", na, 0)
    nb = _order("nb", nb, 1)
    nk = _order("nk", nk, 0)
    lag = max(na, nk + nb - 1)
    first, last = int(inside[0]), int(inside[-1])
    history = min(lag, first // m)                   # lags available before the window
    index = np.arange(first - history * m, last + 1, m)
    if not np.any(torque[index]):
        raise ValueError(f"torque is 0 throughout window_s ({start:.9g}, {stop:.9g}) s: "
                         f"there is no input to identify a model from")
    fit = fit_model(estimator, torque[index], angle[index], na=na, nb=nb, nk=nk)
    rows = index[lag:]
    zd = fit.discrete_poles()
    with np.errstate(divide="ignore"):
        sc = np.log(zd) / T
    dc = fit.dc_gain
    second = None
    if na == 2 and np.all(np.isfinite(sc)):
        c = _high_frequency_gain(fit.b, zd, T)
        if math.isfinite(c):
            second = second_order_parameters(sc, high_frequency_gain=c,
                                             origin_ratio=origin_ratio)
    return ArxIdentification(fit=fit, sample_time_s=float(T),
                             window_s=(float(t[rows[0]]), float(t[rows[-1]])),
                             discrete_poles=zd, continuous_poles=sc, dc_gain=dc,
                             second_order=second)


def _high_frequency_gain(b: np.ndarray, z: np.ndarray, T: float) -> float:
    """``c = G0 prod(-s_i) = B(1) prod(ln(z_i) / (z_i - 1)) / T^n`` without cancellation."""
    w = z - 1.0
    small = np.abs(w) < 1e-8
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(small, 1.0 - w / 2.0 + w * w / 3.0, np.log(z) / np.where(small, 1.0, w))
    c = complex(np.sum(b) * np.prod(ratio)) / T**z.size
    return c.real if abs(c.imag) <= _REAL_TOL * max(abs(c), 1e-300) else math.nan


def _window(t: np.ndarray, window_s) -> tuple[float, float]:
    if window_s is None:
        return float(t[0]), float(t[-1])
    try:
        start, stop = (float(w) for w in window_s)
    except (TypeError, ValueError):
        raise ValueError(f"window_s must be a pair (start, stop) in seconds, got "
                         f"{window_s!r}") from None
    if not (math.isfinite(start) and math.isfinite(stop) and start < stop):
        raise ValueError(f"window_s must be a finite pair with start < stop, got {window_s!r}")
    if stop < t[0] or start > t[-1]:
        raise ValueError(f"window_s {window_s!r} lies outside the record "
                         f"[{t[0]:.9g}, {t[-1]:.9g}] s")
    return start, stop


def _signal(name: str, x) -> np.ndarray:
    try:
        x = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a 1-D array of numbers, got {x!r}") from None
    if x.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got shape {x.shape}")
    bad = np.flatnonzero(~np.isfinite(x))
    if bad.size:
        raise ValueError(f"{name} must be finite, got {name}[{bad[0]}]={x[bad[0]]}")
    return x


def _order(name: str, value, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)




def _finite(value):
    value = float(value)
    return value if math.isfinite(value) else None


def _floats(values) -> list:
    return [_finite(v) for v in np.asarray(values, dtype=float)]


def _complex_list(values) -> list[dict]:
    return [{"real": _finite(complex(v).real), "imag": _finite(complex(v).imag)}
            for v in values]
