"""Writing figures (matplotlib, as PNG without a display), and the open-loop Bode and Nyquist
figures of any linear loops; an experiment's own figures live in its package."""

from __future__ import annotations

import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["save_figure", "loop_figures"]


def save_figure(fig, path: Path, *, dpi: int = 110, rect=None) -> Path:
    """Lay out (inside ``rect``, figure coordinates), write as PNG and close ``fig`` (figures
    are never kept open)."""
    fig.tight_layout(rect=rect)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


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
