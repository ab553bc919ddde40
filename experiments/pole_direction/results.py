"""The account of Fig 1's direction over the passive damping in ``results.md``.

:func:`pole_direction_account` writes the discussion of the paper's ``pole_direction`` run
(``testbed run pole-direction``, :mod:`experiments.pole_direction.run`) as
``discuss(summary, runs) -> lines``: per limb, the check of the relaxed pair against
``J s^2 + BP s + KP``, the bisected critical damping and flip to the seed's side, the preset's
direction, the published range and where the seed's observation lies against it; then whether
the published range reaches an overdamped wrist (and so whether a preset could be one), with
the paper's overdamped sysid run placed against it. Every number is read from the summaries;
which sentence is written is chosen by the numbers.
"""

from __future__ import annotations

from experiments.framework.headline import format_value, value_text

__all__ = ["SECTIONS", "pole_direction_account"]


def _limb_lines(limb: str, s: dict, summary: dict) -> list[str]:
    p, crit, pub = s["preset"], s["relaxed_critical"], s["published"]
    n = len(s["rows"])
    at = ("; it does not become critically damped on the grid." if crit is None else
          f"; it becomes critically damped at BP {value_text(crit['value_nms_rad'], 'N m s/rad')}"
          f" (bisected; 2 sqrt(J KP) = {value_text(crit['analytic_msd_nms_rad'], 'N m s/rad')}).")
    lines = [f"**{limb}.** Relaxed, its dominant pair is the roots of J s^2 + BP s + KP to "
             f"{value_text(s['relaxed_vs_msd_max_relative_error'])} (largest relative "
             f"difference over the {n} points of the grid){at}"]
    lines.append(
        f"With the preset's BP {value_text(p['damping_nms_rad'], 'N m s/rad')} (relaxed "
        f"damping ratio {value_text(p['relaxed_damping_ratio'])}) co-contraction from "
        f"{format_value(summary['relaxed_cocontraction'])} to "
        f"{format_value(summary['tensed_cocontraction'])} gives: {p['direction']}"
        + (", the seed's observation." if p["seed_side"] else ", not the seed's observation."))
    seed_from = s["seed_side_from_nms_rad"]
    if seed_from is None:
        lines.append("No damping of the grid gives the seed's direction.")
    else:
        later = [b for b in s["boundaries"] if b["value_nms_rad"] > seed_from
                 and summary["seed_side"] in (b["below"], b["above"])]
        moves = [f"{'leaves it' if b['below'] == summary['seed_side'] else 'returns'} at BP "
                 f"{value_text(b['value_nms_rad'], 'N m s/rad')}"
                 + (f" ({b['above']})" if b["below"] == summary["seed_side"] else "")
                 for b in later]
        lines.append(f"The direction turns to the seed's side ({summary['seed_side']}) at BP "
                     f"{value_text(seed_from, 'N m s/rad')}"
                     + ("; above it " + ", ".join(moves) if moves else "") + ".")
    if s["tensed_unstable_grid_points"]:
        edges = [f"{'below' if b['below'] else 'above'} BP "
                 f"{value_text(b['value_nms_rad'], 'N m s/rad')}"
                 for b in s["tensed_stability_changes"]]
        lines.append(f"The tensed pair is unstable at {s['tensed_unstable_grid_points']} of the "
                     f"{n} points" + (f" ({', '.join(edges)})" if edges else "") + ".")
    if pub is None:
        lines.append(f"No published damping value or bound was found for the {limb}, so no "
                     "published range is marked and where the seed's observation lies against "
                     "one is not known.")
        return lines
    lines.append(
        f"Published: {pub['basis']} ({'; '.join(pub['sources'])}). For this {limb}'s J and KP "
        f"a relaxed damping ratio below {value_text(pub['relaxed_damping_ratio_max'])} is BP "
        f"up to {value_text(pub['damping_max_nms_rad'], 'N m s/rad')}; "
        f"{s['seed_side_points_in_published_range']} of the {s['points_in_published_range']} "
        "points of the grid inside that range are on the seed's side. The seed's observation "
        f"lies {s['seed_observation']}.")
    return lines


def pole_direction_account(s: dict, runs: dict) -> list[str]:
    """Per limb of the sweep, then the published range against an overdamped wrist."""
    lines = []
    for limb, limb_summary in s["limbs"].items():
        lines += [" ".join(_limb_lines(limb, limb_summary, s)), ""]
    wrist = s["limbs"].get("wrist")
    pub = (wrist or {}).get("published") or {}
    edge = pub.get("damping_max_nms_rad")
    crit = ((wrist or {}).get("relaxed_critical") or {}).get("value_nms_rad")
    if edge is not None and crit is not None:
        if edge < crit:
            text = (f"The published range (BP up to {value_text(edge, 'N m s/rad')}) stops "
                    f"below critical damping (BP {value_text(crit, 'N m s/rad')}): no "
                    "published wrist is overdamped, so the testbed has no overdamped wrist "
                    "preset, and the seed's observation needs a wrist more damped than the "
                    "sources describe.")
        else:
            text = (f"The published range (BP up to {value_text(edge, 'N m s/rad')}) reaches "
                    f"critical damping (BP {value_text(crit, 'N m s/rad')}).")
        over = runs.get("fig1_wrist_overdamped") or {}
        bp = over.get("limb_damping_nms_rad")
        if bp is not None and str(over.get("status", "")).startswith("ok"):
            text += (f" The paper's overdamped wrist (run fig1_wrist_overdamped, BP "
                     f"{value_text(bp, 'N m s/rad')}) lies "
                     + ("outside" if bp > edge else "inside") + " the published range.")
        lines.append(text)
    while lines and not lines[-1]:
        lines.pop()
    return lines


#: run of ``testbed paper`` -> its section of ``results.md``
#: (:data:`experiments.document.Section`)
SECTIONS = {
    "pole_direction": (
        "Fig 1's direction over the passive damping, against the published range",
        "Over the passive damping BP of the splinted wrist and finger, which way does "
        "co-contraction move the dominant poles, at which BP does the relaxed pair become "
        "critically damped and the direction turn to the seed's, and on which side of the "
        "published wrist data does the seed's observation lie?", pole_direction_account,
        "pole_direction.png"),
}
