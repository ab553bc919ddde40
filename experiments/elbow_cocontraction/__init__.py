"""The elbow-cocontraction experiment: the seed's elbow (Fig 3/4) under three co-contraction
levels."""

from experiments.framework.experiment import study

EXPERIMENT = study(
    "elbow-cocontraction",
    "the seed's elbow (Fig 3/4): torque ramps under three co-contraction levels",
    "ElbowCocontractionConfig", "run_elbow_cocontraction")
