"""The z-width experiment: the (K, B) region each strategy renders stably (Colgate and Brown
1994), simulated on the 1-DOF device and the PHANToM, against the sampled-data theory."""

from experiments.framework.experiment import study

EXPERIMENT = study(
    "z-width",
    "Z-width: the largest stable wall stiffness K against the wall damping B, per strategy, "
    "relaxed and co-contracted, on the 1-DOF device and the PHANToM, vs the theory",
    "ZWidthConfig", "run_z_width", sweeps=True, resumable=True)
