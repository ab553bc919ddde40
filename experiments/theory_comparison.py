"""The independent PHANToM theory beside MuJoCo's linearisation and the simulation, per scenario.

For each default onset scenario of :mod:`experiments.regress` this computes

* ``independent``: :func:`experiments.references.phantom.independent_onset` (published device
  equations, analytic muscle linearisation, python-control; no MuJoCo);
* ``mujoco_linearisation``: the onset of :mod:`experiments.onset.run`'s theory (finite
  differences of the MuJoCo step, held over the period), bisected here to ``tolerance`` rather
  than the experiment's 0.01 so that a 2 % difference is resolved;
* ``simulation``: the simulated onset kept in the scenario's baseline
  (``experiments/baselines/<scenario>.json``), bracket 1/160.

``python -m experiments.theory_comparison [--tolerance 1e-4]`` prints the table written into
``docs/theory.md``.
"""

from __future__ import annotations

import argparse
import json

from experiments.framework.config import build_config
from experiments.onset.config import OnsetConfig
from experiments.references.phantom import independent_onset
from experiments.regress import BASELINES, SCENARIOS
from experiments.scenes.phantom_device import loop_model
from experiments.scenes.phantom_loop_theory import theory_at

__all__ = ["mujoco_onset", "compare", "main"]


def mujoco_onset(config: OnsetConfig, bracket: tuple[float, float],
                 tolerance: float) -> dict:
    """Bisect the MuJoCo linearisation's spectral radius across 1 inside ``bracket``."""
    model = config.model()
    lo, hi = bracket
    rho_lo = theory_at(config, model, lo)["spectral_radius"]
    top = theory_at(config, model, hi)
    if rho_lo > 1.0 or top["spectral_radius"] <= 1.0:
        raise ValueError(f"bracket {bracket}: the MuJoCo theory does not cross 1 inside it")
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        r = theory_at(config, model, mid)
        if r["spectral_radius"] > 1.0:
            hi, top = mid, r
        else:
            lo = mid
    return {"onset": 0.5 * (lo + hi), "bracket": [lo, hi],
            "frequency_hz": top["frequency_theory_hz"]}


def compare(scenario, tolerance: float = 1e-4) -> dict:
    """One row of the comparison (module docstring)."""
    config = build_config(OnsetConfig, sets=scenario.sets)
    ind = independent_onset(loop_model(config), config.limb, tolerance=tolerance)
    baseline = json.loads((BASELINES / f"{scenario.name}.json").read_text())
    window = (max(0.0, ind["onset"] - 0.05), min(1.0, ind["onset"] + 0.05))
    muj = mujoco_onset(config, window, tolerance)
    return {"scenario": scenario.name, "independent": ind["onset"],
            "independent_hz": ind["frequency_hz"], "mujoco_linearisation": muj["onset"],
            "mujoco_hz": muj["frequency_hz"], "simulation": baseline["value"],
            "simulation_hz": baseline.get("frequency_sim_hz"),
            "difference_vs_mujoco": ind["onset"] / muj["onset"] - 1.0,
            "difference_vs_simulation": ind["onset"] / baseline["value"] - 1.0}


def main(argv=None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tolerance", type=float, default=1e-4)
    args = parser.parse_args(argv)
    rows = [compare(s, args.tolerance) for s in SCENARIOS
            if s.experiment == "onset" and "device=ideal" in s.sets]
    print("| scenario | independent | MuJoCo linearisation | simulation | ind./MuJoCo - 1 | "
          "ind./sim. - 1 | f ind. / MuJoCo / sim. (Hz) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(f"| {r['scenario']} | {r['independent']:.4f} | {r['mujoco_linearisation']:.4f} | "
              f"{r['simulation']:.4f} | {100 * r['difference_vs_mujoco']:+.2f} % | "
              f"{100 * r['difference_vs_simulation']:+.2f} % | {r['independent_hz']:.3f} / "
              f"{r['mujoco_hz']:.3f} / {r['simulation_hz']:.3f} |")
    return rows


if __name__ == "__main__":
    main()
