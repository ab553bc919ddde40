"""Optical encoder quantisation of the PHANToM joint angles.

Each motor carries a 1024-line quadrature encoder, 4096 counts per motor revolution; through the
capstan a joint sees ``counts_per_rad = 4096 * ratio / (2 pi)`` (8670.25 counts/rad for q1,
7301.26 counts/rad for q2 and q3). An incremental encoder's counter holds the number of edges
passed since the index, so the reading is the angle rounded *down* to a whole count.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["counts_per_rad", "encoder_counts", "quantise"]


def counts_per_rad(capstan_ratio: float, counts_per_motor_rev: int = 4096) -> float:
    """Encoder counts per joint radian, ``counts_per_motor_rev * capstan_ratio / (2 pi)``.

    Examples
    --------
    >>> round(counts_per_rad(11.2), 1)
    7301.3
    """
    return counts_per_motor_rev * capstan_ratio / (2.0 * math.pi)


def encoder_counts(q: ArrayLike, counts_per_rad: ArrayLike) -> NDArray[np.int64]:
    """Counter value for joint angle ``q`` (rad): ``floor(q * counts_per_rad)``.

    Examples
    --------
    >>> encoder_counts([0.0, 1e-4, -1e-4], 7301.4).tolist()
    [0, 0, -1]
    """
    return np.floor(np.asarray(q, dtype=float) * np.asarray(counts_per_rad, dtype=float)).astype(
        np.int64
    )


def quantise(q: ArrayLike, counts_per_rad: ArrayLike) -> NDArray[np.float64]:
    """Joint angle as the encoder reports it: ``floor(q * counts_per_rad) / counts_per_rad``.

    Pure and elementwise; ``counts_per_rad`` broadcasts against ``q`` (one value per joint).
    The error lies in ``[0, 1 / counts_per_rad)`` below the true angle.

    Parameters
    ----------
    q
        Joint angles (rad).
    counts_per_rad
        Encoder resolution at the joint, e.g. from :func:`counts_per_rad`.

    Raises
    ------
    ValueError
        If a resolution is not positive.

    Examples
    --------
    >>> float(quantise(0.5, 4.0))
    0.5
    >>> float(quantise(0.74, 4.0))
    0.5
    """
    cpr = np.asarray(counts_per_rad, dtype=float)
    if np.any(cpr <= 0):
        raise ValueError(f"counts_per_rad must be positive, got {counts_per_rad!r}")
    return np.floor(np.asarray(q, dtype=float) * cpr) / cpr
