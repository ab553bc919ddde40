"""How far can the describing functions' onset be trusted?

``testbed run df-accuracy`` runs, for every scenario of a grid (``limbs`` x ``devices`` x the
limb's spring stiffnesses ``stiffness_<limb>_nm_rad`` x start amplitudes ``offsets_rad``;
24 by default), the onset experiment's two onsets of the co-contraction at which the servo
loop starts to oscillate (:mod:`experiments.onset`; no figures, no recording):

simulated
    a coarse sweep of ``points`` levels over [0, 1], each level settled and run closed-loop
    for ``duration_s`` from ``q1`` displaced by the scenario's start amplitude
    (:func:`experiments.onset.run.simulate_level`), then bisection of the first unstable
    interval's lower end to ``tolerance`` (:func:`experiments.df_accuracy.accuracy.
    first_onset`);
describing functions
    :func:`experiments.analysis.device_describing.device_onset` of the device variant
    (friction, encoder and motor limit together) on the independent loop, for a start of that
    amplitude, to ``df_tolerance``.

Each has a status of :func:`experiments.framework.intervals.onset_of` (``onset``,
``unstable_at_lowest``, ``stable``). The summary gives per scenario both onsets, the error
``df - sim`` and whether the describing functions' onset is on the unsafe side of the
simulation (above its bracket's unstable end), and the distribution over the grid
(:mod:`experiments.df_accuracy.accuracy`). The scenarios run as parallel jobs of
:func:`experiments.framework.sweep.run_jobs` (one scenario each, checkpointed).

Device variants (:data:`experiments.df_accuracy.config.DEVICE_VARIANTS`): by default the
realistic PHANToM and the same with its Coulomb friction doubled. Friction, not the ideal
device, is the second: friction is what makes the onset depend on the start's amplitude and
what the describing functions are there to predict; on the ideal device they reduce to the
linear theory (``devices=ideal`` measures that model's error instead).

Files: ``summary.json``, ``df_accuracy.png`` (the error per scenario, grouped by limb and
device, the unsafe side shaded, scenarios without an onset marked).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from experiments.analysis.device_describing import device_onset
from experiments.df_accuracy.accuracy import compare, distribution, first_onset
from experiments.df_accuracy.config import DfAccuracyConfig
from experiments.df_accuracy.figure import df_accuracy_figure
from experiments.framework.headline import Row
from experiments.framework.sweep import Checkpoints, checkpoint_key, run_jobs
from experiments.scenes.phantom_device import device_of, loop_model, nonlinearities
from experiments.scenes.phantom_loop import simulate_level

__all__ = ["DfAccuracyConfig", "run_df_accuracy", "scenario_label", "scenario_job",
           "headline"]


def scenario_label(scenario: dict) -> str:
    return (f"{scenario['limb']} {scenario['device']} K={scenario['stiffness_nm_rad']:g} "
            f"A={scenario['offset_rad']:g}")


def simulated_onset(cfg, model, levels, tolerance: float) -> tuple[dict, list[dict]]:
    """The simulated onset of one scenario's run config ``cfg`` and its runs."""
    runs = []

    def unstable(x: float) -> bool:
        r = simulate_level(cfg, model, x)
        runs.append({k: r[k] for k in ("level", "status", "unstable", "amplitude_end_rad",
                                       "growth_rate_per_s", "saturated_ticks")})
        return r["unstable"]

    coarse = [unstable(x) for x in levels]
    return first_onset(levels, coarse, unstable, tolerance), runs


def scenario_job(job) -> tuple[dict, None]:
    """One scenario (in a worker): the simulated and the describing functions' onsets."""
    config, scenario = job
    cfg = config.onset_config(scenario)
    model = cfg.model()
    levels = [float(x) for x in np.linspace(0.0, 1.0, config.points)]
    t0 = time.perf_counter()
    sim, runs = simulated_onset(cfg, model, levels, config.tolerance)
    sim_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    device = device_of(cfg, model)
    df = device_onset(loop_model(cfg), cfg.limb, nonlinearities(device), cfg.offset_rad,
                      tolerance=config.df_tolerance)
    df_s = time.perf_counter() - t0
    return {**scenario, "label": scenario_label(scenario), **compare(sim, df),
            "reason_sim": sim["reason"], "reason_df": df["reason"],
            "intervals_sim": sim["intervals"], "intervals_df": df["intervals"],
            "friction_nm": device["joint_friction_nm"],
            "encoder_resolution_rad": device["encoder_resolution_rad"],
            "runs": runs, "wall_time_s": {"simulation": sim_s, "describing": df_s}}, None


def store_key(config) -> str:
    """The key of the scenarios' checkpoints: the config but the run-only fields
    (:func:`experiments.framework.sweep.checkpoint_key`)."""
    return checkpoint_key("df-accuracy", config)


def run_df_accuracy(config: DfAccuracyConfig, folder: Path, *, spawn: bool = False,
                    checkpoint_dir: Path | None = None) -> dict:
    """Every scenario (parallel jobs, checkpointed under ``checkpoint_dir``), the
    distribution, the figure, the summary."""
    start = time.perf_counter()
    folder = Path(folder)
    scenarios = config.scenarios()
    results = run_jobs(scenario_job, [(config, s) for s in scenarios],
                       [f"scenario_{i:03d}" for i in range(len(scenarios))],
                       workers=config.workers, desc="df-accuracy scenarios",
                       checkpoints=None if checkpoint_dir is None
                       else Checkpoints(checkpoint_dir, store_key(config)))
    rows = [r for r, _ in results]
    dist = distribution(rows)
    df_accuracy_figure(rows, dist, folder / "df_accuracy.png")
    runs = sum(len(r["runs"]) for r in rows)
    return {
        "status": "ok" if dist["count"] else "no_onsets",
        "distribution": dist,
        "scenarios": rows,
        "grid": {"limbs": list(config.limbs), "devices": list(config.devices),
                 "stiffness_nm_rad": {limb: list(config.stiffnesses(limb))
                                      for limb in config.limbs},
                 "offsets_rad": list(config.offsets_rad)},
        "simulated_runs": runs,
        "figure": "df_accuracy.png",
        "wall_time_s": time.perf_counter() - start,
    }


def _co(value) -> str:
    return "-" if value is None else f"{value:+.3f}"


def headline(summary: dict) -> list[Row]:
    """The error's distribution, the unsafe side and the scenarios without an onset."""
    d = summary["distribution"]
    no = d["no_onset"]
    rows: list[Row] = [
        ("scenarios (both with an onset)", f"{d['scenarios']} ({d['count']}; "
         f"{d['both_at_lowest']} both unstable at the lowest level)", ""),
        ("error df - sim: median [quartiles]",
         f"{_co(d['median'])} [{_co(d['q1'])}, {_co(d['q3'])}]", "co-contraction"),
        ("error df - sim: min, max", f"{_co(d['min'])}, {_co(d['max'])}", "co-contraction"),
        ("on the unsafe side (df above the simulation)",
         f"{d['unsafe']} of {d['scenarios']}"
         + (f" ({100 * d['unsafe_fraction']:.0f} %; {d['unsafe']} of {d['sim_onsets']} with "
            f"a simulated onset)" if d["scenarios"] else ""), ""),
        ("largest unsafe error", _co(d["largest_unsafe_error"])
         + (f" ({d['unsafe_without_df_onset']} more with no df onset at all)"
            if d["unsafe_without_df_onset"] else ""), "co-contraction"),
        ("no onset: simulation only, df only, both",
         f"{len(no['simulation'])}, {len(no['describing functions'])}, {len(no['both'])}", ""),
        ("simulated sweeps with more than one unstable interval",
         len(d.get("several_sim_intervals", ())), ""),
        ("simulated runs", summary["simulated_runs"], ""),
        ("wall time", summary["wall_time_s"], "s"),
    ]
    return rows
