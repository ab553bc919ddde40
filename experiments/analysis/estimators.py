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

Each returns an :class:`experiments.analysis.arx.ArxFit`, so that
:func:`experiments.analysis.arx.identify` reads its poles in the same way whatever the
estimator; ``residual_rms`` is that estimator's own residual (the equation error for ``"ls"``
and ``"iv"``, the output error for ``"oe"``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize, signal

from experiments.analysis.arx import ArxFit, fit_arx

__all__ = ["ESTIMATORS", "fit_model", "fit_iv", "fit_oe"]

ESTIMATORS = ("ls", "iv", "oe")
"""Names :func:`fit_model` (and ``identify(..., estimator=)``) accept."""

_IV_ITERATIONS = 4             # bootstrap IV refinements after the least-squares start
_OE_MAX_NFEV = 200             # most evaluations of the output-error cost per parameter


def fit_model(estimator: str, u, y, *, na=2, nb=2, nk=1) -> ArxFit:
    """Fit ``A(q) y = B(q) u`` with ``estimator`` (``"ls"``, ``"iv"`` or ``"oe"``).

    Parameters
    ----------
    estimator : {"ls", "iv", "oe"}
        Least squares (:func:`experiments.analysis.arx.fit_arx`), instrumental variables
        (:func:`fit_iv`) or output error (:func:`fit_oe`).
    u, y, na, nb, nk
        As :func:`experiments.analysis.arx.fit_arx`.

    Returns
    -------
    ArxFit

    Raises
    ------
    ValueError
        If ``estimator`` is not one of :data:`ESTIMATORS`, or as :func:`fit_arx`.
    """
    if estimator not in ESTIMATORS:
        raise ValueError(f"estimator must be one of {', '.join(ESTIMATORS)}, got {estimator!r}")
    if estimator == "ls":
        return fit_arx(u, y, na=na, nb=nb, nk=nk)
    if estimator == "iv":
        return fit_iv(u, y, na=na, nb=nb, nk=nk)
    return fit_oe(u, y, na=na, nb=nb, nk=nk)


def _regressor(u: np.ndarray, y: np.ndarray, na: int, nb: int, nk: int) -> np.ndarray:
    lag = max(na, nk + nb - 1)
    k = np.arange(lag, y.size)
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


def _fit_from(theta: np.ndarray, na: int, nk: int, residual: np.ndarray, base: ArxFit) -> ArxFit:
    return ArxFit(a=np.concatenate([[1.0], theta[:na]]), b=theta[na:].copy(), nk=nk,
                  residual_rms=float(np.sqrt(np.mean(residual**2))),
                  condition_number=base.condition_number, rank=base.rank,
                  n_rows=base.n_rows)


def fit_iv(u, y, *, na=2, nb=2, nk=1) -> ArxFit:
    """Instrumental-variable ARX fit with simulated-output instruments (module docstring).

    Parameters and errors as :func:`experiments.analysis.arx.fit_arx`.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(400)
    >>> x = signal.lfilter([0.0, 0.5, 0.25], [1.0, -1.5, 0.7], u)
    >>> fit = fit_iv(u, x + 0.05 * rng.standard_normal(400))
    >>> bool(np.allclose(fit.a, [1.0, -1.5, 0.7], atol=0.02))
    True
    """
    base = fit_arx(u, y, na=na, nb=nb, nk=nk)
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    lag = max(na, nk + nb - 1)
    phi = _regressor(u, y, na, nb, nk)
    target = y[lag:]
    theta = np.concatenate([base.a[1:], base.b])
    for _ in range(_IV_ITERATIONS):
        a = _stabilised(np.concatenate([[1.0], theta[:na]]))
        x = _simulate(a, theta[na:], nk, u, y, lag)
        zeta = _regressor(u, x, na, nb, nk)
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
    return _fit_from(theta, na, nk, target - phi @ theta, base)


def fit_oe(u, y, *, na=2, nb=2, nk=1) -> ArxFit:
    """Output-error fit: least squares on the simulated output (module docstring).

    Parameters and errors as :func:`experiments.analysis.arx.fit_arx`.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(400)
    >>> x = signal.lfilter([0.0, 0.5, 0.25], [1.0, -1.5, 0.7], u)
    >>> fit = fit_oe(u, x + 0.05 * rng.standard_normal(400))
    >>> bool(np.allclose(fit.a, [1.0, -1.5, 0.7], atol=0.02))
    True
    """
    base = fit_arx(u, y, na=na, nb=nb, nk=nk)
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    lag = max(na, nk + nb - 1)

    def error(theta):
        a = np.concatenate([[1.0], theta[:na]])
        if np.any(np.abs(np.roots(a)) >= 1.0) if na else False:
            a = _stabilised(a)                # an unstable model's output error is unbounded
        x = _simulate(a, theta[na:], nk, u, y, lag)
        return (y - x)[lag:]

    starts = [np.concatenate([base.a[1:], base.b])]
    iv = fit_iv(u, y, na=na, nb=nb, nk=nk)
    starts.append(np.concatenate([iv.a[1:], iv.b]))
    costs = [float(np.sum(error(s) ** 2)) for s in starts]
    start = starts[int(np.nanargmin(costs))] if np.any(np.isfinite(costs)) else starts[0]
    fit = optimize.least_squares(error, start, method="trf", x_scale="jac",
                                 max_nfev=_OE_MAX_NFEV * start.size)
    theta = fit.x
    if na:
        a = _stabilised(np.concatenate([[1.0], theta[:na]]))
        theta = np.concatenate([a[1:], theta[na:]])
    residual = error(theta)
    if not math.isfinite(float(np.sum(residual**2))):
        theta, residual = start, error(start)
    return _fit_from(theta, na, nk, residual, base)
