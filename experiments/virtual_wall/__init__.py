"""The virtual-wall experiment: a sampled virtual wall's onset of the limit cycle against exact
theory."""

from experiments.framework.experiment import study

EXPERIMENT = study(
    "virtual-wall",
    "sampled virtual wall: MuJoCo onset of the limit cycle vs exact theory",
    "VirtualWallConfig", "run_virtual_wall", sweeps=True, resumable=True)
