"""Drive the dm_control suite with a simple policy: a PD wall against a co-contracting wrist.

The ``hold_wall`` task (``experiments.scenes.haptic_suite``): the person pushes into a virtual wall
at the settled base angle while ramping co-contraction from 0 to 1. The policy renders the
wall as a one-sided spring-damper on ``q1`` from what the device gives it: the encoder's
quantised angle and a backward-difference velocity,

    tau_1 = -(K (q1 - q_wall) + B (q1 - q1_prev) / T)   while q1 > q_wall, else 0,

divided by the capstan ratio (13.3) to a motor torque and clipped to the action spec. It prints
the episode's return beside the zero policy's (no wall at all), the deepest penetration and
the final activations::

    python examples/hold_wall_pd.py                 # a 4 s episode
    python examples/hold_wall_pd.py --time-limit-s 0.2
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from experiments.scenes import haptic_suite

CAPSTAN_Q1 = 13.3


def pd_wall(stiffness_nm_rad: float, damping_nms_rad: float, period_s: float, spec):
    """A policy ``observation -> action``: the one-sided PD wall of the module docstring."""
    previous = {"q1": None}

    def policy(observation) -> np.ndarray:
        q1 = float(observation["joint_angles_rad"][0])
        q_prev = q1 if previous["q1"] is None else previous["q1"]
        previous["q1"] = q1
        depth = q1 - float(observation["wall_rad"])
        tau = 0.0
        if depth > 0:
            tau = -(stiffness_nm_rad * depth + damping_nms_rad * (q1 - q_prev) / period_s)
        action = np.array([tau / CAPSTAN_Q1, 0.0, 0.0])
        return np.clip(action, spec.minimum, spec.maximum)

    return policy


def episode(env, policy) -> dict:
    step = env.reset()
    ret, depth = 0.0, 0.0
    while not step.last():
        step = env.step(policy(step.observation))
        ret += step.reward
        depth = max(depth, env.task.penetration_m(env.physics))
    return {"return": ret, "steps": round(env.physics.data.time / env.control_timestep()),
            "max_penetration_mm": 1e3 * depth,
            "activations": env.physics.muscle_activations()}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time-limit-s", type=float, default=4.0, help="episode length (s)")
    parser.add_argument("--stiffness", type=float, default=10.0, help="K at q1 (N m/rad)")
    parser.add_argument("--damping", type=float, default=0.02, help="B at q1 (N m s/rad)")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    env = haptic_suite.load("phantom_wrist", "hold_wall",
                            task_kwargs={"time_limit_s": args.time_limit_s, "random": 0})
    spec = env.action_spec()
    zero = episode(env, lambda observation: np.zeros(3))
    pd = episode(env, pd_wall(args.stiffness, args.damping, env.control_timestep(), spec))
    print(f"hold_wall on the wrist, {args.time_limit_s:g} s, co-contraction 0 -> 1")
    for name, r in (("no wall", zero), (f"PD K={args.stiffness:g} B={args.damping:g}", pd)):
        print(f"  {name:<22} return {r['return']:8.2f} of {r['steps']}   deepest "
              f"{r['max_penetration_mm']:6.2f} mm   activations "
              f"{np.array2string(r['activations'], precision=3)}")
    print(f"  ({time.perf_counter() - start:.1f} s)")


if __name__ == "__main__":
    main()
