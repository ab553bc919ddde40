"""The virtual wall's figure and recording: position below and above ``k_crit``, the spectral
radius against the wall stiffness with the critical values and bounds, the sweep; the rerun
recording of the two runs (:mod:`experiments.virtual_wall.run`)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from experiments.analysis.sampled_theory import spectral_radius
from experiments.framework import recording
from experiments.framework.plots import save_figure
from experiments.scenes.wall_1dof import WallRun
from experiments.virtual_wall.config import VirtualWallConfig
from experiments.virtual_wall.search import pair_trace
from experiments.virtual_wall.theory import plant_matrices, radius_at

__all__ = ["wall_figure", "WALL_GROUPS", "log_wall_recording"]


def wall_figure(config: VirtualWallConfig, summary: dict, below: WallRun, above: WallRun,
                path: Path) -> Path:
    """Position below and above ``k_crit``; spectral radius against ``K`` with both critical
    values and the bounds; with a sweep, ``k_crit`` against limb stiffness."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sweep = summary.get("sweep")
    fig = plt.figure(figsize=(15 if sweep else 10.5, 5.0))
    grid = fig.add_gridspec(2, 3 if sweep else 2)
    axes = [fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[:, 1])]
    zoom = fig.add_subplot(grid[1, 0])
    if sweep:
        axes.append(fig.add_subplot(grid[:, 2]))
    ax = axes[0]
    t_end = above.record.time_s[-1] if above.record.time_s.size else 1.0
    f_cycle = above.verdict.frequency_hz
    cycles = f_cycle if np.isfinite(f_cycle) and f_cycle > 0 else 10.0
    span = min(8.0 / cycles, 0.5 * t_end)
    name, unit = ((config.controller_stiffness_key, "") if config.user_controller
                  else ("K", " N/m"))
    for run, label, colour in ((below, "below", "C0"), (above, "above", "C3")):
        r = run.record
        x_mm = _finite_or_nan(r.position[:, 0] * 1e3)
        for target in (ax, zoom):
            target.plot(r.time_s, x_mm, lw=0.7, color=colour,
                        label=f"{label}: {name} = {run.stiffness_n_m:.4g}{unit} "
                              f"({run.verdict.status})")
    for target in (ax, zoom):
        target.axhline(0.0, color="k", lw=0.8)
        target.grid(alpha=0.3)
        target.set_ylabel("position [mm]")
    if span > 0:
        zoom.set_xlim(t_end - span, t_end)
    zoom.set_xlabel("time [s] (last cycles; wall at 0, inside > 0)")
    ax.legend(fontsize=7, loc="upper right")

    ax = axes[1]
    k_t, k_s = summary["k_crit_theory"], summary["k_crit_sim"]
    centre = next(k for k in (k_t, k_s, below.stiffness_n_m, above.stiffness_n_m, 1.0)
                  if _positive(k))
    ks = np.geomspace(centre / 20.0, centre * 4.0, 240)
    plant = plant_matrices(config)
    rho = _finite_or_nan(spectral_radius(config.loop(), ks) if not config.user_controller
                         else [_radius(config, k, plant) for k in ks])
    ax.semilogx(ks, rho, color="k", lw=1.2)
    ax.axhline(1.0, color="0.5", lw=0.8, ls=":")
    if _positive(k_t):
        ax.axvline(k_t, color="C2", lw=1.2, label=f"k_crit theory {k_t:.4g}{unit}")
    if _positive(k_s):
        ax.axvline(k_s, color="C3", lw=1.2, ls="--", label=f"k_crit sim {k_s:.4g}{unit}")
    bounds = summary["bounds"]  # the built-in wall's only (a user's controller: a note)
    if _positive(bounds.get("passivity_n_m")):
        ax.axvline(bounds["passivity_n_m"], color="C0", lw=1, ls="-.",
                   label=f"passivity (Colgate-Schenkel) {bounds['passivity_n_m']:.4g}")
    if _positive(bounds.get("gil_hulin_n_m")):
        ax.axvline(bounds["gil_hulin_n_m"], color="C1", lw=1, ls=":",
                   label=f"Gil/Hulin estimate {bounds['gil_hulin_n_m']:.4g}")
    ax.set_xlabel(f"controller.{config.controller_stiffness_key} (its law linearised at "
                  f"the equilibrium)" if config.user_controller else "wall stiffness K [N/m]")
    ax.set_ylabel("spectral radius of the sampled loop")
    if np.nanmin(rho, initial=np.inf) < 1.0:       # else the whole curve lies above 1.05
        ax.set_ylim(top=min(1.05, ax.get_ylim()[1]))
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="lower left")
    ax.grid(alpha=0.3, which="both")

    if sweep:
        ax = axes[2]
        curve = sweep["theory_curve"]
        ax.loglog(curve["limb_stiffness_n_m"], _positive_or_nan(curve["k_crit_theory"]),
                  color="k", lw=1.2, label="theory (spectral radius = 1)")
        pts = sweep["points"]
        kl = [p["limb_stiffness_n_m"] for p in pts]
        ax.plot(kl, _positive_or_nan([p["k_crit_sim"] for p in pts]), "o",
                color="C3", label="MuJoCo onset")
        if sweep["stiff_limb_limit_n_m"]:
            ax.axhline(sweep["stiff_limb_limit_n_m"], color="C1", ls=":", lw=1,
                       label="2 (b + b_pad) / T")
        ax.set_xlabel("limb stiffness [N/m]")
        ax.set_ylabel(f"critical controller.{config.controller_stiffness_key}"
                      if config.user_controller else "critical wall stiffness [N/m]")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3, which="both")
    wall = (f"controller={config.controller}" if config.user_controller
            else f"B={config.wall_damping_ns_m:g} N s/m")
    fig.suptitle(
        f"Virtual wall, {config.coupling} coupling: m={config.device_mass_kg:g} kg, "
        f"b={config.device_damping_ns_m:g} N s/m, {wall}, "
        f"T={config.period_s * 1e3:g} ms, d={config.delay_samples}", fontsize=10)
    return save_figure(fig, path)


def _radius(config: VirtualWallConfig, value: float, plant: tuple) -> float:
    """The linearised loop's spectral radius at a user's ``value`` (nan where its law has no
    equilibrium)."""
    try:
        return radius_at(config, value, plant)[0]
    except ValueError:
        return math.nan


def _positive(value) -> bool:
    """A finite number > 0 (a stiffness a log axis can show)."""
    return value is not None and math.isfinite(value) and value > 0


def _finite_or_nan(values) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    return np.where(np.isfinite(values), values, np.nan)


def _positive_or_nan(values) -> np.ndarray:
    return np.array([v if _positive(v) else np.nan for v in values], dtype=float)


WALL_GROUPS = {"position": ["position_below", "position_above"],
               "force": ["force_below", "force_above"],
               "velocity": ["velocity_below", "velocity_above"],
               "encoder": ["measured_below", "measured_above"]}


def log_wall_recording(config: VirtualWallConfig, model, below: WallRun, above: WallRun,
                       path: Path, *, spawn: bool = False) -> None:
    """The below and above runs as time series, and the slider of the above run in 3D."""
    from experiments.framework import rerun_log

    rec = recording.open_recording(path, recording_name="virtual-wall", spawn=spawn)
    rec.send_blueprint(rerun_log.blueprint(WALL_GROUPS))
    rerun_log.log_trace(rec, pair_trace(below, above), groups=WALL_GROUPS)
    rerun_log.log_mujoco_scene(rec, model, above.record.time_s, above.record.qpos,
                               rate_hz=config.scene_rate_hz)
    rec.flush()
