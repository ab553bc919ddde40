"""The headline numbers of a sysid run (``summary.json``): per condition the fits' spread
over trials against MuJoCo's truth, the second pole's shift with co-contraction, and how the
fits move with the perturbation's magnitude."""

from __future__ import annotations

import math

import numpy as np

from experiments.analysis.modes import complex_poles, pole_pairs
from experiments.analysis.pole_moves import describe_direction
from experiments.framework.headline import status_with
from experiments.sysid.config import SysidConfig
from experiments.sysid.trials import SysidResult, Truth
from phantom.device import mjcf as device
from phantom.servo.encoder import counts_per_rad

__all__ = ["summarise"]

# Below this share of the response in its dominant pair, no second-order model can match the
# truth, and the fits are compared with a pair that is only part of it.
_SECOND_ORDER_SHARE = 0.9


def _stats(values) -> dict:
    v = np.asarray([x for x in values if x is not None], dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"n": 0, "median": None, "mean": None, "std": None, "min": None, "max": None}
    return {"n": int(v.size), "median": float(np.median(v)), "mean": float(np.mean(v)),
            "std": float(np.std(v, ddof=1)) if v.size > 1 else 0.0, "min": float(v.min()),
            "max": float(v.max())}


def _window_summary(fits: list[dict], truth: np.ndarray) -> dict:
    ok = [f for f in fits if f["status"] == "ok"]
    out = {"trials_fitted": len(ok), "trials_failed": len(fits) - len(ok)}
    for k, name in enumerate(("pole_1", "pole_2")):
        out[name] = {"real": _stats(f["poles"][k][0] for f in ok),
                     "imag": _stats(f["poles"][k][1] for f in ok),
                     "modulus": _stats(math.hypot(*f["poles"][k]) for f in ok)}
    for key in ("K", "tau_s", "natural_frequency_rad_s", "damping_ratio", "inertia",
                "damping", "stiffness"):
        out[key] = _stats(f[key] for f in ok)
    models = [f["model"] for f in ok]
    out["readings"] = {m: models.count(m) for m in sorted(set(models), key=str)}
    out["unstable_fits"] = sum(any(p[0] > 0 for p in f["poles"]) for f in ok)
    errors = [f["relative_error"] for f in ok]
    lin_errors = [f["linearised_arx_relative_error"] for f in ok]
    out["agreement"] = {
        "truth_poles": pole_pairs(truth),
        "relative_error": _stats(errors),
        "linearised_arx_relative_error": _stats(lin_errors),
        "reading": "relative_error: max over the two poles of |s_fit - s_true| / |s_true| "
                   "(best pairing); linearised_arx_relative_error: the same for the ARX fit of "
                   "the linearised scene's response to the same torque (model-order part)",
    }
    return out


def _second_pole_shift(conditions: list[dict], windows) -> dict | None:
    """How the pole farther from the origin moves from the lowest level to the highest."""
    if len(conditions) < 2:
        return None
    lo = min(conditions, key=lambda c: c["cocontraction"])
    hi = max(conditions, key=lambda c: c["cocontraction"])
    truth_lo = complex_poles(lo["truth_poles"])[1]
    truth_hi = complex_poles(hi["truth_poles"])[1]
    out = {"from_cocontraction": lo["cocontraction"], "to_cocontraction": hi["cocontraction"],
           "truth": {"from": pole_pairs(truth_lo)[0], "to": pole_pairs(truth_hi)[0],
                     "modulus_change_1_s": float(abs(truth_hi) - abs(truth_lo)),
                     "real_part_change_1_s": float(truth_hi.real - truth_lo.real)},
           "direction": describe_direction(complex_poles(lo["truth_poles"]),
                                           complex_poles(hi["truth_poles"])),
           "windows": []}
    for k, w in enumerate(windows):
        m_lo = lo["windows"][k]["pole_2"]["modulus"]["median"]
        m_hi = hi["windows"][k]["pole_2"]["modulus"]["median"]
        r_lo = lo["windows"][k]["pole_2"]["real"]["median"]
        r_hi = hi["windows"][k]["pole_2"]["real"]["median"]
        entry = {"window_s": w, "modulus_from": m_lo, "modulus_to": m_hi,
                 "real_from": r_lo, "real_to": r_hi}
        if None not in (m_lo, m_hi):
            entry["modulus_change_1_s"] = m_hi - m_lo
            entry["same_direction_as_truth"] = bool(
                np.sign(m_hi - m_lo) == np.sign(abs(truth_hi) - abs(truth_lo)))
        out["windows"].append(entry)
    return out


def _share(truth: Truth, compensation: str) -> float:
    modes = truth.limb_alone if compensation == "full" else truth.coupled
    return float(modes["dominant_share"])


def summarise(result: SysidResult) -> dict:
    """The headline numbers of a run as a JSON-friendly dict (``summary.json``)."""
    cfg = result.config
    conditions = []
    worst: dict[str, float] = {}
    for cond in result.conditions:
        reference = cond.truth.reference(cfg.device_compensation)
        trials = []
        for trial in cond.trials:
            for key, value in trial.residuals.items():
                worst[key] = max(worst.get(key, 0.0), value)
            trials.append({"seed": trial.seed, "status": trial.status, "cause": trial.cause,
                           "saturated_steps": trial.saturated_steps,
                           "max_abs_q1_rad": float(np.max(np.abs(trial.q1_rad - trial.q1_rad[0]))),
                           "max_abs_pad_deflection_m": float(np.max(np.abs(
                               trial.pad_deflection_m))),
                           "residuals": trial.residuals, "fits": trial.fits})
        windows = []
        for k, w in enumerate(cfg.window_s):
            fits = [t.fits[k] for t in cond.trials if len(t.fits) > k]
            windows.append({"window_s": w, "sample_time_s": cfg.sample_times()[k],
                            **_window_summary(fits, reference)})
        entry = {
            "cocontraction": cond.level, "perturbation_std_nm": cond.perturbation_std_nm,
            "label": cond.label, "excitation": cond.excitation,
            "operating_point": cond.operating_point,
            "truth": {"compared_with": "limb_alone" if cfg.device_compensation == "full"
                      else "coupled", "coupled": cond.truth.coupled,
                      "limb_alone": cond.truth.limb_alone},
            "truth_poles": pole_pairs(reference),
            "truth_is_second_order": bool(_share(cond.truth, cfg.device_compensation)
                                          >= _SECOND_ORDER_SHARE),
            "windows": windows, "trials": trials}
        if cond.greybox is not None:
            entry["greybox"] = cond.greybox
        conditions.append(entry)
    first = [c for c in conditions if c["perturbation_std_nm"] == cfg.magnitudes[0]]
    out = {
        "status": status_with("ok", (t["status"] for c in conditions for t in c["trials"]),
                              "trials"),
        "limb": cfg.limb,
        "limb_damping_nms_rad": float(cfg.limb_preset().damping_nms_rad),
        "device_compensation": cfg.device_compensation,
        "coupling": "rigid weld" if cfg.pad_stiffness_n_m is None else
        f"pad {cfg.pad_stiffness_n_m:g} N/m, {cfg.pad_damping_ns_m:g} N s/m",
        "arx_sample_time_s": list(cfg.sample_times()),
        "device_q1_inertia_kgm2": result.device_q1_inertia_kgm2,
        "device_q1_damping_nms": result.device_q1_damping_nms,
        "encoder_resolution_rad": 1.0 / counts_per_rad(
            float(result.model.actuator(device.MOTOR_JOINTS[0]).gear[0])),
        "coupling_residuals_max": worst,
        "perturbation_std_nm": list(cfg.magnitudes),
        "second_pole_shift": _second_pole_shift(first, cfg.window_s),
        "conditions": conditions,
        "wall_time_s": result.wall_time_s,
        "units": {"poles": "1/s, [real, imag]", "K": "rad/(N m s) at q1", "tau_s": "s",
                  "inertia": "kg m^2 at q1", "damping": "N m s/rad at q1",
                  "stiffness": "N m/rad at q1", "perturbation_std_nm": "N m at the motor shaft"},
    }
    if len(cfg.magnitudes) > 1:
        out["second_pole_shift_reading"] = (
            f"over the co-contraction levels at perturbation_std_nm={cfg.magnitudes[0]:g}; "
            "second_pole_shift_by_magnitude has every magnitude")
        out["second_pole_shift_by_magnitude"] = [
            {"perturbation_std_nm": m, **(_second_pole_shift(
                [c for c in conditions if c["perturbation_std_nm"] == m], cfg.window_s) or {})}
            for m in cfg.magnitudes]
        out["magnitude_effect"] = _magnitude_effect(conditions, cfg)
    if result.greybox_wall_time_s is not None:
        out["greybox"] = {"structure": cfg.greybox_structure, "trials": cfg.greybox_trials,
                          "duration_s": cfg.greybox_duration_s,
                          "starts": list(cfg.greybox_starts),
                          "wall_time_s": result.greybox_wall_time_s,
                          "units": {"stiffness": "N m/rad", "damping": "N m s/rad",
                                    "inertia": "kg m^2", "reading": "about the studied hinge"}}
    return out


_MAGNITUDE_KEYS = ("natural_frequency_rad_s", "damping_ratio", "stiffness", "damping",
                   "inertia", "K", "tau_s")


def _magnitude_effect(conditions: list[dict], cfg: SysidConfig) -> list[dict]:
    """Per level and window: the median fit at each magnitude, and smallest-to-largest ratios.

    The truth (a linearisation at the operating point) is the same for every magnitude; what
    moves is the fits: friction, quantisation, saturation and the limb's nonlinearity.
    """
    out = []
    for level in dict.fromkeys(c["cocontraction"] for c in conditions):
        rows = sorted((c for c in conditions if c["cocontraction"] == level),
                      key=lambda c: c["perturbation_std_nm"])
        windows = []
        for k, w in enumerate(cfg.window_s):
            by = []
            for c in rows:
                win = c["windows"][k]
                entry = {"perturbation_std_nm": c["perturbation_std_nm"],
                         "pole_2_modulus": win["pole_2"]["modulus"]["median"],
                         "pole_2_real": win["pole_2"]["real"]["median"],
                         "relative_error": win["agreement"]["relative_error"]["median"],
                         "saturated_steps": sum(t["saturated_steps"] for t in c["trials"]),
                         "max_abs_q1_rad": max(t["max_abs_q1_rad"] for t in c["trials"])}
                entry.update({key: win[key]["median"] for key in _MAGNITUDE_KEYS})
                by.append(entry)
            ratios = {}
            for key in ("pole_2_modulus", "natural_frequency_rad_s", "stiffness", "damping",
                        "inertia"):
                lo, hi = by[0][key], by[-1][key]
                ratios[key] = hi / lo if lo not in (None, 0) and hi is not None else None
            windows.append({"window_s": w, "by_magnitude": by,
                            "largest_over_smallest": ratios})
        out.append({"cocontraction": level, "truth_poles": rows[0]["truth_poles"],
                    "windows": windows})
    return out
