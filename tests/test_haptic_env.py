"""The coupled device and limb as a dm_env environment."""

import unittest

import numpy as np
import pytest
from dm_env import StepType, test_utils

from experiments.scenes.haptic_env import HapticEnv


@pytest.fixture(scope="module")
def env():
    return HapticEnv("wrist", cocontraction=0.5, duration_s=0.05)


def test_specs_and_observations(env):
    step = env.reset()
    assert step.step_type == StepType.FIRST
    spec = env.action_spec()
    assert spec.shape == (3,) and np.all(spec.maximum == pytest.approx(0.129))
    for name, s in env.observation_spec().items():
        s.validate(step.observation[name])
    assert step.observation["time_s"] == 0.0


def test_episode_runs_to_its_duration_and_restarts(env):
    step = env.reset()
    n = 0
    while not step.last():
        step = env.step(np.zeros(3))
        n += 1
    assert n == 50 and step.observation["time_s"] == pytest.approx(0.05)
    assert step.discount == 1.0
    assert env.step(np.zeros(3)).first()


def test_motor_torque_moves_the_base_and_encoders_are_quantised(env):
    env.reset()
    start = env.reset().observation["encoder_counts"].copy()
    for _ in range(30):
        step = env.step([0.05, 0.0, 0.0])
    counts = step.observation["encoder_counts"]
    assert counts[0] > start[0] + 5
    angles = step.observation["joint_angles_rad"]
    assert np.all(angles <= env.data.qpos[[env.model.joint(n).qposadr[0]
                                           for n in ("yaw", "shoulder", "elbow")]] + 1e-12)


def test_bad_action_and_config_raise(env):
    env.reset()
    with pytest.raises(ValueError, match="action="):
        env.step([np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="cocontraction=1.5"):
        HapticEnv(cocontraction=1.5)


class TestConformance(test_utils.EnvironmentTestMixin, unittest.TestCase):
    """dm_env's own conformance checks (specs honoured, step types in order)."""

    def make_object_under_test(self):
        return HapticEnv("wrist", cocontraction=0.0, duration_s=0.02)
