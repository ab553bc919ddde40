"""Step a compiled MuJoCo model through precomputed controls and record its state.

The runner knows nothing of muscles or devices: it takes a model, a control array sampled at
the physics rate and a recording decimation, steps MuJoCo with the testbed's muscle callbacks
installed (``mujoco.rollout`` over a quarter second of controls per call, so no Python runs per
physics step; a chunk in which anything goes wrong is stepped again one step at a time to
locate it, which gives exactly the step-by-step loop's results), and returns the recorded
``time, qpos, qvel, act, ctrl`` samples with a status. It stops early, with
``status="diverged"``, the time and the cause, when the state becomes non-finite, MuJoCo raises
a warning (bad qacc, qpos, qvel or ctrl: MuJoCo would otherwise reset the state and carry on),
or a joint leaves ``max_abs_qpos``.

Controls for step ``k`` are applied over ``[t_k, t_k + h)``; experiments sample their inputs at
``t_k + h / 2`` (midpoint), which makes the zero-order hold second-order accurate for smooth
inputs and puts steps in the input exactly on the step boundary that follows them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
from mujoco import rollout

from experiments.framework.progress import progress as _progress
from humanarm.callbacks import HillMuscleCallbacks

__all__ = ["SimulationRecord", "simulate", "step_times"]

_WARNINGS = {
    mujoco.mjtWarning.mjWARN_BADQACC: "bad qacc (MuJoCo: acceleration not finite or too large)",
    mujoco.mjtWarning.mjWARN_BADQPOS: "bad qpos (MuJoCo: position not finite or too large)",
    mujoco.mjtWarning.mjWARN_BADQVEL: "bad qvel (MuJoCo: velocity not finite or too large)",
    mujoco.mjtWarning.mjWARN_BADCTRL: "bad ctrl (MuJoCo: control not finite)",
    mujoco.mjtWarning.mjWARN_INERTIA: "bad inertia (MuJoCo)",
}


@dataclass
class SimulationRecord:
    """Recorded samples of one simulation; ``time_s[j]`` is the time of sample ``j``."""

    time_s: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    act: np.ndarray
    ctrl: np.ndarray
    status: str = "ok"
    diverged_at_s: float | None = None
    cause: str = ""
    steps: int = 0
    meta: dict = field(default_factory=dict)

    @property
    def diverged(self) -> bool:
        return self.status == "diverged"


def step_times(model: mujoco.MjModel, duration_s: float) -> np.ndarray:
    """Start times ``t_k = k h`` of the steps that cover ``duration_s``."""
    n = int(round(duration_s / model.opt.timestep))
    return np.arange(n) * model.opt.timestep


#: Simulated seconds per ``mujoco.rollout`` call of :func:`simulate`.
_CHUNK_S = 0.25
_PHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS
_INTEGRATION = mujoco.mjtState.mjSTATE_INTEGRATION


def _get_state(model, data, spec) -> np.ndarray:
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    return state


def _set_physics(model, data, state) -> None:
    mujoco.mj_setState(model, data, state, _PHYSICS)


def _split(model, states):
    """``qpos, qvel, act`` of full-physics state vectors (rows; ``time`` comes first)."""
    nq, nv, na = model.nq, model.nv, model.na
    return (states[:, 1:1 + nq], states[:, 1 + nq:1 + nq + nv],
            states[:, 1 + nq + nv:1 + nq + nv + na])


def _rollout_chunk(model, data, controls, max_abs_qpos):
    """Step ``data`` through ``controls`` in one ``mujoco.rollout`` call (no Python per step).

    Returns ``(before, after)``: the full-physics state before each step, and after the last;
    or ``None``, with ``data`` as it was, if any step raised a MuJoCo warning, went non-finite,
    left ``max_abs_qpos`` or was reset by MuJoCo (the caller then replays the chunk).
    """
    saved = _get_state(model, data, _INTEGRATION)
    warned = [data.warning[w].number for w in _WARNINGS]
    start = _get_state(model, data, _PHYSICS)
    # rollout starts from a reset data: hand it the solver's warm start, or constrained
    # scenes drift from the step-by-step loop by ~1e-10 at every chunk boundary
    states, _ = rollout.rollout(model, data, start, controls,
                                initial_warmstart=data.qacc_warmstart.copy())
    states = states[0]
    times = np.concatenate([[start[0]], states[:, 0]])
    qpos = states[:, 1:1 + model.nq]
    nx = 1 + model.nq + model.nv + model.na
    good = (warned == [data.warning[w].number for w in _WARNINGS]
            and np.all(np.isfinite(states[:, :nx])) and np.all(np.diff(times) > 0)
            and (not model.nq or np.max(np.abs(qpos)) <= max_abs_qpos))
    if not good:
        mujoco.mj_setState(model, data, saved, _INTEGRATION)
        for w, number in zip(_WARNINGS, warned, strict=True):
            data.warning[w].number = number
        return None
    return np.vstack([start, states[:-1]]), states[-1]


def _replay(model, data, controls, k0, n, record_every, check_every, max_abs_qpos, sample, j):
    """Steps ``k0 .. k0 + n`` one by one with a check every ``check_every`` steps.

    Returns ``(j, k, cause, t_good)``: samples taken, the step reached, the divergence (empty
    if none) and the time of the last check that passed (samples after it are dropped).
    """
    j_good, t_good = j, float(data.time)
    for k in range(k0, k0 + n):
        if k % record_every == 0:
            sample(j, k)
            j += 1
        data.ctrl[:] = controls[k]
        mujoco.mj_step(model, data)
        if (k + 1) % check_every == 0 or k + 1 == controls.shape[0]:
            cause = _divergence(model, data, max_abs_qpos)
            if cause:
                return j_good, k, cause, t_good
            j_good, t_good = j, float(data.time)
    return j, k0 + n, "", t_good


def _divergence(model, data, max_abs_qpos) -> str:
    for warning, text in _WARNINGS.items():
        if data.warning[warning].number:
            return text
    for name in ("qpos", "qvel", "act"):
        if not np.all(np.isfinite(getattr(data, name))):
            return f"non-finite {name}"
    if model.nq and np.max(np.abs(data.qpos)) > max_abs_qpos:
        return f"|qpos| exceeded {max_abs_qpos:g}"
    return ""


def simulate(model: mujoco.MjModel, controls: np.ndarray, *, record_every: int = 1,
             data: mujoco.MjData | None = None, max_abs_qpos: float = 1e3,
             progress: str | None = None) -> SimulationRecord:
    """Step ``model`` once per row of ``controls`` (shape ``(nstep, nu)``) and record.

    Samples are taken before steps ``0, record_every, 2 record_every, ...`` and after the last
    step, so a run of ``nstep`` steps gives ``nstep // record_every + 1`` samples when
    ``record_every`` divides ``nstep``. ``progress`` is the label of a progress display
    (:mod:`experiments.framework.progress`; ``None``: none).

    Returns
    -------
    SimulationRecord
        With ``status`` ``"ok"`` or ``"diverged"``; on divergence the samples stop at the last
        good one.
    """
    controls = np.asarray(controls, dtype=float)
    nstep = controls.shape[0]
    if controls.ndim != 2 or controls.shape[1] != model.nu:
        raise ValueError(f"controls shape {controls.shape}: expected (nstep, {model.nu})")
    if record_every < 1:
        raise ValueError(f"record_every={record_every}: must be >= 1")
    data = data or mujoco.MjData(model)
    nrec = nstep // record_every + 1 + (nstep % record_every > 0)
    rec = SimulationRecord(np.empty(nrec), np.empty((nrec, model.nq)), np.empty((nrec, model.nv)),
                           np.empty((nrec, model.na)), np.empty((nrec, model.nu)))

    def sample(j, k):
        rec.time_s[j] = data.time
        rec.qpos[j] = data.qpos
        rec.qvel[j] = data.qvel
        rec.act[j] = data.act
        rec.ctrl[j] = controls[min(k, nstep - 1)]

    # Checking costs about as much as a step of a small model, so check every 10 ms of
    # simulated time; on divergence the record is cut back to the last check that passed.
    check_every = max(1, int(round(0.01 / model.opt.timestep)))
    chunk = check_every * max(1, int(round(_CHUNK_S / (check_every * model.opt.timestep))))
    j = 0
    k = 0
    with HillMuscleCallbacks(), _progress(progress or "simulation", nstep, unit="step",
                                          enabled=bool(progress)) as bar:
        while k < nstep:
            n = min(chunk, nstep - k)
            fast = _rollout_chunk(model, data, controls[k:k + n], max_abs_qpos)
            if fast is not None:  # the whole chunk passed every check
                before, after = fast
                steps = np.arange(-(-k // record_every) * record_every, k + n, record_every)
                rows = before[steps - k]
                span = slice(j, j + steps.size)
                rec.time_s[span] = rows[:, 0]
                rec.qpos[span], rec.qvel[span], rec.act[span] = _split(model, rows)
                rec.ctrl[span] = controls[steps]
                j += steps.size
                _set_physics(model, data, after)
                k += n
                bar.update(n)
                continue
            # Something went wrong in this chunk: step it again, checking every 10 ms, to
            # stop at the last good check exactly as the step-by-step loop always did.
            j, k, cause, t_good = _replay(model, data, controls, k, n, record_every,
                                         check_every, max_abs_qpos, sample, j)
            if cause:
                rec.status, rec.cause = "diverged", cause
                rec.diverged_at_s = t_good + model.opt.timestep * check_every
                break
            bar.update(n)
        else:
            if nstep % record_every == 0 or j < nrec:
                sample(j, nstep)
                j += 1
    rec.steps = k
    for name in ("time_s", "qpos", "qvel", "act", "ctrl"):
        setattr(rec, name, getattr(rec, name)[:j])
    return rec
