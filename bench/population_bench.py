"""Benchmark of ``testbed run population`` on this machine, measured in one run.

    python bench/population_bench.py              # 8 persons each way, about two minutes
    python bench/population_bench.py --persons 4  # quicker

1. Persons per minute of the default scenario (the realistic PHANToM on the wrist), serial and
   on 2 worker processes (the local pool the run uses), the same persons both ways, and their
   ratio; the time 200 persons would take at the 2-worker rate. The worker run goes first so
   that nothing the serial run leaves in this process is inherited by the forked workers; the
   numba callbacks are compiled once before either.
2. The per-step ceiling: a closed-loop run of one person (the compiled servo and the compiled
   Hill muscles on the coupled scene, RK4 at 1 ms) against MuJoCo stepping the same scene
   from the same state for as many steps with every callback of the testbed removed
   (``mj_step(model, data, nstep)``, no control, no muscle callbacks), best of several
   interleaved repeats, printed as ``closed loop / same scene without callbacks  N.NNx``;
   and the muscles alone (callbacks on, no servo) to show where the difference goes.
3. One person's time budget, as ``testbed run onset``'s (``bench/onset_budget.py``): each of
   the persons run here one after another (warm), its wall time against the time spent in
   its closed-loop runs' physics (MuJoCo's steps with the servo's and the muscles'
   callbacks, :data:`experiments.scenes.phantom_loop.RUN_CLOCK`), printed as ``person wall /
   physics  N.NNx`` (the median person, and the range), with the breakdown: the model, the
   predictions that place the bracket (linear and describing functions), the physics, the
   detector and the rest of the closed-loop runs (operating points, servo set-up).

Not part of the test suite (tests never time anything).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

import mujoco
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from experiments.framework.config import build_config  # noqa: E402
from experiments.framework.sweep import run_jobs  # noqa: E402
from experiments.population.config import PopulationConfig  # noqa: E402
from experiments.population.run import person_job  # noqa: E402
from experiments.population.search import person_onset  # noqa: E402
from experiments.scenes.phantom_loop import RUN_CLOCK, start_closed_loop  # noqa: E402
from experiments.scenes.phantom_loop_theory import operating_point  # noqa: E402
from humanarm import HillMuscleCallbacks  # noqa: E402
from phantom.servo.compiled import make_servo  # noqa: E402


def persons_per_minute(config, persons: int, workers: int) -> tuple[float, float]:
    jobs = [(config, i) for i in range(1, persons + 1)]
    start = time.perf_counter()
    results = run_jobs(person_job, jobs, [f"p{i}" for i in range(len(jobs))], workers=workers,
                       progress=False, executor="local")
    wall = time.perf_counter() - start
    runs = sum(len(r["runs"]) for r, _ in results)
    return 60.0 * persons / wall, runs / persons


def per_step(config, level: float = 0.5, duration_s: float = 3.0, repeats: int = 5) -> dict:
    cfg = config.person_config(0)
    model = cfg.model()
    point = operating_point(cfg, model, level)
    data, servo, controller = start_closed_loop(cfg, model, point)
    loop = make_servo(model, controller, **servo)
    steps = int(round(duration_s / cfg.timestep_s))
    state = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_INTEGRATION))
    mujoco.mj_getState(model, data, state, mujoco.mjtState.mjSTATE_INTEGRATION)

    def reset():
        mujoco.mj_setState(model, data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(model, data)

    times = {"closed": [], "muscles": [], "bare": []}
    for _ in range(repeats):
        reset()
        t = time.perf_counter()
        with HillMuscleCallbacks():
            loop.run(data, duration_s, max_abs_position=math.pi)
        times["closed"].append(time.perf_counter() - t)
        reset()
        t = time.perf_counter()
        with HillMuscleCallbacks():
            mujoco.mj_step(model, data, nstep=steps)
        times["muscles"].append(time.perf_counter() - t)
        reset()
        assert mujoco.get_mjcb_control() is None and mujoco.get_mjcb_act_gain() is None
        t = time.perf_counter()
        mujoco.mj_step(model, data, nstep=steps)
        times["bare"].append(time.perf_counter() - t)
    return {k: min(v) / steps for k, v in times.items()}


def person_budget(config, persons: int) -> list[dict]:
    """Each of persons ``1 .. persons`` run here (:func:`person_onset`), one after another: its
    wall time, its phases and its closed-loop runs' physics and detector (``RUN_CLOCK``)."""
    out = []
    for index in range(1, persons + 1):
        RUN_CLOCK.update(runs=0, physics_s=0.0, detector_s=0.0)
        start = time.perf_counter()
        record = person_onset(config, index)
        wall = time.perf_counter() - start
        t = record["timings_s"]
        out.append({"wall": wall, "model": wall - t["theory"] - t["simulation"],
                    "predictions": t["theory"], "physics": RUN_CLOCK["physics_s"],
                    "detector": RUN_CLOCK["detector_s"], "runs": RUN_CLOCK["runs"],
                    "rest of the runs": t["simulation"] - RUN_CLOCK["physics_s"]
                    - RUN_CLOCK["detector_s"]})
    return out


def _print_budget(budget: list[dict]) -> None:
    ranked = sorted((b for b in budget if b["physics"] > 0),
                    key=lambda b: b["wall"] / b["physics"])
    ratios = [b["wall"] / b["physics"] for b in ranked]
    median = ranked[len(ranked) // 2]
    print(f"one person (median of {len(ranked)}, run here): wall {median['wall']:.2f} s, "
          f"{median['runs']} closed-loop runs")
    for key in ("model", "predictions", "physics", "detector", "rest of the runs"):
        print(f"  {key:38s}{median[key]:8.2f} s")
    print(f"person wall / physics  {median['wall'] / median['physics']:.2f}x"
          f"  (persons: {ratios[0]:.2f}x to {ratios[-1]:.2f}x)")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--persons", type=int, default=8)
    args = parser.parse_args(argv)
    config = build_config(PopulationConfig, sets=())
    t = time.perf_counter()
    person_onset(config, 0)                 # compiles the callbacks once, in this process
    print(f"warm-up (compile and person 0)          {time.perf_counter() - t:8.1f} s")
    two, runs = persons_per_minute(config, args.persons, 2)
    one, _ = persons_per_minute(config, args.persons, 1)
    print(f"cores                                   {os.cpu_count()}")
    print(f"closed-loop runs per person             {runs:8.2f}")
    print(f"persons per minute, serial              {one:8.2f}")
    print(f"persons per minute, 2 workers           {two:8.2f}")
    print(f"2 workers / serial                      {two / one:8.2f}x")
    print(f"200 persons at the 2-worker rate        {200 / two:8.1f} min")
    step = per_step(config)
    print(f"closed loop step                        {1e6 * step['closed']:8.2f} us")
    print(f"muscles only (no servo) step            {1e6 * step['muscles']:8.2f} us")
    print(f"same scene without callbacks step       {1e6 * step['bare']:8.2f} us")
    print(f"closed loop / same scene without callbacks  {step['closed'] / step['bare']:.2f}x")
    print(f"muscles only / same scene without callbacks  {step['muscles'] / step['bare']:.2f}x")
    _print_budget(person_budget(config, args.persons))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
