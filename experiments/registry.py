"""The experiments the command line can run, by name."""

from __future__ import annotations

from experiments.framework.session import Experiment

__all__ = ["Experiment", "EXPERIMENTS", "get_experiment"]


def _experiments() -> dict[str, Experiment]:
    from experiments.studies.elbow_cocontraction import (
        ElbowCocontractionConfig,
        run_elbow_cocontraction,
    )
    from experiments.studies.integrator_study import IntegratorStudyConfig, run_integrator_study
    from experiments.studies.limb_stiffness import LimbStiffnessConfig, run_limb_stiffness
    from experiments.studies.onset import OnsetConfig, run_onset
    from experiments.studies.stability_map import StabilityMapConfig, run_stability_map
    from experiments.studies.sysid.run import run_sysid
    from experiments.studies.sysid.trials import SysidConfig
    from experiments.studies.virtual_wall import VirtualWallConfig, run_virtual_wall

    items = [
        Experiment("elbow-cocontraction",
                   "the seed's elbow (Fig 3/4): torque ramps under three co-contraction levels",
                   ElbowCocontractionConfig, run_elbow_cocontraction),
        Experiment("integrator-study",
                   "elbow limit cycle: physics or integrator? methods x timesteps vs solve_ivp",
                   IntegratorStudyConfig, run_integrator_study),
        Experiment("limb-stiffness",
                   "splinted wrist/finger/elbow: K and B against co-contraction per mechanism",
                   LimbStiffnessConfig, run_limb_stiffness),
        Experiment("onset",
                   "PHANToM on a splinted limb: co-contraction at which the servo loop "
                   "oscillates, MuJoCo vs the linearised sampled-data theory",
                   OnsetConfig, run_onset),
        Experiment("stability-map",
                   "virtual wall over any two parameters: MuJoCo verdicts vs the theory's curve",
                   StabilityMapConfig, run_stability_map),
        Experiment("sysid", "seed Fig 1: in-situ ARX poles vs the truth", SysidConfig, run_sysid),
        Experiment("virtual-wall",
                   "sampled virtual wall: MuJoCo onset of the limit cycle vs exact theory",
                   VirtualWallConfig, run_virtual_wall),
    ]
    return {e.name: e for e in items}


EXPERIMENTS: dict[str, Experiment] = _experiments()


def get_experiment(name: str) -> Experiment:
    """The experiment called ``name``; ``KeyError`` with the allowed names otherwise."""
    try:
        return EXPERIMENTS[name]
    except KeyError:
        raise KeyError(f"unknown experiment {name!r}; allowed: {', '.join(EXPERIMENTS)}") from None

