"""The discussion of ``results.md``'s adaptive-compliance sections, from their summaries.

Every number is formatted from the run's own ``summary.json``
(:mod:`experiments.adaptive_compliance.run`); which strategies entered a limit cycle and
which stayed out, the most transparent of those that stayed out, and whether the online
estimate followed the co-contraction are read off its ``strategies`` table, not written in.
"""

from __future__ import annotations

from experiments.framework.headline import value_text

__all__ = ["SECTIONS", "adaptive_account"]

_v = value_text


def _cycle(row: dict) -> str:
    return (f"{row['strategy']} ({_v(row['time_in_cycle_s'], 's')} in a cycle, largest "
            f"{_v(1e3 * row['largest_cycle_amplitude_rad'], 'mrad')})")


def _out(row: dict) -> str:
    mean = row["transparency_mean"]
    at = "" if mean is None else f" at K/K_lin {_v(mean)} on average"
    k, b = row.get("rendered_stiffness_nm_rad"), row.get("rendered_damping_nms_rad")
    if k is not None:
        at += f" (rendering {_v(k, 'N m/rad')}" + ("" if b is None else
                                                    f" and {_v(b, 'N m s/rad')}") + ")"
    judged = row["windows_judged"]
    total = judged + row["windows_not_judged"]
    return f"{row['strategy']}{at}" + ("" if judged == total else
                                       f" ({judged} of {total} windows judged)")


def _estimate(row: dict) -> list[str]:
    fraction = row.get("estimate_confident_fraction")
    if fraction is None:
        return []
    if fraction == 0.0:
        return [f"The online estimate of the {row['strategy']} wall was never confident: it "
                f"stayed at {_v(row['commanded_stiffness_end_nm_rad'], 'N m/rad')} and does not "
                f"schedule on this device."]
    lo, hi = row["estimate_relaxed_median_nm_rad"], row["estimate_max_level_median_nm_rad"]
    b_lo, b_hi = row["boundary_relaxed_nm_rad"], row["boundary_max_level_nm_rad"]
    text = (f"The online estimate was confident {_v(100 * fraction, '%')} of the run, its "
            f"median error against the boundary "
            f"{_v(100 * row['estimate_boundary_error_median'], '%')}")
    if None not in (lo, hi, b_lo, b_hi):
        follows = abs(hi - lo) >= 0.5 * abs(b_hi - b_lo)
        text += (f"; it reads {_v(lo, 'N m/rad')} relaxed and {_v(hi, 'N m/rad')} at the top "
                 f"where the boundary is {_v(b_lo, 'N m/rad')} and {_v(b_hi, 'N m/rad')}: it "
                 + ("follows the co-contraction" if follows else
                    "does not follow the co-contraction"))
    return [text + "."]


def adaptive_account(s: dict, runs: dict) -> list[str]:
    """Which strategies entered a limit cycle, which stayed out and at what transparency, and
    what the online estimate did."""
    rows = {r["strategy"]: r for r in s["strategies"]}
    ok = [rows[n] for n in s["ranking"] if rows[n]["status"] == "ok"]
    cycled = [r for r in ok if r["limit_cycle"]]
    out = [r for r in ok if not r["limit_cycle"] and r["windows_judged"]]
    lines = []
    bounds = [p["linear_boundary_nm_rad"] for p in s["theory"]]
    lines.append(f"The {s['limb']} on the {s['device']} device: the wall of "
                 f"{_v(s['stiffness_nm_rad'], 'N m/rad')} against a linear boundary of "
                 f"{_v(bounds[0], 'N m/rad')} relaxed and {_v(bounds[-1], 'N m/rad')} fully "
                 f"co-contracted. " + ("Entered a limit cycle: " + "; ".join(map(_cycle, cycled))
                                       if cycled else "No strategy entered a limit cycle")
                 + ". " + ("Stayed out: " + "; ".join(map(_out, out)) if out
                           else "None was judged to stay out") + ".")
    best = max(out, key=lambda r: r["transparency_mean"] or 0.0, default=None)
    if best is not None and best["transparency_mean"] is not None:
        lines.append(f"Of those that stayed out, {best['strategy']} rendered the stiffest "
                     f"wall (K/K_lin {_v(best['transparency_mean'])} on average, task error "
                     f"{_v(best['task_error_rms_nm'], 'N m')} RMS).")
    if s.get("task") == "target":
        lines.append("Following the moving target: " + "; ".join(
            f"{r['strategy']} {_v(1e3 * r['target_error_rms_rad'], 'mrad')} RMS" for r in ok
            if r.get("target_error_rms_rad") is not None) + ".")
    not_ok = [n for n in s["ranking"] if rows[n]["status"] != "ok"]
    if not_ok:
        lines.append(f"Diverged: {', '.join(not_ok)}.")
    for row in ok:
        lines += _estimate(row)
    return lines


#: run of ``testbed paper`` -> its section of ``results.md``
#: (:data:`experiments.document.Section`)
SECTIONS = {
    "adaptive_finger": (
        "Keeping the wall stable as the finger co-contracts: five strategies",
        "While the person's co-contraction ramps from relaxed to maximal and back under a "
        "virtual wall, which strategy (fixed gains, the passivity observer/controller, an "
        "energy tank, the wall scheduled on an online estimate, and the fixed wall with the "
        "damping the passivity controller rendered) stays out of a limit cycle, and how much "
        "of the stable stiffness does each render, fitted from its trace?", adaptive_account,
        "adaptive_compliance.png"),
    "adaptive_wrist": (
        "Keeping the wall stable as the wrist co-contracts",
        "The same comparison on the wrist, whose boundary lies below the task's stiffness at "
        "every level.", adaptive_account, "adaptive_compliance.png"),
    "adaptive_finger_target": (
        "Following a slowly moving target while the finger co-contracts",
        "The same comparison with the wall's surface moving slowly: which strategy keeps the "
        "limb following it without a limit cycle?", adaptive_account,
        "adaptive_compliance.png"),
    "adaptive_finger_realistic": (
        "The finger's comparison on the realistic device",
        "Do the strategies keep their verdicts with the PHANToM's joint friction and "
        "4096-count encoders, and does the online estimate still work?", adaptive_account,
        "adaptive_compliance.png"),
    "adaptive_wrist_realistic": (
        "The wrist's comparison on the realistic device",
        "The same on the wrist.", adaptive_account, "adaptive_compliance.png"),
}
