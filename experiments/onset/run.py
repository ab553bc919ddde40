"""At which co-contraction does a servo-rendered spring on the PHANToM start to oscillate?

``testbed run onset`` couples the PHANToM to a splinted limb (:func:`phantom.coupling.
coupled_spec`, ``limb`` wrist, finger or elbow; a compliant pad by default) and renders, on the
1 kHz sampled servo (backward-difference velocity, ``d`` samples of delay, saturation at the
motor's ``ctrlrange``, zero-order hold; compiled into MuJoCo's control callback by
:class:`phantom.servo.compiled.CompiledServo`, bit-identical to
:class:`phantom.servo.loop.ServoLoop`,
which runs it for the RK4 integrator), a controller on the base joint ``q1``:

``controller=spring`` (default)
    :class:`phantom.controllers.builtin.VirtualSpringDamper` anchored at the settled ``q1``:
    ``tau = -K (q1 - q1_0) - B v`` (``K`` in N m/rad, ``B`` in N m s/rad at ``q1``; the motor
    command is ``tau / gear``). Joint space rather than ``J^T F`` at the thimble: with motors 2
    and 3 idle only ``q1`` is actuated and the studied limb joint moves along the thimble's yaw
    tangent (:mod:`phantom.coupling`), so a Cartesian spring along that tangent is this spring
    with ``K = k r^2`` (``r`` the thimble's distance from the yaw axis), and the linear theory
    needs no Jacobian.
``controller=wall``
    :class:`phantom.controllers.builtin.VirtualWall`, the same law while ``q1 > q1_0`` and zero
    outside
    (a unilateral wall whose surface is at the operating point). The theory is the engaged
    side's (the spring's); each run starts inside the wall. With the surface at the operating
    point the loop is engaged half of each cycle only, and it is not the theory's: the wall
    can stay stable where the engaged linear loop is unstable (``onset_theory`` is then an
    engaged-side bound, not a prediction).
``controller=package.module:Name``
    a controller of your own (:mod:`phantom.controllers.law`), built with the keyword arguments
    ``--set controller.KEY=VALUE`` (or a ``[controller]`` table). It sees what the PHANToM's
    servo sees: ``x``, the base joint's angle ``q1`` in rad read by an encoder *zeroed at the
    operating point* (the settled ``q1_0``, where the device's incremental encoders would be
    reset at calibration: :func:`phantom.servo.laws.encoder`), and ``v``, the servo's estimated
    velocity in rad/s; it returns the base motor's command in its ctrl units, the motor
    torque in N m, which the capstan's yaw gear (13.3) multiplies at ``q1``: a law ``-k x``
    renders ``K = 13.3 k`` N m/rad at the joint (the built-in spring divides ``K`` by the
    gear for that reason). A :class:`~phantom.controllers.law.ControlLaw` is compiled into the
    servo's callback; any other object with ``reset()`` and ``__call__(t, x, v)`` runs in
    Python (:class:`phantom.servo.loop.ServoLoop`). ``stiffness_nm_rad`` and ``damping_nms_rad``
    are then not used: the theory closes the loop with the law's own slopes at ``x = 0, v =
    0`` from its initial state (:func:`loop_gains`, :func:`phantom.controllers.law.
    linearise_controller`: ``K_eff = -13.3 dF/dx``, ``B_eff = -13.3 dF/dv``); for a law with
    state (an integrator, a filter, a passivity observer) that is its instantaneous part only,
    and the summary says so. The summary records the controller, its arguments, its route
    (compiled or python), ``K_eff``, ``B_eff`` and the real-time factor of its closed-loop
    runs beside the compiled built-in spring's on the same scene (one short run of each).
    A :class:`~phantom.controllers.task_space.TaskSpaceLaw` or ``JointSpaceLaw`` runs instead
    on all three motors, through the servo of ``rendering=cartesian``
    (:mod:`experiments.scenes.phantom_cartesian`), absolute in the HD frame: the summary gives
    the fingertip ``p0`` at the operating point, the theory's ``K`` and ``B`` at ``q1`` are
    the law's slopes along ``q1``'s arc there
    (:func:`~experiments.scenes.phantom_loop_theory.three_motor_gains`), and each run is
    judged on ``q1`` and on the fingertip's largest motion
    (:func:`~experiments.scenes.phantom_loop.judge_record`).

The device (``device``, :mod:`experiments.onset.device`): ``realistic`` (default), the
PHANToM with its published Coulomb friction and viscous damping at each joint, 4096-count
encoders through the capstans and the motor's torque limit, started 0.05 rad off; ``ideal``,
the linear device of the theory (no friction, an exact encoder, started 2 mrad off).

The person co-contracts at ``level`` in [0, 1] (``humanarm.limbs.cocontraction_ctrl``, torque
balanced, so the posture does not change). Each level is settled without the servo
(:func:`experiments.scenes.operating_point.settle`, the spring exerts nothing there) and then

theory
    the scene is linearised at the settled state
    (:func:`experiments.scenes.operating_point.linearise`, centred differences of one physics step
    ``h``, friction removed), held over the servo period (``Phi = A^n``, ``Gamma = sum_{i<n} A^i
    b``, ``n = T / h``: the zero-order hold of the simulator itself, integrator included), closed
    with the sampled controller (``c_k = -(K y_k + B (y_k - y_{k-1}) / T) / gear``, applied at ``k +
    d``) and the spectral radius of the closed loop taken; ``onset_theory`` is the level where it
    crosses 1 (bisection on the linear model, to ``tolerance``).
simulation
    the closed loop is run for ``duration_s`` from the settled state with ``q1`` displaced by
    ``initial_offset_rad``; :func:`experiments.analysis.limit_cycle.detect_limit_cycle` on ``q1``
    over ``[verdict_settle_s, duration_s]`` gives the verdict (unstable: ``limit_cycle`` or
    ``diverged``, i.e. not decaying faster than ``growth_rate_tolerance_per_s``), amplitude,
    growth rate and
    frequency. A coarse sweep over ``points`` levels (parallel jobs of
    :func:`experiments.framework.sweep.run_jobs`) then bisection between the last stable and the
    first unstable level to ``tolerance`` give ``onset_sim``.

Why an onset exists (docs/design.md section 5): behind a compliant pad a relaxed limb moves with
the device and its damping adds to the device's; once the muscles are much stiffer than the
pad the limb acts as ground, its damping is hidden, and the critical stiffness falls. The
defaults (wrist, 200 N/m / 0.5 N s/m pad, ``d = 1``, ``K = 17`` N m/rad) were chosen from the
theory so that ``K`` lies below the critical stiffness of the relaxed limb and above that of
the co-contracted one; the onsets, frequencies and run times they give are the run's
(``summary.json``) and the results document's (``testbed paper``, docs/theory.md).

The physics step: RK4 at 1 ms (one step a servo tick; the coupled scene's defaults,
:data:`phantom.catalog.DEFAULT_INTEGRATOR` and :data:`phantom.catalog.DEFAULT_TIMESTEP_S`)
is converged for the onset, which is a balance of small dampings. A first-order integrator
is not: implicitfast's numerical damping ``w^2 h / 2`` can outweigh the loop's margin and
hide the onset, converging to RK4's value only at first order as ``h`` falls
(``tests/experiments/onset/test_onset.py``).

Beside the simulation the summary reports the device that ran and what theory predicts for
it: the independent model's linear onset (``onset_independent``) and the describing
functions' (``onset_df``, with per-level existence and the stable cycle checked against a run),
:mod:`experiments.onset.device`. Headline and figure: :mod:`experiments.onset.report`.

Files: ``summary.json``, ``onset.png`` (verdict and amplitude against co-contraction with the
onsets, the describing functions' cycles, the spectral radius), ``trace.npz`` (the two runs
bracketing the onset),
``recording.rrd``. The answer comes first (:class:`experiments.framework.outputs.Outputs`):
``onset.png``, the open loops' ``bode.png`` and ``nyquist.png`` and ``recording.rrd`` are
drawn after the summary is complete and the table printed, and ``--no-figures`` skips them
(``figure`` is then ``None``; rerun is imported only for the recording). The sweep's modules
import neither python-control nor matplotlib nor rerun.

What needs no simulation runs beside what does (:func:`experiments.framework.children.beside`,
a forked worker process, with ``workers`` above 1 on any executor but ``serial``,
:func:`experiments.framework.session.run_processes`): the predictions, which import
python-control (and with it scipy.signal and matplotlib), from the start of the run while the
compiled callbacks load and the workers sweep; the theory's bisection and then the small start
while this process runs the simulation's bisection; the cycle check once the predictions are
in; after the answer, the predictions' worker draws the open loops and ``onset.png`` (it has
imported python-control and matplotlib) while this process writes the recording. With
``workers=1`` (or ``--executor serial``) the same functions run here one after another; the
summary is the same either way (``timings_s`` says which: ``beside``).
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from experiments.framework.children import beside
from experiments.framework.intervals import sweep_intervals
from experiments.framework.outputs import Outputs
from experiments.framework.progress import progress as _progress
from experiments.framework.session import run_processes
from experiments.framework.sweep import Checkpoints, checkpoint_key, run_jobs
from experiments.framework.trace import Trace
from experiments.onset.config import OnsetConfig
from experiments.onset.report import onset_figure, safe_up_to, verdict_text
from experiments.scenes.phantom_device import device_of
from experiments.scenes.phantom_loop import controller_summary, load_compiled, simulate_level
from experiments.scenes.phantom_loop_theory import (
    loop_gains,
    open_loop,
    operating_point,
    spectral_radius,
    theory_at,
)

__all__ = ["predict_early", "run_onset"]


def _point_job(job) -> tuple[dict, Trace]:
    """One level of the coarse sweep: theory and simulation (in a worker)."""
    config, level = job
    model = config.model()
    point = operating_point(config, model, level)
    rho, freq = spectral_radius(config, model, point)
    run = simulate_level(config, model, level, point)
    rec = run.pop("record")
    record = {**run, "spectral_radius": rho, "frequency_theory_hz": freq,
              "theory_unstable": rho > 1.0, "settle_status": point.info["status"]}
    return record, _run_trace(rec, run["q1_0"])


def _run_trace(rec, q1_0: float, suffix: str = "") -> Trace:
    tr = Trace(rec.time_s)
    tr.add(f"q1{suffix}", rec.position[:, 0] - q1_0, "rad", "base joint from the operating point")
    tr.add(f"command{suffix}", rec.applied[:, 0], "N m", "motor command held (motor shaft)")
    return tr


# --- the sweep and its bisections --------------------------------------------------------


def _levels(config: OnsetConfig) -> list[float]:
    """The coarse sweep's levels."""
    return [float(x) for x in np.linspace(0.0, 1.0, config.points)]


def predict_early(config: OnsetConfig) -> dict:
    """:func:`experiments.onset.device.predictions` at the sweep's levels, which need no
    simulation (and import python-control): the experiment's early work, beside the run from
    its start (:class:`experiments.framework.experiment.Experiment`)."""
    from experiments.onset.device import predictions

    model = config.model()
    return predictions(config, device_of(config, model), _levels(config),
                       loop_gains(config, model))


def _theory_bisection(config: OnsetConfig, model, levels: list[float], unstable: list[bool]
                      ) -> dict:
    """The linear theory's bisection of every change of the spectral radius across 1 between
    the sweep's ``levels`` (``unstable``: the sweep's radii above 1): beside the simulation's."""
    t0 = time.perf_counter()
    evaluations = []

    def th_bad(x):
        r = theory_at(config, model, x)
        evaluations.append({"level": x, **r})
        return r["spectral_radius"] > 1.0

    theory = sweep_intervals(levels, unstable, th_bad, config.tolerance, "linear theory")
    theory["evaluations"] = evaluations
    if theory["bracket"] is not None:
        theory["spectral_radius_bracket"] = [theory_at(config, model, x)["spectral_radius"]
                                             for x in theory["bracket"]]
    theory["wall_time_s"] = time.perf_counter() - t0
    return theory


def _theory_and_small_start(config: OnsetConfig, levels: list[float], unstable: list[bool]
                            ) -> tuple[dict, dict | None]:
    """:func:`_theory_bisection` and then :func:`experiments.onset.device.small_start`, which
    need no prediction: beside the simulation's bisection."""
    from experiments.onset.device import small_start

    model = config.model()
    theory = _theory_bisection(config, model, levels, unstable)
    return theory, small_start(config, model, levels, simulate_level)


def _device_checks(config: OnsetConfig, levels: list[float], points: list[dict], gains: dict,
                   predicted: dict, small: dict | None) -> dict:
    """:func:`experiments.onset.device.device_report` (the cycle check's run) with the
    predictions and the small start: beside the runs of the bracket's ends."""
    from experiments.onset.device import device_report

    return device_report(config, config.model(), levels, points, simulate_level, gains,
                         predicted=predicted, small=small)


def _sim_bisection(config: OnsetConfig, model, levels: list[float], points: list[dict]
                   ) -> tuple[dict, dict]:
    """The simulation's bisection of every change of the verdict between the sweep's
    ``levels``; its summary and its runs by level (with their records)."""
    t0 = time.perf_counter()
    runs, sim_runs = {}, []
    with _progress("onset bisections", unit="run") as bar:
        def sim_bad(x):
            r = simulate_level(config, model, x)
            bar.update()
            runs[x] = r
            sim_runs.append({k: v for k, v in r.items() if k != "record"})
            return r["unstable"]

        sim = sweep_intervals(levels, [p["unstable"] for p in points], sim_bad,
                              config.tolerance, "simulation")
    sim["runs"] = sim_runs
    sim["wall_time_s"] = time.perf_counter() - t0
    return sim, runs


def store_key(config: OnsetConfig) -> str:
    """The key of the sweep's checkpoints: everything but the run-only fields
    (:func:`experiments.framework.sweep.checkpoint_key`)."""
    return checkpoint_key("onset", config)


def run_onset(config: OnsetConfig, folder: Path, *, spawn: bool = False,
              checkpoint_dir: Path | None = None, outputs: Outputs | None = None,
              early: Callable[[], dict] | None = None) -> dict:
    """Coarse sweep, both bisections, figure, traces and recording into ``folder``; the
    summary.

    ``outputs``: where the figures and the recording are queued, to be written after the
    answer (:class:`experiments.framework.outputs.Outputs`, the session's); without it they are
    written here before returning. ``early``: a callable returning :func:`predict_early` of
    ``config``, started by the session before this module was imported; without it the
    predictions are started here."""
    start = time.perf_counter()
    folder = Path(folder)
    own = outputs is None
    outputs = Outputs(folder) if own else outputs
    levels = _levels(config)
    store = None if checkpoint_dir is None else Checkpoints(checkpoint_dir, store_key(config))
    # the work that needs no simulation goes beside what does, on the second core: the
    # predictions beside the sweep (and, if they take longer, the simulation's bisection);
    # the theory's bisection and the small start beside the simulation's bisection; the cycle
    # check, which needs the predictions, once they are in
    parallel = run_processes(config) > 1
    with (beside(predict_early, config, parallel=parallel) if early is None
          else contextlib.nullcontext(early)) as predicted_beside:
        model = config.model()
        load_compiled(config, model)  # once here, before the pool's workers are forked
        compiled_s = time.perf_counter() - start
        gains = loop_gains(config, model)
        results = run_jobs(_point_job, [(config, x) for x in levels],
                           [f"level_{i:03d}" for i in range(len(levels))],
                           workers=config.workers, checkpoints=store, desc="onset sweep")
        points = [r for r, _ in results]
        sweep_s = time.perf_counter() - start
        flags = [p["spectral_radius"] > 1.0 for p in points]
        with beside(_theory_and_small_start, config, levels, flags,
                    parallel=parallel) as theory_beside:
            sim, runs = _sim_bisection(config, model, levels, points)
            t0 = time.perf_counter()
            predicted_early = predicted_beside()
            waited_s = time.perf_counter() - t0
            theory, small = theory_beside()
            with beside(_device_checks, config, levels, points, gains, predicted_early, small,
                        parallel=parallel) as report_beside:
                below = above = None
                if sim["bracket"] is not None:
                    lo, hi = sim["bracket"]
                    below = runs.get(lo) or simulate_level(config, model, lo)
                    above = runs.get(hi) or simulate_level(config, model, hi)
                if below is None:                       # no onset: keep the ends of the sweep
                    below = simulate_level(config, model, levels[0])
                    above = simulate_level(config, model, levels[-1])
                report = report_beside()
    after_sweep_s = time.perf_counter() - start - sweep_s
    device, predicted, describing = report["device"], report["predicted"], report["describing"]
    trace = _pair_trace(below, above)
    trace.save(folder / "trace.npz")
    # queued in this order: with the session's early worker (which imported python-control and
    # matplotlib for the predictions) the open loops and onset.png are drawn there and the
    # recording here; without it the open loops in a forked writer and the rest here
    # (experiments.framework.outputs)
    shown = sorted({levels[0], levels[-1], *(theory["bracket"] or [])[:1]})
    outputs.later("figures", ("bode.png", "nyquist.png"), _open_loop_figures, config, model,
                  shown, gains, folder)
    drawn = outputs.later("figures", ("onset.png",), onset_figure, config, points, theory, sim,
                          folder / "onset.png", predicted=predicted, device=device, gains=gains)
    outputs.later("recording", ("recording.rrd",), _log_recording, config, model, trace, above,
                  folder / "recording.rrd", spawn=spawn)
    controller = controller_summary(config, model, points + [below, above])
    onset_sim, onset_theory = sim["onset"], theory["onset"]
    both = onset_sim is not None and onset_theory is not None
    reasons = [r for r in (theory["reason"], sim["reason"]) if r]
    onset_df = describing["onset"]
    safe = safe_up_to(sim, theory, predicted["independent"], describing, levels[-1])
    summary = {
        "status": ("unstable_at_lowest" if sim["status"] == "unstable_at_lowest" else
                   "ok" if both else "no_onset"),
        "verdict": verdict_text(sim, safe, device["initial_offset_rad"], points[0]["status"]),
        "safe_up_to": safe,
        "device": device,
        "onset_sim": onset_sim,
        "onset_theory": onset_theory,
        "onset_independent": predicted["independent"]["onset"],
        "onset_df": onset_df,
        "onset_difference": onset_sim - onset_theory if both else None,
        "onset_df_difference": (onset_sim - onset_df if onset_sim is not None
                                and onset_df is not None else None),
        "reason": "; ".join(reasons) or None,
        "controller": config.controller,
        "controller_run": controller,
        "limb": config.limb,
        "points": points,
        "theory": theory,
        "independent": predicted["independent"],
        "describing": describing,
        "df_existence": report["df_existence"],
        "cycle_check": report["cycle_check"],
        "small_start": report["small_start"],
        "simulation": sim,
        "trace_runs": {"below": below["level"], "above": above["level"]},
        "figure": "onset.png" if drawn else None,
        "timings_s": {"model_and_compiled": compiled_s, "sweep": sweep_s - compiled_s,
                      "predictions": report["predictions_s"],
                      "theory_bisection": theory["wall_time_s"],
                      "sim_bisection": sim["wall_time_s"], "checks": report["checks_s"],
                      "beside": parallel, "predictions_waited": waited_s,
                      "after_sweep": after_sweep_s,
                      "total": time.perf_counter() - start},
        "wall_time_s": time.perf_counter() - start,
    }
    if own:
        outputs.finish()
    return summary


def _pair_trace(below: dict, above: dict) -> Trace:
    rb, ra = below["record"], above["record"]
    n = max(rb.time_s.size, ra.time_s.size)
    time_s = ra.time_s if ra.time_s.size == n else rb.time_s
    out = Trace(time_s)
    for run, suffix in ((below, "_below"), (above, "_above")):
        tr = _run_trace(run["record"], run["q1_0"], suffix)
        for name in tr.names:
            values = np.full(n, np.nan)
            values[: tr.time_s.size] = tr[name]
            out.add(name, values, tr.units[name],
                    f"{tr.descriptions[name]} (co-contraction {run['level']:.4g})")
    return out


# --- figure and recording ------------------------------------------------------------------


GROUPS = {"q1": ["q1_below", "q1_above"], "command": ["command_below", "command_above"]}


def _open_loop_figures(config: OnsetConfig, model, shown: list[float], gains: dict,
                       folder: Path) -> None:
    """``bode.png`` and ``nyquist.png`` of the sampled open loop at the levels ``shown``."""
    from experiments.framework.plots import loop_figures

    loop_figures({f"co-contraction {x:.3g}": open_loop(config, model,
                                                        operating_point(config, model, x))
                  for x in shown}, folder,
                 f"onset: sampled open loop L = C P at q1 ({config.controller}, "
                 f"K = {gains['stiffness_nm_rad']:.4g} N m/rad)")


def _log_recording(config: OnsetConfig, model, trace: Trace, above: dict, path: Path, *,
                   spawn: bool = False) -> None:
    from experiments.framework import recording, rerun_log

    rec = recording.open_recording(path, recording_name="onset", spawn=spawn)
    rec.send_blueprint(rerun_log.blueprint(GROUPS))
    rerun_log.log_trace(rec, trace, groups=GROUPS)
    r = above["record"]
    rerun_log.log_mujoco_scene(rec, model, r.time_s, r.qpos, rate_hz=config.scene_rate_hz)
    rec.flush()
