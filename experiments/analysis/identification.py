"""ARX identification of a joint's impedance from a record of torque and angle (the seed's Fig 1).

:func:`identify` runs the chain on a record ``(t, torque, angle)`` over a time window, e.g. the
seed's 0.1 s and 1 s windows from the first torque step (:func:`first_step_time`): it fits the
ARX model (:func:`experiments.analysis.arx.fit_model`, by the chosen estimator), maps its
poles to continuous time (:func:`experiments.analysis.arx.continuous_poles`) and, for a
second-order model, reads them as a mass-spring-damper or as the seed's equation (1)
(:func:`experiments.analysis.second_order.second_order_parameters`), the high-frequency gain
computed without the cancellation of ``A(1)`` near an integrator
(:mod:`experiments.analysis.second_order`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from experiments.analysis.arx import REAL_TOLERANCE, ArxFit, arx_orders, fit_model
from experiments.analysis.catalog import ESTIMATORS
from experiments.analysis.estimators import regressor_lag
from experiments.analysis.second_order import SecondOrderParameters, second_order_parameters
from experiments.framework.checks import finite_vector, is_real, positive, uniform_step
from experiments.framework.jsonvalues import complex_pairs, finite_or_none

__all__ = ["ArxIdentification", "first_step_time", "identify"]

_SAMPLING_JITTER = 1e-6        # largest accepted |dt - median dt| / median dt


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
        The mechanical reading of the poles
        (:func:`experiments.analysis.second_order.second_order_parameters` given the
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
                "discrete_poles": complex_pairs(self.discrete_poles),
                "continuous_poles": complex_pairs(self.continuous_poles),
                "dc_gain": finite_or_none(self.dc_gain),
                "second_order": None if self.second_order is None
                else self.second_order.as_dict()}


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
             origin_ratio=0.1, estimator="ls", anti_alias=False) -> ArxIdentification:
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
        ARX orders (see :func:`experiments.analysis.arx.fit_arx`). Default 2, 2, 1.
    sample_time_s : float, optional
        Sample period of the model: an integer multiple ``m`` of the record's, the record
        being decimated by keeping every ``m``-th sample from the window's start. A torque
        held over whole model periods is sampled exactly by the zero-order hold; one that
        changes within a model period is refused (decimating it would alias the input)
        unless ``anti_alias``. Default: the record's period. A slower rate spreads the poles
        away from ``z = 1`` and lowers the sensitivity to measurement noise.
    origin_ratio : float, optional
        Passed to :func:`experiments.analysis.second_order.second_order_parameters`.
    estimator : {"ls", "iv", "oe"}, optional
        How the model is fitted (:mod:`experiments.analysis.estimators`): equation-error
        least squares (:func:`experiments.analysis.arx.fit_arx`, default), instrumental
        variables, or output error.
        Noise on the angle biases least squares; the other two are consistent.
    anti_alias : bool, optional
        With ``sample_time_s`` longer than the record's period, take the torque's mean over
        each model period (a boxcar filter matched to the period, the same values for a
        held torque) instead of refusing a torque that is not held: for a signal that is not
        an input held by the servo, such as an estimate of friction sampled every tick. The
        zero-order-hold model is then an approximation whose error acts on least squares as
        coloured equation noise (biased); instrumental variables and output error are far
        less affected (``tests/experiments/analysis/test_estimators.py``). Default False.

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
        ``sample_time_s`` is not a positive integer multiple of the record's period or the
        torque is not held over each of its periods, the window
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
    t = finite_vector("t", t)
    torque = finite_vector("torque", torque)
    angle = finite_vector("angle", angle)
    if not t.size == torque.size == angle.size:
        raise ValueError(f"t, torque and angle must have one length, got {t.size}, "
                         f"{torque.size} and {angle.size}")
    if t.size < 3:
        raise ValueError(f"the record has {t.size} samples; at least 3 are needed")
    uniform_step(t, _SAMPLING_JITTER)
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
    na, nb, nk = arx_orders(na, nb, nk)
    lag = regressor_lag(na, nb, nk)
    first, last = int(inside[0]), int(inside[-1])
    history = min(lag, first // m)                   # lags available before the window
    index = np.arange(first - history * m, last + 1, m)
    if not np.any(torque[index]):
        raise ValueError(f"torque is 0 throughout window_s ({start:.9g}, {stop:.9g}) s: "
                         f"there is no input to identify a model from")
    u = torque[index]
    if m > 1 and anti_alias:
        u = _period_means(torque, index, m)
    elif m > 1:
        _check_held(t, torque, index, m, T)
    fit = fit_model(estimator, u, angle[index], na=na, nb=nb, nk=nk)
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


def _period_means(torque: np.ndarray, index: np.ndarray, m: int) -> np.ndarray:
    """The torque's mean over ``[index[k], index[k] + m)`` (the record's end cuts the last)."""
    c = np.concatenate([[0.0], np.cumsum(torque)])
    stop = np.minimum(index + m, torque.size)
    return (c[stop] - c[index]) / (stop - index)


def _check_held(t: np.ndarray, torque: np.ndarray, index: np.ndarray, m: int, T: float):
    """Refuse a decimation whose input is not held over each model period: the ARX model at
    ``T`` is the zero-order-hold sampling of the plant only when the torque is constant over
    ``[t[index[k]], t[index[k]] + T)``; otherwise keeping every ``m``-th sample aliases the
    input's content above the model's Nyquist frequency into the fit."""
    blocks = index[:, None] + np.arange(m)[None, :]
    blocks = blocks[blocks[:, -1] < torque.size]
    moved = np.flatnonzero(np.any(torque[blocks] != torque[blocks[:, :1]], axis=1))
    if moved.size:
        k = int(blocks[moved[0], 0])
        raise ValueError(
            f"sample_time_s={T:.9g} is {m} record periods, but the torque is not held over "
            f"each model period (it changes within the one starting at t = {t[k]:.9g} s, "
            f"{moved.size} of {blocks.shape[0]} periods): decimating it would alias the input; "
            "hold the input over whole model periods aligned with the window's start, fit at "
            "the record's period, or pass anti_alias=True")


def _high_frequency_gain(b: np.ndarray, z: np.ndarray, T: float) -> float:
    """``c = G0 prod(-s_i) = B(1) prod(ln(z_i) / (z_i - 1)) / T^n`` without cancellation."""
    w = z - 1.0
    small = np.abs(w) < 1e-8
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(small, 1.0 - w / 2.0 + w * w / 3.0, np.log(z) / np.where(small, 1.0, w))
    c = complex(np.sum(b) * np.prod(ratio)) / T**z.size
    return c.real if abs(c.imag) <= REAL_TOLERANCE * max(abs(c), 1e-300) else math.nan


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
