"""The in-situ identification runs' sections of ``results.md``
(:mod:`experiments.document`): the question, the discussion written from the run's
``summary.json``, and the figure."""

from __future__ import annotations

import math

from experiments.framework.headline import format_value, value_text

__all__ = ["SECTIONS", "sysid_account", "direction_account", "damping_ratio"]

_v = value_text


def damping_ratio(pair) -> float | None:
    """Damping ratio of the second-order factor with roots ``pair`` (``[[re, im], [re, im]]``):
    ``-(p1 + p2) / (2 sqrt(p1 p2))``, above 1 when both are real (overdamped)."""
    p1, p2 = (complex(*p) for p in pair[:2])
    prod = (p1 * p2).real
    return None if prod <= 0 else float(-(p1 + p2).real / (2 * math.sqrt(prod)))


def _move(d: dict) -> str:
    if "fast_pole_from_1_s" in d:
        return (f"the fast real pole moves {_v(d['fast_pole_from_1_s'], '1/s')} -> "
                f"{_v(d['fast_pole_to_1_s'], '1/s')}")
    if "pair_from_1_s" in d:
        a, b = d["pair_from_1_s"], d["pair_to_1_s"]
        return (f"the pair moves {format_value(a[0])}+-{format_value(a[1])}j -> "
                f"{format_value(b[0])}+-{format_value(b[1])}j 1/s")
    return "the pair changes kind"


def direction_account(s: dict, runs: dict) -> list[str]:
    """Fig 1's direction for one sysid run, and across the paper's two wrist runs."""
    shift = s.get("second_pole_shift") or {}
    d = shift.get("direction")
    if not d or not s.get("conditions"):
        return []
    zeta = damping_ratio(s["conditions"][0]["truth_poles"])
    bp = s.get("limb_damping_nms_rad")
    lines = [f"The truth's dominant pair with passive damping BP "
             f"{_v(bp, 'N m s/rad')} has damping ratio {_v(zeta)} relaxed; from "
             f"co-contraction {format_value(shift['from_cocontraction'])} to "
             f"{format_value(shift['to_cocontraction'])} {_move(d)} ({d['direction']}). "
             + ("That is the seed's observation, the second pole toward the origin." if
                d["seed_side"] else "The seed reports the fast real pole moving toward the "
                "origin instead.")]
    errors = []
    magnitudes = {c.get("perturbation_std_nm") for c in s["conditions"]}
    for c in s["conditions"]:
        w = c["windows"][-1]
        err = ((w.get("agreement") or {}).get("relative_error") or {}).get("median")
        at = f"co-contraction {format_value(c['cocontraction'])}" + (
            f" ({_v(c['perturbation_std_nm'], 'N m')} steps)" if len(magnitudes) > 1
            else "")
        errors.append(f"{_v(None if err is None else 100 * err, '%')} at {at}")
    lines.append(f"Over the {format_value(s['conditions'][0]['windows'][-1]['window_s'])} s "
                 "window the ARX fits' median relative pole error against the truth is "
                 + "; ".join(errors) + ".")
    sides = {sub: r for sub, r in runs.items() if r.get("experiment") == "sysid"
             and r.get("limb") == s.get("limb") and str(r.get("status", "")).startswith("ok")
             and ((r.get("second_pole_shift") or {}).get("direction") or {})}
    seed_side = [r for r in sides.values() if r["second_pole_shift"]["direction"]["seed_side"]]
    other = [r for r in sides.values() if not r["second_pole_shift"]["direction"]["seed_side"]]
    if any(r is s for r in seed_side) and other:
        o = other[0]
        zeta_o = damping_ratio(o["conditions"][0]["truth_poles"])
        side = ("the overdamped side" if zeta is not None and zeta > 1 and zeta_o is not None
                and zeta_o < 1 else f"the side of BP {_v(bp, 'N m s/rad')}")
        lines.append(
            f"With BP {_v(o.get('limb_damping_nms_rad'), 'N m s/rad')} (damping ratio "
            f"{_v(zeta_o)}) the same {s['limb']} gives "
            f"{o['second_pole_shift']['direction']['direction']}: which way co-contraction "
            f"moves the poles follows from the limb's damping, and the seed's observation lies "
            f"on {side}.")
    return lines


def sysid_account(s: dict, runs: dict) -> list[str]:
    shift = s.get("second_pole_shift") or {}
    truth = shift.get("truth") or {}
    if not truth:
        return []
    lines = [f"From co-contraction {shift['from_cocontraction']:g} to "
             f"{shift['to_cocontraction']:g} the truth's second pole (MuJoCo's linearisation) "
             f"moves by {_v(truth['modulus_change_1_s'], '1/s')} in modulus."]
    for w in shift.get("windows", []):
        if w.get("modulus_change_1_s") is None:  # no fit at one end (or both)
            ends = [f"co-contraction {shift[k]:g}" for k, m in
                    (("from_cocontraction", "modulus_from"), ("to_cocontraction", "modulus_to"))
                    if w.get(m) is None]
            lines.append(f"Fitted over the {w['window_s']:g} s window, the ARX model has no "
                         f"second pole at {' and '.join(ends)} (no fit), so no move to compare.")
            continue
        agree = "the same direction as" if w.get("same_direction_as_truth") else \
            "the opposite direction to"
        lines.append(f"Fitted over the {w['window_s']:g} s window, the ARX model's second pole "
                     f"moves by {_v(w['modulus_change_1_s'], '1/s')} ({agree} the truth).")
    return lines + direction_account(s, runs)


#: run of ``testbed paper`` -> its section of ``results.md``
#: (:data:`experiments.document.Section`)
SECTIONS = {
    "fig1_wrist": (
        "In-situ identification of the wrist through the PHANToM (the seed's Fig 1)",
        "Do the ARX poles identified through the device move with co-contraction the way the "
        "truth (MuJoCo's linearisation of the same scene) does?", sysid_account, "pole_map.png"),
    "fig1_wrist_overdamped": (
        "Fig 1's direction: the wrist with an overdamped joint (outside the published range)",
        "The seed saw co-contraction move the second pole toward the origin on the real axis, "
        "which an underdamped wrist cannot show: does the same identification of a wrist with "
        "more passive damping move its poles the seed's way?", sysid_account, "pole_map.png"),
    "fig1_finger": (
        "In-situ identification of the index finger (the seed's Regions 2 and 3)",
        "The same identification for the finger at three perturbation magnitudes.", sysid_account,
        "pole_map.png"),
}
