"""What an experiment declares: its name, its config class, its run and headline functions.

Each experiment is one package ``experiments/<name>/`` whose ``__init__`` sets ``EXPERIMENT``
to an :class:`Experiment`; :mod:`experiments.registry` finds them. The config, run and headline
are named by dotted path (``module:attribute``) and imported only when asked for, so that
``testbed list`` and ``testbed run NAME --help`` load none of the simulation's heavy modules.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass

__all__ = ["Experiment", "call"]


def _load(path: str):
    module, _, attr = path.partition(":")
    return getattr(importlib.import_module(module), attr)


def call(path: str, *args):
    """``fn(*args)`` for the function at the ``module:attribute`` path ``path``, imported
    here: in a worker process, the import is the worker's, not its parent's."""
    return _load(path)(*args)


@dataclass(frozen=True)
class Experiment:
    """An experiment: a typed config and a function that runs it into a folder.

    ``run(config, folder, spawn=...)`` writes the experiment's own files (traces, figures,
    ``recording.rrd``) into ``folder`` and returns the headline numbers for ``summary.json``,
    including ``"status"``; ``headline(summary)`` gives the rows ``(quantity, value, unit)``
    printed after a run and by ``testbed show`` (:mod:`experiments.framework.headline`).
    ``sweeps``: its points run through :func:`experiments.framework.sweep.run_jobs`, so
    ``--executor`` applies. ``resumable``: its run function takes ``checkpoint_dir`` (the store
    :func:`experiments.framework.sweep.checkpoint_folder` names beside the run folder) and keeps
    finished points there, so an interrupted run resumes where it stopped
    (keyed by its run module's ``store_key(config)``, built on
    :func:`experiments.framework.sweep.checkpoint_key`); the declaration is
    held to the run function's signature by ``tests/experiments/test_registry.py``.
    ``answer_first``: its run function takes ``outputs``
    (:class:`experiments.framework.outputs.Outputs`) and queues its figures and recording
    there, so the answer is printed before they are drawn and ``--no-figures`` skips them
    (held to the signature by the same test).
    ``early``: the ``module:attribute`` path of work that needs the config alone (the onset's
    predictions), ``early(config)``; the session starts it beside the run from the moment the
    config is known, in a worker process that imports what it needs while this process imports
    the run module (:func:`experiments.framework.children.beside`, when the run may use more than
    one process), and passes the run function ``early``, a callable that returns its result
    (held to the signature by the same test); that worker then draws an ``answer_first``
    experiment's writers but the last, after the answer
    (:class:`experiments.framework.outputs.Outputs`' ``helper``).
    ``config``, ``runner`` and ``headliner`` are ``module:attribute`` paths, imported when first
    used.
    """

    name: str
    description: str
    config: str
    runner: str
    headliner: str
    sweeps: bool = False
    resumable: bool = False
    answer_first: bool = False
    early: str | None = None

    @property
    def config_cls(self) -> type:
        return _load(self.config)

    @property
    def run(self):
        return _load(self.runner)

    @property
    def headline(self):
        """``headline(summary) -> [(quantity, value, unit), ...]``, next to the run function;
        :func:`experiments.framework.headline.scalar_rows` for a study without one."""
        from experiments.framework.headline import failure_rows, scalar_rows

        try:
            rows = _load(self.headliner)
        except AttributeError:
            rows = scalar_rows
        return lambda summary: failure_rows(summary) or rows(summary)


def study(name: str, description: str, config: str, run: str, sweeps: bool = False,
          resumable: bool = False, headline: str = "run",
          answer_first: bool = False, early: str | None = None) -> Experiment:
    """The declaration of the experiment in package ``experiments.<name with _>``: its config
    class ``config`` in its ``config`` module, its run function ``run`` in its ``run`` module
    and ``headline`` in its ``headline`` module (``run`` by default; a light ``report`` module
    lets ``testbed show`` print the table without importing the simulation); ``early``, a
    function of its ``run`` module (:class:`Experiment`)."""
    package = f"experiments.{name.replace('-', '_')}"
    return Experiment(name, description, f"{package}.config:{config}", f"{package}.run:{run}",
                      f"{package}.{headline}:headline", sweeps, resumable, answer_first,
                      None if early is None else f"{package}.run:{early}")
