"""One run of one experiment into its run folder: what ``testbed run``, ``testbed paper`` and
``testbed regress`` all call."""

from __future__ import annotations

import inspect
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from experiments.framework.config import config_to_toml
from experiments.framework.runfolder import RunFolder, write_json
from experiments.framework.sweep import checkpoint_folder

__all__ = ["Experiment", "is_resumable", "run_experiment", "testbed_version"]


@dataclass(frozen=True)
class Experiment:
    """An experiment: a typed config and a function that runs it into a folder.

    ``run(config, folder, spawn=...)`` writes the experiment's own files (traces, figures,
    ``recording.rrd``) into ``folder`` and returns the headline numbers for ``summary.json``,
    including ``"status"``.
    """

    name: str
    description: str
    config_cls: type
    run: Callable[..., dict]


def testbed_version() -> str:
    """The installed package's version (``"unknown"`` when it is not installed)."""
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("haptic-testbed")
    except PackageNotFoundError:
        return "unknown"


def is_resumable(experiment: Experiment) -> bool:
    """Whether ``experiment`` keeps finished points across an interrupted run."""
    return "checkpoint_dir" in inspect.signature(experiment.run).parameters


def run_experiment(experiment: Experiment, config, out: Path, *, spawn: bool = False) -> dict:
    """Run ``experiment`` with a built config into the run folder ``out``; its summary.

    A resumable experiment (:func:`is_resumable`) gets ``checkpoint_folder(out)``, a store that
    outlives an interrupted run; it is removed once ``out`` is complete and in place.
    """
    if hasattr(config, "resolved"):
        config = config.resolved()
    store = checkpoint_folder(out) if is_resumable(experiment) else None
    extra = {} if store is None else {"checkpoint_dir": store}
    start = time.perf_counter()
    with RunFolder(out) as tmp:
        (tmp / "config.toml").write_text(config_to_toml(config, experiment.name))
        summary = experiment.run(config, tmp, spawn=spawn, **extra)
        summary = {"experiment": experiment.name, "testbed_version": testbed_version(),
                   **summary, "total_wall_time_s": time.perf_counter() - start}
        write_json(tmp / "summary.json", summary)
    if store is not None:
        shutil.rmtree(store, ignore_errors=True)
    return summary
