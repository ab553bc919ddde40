"""The limb-stiffness figure: K and B against co-contraction."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from experiments.framework.plots import save_figure

__all__ = ["limb_stiffness_figure"]


def limb_stiffness_figure(config, rows: list[dict], literature: dict, path: Path) -> Path:
    """K and B against co-contraction, one line per mechanism set: identified (markers) and
    linearised (dashed); the literature's ranges shaded. The finger is shown at the fingertip
    (joint values / L^2, L the MCP-to-tip distance)."""
    from humanarm.catalog import LIMBS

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
