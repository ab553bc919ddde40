"""Which way a dominant pole pair moves from relaxed to tensed, named as the seed names it
(shared by the pole-direction sweep, :mod:`experiments.pole_direction.run`, and the sysid
summary, :mod:`experiments.sysid.summary`)."""

from __future__ import annotations

import numpy as np

__all__ = ["SEED_SIDE", "describe_direction"]

#: The seed's observation, as :func:`describe_direction` names it.
SEED_SIDE = "fast real pole toward the origin"


def describe_direction(relaxed, tensed, *, tol: float = 1e-9) -> dict:
    """Classify the move of a dominant pair from ``relaxed`` to ``tensed`` (complex poles).

    Returns ``{"direction": ..., "seed_side": bool, ...}`` with ``direction`` one of
    ``"fast real pole toward the origin"`` (both pairs real, the faster pole's modulus falls:
    the seed's observation), ``"fast real pole away from the origin"``, ``"pair up the imaginary
    axis"`` (both complex, the imaginary part grows), ``"pair down the imaginary axis"``,
    ``"real pair became complex"`` or ``"complex pair became real"``.
    """
    lo, hi = np.asarray(relaxed, complex), np.asarray(tensed, complex)
    real_lo, real_hi = np.all(np.abs(lo.imag) <= tol), np.all(np.abs(hi.imag) <= tol)
    out = {}
    if real_lo and real_hi:
        f_lo, f_hi = lo.real.min(), hi.real.min()
        out = {"fast_pole_from_1_s": float(f_lo), "fast_pole_to_1_s": float(f_hi),
               "direction": SEED_SIDE if abs(f_hi) < abs(f_lo)
               else "fast real pole away from the origin"}
    elif not real_lo and not real_hi:
        i_lo, i_hi = np.abs(lo.imag).max(), np.abs(hi.imag).max()
        out = {"pair_from_1_s": [float(lo[0].real), float(i_lo)],
               "pair_to_1_s": [float(hi[0].real), float(i_hi)],
               "direction": "pair up the imaginary axis" if i_hi > i_lo
               else "pair down the imaginary axis"}
    else:
        out = {"direction": "real pair became complex" if real_lo else "complex pair became real"}
    out["seed_side"] = out["direction"] == SEED_SIDE
    return out
