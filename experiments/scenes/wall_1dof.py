"""The 1-DOF virtual wall in MuJoCo: one closed-loop run at a wall stiffness and its verdict
(:func:`simulate_wall`); shared by the virtual-wall search (:mod:`experiments.virtual_wall.search`)
and the stability map's ``scene=1dof``."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import mujoco

from experiments.analysis.limit_cycle import LimitCycleVerdict, detect_limit_cycle
from experiments.framework.progress import progress as _progress
from experiments.framework.trace import Trace
from experiments.scenes.wall_1dof_config import Wall1DofConfig
from experiments.scenes.wall_1dof_law import make_controller, resting_wall
from phantom.servo.loop import ServoLoop, ServoRecord

__all__ = ["WallRun", "is_unstable", "simulate_wall", "search_critical_stiffness"]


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
    """Not shown stable: a sustained or growing oscillation (``limit_cycle`` or ``diverged``),
    or a record the detector cannot decide (``undetermined``), counted unstable on purpose so
    that a search never takes an undecided run for a stable one."""
    return verdict.status in ("limit_cycle", "diverged", "undetermined")


def _initial_state(config: Wall1DofConfig, model, data, stiffness: float,
                   controller) -> float:
    """Put the model at rest at the equilibrium (:func:`experiments.scenes.wall_1dof_law.
    resting_wall`) with the device ``initial_offset_fraction`` deeper; the controller's force
    at the equilibrium (the command the servo starts holding)."""
    rest = resting_wall(config, stiffness, controller)
    mujoco.mj_resetData(model, data)
    x0 = rest.x_device_m * (1.0 + config.initial_offset_fraction)
    data.qpos[model.joint("device").qposadr[0]] = x0
    if config.coupling == "pad":
        data.qpos[model.joint("pad").qposadr[0]] = rest.x_limb_m - x0
    mujoco.mj_forward(model, data)
    return rest.force_n


def simulate_wall(config: Wall1DofConfig, stiffness_n_m: float, duration_s: float, *,
                  window: tuple[float, float] | None = None,
                  rate_tolerance_per_s: float | None = None,
                  model: mujoco.MjModel | None = None) -> WallRun:
    """Run the servo-rendered wall at ``stiffness_n_m`` (a user's controller: that value of its
    stiffness keyword, :func:`experiments.scenes.wall_1dof_law.make_controller`) for
    ``duration_s``; the run and the
    verdict of :func:`detect_limit_cycle` on the device position over ``window`` (default
    ``[settle_s, end]``) with ``rate_tolerance_per_s`` (1/s; default the config's
    ``growth_rate_tolerance_per_s``)."""
    config = config.resolved()
    model = model if model is not None else config.model()
    data = mujoco.MjData(model)
    controller = make_controller(config, stiffness_n_m)
    servo = ServoLoop(model, controller, joints=["device"], actuators=["motor"],
                      period_s=config.period_s, delay_samples=config.delay_samples,
                      encoder_resolution=config.encoder_resolution_m,
                      velocity_cutoff_hz=config.velocity_cutoff_hz)
    start = time.perf_counter()
    held = _initial_state(config, model, data, stiffness_n_m, controller)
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


def search_critical_stiffness(config: Wall1DofConfig, k_start: float, *,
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
    unit = "" if config.user_controller else " N/m"  # a user's keyword: its own units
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
            note = f"unstable down to {lo:.4g}{unit}"
        if not note:
            for _ in range(max_widenings):
                if unstable(hi):
                    break
                lo, hi = hi, hi * f
            else:
                note = f"stable up to {hi:.4g}{unit}"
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
