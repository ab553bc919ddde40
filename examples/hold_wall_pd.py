"""Drive the dm_control suite with a simple policy: a PD wall against a co-contracting wrist.

The ``hold_wall`` task (``experiments.haptic_suite``): the person pushes into a virtual wall
at the settled base angle while ramping co-contraction from 0 to 1. The policy renders the
wall as a one-sided spring-damper on ``q1`` from what the device gives it: the encoder's
quantised angle and a backward-difference velocity,

    tau_1 = -(K (q1 - q_wall) + B (q1 - q1_prev) / T)   while q1 > q_wall, else 0,

divided by the capstan ratio (13.3) to a motor torque and clipped to the action spec. It prints
the episode's return beside the zero policy's (no wall at all), the deepest penetration and
the final activations::

    python examples/hold_wall_pd.py                 # a 4 s episode
    python examples/hold_wall_pd.py --time-limit-s 0.2

``--controller package.module:Name`` (with ``--controller-arg KEY=VALUE``, TOML values, the
constructor's keyword arguments) adds a third row: that servo controller driving the episode
through :class:`experiments.scenes.suite_controller.ControllerPolicy` (it sees ``q1`` from the
wall's surface in rad and returns the base motor's torque in N m). The built-in wall in motor
units renders this PD::

    python examples/hold_wall_pd.py --controller phantom.controllers.builtin:VirtualWall \
        --controller-arg stiffness=0.7518796992481203 --controller-arg damping=0.0015037593984962407
"""

from __future__ import annotations

import argparse
import time
import tomllib

import numpy as np

from experiments import haptic_suite
from experiments.scenes.suite_controller import ControllerPolicy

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


def episode(env, policy, seed: int = 0) -> dict:
    """One episode of ``policy`` (``time_step -> action``), started from the task's draw for
    ``seed`` (the same start for every policy)."""
    env.task.random.seed(seed)
    step = env.reset()
    ret, depth = 0.0, 0.0
    while not step.last():
        step = env.step(policy(step))
        ret += step.reward
        depth = max(depth, env.task.penetration_m(env.physics))
    return {"return": ret, "steps": round(env.physics.data.time / env.control_timestep()),
            "max_penetration_mm": 1e3 * depth,
            "activations": env.physics.muscle_activations()}


def controller_arguments(items) -> dict:
    """``KEY=VALUE`` items as keyword arguments, each value a TOML value (a number, true,
    a quoted string, an array)."""
    kwargs = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not (sep and key.strip()):
            raise SystemExit(f"--controller-arg {item}: expected KEY=VALUE")
        try:
            kwargs[key.strip()] = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            raise SystemExit(f"--controller-arg {item}: {text!r} is not a TOML value") from None
    return kwargs


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time-limit-s", type=float, default=4.0, help="episode length (s)")
    parser.add_argument("--stiffness", type=float, default=10.0, help="K at q1 (N m/rad)")
    parser.add_argument("--damping", type=float, default=0.02, help="B at q1 (N m s/rad)")
    parser.add_argument("--controller", help="also run this servo controller, "
                        "package.module:Name (from the working folder or installed)")
    parser.add_argument("--controller-arg", action="append", default=[], metavar="KEY=VALUE",
                        help="a keyword argument of the controller's constructor (repeatable)")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    env = haptic_suite.load("phantom_wrist", "hold_wall",
                            task_kwargs={"time_limit_s": args.time_limit_s, "random": 0})
    spec = env.action_spec()
    zero = episode(env, lambda step: np.zeros(3))
    wall = pd_wall(args.stiffness, args.damping, env.control_timestep(), spec)
    pd = episode(env, lambda step: wall(step.observation))
    rows = [("no wall", zero), (f"PD K={args.stiffness:g} B={args.damping:g}", pd)]
    if args.controller:
        try:
            policy = ControllerPolicy.for_environment(
                env, args.controller, **controller_arguments(args.controller_arg))
        except ValueError as error:
            raise SystemExit(f"--controller {args.controller}: {error}") from None
        rows.append((args.controller.rpartition(":")[2], episode(env, policy)))
    print(f"hold_wall on the wrist, {args.time_limit_s:g} s, co-contraction 0 -> 1")
    for name, r in rows:
        print(f"  {name:<22} return {r['return']:8.2f} of {r['steps']}   deepest "
              f"{r['max_penetration_mm']:6.2f} mm   activations "
              f"{np.array2string(r['activations'], precision=3)}")
    print(f"  ({time.perf_counter() - start:.1f} s)")


if __name__ == "__main__":
    main()
