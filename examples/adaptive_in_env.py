"""The adaptive-compliance comparison in the dm_control environment, strategy by strategy.

The suite's ``adaptive_compliance`` task (``experiments.adaptive_compliance.env``) is the scenario
of ``testbed run adaptive-compliance``: the PHANToM on the splinted finger or wrist, a virtual
wall the person is held inside, the person's co-contraction ramping 0 -> 1 -> 0. Each strategy
(fixed wall, passivity controller, energy tank, online-scheduled wall) runs as a policy in an
ordinary dm_control loop; the script prints its return (minus the summed task error, N m per
tick), whether ``q1`` is the study's compiled-servo run bit for bit, and the study's
limit-cycle verdict of the episode::

    python examples/adaptive_in_env.py                      # finger, ideal device, 15 s
    python examples/adaptive_in_env.py --relaxed-s 1.5 --ramp-s 0.5 --hold-s 1 \\
        --strategies fixed scheduled --device realistic
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from experiments import haptic_suite
from experiments.adaptive_compliance.config import DEVICES, STRATEGIES
from experiments.adaptive_compliance.env import rollout, strategy_policy
from experiments.adaptive_compliance.run import boundary_levels, run_strategy
from experiments.adaptive_compliance.scoring import score


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--limb", default="finger", choices=("finger", "wrist"))
    parser.add_argument("--device", default="ideal", choices=DEVICES)
    parser.add_argument("--relaxed-s", type=float, default=3.0, help="relaxed time (s)")
    parser.add_argument("--ramp-s", type=float, default=3.0, help="each ramp (s)")
    parser.add_argument("--hold-s", type=float, default=3.0, help="time at the top (s)")
    parser.add_argument("--stiffness", type=float, default=100.0, help="task wall K (N m/rad)")
    # fixed-damped takes the damping another run rendered: testbed run adaptive-compliance
    own = [s for s in STRATEGIES if s != "fixed-damped"]
    parser.add_argument("--strategies", nargs="+", default=own, choices=own)
    args = parser.parse_args(argv)
    try:
        env = haptic_suite.load(f"phantom_{args.limb}", "adaptive_compliance", task_kwargs={
            "device": args.device, "relaxed_s": args.relaxed_s, "ramp_s": args.ramp_s,
            "hold_s": args.hold_s, "stiffness_nm_rad": args.stiffness, "theory_points": 3,
            "workers": 1})
    except ValueError as error:     # one line naming the bad value, exit 2
        print(f"adaptive_in_env.py: {error}", file=sys.stderr)
        raise SystemExit(2) from None
    config = env.task.config
    theory = boundary_levels(config)
    print(f"adaptive_compliance on the {config.limb}, {config.device} device, "
          f"{config.duration_s:g} s, K = {config.stiffness_nm_rad:g} N m/rad")
    for name in args.strategies:
        # the dm_control loop: the strategy's law as a policy of the environment
        policy = strategy_policy(env, name)
        start = time.perf_counter()
        step, ret, q1 = env.reset(), 0.0, []
        while not step.last():
            q1.append(env.physics.base_angle_rad())
            step = env.step(policy(step))
            ret += step.reward
        seconds = time.perf_counter() - start
        servo = run_strategy(config, name)              # the study's compiled-servo route
        same = np.array_equal(np.array(q1) - env.task.q1_0, servo["q1_rad"])
        row = score(config, rollout(env, name), theory)  # the study's verdict of an episode
        verdict = "CYCLE" if row["limit_cycle"] else "no cycle"
        print(f"  {name:<10} return {ret:9.2f} over {len(q1)} steps   q1 as the servo's: "
              f"{'bit for bit' if same else 'DIFFERS'}   {verdict:<8} "
              f"({row['time_in_cycle_s']:.2f} s)   {config.duration_s / seconds:.1f}x real time "
              f"(servo {config.duration_s / servo['wall_time_s']:.0f}x)")


if __name__ == "__main__":
    main()
