"""Scoring of :mod:`experiments.adaptive_compliance.run`: the scenario's co-contraction,
the boundary between its levels, each strategy's row of the ``strategies`` table (what the row
holds: the study's module docstring), the ranking, the findings and the headline.

It imports no MuJoCo: a run's records (``run_strategy``'s or the dm_control rollout's,
:mod:`experiments.adaptive_compliance.env`) are scored here the same way.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from experiments.adaptive_compliance.config import AdaptiveComplianceConfig
from experiments.analysis.limit_cycle import detect_limit_cycle
from experiments.framework.headline import Row
from phantom.controllers.builtin import target_position

#: the detector's high-pass cut-off (Hz) and the start of the record it sets aside (s)
_HIGHPASS_HZ = 5.0
_EDGE_S = 3.0 / _HIGHPASS_HZ
#: fewest samples a judged window holds
_MIN_SAMPLES = 16

__all__ = ["SOURCES", "cocontraction_level", "boundary_at", "cycle_windows", "in_cycle",
           "rendered", "score", "run_and_score", "following", "ranking", "findings",
           "headline"]

SOURCES = {
    "fixed": "virtual wall, fixed gains (Colgate and Schenkel 1997)",
    "passivity": "passivity observer/controller (Hannaford and Ryu 2002)",
    "tank": "oscillation index + energy-tank stiffness change (Ferraguti et al. 2019)",
    "scheduled": "online ARX estimate + its sampled loop's boundary (this testbed)",
    "fixed-damped": "virtual wall, fixed gains, with the damping the passivity controller "
                    "rendered (its control)",
}
def cocontraction_level(config: AdaptiveComplianceConfig, t) -> np.ndarray:
    """The scenario's co-contraction at times ``t`` (module docstring)."""
    r, a, h = config.relaxed_s, config.ramp_s, config.hold_s
    times = [0.0, r, r + a, r + a + h, r + 2 * a + h, config.duration_s]
    levels = [0.0, 0.0, config.max_level, config.max_level, 0.0, 0.0]
    return np.interp(t, times, levels)
def boundary_at(theory: list[dict], level) -> np.ndarray:
    return np.interp(level, [p["level"] for p in theory],
                     [p["linear_boundary_nm_rad"] for p in theory])
# --- scoring ---------------------------------------------------------------------------------


def cycle_windows(config: AdaptiveComplianceConfig, t: np.ndarray, q1: np.ndarray,
                  excited: np.ndarray | None = None) -> list[tuple[float, float, str, float]]:
    """``(start, stop, status, amplitude)`` of each window (module docstring), the first
    starting at ``window_s`` (the start-up transient left out); a window of which less than
    half lies after the high-pass filter's start-up (``3 / 5 Hz``, 0.6 s) is not one.
    ``excited``: times (s) at which
    the strategy's own dither ran; a window holding one is ``"excited"``, not judged (a forced
    response, not a limit cycle). The amplitude is the detector's, or where it gives none (a
    growing oscillation, an excited window) the peak of ``q1`` above 5 Hz in the window."""
    from scipy.signal import butter, sosfiltfilt

    out = []
    step = 0.5 * config.window_s
    start = config.window_s
    excited = np.zeros(0) if excited is None else np.asarray(excited)
    sos = butter(4, _HIGHPASS_HZ, "highpass", fs=1.0 / config.period_s, output="sos")
    while start + config.window_s <= t[-1] + 1e-9:
        stop = start + config.window_s
        judged = (t >= max(start, _EDGE_S)) & (t <= stop)
        if stop - max(start, _EDGE_S) < 0.5 * config.window_s - 1e-9 or judged.sum() < _MIN_SAMPLES:
            start += step  # inside the high-pass filter's start-up: not a window
            continue
        part = (t >= start) & (t < stop)
        peak = float(np.max(np.abs(sosfiltfilt(sos, q1[part])))) if part.sum() > 30 else 0.0
        if np.any((excited >= start) & (excited <= stop)):
            out.append((start, stop, "excited", peak))
            start += step
            continue
        v = detect_limit_cycle(t, q1, window=(start, stop),
                               min_amplitude=config.cycle_min_amplitude_rad,
                               divergence_amplitude=1.0, highpass_hz=_HIGHPASS_HZ,
                               edge_s=_EDGE_S, unit="rad").as_dict()
        out.append((start, stop, v["status"], peak if v["amplitude"] is None
                    else float(v["amplitude"])))
        start += step
    return out


#: slowest RMS velocity (rad/s) at the contact from which the damping is fitted: below it
#: the trace does not move enough to tell a damper from none
_MIN_VELOCITY_RMS = 1e-3
#: fewest contact samples a fit of what is rendered uses
_MIN_FIT_SAMPLES = 50


def rendered(tau: np.ndarray, p: np.ndarray, v: np.ndarray) -> tuple[float | None, float | None]:
    """What the device renders at the contact, from the joint torque ``tau`` held over each
    servo tick against the true penetration ``p`` and velocity ``v`` (at the middle of the
    tick's hold, as :func:`score` passes them): ``K`` (N m/rad), the least-squares ``tau = -K p``
    without an offset (a wall pushes nothing at its surface; with the contact preloaded, the
    secant stiffness, what holds the limb where it is, also where a law's gains change within
    the samples), and ``B`` (N m s/rad), the least-squares damping of what ``K`` leaves,
    ``tau + K p = -B v``; ``B`` is None when the contact's RMS velocity is below
    :data:`_MIN_VELOCITY_RMS`, both None with fewer than :data:`_MIN_FIT_SAMPLES` samples or no
    penetration.

    >>> p = 0.015 + 1e-3 * np.sin(0.1 * np.arange(100.0))
    >>> v = np.cos(np.arange(100.0))
    >>> k, b = rendered(-(50.0 * p + 0.2 * v), p, v)
    >>> round(k, 1), round(b, 3)
    (50.0, 0.2)
    """
    if tau.size < _MIN_FIT_SAMPLES or not np.any(p):
        return None, None
    k = float(-np.dot(tau, p) / np.dot(p, p))
    if np.sqrt(np.mean(v * v)) < _MIN_VELOCITY_RMS:
        return k, None
    return k, float(-np.dot(tau + k * p, v) / np.dot(v, v))


def in_cycle(status: str) -> bool:
    """Whether a window's verdict counts as time in a limit cycle (an ``undetermined`` window
    too: it is not shown free of one)."""
    return status in ("limit_cycle", "diverged", "undetermined")


def score(config: AdaptiveComplianceConfig, run: dict, theory: list[dict]) -> dict:
    """The strategy's row of the ``strategies`` table (module docstring)."""
    t, q1, tau = run["time_s"], run["q1_rad"], run["torque_nm"]
    ct, law = run["chunk_time_s"], run["law"]
    excited = ct[law[:, 3] == 1.0]
    windows = cycle_windows(config, t, q1, excited) if t.size > 100 else []
    mask = np.zeros(t.size, dtype=bool)
    for a, b, status, _ in windows:
        if in_cycle(status):
            mask |= (t >= a) & (t < b)
    dt = config.period_s
    k_lin = boundary_at(theory, cocontraction_level(config, ct))
    fraction = np.where(np.isfinite(k_lin), law[:, 0] / k_lin, np.nan)
    judged = np.isfinite(fraction)
    estimates = bool(np.isfinite(law[:, 1]).any()) or run["strategy"] == "scheduled"
    confident = law[:, 2] == 1.0
    error = np.abs(law[:, 1] - k_lin) / k_lin
    level = cocontraction_level(config, ct)
    phases = {"relaxed": level == 0.0, "max_level": level >= config.max_level * (1 - 1e-9)}
    after = t >= config.window_s
    moved = target_position(t, config.target_amplitude_rad, config.target_frequency_hz) \
        if config.task == "target" else np.zeros_like(t)
    inside = run["measured_rad"] + config.wall_preload_rad - moved
    target = np.where(inside > 0.0, -(config.stiffness_nm_rad * inside), 0.0)
    # the true penetration at the middle of each hold interval, over which the torque of the
    # record's tick is held: a sampled spring then renders -K T (d + 1/2) of damping
    v = run["q1_velocity_rad_s"]
    depth = q1 + config.wall_preload_rad - moved + 0.5 * config.period_s * v
    contact = depth > 0.0

    def fit(mask):
        m = mask & contact
        return rendered(tau[m], depth[m], v[m])

    level_t = cocontraction_level(config, t)
    whole = fit(after)
    by_phase = {"relaxed": fit(after & (level_t == 0.0)),
                "max_level": fit(level_t >= config.max_level * (1 - 1e-9))}
    per_window = []                       # (stop - start, K rendered / K_lin) of each window
    for a, b, _, _ in windows:
        k_w = fit((t >= a) & (t < b))[0]
        k_c = float(boundary_at(theory, cocontraction_level(config, 0.5 * (a + b))))
        if k_w is not None and math.isfinite(k_c) and k_c > 0:
            per_window.append(k_w / k_c)
    rendered_fraction = np.array(per_window)
    return {
        "strategy": run["strategy"], "source": SOURCES[run["strategy"]],
        "status": run["status"], "cause": run["cause"] or None,
        "limit_cycle": bool(mask.any()),
        "time_in_cycle_s": float(mask.sum() * dt),
        "energy_in_cycle_j": float(np.sum(np.abs(tau * run["q1_velocity_rad_s"])[mask]) * dt),
        "peak_torque_nm": float(np.max(np.abs(tau[after]))) if after.any() else 0.0,
        "saturated_ticks": run["saturated_ticks"],
        "largest_cycle_amplitude_rad": max((w[3] for w in windows if in_cycle(w[2])),
                                           default=0.0),
        "transparency_mean": (float(np.mean(rendered_fraction)) if rendered_fraction.size
                              else None),
        "transparency_min": (float(np.min(rendered_fraction)) if rendered_fraction.size
                             else None),
        "time_above_boundary_s": float(np.count_nonzero(rendered_fraction > 1.0)
                                       * 0.5 * config.window_s),
        "rendered_stiffness_nm_rad": whole[0], "rendered_damping_nms_rad": whole[1],
        **{f"rendered_{q}_{phase}_{unit}": pair[i] for phase, pair in by_phase.items()
           for i, (q, unit) in enumerate((("stiffness", "nm_rad"), ("damping", "nms_rad")))},
        "commanded_transparency_mean": (float(np.mean(fraction[judged])) if judged.any()
                                        else None),
        "commanded_time_above_boundary_s": float(np.count_nonzero(fraction[judged] > 1.0)
                                                 * config.chunk_s),
        "commanded_stiffness_start_nm_rad": float(law[0, 0]),
        "commanded_stiffness_end_nm_rad": float(law[-1, 0]),
        "windows_judged": sum(1 for w in windows if w[2] != "excited"),
        "windows_not_judged": sum(1 for w in windows if w[2] == "excited"),
        "time_exciting_s": float(excited.size * config.chunk_s),
        "largest_excited_amplitude_rad": max((w[3] for w in windows if w[2] == "excited"),
                                             default=0.0),
        "estimate_confident_fraction": float(confident.mean()) if estimates else None,
        "estimate_boundary_error_median": (float(np.median(error[confident]))
                                           if estimates and confident.any() else None),
        **{f"estimate_{name}_median_nm_rad": (float(np.median(law[confident & m, 1]))
                                              if estimates and (confident & m).any() else None)
           for name, m in phases.items()},
        **{f"boundary_{name}_nm_rad": float(np.median(k_lin[m])) if m.any() else None
           for name, m in phases.items()},
        "task_error_rms_nm": float(np.sqrt(np.mean((tau - target) ** 2))),
        **(following(config, t[after], q1[after]) if config.task == "target" else {}),
        "windows": [{"start_s": a, "stop_s": b, "status": s, "amplitude_rad": amp,
                     "in_cycle": in_cycle(s)} for a, b, s, amp in windows],
        "wall_time_s": run["wall_time_s"],
    }


def run_and_score(config: AdaptiveComplianceConfig, theory: list[dict],
                  run_many: Callable[[list[str]], list[dict]],
                  run_one: Callable[[str, float], dict]) -> tuple[list[dict], list[dict]]:
    """Every strategy of ``config`` run and scored, in its order: ``run_many(names)`` runs all
    but ``fixed-damped``, then ``run_one("fixed-damped", damping)`` runs it commanded to render
    the damping the passivity strategy rendered: that damping plus the sampled spring's own
    ``K T (d + 1/2)`` (the zero-order hold and the delay render ``-K T (d + 1/2)``), unless
    ``fixed_damped_damping_nms_rad`` sets the command; the wall's own where the passivity run
    did not move enough to fit one."""
    names = list(config.strategies)
    first = [n for n in names if n != "fixed-damped"]
    runs = dict(zip(first, run_many(first), strict=True))
    rows = {n: score(config, runs[n], theory) for n in first}
    if "fixed-damped" in names:
        damping = config.fixed_damped_damping_nms_rad
        rendered_pc = rows["passivity"]["rendered_damping_nms_rad"] if damping is None else None
        if damping is None and rendered_pc is not None:
            damping = max(0.0, rendered_pc + config.stiffness_nm_rad * config.period_s
                          * (config.delay_samples + 0.5))
        if damping is None:
            damping = config.damping_nms_rad
        runs["fixed-damped"] = run_one("fixed-damped", damping)
        rows["fixed-damped"] = {**score(config, runs["fixed-damped"], theory),
                                "damping_nms_rad": damping}
    return [runs[n] for n in names], [rows[n] for n in names]


def following(config: AdaptiveComplianceConfig, t: np.ndarray, q1: np.ndarray) -> dict:
    """How the device follows the moving target ``r(t)`` (task ``target``).

    ``q1`` is fitted by least squares as ``c_0 + c_1 u(t) + g_s sin(w t) + g_c cos(w t)`` (``u``
    the co-contraction: the offset the limb's own equilibrium sets and its change as the limb
    stiffens are not the strategy's error). ``target_following_gain`` is
    ``|g_s + i g_c| / A`` (1: the limb moves with the target), ``target_lag_deg`` its phase lag,
    ``target_error_rms_rad`` the RMS of ``q1 - c_0 - c_1 u - r(t)``.
    """
    a, w = config.target_amplitude_rad, 2.0 * np.pi * config.target_frequency_hz
    if t.size < 8:
        return {"target_following_gain": None, "target_lag_deg": None,
                "target_error_rms_rad": None}
    level = cocontraction_level(config, t)
    basis = np.column_stack([np.ones_like(t), level, np.sin(w * t), np.cos(w * t)])
    coef = np.linalg.lstsq(basis, q1, rcond=None)[0]
    error = q1 - basis[:, :2] @ coef[:2] - a * np.sin(w * t)
    return {"target_following_gain": float(np.hypot(coef[2], coef[3]) / a),
            "target_lag_deg": float(-np.degrees(np.arctan2(coef[3], coef[2]))),
            "target_error_rms_rad": float(np.sqrt(np.mean(error ** 2)))}


def ranking(rows: list[dict]) -> list[str]:
    ok = [r for r in rows if r["status"] == "ok"]
    ranked = sorted(ok, key=lambda r: (r["windows_judged"] == 0, r["time_in_cycle_s"],
                                       -(r["transparency_mean"] or 0.0)))
    return [r["strategy"] for r in ranked] + [r["strategy"] for r in rows if r not in ok]


def findings(config: AdaptiveComplianceConfig, rows: list[dict], theory: list[dict]) -> list:
    """Plain statements of what the run shows, including the estimator's failures."""
    out = []
    k = config.stiffness_nm_rad
    bounds = [p["linear_boundary_nm_rad"] for p in theory]
    out.append(f"linear boundary {bounds[0]:.3g} N m/rad relaxed, {bounds[-1]:.3g} at level "
               f"{config.max_level:g}; the task asks {k:g}")
    for r in rows:
        if r["strategy"] != "scheduled" or r["estimate_confident_fraction"] is None:
            continue
        if r["estimate_confident_fraction"] == 0.0:
            out.append(f"the online estimate was never confident on the {config.device} "
                       f"device: the scheduled wall stayed at its start stiffness "
                       f"{r['commanded_stiffness_end_nm_rad']:.3g} N m/rad (it does not "
                       f"schedule here)")
            continue
        if r["estimate_confident_fraction"] < 0.5:
            out.append(f"the online estimate was confident only "
                       f"{100 * r['estimate_confident_fraction']:.0f} % of the run")
        lo, hi = r["estimate_relaxed_median_nm_rad"], r["estimate_max_level_median_nm_rad"]
        b_lo, b_hi = r["boundary_relaxed_nm_rad"], r["boundary_max_level_nm_rad"]
        if lo is not None and hi is not None and abs(hi - lo) < 0.5 * abs(b_hi - b_lo):
            out.append(f"the estimate did not follow the co-contraction: {lo:.3g} relaxed, "
                       f"{hi:.3g} at the top, where the boundary goes {b_lo:.3g} -> "
                       f"{b_hi:.3g} N m/rad; the scheduled wall stayed below the boundary "
                       f"only while (1 - margin) x its estimate did (commanded above it "
                       f"{r['commanded_time_above_boundary_s']:.2f} s)")
        elif lo is not None and hi is not None:
            out.append(f"the estimate followed the co-contraction: {lo:.3g} relaxed, {hi:.3g} "
                       f"at the top, where the boundary goes {b_lo:.3g} -> {b_hi:.3g} N m/rad "
                       f"(refreshed by a burst of its dither every {config.burst_every_s:g} s)")
            if r["commanded_time_above_boundary_s"]:
                out.append(f"the scheduled wall commanded above the linear boundary for "
                           f"{r['commanded_time_above_boundary_s']:.2f} s: its schedule lags a "
                           f"change of the boundary by up to one burst period")
    by = {r["strategy"]: r for r in rows}
    if {"passivity", "fixed-damped"} <= set(by) and by["passivity"]["status"] == "ok":
        pc, fd = by["passivity"], by["fixed-damped"]
        k, b = pc["rendered_stiffness_nm_rad"], pc["rendered_damping_nms_rad"]
        if k is not None:
            both = "also stays out of" if not fd["limit_cycle"] else "does not stay out of"
            out.append(f"the passivity controller renders {k:.3g} N m/rad and "
                       + ("no measurable damping" if b is None else f"{b:.3g} N m s/rad")
                       + f" (its wall commands {config.stiffness_nm_rad:g}); the fixed wall with "
                       f"that damping (fixed-damped, {fd['damping_nms_rad']:.3g} N m s/rad) "
                       f"{both} the limit cycle"
                       + ("" if not pc["limit_cycle"] else " (the passivity controller does "
                          "not either)"))
    for r in rows:
        if r["windows_not_judged"]:
            out.append(f"{r['strategy']}: {r['windows_not_judged']} of "
                       f"{r['windows_judged'] + r['windows_not_judged']} windows not judged for "
                       f"a cycle (its own dither ran, {r['time_exciting_s']:.2f} s; largest "
                       f"motion above 5 Hz there {1e3 * r['largest_excited_amplitude_rad']:.2g} "
                       f"mrad)")
        if r["strategy"] == "fixed" and not r["limit_cycle"] and r["time_above_boundary_s"]:
            out.append(f"the fixed wall rendered above the linear boundary for "
                       f"{r['time_above_boundary_s']:.2f} s without a limit cycle")
    return out
def headline(summary: dict) -> list[Row]:
    """The scene, one row per strategy in the ranking's order, then the findings."""
    task = summary.get("task", "wall")
    if task == "target":
        task = (f"wall moving {1e3 * summary['target_amplitude_rad']:g} mrad at "
                f"{summary['target_frequency_hz']:g} Hz")
    rows: list[Row] = [("limb, device, task", f"{summary['limb']}, {summary['device']}, "
                        f"{task}, {summary['stiffness_nm_rad']:g} N m/rad", "")]
    by_name = {r["strategy"]: r for r in summary["strategies"]}
    for rank, name in enumerate(summary["ranking"], 1):
        r = by_name[name]
        verdict = "CYCLE" if r["limit_cycle"] else "no cycle"
        if r["windows_judged"] == 0:
            verdict = ("not judged (dithering throughout)" if r["windows_not_judged"]
                       else "not judged (no window after the start-up)")
        elif r["windows_not_judged"]:
            verdict += f" in {r['windows_judged']} judged windows"
        seconds = "" if r["windows_judged"] == 0 else f"{r['time_in_cycle_s']:.2f} s in a cycle, "
        mean = r["transparency_mean"]
        shown = "n/a (no finite boundary)" if mean is None else f"{mean:.2f}"
        k, b = r.get("rendered_stiffness_nm_rad"), r.get("rendered_damping_nms_rad")
        felt = ("" if k is None else f" (renders {k:.3g} N m/rad" + (
            ")" if b is None else f", {b:.2g} N m s/rad)"))
        text = (f"{verdict}, {seconds}K/K_lin mean "
                f"{shown}{felt}, peak {r['peak_torque_nm']:.3f} N m, task RMS "
                f"{r['task_error_rms_nm']:.3f} N m")
        if r.get("target_error_rms_rad") is not None:
            text += f", target error RMS {1e3 * r['target_error_rms_rad']:.2f} mrad"
        if r["estimate_confident_fraction"] is not None:
            err = r["estimate_boundary_error_median"]
            text += (f", estimate confident {100 * r['estimate_confident_fraction']:.0f} %"
                     + ("" if err is None else f", boundary error {100 * err:.0f} %"))
        if r["status"] != "ok":
            text += f" ({r['status']})"
        rows.append((f"{rank}. {name}", text, ""))
    for i, text in enumerate(summary["findings"], 1):
        rows.append((f"finding {i}", text, ""))
    return rows
