"""Modes of a discrete linear model and the comparison of identified poles with true ones."""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

__all__ = ["dominant_modes", "pole_pairs", "complex_poles", "pole_relative_error"]


def dominant_modes(a: np.ndarray, b: np.ndarray, c: np.ndarray, timestep_s: float,
                   horizon_s: float) -> dict:
    """Eigenvalues of ``(A, b, c)`` as continuous poles, each weighted by how much it shows.

    Weight of mode ``i``: ``|R_i| sum_{k < N} |z_i|^k`` with ``R_i = (c v_i)(w_i^H b) /
    (w_i^H v_i)`` its residue in ``c (zI - A)^-1 b`` and ``N = horizon_s / timestep_s``: the
    envelope of its share of the impulse response summed over the horizon. The dominant pair
    is the heavier of the heaviest complex-conjugate pair and the two heaviest real modes.

    Returns
    -------
    dict
        ``eigenvalues_1_s`` (all, heaviest first, ``[re, im]``), ``weights``, ``dominant``
        (the pair, ``[re, im]``, nearer the origin first), ``dominant_share`` (their part of
        the total weight).
    """
    z, left, right = scipy.linalg.eig(a, left=True, right=True)
    norm = np.einsum("ij,ij->j", left.conj(), right)
    residue = (c @ right) * (left.conj().T @ b) / norm
    n = max(1, int(round(horizon_s / timestep_s)))
    mod = np.abs(z)
    with np.errstate(divide="ignore", invalid="ignore"):
        envelope = np.where(np.abs(1.0 - mod) < 1e-12, float(n), (1.0 - mod**n) / (1.0 - mod))
    weight = np.abs(residue) * envelope
    with np.errstate(divide="ignore"):
        s = np.log(z.astype(complex)) / timestep_s
    order = np.argsort(-weight)
    s, weight = s[order], weight[order]
    real = np.abs(s.imag) <= 1e-9 * np.maximum(np.abs(s), 1.0)
    pair_candidates = [i for i in range(s.size) if not real[i] and s[i].imag > 0]
    best_pair = None
    if pair_candidates:
        i = pair_candidates[0]
        j = int(np.argmin(np.abs(s - np.conj(s[i])) + np.where(np.arange(s.size) == i, 1e30, 0)))
        best_pair = ([i, j], weight[i] + weight[j])
    reals = [i for i in range(s.size) if real[i]][:2]
    best_real = (reals, weight[reals].sum()) if len(reals) == 2 else None
    choice = max((c_ for c_ in (best_pair, best_real) if c_ is not None), key=lambda c_: c_[1])
    pick = sorted(choice[0], key=lambda k: (abs(s[k]), -s[k].imag))
    total = float(weight[np.isfinite(weight)].sum())
    return {"eigenvalues_1_s": pole_pairs(s), "weights": weight.tolist(),
            "dominant": pole_pairs(s[pick]), "dominant_share": float(choice[1]) / total if total
            else math.nan}


def pole_pairs(values) -> list[list[float]]:
    """Complex values as JSON-friendly ``[re, im]`` pairs."""
    return [[float(complex(v).real), float(complex(v).imag)] for v in np.atleast_1d(values)]


def complex_poles(pairs) -> np.ndarray:
    """``[re, im]`` pairs back as a complex array (the inverse of :func:`pole_pairs`)."""
    return np.array([complex(re, im) for re, im in pairs])


def pole_relative_error(poles: np.ndarray, truth: np.ndarray) -> float:
    """Largest relative distance of two poles from two true ones, best pairing."""
    if poles.size != 2 or not np.all(np.isfinite(poles)):
        return math.nan
    errors = [max(abs(poles[0] - truth[i]) / abs(truth[i]),
                  abs(poles[1] - truth[1 - i]) / abs(truth[1 - i])) for i in (0, 1)]
    return float(min(errors))
