"""The arx-noise-study experiment: ARX estimators under angle noise against the exact poles."""

from experiments.framework.experiment import study

EXPERIMENT = study(
    "arx-noise-study",
    "ARX estimators (ls, iv, oe) under angle noise: pole error vs exact truth",
    "ArxNoiseStudyConfig", "run_arx_noise_study")
