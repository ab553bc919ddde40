"""The limb-stiffness experiment: the splinted limbs' K and B against co-contraction."""

from experiments.framework.experiment import study

EXPERIMENT = study(
    "limb-stiffness",
    "splinted wrist/finger/elbow: K and B against co-contraction per mechanism",
    "LimbStiffnessConfig", "run_limb_stiffness")
