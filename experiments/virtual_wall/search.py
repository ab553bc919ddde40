"""The virtual wall in MuJoCo: one closed-loop run at a wall stiffness and its verdict, and
the bisection of the stiffness at which the simulation starts a sustained oscillation
(:mod:`experiments.virtual_wall.run`)."""

from __future__ import annotations

import numpy as np

from experiments.framework.trace import Trace
from experiments.scenes.wall_1dof import WallRun, simulate_wall
from experiments.virtual_wall.config import VirtualWallConfig

__all__ = ["long_run", "limit_cycle_summary", "pair_trace"]


# --- the search ----------------------------------------------------------------------------


def limit_cycle_summary(run: WallRun) -> dict:
    v = run.verdict.as_dict()
    return {"wall_stiffness_n_m": run.stiffness_n_m, "status": v["status"],
            "amplitude_m": v["amplitude"], "frequency_hz": v["frequency_hz"],
            "growth_ratio": v["growth_ratio"], "growth_rate_per_s": v["growth_rate_per_s"],
            "growth_rate_se_per_s": v["growth_rate_se_per_s"], "cause": v["cause"],
            "wall_time_s": run.wall_time_s}


def long_run(config: VirtualWallConfig, k: float, model) -> WallRun:
    d = config.limit_cycle_duration_s
    return simulate_wall(config, k, d, window=(0.6 * d, d - config.period_s),
                         rate_tolerance_per_s=0.05, model=model)


def pair_trace(below: WallRun, above: WallRun) -> Trace:
    """The below and above runs on one time base (a run cut short is padded with nan)."""
    runs = {"_below": below, "_above": above}
    longest = max(runs.values(), key=lambda r: r.record.time_s.size)
    out = Trace(longest.record.time_s)
    for suffix, run in runs.items():
        tr = run.trace(suffix)
        for name in tr.names:
            values = np.full(out.time_s.size, np.nan)
            values[: tr.time_s.size] = tr[name]
            out.add(name, values, tr.units[name], tr.descriptions[name])
    return out
