"""Which way co-contraction moves a limb's dominant poles, and on which side the seed's lies.

The seed (Fig 1): "With muscle co-contraction, the second pole of the system is shifted towards
the origin" on the real axis, its equation (1) ``theta / T = K / (s (s tau + 1))``: an
*overdamped* limb. For a mass-spring-damper ``J s^2 + B s + K`` the two real poles are
``(-B +- sqrt(B^2 - 4 J K)) / 2J``; stiffening (``K`` up) brings the fast one toward the origin
while ``B^2 > 4 J K`` and then the pair meets and rises up the imaginary axis. An *underdamped*
limb's pair moves up the imaginary axis from the start. Which one a limb shows depends on its
damping ratio, so :func:`damping_sweep` linearises the splinted limb (its own equations,
:class:`experiments.references.limb.LimbEquations`) relaxed and tensed over a range of passive
damping ``BP`` and classifies each with :func:`describe_direction`.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

__all__ = ["SEED_SIDE", "describe_direction", "limb_poles", "damping_sweep"]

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


def limb_poles(preset, limb: str, level: float, *, horizon_s: float = 1.0) -> dict:
    """Dominant pair of a splinted limb's torque-to-angle response at co-contraction ``level``.

    The limb's own equations are linearised at the torque-free equilibrium under
    :func:`humanarm.limbs.cocontraction_ctrl`; the pair is chosen as in the sysid truth
    (:func:`experiments.analysis.modes.dominant_modes`: residue-weighted over ``horizon_s``).
    """
    import scipy.linalg

    from experiments.analysis.modes import dominant_modes
    from experiments.references.limb import limb_equations
    from humanarm.limbs import cocontraction_ctrl, limb_model

    model = limb_model(limb, preset)
    eqs = limb_equations(model, limb)
    ctrl = cocontraction_ctrl(model, level)
    y0 = eqs.equilibrium(ctrl)
    a_mat, b = eqs.linearise(y0, ctrl)
    h = 1e-3
    phi = scipy.linalg.expm(a_mat * h)
    c = np.zeros(len(b))
    c[0] = 1.0
    modes = dominant_modes(phi, b * h, c, h, horizon_s)
    pair = [complex(re, im) for re, im in modes["dominant"]]
    damping_ratio = None
    if abs(pair[0].imag) > 1e-9:
        damping_ratio = float(-pair[0].real / abs(pair[0]))
    return {"dominant_1_s": [[p.real, p.imag] for p in pair], "damping_ratio": damping_ratio}


def damping_sweep(limb: str = "wrist", dampings_nms_rad=(0.03, 0.06, 0.1, 0.15, 0.2, 0.3),
                  levels=(0.0, 1.0)) -> list[dict]:
    """Per passive damping: the relaxed and tensed dominant pairs and their direction."""
    from humanarm.limbs import default_preset

    rows = []
    for bp in dampings_nms_rad:
        preset = replace(default_preset(limb), damping_nms_rad=float(bp))
        lo, hi = (limb_poles(preset, limb, lv) for lv in levels)
        move = describe_direction([complex(*p) for p in lo["dominant_1_s"]],
                                  [complex(*p) for p in hi["dominant_1_s"]])
        rows.append({"damping_nms_rad": float(bp), "relaxed": lo, "tensed": hi, **move})
    return rows
