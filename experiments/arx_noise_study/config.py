"""Parameters of the ARX noise study (:mod:`experiments.arx_noise_study.run`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from experiments.analysis.catalog import ESTIMATORS
from experiments.framework.config_fields import param

if TYPE_CHECKING:
    import numpy as np

__all__ = ["ArxNoiseStudyConfig"]


@dataclass(frozen=True)
class ArxNoiseStudyConfig:
    """Parameters of the noise study (SI units)."""

    estimators: tuple[str, ...] = param(ESTIMATORS, "estimators compared", choices=ESTIMATORS)
    noise_rad: tuple[float, ...] = param((1e-6, 1e-5, 1e-4, 1e-3), "standard deviations of "
                                         "the white noise on the angle", unit="rad", gt=0)
    window_s: tuple[float, ...] = param((0.1, 1.0), "analysis windows from the first step",
                                        unit="s", gt=0)
    seeds: int = param(20, "seeds (trials) per condition", ge=1, le=1000)
    seed: int = param(0, "seed j draws its steps and noise from SeedSequence([seed, j])", ge=0)
    inertia_kg_m2: float = param(3e-3, "true inertia J", unit="kg m^2", gt=0)
    damping_nms_rad: float = param(0.05, "true damping B", unit="N m s/rad", gt=0)
    stiffness_nm_rad: float = param(1.0, "true stiffness K", unit="N m/rad", gt=0)
    torque_std_nm: float = param(0.01, "standard deviation of the torque steps", unit="N m",
                                 gt=0)
    step_period_s: float = param(0.1, "period of the torque steps", unit="s", gt=0)
    sample_period_s: float = param(0.001, "record (servo) period", unit="s", gt=0, le=0.01)
    lead_s: float = param(0.05, "rest before the first step", unit="s", ge=0)

    def truth(self) -> np.ndarray:
        """The true continuous poles (rad/s)."""
        import numpy as np

        return np.roots([self.inertia_kg_m2, self.damping_nms_rad, self.stiffness_nm_rad])

    def model_period_s(self, window: float) -> float:
        n = max(1, int(math.floor(min(0.01, window / 50.0) / self.sample_period_s + 1e-9)))
        return n * self.sample_period_s
