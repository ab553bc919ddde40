"""The virtual wall's theory: the exact sampled-data critical stiffness, where the simulated
search starts, the bounds from the literature and the sampled open loop
(:mod:`experiments.virtual_wall.run`; the loop itself in
:mod:`experiments.analysis.sampled_theory`).

For the built-in wall the loop is linear in ``K`` and :func:`critical_stiffness` bisects it
directly. For a user's controller the loop at each value of its stiffness keyword is its law
linearised at that value's static equilibrium (:func:`experiments.virtual_wall.law.
resting_wall`: ``K = -dF/dx``, ``B = -dF/dv`` on the backward difference, as the built-in
wall's), and :func:`critical_value` finds the smallest value whose loop has spectral radius 1
the same way: a geometric grid of ``grid`` values over ``1e-4`` to ``1e4`` times the
Gil-Hulin scale, then bisection of the first crossing.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from experiments.analysis.sampled_theory import (
    CriticalStiffness,
    WallLoop,
    abbott_okamura_bound,
    closed_loop_matrix,
    critical_stiffness,
    discrete_plant,
    effective_damping,
    first_instability,
    gil_hulin_bound,
    mass_critical_stiffness,
    mass_damper_critical_stiffness,
    passivity_bound,
    reference_stiffness,
)
from experiments.scenes.wall_1dof_law import RestingWall, resting_wall
from experiments.virtual_wall.config import VirtualWallConfig

__all__ = ["engaged_loop", "plant_matrices", "radius_at", "critical_value", "predict",
           "search_start", "theory_text", "sim_over_theory", "wall_bounds", "open_loop"]

def engaged_loop(config: VirtualWallConfig, value: float) -> tuple[WallLoop, RestingWall]:
    """The linear loop at stiffness ``value`` (its ``B`` the law's ``-dF/dv``; its ``K`` is
    ``rest.stiffness_n_m``) and the equilibrium it is linearised at."""
    rest = resting_wall(config, value)
    return replace(config.loop(), wall_damping_ns_m=rest.damping_ns_m), rest


def plant_matrices(config: VirtualWallConfig) -> tuple:
    """``(Ad, Bd, Cd)`` of the zero-order-hold plant (the same at every stiffness)."""
    pd = discrete_plant(config.loop())
    return np.asarray(pd.A), np.asarray(pd.B)[:, 0], np.asarray(pd.C)[0]


def radius_at(config: VirtualWallConfig, value: float,
              plant: tuple | None = None) -> tuple[float, complex]:
    """Spectral radius of the linearised sampled loop at ``value`` and its dominant
    eigenvalue; ``plant``: :func:`plant_matrices`, to reuse across values."""
    loop, rest = engaged_loop(config, value)
    plant = plant_matrices(config) if plant is None else plant
    eig = np.linalg.eigvals(closed_loop_matrix(loop, rest.stiffness_n_m, plant))
    z = complex(eig[np.argmax(np.abs(eig))])
    return abs(z), z


def critical_value(config: VirtualWallConfig, *, rtol: float = 1e-9,
                   grid: int = 121) -> CriticalStiffness:
    """Smallest stiffness at which the linearised sampled loop loses stability (module
    docstring): the built-in wall's :func:`critical_stiffness`, or the same search over a
    user's stiffness keyword (``stiffness_n_m`` is then that keyword's value)."""
    config = config.resolved()
    loop = config.loop()
    if not config.user_controller:
        return critical_stiffness(loop, rtol=rtol, grid=grid)
    T = config.period_s
    guess = reference_stiffness(loop)
    values = np.geomspace(1e-4 * guess, 1e4 * guess, grid)
    plant = plant_matrices(config)
    return first_instability(lambda v: radius_at(config, v, plant)[1], values,
                             period_s=T, rtol=rtol)


def predict(config: VirtualWallConfig) -> dict:
    """The exact sampled-data theory: ``k_crit_theory``, the frequency and eigenvalue at onset,
    the bisection's bracket (:func:`critical_value`); for a user's controller also the
    linearised law at ``k_crit_theory`` (``linearised``: ``K``, ``B``, the equilibrium,
    ``stateful``)."""
    crit = critical_value(config)
    out = {"k_crit_theory": crit.stiffness_n_m, "frequency_theory_hz": crit.frequency_hz,
           "critical_eigenvalue": [crit.eigenvalue.real, crit.eigenvalue.imag],
           "theory_bracket_n_m": [float(k) for k in crit.bracket]}
    if config.user_controller and 0.0 < crit.stiffness_n_m < math.inf:
        rest = resting_wall(config, crit.stiffness_n_m)
        out["linearised"] = {"stiffness_n_m": rest.stiffness_n_m,
                             "damping_ns_m": rest.damping_ns_m,
                             "x_device_m": rest.x_device_m, "force_n": rest.force_n,
                             "stateful": rest.stateful}
    return out


def search_start(config: VirtualWallConfig, theory: dict) -> float:
    """Where the simulated search starts: ``k_crit_theory``; or, when the theory finds the loop
    unstable (stable) at every stiffness it tried (``k_crit_theory`` 0 or inf, e.g. with a
    negative wall damping), the centre of the range it tried
    (:func:`experiments.analysis.sampled_theory.reference_stiffness`)."""
    k = theory["k_crit_theory"]
    return k if 0.0 < k < math.inf else reference_stiffness(config.loop())


def theory_text(theory: dict, what: str = "wall stiffness", unit: str = "N/m") -> str:
    """The theory's answer in words (the cause of a run without an onset); ``what`` the
    stiffness searched (a user's keyword) and ``unit`` its unit."""
    k = theory["k_crit_theory"]
    lo, hi = theory["theory_bracket_n_m"]
    unit = f" {unit}" if unit else ""
    if k == 0.0:
        return (f"theory: the sampled loop is unstable at every {what}, down to "
                f"{hi:.4g}{unit} (the smallest tried)")
    if k == math.inf:
        return (f"theory: the sampled loop is stable at every {what}, up to {lo:.4g}{unit} "
                f"(the largest tried)")
    return f"theory: k_crit {k:.4g}{unit}"


def sim_over_theory(k_sim: float | None, k_theory: float) -> float | None:
    """``k_sim / k_theory``; ``None`` without an onset or a finite, positive theory."""
    return k_sim / k_theory if k_sim is not None and 0.0 < k_theory < math.inf else None


def wall_bounds(config: VirtualWallConfig, k_theory: float, k_sim: float | None) -> dict:
    """The bounds from the literature and the exact closed forms where they exist (module
    docstring of :mod:`experiments.virtual_wall.run`). They bound the built-in wall's
    ``K`` with its ``B``: for a user's controller only a note (compare its linearised ``K``
    at ``k_crit_theory``, ``linearised`` in the summary, with the built-in wall's)."""
    if config.user_controller:
        return {"note": "the bounds are the built-in wall's (K, B); a user's controller is "
                        "compared through its linearised K at k_crit"}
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
    """The sampled open loop ``L(z) = C(z) P(z)`` of the engaged wall at ``stiffness_n_m``
    (a user's controller: its law linearised at that value of its keyword, :func:`engaged_loop`):
    :func:`experiments.analysis.sampled_theory.wall_controller` (delay, stiffness, damping on the
    backward difference) times the zero-order-hold plant
    (:func:`experiments.analysis.sampled_theory.discrete_plant`), a discrete
    ``control.TransferFunction`` whose closed loop ``1 / (1 + L)`` has the spectral radius of
    :func:`experiments.analysis.sampled_theory.spectral_radius`."""
    from experiments.analysis.sampled_theory import wall_controller

    loop, rest = engaged_loop(config, stiffness_n_m)
    return wall_controller(loop, rest.stiffness_n_m) * discrete_plant(loop)
