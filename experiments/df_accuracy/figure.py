"""``df_accuracy.png``: the describing functions' error per scenario, grouped by limb and
device, the unsafe side shaded."""

from __future__ import annotations

from pathlib import Path

__all__ = ["df_accuracy_figure"]


def df_accuracy_figure(rows: list[dict], dist: dict, path: Path) -> None:
    """``df - sim`` per scenario (markers; red crosses on the unsafe side, the simulated
    bracket as a bar), the region above 0 shaded (the describing functions above the
    simulation), the scenarios without an onset as triangles on the axis' edges, the median
    and quartiles as lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(max(7.0, 0.38 * len(rows) + 2), 4.8))
    errors = [r["error"] for r in rows if r["error"] is not None]
    top = max([0.1, *(abs(e) for e in errors)]) * 1.15
    ax.axhspan(0.0, top, color="tab:red", alpha=0.08,
               label="df onset above the simulated (unsafe side)")
    ax.axhline(0.0, color="0.3", lw=0.8)
    groups = list(dict.fromkeys((r["limb"], r["device"]) for r in rows))
    for i, r in enumerate(rows):
        color = "tab:red" if r["unsafe"] else "tab:blue"
        if r["error"] is not None:
            ax.plot(i, r["error"], "x" if r["unsafe"] else "o", color=color, ms=7)
            if r["bracket_sim"]:
                lo, hi = r["bracket_sim"]
                ax.plot([i, i], [r["onset_df"] - hi, r["onset_df"] - lo], color=color, lw=2)
        else:
            marker = {"simulation": "v", "describing functions": "^", "both": "s"}[
                r["no_onset"]]
            y = {"simulation": -0.92, "describing functions": 0.92, "both": 0.0}[
                r["no_onset"]] * top
            ax.plot(i, y, marker, color=color, mfc="none", ms=8)
    for q, style in (("median", "-"), ("q1", ":"), ("q3", ":")):
        if dist[q] is not None:
            ax.axhline(dist[q], color="tab:green", ls=style, lw=1,
                       label="median, quartiles" if q == "median" else None)
    ax.plot([], [], "^", color="0.4", mfc="none", label="no df onset (stable to 1)")
    ax.plot([], [], "v", color="0.4", mfc="none", label="no simulated onset")
    ax.plot([], [], "s", color="0.4", mfc="none", label="no onset in either")
    for g, (limb, device) in enumerate(groups):
        idx = [i for i, r in enumerate(rows) if (r["limb"], r["device"]) == (limb, device)]
        if g:
            ax.axvline(idx[0] - 0.5, color="0.6", lw=0.8)
        ax.text(0.5 * (idx[0] + idx[-1]), top * 1.02, f"{limb}, {device}", ha="center",
                va="bottom", fontsize=9)
    ax.set_xticks(range(len(rows)))
    ax.set_xticklabels([f"K {r['stiffness_nm_rad']:g}\nA {r['offset_rad']:g}" for r in rows],
                       fontsize=7)
    ax.set_xlim(-0.6, len(rows) - 0.4)
    ax.set_ylim(-top, top * 1.12)
    ax.set_ylabel("onset df - sim (co-contraction)")
    ax.set_title(f"describing functions vs simulation: {dist['unsafe']} of {dist['scenarios']} "
                 "on the unsafe side", fontsize=10)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
