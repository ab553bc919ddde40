"""Trace, figure and Rerun recording of :mod:`experiments.adaptive_compliance.run`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from experiments.adaptive_compliance.scoring import boundary_at
from experiments.framework import recording
from experiments.framework.plots import save_figure
from experiments.framework.trace import Trace

__all__ = ["trace_of", "envelope", "figure", "log_recording"]


def trace_of(config, runs: list[dict], theory: list[dict]) -> Trace:
    """Per tick: co-contraction (interpolated from the records every ``chunk_s``), the linear
    boundary, and per strategy ``q1``, torque, rendered stiffness and estimated boundary (NaN
    after a divergence or where not estimated), and for a strategy that estimates its
    uncertainty (the relative standard deviation the dither starts on)."""
    n = max(r["time_s"].size for r in runs)
    time_s = next(r["time_s"] for r in runs if r["time_s"].size == n)
    out = Trace(time_s)
    level = np.interp(time_s, runs[0]["chunk_time_s"], runs[0]["chunk_level"])
    out.add("level", level, "", "co-contraction")
    out.add("boundary", boundary_at(theory, level), "N m/rad", "linear boundary K_lin")
    for r in runs:
        name = r["strategy"]
        for key, unit, what in (("q1_rad", "rad", "q1 from the operating point"),
                                ("torque_nm", "N m", "motor torque at q1")):
            values = np.full(n, np.nan)
            values[:r["time_s"].size] = r[key]
            out.add(f"{key.split('_')[0]}_{name}", values, unit, f"{what} ({name})")
        for j, key, unit, what in ((0, "stiffness", "N m/rad", "rendered stiffness"),
                                   (1, "estimate", "N m/rad", "estimated boundary"),
                                   (4, "uncertainty", "", "relative std of the estimate's "
                                                          "b_1")):
            if j == 4 and not np.isfinite(r["law"][:, j]).any():
                continue
            values = np.interp(time_s, r["chunk_time_s"], r["law"][:, j])
            values[(time_s > r["chunk_time_s"][-1]) | ~np.isfinite(values)] = np.nan
            out.add(f"{key}_{name}", values, unit, f"{what} ({name})")
    return out


def envelope(t: np.ndarray, q1: np.ndarray, window_s: float) -> np.ndarray:
    """RMS of ``q1`` above 5 Hz over a sliding window (rad), for the figure."""
    from scipy.signal import butter, sosfilt

    if t.size < 50:
        return np.zeros_like(q1)
    sos = butter(4, 5.0, "highpass", fs=1.0 / (t[1] - t[0]), output="sos")
    h = sosfilt(sos, q1 - q1[0])
    n = max(1, int(round(window_s / (t[1] - t[0]))))
    return np.sqrt(np.convolve(h * h, np.ones(n) / n, mode="same"))


def figure(config, runs: list[dict], rows: list[dict], theory: list[dict], path: Path) -> Path:
    """One row per strategy: co-contraction, estimated boundary vs truth, rendered stiffness
    vs the boundary, the oscillation's envelope."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(runs), 4, figsize=(15, 2.3 * len(runs) + 0.8), squeeze=False,
                             sharex=True)
    for ax_row, run, row in zip(axes, runs, rows, strict=True):
        ct = run["chunk_time_s"]
        level = run["chunk_level"]
        boundary = boundary_at(theory, level)
        ax_row[0].plot(ct, level, color="k")
        ax_row[0].set_ylabel(run["strategy"], fontsize=10)
        ax_row[0].set_ylim(-0.05, 1.05)
        ax_row[1].plot(ct, boundary, color="k", lw=1, label="truth K_lin (linearised)")
        if np.isfinite(run["law"][:, 1]).any():
            ax_row[1].plot(ct, run["law"][:, 1], color="C1", lw=1, label="estimated K_c")
            ax_row[1].set_title(f"confident {100 * row['estimate_confident_fraction']:.0f} %",
                                fontsize=8)
        else:
            text = ("never estimated" if row["estimate_confident_fraction"] is not None
                    else "does not estimate")
            ax_row[1].text(0.5, 0.5, text, transform=ax_row[1].transAxes, ha="center",
                           color="0.4")
        ax_row[2].plot(ct, boundary, color="C2", lw=4, alpha=0.4, label="boundary K_lin")
        ax_row[2].plot(ct, run["law"][:, 0], color="C0", lw=1.2, label="rendered K")
        ax_row[2].axhline(config.stiffness_nm_rad, color="0.5", ls=":", label="task K")
        mean = row["transparency_mean"]
        ax_row[2].set_title("K/K_lin: no finite boundary" if mean is None
                            else f"K/K_lin mean {mean:.2f}", fontsize=8)
        env = envelope(run["time_s"], run["q1_rad"], 0.1)
        ax_row[3].semilogy(run["time_s"], np.maximum(env, 1e-7), color="C3", lw=0.8)
        for w in row["windows"]:
            if w["in_cycle"]:
                ax_row[3].axvspan(w["start_s"], w["stop_s"], color="C3", alpha=0.08, lw=0)
        ax_row[3].axhline(config.cycle_min_amplitude_rad, color="0.5", ls=":")
        judged = ("" if not row["windows_not_judged"] else
                  f", {row['windows_not_judged']} windows not judged (own dither)")
        ax_row[3].set_title(f"{row['time_in_cycle_s']:.2f} s in a cycle{judged}", fontsize=8)
        for ax in ax_row:
            ax.grid(alpha=0.3)
    titles = ("co-contraction", "boundary at q1 [N m/rad]: estimate vs truth",
              "rendered stiffness vs boundary [N m/rad]", "q1 envelope above 5 Hz [rad]")
    for ax, title in zip(axes[0], titles, strict=True):
        ax.set_title(title + ("\n" + ax.get_title() if ax.get_title() else ""), fontsize=9)
    axes[0][1].legend(fontsize=7)
    axes[0][2].legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(f"{config.limb} behind the pad, {config.device} device, wall K = "
                 f"{config.stiffness_nm_rad:g} N m/rad", fontsize=10)
    return save_figure(fig, path)


def log_recording(trace: Trace, path: Path, *, spawn: bool = False) -> None:
    """The trace as Rerun time series, one plot per quantity."""
    from experiments.framework import rerun_log

    groups = {key: [n for n in trace.names if n.startswith(key + "_")]
              for key in ("q1", "torque", "stiffness", "estimate", "uncertainty")}
    groups["stiffness"].append("boundary")
    groups["level"] = ["level"]
    rec = recording.open_recording(path, recording_name="adaptive-compliance", spawn=spawn)
    rec.send_blueprint(rerun_log.blueprint(groups, scene_root=None))
    rerun_log.log_trace(rec, trace, groups=groups)
    rec.flush()
