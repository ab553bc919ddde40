"""``pole_direction.png``: the pole-direction sweep of :mod:`experiments.pole_direction.run`.

One row per limb. Left: the dominant pair's damping ratio (two real poles: the equivalent
ratio above 1) relaxed and tensed against the passive damping ``BP``, the published range
shaded, critical damping, the preset's ``BP`` and the seed-side crossover marked; the grid's
points on the seed's side drawn filled. Right: the dominant poles' real parts (solid) and
imaginary parts (dashed), relaxed and tensed, against ``BP``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["direction_figure"]


def _series(rows, state, key):
    return np.array([np.nan if r[state][key] is None else r[state][key] for r in rows], float)


def direction_figure(summary: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    limbs = summary["limbs"]
    fig, axes = plt.subplots(len(limbs), 2, figsize=(11.0, 3.8 * len(limbs)), squeeze=False)
    for (ax, bx), (limb, s) in zip(axes, limbs.items(), strict=True):
        rows = s["rows"]
        bp = np.array([r["damping_nms_rad"] for r in rows])
        seed = np.array([r["seed_side"] for r in rows])
        pub = s["published"]
        for state, colour in (("relaxed", "tab:blue"), ("tensed", "tab:red")):
            z = _series(rows, state, "equivalent_damping_ratio")
            ax.loglog(bp, z, "-", color=colour, label=f"{state} (co-contraction "
                      f"{summary[state + '_cocontraction']:g})")
            ax.loglog(bp[seed], z[seed], "o", color=colour, ms=3)
            pair = [r[state]["dominant_1_s"] for r in rows]
            bx.semilogx(bp, [-min(q[0][0], q[1][0]) for q in pair], "-", color=colour,
                        label=f"{state}: -Re (faster pole)")
            bx.semilogx(bp, [-max(q[0][0], q[1][0]) for q in pair], ":", color=colour,
                        label=f"{state}: -Re (slower pole)")
            bx.semilogx(bp, [abs(q[0][1]) for q in pair], "--", color=colour,
                        label=f"{state}: |Im|")
        ax.axhline(1.0, color="k", lw=0.8, label="critical damping")
        if pub is not None and pub.get("damping_max_nms_rad") is not None:
            for a in (ax, bx):
                a.axvspan(bp[0], pub["damping_max_nms_rad"], color="tab:green", alpha=0.12,
                          label="published range (relaxed damping ratio < "
                          f"{pub['relaxed_damping_ratio_max']:.3g})" if a is ax else None)
        for a in (ax, bx):
            a.axvline(s["preset"]["damping_nms_rad"], color="0.4", ls="--", lw=0.8,
                      label="preset BP" if a is ax else None)
            if s["seed_side_from_nms_rad"] is not None:
                a.axvline(s["seed_side_from_nms_rad"], color="tab:purple", lw=1.0,
                          label="direction turns to the seed's side" if a is ax else None)
        ax.set_title(f"{limb}: dominant pair's damping ratio (dots: the seed's side)")
        ax.set_xlabel("passive damping BP (N m s/rad)")
        ax.set_ylabel("damping ratio")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        bx.set_yscale("symlog", linthresh=1.0)
        bx.set_title(f"{limb}: dominant poles")
        bx.set_xlabel("passive damping BP (N m s/rad)")
        bx.set_ylabel("1/s")
        bx.grid(True, which="both", alpha=0.3)
        bx.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
