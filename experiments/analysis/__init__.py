"""Analyses of recorded signals and linear models: limit-cycle detection, ARX identification,
the sampled-data stability theory, perturbation signals and loading protocols."""
