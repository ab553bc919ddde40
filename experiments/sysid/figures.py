"""The pole map of ``testbed run sysid``: the seed's Fig 1, with regions drawn from the data.

One panel per analysis window. Each co-contraction level has a colour and each perturbation
magnitude a marker (circle, square, triangle, ...; one magnitude: circles only); every trial's
two continuous poles are plotted (filled: the pole nearer the origin, or the upper one of a
conjugate pair; open: the other), and each condition's (level and magnitude) two clusters are
enclosed by their convex hull (a 2-sigma ellipse when there are too few points for a hull),
edged in the level's colour with the magnitude's line style, as the seed's regions are drawn by
eye around its clusters (its finger's Regions 2 and 3 are magnitudes). MuJoCo's linearised
poles at the level's operating point (the truth, the same for every magnitude) are crosses of
the level's colour. Fits farther from the origin than four times the
largest true pole (the 0.1 s windows put many at the Nyquist frequency of the model) are counted
in the panel's corner rather than stretching its axes; fits in the right half-plane, which the
seed also saw, are drawn.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Ellipse, Polygon  # noqa: E402

__all__ = ["pole_map_figure"]

_REACH = 4.0      # fits farther than this many times the largest true pole are counted, not drawn
_COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"]
_MARKERS = ["o", "s", "^", "D", "v", "P", "X", "*"]
_LINESTYLES = ["-", "--", ":", "-."]


def _complex(pair) -> complex:
    """``[re, im]`` as read back from JSON (non-finite parts are ``null``) as a complex."""
    re, im = (np.nan if v is None else float(v) for v in pair)
    return complex(re, im)


def _label(level: float, levels: list[float]) -> str:
    if len(levels) > 1 and level == min(levels):
        return f"u={level:g} (relaxed)" if level == 0 else f"u={level:g} (least tensed)"
    if len(levels) > 1 and level == max(levels):
        return f"u={level:g} (tensed)"
    return f"u={level:g}"


def _region(ax, points: np.ndarray, colour: str, linestyle: str = "-") -> None:
    """Convex hull of ``points`` (complex), or a 2-sigma ellipse when the hull is degenerate."""
    pts = np.column_stack([points.real, points.imag])
    if pts.shape[0] >= 3:
        from scipy.spatial import ConvexHull, QhullError
        try:
            hull = ConvexHull(pts)
        except QhullError:
            hull = None
        if hull is not None:
            ax.add_patch(Polygon(pts[hull.vertices], closed=True, facecolor=colour, alpha=0.12,
                                 edgecolor=colour, lw=1.0, ls=linestyle))
            return
    if pts.shape[0] >= 2:
        centre = pts.mean(axis=0)
        cov = np.cov(pts.T) + 1e-12 * np.eye(2)
        values, vectors = np.linalg.eigh(cov)
        angle = np.degrees(np.arctan2(vectors[1, 1], vectors[0, 1]))
        width, height = 4.0 * np.sqrt(np.maximum(values[::-1], 0.0))
        span = max(width, height, 1e-3 * (np.abs(centre).max() + 1.0))
        ax.add_patch(Ellipse(centre, max(width, 0.05 * span), max(height, 0.05 * span),
                             angle=angle, facecolor=colour, alpha=0.12, edgecolor=colour,
                             lw=1.0, ls=linestyle))


def _limits(truth: list[complex], points: list[complex]) -> tuple[tuple, tuple]:
    """Axes around the truth, widened to the fits within ``_REACH`` times its largest pole."""
    t = np.array(truth, dtype=complex) if truth else np.zeros(1, complex)
    t = t[np.isfinite(t)] if np.any(np.isfinite(t)) else np.zeros(1, complex)
    reach = _REACH * max(float(np.max(np.abs(t))), 1.0)
    p = np.array(points, dtype=complex)
    p = p[np.isfinite(p) & (np.abs(p) <= reach)] if p.size else p
    values = np.concatenate([t, p, [0.0]])
    x0, x1 = values.real.min(), values.real.max()
    y0, y1 = min(values.imag.min(), -1.0), max(values.imag.max(), 1.0)
    dx, dy = x1 - x0, y1 - y0
    return (x0 - 0.15 * dx - 0.5, x1 + 0.15 * dx + 0.5), (y0 - 0.15 * dy, y1 + 0.15 * dy)


def _magnitude(cond: dict, default: float) -> float:
    value = cond.get("perturbation_std_nm")
    return default if value is None else float(value)


def pole_map_figure(summary: dict, path: Path) -> Path:
    """Write the pole map of a sysid ``summary`` (its ``conditions`` and their trials) to PNG."""
    conditions = summary["conditions"]
    levels = list(dict.fromkeys(c["cocontraction"] for c in conditions))
    magnitudes = list(dict.fromkeys(_magnitude(c, np.nan) for c in conditions))
    several = len(magnitudes) > 1
    windows = [w["window_s"] for w in conditions[0]["windows"]]
    fig, axes = plt.subplots(1, len(windows), figsize=(5.4 * len(windows), 4.8), squeeze=False)
    for k, (ax, window) in enumerate(zip(axes[0], windows, strict=True)):
        truth_all: list[complex] = []
        points_all: list[complex] = []
        per_condition = []
        for cond in conditions:
            fits = [t["fits"][k] for t in cond["trials"] if len(t["fits"]) > k
                    and t["fits"][k]["status"] == "ok"]
            first = np.array([_complex(f["poles"][0]) for f in fits], dtype=complex)
            second = np.array([_complex(f["poles"][1]) for f in fits], dtype=complex)
            truth = [_complex(p) for p in cond["truth_poles"]]
            truth_all += truth
            points_all += first.tolist() + second.tolist()
            per_condition.append((cond, first, second, truth))
        xlim, ylim = _limits(truth_all, points_all)
        outside = 0
        truth_drawn: set[float] = set()
        for cond, first, second, truth in per_condition:
            li = levels.index(cond["cocontraction"])
            mi = magnitudes.index(_magnitude(cond, np.nan)) if several else 0
            colour = _COLOURS[li % len(_COLOURS)]
            marker = _MARKERS[mi % len(_MARKERS)]
            style = _LINESTYLES[mi % len(_LINESTYLES)]
            for cluster, filled in ((first, True), (second, False)):
                finite = cluster[np.isfinite(cluster)]
                inside = finite[(finite.real >= xlim[0]) & (finite.real <= xlim[1])
                                & (finite.imag >= ylim[0]) & (finite.imag <= ylim[1])]
                outside += cluster.size - inside.size
                if inside.size:
                    _region(ax, inside, colour, style)
                    ax.plot(inside.real, inside.imag, marker, ms=4.5, color=colour,
                            mfc=colour if filled else "none", mew=1.0)
            if cond["cocontraction"] not in truth_drawn:
                truth_drawn.add(cond["cocontraction"])
                ax.plot([p.real for p in truth], [p.imag for p in truth], "x", ms=10, mew=2.2,
                        color=colour)
                if several:                 # colour = level, marker = magnitude
                    ax.plot([], [], "-", lw=6, alpha=0.6, color=colour,
                            label=_label(cond["cocontraction"], levels))
                else:
                    ax.plot([], [], "o", color=colour,
                            label=_label(cond["cocontraction"], levels))
        if several:
            for mi, m in enumerate(magnitudes):
                ax.plot([], [], _MARKERS[mi % len(_MARKERS)], color="0.35", mfc="none",
                        ls=_LINESTYLES[mi % len(_LINESTYLES)], lw=0.8,
                        label=f"std {m:g} N m")
        ax.plot([], [], "x", color="k", mew=2, label="linearisation (truth)")
        ax.axvline(0.0, color="k", lw=0.8, ls="--")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        sample = conditions[0]["windows"][k]["sample_time_s"]
        ax.set_title(f"{window:g} s window (ARX model at {sample * 1e3:g} ms)", fontsize=10)
        ax.set_xlabel("real part [1/s]")
        ax.set_ylabel("imaginary part [rad/s]")
        ax.grid(alpha=0.3)
        if outside:
            ax.text(0.02, 0.02, f"{outside} pole(s) outside the axes", transform=ax.transAxes,
                    fontsize=8, color="0.3")
        ax.legend(fontsize=8, loc="upper left")
    fig.suptitle(f"Continuous-time model poles, {summary['limb']} through the PHANToM "
                 f"({summary['coupling']}, torque estimate: {summary['device_compensation']})",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
