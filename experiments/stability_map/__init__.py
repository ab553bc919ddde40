"""The stability-map experiment: a virtual wall over two parameters, MuJoCo against the theory."""

from experiments.framework.experiment import study

EXPERIMENT = study(
    "stability-map",
    "virtual wall over any two parameters: MuJoCo verdicts vs the theory's curve",
    "StabilityMapConfig", "run_stability_map", sweeps=True, resumable=True, headline="report")
