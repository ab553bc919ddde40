"""The virtual wall's section of ``results.md``
(:mod:`experiments.document`): the question, the discussion written from the run's
``summary.json``, and the figure."""

from __future__ import annotations

from experiments.framework.headline import value_text

__all__ = ["SECTIONS", "wall_account"]

_v = value_text


def wall_account(s: dict, runs: dict) -> list[str]:
    lines = [f"The simulated onset stiffness is {_v(s['k_crit_sim'], 'N/m')} against the exact "
             f"sampled-data theory's {_v(s['k_crit_theory'], 'N/m')} (ratio "
             f"{_v(s['ratio'])}); onset frequency {_v(s['frequency_sim_hz'], 'Hz')} simulated, "
             f"{_v(s['frequency_theory_hz'], 'Hz')} in theory."]
    bounds = s.get("bounds") or {}
    if bounds.get("passivity_n_m") is not None:
        lines.append(f"The Colgate-Schenkel passivity bound is "
                     f"{_v(bounds['passivity_n_m'], 'N/m')}.")
    points = [p for p in (s.get("sweep") or {}).get("points", [])
              if p.get("k_crit_sim") is not None]
    if len(points) >= 3:
        peak = max(points, key=lambda p: p["k_crit_sim"])
        first, last = points[0], points[-1]
        lines.append(
            f"Behind the pad, stiffening the limb from {_v(first['limb_stiffness_n_m'], 'N/m')}"
            f" to {_v(peak['limb_stiffness_n_m'], 'N/m')} moves the simulated critical wall "
            f"stiffness from {_v(first['k_crit_sim'], 'N/m')} to "
            f"{_v(peak['k_crit_sim'], 'N/m')}; at {_v(last['limb_stiffness_n_m'], 'N/m')} it "
            f"is {_v(last['k_crit_sim'], 'N/m')}.")
        if peak is not first and last["k_crit_sim"] < peak["k_crit_sim"]:
            lines.append("The rise then fall is how co-contraction can push an interface into "
                         "a limit cycle: once the limb is much stiffer than the pad it acts as "
                         "ground and its damping is hidden behind the pad, so a wall tuned "
                         "stable against the relaxed limb can buzz when the limb stiffens.")
    return lines


#: run of ``testbed paper`` -> its section of ``results.md``
#: (:data:`experiments.document.Section`)
SECTIONS = {
    "virtual_wall": (
        "A virtual wall on a 1-DOF device: when does it start to buzz?",
        "At what wall stiffness does a sampled-data wall holding a limb through a pad start a "
        "sustained oscillation, against the exact theory, and how does that depend on the "
        "limb's stiffness?", wall_account, "virtual_wall.png"),
}
