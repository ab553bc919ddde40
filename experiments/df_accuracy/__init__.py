"""How far the describing functions' onset can be trusted: its error against the simulated
onset over a grid of scenarios (limbs x devices x spring stiffness x start amplitude)."""

from experiments.framework.experiment import study

EXPERIMENT = study(
    "df-accuracy",
    "The describing functions' onset against the simulated one over limbs x devices x "
    "spring K x start amplitude: the error's distribution and the unsafe side",
    "DfAccuracyConfig", "run_df_accuracy", sweeps=True, resumable=True)
