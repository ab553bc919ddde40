"""The plumbing around ``mujoco.sysid`` that the grey-box fit (:mod:`experiments.sysid.greybox`)
runs inside: absl's and MuJoCo's warnings kept quiet or collected, and a rollout with the
muscle callbacks installed that turns a diverging candidate into a NaN trajectory."""

from __future__ import annotations

import contextlib
from types import ModuleType

import mujoco
import numpy as np

from humanarm.callbacks import HillMuscleCallbacks

__all__ = ["quiet_absl", "collect_mujoco_warnings", "rollout_with_callbacks"]


@contextlib.contextmanager
def quiet_absl():
    """``mujoco.sysid`` logs through absl (missing-sensor and start-at-bound warnings)."""
    from absl import logging as absl_logging

    before = absl_logging.get_verbosity()
    absl_logging.set_verbosity(absl_logging.ERROR)
    try:
        yield
    finally:
        absl_logging.set_verbosity(before)


@contextlib.contextmanager
def collect_mujoco_warnings(messages: list[str]):
    """MuJoCo's warnings (an unstable candidate prints one per rollout) into ``messages``.

    The warning handler is process-global: the previous one is put back on exit."""
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(messages.append)
    try:
        yield
    finally:
        mujoco.set_mju_user_warning(previous)


def rollout_with_callbacks(sysid: ModuleType, diverged: list[int]):
    """A ``custom_rollout``: ``mujoco.rollout`` on one thread with the muscle callbacks installed.

    What ``sysid_rollout`` does, and one thing more: a candidate that makes the scene unstable
    (MuJoCo then resets the data, and the time runs backwards, which ``TimeSeries`` refuses)
    gets a NaN trajectory on the expected time grid, so the optimizer rejects the step
    (``mujoco.minimize`` retries non-finite objectives with more regularisation); ``diverged``
    counts them. The models it receives were compiled by ``build_model`` before, outside the
    callback block.
    """
    import mujoco.rollout as mj_rollout

    def rollout(*, models, datas, control_signal, initial_states, rollout_signal_mapping,
                rollout_state_mapping, ctrl_mapping, **_):
        controls = np.stack([c.data[:-1] for c in control_signal])
        control_times = np.stack([c.times[:-1] for c in control_signal])
        starts = np.stack(initial_states)
        with HillMuscleCallbacks():
            state, sensordata = mj_rollout.rollout(list(models), list(datas), starts,
                                                   controls)
        out = []
        for i, model in enumerate(models):
            times = state[i, :, 0]
            if not (np.all(np.isfinite(state[i])) and np.all(np.diff(times) > 0)):
                diverged[0] += 1
                h = model.opt.timestep
                times = starts[i, 0] + h * np.arange(1, times.size + 1)
                state[i, :, 1:] = np.nan
                state[i, :, 0] = times
                sensordata[i] = np.nan
            out.append(sysid.SystemTrajectory(
                model=model,
                control=sysid.TimeSeries(control_times[i], controls[i], ctrl_mapping),
                sensordata=sysid.TimeSeries(times, sensordata[i], rollout_signal_mapping),
                initial_state=starts[i],
                state=sysid.TimeSeries(times, state[i], rollout_state_mapping)))
        return out

    return rollout
