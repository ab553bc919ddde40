"""Parameters of the seed map (:mod:`experiments.seed_map.run`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from experiments.framework.config_fields import param

if TYPE_CHECKING:
    from humanarm.elbow import ElbowPreset

__all__ = ["STATEMENTS", "SeedMapConfig", "parse_sample"]

#: The seed's statements the map checks, in order (:mod:`experiments.seed_map.run`).
STATEMENTS = ("fig3_cycle", "fig4_suppressed", "small_stiffening", "rk4_clean")


def parse_sample(text: str) -> tuple[float, float, float]:
    """``(F_max, k, cutoff)`` of a ``samples`` entry ``F_max:k:cutoff``; ``ValueError`` naming
    the entry unless it is three numbers > 0."""
    parts = text.split(":")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) and v > 0 for v in values):
        raise ValueError(f"samples={text}: must be F_max:k:cutoff, three numbers > 0 "
                         "(N, N/m^4, rad/s), e.g. 5000:128:5")
    return values


@dataclass(frozen=True)
class SeedMapConfig:
    """Parameters of the seed map (SI units); the elbow's are Table 1's."""

    strengths_n: tuple[float, ...] = param(
        tuple(float(f"{10 ** (2 + i / 10):.3g}") for i in range(21)),
        "muscle strengths F_max", unit="N", gt=0)
    quartic_k: tuple[float, ...] = param(
        tuple(float(f"{10 ** (i / 2):.3g}") for i in range(17)),
        "quartic tendon constants k", unit="N/m^4", gt=0)
    filter_cutoffs_rad_s: tuple[float, ...] = param((5.0, 10.0, 20.0, 50.0),
                                                    "velocity-filter -3 dB cut-offs",
                                                    unit="rad/s", gt=0)
    timesteps_s: tuple[float, ...] = param((0.001, 0.002, 0.005, 0.0065, 0.008, 0.01, 0.015,
                                            0.02), "integrator steps mapped", unit="s", gt=0,
                                           le=0.05)
    seed_timestep_s: float = param(0.01, "the seed's explicit-Euler step (Fig 3, Fig 4)",
                                   unit="s", gt=0, le=0.05)
    rk4_timestep_s: float = param(0.01, "RK4 step of the rk4_clean statement", unit="s", gt=0,
                                  le=0.05)
    small_stiffening_max: float = param(2.0, "largest K(0.5)/K(0) read as 'a small amount'",
                                        gt=1)
    similar_max: float = param(1.5, "largest factor between the quartic and linear "
                               "stiffening ratios read as 'similar ... slightly more'", gt=1)
    physiological_strength_n: float = param(1500.0, "strength the default set is chosen "
                                            "nearest", unit="N", gt=0)
    linear_tendon_k: float = param(2000.0, "linear tendon stiffness (Table 1)", unit="N/m",
                                   gt=0)
    ramp_period_s: float = param(6.0, "period of the torque triangle", unit="s", gt=0)
    phase_duration_s: float = param(6.0, "duration of each phase", unit="s", gt=0)
    settle_s: float = param(2.0, "start of each phase left out of the stiffness fit",
                            unit="s", ge=0)
    samples: tuple[str, ...] = param(
        ("5000:128:5", "5000:32:5", "5000:128:10", "1500:128:5", "3400:128:5"),
        "points simulated to confirm the theory, F_max:k:cutoff (the chosen default is added)")
    simulate: bool = param(True, "run the sampled simulations")
    trajectory_step_s: float = param(0.02, "spacing of the states along the reference at which "
                                     "the sampled points are linearised again", unit="s", gt=0,
                                     le=1)
    min_growth: float = param(3e7, "amplification over consecutive steps the integrator's "
                              "fast mode needs to show in a simulated phase (measured: not at "
                              "e^16.1, shown at e^18.2 and e^19.2)", gt=1)
    departure_max: float = param(0.05, "largest departure of a simulation's muscle forces from "
                                 "the reference, as a fraction of F_max, of a run judged "
                                 "stable", gt=0, lt=1)

    def __post_init__(self):
        for text in self.samples:
            parse_sample(text)
        if self.settle_s >= self.phase_duration_s:
            raise ValueError(f"settle_s={self.settle_s}: must be < phase_duration_s="
                             f"{self.phase_duration_s}")
        for name in ("seed_timestep_s", "rk4_timestep_s"):
            if getattr(self, name) not in self.timesteps_s:
                raise ValueError(f"{name}={getattr(self, name)}: must be one of timesteps_s "
                                 f"({', '.join(map(str, self.timesteps_s))})")

    def preset(self, strength_n: float, tendon: str, k: float, cutoff: float) -> ElbowPreset:
        from humanarm.elbow import ElbowPreset

        return ElbowPreset().with_muscle(
            max_force_n=strength_n, tendon=tendon,
            tendon_k=self.linear_tendon_k if tendon == "linear" else k,
            filter_cutoff_rad_s=cutoff)
