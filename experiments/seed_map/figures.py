"""Figure of the seed map (:mod:`experiments.seed_map.run`)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["seed_map_figure"]

_COLOURS = {"fig3_cycle": "tab:orange", "fig4_suppressed": "tab:blue",
            "small_stiffening": "tab:purple", "rk4_clean": "tab:grey"}
_LABELS = {"fig3_cycle": "Fig 3: Euler cycle at u=1 only (linear)",
           "fig4_suppressed": "Fig 4: quartic stable, no Euler cycle",
           "small_stiffening": "'a small amount' (linear), quartic 'similar'",
           "rk4_clean": "RK4 clean, physics stable"}


def seed_map_figure(config, grid: dict, chosen: dict | None, path: Path) -> Path:
    """One column per filter cut-off.

    Top row: over ``F_max`` (x) and quartic ``k`` (y), each statement's region drawn as a
    hatched outline and the points where all hold filled green; the chosen default starred.
    Bottom row: the linear tendon's Euler step limit at co-contraction 0.5 and 1 and the
    stiffening ratios, against ``F_max``.
    """
    from matplotlib.patches import Patch

    cutoffs = config.filter_cutoffs_rad_s
    f = np.asarray(config.strengths_n)
    k = np.asarray(config.quartic_k)
    fig, axes = plt.subplots(2, len(cutoffs), figsize=(4.2 * len(cutoffs), 8.2), squeeze=False)
    ff, kk = np.meshgrid(f, k, indexing="ij")
    for ic, cutoff in enumerate(cutoffs):
        ax = axes[0, ic]
        ax.pcolormesh(f, k, grid["all"][ic].T.astype(float), cmap="Greens", vmin=0, vmax=1.6,
                      shading="nearest")
        for name, colour in _COLOURS.items():
            field = grid[name][ic].astype(float)
            if field.min() != field.max():
                ax.contour(ff, kk, field, levels=[0.5], colors=colour, linewidths=2)
        ax.contour(ff, kk, grid["quartic_max_real_1_s"][ic], levels=[0.0], colors="red",
                   linestyles="--", linewidths=1.2)
        if chosen is not None and chosen["filter_cutoff_rad_s"] == cutoff:
            ax.plot(chosen["muscle_strength_n"], chosen["quartic_tendon_k"], "k*", ms=14)
        ax.set(xscale="log", yscale="log", xlabel="F_max [N]",
               title=f"filter cut-off {cutoff:g} rad/s")
        if ic == 0:
            ax.set_ylabel("quartic k [N/m^4]")
        ax2 = axes[1, ic]
        lim = grid["linear_euler_limit_s"][ic] * 1e3
        ax2.plot(f, lim[:, 0], "-", color="tab:orange", label="Euler limit, u=0.5 [ms]")
        ax2.plot(f, lim[:, 1], "-", color="tab:red", label="Euler limit, u=1 [ms]")
        ax2.axhline(config.seed_timestep_s * 1e3, color="k", lw=0.8, ls=":",
                    label=f"seed step {config.seed_timestep_s * 1e3:g} ms")
        ax2.plot(f, grid["stiffening_linear"][ic, :, 0], "-", color="tab:purple",
                 label="stiffening K(0.5)/K(0), linear")
        ax2.axhline(config.small_stiffening_max, color="tab:purple", lw=0.8, ls=":")
        ax2.set(xscale="log", yscale="log", xlabel="F_max [N]", ylim=(0.5, 200))
        ax2.grid(alpha=0.3, which="both")
        if ic == 0:
            ax2.legend(fontsize=7, loc="upper right")
    handles = [Patch(facecolor="none", edgecolor=c, lw=2, label=_LABELS[n])
               for n, c in _COLOURS.items()]
    handles += [Patch(facecolor="tab:green", alpha=0.5, label="all hold"),
                Patch(facecolor="none", edgecolor="red", ls="--",
                      label="quartic u=1: physics neutral (Re = 0)")]
    fig.legend(handles=handles, loc="upper center", ncols=3, fontsize=8)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
