"""The integrator-study experiment: the elbow's limit cycle over integrators and timesteps."""

from experiments.framework.experiment import study

EXPERIMENT = study(
    "integrator-study",
    "elbow limit cycle: physics or integrator? methods x timesteps vs solve_ivp",
    "IntegratorStudyConfig", "run_integrator_study", sweeps=True, resumable=True)
