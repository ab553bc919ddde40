"""When does a sampled virtual wall start to buzz? MuJoCo against the exact sampled-data theory.

``testbed run virtual-wall`` renders a unilateral virtual wall (:class:`phantom.controllers.builtin.
VirtualWall`, ``F = -(K x + B v)`` while ``x > 0``) on the 1-DOF slider of
``models/device_1dof`` through the sampled servo (:class:`phantom.servo.loop.ServoLoop`: encoder,
backward-difference velocity, delay, saturation, zero-order hold), with the person pressing the
device into the wall with a steady ``push_n`` through a limb (``coupling``: none, rigid, or a
compliant pad). It reports:

``k_crit_theory``
    the exact critical stiffness of the linearised sampled loop (wall engaged), by bisection on
    the spectral radius (:func:`experiments.analysis.sampled_theory.critical_stiffness`), and the
    frequency of the critical eigenvalue;
``k_crit_sim``
    the stiffness at which the MuJoCo simulation starts a sustained oscillation: bisection,
    from a bracket ``[k_theory / search_bracket, k_theory * search_bracket]`` (widened until it
    brackets), on the verdict of :func:`experiments.analysis.limit_cycle.detect_limit_cycle` on the
    device position over ``[settle_s, duration_s]``. Each run starts at the static equilibrium
    with the device deeper by ``initial_offset_fraction`` of it; a run is *unstable* when the
    oscillation does not decay faster than ``growth_rate_tolerance_per_s`` over the window (verdict
    ``limit_cycle`` or ``diverged``). The search stops when the bracket is narrower than
    ``search_tolerance`` (relative) and reports its geometric centre. With ``friction_n = 0``
    and ``encoder_resolution_m = 0`` the model is the theory's (linear while the wall stays
    engaged), and the two must agree within 2 % (``linear_limit_agrees``);
``limit_cycle``
    the saturated oscillation at ``above_factor * k_crit_sim``: the device bounces off the
    wall (the unilateral wall is what bounds it), amplitude and frequency from the last 40 % of
    a ``limit_cycle_duration_s`` run; ``below`` is the same at ``below_factor * k_crit_sim``;
``bounds``
    Colgate and Schenkel's passivity bound (``b > K T/2 + |B|``, with delay their frequency
    condition; device damping only), which must be below both critical values
    (``passivity_conservative``), the Gil/Hulin stability estimate
    ``(b + B)/(T (d + 1/2))`` with the limb's damping for a rigid limb and the pad's for a pad
    (the stiff-limb limit ``2 (b + b_pad)/T`` at ``d = 0``), the Abbott-Okamura bound when
    friction and quantisation are on, and the exact closed forms where they exist;
``sweep``
    with a limb, ``k_crit`` against the limb's stiffness (``limb_stiffness_sweep_n_m``) in
    theory and simulation, each point a job of :func:`experiments.framework.sweep.run_jobs`
    (parallel over ``workers``, checkpointed and resumable under ``testbed run``): behind a
    compliant pad the dependence is not monotonic (docs/design.md section 5): once the limb is much
    stiffer than the pad its damping is hidden and ``K_crit`` falls toward ``2 (b + b_pad)/T``.

``controller=package.module:Name``
    a user's controller renders the wall instead (:mod:`experiments.scenes.wall_1dof_law`): the
    search sets its constructor keyword ``controller_stiffness_key``, so ``k_crit_sim`` and
    ``k_crit_theory`` are values of that keyword in its own units; each run starts at the
    law's static equilibrium against the push, and the theory is the exact sampled loop with
    the law linearised there (:func:`experiments.virtual_wall.theory.critical_value`). The
    bounds are the built-in wall's and are left out (a note); ``controller`` in the summary
    records the law's linearised ``K`` and ``B`` at ``k_crit_theory``.

Status: ``ok`` when the search brackets an onset; otherwise ``diverged`` (the simulation is
unstable down to the smallest stiffness tried and diverges below it, e.g. with a negative wall
damping, where the theory too is unstable at every stiffness: ``k_crit_theory`` 0) or
``no_onset_found``, both with a ``cause`` naming what the theory and the search found. When the
theory has no finite, positive ``k_crit`` the search starts from the centre of the range it
tried.

Files: ``summary.json``, ``virtual_wall.png`` (position below/above ``k_crit``, the spectral
radius against ``K`` with both critical values and the bounds, the sweep), ``trace.npz`` (the
below and above runs), ``recording.rrd`` (their traces and the 3D slider).

Parameter names carry their units (``device_mass_kg``); the same names without the unit are
accepted as aliases and folded into them (``--set device_mass=0.2`` is ``device_mass_kg=0.2``), see
:data:`SHORT_NAMES`.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from experiments.framework.headline import Row
from experiments.framework.plots import loop_figures
from experiments.framework.sweep import Checkpoints, checkpoint_key, run_jobs
from experiments.scenes.wall_1dof import search_critical_stiffness
from experiments.virtual_wall.config import VirtualWallConfig
from experiments.virtual_wall.figure import log_wall_recording, wall_figure
from experiments.virtual_wall.search import limit_cycle_summary, long_run, pair_trace
from experiments.virtual_wall.theory import (
    critical_value,
    open_loop,
    predict,
    radius_at,
    search_start,
    sim_over_theory,
    theory_text,
    wall_bounds,
)

__all__ = ["limb_sweep", "run_virtual_wall", "headline"]


def _sweep_point(job) -> tuple[dict, None]:
    """One point of the limb-stiffness sweep: theory and simulated onset (in a worker)."""
    config, limb_stiffness = job
    cfg = replace(config, limb_stiffness_n_m=limb_stiffness)
    theory = predict(cfg)
    search = search_critical_stiffness(cfg, search_start(cfg, theory))
    sim = search["k_crit_sim"]
    return {"limb_stiffness_n_m": limb_stiffness, **theory, "k_crit_sim": sim,
            "ratio": sim_over_theory(sim, theory["k_crit_theory"]),
            "frequency_sim_hz": search["frequency_hz"], "simulations": len(search["runs"]),
            "note": search["note"], "wall_time_s": search["wall_time_s"]}, None


def _direction_changes(values) -> int:
    signs = np.sign(np.diff(np.asarray(values, dtype=float)))
    signs = signs[signs != 0]
    return int(np.count_nonzero(np.diff(signs)))


def store_key(config: VirtualWallConfig) -> str:
    """The key of the limb sweep's checkpoints: the resolved config but the run-only fields
    (:func:`experiments.framework.sweep.checkpoint_key`)."""
    return checkpoint_key("virtual-wall", config.resolved())


def limb_sweep(config: VirtualWallConfig, *, checkpoint_dir: Path | None = None,
               progress: bool = True) -> dict:
    """``k_crit`` against the limb's stiffness, theory and simulation (module docstring).

    Returns the points, a fine theory curve, the stiff-limb limit ``2 (b + b_pad)/T`` (the
    built-in wall only) and
    whether each curve changes direction (``nonmonotonic_*``: at least one rise and one fall).
    """
    config = config.resolved()
    stiffnesses = [float(k) for k in config.limb_stiffness_sweep_n_m]
    jobs = [(config, k) for k in stiffnesses]
    keys = [f"limb_{k!r}" for k in stiffnesses]
    store = None if checkpoint_dir is None else Checkpoints(checkpoint_dir, store_key(config))
    order = sorted(range(len(jobs)), key=lambda i: -stiffnesses[i])
    results = run_jobs(_sweep_point, jobs, keys, workers=config.workers, checkpoints=store,
                       order=order, desc="virtual-wall sweep", progress=progress)
    points = [record for record, _ in results]
    lo = max(min(stiffnesses), 1.0) / 3.0 if stiffnesses else 10.0
    hi = max(stiffnesses) * 3.0 if stiffnesses else 1e6
    curve_k = np.geomspace(lo, hi, 61)
    curve = [critical_value(replace(config, limb_stiffness_n_m=float(k))).stiffness_n_m
             for k in curve_k]
    theory = [p["k_crit_theory"] for p in points]
    sim = [p["k_crit_sim"] for p in points]
    # the built-in wall's K (a user's keyword need not be a stiffness in N/m)
    limit = (2.0 * (config.device_damping_ns_m + config.pad_damping_ns_m) / config.period_s
             if config.coupling == "pad" and not config.user_controller else None)
    return {
        "points": points,
        "theory_curve": {"limb_stiffness_n_m": curve_k.tolist(), "k_crit_theory": curve},
        "stiff_limb_limit_n_m": limit,
        "nonmonotonic_theory": _direction_changes(theory) > 0,
        "nonmonotonic_sim": None if None in sim else _direction_changes(sim) > 0,
        "max_relative_error": None if None in sim or not all(0 < t < math.inf for t in theory)
        else float(max(abs(s / t - 1.0) for s, t in zip(sim, theory, strict=True))),
    }



# --- the experiment ------------------------------------------------------------------------


def run_virtual_wall(config: VirtualWallConfig, folder: Path, *, spawn: bool = False,
                     checkpoint_dir: Path | None = None) -> dict:
    """Theory, simulated onset, limit cycle, bounds and sweep into ``folder``; the summary."""
    config = config.resolved()
    start = time.perf_counter()
    theory = predict(config)
    k_theory = theory["k_crit_theory"]
    k_start = search_start(config, theory)
    search = search_critical_stiffness(config, k_start)
    k_sim = search["k_crit_sim"]
    model = config.model()
    k_ref = k_sim if k_sim is not None else k_start
    below = long_run(config, config.below_factor * k_ref, model)
    above = long_run(config, config.above_factor * k_ref, model)
    extra = None
    if config.wall_stiffness_n_m is not None:
        extra = long_run(config, config.wall_stiffness_n_m, model)
    sweep = None
    if config.coupling != "none" and config.limb_stiffness_sweep_n_m:
        t0 = time.perf_counter()
        sweep = limb_sweep(config, checkpoint_dir=checkpoint_dir)
        sweep["wall_time_s"] = time.perf_counter() - t0

    ratio = sim_over_theory(k_sim, k_theory)
    bounds = wall_bounds(config, k_theory, k_sim)
    if k_sim is not None:
        status = "ok"
    elif search["note"].startswith("unstable") and below.verdict.status == "diverged":
        status = "diverged"
    else:
        status = "no_onset_found"
    unit = stiffness_unit(config)
    summary = {
        "status": status,
        "cause": None if k_sim is not None else (
            f"no onset of the oscillation: {theory_text(theory, *_searched(config))}; "
            f"simulation: {search['note']}, and {below.verdict.status} at "
            f"{below.stiffness_n_m:.4g} {unit}".rstrip()),
        "k_crit_sim": k_sim,
        "k_crit_theory": k_theory,
        "ratio": ratio,
        "relative_error": None if ratio is None else ratio - 1.0,
        "stiffness_unit": unit,
        "controller": controller_summary(config, theory),
        "passivity_control": config.passivity_control,
        "linear_limit": config.linear,
        "linear_limit_agrees": (None if not config.linear or ratio is None
                                else bool(abs(ratio - 1.0) < 0.02)),
        "frequency_theory_hz": theory["frequency_theory_hz"],
        "frequency_sim_hz": search["frequency_hz"],
        "critical_eigenvalue": theory["critical_eigenvalue"],
        "limit_cycle": limit_cycle_summary(above),
        "below": limit_cycle_summary(below),
        "bounds": bounds,
        "search": {k: search[k] for k in ("bracket", "runs", "note", "wall_time_s")},
    }
    if extra is not None:
        summary["at_wall_stiffness"] = {
            **limit_cycle_summary(extra),
            "spectral_radius_theory": radius_at(config, extra.stiffness_n_m)[0]}
    if sweep is not None:
        summary["sweep"] = sweep
    pair_trace(below, above).save(folder / "trace.npz")
    wall_figure(config, summary, below, above, folder / "virtual_wall.png")
    loop_figures({f"K = {f:g} k_crit = {f * k_start:.4g} {unit}": open_loop(config, f * k_start)
                  for f in (config.below_factor, 1.0, config.above_factor)}, folder,
                 "virtual wall: sampled open loop L = C P (wall engaged)")
    log_wall_recording(config, model, below, above, folder / "recording.rrd", spawn=spawn)
    summary["wall_time_s"] = time.perf_counter() - start
    return summary


def stiffness_unit(config: VirtualWallConfig) -> str:
    """The unit of the stiffness searched: N/m for the built-in wall; a user's keyword is in
    its own units (shown without one)."""
    return "" if config.user_controller else "N/m"


def _searched(config: VirtualWallConfig) -> tuple[str, str]:
    if config.user_controller:
        return f"controller.{config.controller_stiffness_key}", ""
    return "wall stiffness", "N/m"


def controller_summary(config: VirtualWallConfig, theory: dict) -> dict:
    """Which controller rendered the wall: its name, arguments (without the searched keyword),
    the keyword the search set, and for a user's the law linearised at ``k_crit_theory``."""
    out = {"name": config.controller, "user": config.user_controller}
    if config.user_controller:
        out.update(arguments=dict(config.controller_params),
                   stiffness_key=config.controller_stiffness_key,
                   linearised_at_k_crit_theory=theory.get("linearised"))
        if (theory.get("linearised") or {}).get("stateful"):
            out["note"] = ("the law's state changed under the linearisation's probe: the "
                           "theory closes the loop with its instantaneous response from its "
                           "initial state only, not with its state's dynamics")
    else:
        out.update(damping_ns_m=config.wall_damping_ns_m)
    return out


def headline(summary: dict) -> list[Row]:
    """Both critical stiffnesses, their ratio, the limit cycle above and the sweep's range."""
    lc = summary["limit_cycle"]
    unit = summary.get("stiffness_unit", "N/m")
    ctrl = summary.get("controller") or {}
    if ctrl.get("user"):
        name = f"{ctrl['name']} {ctrl['stiffness_key']}"
        rows: list[Row] = [
            (f"k_crit ({name}), simulated", summary["k_crit_sim"], unit),
            (f"k_crit ({name}), linearised sampled-data theory", summary["k_crit_theory"],
             unit),
            ("its linearised K at k_crit, theory",
             (ctrl.get("linearised_at_k_crit_theory") or {}).get("stiffness_n_m"), "N/m")]
    else:
        rows = [
            ("k_crit, simulated", summary["k_crit_sim"], unit),
            ("k_crit, exact sampled-data theory", summary["k_crit_theory"], unit)]
    rows += [
        ("ratio simulated / theory", summary["ratio"], ""),
        ("frequency at k_crit, theory", summary["frequency_theory_hz"], "Hz"),
        ("frequency at k_crit, simulated", summary["frequency_sim_hz"], "Hz"),
        (f"verdict at {lc['wall_stiffness_n_m']:.4g} {unit}".rstrip(), lc["status"], ""),
        ("limit cycle amplitude", lc.get("amplitude_m"), "m"),
        ("limit cycle frequency", lc.get("frequency_hz"), "Hz"),
    ]
    if summary["linear_limit_agrees"] is not None:
        rows.append(("linear limit agrees within 2 %", summary["linear_limit_agrees"], ""))
    if summary.get("cause"):
        rows.append(("cause", summary["cause"], ""))
    for p in (summary.get("sweep") or {}).get("points", []):
        rows.append((f"sweep: limb {p['limb_stiffness_n_m']:.4g} N/m, k_crit sim / theory",
                     f"{_g(p.get('k_crit_sim'))} / {_g(p.get('k_crit_theory'))}", unit))
    return rows


def _g(value) -> str:
    return "-" if value is None else f"{value:.4g}"
