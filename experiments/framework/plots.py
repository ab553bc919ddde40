"""Figures of the experiments (matplotlib, written as PNG without a display)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["save_figure", "elbow_figure", "integrator_study_figure", "limb_stiffness_figure"]

def save_figure(fig, path: Path, *, dpi: int = 110) -> Path:
    """Lay out, write as PNG and close ``fig`` (figures are never kept open)."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


_VERDICT_COLOUR = {"stable": "#e8f3e8", "limit_cycle": "#fbe3c8", "diverged": "#f6c9c9",
                   "unknown": "#eeeeee"}


def elbow_figure(run, phases: list[dict], path: Path) -> Path:
    """Fig 3 / Fig 4 of the seed: torque, angle, activation and muscle forces against time.

    Each phase is shaded by its verdict (green stable, orange limit cycle, red growing
    oscillation or diverged).
    """
    tr, cfg = run.trace, run.config
    t = tr.time_s
    fig, axes = plt.subplots(4, 1, figsize=(9, 8.5), sharex=True)
    panels = [
        ("applied torque [N m]", [("applied_torque", "applied")]),
        ("elbow angle [rad]", [("angle", "angle")]),
        ("activation", [("excitation", "co-contraction command"),
                        ("flexor_activation", "flexor"), ("extensor_activation", "extensor")]),
        ("muscle force [N]", [("flexor_force", "flexor"), ("extensor_force", "extensor")]),
    ]
    for ax, (label, series) in zip(axes, panels, strict=True):
        for name, legend in series:
            style = "--" if name == "excitation" else "-"
            ax.plot(t, tr[name], style, lw=0.9, label=legend)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        if len(series) > 1:
            ax.legend(loc="upper left", fontsize=8, ncols=len(series))
        for ph in phases:
            ax.axvspan(ph["start_s"], ph["stop_s"], color=_VERDICT_COLOUR[ph["verdict"]],
                       zorder=-1)
    for ph in phases:
        verdict = ph["verdict"].replace("_", " ")
        if verdict == "diverged" and run.status == "ok":
            verdict = "growing oscillation"
        text = f"u={ph['cocontraction']:g}: {verdict}"
        channels = (ph.get("limit_cycle") or {}).values()
        lc = next((c for c in channels if c["status"] == ph["verdict"]), {})
        if lc.get("frequency_hz"):
            text += f" at {lc['frequency_hz']:.1f} Hz"
        if "effective_stiffness_nm_rad" in ph:
            text += f"\nk={ph['effective_stiffness_nm_rad']:.2f} N m/rad"
        axes[1].text(0.5 * (ph["start_s"] + ph["stop_s"]), 0.97, text, ha="center", va="top",
                     fontsize=8, transform=axes[1].get_xaxis_transform())
    if run.status == "diverged":
        for ax in axes:
            ax.axvline(run.diverged_at_s, color="r", lw=1)
    axes[-1].set_xlabel("time [s]")
    axes[-1].set_xlim(0, cfg.protocol().duration_s)
    fig.suptitle(f"Elbow under co-contraction: {cfg.tendon} tendon, {cfg.eccentric} eccentric, "
                 f"{cfg.integrator} h={cfg.timestep_s * 1e3:g} ms ({cfg.act_update} act), "
                 f"F_max={cfg.muscle_strength_n:g} N", fontsize=10)
    return save_figure(fig, path)


def integrator_study_figure(rows: list[dict], path: Path) -> Path:
    """Error against timestep per method, one panel per tendon, verdict of the last phase."""
    tendons = sorted({r["tendon"] for r in rows})
    fig, axes = plt.subplots(1, len(tendons), figsize=(5.2 * len(tendons), 4.4), squeeze=False)
    markers = {"stable": "o", "limit_cycle": "s", "diverged": "x", "unknown": "."}
    for ax, tendon in zip(axes[0], tendons, strict=True):
        methods = sorted({r["method"] for r in rows if r["tendon"] == tendon})
        for method in methods:
            sel = sorted((r for r in rows if r["tendon"] == tendon and r["method"] == method),
                         key=lambda r: r["timestep_s"])
            h = np.array([r["timestep_s"] for r in sel]) * 1e3
            err = np.array([r["max_angle_error_rad"] if r["max_angle_error_rad"] is not None
                            else np.nan for r in sel], dtype=float)
            line, = ax.loglog(h, err, lw=1, label=method)
            for hi, ei, r in zip(h, err, sel, strict=True):
                y = ei if np.isfinite(ei) else ax.get_ylim()[1]
                ax.plot(hi, y, markers[r["last_phase_verdict"]], color=line.get_color(), ms=6,
                        mfc="none" if r["last_phase_verdict"] == "stable" else line.get_color())
        ax.set_title(f"{tendon} tendon")
        ax.set_xlabel("timestep [ms]")
        ax.set_ylabel("max |angle - reference| [rad]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.suptitle("Integrator study: o stable, filled square limit cycle, x diverged "
                 "(verdict of the highest co-contraction phase)", fontsize=9)
    return save_figure(fig, path)


def limb_stiffness_figure(config, rows: list[dict], literature: dict, path: Path) -> Path:
    """K and B against co-contraction, one line per mechanism set: identified (markers) and
    linearised (dashed); the literature's ranges shaded. The finger is shown at the fingertip
    (joint values / L^2, L the MCP-to-tip distance)."""
    from humanarm.limbs import LIMBS

    finger = config.limb == "finger"
    scale = 1.0 / LIMBS["finger"].contact_m ** 2 if finger else 1.0
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    labels = list(dict.fromkeys(r["mechanisms"] for r in rows))
    for i, label in enumerate(labels):
        sel = sorted((r for r in rows if r["mechanisms"] == label),
                     key=lambda r: r["cocontraction"])
        c = np.array([r["cocontraction"] for r in sel])
        colour = f"C{i}"
        for ax, key in zip(axes, ("stiffness_nm_rad", "damping_nms_rad"), strict=True):
            lin = np.array([r["linear"][key] for r in sel]) * scale
            ident = np.array([r["identified"][key] if r["identified"] else np.nan
                              for r in sel]) * scale
            ax.plot(c, lin, "--", color=colour, lw=1)
            ax.plot(c, ident, "o-", color=colour, lw=1.2, ms=5, label=label)
    if finger:
        axes[0].axhspan(*literature["tip_stiffness_n_m"], color="0.9", zorder=-1,
                        label="Hajian and Howe 1997")
        axes[1].axhspan(*literature["tip_damping_ns_m"], color="0.9", zorder=-1)
        axes[0].set_ylabel("fingertip stiffness [N/m]")
        axes[1].set_ylabel("fingertip damping [N s/m]")
    else:
        axes[0].axhspan(*literature["relaxed_stiffness_nm_rad"], color="#dfeedf", zorder=-1,
                        label="relaxed (literature)")
        axes[0].axhspan(*literature["cocontracted_stiffness_nm_rad"], color="#eeeeee",
                        zorder=-2, label="co-contracted (literature)")
        axes[0].set_ylabel("stiffness K [N m/rad]")
        axes[1].set_ylabel("damping B [N m s/rad]")
    for ax in axes:
        ax.set_xlabel("co-contraction (torque-balanced, 1 = weaker group at full)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    lo, hi = config.band
    fig.suptitle(f"{config.limb}: K, B from T = J th'' + B th' + K th over {lo:g}-{hi:g} Hz "
                 "(o: identified in MuJoCo, dashed: linearised equations)", fontsize=9)
    return save_figure(fig, path)
