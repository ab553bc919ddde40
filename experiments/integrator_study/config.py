"""Parameters of the integrator study (:mod:`experiments.integrator_study.run`)."""

from __future__ import annotations

from dataclasses import dataclass

from experiments.framework.budgets import Size, run_sizes
from experiments.framework.config_fields import param
from experiments.scenes.elbow_protocol_config import ElbowProtocolConfig

__all__ = ["IntegratorStudyConfig", "METHODS"]

#: method name -> (MuJoCo integrator, act update)
METHODS = {
    "euler": ("euler", "explicit"),
    "euler-exact": ("euler", "exact"),
    "implicitfast": ("implicitfast", "explicit"),
    "implicitfast-exact": ("implicitfast", "exact"),
    "rk4": ("rk4", "explicit"),
}


@dataclass(frozen=True)
class IntegratorStudyConfig:
    """Parameters of the integrator study; the elbow's own parameters are its defaults."""

    methods: tuple[str, ...] = param(tuple(METHODS), "methods to compare", choices=METHODS)
    timesteps_s: tuple[float, ...] = param((1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2),
                                           "physics timesteps", unit="s", gt=0, le=0.05)
    tendons: tuple[str, ...] = param(("linear", "quartic"), "tendon laws",
                                     choices=("linear", "quartic"))
    eccentric: str = param("plateau", "reading of p", choices=("plateau", "intercept"))
    muscle_strength_n: float = param(5000.0, "maximal isometric force", unit="N", gt=0)
    cocontraction: tuple[float, ...] = param((0.0, 0.5, 1.0), "co-contraction per phase",
                                             ge=0, le=1)
    phase_duration_s: float = param(6.0, "duration of each phase", unit="s", gt=2.0)
    reference_rtol: float = param(1e-10, "relative tolerance of the reference", gt=0, le=1e-6)
    converged_error_rad: float = param(1e-3, "angle error below which a run counts as converged",
                                       unit="rad", gt=0)
    workers: int = param(2, "parallel processes", ge=1, le=64)

    def __post_init__(self):
        for name in ("methods", "tendons"):
            if len(set(getattr(self, name))) != len(getattr(self, name)):
                raise ValueError(f"{name}={','.join(getattr(self, name))}: repeated entries")
        for k in ("methods", "tendons"):
            allowed = METHODS if k == "methods" else ("linear", "quartic")
            for v in getattr(self, k):
                if v not in allowed:
                    raise ValueError(f"{k}={v}: must be one of {', '.join(allowed)}")
        for h in self.timesteps_s:  # every run's own rules, before any of them runs
            for tendon in self.tendons:
                self.elbow(tendon, self.methods[0], h)

    def sizes(self) -> list[Size]:
        """The largest run's steps and samples, and the study's total (:func:`check_sizes`)."""
        phases = len(self.cocontraction)
        steps = [phases * self.phase_duration_s / h for h in self.timesteps_s]
        runs = len(self.methods) * len(self.tendons)
        samples = phases * self.phase_duration_s * 1000.0
        keys = ("phase_duration_s", "timesteps_s")
        return [*run_sizes(max(steps), samples, runs * len(steps), keys, workers=self.workers,
                           point_keys=("methods", "tendons")),
                Size("physics steps", sum(steps) * runs, keys + ("methods", "tendons"),
                     "physics steps in all")]

    def elbow(self, tendon: str, method: str, timestep_s: float) -> ElbowProtocolConfig:
        integrator, act_update = METHODS[method]
        return ElbowProtocolConfig(
            tendon=tendon, eccentric=self.eccentric, integrator=integrator,
            act_update=act_update, timestep_s=timestep_s,
            muscle_strength_n=self.muscle_strength_n, cocontraction=self.cocontraction,
            phase_duration_s=self.phase_duration_s,
            sample_rate_hz=min(1000.0, 1.0 / timestep_s)).resolved()
