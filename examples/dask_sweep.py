"""A sweep on a local Dask cluster: the onset experiment's co-contraction sweep on 2 workers.

``experiments.framework.executors.using("dask", address)`` sends every job of a sweep
(``experiments.framework.sweep.run_jobs``) to the Dask cluster at ``address``; here that
cluster is a ``distributed.LocalCluster`` of two single-threaded worker processes started by
the script (on the command line: ``testbed run onset --executor dask --scheduler
tcp://HOST:PORT`` with a cluster of your own). The results are the same as a local run.
Without the ``dask`` extra
(``pip install 'haptic-testbed[dask]'``) the script says so and exits 0::

    python examples/dask_sweep.py                          # 11 levels, 3 s runs
    python examples/dask_sweep.py --points 3 --duration-s 0.6 --tolerance 0.2 --out /tmp/o
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from experiments.framework import executors
from experiments.onset.config import OnsetConfig
from experiments.onset.run import run_onset


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=11, help="levels of the coarse sweep")
    parser.add_argument("--duration-s", type=float, default=3.0,
                        help="length of each closed-loop run (s)")
    parser.add_argument("--tolerance", type=float, default=0.01,
                        help="co-contraction bracket width at which the bisections stop")
    parser.add_argument("--out", type=Path, default=None,
                        help="run folder (default: a new temporary folder)")
    args = parser.parse_args(argv)
    try:
        from distributed import LocalCluster
    except ImportError:
        print("skipped: dask is not installed (pip install 'haptic-testbed[dask]')")
        return 0
    config = OnsetConfig(points=args.points, duration_s=args.duration_s,
                         verdict_settle_s=min(1.0, args.duration_s / 3),
                         tolerance=args.tolerance)
    folder = args.out or Path(tempfile.mkdtemp(prefix="onset-dask-"))
    folder.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        print(f"cluster: {cluster.scheduler_address}, 2 workers")
        with executors.using("dask", cluster.scheduler_address):
            summary = run_onset(config, folder)
    print(f"onset sweep of {config.points} levels, {config.duration_s:g} s runs: status "
          f"{summary['status']}")
    for key in ("onset_theory", "onset_sim"):
        value = summary[key]
        print(f"  {key:<13} {'none' if value is None else f'{value:.3f}'}")
    if summary["reason"]:
        print(f"  ({summary['reason']})")
    print(f"  folder {folder}  ({time.perf_counter() - start:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
