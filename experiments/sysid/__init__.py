"""The seed's Fig 1: in-situ system identification of a splinted limb through the PHANToM."""

from experiments.framework.experiment import study

EXPERIMENT = study(
    "sysid", "seed Fig 1: in-situ ARX poles vs the truth", "SysidConfig",
    "run_sysid")
