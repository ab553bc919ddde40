"""``testbed``: the command line of the haptic testbed.

::

    testbed list
    testbed run NAME [--set KEY=VALUE ...] [--config FILE.toml] [--out DIR] [--spawn]
                     [--executor local|dask] [--scheduler ADDRESS]
    testbed run NAME --help          # the experiment's parameters
    testbed paper [--out DIR]        # every figure of the README
    testbed regress [--update] [--scenario NAME]   # default onsets against their baselines
    testbed replay FILE.rrd

Bad input gives one line on stderr naming the key, the value and what is allowed, exit code 2,
and no run folder. Ctrl-C gives one line, exit code 130, and no run folder; an experiment that
is a sweep (its run function takes ``checkpoint_dir``) keeps its finished points beside the run
folder (:func:`experiments.framework.sweep.checkpoint_folder`), and the same command with the same
``--out`` resumes it. ``--executor dask --scheduler tcp://HOST:PORT`` runs the points of such
a sweep on an existing Dask distributed cluster instead of local processes
(:mod:`experiments.framework.executors`); the results are the same.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import sys
from pathlib import Path

from experiments.framework import executors
from experiments.framework.config import ConfigError, build_config, describe_config
from experiments.framework.session import is_resumable, run_experiment
from experiments.framework.sweep import checkpoint_folder
from experiments.registry import EXPERIMENTS, get_experiment

__all__ = ["main"]

EXIT_USAGE = 2


def _default_out(name: str) -> Path:
    return Path("runs") / f"{name}-{_dt.datetime.now().strftime('%Y%m%d-%H%M%S')}"


def _param_help(name: str) -> str:
    experiment = get_experiment(name)
    rows = describe_config(experiment.config_cls)
    width = max(len(k) for k, _, _ in rows)
    lines = [f"testbed run {name}: {experiment.description}", "",
             "usage: testbed run " + name + " [--set KEY=VALUE ...] [--config FILE.toml] "
             "[--out DIR] [--spawn] [--executor local|dask] [--scheduler ADDRESS]", "",
             "parameters (KEY, default, meaning):"]
    lines += [f"  {k:<{width}}  {d:<12} {h}" for k, d, h in rows]
    return "\n".join(lines)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="testbed", description="MuJoCo closed-loop haptic testbed: "
                                "Hill-muscle limbs, co-contraction and limit cycles.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    sub.add_parser("list", help="list the experiments", description="List the experiments.")
    run = sub.add_parser("run", help="run one experiment", add_help=False,
                         description="Run one experiment; `testbed run NAME --help` lists its "
                         "parameters.")
    run.set_defaults(run_parser=run)
    run.add_argument("name", nargs="?", metavar="NAME")
    run.add_argument("-h", "--help", action="store_true")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="override a parameter (repeatable)")
    run.add_argument("--config", metavar="FILE.toml", help="parameters from a TOML file")
    run.add_argument("--out", metavar="DIR", type=Path, help="run folder (default runs/NAME-TIME)")
    run.add_argument("--spawn", action="store_true", help="also stream to a live Rerun viewer")
    run.add_argument("--executor", choices=("local", "dask"), default="local",
                     help="where a sweep's points run: local processes (default) or a Dask "
                     "cluster (needs --scheduler)")
    run.add_argument("--scheduler", metavar="ADDRESS",
                     help="Dask scheduler address for --executor dask, e.g. tcp://127.0.0.1:8786")
    paper = sub.add_parser("paper", help="reproduce every figure of the README",
                           description="Reproduce the seed's figures and the integrator study.")
    paper.add_argument("--out", metavar="DIR", type=Path, default=Path("runs/paper"))
    regress = sub.add_parser("regress", help="recompute the default onsets against baselines",
                             description="Recompute the limit-cycle onset of the default "
                             "scenarios and compare with experiments/baselines/; exit 1 when "
                             "one moved beyond its tolerance.")
    regress.add_argument("--update", action="store_true",
                         help="rewrite the baselines with the new values")
    regress.add_argument("--scenario", action="append", metavar="NAME",
                         help="only this scenario (repeatable)")
    replay = sub.add_parser("replay", help="open a saved recording in the Rerun viewer",
                            description="Open a saved .rrd in the Rerun viewer.")
    replay.add_argument("file", metavar="FILE.rrd", type=Path)
    return p


def _error(message: str, code: int = EXIT_USAGE) -> int:
    print(f"testbed: error: {message}", file=sys.stderr)
    return code


def _cmd_run(args) -> int:
    if args.name is None:
        if args.help:
            print(args.run_parser.format_help())
            return 0
        return _error("run needs an experiment NAME; see `testbed list`")
    if args.name not in EXPERIMENTS:
        return _error(f"unknown experiment {args.name!r}; allowed: {', '.join(EXPERIMENTS)}")
    if args.help:
        print(_param_help(args.name))
        return 0
    experiment = get_experiment(args.name)
    try:
        config = build_config(experiment.config_cls, sets=args.set, file=args.config)
    except ConfigError as exc:
        return _error(str(exc))
    if args.executor == "dask" and not args.scheduler:
        return _error("--executor dask needs --scheduler ADDRESS (e.g. tcp://127.0.0.1:8786)")
    if args.scheduler and args.executor != "dask":
        return _error(f"--scheduler {args.scheduler}: only used with --executor dask")
    out = args.out or _default_out(args.name)
    try:
        with executors.using(args.executor, args.scheduler):
            summary = run_experiment(experiment, config, out, spawn=args.spawn)
    except KeyboardInterrupt:
        store = checkpoint_folder(out)
        if is_resumable(experiment) and store.is_dir():
            return _error(f"interrupted; no run folder written; finished points kept in {store},"
                          f" rerun with --out {out} to resume", 130)
        raise
    print(f"{args.name}: status {summary['status']}; run folder {out.resolve()}")
    return 0


def _cmd_paper(args) -> int:
    from experiments.paper import run_paper

    folder = run_paper(args.out)
    print(f"paper: run folder {folder.resolve()}")
    return 0


def _cmd_regress(args) -> int:
    from experiments.regress import regress

    try:
        return regress(update=args.update, names=args.scenario)
    except KeyError as exc:
        return _error(str(exc.args[0]))


def _cmd_replay(args) -> int:
    from experiments.framework.rerun_log import replay

    try:
        return replay(args.file)
    except FileNotFoundError:
        return _error(f"replay {args.file}: no such file", 1)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "list":
        width = max(map(len, EXPERIMENTS))
        for name, e in EXPERIMENTS.items():
            print(f"{name:<{width}}  {e.description}")
        return 0
    try:
        return {"run": _cmd_run, "paper": _cmd_paper, "regress": _cmd_regress,
                "replay": _cmd_replay}[args.command](args)
    except KeyboardInterrupt:
        return _error("interrupted; no run folder written", 130)


if __name__ == "__main__":
    sys.exit(main())
