"""The virtual wall's theory: the exact sampled-data critical stiffness, where the simulated
search starts, the bounds from the literature and the sampled open loop
(:mod:`experiments.studies.virtual_wall`; the loop itself in
:mod:`experiments.analysis.sampled_theory`)."""

from __future__ import annotations

import math

from experiments.analysis.sampled_theory import (
    abbott_okamura_bound,
    critical_stiffness,
    effective_damping,
    gil_hulin_bound,
    mass_critical_stiffness,
    mass_damper_critical_stiffness,
    passivity_bound,
    reference_stiffness,
)
from experiments.configs.virtual_wall import VirtualWallConfig

__all__ = ["predict", "search_start", "theory_text", "sim_over_theory", "wall_bounds", "open_loop"]


def predict(config: VirtualWallConfig) -> dict:
    """The exact sampled-data theory: ``k_crit_theory``, the frequency and eigenvalue at onset,
    the bisection's bracket (:func:`experiments.analysis.sampled_theory.critical_stiffness`)."""
    crit = critical_stiffness(config.loop())
    return {"k_crit_theory": crit.stiffness_n_m, "frequency_theory_hz": crit.frequency_hz,
            "critical_eigenvalue": [crit.eigenvalue.real, crit.eigenvalue.imag],
            "theory_bracket_n_m": [float(k) for k in crit.bracket]}


def search_start(config: VirtualWallConfig, theory: dict) -> float:
    """Where the simulated search starts: ``k_crit_theory``; or, when the theory finds the loop
    unstable (stable) at every stiffness it tried (``k_crit_theory`` 0 or inf, e.g. with a
    negative wall damping), the centre of the range it tried
    (:func:`experiments.analysis.sampled_theory.reference_stiffness`)."""
    k = theory["k_crit_theory"]
    return k if 0.0 < k < math.inf else reference_stiffness(config.loop())


def theory_text(theory: dict) -> str:
    """The theory's answer in words (the cause of a run without an onset)."""
    k = theory["k_crit_theory"]
    lo, hi = theory["theory_bracket_n_m"]
    if k == 0.0:
        return (f"theory: the sampled loop is unstable at every wall stiffness, down to "
                f"{hi:.4g} N/m (the smallest tried)")
    if k == math.inf:
        return (f"theory: the sampled loop is stable at every wall stiffness, up to {lo:.4g} N/m "
                f"(the largest tried)")
    return f"theory: k_crit {k:.4g} N/m"


def sim_over_theory(k_sim: float | None, k_theory: float) -> float | None:
    """``k_sim / k_theory``; ``None`` without an onset or a finite, positive theory."""
    return k_sim / k_theory if k_sim is not None and 0.0 < k_theory < math.inf else None


def wall_bounds(config: VirtualWallConfig, k_theory: float, k_sim: float | None) -> dict:
    """The bounds from the literature and the exact closed forms where they exist (module
    docstring of :mod:`experiments.studies.virtual_wall`)."""
    loop = config.loop()
    b, T, d, B = (config.device_damping_ns_m, config.period_s, config.delay_samples,
                  config.wall_damping_ns_m)
    passive = passivity_bound(b, T, B, d)
    out = {
        "passivity_n_m": passive,
        "passivity_conservative": bool(passive < k_theory and (k_sim is None or passive < k_sim)),
        "gil_hulin_n_m": gil_hulin_bound(effective_damping(loop), T, d, B),
        "gil_hulin_damping_ns_m": effective_damping(loop),
    }
    if config.friction_n > 0 and config.encoder_resolution_m > 0:
        out["abbott_okamura_n_m"] = abbott_okamura_bound(b, T, config.friction_n,
                                                         config.encoder_resolution_m)
    if config.coupling == "none" and d == 0 and config.velocity_cutoff_hz is None:
        if B == 0 and b > 0:
            out["exact_mass_damper_n_m"] = mass_damper_critical_stiffness(
                config.device_mass_kg, b, T)
        if b == 0 and B > 0:
            out["exact_mass_n_m"] = mass_critical_stiffness(config.device_mass_kg, B, T)
    return out


def open_loop(config: VirtualWallConfig, stiffness_n_m: float):
    """The sampled open loop ``L(z) = C(z) P(z)`` of the engaged wall at ``stiffness_n_m``:
    :func:`experiments.analysis.sampled_theory.wall_controller` (delay, stiffness, damping on the
    backward difference) times the zero-order-hold plant
    (:func:`experiments.analysis.sampled_theory.discrete_plant`), a discrete
    ``control.TransferFunction`` whose closed loop ``1 / (1 + L)`` has the spectral radius of
    :func:`experiments.analysis.sampled_theory.spectral_radius`."""
    from experiments.analysis.sampled_theory import discrete_plant, wall_controller

    loop = config.loop()
    return wall_controller(loop, stiffness_n_m) * discrete_plant(loop)
