"""How much does angle noise bias each ARX estimator? Pole errors against an exact truth.

``testbed run arx-noise-study`` identifies a known second-order joint ``J th'' + B th' + K th =
T`` (by default ``J`` = 3e-3 kg m^2, ``B`` = 0.05 N m s/rad, ``K`` = 1 N m/rad: poles
``-8.33 +- 16.24j`` rad/s, 2.9 Hz, damping ratio 0.46, a relaxed joint seen through the
device) from the seed's perturbation (random torque steps every 0.1 s, standard deviation
``torque_std_nm`` = 0.01 N m, so that the angle moves by about 1e-2 rad) with white Gaussian
noise of standard deviation ``noise_rad`` added to the angle. The angle is the plant's exact
zero-order-hold response at the ``sample_period_s`` record rate (python-control
``sample_system(..., "zoh")`` and ``forced_response``), so the only error is the noise's. Per
estimator (:mod:`experiments.analysis.estimators`: ``ls``, ``iv``, ``oe``), noise level,
window from the first step (the seed's 0.1 s and 1 s) and seed,
:func:`experiments.analysis.identification.identify` gives the continuous poles (model period as
``testbed run sysid``'s default: ``min(10 ms, window / 50)`` in record periods, 2 ms and 10 ms),
and the pole error is the largest relative distance of the two identified poles from the true ones
(best pairing; a fit with a non-finite pole, e.g. at the Nyquist frequency, counts as failed). Seed
``j`` draws both the steps and the noise from ``SeedSequence([seed, j])``.

Writes ``summary.json`` (per estimator, window and noise: median, 10th and 90th percentiles
and the share of failed fits, over the seeds; and the medians at the reference condition,
1e-4 rad in a 1 s window) and ``noise_study.png`` (median pole error against the
noise, one panel per window, the 10-90 % band shaded).
"""

from __future__ import annotations

import math
from pathlib import Path

import control
import numpy as np

from experiments.analysis.catalog import ESTIMATORS
from experiments.analysis.identification import first_step_time, identify
from experiments.analysis.modes import pole_relative_error
from experiments.analysis.perturbation import random_torque_steps
from experiments.arx_noise_study.config import ArxNoiseStudyConfig
from experiments.framework.headline import Row

__all__ = ["REFERENCE_CONDITION", "TARGET_POLE_ERROR", "headline", "run_arx_noise_study", "study",
           "summarise"]

#: Issue 15's target: a median pole error of 5 % or better ...
TARGET_POLE_ERROR = 0.05
#: ... at 1e-4 rad of angle noise (1 % of the signal) in a 1 s window.
REFERENCE_CONDITION = {"noise_rad": 1e-4, "window_s": 1.0}


def study(config: ArxNoiseStudyConfig) -> dict:
    """Every fit of the study: ``{(estimator, window, noise): [error per seed]}``."""
    truth = config.truth()
    dt = config.sample_period_s
    plant = control.sample_system(
        control.tf([1.0], [config.inertia_kg_m2, config.damping_nms_rad,
                           config.stiffness_nm_rad]), dt, method="zoh")
    duration = max(config.window_s) + config.step_period_s
    errors: dict[tuple, list[float]] = {}
    for j in range(config.seeds):
        rng = np.random.default_rng(np.random.SeedSequence([config.seed, j]))
        steps = random_torque_steps(duration, period_s=config.step_period_s,
                                    std=config.torque_std_nm, seed=int(rng.integers(2**31)),
                                    dt=dt)
        torque = np.concatenate([np.zeros(round(config.lead_s / dt)), steps.samples])
        t = np.arange(torque.size) * dt
        clean = control.forced_response(plant, t, torque).outputs
        unit_noise = rng.standard_normal(t.size)
        t1 = first_step_time(t, torque)
        for noise in config.noise_rad:
            angle = clean + noise * unit_noise
            for window in config.window_s:
                for estimator in config.estimators:
                    try:
                        with np.errstate(divide="ignore", invalid="ignore"):
                            idn = identify(t, torque, angle, window_s=(t1, t1 + window),
                                           sample_time_s=config.model_period_s(window),
                                           estimator=estimator)
                        err = pole_relative_error(np.asarray(idn.continuous_poles), truth)
                    except (ValueError, np.linalg.LinAlgError):
                        err = math.nan
                    errors.setdefault((estimator, window, noise), []).append(err)
    return errors


def summarise(config: ArxNoiseStudyConfig, errors: dict) -> dict:
    """Median, 90th percentile and failed share of the pole error per condition."""
    rows = []
    for (estimator, window, noise), values in errors.items():
        v = np.asarray(values, dtype=float)
        ok = v[np.isfinite(v)]
        rows.append({"estimator": estimator, "window_s": window, "noise_rad": noise,
                     "median_pole_error": float(np.median(ok)) if ok.size else None,
                     "p10_pole_error": float(np.percentile(ok, 10)) if ok.size else None,
                     "p90_pole_error": float(np.percentile(ok, 90)) if ok.size else None,
                     "failed_share": float(1.0 - ok.size / v.size), "trials": int(v.size)})
    truth = config.truth()
    target = {r["estimator"]: r["median_pole_error"] for r in rows
              if r["noise_rad"] == REFERENCE_CONDITION["noise_rad"]
              and r["window_s"] == REFERENCE_CONDITION["window_s"]}
    return {"status": "ok", "truth_poles": [[float(p.real), float(p.imag)] for p in truth],
            "median_pole_error_at_1e-4_rad_1_s": target or None,
            "target_pole_error": TARGET_POLE_ERROR, "reference_condition": REFERENCE_CONDITION,
            "rows": rows}


def noise_figure(summary: dict, path: Path) -> None:
    """Median pole error against angle noise, one panel per window, 10-90 % band shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    windows = sorted({r["window_s"] for r in summary["rows"]})
    fig, axes = plt.subplots(1, len(windows), figsize=(5.0 * len(windows), 4.0), sharey=True,
                             squeeze=False)
    for ax, window in zip(axes[0], windows, strict=True):
        for estimator in ESTIMATORS:
            rows = sorted((r for r in summary["rows"] if r["window_s"] == window
                           and r["estimator"] == estimator), key=lambda r: r["noise_rad"])
            if not rows:
                continue
            x = [r["noise_rad"] for r in rows]
            med = [np.nan if r["median_pole_error"] is None else r["median_pole_error"]
                   for r in rows]
            lo = [np.nan if r["p10_pole_error"] is None else r["p10_pole_error"] for r in rows]
            hi = [np.nan if r["p90_pole_error"] is None else r["p90_pole_error"] for r in rows]
            line, = ax.loglog(x, med, "o-", label=estimator)
            ax.fill_between(x, lo, hi, color=line.get_color(), alpha=0.15)
        ax.axhline(TARGET_POLE_ERROR, color="k", lw=0.8, ls="--",
                   label=f"target {100 * TARGET_POLE_ERROR:g} %")
        ax.set_title(f"window {window:g} s")
        ax.set_xlabel("angle noise (rad)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("relative pole error (median, 10-90 %)")
    axes[0][0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_arx_noise_study(config: ArxNoiseStudyConfig, folder: Path, *, spawn: bool = False
                        ) -> dict:
    """Run the study and write ``noise_study.png``; the summary (written by the runner)."""
    summary = summarise(config, study(config))
    noise_figure(summary, folder / "noise_study.png")
    return summary


def headline(summary: dict) -> list[Row]:
    """The true poles, then per estimator its median pole error (10-90 % in the label) at
    1e-4 rad of angle noise in a 1 s window, or at the run's condition nearest to that (noise
    and window nearest in log, the smaller on a tie) when the run left that one out."""
    rows = summary["rows"]
    truth = [complex(*p) for p in summary["truth_poles"]]
    out: list[Row] = [("true poles", ", ".join(f"{p.real:.4g}{p.imag:+.4g}j" for p in truth),
                       "1/s")]
    if not rows:
        return out
    window = min({r["window_s"] for r in rows}, key=lambda w: (abs(math.log(w)), w))
    noise = min({r["noise_rad"] for r in rows}, key=lambda n: (abs(math.log(n / 1e-4)), n))
    for r in rows:
        if r["window_s"] != window or r["noise_rad"] != noise:
            continue
        spread = ("-" if r["p10_pole_error"] is None
                  else f"{100 * r['p10_pole_error']:.3g}-{100 * r['p90_pole_error']:.3g} %")
        median = r["median_pole_error"]
        out.append((f"{r['estimator']}: median pole error at {noise:g} rad, {window:g} s window "
                    f"(10-90 %: {spread}; {r['failed_share']:.0%} of {r['trials']} fits failed)",
                    None if median is None else 100 * median, "%"))
    return out
