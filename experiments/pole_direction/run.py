"""Which way co-contraction moves a limb's dominant poles, and on which side the seed's lies.

The seed (Fig 1): "With muscle co-contraction, the second pole of the system is shifted towards
the origin" on the real axis, its equation (1) ``theta / T = K / (s (s tau + 1))``: an
*overdamped* limb. For a mass-spring-damper ``J s^2 + B s + K`` the two real poles are
``(-B +- sqrt(B^2 - 4 J K)) / 2J``; stiffening (``K`` up) brings the fast one toward the origin
while ``B^2 > 4 J K`` and then the pair meets and rises up the imaginary axis. An *underdamped*
limb's pair moves up the imaginary axis from the start. Which one a limb shows depends on its
damping ratio, so :func:`damping_sweep` linearises the splinted limb (its own equations,
:class:`experiments.references.limb.LimbEquations`) relaxed and tensed over a range of passive
damping ``BP`` and classifies each with :func:`experiments.analysis.pole_moves.describe_direction`.

:func:`run_pole_direction` (``testbed run pole-direction``) makes it a measured result: a fine
log grid of ``BP`` per limb, the ``BP`` at which each limb's relaxed pair becomes critically
damped and at which the direction turns to the seed's side (both bisected,
:func:`crossover`), the range of ``BP`` the published data allow (:data:`PUBLISHED`), where
the seed's observation lies against it, and ``pole_direction.png``
(:mod:`experiments.pole_direction.figures`). Checked independently: at co-contraction
0 the muscles carry no force, so the relaxed pair must be the roots of ``J s^2 + BP s + KP``
and the relaxed critical damping ``2 sqrt(J KP)``; the run reports both differences.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from experiments.analysis.pole_moves import SEED_SIDE, describe_direction
from experiments.framework.headline import Row

__all__ = ["PUBLISHED", "limb_poles", "damping_sweep",
           "equivalent_damping_ratio", "crossover", "sweep_limb", "run_pole_direction",
           "headline"]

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


#: What the published data found say about each limb's relaxed damping: the largest damping
#: ratio of the relaxed pair they allow, its basis and sources (``None``: no published damping
#: value or bound was found for that limb). No source found gives the wrist's or the MCP's
#: damping in N m s/rad, or a damping ratio, relaxed or co-contracted; the table of what was
#: found is in ``models/human_wrist/README.md``.
PUBLISHED = {
    "wrist": {
        "relaxed_damping_ratio_max": 1.0 / math.sqrt(2.0),
        "basis": "the relaxed wrist driven by sinusoidal torque resonates at about 2 Hz in "
                 "flexion-extension and, with velocity feedback, oscillates spontaneously at "
                 "its resonance; a torque-to-angle resonance peak needs a damping ratio below "
                 "1/sqrt(2)",
        "sources": ["\"Resonance at the wrist demonstrated by the use of a torque motor\", "
                    "J Physiol 1984; 353:265-285 (PubMed 6481624)"],
    },
    "finger": None,
}


def equivalent_damping_ratio(pair) -> float | None:
    """Damping ratio of a pair of poles as the roots of ``s^2 + 2 zeta w s + w^2``: ``-Re/|p|``
    for a complex pair, ``-(p1 + p2) / (2 sqrt(p1 p2))`` (above 1) for two stable real poles,
    ``None`` for an unstable pair."""
    p1, p2 = (complex(*p) if not isinstance(p, complex) else p for p in pair)
    if abs(p1.imag) > 1e-9:
        return float(-p1.real / abs(p1))
    a, b = p1.real, p2.real
    if not (a < 0 and b < 0):
        return None
    return float(-(a + b) / (2.0 * math.sqrt(a * b)))


def crossover(label: Callable[[float], object], lo: float, hi: float, rtol: float) -> dict:
    """Bisect (in log) the damping at which ``label(bp)`` changes between ``lo`` and ``hi``.

    ``label(lo) != label(hi)`` is required. Returns ``{"value_nms_rad", "bracket_nms_rad",
    "below", "above"}``: the bracket ``[a, b]`` with ``b / a - 1 <= rtol``, ``label(a)`` equal
    to ``label(lo)`` and ``label(b)`` to ``label(hi)``, and its geometric middle.
    """
    below, above = label(lo), label(hi)
    if below == above:
        raise ValueError(f"crossover: label({lo:g}) and label({hi:g}) are both {below!r}")
    while hi / lo - 1.0 > rtol:
        mid = math.sqrt(lo * hi)
        if label(mid) == below:
            lo = mid
        else:
            hi = mid
    return {"value_nms_rad": math.sqrt(lo * hi), "bracket_nms_rad": [lo, hi],
            "below": below, "above": above}


def _point(preset, limb: str, bp: float, relaxed: float, tensed: float, horizon_s: float
           ) -> dict:
    p = replace(preset, damping_nms_rad=float(bp))
    lo, hi = (limb_poles(p, limb, lv, horizon_s=horizon_s) for lv in (relaxed, tensed))
    for state in (lo, hi):
        state["equivalent_damping_ratio"] = equivalent_damping_ratio(state["dominant_1_s"])
    move = describe_direction([complex(*q) for q in lo["dominant_1_s"]],
                              [complex(*q) for q in hi["dominant_1_s"]])
    return {"damping_nms_rad": float(bp), "relaxed": lo, "tensed": hi, **move}


def _msd_error(row: dict, inertia: float, stiffness: float) -> float:
    """Largest relative distance of the relaxed pair from the roots of ``J s^2 + BP s + KP``."""
    got = sorted((complex(*q) for q in row["relaxed"]["dominant_1_s"]),
                 key=lambda z: (z.real, z.imag))
    ref = sorted(np.roots([inertia, row["damping_nms_rad"], stiffness]).astype(complex),
                 key=lambda z: (z.real, z.imag))
    return float(max(abs(g - r) / abs(r) for g, r in zip(got, ref, strict=True)))


def _transitions(grid, rows, key) -> list[tuple[float, float]]:
    return [(grid[i], grid[i + 1]) for i in range(len(rows) - 1)
            if key(rows[i]) != key(rows[i + 1])]


def sweep_limb(config, limb: str) -> dict:
    """One limb's sweep: the grid's rows, the bisected crossovers, the published range and
    where the seed's observation lies against it, and the mass-spring-damper check."""
    from humanarm.limbs import default_preset

    preset = default_preset(limb)
    inertia, stiffness = preset.inertia_kg_m2, preset.stiffness_nm_rad
    cache: dict[float, dict] = {}

    def at(bp: float) -> dict:
        if bp not in cache:
            cache[bp] = _point(preset, limb, bp, config.relaxed, config.tensed,
                               config.horizon_s)
        return cache[bp]

    grid = sorted({*np.geomspace(config.damping_min_nms_rad, config.damping_max_nms_rad,
                                 config.points).tolist(), float(preset.damping_nms_rad)})
    rows = [at(bp) for bp in grid]
    rtol = config.bisect_rtol

    def relaxed_real(r):
        return r["relaxed"]["damping_ratio"] is None

    boundaries = [crossover(lambda bp: at(bp)["direction"], a, b, rtol)
                  for a, b in _transitions(grid, rows, lambda r: r["direction"])]
    real = _transitions(grid, rows, relaxed_real)
    critical = (crossover(lambda bp: relaxed_real(at(bp)), *real[0], rtol) if real else None)
    into_seed = [b for b in boundaries if b["above"] == SEED_SIDE]
    seed_from = into_seed[0]["value_nms_rad"] if into_seed else (
        grid[0] if rows[0]["seed_side"] else None)

    def tensed_unstable(r):
        return max(q[0] for q in r["tensed"]["dominant_1_s"]) > 0.0

    unstable = [crossover(lambda bp: tensed_unstable(at(bp)), a, b, rtol)
                for a, b in _transitions(grid, rows, tensed_unstable)]

    published = PUBLISHED.get(limb)
    allowed = None
    if published is not None:
        zmax = published["relaxed_damping_ratio_max"]

        def beyond(r):
            z = r["relaxed"]["equivalent_damping_ratio"]
            return z is None or z > zmax
        edge = _transitions(grid, rows, beyond)
        allowed = {**published,
                   "damping_max_nms_rad": (crossover(lambda bp: beyond(at(bp)), *edge[0], rtol)
                                           ["value_nms_rad"] if edge else None)}
    if allowed is None:
        where = "no published damping range found"
    elif allowed["damping_max_nms_rad"] is None or seed_from is None:
        where = "not located on this grid"
    elif seed_from > allowed["damping_max_nms_rad"]:
        where = "above the published range (a more damped limb than the sources describe)"
    else:
        where = "inside the published range"
    inside = ([r for r in rows if r["damping_nms_rad"] <= allowed["damping_max_nms_rad"]]
              if allowed and allowed["damping_max_nms_rad"] is not None else [])
    preset_row = at(float(preset.damping_nms_rad))
    analytic = 2.0 * math.sqrt(inertia * stiffness)
    return {
        "inertia_kg_m2": inertia, "stiffness_nm_rad": stiffness,
        "preset": {"damping_nms_rad": float(preset.damping_nms_rad),
                   "relaxed_damping_ratio": preset_row["relaxed"]["equivalent_damping_ratio"],
                   "direction": preset_row["direction"], "seed_side": preset_row["seed_side"]},
        "relaxed_critical": None if critical is None else {
            **critical, "analytic_msd_nms_rad": analytic,
            "relative_difference": abs(critical["value_nms_rad"] - analytic) / analytic},
        "boundaries": boundaries, "seed_side_from_nms_rad": seed_from,
        "seed_side_leaves_again": any(b["below"] == SEED_SIDE for b in boundaries),
        "tensed_unstable_grid_points": sum(tensed_unstable(r) for r in rows),
        "tensed_stability_changes": unstable,
        "published": allowed, "seed_observation": where,
        "seed_side_points_in_published_range": sum(r["seed_side"] for r in inside),
        "points_in_published_range": len(inside),
        "relaxed_vs_msd_max_relative_error": max(_msd_error(r, inertia, stiffness)
                                                 for r in rows),
        "rows": rows,
    }


def run_pole_direction(config, folder: Path, *, spawn: bool = False) -> dict:
    """Sweep each limb of ``config`` and write ``pole_direction.png``; the summary (written
    by the runner)."""
    from experiments.pole_direction.figures import direction_figure

    limbs = {limb: sweep_limb(config, limb) for limb in config.limbs}
    summary = {"status": "ok", "relaxed_cocontraction": config.relaxed,
               "tensed_cocontraction": config.tensed, "seed_side": SEED_SIDE, "limbs": limbs}
    direction_figure(summary, folder / "pole_direction.png")
    return summary


def headline(summary: dict) -> list[Row]:
    """Per limb: the preset's relaxed damping ratio and direction, the two crossovers, the
    published range's edge and where the seed's observation lies."""
    rows: list[Row] = []
    for limb, s in summary["limbs"].items():
        p, crit, pub = s["preset"], s["relaxed_critical"], s["published"]
        rows += [
            (f"{limb}: preset BP {p['damping_nms_rad']:g} N m s/rad, relaxed damping ratio",
             p["relaxed_damping_ratio"], ""),
            (f"{limb}: preset BP, relaxed -> tensed", p["direction"], ""),
            (f"{limb}: relaxed pair critically damped at BP",
             None if crit is None else crit["value_nms_rad"], "N m s/rad"),
            (f"{limb}: direction turns to the seed's side at BP", s["seed_side_from_nms_rad"],
             "N m s/rad"),
            (f"{limb}: published relaxed damping allows BP up to",
             None if pub is None else pub["damping_max_nms_rad"], "N m s/rad"),
            (f"{limb}: the seed's observation lies", s["seed_observation"], ""),
            (f"{limb}: grid points whose tensed pair is unstable",
             s["tensed_unstable_grid_points"], f"of {len(s['rows'])}"),
        ]
    return rows
