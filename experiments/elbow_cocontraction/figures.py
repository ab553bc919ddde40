"""The elbow-cocontraction figure: the seed's Fig 3 / Fig 4."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt

from experiments.framework.plots import save_figure

__all__ = ["elbow_figure"]

_VERDICT_COLOUR = {"stable": "#e8f3e8", "limit_cycle": "#fbe3c8", "diverged": "#f6c9c9",
                   "undetermined": "#f3f0c8",
                   "unknown": "#eeeeee"}

#: one colour per signal in every panel of the elbow figure
_ELBOW_COLOUR = {"applied_torque": "k", "angle": "k", "excitation": "0.45",
                 "flexor_activation": "C0", "flexor_force": "C0",
                 "extensor_activation": "C1", "extensor_force": "C1"}


def elbow_figure(run, phases: list[dict], path: Path) -> Path:
    """Fig 3 / Fig 4 of the seed: torque, angle, activation and muscle forces against time.

    Each phase is shaded by its verdict (green stable, orange limit cycle, red growing
    oscillation or diverged; legend under the figure); the flexor and the extensor keep one
    colour each in every panel.
    """
    from matplotlib.patches import Patch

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
            ax.plot(t, tr[name], style, lw=0.9, label=legend, color=_ELBOW_COLOUR[name])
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
    shown = dict.fromkeys(ph["verdict"] for ph in phases)
    names = {"diverged": "diverged" if run.status == "diverged" else "growing oscillation"}
    fig.legend(handles=[Patch(color=_VERDICT_COLOUR[v], label="phase: " + names.get(
        v, v.replace("_", " "))) for v in shown], loc="lower center", ncols=len(shown),
        fontsize=8, frameon=False)
    fig.suptitle(f"Elbow under co-contraction: {cfg.tendon} tendon, {cfg.eccentric} eccentric, "
                 f"{cfg.integrator} h={cfg.timestep_s * 1e3:g} ms ({cfg.act_update} act), "
                 f"F_max={cfg.muscle_strength_n:g} N", fontsize=10)
    return save_figure(fig, path, rect=(0, 0.03, 1, 1))
