"""Start-up time of the ``testbed`` command line, against the 0.5 s target.

Runs each command below (``run NAME --help`` for every registered experiment) in a fresh
interpreter (``python -m experiments.cli ...``, which is what the ``testbed`` console script
does) ``--repeat`` times and prints the best wall time of each, and its ratio to the target, in
one table::

    python bench/startup.py [--repeat 5]

The best of several runs is the figure of merit: the other runs measure what else the machine
was doing. The interpreter's own start-up (``python -c pass``) is printed too, as the floor.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

from experiments.registry import EXPERIMENTS

TARGET_S = 0.5

COMMANDS = [["--version"], ["--help"], ["list"], ["run", "--help"],
            *(["run", name, "--help"] for name in EXPERIMENTS)]


def best_time(argv: list[str], repeat: int) -> float | None:
    """Best wall time (s) of ``repeat`` runs of ``argv``; ``None`` if it does not exit 0."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        proc = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        if proc.returncode != 0:
            return None
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per command (best counts)")
    args = parser.parse_args()
    runs = [("python -c pass", [sys.executable, "-c", "pass"])]
    runs += [("testbed " + " ".join(cmd), [sys.executable, "-m", "experiments.cli", *cmd])
             for cmd in COMMANDS]
    width = max(len(name) for name, _ in runs)
    print(f"{'command':<{width}}  best of {args.repeat} [s]  / {TARGET_S} s target", flush=True)
    for name, argv in runs:
        t = best_time(argv, args.repeat)
        if t is None:
            print(f"{name:<{width}}  {'fails':>14}", flush=True)
        else:
            print(f"{name:<{width}}  {t:>14.3f}  {t / TARGET_S:>14.2f}", flush=True)


if __name__ == "__main__":
    main()
