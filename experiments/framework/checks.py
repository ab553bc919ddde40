"""Argument checks shared by the analyses: one-line ``ValueError`` naming the bad value."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["finite_vector", "integer_at_least", "is_real", "positive", "uniform_step"]


def is_real(value) -> bool:
    """A real number (Python or NumPy, not bool), not NaN; infinities pass."""
    return isinstance(value, int | float | np.integer | np.floating) \
        and not isinstance(value, bool) and not math.isnan(value)


def positive(name: str, value) -> float:
    """``value`` as a float if it is a positive finite number; else ``ValueError``."""
    if not (is_real(value) and 0.0 < value < math.inf):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return float(value)


def integer_at_least(name: str, value, minimum: int) -> int:
    """``value`` as an int if it is an integer (not bool) ``>= minimum``; else ``ValueError``.

    Examples
    --------
    >>> integer_at_least("na", 2, 0)
    2
    >>> integer_at_least("nb", 0, 1)
    Traceback (most recent call last):
    ...
    ValueError: nb must be an integer >= 1, got 0
    """
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def finite_vector(name: str, x) -> np.ndarray:
    """``x`` as a 1-D float array if every element is a finite number; else ``ValueError``.

    Examples
    --------
    >>> finite_vector("u", [1, 2]).tolist()
    [1.0, 2.0]
    >>> finite_vector("u", [1.0, float("nan")])
    Traceback (most recent call last):
    ...
    ValueError: u must be finite, got u[1]=nan
    """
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


def uniform_step(t: np.ndarray, jitter: float) -> np.ndarray:
    """The steps ``diff(t)`` of sample times that increase strictly and uniformly.

    ``ValueError`` names the first step that is not positive, or the step furthest from the
    median when one differs from it by more than ``jitter`` relative.

    Examples
    --------
    >>> uniform_step(np.array([0.0, 0.1, 0.2]), 1e-6).round(12).tolist()
    [0.1, 0.1]
    >>> uniform_step(np.array([0.0, 0.1, 0.1]), 1e-6)
    Traceback (most recent call last):
    ...
    ValueError: t must be strictly increasing, got t[1]=0.1 and t[2]=0.1
    """
    dt = np.diff(t)
    if np.any(dt <= 0.0):
        i = int(np.flatnonzero(dt <= 0.0)[0])
        raise ValueError(f"t must be strictly increasing, got t[{i}]={t[i]} and "
                         f"t[{i + 1}]={t[i + 1]}")
    step = float(np.median(dt))
    deviation = np.abs(dt - step) / step
    if np.max(deviation) > jitter:
        i = int(np.argmax(deviation))
        raise ValueError(f"t must be uniformly sampled (to {jitter:g} relative): "
                         f"t[{i + 1}]-t[{i}]={dt[i]:.9g} s against the median {step:.9g} s; "
                         f"resample onto a uniform grid first")
    return dt
