"""Benchmark of the testbed on this machine: five ratios, each measured side by side in one run.

    python bench/bench.py            # about three minutes on two cores
    python bench/bench.py --quick    # smaller sizes, for a smoke test

Shared machines are noisy, so every figure is a ratio or a rate of two things measured in the
same run, interleaved and taken as the best of several repeats; absolute times are printed for
context only. Not part of the test suite (tests never time anything).

1. A step of the testbed's elbow (two compiled Hill muscles, RK4 at 1 ms) against the same
   topology with MuJoCo's native muscle actuators, stepped the same way
   (``mj_step(model, data, nstep)``). Target: at most 1.5x.
2. The seed's 18 s elbow experiment in MuJoCo against scipy ``solve_ivp`` (DOP853) run at the
   loosest tolerance whose error against a tight reference is no larger than MuJoCo's.
   Target: at least 100x faster.
3. The PHANToM holding a wrist through the pad, closed by the 1 kHz servo at the onset
   experiment's physics step (RK4 at 1 ms, chosen by the convergence check printed with it):
   simulated seconds per wall second on one core. Target: at least 50x real time.
4. A 64-point co-contraction sweep of the onset experiment on 1 and 2 worker processes, and
   how one worker's time grows with the number of points and with the simulated duration;
   and closed loops on 1 and 2 threads of one process (the compiled callbacks release the GIL).
5. Peak memory of a 10-minute simulated closed-loop run (record decimated to 100 Hz) against
   the same process after a 1 s run.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time
from dataclasses import replace

import mujoco
import numpy as np
from scipy.integrate import solve_ivp

from experiments.elbow_cocontraction.config import ElbowCocontractionConfig
from experiments.framework.sweep import run_jobs
from experiments.onset.config import OnsetConfig
from experiments.onset.run import _point_job
from experiments.references.elbow import elbow_reference, elbow_rhs
from experiments.scenes.elbow_protocol import simulate_elbow
from experiments.scenes.phantom_loop import start_closed_loop
from experiments.scenes.phantom_loop_theory import operating_point
from humanarm import HillMuscleCallbacks
from humanarm.elbow import elbow_spec
from humanarm.muscle import fit_keyframes
from phantom.servo.compiled import CompiledServo
from phantom.servo.loop import ServoLoop


def best_of(fn, repeats: int) -> float:
    """Smallest wall time of ``repeats`` calls of ``fn``."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def line(label: str, value: str, target: str = "") -> None:
    print(f"  {label:<58s} {value}{'   (target ' + target + ')' if target else ''}")


# --- 1. elbow step against MuJoCo's native muscle -------------------------------------------

def native_muscle_elbow() -> mujoco.MjModel:
    """The elbow with its two Hill muscles replaced by MuJoCo ``muscle`` actuators (same joint,
    same moment arm, same strength)."""
    spec = elbow_spec(integrator="rk4")
    for name in ("flexor", "extensor"):
        act = spec.actuator(name)
        gear = act.gear[0]
        act.set_to_muscle(timeconst=[0.01, 0.04], tausmooth=0.0, range=[0.75, 1.05],
                          force=5000.0, scale=200.0, lmin=0.5, lmax=1.6, vmax=1.5, fpmax=1.3,
                          fvmax=1.2)
        act.gear[0] = gear
        act.lengthrange = [-0.1, 0.1]  # the elbow's joint is unlimited: no range to compute
        act.actdim = -1
        act.dynprm = [0.01, 0.04] + [0.0] * 8
    fit_keyframes(spec)
    return spec.compile()


def bench_step(steps: int, repeats: int) -> None:
    print("1. elbow step: testbed Hill muscles vs MuJoCo's native muscle (RK4, 1 ms)")
    testbed = elbow_spec(integrator="rk4").compile()
    native = native_muscle_elbow()
    assert native.nu == testbed.nu and native.nv == testbed.nv

    def stepper(model, backend=None):
        data = mujoco.MjData(model)
        data.ctrl[1:] = 0.5

        def run():
            mujoco.mj_resetData(model, data)
            data.ctrl[1:] = 0.5
            if backend is None:
                mujoco.mj_step(model, data, nstep=steps)
            else:
                with HillMuscleCallbacks(backend):
                    mujoco.mj_step(model, data, nstep=steps)
        return run

    runs = {"native": stepper(native), "compiled": stepper(testbed, "compiled"),
            "python": stepper(testbed, "python")}
    times = {k: [] for k in runs}
    for _ in range(repeats):  # interleaved
        for k, fn in runs.items():
            times[k].append(best_of(fn, 1) / steps * 1e6)
    us = {k: min(v) for k, v in times.items()}
    line("native muscle, us/step", f"{us['native']:.2f}")
    line("testbed compiled muscles, us/step", f"{us['compiled']:.2f}")
    line("testbed Python muscles (reference), us/step", f"{us['python']:.2f}")
    line("ratio compiled / native", f"{us['compiled'] / us['native']:.2f}x", "<= 1.5x")
    line("ratio Python / compiled", f"{us['python'] / us['compiled']:.1f}x")


# --- 2. the 18 s elbow experiment against solve_ivp ------------------------------------------

def bench_elbow_vs_reference(quick: bool) -> None:
    print("2. the seed's 18 s elbow experiment: MuJoCo RK4 1 ms vs solve_ivp at matched error")
    cfg = ElbowCocontractionConfig().resolved()
    if quick:
        cfg = replace(cfg, phase_duration_s=3.0, ramp_period_s=3.0, settle_s=1.0).resolved()
    preset, protocol = cfg.preset(), cfg.protocol()
    simulate_elbow(cfg)  # warm up (numba load, first compile of the model)
    runs = [simulate_elbow(cfg) for _ in range(3)]
    t_mujoco = min(r.wall_time_s for r in runs)
    t = runs[0].trace.time_s
    exact = elbow_reference(preset, protocol, rtol=1e-11, atol=1e-13)(t)[:, 0]
    err_mujoco = float(np.max(np.abs(runs[0].trace["angle"] - exact)))
    line(f"simulated {protocol.duration_s:g} s; MuJoCo max angle error", f"{err_mujoco:.2e} rad")
    line("MuJoCo wall time (run, record and trace)", f"{t_mujoco:.3f} s")

    def piecewise(rtol):  # the testbed's reference: DOP853 restarted at every breakpoint
        return elbow_reference(preset, protocol, rtol=rtol, atol=rtol * 1e-2)

    def one_call(rtol):  # what a user would write first: one RK45 call, input inside the rhs
        rhs = elbow_rhs(preset, protocol)
        y0 = np.zeros(2 + 2 * preset.muscle.actdim)
        sol = solve_ivp(lambda s, y: rhs(s, y, float(protocol.excitation(s))),
                        (0.0, protocol.duration_s), y0, rtol=rtol, atol=rtol * 1e-2,
                        dense_output=True)
        return lambda s: sol.sol(s).T

    for label, solver in (("piecewise DOP853 (the reference)", piecewise),
                          ("one RK45 call", one_call)):
        for rtol in (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10):
            start = time.perf_counter()
            ref = solver(rtol)
            elapsed = time.perf_counter() - start
            err = float(np.max(np.abs(ref(t)[:, 0] - exact)))
            if err <= err_mujoco:
                line(f"solve_ivp {label}, rtol {rtol:g} (error {err:.1e} rad)",
                     f"{elapsed:.2f} s")
                line(f"ratio solve_ivp {label} / MuJoCo", f"{elapsed / t_mujoco:.0f}x",
                     ">= 100x")
                break
        else:
            line(f"solve_ivp {label}", "never reached MuJoCo's error at rtol >= 1e-10")


# --- 3. the PHANToM closed loop ---------------------------------------------------------------

def _closed_loop(config: OnsetConfig, duration_s: float, *, compiled: bool = True,
                 record_every: int = 1, point=None):
    model = config.model()
    point = point or operating_point(config, model, 0.5)
    data, servo, controller = start_closed_loop(config, model, point)
    if compiled:
        loop = CompiledServo(model, controller, **servo)
        run = lambda: loop.run(data, duration_s, record_every=record_every)  # noqa: E731
    else:
        joint, actuator = servo.pop("joint"), servo.pop("actuator")
        loop = ServoLoop(model, controller, joints=[joint], actuators=[actuator], **servo)
        run = lambda: loop.run(data, duration_s)  # noqa: E731
    with HillMuscleCallbacks():
        start = time.perf_counter()
        rec = run()
        wall = time.perf_counter() - start
    return rec, wall, point


def bench_closed_loop(duration_s: float, repeats: int) -> None:
    print("3. PHANToM + wrist through the pad, 1 kHz servo, spring K = 17 N m/rad, u = 0.5")
    base = OnsetConfig(limb="wrist")  # RK4 at 1 ms
    reference, _, _ = _closed_loop(replace(base, timestep_s=1.25e-4), 1.0)
    finest = reference.position[:, 0]
    span = float(np.ptp(finest))
    for integrator, h in (("rk4", 1e-3), ("rk4", 5e-4), ("implicitfast", 5e-4),
                          ("implicitfast", 2.5e-4)):
        rec, _, _ = _closed_loop(replace(base, integrator=integrator, timestep_s=h), 1.0)
        err = float(np.max(np.abs(rec.position[:, 0] - finest)))
        line(f"{integrator} {h * 1e3:g} ms: max |q1 - q1(rk4 0.125 ms)| / peak-to-peak",
             f"{err / span:.1e}")
    first_order = replace(base, integrator="implicitfast", timestep_s=5e-4)
    cases = {"rk4 1 ms, compiled servo": (base, True),
             "rk4 1 ms, Python-ticked ServoLoop": (base, False),
             "implicitfast 0.5 ms (not converged), compiled servo": (first_order, True)}
    rates = {k: [] for k in cases}
    points = {}
    for _ in range(repeats):
        for label, (config, compiled) in cases.items():
            rec, wall, points[label] = _closed_loop(
                config, duration_s if compiled else duration_s / 5, compiled=compiled,
                point=points.get(label))
            rates[label].append(rec.time_s.size * config.period_s / wall)
    for label in cases:
        line(f"{label}: simulated s per wall s", f"{max(rates[label]):.0f}x real time",
             ">= 50x" if label.startswith("rk4 1 ms, compiled") else "")
    model = base.model()
    data = mujoco.MjData(model)
    steps = int(round(2.0 / model.opt.timestep))
    with HillMuscleCallbacks():
        full = best_of(lambda: mujoco.mj_step(model, data, nstep=steps), repeats)
        # without its constraints the scene falls apart after about 0.1 s: time 50 steps
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)

        def unconstrained():
            mujoco.mj_resetData(model, data)
            mujoco.mj_step(model, data, nstep=50)
        free = best_of(unconstrained, 5 * repeats) * steps / 50
    line("share of a step spent on the scene's equality constraints", f"{1 - free / full:.0%}")


# --- 4. the sweep -----------------------------------------------------------------------------

def _sweep(points: int, duration_s: float, workers: int, repeats: int = 2) -> float:
    """Best of ``repeats`` wall times of the sweep."""
    return min(_sweep_once(points, duration_s, workers) for _ in range(repeats))


def _sweep_once(points: int, duration_s: float, workers: int) -> float:
    config = OnsetConfig(limb="wrist", duration_s=duration_s, verdict_settle_s=0.25 * duration_s,
                         settle_s=0.25, workers=workers)
    levels = np.linspace(0.0, 1.0, points)
    jobs = [(config, float(u)) for u in levels]
    start = time.perf_counter()
    run_jobs(_point_job, jobs, [f"p{i}" for i in range(points)], workers=workers,
             progress=False, desc="bench")
    return time.perf_counter() - start


def _threads(runs: int, duration_s: float, threads: int) -> float:
    """``runs`` closed loops (compiled servo) on ``threads`` threads of one process."""
    from concurrent.futures import ThreadPoolExecutor

    config = OnsetConfig(limb="wrist")
    model = config.model()
    point = operating_point(config, model, 0.5)
    loops = []
    for _ in range(runs):
        data, servo, controller = start_closed_loop(config, model, point)
        loops.append((CompiledServo(model, controller, **servo), data))
    start = time.perf_counter()
    with HillMuscleCallbacks(), ThreadPoolExecutor(threads) as pool:
        list(pool.map(lambda pair: pair[0].run(pair[1], duration_s), loops))
    return time.perf_counter() - start


def _rollout_threads(batch: int, duration_s: float, threads: int) -> float:
    """``batch`` open-loop elbow runs (random torque steps, the identification's kind of input)
    in one ``mujoco.rollout`` call on ``threads`` threads."""
    from mujoco import rollout

    model = elbow_spec(integrator="rk4").compile()
    nstep = int(round(duration_s / model.opt.timestep))
    rng = np.random.default_rng(0)
    controls = np.repeat(rng.uniform(-1.0, 1.0, (batch, nstep // 50 + 1, model.nu)), 50,
                         axis=1)[:, :nstep]
    controls[:, :, 1:] = 0.5 * (controls[:, :, 1:] + 1.0)  # excitations in [0, 1]
    datas = [mujoco.MjData(model) for _ in range(threads)]
    start_state = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(model, datas[0], start_state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    with HillMuscleCallbacks(), rollout.Rollout(nthread=threads) as pool:
        start = time.perf_counter()
        pool.rollout(model, datas, np.tile(start_state, (batch, 1)), controls)
        return time.perf_counter() - start


def bench_sweep(points: int, duration_s: float) -> None:
    print(f"4. co-contraction sweep of the onset experiment ({duration_s:g} s closed loop a point)")
    _sweep(2, 0.2, 2, repeats=1)  # warm the worker start-up path (imports, numba cache)
    one, two = _sweep(points, duration_s, 1), _sweep(points, duration_s, 2)
    line(f"{points} points, 1 worker / 2 workers", f"{one:.1f} s / {two:.1f} s")
    line("speed-up on 2 workers", f"{one / two:.2f}x", "about 2x on 2 idle cores")
    serial, threaded = _threads(8, 2 * duration_s, 1), _threads(8, 2 * duration_s, 2)
    line("8 closed loops in one process, 1 thread / 2 threads (GIL released)",
         f"{serial:.2f} s / {threaded:.2f} s: {serial / threaded:.2f}x")
    one_t, two_t = (min(_rollout_threads(8, 4 * duration_s, n) for _ in range(2)) for n in (1, 2))
    line("8 open-loop elbow runs in one mujoco.rollout, 1 / 2 threads",
         f"{one_t:.2f} s / {two_t:.2f} s: {one_t / two_t:.2f}x")
    sizes = [points // 4, points // 2, points]
    times = [_sweep(n, duration_s, 1) for n in sizes]
    per = [t / n for t, n in zip(times, sizes, strict=True)]
    line(f"1 worker, seconds per point at {sizes} points",
         " / ".join(f"{p:.3f}" for p in per) + f"   (spread {max(per) / min(per):.2f}x)")
    durations = [0.5 * duration_s, duration_s, 2 * duration_s]
    n = points // 4
    dt = [_sweep(n, d, 1) for d in durations]
    slope = np.polyfit(durations, dt, 1)
    fit = np.polyval(slope, durations)
    line(f"1 worker, {n} points at {durations} s: wall s", " / ".join(f"{t:.2f}" for t in dt))
    line("linear fit: s per simulated s, fixed s; worst residual",
         f"{slope[0]:.2f}, {slope[1]:.2f}; {np.max(np.abs(fit - dt) / dt):.1%}")


# --- 5. memory of a long run ------------------------------------------------------------------

def memory_child(duration_s: float) -> None:
    """Run in a subprocess: one closed-loop run, then print the peak RSS (MiB) and rows."""
    rec, wall, _ = _closed_loop(OnsetConfig(limb="wrist"), duration_s, record_every=10)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(f"{peak:.1f} {rec.time_s.size} {wall:.2f}")


def bench_memory(duration_s: float) -> None:
    print(f"5. peak memory of a {duration_s / 60:g}-minute closed-loop run (record at 100 Hz)")
    out = {}
    for d in (1.0, duration_s):
        res = subprocess.run([sys.executable, __file__, "--memory-child", str(d)],
                             capture_output=True, text=True, check=True, env=os.environ)
        peak, rows, wall = res.stdout.split()[-3:]
        out[d] = (float(peak), int(rows), float(wall))
    (short, _, _), (long, rows, wall) = out[1.0], out[duration_s]
    line("peak RSS after a 1 s run / after the long run", f"{short:.0f} MiB / {long:.0f} MiB")
    line(f"ratio (record: {rows} rows, run took {wall:.0f} s)", f"{long / short:.2f}x")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller sizes (smoke test)")
    parser.add_argument("--memory-child", type=float, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.memory_child is not None:
        memory_child(args.memory_child)
        return 0
    print(f"haptic-testbed benchmark: mujoco {mujoco.__version__}, {os.cpu_count()} cores; "
          "best of repeats, interleaved")
    start = time.perf_counter()
    bench_step(2000 if args.quick else 20000, 3 if args.quick else 7)
    bench_elbow_vs_reference(args.quick)
    bench_closed_loop(2.0 if args.quick else 10.0, 2 if args.quick else 3)
    bench_sweep(16 if args.quick else 64, 0.5 if args.quick else 1.0)
    bench_memory(20.0 if args.quick else 600.0)
    print(f"total {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
