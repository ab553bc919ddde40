"""Fig 1's direction over the passive damping in ``results.md``
(:mod:`experiments.pole_direction.results`): the sentences follow the summary's numbers, the
published range's verdict is chosen by them, and a limb without a published range says so."""

from __future__ import annotations

import copy

from experiments.pole_direction.results import pole_direction_account

SEED = "fast real pole toward the origin"


def _row(bp, seed_side=False):
    return {"damping_nms_rad": bp, "seed_side": seed_side,
            "relaxed": {"dominant_1_s": [[-4.41, 16.57], [-4.41, -16.57]]},
            "tensed": {"dominant_1_s": [[-1.42, 93.74], [-1.42, -93.74]]}}


def _limb(published=True):
    return {
        "inertia_kg_m2": 0.0034, "stiffness_nm_rad": 1.0,
        "preset": {"damping_nms_rad": 0.03, "relaxed_damping_ratio": 0.2572,
                   "direction": "pair up the imaginary axis", "seed_side": False},
        "relaxed_critical": {"value_nms_rad": 0.1166, "bracket_nms_rad": [0.11661, 0.11662],
                             "below": False, "above": True, "analytic_msd_nms_rad": 0.1166,
                             "relative_difference": 2.2e-5},
        "boundaries": [{"value_nms_rad": 0.08197, "below": "pair up the imaginary axis",
                        "above": "complex pair became real"},
                       {"value_nms_rad": 0.1166, "below": "complex pair became real",
                        "above": SEED}],
        "seed_side_from_nms_rad": 0.1166, "seed_side_leaves_again": False,
        "tensed_unstable_grid_points": 1,
        "tensed_stability_changes": [{"value_nms_rad": 0.01992, "below": True,
                                      "above": False}],
        "published": {"relaxed_damping_ratio_max": 0.7071, "damping_max_nms_rad": 0.08246,
                      "basis": "the relaxed wrist resonates", "sources": ["a source"]}
        if published else None,
        "seed_observation": "above the published range (a more damped limb than the sources "
                            "describe)" if published else "no published damping range found",
        "seed_side_points_in_published_range": 0, "points_in_published_range": 2,
        "relaxed_vs_msd_max_relative_error": 7.2e-12,
        "rows": [_row(0.01), _row(0.03), _row(0.2, True)],
    }


def pole_direction_summary() -> dict:
    finger = _limb(published=False)
    finger["seed_side_from_nms_rad"] = 0.03633
    finger["relaxed_critical"].update(value_nms_rad=0.01897, analytic_msd_nms_rad=0.01897)
    finger["boundaries"][1]["value_nms_rad"] = 0.03633
    return {"relaxed_cocontraction": 0.0, "tensed_cocontraction": 1.0, "seed_side": SEED,
            "limbs": {"wrist": _limb(), "finger": finger}}


def test_the_account_follows_the_summary():
    s = pole_direction_summary()
    runs = {"fig1_wrist_overdamped": {"status": "ok", "limb_damping_nms_rad": 0.2}}
    text = "\n".join(pole_direction_account(s, runs))
    assert "critically damped at BP 0.1166 N m s/rad" in text
    assert "BP up to 0.08246 N m s/rad" in text
    assert "stops below critical damping" in text and "no overdamped wrist preset" in text
    assert "(run fig1_wrist_overdamped, BP 0.2 N m s/rad) lies outside the published" in text
    assert "No published damping value or bound was found for the finger" in text
    assert "unstable at 1 of the 3 points (below BP 0.01992 N m s/rad)" in text
    # a published range reaching critical damping is reported as such, not as "no preset"
    reach = copy.deepcopy(s)
    reach["limbs"]["wrist"]["published"]["damping_max_nms_rad"] = 0.25
    text = "\n".join(pole_direction_account(reach, runs))
    assert "reaches critical damping" in text and "no overdamped wrist preset" not in text
    assert "BP 0.2 N m s/rad) lies inside the published range" in text
    # the seed's side left and re-entered above the flip
    wavy = copy.deepcopy(s)
    wavy["limbs"]["wrist"]["boundaries"] += [
        {"value_nms_rad": 0.3, "below": SEED, "above": "real pair became complex"},
        {"value_nms_rad": 0.4, "below": "real pair became complex", "above": SEED}]
    text = "\n".join(pole_direction_account(wavy, runs))
    assert ("above it leaves it at BP 0.3 N m s/rad (real pair became complex), returns at BP "
            "0.4 N m s/rad.") in text
