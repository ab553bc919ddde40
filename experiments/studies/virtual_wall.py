"""When does a sampled virtual wall start to buzz? MuJoCo against the exact sampled-data theory.

``testbed run virtual-wall`` renders a unilateral virtual wall (:class:`phantom.controllers.
VirtualWall`, ``F = -(K x + B v)`` while ``x > 0``) on the 1-DOF slider of
``models/device_1dof`` through the sampled servo (:class:`phantom.servo.ServoLoop`: encoder,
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
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np

from experiments.analysis.limit_cycle import LimitCycleVerdict, detect_limit_cycle
from experiments.analysis.sampled_theory import (
    abbott_okamura_bound,
    critical_stiffness,
    effective_damping,
    gil_hulin_bound,
    mass_critical_stiffness,
    mass_damper_critical_stiffness,
    passivity_bound,
    reference_stiffness,
    spectral_radius,
    static_equilibrium,
)
from experiments.configs.virtual_wall import SHORT_NAMES, VirtualWallConfig
from experiments.framework.config import config_to_dict
from experiments.framework.headline import Row
from experiments.framework.plots import loop_figures, save_figure
from experiments.framework.progress import progress as _progress
from experiments.framework.sweep import Checkpoints, config_key, run_jobs
from experiments.framework.trace import Trace
from experiments.scenes.device_1dof import device_1dof_model, device_1dof_spec
from phantom.controllers import PassivityController, VirtualWall
from phantom.servo import ServoLoop, ServoRecord

__all__ = ["SHORT_NAMES", "VirtualWallConfig", "WallRun", "device_1dof_spec",
           "device_1dof_model", "simulate_wall", "is_unstable", "search_critical_stiffness",
           "limb_sweep", "open_loop", "run_virtual_wall", "headline"]

# --- one simulation ------------------------------------------------------------------------


@dataclass
class WallRun:
    """One closed-loop run at wall stiffness ``stiffness_n_m`` and its verdict."""

    stiffness_n_m: float
    record: ServoRecord
    verdict: object
    wall_time_s: float

    @property
    def unstable(self) -> bool:
        return is_unstable(self.verdict)

    def trace(self, suffix: str = "") -> Trace:
        r = self.record
        tr = Trace(r.time_s)
        tr.add(f"position{suffix}", r.position[:, 0], "m", "device position (into the wall > 0)")
        tr.add(f"measured{suffix}", r.measured[:, 0], "m", "encoder reading")
        tr.add(f"velocity{suffix}", r.velocity[:, 0], "m/s", "servo velocity estimate")
        tr.add(f"force{suffix}", r.applied[:, 0], "N", "motor force held over the tick")
        return tr


def is_unstable(verdict) -> bool:
    """A sustained or growing oscillation (``limit_cycle`` or ``diverged``)."""
    return verdict.status in ("limit_cycle", "diverged")


def _initial_state(config: VirtualWallConfig, model, data, stiffness: float) -> float:
    """Put the model at rest at the equilibrium with the device ``initial_offset_fraction``
    deeper; the wall force at the equilibrium (the command the servo starts holding)."""
    loop = config.loop()
    x, xl = static_equilibrium(loop, stiffness, config.push_n)
    mujoco.mj_resetData(model, data)
    x0 = x * (1.0 + config.initial_offset_fraction)
    data.qpos[model.joint("device").qposadr[0]] = x0
    if config.coupling == "pad":
        data.qpos[model.joint("pad").qposadr[0]] = xl - x0
    mujoco.mj_forward(model, data)
    return -stiffness * x


def simulate_wall(config: VirtualWallConfig, stiffness_n_m: float, duration_s: float, *,
                  window: tuple[float, float] | None = None,
                  rate_tolerance_per_s: float | None = None,
                  model: mujoco.MjModel | None = None) -> WallRun:
    """Run the servo-rendered wall at ``stiffness_n_m`` for ``duration_s``; the run and the
    verdict of :func:`detect_limit_cycle` on the device position over ``window`` (default
    ``[settle_s, end]``) with ``rate_tolerance_per_s`` (1/s; default the config's
    ``growth_rate_tolerance_per_s``)."""
    config = config.resolved()
    model = model if model is not None else config.model()
    data = mujoco.MjData(model)
    controller = VirtualWall(stiffness_n_m, config.wall_damping_ns_m)
    if config.passivity_control:
        controller = PassivityController(controller, max_damping=config.passivity_damping_cap)
    servo = ServoLoop(model, controller, joints=["device"], actuators=["motor"],
                      period_s=config.period_s, delay_samples=config.delay_samples,
                      encoder_resolution=config.encoder_resolution_m,
                      velocity_cutoff_hz=config.velocity_cutoff_hz)
    start = time.perf_counter()
    held = _initial_state(config, model, data, stiffness_n_m)
    record = servo.run(data, duration_s, initial_command=held, max_abs_position=0.09)
    wall = time.perf_counter() - start
    t = record.time_s
    if window is None:
        window = (config.settle_s, float(t[-1]) if t.size else duration_s)
    tol = config.growth_rate_tolerance_per_s if rate_tolerance_per_s is None \
        else rate_tolerance_per_s
    if record.status != "ok" or t.size < 32 or window[0] >= t[-1]:
        verdict = LimitCycleVerdict("diverged", math.nan, math.nan, math.nan,
                                    record.cause or "run too short to analyse")
    else:
        verdict = detect_limit_cycle(t, record.position[:, 0], window=window,
                                     min_amplitude=config.min_amplitude_m,
                                     divergence_amplitude=0.05, rate_tolerance_per_s=tol,
                                     unit="m")
    return WallRun(float(stiffness_n_m), record, verdict, wall)


# --- the search ----------------------------------------------------------------------------


def search_critical_stiffness(config: VirtualWallConfig, k_start: float, *,
                              max_widenings: int = 8) -> dict:
    """Bisect the wall stiffness at which the simulation starts a sustained oscillation.

    Starts from ``[k_start / f, k_start * f]`` (``f = search_bracket``), widens by ``f`` until
    the lower end is stable and the upper unstable (at most ``max_widenings`` times each),
    then halves the bracket (geometrically) until it is ``search_tolerance`` wide.

    Returns
    -------
    dict
        ``k_crit_sim`` (the bracket's geometric centre; ``None`` if no bracket was found),
        ``bracket``, ``runs`` (each stiffness tried with its verdict and growth ratio),
        ``frequency_hz`` (of the unstable end), ``wall_time_s``.
    """
    config = config.resolved()
    model = config.model()
    f = config.search_bracket
    runs = []
    unstable_at: dict[float, object] = {}

    def unstable(k: float) -> bool:
        run = simulate_wall(config, k, config.duration_s, model=model)
        runs.append({"stiffness_n_m": k, "status": run.verdict.status,
                     "growth_ratio": run.verdict.growth_ratio,
                     "growth_rate_per_s": run.verdict.growth_rate_per_s,
                     "growth_rate_se_per_s": run.verdict.growth_rate_se_per_s,
                     "frequency_hz": run.verdict.frequency_hz, "wall_time_s": run.wall_time_s})
        if run.unstable:
            unstable_at[k] = run.verdict
        bar.update()
        return run.unstable

    with _progress("virtual-wall search", unit="run") as bar:
        start = time.perf_counter()
        lo, hi = k_start / f, k_start * f
        note = ""
        for _ in range(max_widenings):
            if not unstable(lo):
                break
            hi, lo = lo, lo / f
        else:
            note = f"unstable down to {lo:.4g} N/m"
        if not note:
            for _ in range(max_widenings):
                if unstable(hi):
                    break
                lo, hi = hi, hi * f
            else:
                note = f"stable up to {hi:.4g} N/m"
        if note:
            return {"k_crit_sim": None, "bracket": [lo, hi], "runs": runs, "frequency_hz": None,
                    "note": note, "wall_time_s": time.perf_counter() - start}
        while hi / lo - 1.0 > config.search_tolerance:
            mid = math.sqrt(lo * hi)
            if unstable(mid):
                hi = mid
            else:
                lo = mid
        return {"k_crit_sim": math.sqrt(lo * hi), "bracket": [lo, hi], "runs": runs,
                "frequency_hz": unstable_at[hi].frequency_hz, "note": "",
                "wall_time_s": time.perf_counter() - start}


def _theory(config: VirtualWallConfig) -> dict:
    crit = critical_stiffness(config.loop())
    return {"k_crit_theory": crit.stiffness_n_m, "frequency_theory_hz": crit.frequency_hz,
            "critical_eigenvalue": [crit.eigenvalue.real, crit.eigenvalue.imag],
            "theory_bracket_n_m": [float(k) for k in crit.bracket]}


def _search_start(config: VirtualWallConfig, theory: dict) -> float:
    """Where the simulated search starts: ``k_crit_theory``; or, when the theory finds the loop
    unstable (stable) at every stiffness it tried (``k_crit_theory`` 0 or inf, e.g. with a
    negative wall damping), the centre of the range it tried
    (:func:`experiments.analysis.sampled_theory.reference_stiffness`)."""
    k = theory["k_crit_theory"]
    return k if 0.0 < k < math.inf else reference_stiffness(config.loop())


def _theory_text(theory: dict) -> str:
    """The theory's answer in words (the cause of a run without an onset)."""
    k = theory["k_crit_theory"]
    lo, hi = theory["theory_bracket_n_m"]
    if k == 0.0:
        return (f"theory: the sampled loop is unstable at every wall stiffness, down to "
                f"{hi:.4g} N/m (the smallest tried)")
    if k == math.inf:
        return (f"theory: the sampled loop is stable at every wall stiffness, up to {lo:.4g} N/m "
                f"(the largest tried)")
    return f"theory: k_crit {k:.4g} N/m"


def _ratio(k_sim: float | None, k_theory: float) -> float | None:
    """``k_sim / k_theory``; ``None`` without an onset or a finite, positive theory."""
    return k_sim / k_theory if k_sim is not None and 0.0 < k_theory < math.inf else None


def _sweep_point(job) -> tuple[dict, None]:
    """One point of the limb-stiffness sweep: theory and simulated onset (in a worker)."""
    config, limb_stiffness = job
    cfg = replace(config, limb_stiffness_n_m=limb_stiffness)
    theory = _theory(cfg)
    search = search_critical_stiffness(cfg, _search_start(cfg, theory))
    sim = search["k_crit_sim"]
    return {"limb_stiffness_n_m": limb_stiffness, **theory, "k_crit_sim": sim,
            "ratio": _ratio(sim, theory["k_crit_theory"]),
            "frequency_sim_hz": search["frequency_hz"], "simulations": len(search["runs"]),
            "note": search["note"], "wall_time_s": search["wall_time_s"]}, None


def _direction_changes(values) -> int:
    signs = np.sign(np.diff(np.asarray(values, dtype=float)))
    signs = signs[signs != 0]
    return int(np.count_nonzero(np.diff(signs)))


def limb_sweep(config: VirtualWallConfig, *, checkpoint_dir: Path | None = None,
               progress: bool = True) -> dict:
    """``k_crit`` against the limb's stiffness, theory and simulation (module docstring).

    Returns the points, a fine theory curve, the stiff-limb limit ``2 (b + b_pad)/T`` and
    whether each curve changes direction (``nonmonotonic_*``: at least one rise and one fall).
    """
    config = config.resolved()
    stiffnesses = [float(k) for k in config.limb_stiffness_sweep_n_m]
    jobs = [(config, k) for k in stiffnesses]
    keys = [f"limb_{k!r}" for k in stiffnesses]
    store = None
    if checkpoint_dir is not None:
        data = {k: v for k, v in config_to_dict(config).items()
                if k not in ("workers", "scene_rate_hz")}
        store = Checkpoints(checkpoint_dir, config_key({"experiment": "virtual-wall", **data}))
    order = sorted(range(len(jobs)), key=lambda i: -stiffnesses[i])
    results = run_jobs(_sweep_point, jobs, keys, workers=config.workers, checkpoints=store,
                       order=order, desc="virtual-wall sweep", progress=progress)
    points = [record for record, _ in results]
    loop = config.loop()
    lo = max(min(stiffnesses), 1.0) / 3.0 if stiffnesses else 10.0
    hi = max(stiffnesses) * 3.0 if stiffnesses else 1e6
    curve_k = np.geomspace(lo, hi, 61)
    curve = [critical_stiffness(loop.with_limb_stiffness(k)).stiffness_n_m for k in curve_k]
    theory = [p["k_crit_theory"] for p in points]
    sim = [p["k_crit_sim"] for p in points]
    limit = (2.0 * (config.device_damping_ns_m + config.pad_damping_ns_m) / config.period_s
             if config.coupling == "pad" else None)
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


def _bounds(config: VirtualWallConfig, k_theory: float, k_sim: float | None) -> dict:
    loop = config.loop()
    b, T, d, B = (config.device_damping_ns_m, config.period_s, config.delay_samples,
                  config.wall_damping_ns_m)
    passive = passivity_bound(b, T, B, d)
    out = {
        "passivity_n_m": passive,
        "passivity_conservative": bool(passive < k_theory and (k_sim is None or passive < k_sim)),
        "gil_hulin_n_m": gil_hulin_bound(effective_damping(loop), T, d, B),
        "gil_hulin_damping_ns_m": effective_damping(loop),
    }
    if config.friction_n > 0 and config.encoder_resolution_m > 0:
        out["abbott_okamura_n_m"] = abbott_okamura_bound(b, T, config.friction_n,
                                                         config.encoder_resolution_m)
    if config.coupling == "none" and d == 0 and config.velocity_cutoff_hz is None:
        if B == 0 and b > 0:
            out["exact_mass_damper_n_m"] = mass_damper_critical_stiffness(
                config.device_mass_kg, b, T)
        if b == 0 and B > 0:
            out["exact_mass_n_m"] = mass_critical_stiffness(config.device_mass_kg, B, T)
    return out


def open_loop(config: VirtualWallConfig, stiffness_n_m: float):
    """The sampled open loop ``L(z) = C(z) P(z)`` of the engaged wall at ``stiffness_n_m``:
    :func:`experiments.analysis.sampled_theory.wall_controller` (delay, stiffness, damping on the
    backward difference) times the zero-order-hold plant
    (:func:`experiments.analysis.sampled_theory.discrete_plant`), a discrete
    ``control.TransferFunction`` whose closed loop ``1 / (1 + L)`` has the spectral radius of
    :func:`experiments.analysis.sampled_theory.spectral_radius`."""
    from experiments.analysis.sampled_theory import discrete_plant, wall_controller

    loop = config.loop()
    return wall_controller(loop, stiffness_n_m) * discrete_plant(loop)


def _limit_cycle_summary(run: WallRun) -> dict:
    v = run.verdict.as_dict()
    return {"wall_stiffness_n_m": run.stiffness_n_m, "status": v["status"],
            "amplitude_m": v["amplitude"], "frequency_hz": v["frequency_hz"],
            "growth_ratio": v["growth_ratio"], "growth_rate_per_s": v["growth_rate_per_s"],
            "growth_rate_se_per_s": v["growth_rate_se_per_s"], "cause": v["cause"],
            "wall_time_s": run.wall_time_s}


def _long_run(config: VirtualWallConfig, k: float, model) -> WallRun:
    d = config.limit_cycle_duration_s
    return simulate_wall(config, k, d, window=(0.6 * d, d - config.period_s),
                         rate_tolerance_per_s=0.05, model=model)


def _pair_trace(below: WallRun, above: WallRun) -> Trace:
    """The below and above runs on one time base (a run cut short is padded with nan)."""
    runs = {"_below": below, "_above": above}
    longest = max(runs.values(), key=lambda r: r.record.time_s.size)
    out = Trace(longest.record.time_s)
    for suffix, run in runs.items():
        tr = run.trace(suffix)
        for name in tr.names:
            values = np.full(out.time_s.size, np.nan)
            values[: tr.time_s.size] = tr[name]
            out.add(name, values, tr.units[name], tr.descriptions[name])
    return out


def run_virtual_wall(config: VirtualWallConfig, folder: Path, *, spawn: bool = False,
                     checkpoint_dir: Path | None = None) -> dict:
    """Theory, simulated onset, limit cycle, bounds and sweep into ``folder``; the summary."""
    config = config.resolved()
    start = time.perf_counter()
    theory = _theory(config)
    k_theory = theory["k_crit_theory"]
    k_start = _search_start(config, theory)
    search = search_critical_stiffness(config, k_start)
    k_sim = search["k_crit_sim"]
    model = config.model()
    k_ref = k_sim if k_sim is not None else k_start
    below = _long_run(config, config.below_factor * k_ref, model)
    above = _long_run(config, config.above_factor * k_ref, model)
    extra = None
    if config.wall_stiffness_n_m is not None:
        extra = _long_run(config, config.wall_stiffness_n_m, model)
    sweep = None
    if config.coupling != "none" and config.limb_stiffness_sweep_n_m:
        t0 = time.perf_counter()
        sweep = limb_sweep(config, checkpoint_dir=checkpoint_dir)
        sweep["wall_time_s"] = time.perf_counter() - t0

    ratio = _ratio(k_sim, k_theory)
    bounds = _bounds(config, k_theory, k_sim)
    if k_sim is not None:
        status = "ok"
    elif search["note"].startswith("unstable") and below.verdict.status == "diverged":
        status = "diverged"
    else:
        status = "no_onset_found"
    summary = {
        "status": status,
        "cause": None if k_sim is not None else (
            f"no onset of the oscillation: {_theory_text(theory)}; simulation: "
            f"{search['note']}, and {below.verdict.status} at {below.stiffness_n_m:.4g} N/m"),
        "k_crit_sim": k_sim,
        "k_crit_theory": k_theory,
        "ratio": ratio,
        "relative_error": None if ratio is None else ratio - 1.0,
        "passivity_control": config.passivity_control,
        "linear_limit": config.linear,
        "linear_limit_agrees": (None if not config.linear or ratio is None
                                else bool(abs(ratio - 1.0) < 0.02)),
        "frequency_theory_hz": theory["frequency_theory_hz"],
        "frequency_sim_hz": search["frequency_hz"],
        "critical_eigenvalue": theory["critical_eigenvalue"],
        "limit_cycle": _limit_cycle_summary(above),
        "below": _limit_cycle_summary(below),
        "bounds": bounds,
        "search": {k: search[k] for k in ("bracket", "runs", "note", "wall_time_s")},
    }
    if extra is not None:
        summary["at_wall_stiffness"] = {
            **_limit_cycle_summary(extra),
            "spectral_radius_theory": spectral_radius(config.loop(), extra.stiffness_n_m)}
    if sweep is not None:
        summary["sweep"] = sweep
    _pair_trace(below, above).save(folder / "trace.npz")
    wall_figure(config, summary, below, above, folder / "virtual_wall.png")
    loop_figures({f"K = {f:g} k_crit = {f * k_start:.4g} N/m": open_loop(config, f * k_start)
                  for f in (config.below_factor, 1.0, config.above_factor)}, folder,
                 "virtual wall: sampled open loop L = C P (wall engaged)")
    log_wall_recording(config, model, below, above, folder / "recording.rrd", spawn=spawn)
    summary["wall_time_s"] = time.perf_counter() - start
    return summary


def headline(summary: dict) -> list[Row]:
    """Both critical stiffnesses, their ratio, the limit cycle above and the sweep's range."""
    lc = summary["limit_cycle"]
    rows: list[Row] = [
        ("k_crit, simulated", summary["k_crit_sim"], "N/m"),
        ("k_crit, exact sampled-data theory", summary["k_crit_theory"], "N/m"),
        ("ratio simulated / theory", summary["ratio"], ""),
        ("frequency at k_crit, theory", summary["frequency_theory_hz"], "Hz"),
        ("frequency at k_crit, simulated", summary["frequency_sim_hz"], "Hz"),
        (f"verdict at {lc['wall_stiffness_n_m']:.4g} N/m", lc["status"], ""),
        ("limit cycle amplitude", lc.get("amplitude_m"), "m"),
        ("limit cycle frequency", lc.get("frequency_hz"), "Hz"),
    ]
    if summary["linear_limit_agrees"] is not None:
        rows.append(("linear limit agrees within 2 %", summary["linear_limit_agrees"], ""))
    if summary.get("cause"):
        rows.append(("cause", summary["cause"], ""))
    for p in (summary.get("sweep") or {}).get("points", []):
        rows.append((f"sweep: limb {p['limb_stiffness_n_m']:.4g} N/m, k_crit sim / theory",
                     f"{_g(p.get('k_crit_sim'))} / {_g(p.get('k_crit_theory'))}", "N/m"))
    return rows


def _g(value) -> str:
    return "-" if value is None else f"{value:.4g}"


# --- figure and recording ------------------------------------------------------------------


def wall_figure(config: VirtualWallConfig, summary: dict, below: WallRun, above: WallRun,
                path: Path) -> Path:
    """Position below and above ``k_crit``; spectral radius against ``K`` with both critical
    values and the bounds; with a sweep, ``k_crit`` against limb stiffness."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sweep = summary.get("sweep")
    fig = plt.figure(figsize=(15 if sweep else 10.5, 5.0))
    grid = fig.add_gridspec(2, 3 if sweep else 2)
    axes = [fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[:, 1])]
    zoom = fig.add_subplot(grid[1, 0])
    if sweep:
        axes.append(fig.add_subplot(grid[:, 2]))
    ax = axes[0]
    t_end = above.record.time_s[-1] if above.record.time_s.size else 1.0
    f_cycle = above.verdict.frequency_hz
    cycles = f_cycle if np.isfinite(f_cycle) and f_cycle > 0 else 10.0
    span = min(8.0 / cycles, 0.5 * t_end)
    for run, label, colour in ((below, "below", "C0"), (above, "above", "C3")):
        r = run.record
        x_mm = _finite_or_nan(r.position[:, 0] * 1e3)
        for target in (ax, zoom):
            target.plot(r.time_s, x_mm, lw=0.7, color=colour,
                        label=f"{label}: K = {run.stiffness_n_m:.4g} N/m ({run.verdict.status})")
    for target in (ax, zoom):
        target.axhline(0.0, color="k", lw=0.8)
        target.grid(alpha=0.3)
        target.set_ylabel("position [mm]")
    if span > 0:
        zoom.set_xlim(t_end - span, t_end)
    zoom.set_xlabel("time [s] (last cycles; wall at 0, inside > 0)")
    ax.legend(fontsize=7, loc="upper right")

    ax = axes[1]
    k_t, k_s = summary["k_crit_theory"], summary["k_crit_sim"]
    centre = next(k for k in (k_t, k_s, below.stiffness_n_m, above.stiffness_n_m, 1.0)
                  if _positive(k))
    ks = np.geomspace(centre / 20.0, centre * 4.0, 240)
    rho = _finite_or_nan(spectral_radius(config.loop(), ks))
    ax.semilogx(ks, rho, color="k", lw=1.2)
    ax.axhline(1.0, color="0.5", lw=0.8, ls=":")
    if _positive(k_t):
        ax.axvline(k_t, color="C2", lw=1.2, label=f"k_crit theory {k_t:.4g} N/m")
    if _positive(k_s):
        ax.axvline(k_s, color="C3", lw=1.2, ls="--", label=f"k_crit sim {k_s:.4g} N/m")
    bounds = summary["bounds"]
    if _positive(bounds["passivity_n_m"]):
        ax.axvline(bounds["passivity_n_m"], color="C0", lw=1, ls="-.",
                   label=f"passivity (Colgate-Schenkel) {bounds['passivity_n_m']:.4g}")
    if _positive(bounds["gil_hulin_n_m"]):
        ax.axvline(bounds["gil_hulin_n_m"], color="C1", lw=1, ls=":",
                   label=f"Gil/Hulin estimate {bounds['gil_hulin_n_m']:.4g}")
    ax.set_xlabel("wall stiffness K [N/m]")
    ax.set_ylabel("spectral radius of the sampled loop")
    if np.nanmin(rho, initial=np.inf) < 1.0:       # else the whole curve lies above 1.05
        ax.set_ylim(top=min(1.05, ax.get_ylim()[1]))
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="lower left")
    ax.grid(alpha=0.3, which="both")

    if sweep:
        ax = axes[2]
        curve = sweep["theory_curve"]
        ax.loglog(curve["limb_stiffness_n_m"], _positive_or_nan(curve["k_crit_theory"]),
                  color="k", lw=1.2, label="theory (spectral radius = 1)")
        pts = sweep["points"]
        kl = [p["limb_stiffness_n_m"] for p in pts]
        ax.plot(kl, _positive_or_nan([p["k_crit_sim"] for p in pts]), "o",
                color="C3", label="MuJoCo onset")
        if sweep["stiff_limb_limit_n_m"]:
            ax.axhline(sweep["stiff_limb_limit_n_m"], color="C1", ls=":", lw=1,
                       label="2 (b + b_pad) / T")
        ax.set_xlabel("limb stiffness [N/m]")
        ax.set_ylabel("critical wall stiffness [N/m]")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3, which="both")
    fig.suptitle(
        f"Virtual wall, {config.coupling} coupling: m={config.device_mass_kg:g} kg, "
        f"b={config.device_damping_ns_m:g} N s/m, B={config.wall_damping_ns_m:g} N s/m, "
        f"T={config.period_s * 1e3:g} ms, d={config.delay_samples}", fontsize=10)
    return save_figure(fig, path)


def _positive(value) -> bool:
    """A finite number > 0 (a stiffness a log axis can show)."""
    return value is not None and math.isfinite(value) and value > 0


def _finite_or_nan(values) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    return np.where(np.isfinite(values), values, np.nan)


def _positive_or_nan(values) -> np.ndarray:
    return np.array([v if _positive(v) else np.nan for v in values], dtype=float)


WALL_GROUPS = {"position": ["position_below", "position_above"],
               "force": ["force_below", "force_above"],
               "velocity": ["velocity_below", "velocity_above"],
               "encoder": ["measured_below", "measured_above"]}


def log_wall_recording(config: VirtualWallConfig, model, below: WallRun, above: WallRun,
                       path: Path, *, spawn: bool = False) -> None:
    """The below and above runs as time series, and the slider of the above run in 3D."""
    from experiments.framework import rerun_log

    rec = rerun_log.open_recording(path, recording_name="virtual-wall", spawn=spawn)
    rec.send_blueprint(rerun_log.blueprint(WALL_GROUPS))
    rerun_log.log_trace(rec, _pair_trace(below, above), groups=WALL_GROUPS)
    rerun_log.log_mujoco_scene(rec, model, above.record.time_s, above.record.qpos,
                               rate_hz=config.scene_rate_hz)
    rec.flush()
