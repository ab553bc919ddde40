"""Figures of the experiments (matplotlib, written as PNG without a display)."""

from __future__ import annotations

import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["save_figure", "elbow_figure", "integrator_study_figure", "limb_stiffness_figure",
           "loop_figures"]

def save_figure(fig, path: Path, *, dpi: int = 110, rect=None) -> Path:
    """Lay out (inside ``rect``, figure coordinates), write as PNG and close ``fig`` (figures
    are never kept open)."""
    fig.tight_layout(rect=rect)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


_VERDICT_COLOUR = {"stable": "#e8f3e8", "limit_cycle": "#fbe3c8", "diverged": "#f6c9c9",
                   "undetermined": "#f3f0c8", "unknown": "#eeeeee"}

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


_STYLES = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)))


def loop_figures(loops: dict, folder: Path, title: str) -> list[Path]:
    """Bode and Nyquist plots of sampled open loops, drawn by python-control.

    ``loops`` maps a label to a discrete-time open loop ``L(z) = C(z) P(z)`` (the closed loop
    is ``1 / (1 + L)``, negative feedback), whose Nyquist curve passes through ``-1`` exactly
    at a critical gain. Writes ``bode.png`` and ``nyquist.png`` into ``folder``. The Bode plot
    runs up to the Nyquist frequency ``1 / (2 T)``.
    """
    import control

    systems, labels = list(loops.values()), list(loops)
    nyquist_hz = 0.5 / systems[0].dt
    omega = 2 * np.pi * np.logspace(np.log10(nyquist_hz) - 3.5, np.log10(0.95 * nyquist_hz), 800)
    bode = control.bode_plot(systems, omega, label=labels, Hz=True, dB=True, title=title)
    bode.figure.set_size_inches(7.5, 6.0)
    bode.axes[0, 0].legend(loc="lower left", fontsize=8)
    fig, axes = plt.subplots(1, 2, figsize=(11, 5))
    with warnings.catch_warnings():
        # a loop at its critical gain passes through -1: its encirclement count is undefined
        warnings.filterwarnings("ignore", "number of encirclements", UserWarning)
        for ax, zoom in zip(axes, (False, True), strict=True):
            control.nyquist_plot(systems, label=labels, ax=ax, title="")
            if zoom:  # the neighbourhood of -1, where the loop's stability is decided
                ax.set_xlim(-3.0, 1.0)
                ax.set_ylim(-2.0, 2.0)
                ax.set_title("near -1", fontsize=9)
                ax.get_legend() and ax.get_legend().remove()
            ax.set_xlabel("Re L")
            ax.set_ylabel("Im L")
    fig.suptitle(title, fontsize=10)
    return [save_figure(bode.figure, folder / "bode.png"),
            save_figure(fig, folder / "nyquist.png")]


def integrator_study_figure(rows: list[dict], path: Path) -> Path:
    """Error against timestep per method, one panel per tendon, verdict of the last phase."""
    tendons = sorted({r["tendon"] for r in rows})
    fig, axes = plt.subplots(1, len(tendons), figsize=(5.2 * len(tendons), 4.4), squeeze=False)
    markers = {"stable": "o", "limit_cycle": "s", "diverged": "x", "undetermined": "^",
               "unknown": "."}
    for ax, tendon in zip(axes[0], tendons, strict=True):
        methods = sorted({r["method"] for r in rows if r["tendon"] == tendon})
        for method in methods:
            sel = sorted((r for r in rows if r["tendon"] == tendon and r["method"] == method),
                         key=lambda r: r["timestep_s"])
            h = np.array([r["timestep_s"] for r in sel]) * 1e3
            err = np.array([r["max_angle_error_rad"] if r["max_angle_error_rad"] is not None
                            else np.nan for r in sel], dtype=float)
            # wide solid first, thinner dashes over it: methods with equal errors stay visible
            k = methods.index(method)
            line, = ax.loglog(h, err, ls=_STYLES[k % len(_STYLES)],
                              lw=max(1.0, 4.0 - 0.8 * k), alpha=0.85, label=method, zorder=2 + k)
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
