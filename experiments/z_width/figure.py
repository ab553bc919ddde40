"""``z_width.png``: the largest stable K against the wall damping B, one panel per device."""

from __future__ import annotations

import math
from pathlib import Path

__all__ = ["z_width_figure"]

_UNITS = {"1dof": ("B (N s/m)", "K (N/m)"), "phantom": ("B at q1 (N m s/rad)",
                                                         "K at q1 (N m/rad)")}
_TITLES = {"1dof": "1-DOF device", "phantom": "PHANToM, wrist behind its pad"}


def z_width_figure(curves: list[dict], path: Path) -> None:
    """Simulated boundaries (markers at the bracket's centre, bars spanning the bracket; a
    triangle where the search found none: stable up to, unstable down to), the theory of the
    fixed law (lines) and, on the 1-DOF device, the Colgate-Schenkel bound (dotted)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes = [s for s in ("1dof", "phantom") if any(c["scene"] == s for c in curves)]
    fig, axes = plt.subplots(1, len(scenes), figsize=(6.5 * len(scenes), 4.8), squeeze=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, scene in zip(axes[0], scenes, strict=True):
        mine = [c for c in curves if c["scene"] == scene]
        levels = list(dict.fromkeys(str(c["level"]) for c in mine))
        for c in mine:
            color = colors[levels.index(str(c["level"])) % len(colors)]
            pts = c["points"]
            bs = [p["damping"] for p in pts]
            marker = "o" if c["strategy"] == "fixed" else "s"
            face = color if c["strategy"] == "fixed" else "none"
            for p in pts:
                lo, hi = p["bracket"]
                if p["k_crit_sim"] is not None:
                    ax.errorbar(p["damping"], p["k_crit_sim"],
                                yerr=[[p["k_crit_sim"] - lo], [hi - p["k_crit_sim"]]],
                                fmt=marker, color=color, mfc=face, ms=5, capsize=2)
                elif math.isfinite(hi) and hi > 0:
                    ax.plot(p["damping"], hi, "v", color=color, mfc="none", ms=7)
                elif lo > 0:
                    ax.plot(p["damping"], lo, "^", color=color, mfc="none", ms=7)
            ax.plot([], [], marker, color=color, mfc=face,
                    label=f"{c['label']}, simulated")
            if c["strategy"] == "fixed":
                th = [(b, p["k_crit_theory"]) for b, p in zip(bs, pts, strict=True)
                      if 0 < p["k_crit_theory"] < math.inf]
                if th:
                    ax.plot(*zip(*th, strict=True), "-", color=color, lw=1.2,
                            label=f"{c['label']}, theory (exact)" if scene == "1dof"
                            else f"{c['label']}, linear theory")
                if scene == "1dof" and c["level"] == "bare":
                    cs = [(b, p["colgate_schenkel"]) for b, p in zip(bs, pts, strict=True)]
                    ax.plot(*zip(*cs, strict=True), ":", color="k", lw=1.2,
                            label="Colgate-Schenkel 2 (b - |B|) / T (passivity)")
        ax.set_yscale("log")
        ax.set_xlabel(_UNITS[scene][0])
        ax.set_ylabel(_UNITS[scene][1] + ", largest stable")
        ax.set_title(_TITLES[scene])
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    fig.suptitle("Z-width: filled circles the fixed wall, open squares the passivity "
                 "controller; triangles: stable up to / unstable down to", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
