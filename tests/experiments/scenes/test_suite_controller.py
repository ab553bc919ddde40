"""A servo controller as a policy of the haptic suite (experiments.scenes.suite_controller)."""

import math

import dm_env
import numpy as np
import pytest
from dm_env import specs

from experiments import haptic_suite as hs
from experiments.scenes.suite_controller import ControllerPolicy
from phantom.controllers.builtin import VirtualWall

T = 1e-3
SPEC = specs.BoundedArray((3,), float, minimum=[-2.0] * 3, maximum=[3.0] * 3)


class Recorder:
    """Returns ``force`` and records what it was called with."""

    def __init__(self, force=0.0):
        self.force, self.calls, self.resets = force, [], 0

    def reset(self):
        self.resets += 1

    def __call__(self, t, x, v):
        self.calls.append((t, float(x[0]), float(v[0])))
        return np.array([self.force])


def _obs(t, angle, reference, name="wall_rad"):
    return {"encoder_counts": np.zeros(3, np.int64),
            "joint_angles_rad": np.array([angle, 0.3, -0.2]), "time_s": np.float64(t),
            name: np.float64(reference)}


def test_controller_sees_the_encoder_from_the_reference_and_a_backward_difference():
    rec = Recorder()
    policy = ControllerPolicy(rec, SPEC, period_s=T)
    angles = [0.5, 0.5012, 0.5009, 0.5030]
    policy(dm_env.restart(_obs(0.0, angles[0], 0.5)))
    for k, a in enumerate(angles[1:], start=1):
        policy(dm_env.transition(0.0, _obs(k * T, a, 0.5)))
    x = [a - 0.5 for a in angles]
    assert [c[1] for c in rec.calls] == x
    assert [c[2] for c in rec.calls] == [0.0] + [(x[k] - x[k - 1]) / T for k in (1, 2, 3)]
    assert [c[0] for c in rec.calls] == [k * T for k in range(4)]
    assert rec.resets == 1                       # at the episode's first step
    # a new episode resets the controller and the estimate: v = 0 again, whatever came before
    policy(dm_env.restart(_obs(0.0, 0.7, 0.5)))
    assert rec.resets == 2 and rec.calls[-1][2] == 0.0
    # a moving reference (track's target) is subtracted at each step
    policy(dm_env.restart(_obs(0.0, 0.1, 0.02, "target_rad")))
    policy(dm_env.transition(0.0, _obs(T, 0.1, 0.03, "target_rad")))
    assert rec.calls[-1][1] == pytest.approx(0.07) and rec.calls[-1][2] == pytest.approx(-10.0)


def test_velocity_low_pass_by_hand():
    rec = Recorder()
    policy = ControllerPolicy(rec, SPEC, period_s=T, velocity_cutoff_hz=50.0)
    a = math.exp(-2 * math.pi * 50.0 * T)
    policy(dm_env.restart(_obs(0.0, 0.0, 0.0)))
    policy(dm_env.transition(0.0, _obs(T, 1e-3, 0.0)))
    policy(dm_env.transition(0.0, _obs(2 * T, 3e-3, 0.0)))
    v1 = (1 - a) * 1.0
    assert [c[2] for c in rec.calls] == pytest.approx([0.0, v1, a * v1 + (1 - a) * 2.0],
                                                      rel=1e-12)


@pytest.mark.parametrize("force, applied", [(10.0, 3.0), (-10.0, -2.0), (1.25, 1.25)])
def test_force_is_the_base_motor_clipped_to_the_spec_the_others_zero(force, applied):
    action = ControllerPolicy(Recorder(force), SPEC, period_s=T)(dm_env.restart(
        _obs(0.0, 0.0, 0.0)))
    assert action.tolist() == [applied, 0.0, 0.0]


def test_bad_controllers_and_arguments_are_one_line_errors():
    with pytest.raises(ValueError, match=r"^controller 'no_such_module:X': no module") as e:
        ControllerPolicy("no_such_module:X", SPEC, period_s=T)
    assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match="missing a required argument: 'stiffness' "
                       r"\(given: stiffnes\)"):
        ControllerPolicy("phantom.controllers.builtin:VirtualWall", SPEC, period_s=T, stiffnes=1.0)
    with pytest.raises(ValueError, match="unexpected keyword argument 'dampin'"):
        ControllerPolicy("phantom.controllers.builtin:VirtualWall", SPEC, period_s=T, stiffness=1.0,
                         dampin=1.0)
    with pytest.raises(ValueError, match="only for a 'package.module:Name' controller"):
        ControllerPolicy(Recorder(), SPEC, period_s=T, stiffness=1.0)
    with pytest.raises(ValueError, match="has no reset"):
        ControllerPolicy(object(), SPEC, period_s=T)
    with pytest.raises(ValueError, match="period_s=0: must be > 0"):
        ControllerPolicy(Recorder(), SPEC, period_s=0)
    with pytest.raises(ValueError, match="force nan at t=0 s"):
        ControllerPolicy(Recorder(math.nan), SPEC, period_s=T)(dm_env.restart(
            _obs(0.0, 0.0, 0.0)))
    with pytest.raises(ValueError, match="need one of wall_rad, target_rad"):
        ControllerPolicy(Recorder(), SPEC, period_s=T)(dm_env.restart(
            {"joint_angles_rad": np.zeros(3), "time_s": 0.0}))


def _pd_wall(stiffness_nm_rad, damping_nms_rad, gear, spec):
    """The hand-written one-sided PD wall of examples/hold_wall_pd.py (observation -> action),
    sharing no code with the policy: K and B at q1, the motor torque tau / gear."""
    previous = {"q1": None}

    def policy(observation):
        q1 = float(observation["joint_angles_rad"][0])
        q_prev = q1 if previous["q1"] is None else previous["q1"]
        previous["q1"] = q1
        depth = q1 - float(observation["wall_rad"])
        tau = 0.0
        if depth > 0:
            tau = -(stiffness_nm_rad * depth + damping_nms_rad * (q1 - q_prev) / T)
        return np.clip(np.array([tau / gear, 0.0, 0.0]), spec.minimum, spec.maximum)

    return policy


def _env():
    """A 0.3 s hold_wall episode, seed 0 (a fresh environment: the same start each time)."""
    return hs.load("phantom_wrist", "hold_wall", task_kwargs={"time_limit_s": 0.3, "random": 0})


def _episode(env, policy):
    step, rewards, q1 = env.reset(), [], []
    while not step.last():
        step = env.step(policy(step))
        rewards.append(step.reward)
        q1.append(env.physics.base_angle_rad())
    return np.array(rewards), np.array(q1)


@pytest.mark.parametrize("route", ["ControlLaw", "spec"])
def test_built_in_wall_as_a_policy_renders_the_hand_written_pd_wall(route):
    """The built-in wall (motor units: K / gear) through the policy and an independently
    written PD wall on the same hold_wall episode: the same trajectory to rounding, and the
    wall is felt (the device ends nearer the surface than with no wall)."""
    env = _env()
    gear = env.physics.layout.yaw_gear
    k, b = 10.0, 0.02
    if route == "ControlLaw":
        policy = ControllerPolicy.for_environment(env, VirtualWall(k / gear, b / gear))
    else:
        policy = ControllerPolicy.for_environment(env, "phantom.controllers.builtin:VirtualWall",
                                                  stiffness=k / gear, damping=b / gear)
    rewards, q1 = _episode(env, policy)
    hand = _pd_wall(k, b, gear, env.action_spec())
    hand_rewards, hand_q1 = _episode(_env(), lambda step: hand(step.observation))
    assert rewards.size == 300
    np.testing.assert_allclose(q1, hand_q1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rewards, hand_rewards, rtol=1e-9, atol=1e-12)
    _, free_q1 = _episode(_env(), lambda step: np.zeros(3))
    wall = env.task.q1_0
    assert q1[-1] - wall < 0.5 * (free_q1[-1] - wall)


def test_delay_holds_each_command_d_ticks_then_clips_it_as_the_servo_does():
    """``delay_samples=2``: the action at tick k is the command of tick k - 2 (0 before),
    clipped after the delay; a new episode empties the line."""
    forces = iter([1.0, 2.5, 10.0, -0.5, -7.0, 4.0])

    class Ramp(Recorder):
        def __call__(self, t, x, v):
            super().__call__(t, x, v)
            return np.array([next(forces)])

    policy = ControllerPolicy(Ramp(), SPEC, period_s=T, delay_samples=2)
    actions = [policy(dm_env.restart(_obs(0.0, 0.0, 0.0)))[0]]
    actions += [policy(dm_env.transition(0.0, _obs(k * T, 0.0, 0.0)))[0] for k in (1, 2, 3)]
    assert actions == [0.0, 0.0, 1.0, 2.5]
    assert policy(dm_env.transition(0.0, _obs(4 * T, 0.0, 0.0)))[0] == 3.0   # 10 clipped
    assert policy(dm_env.restart(_obs(0.0, 0.0, 0.0)))[0] == 0.0              # emptied
    with pytest.raises(ValueError, match=r"delay_samples=-1: must be a whole number >= 0"):
        ControllerPolicy(Recorder(), SPEC, period_s=T, delay_samples=-1)
    with pytest.raises(ValueError, match=r"delay_samples=1.5"):
        ControllerPolicy(Recorder(), SPEC, period_s=T, delay_samples=1.5)


def test_tick_time_is_the_servos_clock_not_the_observed_time():
    """``t_k = t_0 + k T`` from the first observation's time: a physics clock that accumulates
    its steps (0.1 + 0.001 + ... drifts from 0.1 + k 0.001) does not reach the controller."""
    rec = Recorder()
    policy = ControllerPolicy(rec, SPEC, period_s=T)
    clock = 0.1
    policy(dm_env.restart(_obs(clock, 0.0, 0.0)))
    for _ in range(1, 200):
        clock += T
        policy(dm_env.transition(0.0, _obs(clock, 0.0, 0.0)))
    assert [c[0] for c in rec.calls] == [0.1 + k * T for k in range(200)]
    assert clock != 0.1 + 199 * T                     # the accumulated clock did drift


def test_reference_none_or_by_name():
    """``reference=None``: the controller sees the encoder's angle itself (``x - 0.0`` is ``x``
    to the bit); a name subtracts that observation; an absent name is a one-line error."""
    rec = Recorder()
    policy = ControllerPolicy(rec, SPEC, period_s=T, reference=None)
    policy(dm_env.restart(_obs(0.0, 0.123456789, 0.5)))
    assert rec.calls[-1][1] == 0.123456789
    obs = _obs(0.0, 0.3, 0.5) | {"zero_rad": np.float64(0.25)}
    ControllerPolicy(rec, SPEC, period_s=T, reference="zero_rad")(dm_env.restart(obs))
    assert rec.calls[-1][1] == 0.3 - 0.25
    with pytest.raises(ValueError, match=r"^reference='nope': not an observation \(keys "):
        ControllerPolicy(rec, SPEC, period_s=T, reference="nope")(dm_env.restart(obs))
    with pytest.raises(ValueError, match=r"reference=3: must be 'auto'"):
        ControllerPolicy(rec, SPEC, period_s=T, reference=3)
    with pytest.raises(ValueError, match=r"^observation \['time_s'\]: needs joint_angles_rad"):
        ControllerPolicy(rec, SPEC, period_s=T, reference=None)(dm_env.restart(
            {"time_s": np.float64(0.0)}))
    flat = hs.load("phantom_finger", "adaptive_compliance", task_kwargs={
        "relaxed_s": 0.004, "ramp_s": 0.001, "hold_s": 0.0, "window_s": 0.001},
        environment_kwargs={"flat_observation": True})
    with pytest.raises(ValueError, match=r"^observation \['observations'\]: needs joint_"):
        ControllerPolicy(rec, SPEC, period_s=T, reference=None)(flat.reset())
