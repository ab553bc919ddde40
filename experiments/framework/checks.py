"""Argument checks shared by the analyses: one-line ``ValueError`` naming the bad value."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["is_real", "positive"]


def is_real(value) -> bool:
    """A real number (Python or NumPy, not bool), not NaN; infinities pass."""
    return isinstance(value, int | float | np.integer | np.floating) \
        and not isinstance(value, bool) and not math.isnan(value)


def positive(name: str, value) -> float:
    """``value`` as a float if it is a positive finite number; else ``ValueError``."""
    if not (is_real(value) and 0.0 < value < math.inf):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return float(value)
