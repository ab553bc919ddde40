"""One run of one experiment into its run folder: what ``testbed run``, ``testbed paper`` and
``testbed regress`` all call."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from pathlib import Path

from experiments.framework import executors
from experiments.framework.children import beside
from experiments.framework.config import config_to_toml
from experiments.framework.errors import numerical_failure_summary, numerical_failures
from experiments.framework.experiment import Experiment, call
from experiments.framework.mjlog import warnings_to
from experiments.framework.outpath import check_lock_file, check_out, check_store
from experiments.framework.outputs import Outputs
from experiments.framework.runfolder import RunFolder, write_json
from experiments.framework.sweep import checkpoint_folder
from experiments.framework.version import testbed_version

__all__ = ["is_resumable", "check_run_folder", "run_experiment", "run_processes",
           "writer_processes"]


def is_resumable(experiment: Experiment) -> bool:
    """Whether ``experiment`` keeps finished points across an interrupted run: its declaration
    (:attr:`experiments.framework.experiment.Experiment.resumable`)."""
    return experiment.resumable


def check_run_folder(experiment: Experiment, out: Path) -> Path:
    """``out`` checked before anything runs: a new path or a previous run folder holding only
    the testbed's files (:func:`~experiments.framework.outpath.check_out`), no lock file beside
    it that is not the testbed's, and, for a resumable experiment, a checkpoint store beside it
    that is the testbed's; the path. Raises
    :class:`~experiments.framework.errors.BadInput` (one line) otherwise."""
    out = check_out(out)
    check_lock_file(out)  # the user's files beside it, before saying it will be replaced
    if is_resumable(experiment):
        check_store(checkpoint_folder(out))
    return out


def run_processes(config) -> int:
    """How many processes a run may use: the config's ``workers`` (the processes the user gave
    the run's sweep; 1 without such a key), 1 on the ``serial`` executor, which keeps
    everything in this process."""
    if executors.current().name == "serial":
        return 1
    return max(1, int(getattr(config, "workers", 1) or 1))


def writer_processes(config) -> int:
    """How many processes the writers after the answer may use side by side
    (:class:`~experiments.framework.outputs.Outputs`): :func:`run_processes`."""
    return run_processes(config)


@contextlib.contextmanager
def _early(experiment: Experiment, config):
    """The experiment's early work
    (:attr:`~experiments.framework.experiment.Experiment.early`), a
    :class:`~experiments.framework.children.Beside` (``None`` without): started beside the run
    module's import and the run when it may use more than one process, else computed when
    first asked for; its worker then runs the writers after the answer but the last, with
    what it has imported (:class:`~experiments.framework.outputs.Outputs`' ``helper``), and
    ends after them."""
    if experiment.early is None:
        yield None
        return
    with beside(call, experiment.early, config, parallel=run_processes(config) > 1) as result:
        yield result


def run_experiment(experiment: Experiment, config, out: Path, *, spawn: bool = False,
                   figures: bool = True, answer: Callable[[dict], None] | None = None) -> dict:
    """Run ``experiment`` with a built config into the run folder ``out``; its summary.

    A resumable experiment (:func:`is_resumable`) gets ``checkpoint_folder(out)``, a store that
    outlives an interrupted run; it is removed once ``out`` is complete and in place. MuJoCo's
    warnings go to the run folder's ``mujoco.log``; a numerical failure of the analysis after
    the simulation ends the run as ``"diverged"`` with the failure as its cause.

    ``answer(summary)`` is called as soon as the summary is known (the command line prints the
    status and table there): for an experiment that answers first
    (:attr:`~experiments.framework.experiment.Experiment.answer_first`) before its figures and
    recording are written (:class:`experiments.framework.outputs.Outputs`), which
    ``figures=False`` skips (the summary then lists them as ``skipped_files``); for any other
    experiment once its run function has returned. The run folder is in place only when
    everything is written, after ``answer``; the summary written to it adds the run's MuJoCo
    warnings, its total wall time and, answering first, ``answer_wall_time_s``, the writers'
    ``outputs_wall_time_s`` (each writer's own, by label), ``outputs_total_wall_time_s`` (all
    of them) and ``outputs_processes`` (how many processes they ran in side by side:
    :func:`writer_processes`).
    """
    if not figures and not experiment.answer_first:
        raise ValueError(f"figures=False: {experiment.name} draws its figures during its run")
    if hasattr(config, "resolved"):
        config = config.resolved()
    store = checkpoint_folder(out) if is_resumable(experiment) else None
    extra = {} if store is None else {"checkpoint_dir": store}
    start = time.perf_counter()
    # the early worker is ended before the temporary folder is removed (contexts end in turn)
    with RunFolder(out, store=store) as tmp, _early(experiment, config) as early:
        (tmp / "config.toml").write_text(config_to_toml(config, experiment.name))
        outputs = (Outputs(tmp, write=figures, processes=writer_processes(config),
                           helper=early) if experiment.answer_first else None)
        if outputs is not None:
            extra["outputs"] = outputs
        if early is not None:
            extra["early"] = early
        with warnings_to(tmp / "mujoco.log") as warnings:
            try:
                summary = experiment.run(config, tmp, spawn=spawn, **extra)
            except numerical_failures() as exc:  # extreme but valid physics: a result
                summary = numerical_failure_summary(exc)
                outputs = None  # nothing to draw
            summary = {"experiment": experiment.name, "testbed_version": testbed_version(),
                       **summary, "mujoco_warnings": warnings[0],
                       "total_wall_time_s": time.perf_counter() - start}
            if outputs is not None and outputs.skipped:
                summary["skipped_files"] = list(outputs.skipped)
            if answer is not None:
                answer(summary)
            if outputs is not None:
                summary["answer_wall_time_s"] = time.perf_counter() - start
                outputs.finish()
                summary["outputs_wall_time_s"] = dict(outputs.timings)
                summary["outputs_total_wall_time_s"] = outputs.wall_s
                summary["outputs_processes"] = outputs.used_processes
        summary["mujoco_warnings"] = warnings[0]
        summary["total_wall_time_s"] = time.perf_counter() - start
        write_json(tmp / "summary.json", summary)
    return summary
