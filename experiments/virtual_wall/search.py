"""The virtual wall in MuJoCo: one closed-loop run at a wall stiffness and its verdict, and
the bisection of the stiffness at which the simulation starts a sustained oscillation
(:mod:`experiments.virtual_wall.run`)."""

from __future__ import annotations

import math
import time

import numpy as np

from experiments.framework.progress import progress as _progress
from experiments.framework.trace import Trace
from experiments.scenes.wall_1dof import WallRun, simulate_wall
from experiments.virtual_wall.config import VirtualWallConfig

__all__ = ["search_critical_stiffness", "long_run", "limit_cycle_summary", "pair_trace"]


# --- the search ----------------------------------------------------------------------------


def search_critical_stiffness(config: VirtualWallConfig, k_start: float, *,
                              max_widenings: int = 8) -> dict:
    """Bisect the wall stiffness at which the simulation starts a sustained oscillation.

    Starts from ``[k_start / f, k_start * f]`` (``f = search_bracket``), widens by ``f`` until
    the lower end is stable and the upper unstable (at most ``max_widenings`` times each),
    then halves the bracket (geometrically) until it is ``search_tolerance`` wide.

    Returns
    -------
    dict
        ``k_crit_sim`` (the bracket's geometric centre; ``None`` if no bracket was found),
        ``bracket``, ``runs`` (each stiffness tried with its verdict and growth ratio),
        ``frequency_hz`` (of the unstable end), ``wall_time_s``.
    """
    config = config.resolved()
    model = config.model()
    f = config.search_bracket
    unit = "" if config.user_controller else " N/m"  # a user's keyword: its own units
    runs = []
    unstable_at: dict[float, object] = {}

    def unstable(k: float) -> bool:
        run = simulate_wall(config, k, config.duration_s, model=model)
        runs.append({"stiffness_n_m": k, "status": run.verdict.status,
                     "growth_ratio": run.verdict.growth_ratio,
                     "growth_rate_per_s": run.verdict.growth_rate_per_s,
                     "growth_rate_se_per_s": run.verdict.growth_rate_se_per_s,
                     "frequency_hz": run.verdict.frequency_hz, "wall_time_s": run.wall_time_s})
        if run.unstable:
            unstable_at[k] = run.verdict
        bar.update()
        return run.unstable

    with _progress("virtual-wall search", unit="run") as bar:
        start = time.perf_counter()
        lo, hi = k_start / f, k_start * f
        note = ""
        for _ in range(max_widenings):
            if not unstable(lo):
                break
            hi, lo = lo, lo / f
        else:
            note = f"unstable down to {lo:.4g}{unit}"
        if not note:
            for _ in range(max_widenings):
                if unstable(hi):
                    break
                lo, hi = hi, hi * f
            else:
                note = f"stable up to {hi:.4g}{unit}"
        if note:
            return {"k_crit_sim": None, "bracket": [lo, hi], "runs": runs, "frequency_hz": None,
                    "note": note, "wall_time_s": time.perf_counter() - start}
        while hi / lo - 1.0 > config.search_tolerance:
            mid = math.sqrt(lo * hi)
            if unstable(mid):
                hi = mid
            else:
                lo = mid
        return {"k_crit_sim": math.sqrt(lo * hi), "bracket": [lo, hi], "runs": runs,
                "frequency_hz": unstable_at[hi].frequency_hz, "note": "",
                "wall_time_s": time.perf_counter() - start}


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
