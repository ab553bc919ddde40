"""A trace into pandas: the seed's elbow simulated from Python, then analysed as a DataFrame.

The elbow of ``testbed run elbow-cocontraction`` under its +-2.8 N m torque ramp, relaxed, at
half and at full co-contraction. Its :class:`~experiments.framework.trace.Trace` becomes a
:class:`pandas.DataFrame` (a ``time_s`` index, one ``name[unit]`` column per channel), and
pandas gives the per-phase numbers: the range of the angle, the peak flexor force and the
least-squares slope of torque against angle (the effective stiffness the experiment's summary
reports). The same trace is also written as CSV::

    python examples/trace_to_pandas.py                      # the seed's 6 s phases
    python examples/trace_to_pandas.py --phase-duration-s 3 --out elbow.csv

Needs the pandas extra: ``pip install '.[pandas]'``.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from experiments.elbow_cocontraction.config import ElbowCocontractionConfig
from experiments.scenes.elbow_protocol import simulate_elbow


def phase_table(frame, phase_duration_s: float, phases: int):
    """Per co-contraction phase: angle range, peak flexor force and torque/angle slope."""
    phase = np.minimum(frame.index.to_numpy() // phase_duration_s, phases - 1).astype(int)
    rows = []
    for k, part in frame.groupby(phase):
        angle = part["angle[rad]"].to_numpy()
        torque = part["applied_torque[N m]"].to_numpy()
        slope = np.polyfit(angle, torque, 1)[0]
        rows.append({"phase": int(k) + 1,
                     "excitation": float(part["excitation[1]"].median()),
                     "angle range [rad]": float(np.ptp(angle)),
                     "peak flexor force [N]": float(part["flexor_force[N]"].max()),
                     "torque/angle slope [N m/rad]": float(slope)})
    import pandas as pd
    return pd.DataFrame(rows).set_index("phase")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phase-duration-s", type=float, default=6.0)
    parser.add_argument("--out", help="also write the trace as CSV to this file")
    args = parser.parse_args(argv)
    try:
        import pandas  # noqa: F401
    except ImportError:
        print("this example needs pandas: pip install '.[pandas]'", file=sys.stderr)
        return 1
    config = ElbowCocontractionConfig(phase_duration_s=args.phase_duration_s,
                                      ramp_period_s=args.phase_duration_s,
                                      settle_s=args.phase_duration_s / 3).resolved()
    run = simulate_elbow(config)
    frame = run.trace.to_dataframe()
    print(f"{len(frame)} samples x {frame.shape[1]} channels, status {run.status}")
    table = phase_table(frame, args.phase_duration_s, len(config.cocontraction))
    print(table.to_string(float_format=lambda x: f"{x:.4g}"))
    if args.out:
        print(f"CSV: {run.trace.to_csv(args.out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
