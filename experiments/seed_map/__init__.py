"""The seed-map experiment: where the seed's elbow statements hold."""

from experiments.framework.experiment import study

EXPERIMENT = study(
    "seed-map",
    "the seed's elbow: where Fig 3's cycle, Fig 4's suppression, 'a small amount' of "
    "stiffening and a clean RK4 hold, over F_max x k x filter x step",
    "SeedMapConfig", "run_seed_map")
