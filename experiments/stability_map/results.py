"""The stability maps' sections of ``results.md``
(:mod:`experiments.document`): the question, the discussion written from the run's
``summary.json``, and the figure."""

from __future__ import annotations

from experiments.framework.headline import value_text

__all__ = ["SECTIONS", "map_account"]

_v = value_text


def map_account(s: dict, runs: dict) -> list[str]:
    a, c = s["agreement"], s["counts"]
    lines = [f"{a['points'] - a['disagree']} of {a['points']} points agree with the linear "
             f"theory ({a['near_boundary']} of them within {a['boundary_margin'] * 100:g} % "
             f"of a critical value); {c['stable']} stable, {c['limit_cycle']} in a sustained limit "
             f"cycle, {c['diverged']} growing when the run ended."]
    for p in a.get("disagreeing_points", []):
        lines.append(f"Disagreeing: {s['x_param']} {_v(p['x'])}, {s['y_param']} {_v(p['y'])} "
                     f"({p['status'].replace('_', ' ')}, stiffness over critical "
                     f"{_v(p.get('stiffness_over_critical'))}).")
    return lines


#: run of ``testbed paper`` -> its section of ``results.md``
#: (:data:`experiments.document.Section`)
SECTIONS = {
    "stability_map": (
        "Stability map on the PHANToM",
        "Over the wrist's co-contraction and the virtual spring's stiffness, where does the "
        "PHANToM's servo loop buzz, simulated point by point and against the linearised "
        "sampled loop?", map_account, "stability_map.png"),
    "stability_map_1dof": (
        "Stability map of the 1-DOF wall",
        "Over the limb's stiffness and the wall's stiffness behind a pad, where does the 1-DOF "
        "wall buzz, simulated and in theory?", map_account, "stability_map.png"),
}
