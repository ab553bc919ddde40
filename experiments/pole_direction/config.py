"""Parameters of the pole-direction sweep (:mod:`experiments.pole_direction.run`)."""

from __future__ import annotations

from dataclasses import dataclass

from experiments.framework.config_fields import param

__all__ = ["PoleDirectionConfig", "DIRECTION_LIMBS"]

#: The splinted limbs the sweep linearises (the elbow has its own preset and no BP sweep).
DIRECTION_LIMBS = ("wrist", "finger")


@dataclass(frozen=True)
class PoleDirectionConfig:
    """Every parameter of the pole-direction sweep (SI units)."""

    limbs: tuple[str, ...] = param(DIRECTION_LIMBS, "splinted limbs swept",
                                   choices=DIRECTION_LIMBS)
    damping_min_nms_rad: float = param(0.005, "smallest passive damping BP of the grid",
                                       unit="N m s/rad", gt=0)
    damping_max_nms_rad: float = param(0.5, "largest passive damping BP of the grid",
                                       unit="N m s/rad", gt=0, le=10)
    points: int = param(61, "grid points, log-spaced from min to max (each limb's preset BP "
                        "added)", ge=3, le=2000)
    relaxed: float = param(0.0, "co-contraction level called relaxed", ge=0, le=1)
    tensed: float = param(1.0, "co-contraction level called tensed", ge=0, le=1)
    bisect_rtol: float = param(1e-4, "relative width of each bisected crossover's bracket",
                               gt=0, le=0.1)
    horizon_s: float = param(1.0, "horizon over which the dominant pair is chosen "
                             "(residue-weighted, as the sysid truth)", unit="s", gt=0, le=100)

    def __post_init__(self):
        if not self.damping_min_nms_rad < self.damping_max_nms_rad:
            raise ValueError(f"damping_min_nms_rad={self.damping_min_nms_rad:g}: must be below "
                             f"damping_max_nms_rad={self.damping_max_nms_rad:g}")
        if not self.relaxed < self.tensed:
            raise ValueError(f"relaxed={self.relaxed:g}: must be below tensed={self.tensed:g}")
        if len(set(self.limbs)) != len(self.limbs):
            raise ValueError(f"limbs={','.join(self.limbs)}: a limb is named twice")
