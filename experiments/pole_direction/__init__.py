"""The pole-direction experiment: Fig 1's direction of the wrist's and finger's poles."""

from experiments.framework.experiment import study

EXPERIMENT = study(
    "pole-direction",
    "Fig 1's direction: wrist and finger poles relaxed -> tensed over passive damping "
    "BP, crossovers bisected, against the published range",
    "PoleDirectionConfig", "run_pole_direction")
