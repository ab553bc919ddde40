"""Estimators of the ARX/OE model ``y = B(q) / A(q) u + v`` that measurement noise does not bias.

:func:`experiments.analysis.arx.fit_arx` solves the equation-error problem
``A(q) y = B(q) u + e`` by least squares (``"ls"``). When the noise is on the measured
output, ``y = x + v`` with ``x`` the noise-free response, the equation error is ``A(q) v``:
coloured and correlated with the lagged outputs in the regressor, so least squares is biased, the
more so the closer the poles crowd to ``z = 1`` (Söderström and Stoica, *System Identification*,
1989, sec. 7.3 and 8.1). Two estimators that remain consistent:

``"iv"``
    Instrumental variables with simulated-output instruments (Söderström and Stoica 1989,
    ch. 8, the "bootstrap" instruments of the IV4 family): the lagged outputs in the regressor
    ``phi_k = [-y_{k-1} .. -y_{k-na}, u_{k-nk} .. u_{k-nk-nb+1}]`` are replaced in the
    instrument vector ``zeta_k`` by those of ``x_hat = B_hat / A_hat u``, the noise-free output
    of the current model, which is correlated with ``phi`` but not with ``v``; then
    ``theta = (sum zeta phi^T)^-1 sum zeta y``. Started from least squares and iterated
    ``_IV_ITERATIONS`` times, each time simulating the last model (its unstable poles reflected
    into the unit circle, ``z -> 1 / conj(z)``, so that the instruments stay bounded).
``"oe"``
    Output error, the prediction-error method for the model ``y = B / A u + e`` (Ljung,
    *System Identification*, 2nd ed., 1999, sec. 4.2 and ch. 7): ``a, b`` minimise
    ``sum (y_k - x_hat_k)^2`` over the window, ``x_hat`` simulated by ``scipy.signal.lfilter``
    from initial conditions set by the window's measured history (``scipy.signal.lfiltic``),
    by ``scipy.optimize.least_squares`` (trust region reflective, finite-difference Jacobian)
    started from whichever of the least-squares and instrumental-variable estimates has the
    smaller output error. With white ``v`` it is the maximum-likelihood estimate.

Each starts from the least-squares fit (an :class:`experiments.analysis.arx.ArxFit`, passed
in, so that this module does not depend on :mod:`experiments.analysis.arx`) and returns a copy
of it with new coefficients, so that :func:`experiments.analysis.identification.identify`
reads its poles in the same way whatever the estimator
(:func:`experiments.analysis.arx.fit_model` chooses);
``residual_rms`` is that estimator's own residual (the equation error for ``"ls"`` and
``"iv"``, the output error for ``"oe"``). :func:`regressor` builds the regressor matrix for
both this module and :func:`experiments.analysis.arx.fit_arx`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import optimize, signal

__all__ = ["fit_iv", "fit_oe", "regressor", "regressor_lag"]


_IV_ITERATIONS = 4             # bootstrap IV refinements after the least-squares start
_OE_MAX_NFEV = 200             # most evaluations of the output-error cost per parameter


def regressor_lag(na: int, nb: int, nk: int) -> int:
    """Index of the first regression row: ``max(na, nk + nb - 1)`` lags precede it.

    Examples
    --------
    >>> regressor_lag(2, 2, 1), regressor_lag(0, 1, 3)
    (2, 3)
    """
    return max(na, nk + nb - 1)


def regressor(u: np.ndarray, y: np.ndarray, na: int, nb: int, nk: int) -> np.ndarray:
    """The ARX regressor: row ``k`` is ``[-y[k-1] .. -y[k-na], u[k-nk] .. u[k-nk-nb+1]]``.

    One row per ``k`` from :func:`regressor_lag` on to the end (the earlier samples serve only
    as lags). ``u`` and ``y`` are 1-D float arrays of one length; the caller checks them.

    Examples
    --------
    >>> regressor(np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0]), 1, 1, 1)
    array([[-4.,  1.],
           [-5.,  2.]])
    """
    k = np.arange(regressor_lag(na, nb, nk), y.size)
    return np.column_stack([-y[k - i] for i in range(1, na + 1)]
                           + [u[k - nk - j] for j in range(nb)])


def _numerator(b: np.ndarray, nk: int) -> np.ndarray:
    """``B(q)`` as an ``lfilter`` numerator: ``nk`` leading zeros, then ``b``."""
    return np.concatenate([np.zeros(nk), b])


def _stabilised(a: np.ndarray) -> np.ndarray:
    """``a`` with its roots outside the unit circle reflected inside (``z -> 1 / conj(z)``)."""
    roots = np.roots(a)
    outside = np.abs(roots) > 1.0
    if not outside.any():
        return a
    roots[outside] = 1.0 / np.conj(roots[outside])
    return np.real(np.poly(roots))


def _simulate(a: np.ndarray, b: np.ndarray, nk: int, u: np.ndarray, y: np.ndarray,
              lag: int) -> np.ndarray:
    """Noise-free output ``B / A u`` from sample ``lag`` on, started from the measured
    ``y[:lag]`` and ``u[:lag]`` as its history."""
    num = _numerator(b, nk)
    zi = signal.lfiltic(num, a, y[lag - 1 :: -1] if lag else [], u[lag - 1 :: -1] if lag else [])
    x = np.empty_like(y)
    x[:lag] = y[:lag]
    x[lag:] = signal.lfilter(num, a, u[lag:], zi=zi)[0] if lag else signal.lfilter(num, a, u)
    return x


def _prepared(u, y, start):
    """``u, y`` as float arrays, the orders of ``start`` and the first regression row."""
    na, nb, nk = start.na, start.nb, start.nk
    return (np.asarray(u, dtype=float), np.asarray(y, dtype=float), na, nb, nk,
            regressor_lag(na, nb, nk))


def _fit_from(theta: np.ndarray, residual: np.ndarray, start):
    """``start`` (an ``ArxFit``) with coefficients ``theta`` and residual RMS of ``residual``."""
    return dataclasses.replace(start, a=np.concatenate([[1.0], theta[:start.na]]),
                               b=theta[start.na:].copy(),
                               residual_rms=float(np.sqrt(np.mean(residual**2))))


def fit_iv(u, y, start):
    """Instrumental-variable ARX fit with simulated-output instruments (module docstring).

    Parameters
    ----------
    u, y : array_like, shape (n,)
        Input and output, as checked by :func:`experiments.analysis.arx.fit_arx`.
    start : experiments.analysis.arx.ArxFit
        The least-squares fit of ``u, y``; its orders ``na, nb, nk`` are kept and its
        coefficients are the starting point.

    Returns
    -------
    experiments.analysis.arx.ArxFit
        ``start`` with this estimator's coefficients and residual RMS.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(400)
    >>> x = signal.lfilter([0.0, 0.5, 0.25], [1.0, -1.5, 0.7], u)
    >>> from experiments.analysis.arx import fit_arx
    >>> y = x + 0.05 * rng.standard_normal(400)
    >>> fit = fit_iv(u, y, fit_arx(u, y))
    >>> bool(np.allclose(fit.a, [1.0, -1.5, 0.7], atol=0.02))
    True
    """
    u, y, na, nb, nk, lag = _prepared(u, y, start)
    phi = regressor(u, y, na, nb, nk)
    target = y[lag:]
    theta = np.concatenate([start.a[1:], start.b])
    for _ in range(_IV_ITERATIONS):
        a = _stabilised(np.concatenate([[1.0], theta[:na]]))
        x = _simulate(a, theta[na:], nk, u, y, lag)
        zeta = regressor(u, x, na, nb, nk)
        scale = np.linalg.norm(phi, axis=0)
        scale = np.where(scale > 0.0, scale, 1.0)
        m = (zeta / scale).T @ (phi / scale)
        try:
            step = np.linalg.solve(m, (zeta / scale).T @ target) / scale
        except np.linalg.LinAlgError:
            break
        if not np.all(np.isfinite(step)):
            break
        theta = step
    return _fit_from(theta, target - phi @ theta, start)


def fit_oe(u, y, start):
    """Output-error fit: least squares on the simulated output (module docstring).

    Arguments and result as :func:`fit_iv`.

    Examples
    --------
    On the data of :func:`fit_iv`'s example, whose output carries white noise:

    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(400)
    >>> y = signal.lfilter([0.0, 0.5, 0.25], [1.0, -1.5, 0.7], u) + 0.05 * rng.standard_normal(400)
    >>> from experiments.analysis.arx import fit_arx
    >>> bool(np.allclose(fit_oe(u, y, fit_arx(u, y)).a, [1.0, -1.5, 0.7], atol=0.02))
    True
    """
    u, y, na, nb, nk, lag = _prepared(u, y, start)

    def error(theta):
        a = np.concatenate([[1.0], theta[:na]])
        if np.any(np.abs(np.roots(a)) >= 1.0) if na else False:
            a = _stabilised(a)                # an unstable model's output error is unbounded
        x = _simulate(a, theta[na:], nk, u, y, lag)
        return (y - x)[lag:]

    starts = [np.concatenate([start.a[1:], start.b])]
    iv = fit_iv(u, y, start)
    starts.append(np.concatenate([iv.a[1:], iv.b]))
    costs = [float(np.sum(error(s) ** 2)) for s in starts]
    theta0 = starts[int(np.nanargmin(costs))] if np.any(np.isfinite(costs)) else starts[0]
    fit = optimize.least_squares(error, theta0, method="trf", x_scale="jac",
                                 max_nfev=_OE_MAX_NFEV * theta0.size)
    theta = fit.x
    if na:
        a = _stabilised(np.concatenate([[1.0], theta[:na]]))
        theta = np.concatenate([a[1:], theta[na:]])
    residual = error(theta)
    if not math.isfinite(float(np.sum(residual**2))):
        theta, residual = theta0, error(theta0)
    return _fit_from(theta, residual, start)
