"""The integrator-study figure: error against timestep per method."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from experiments.framework.plots import save_figure

__all__ = ["integrator_study_figure"]

_STYLES = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)))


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
