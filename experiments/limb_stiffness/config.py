"""Parameters of the limb-stiffness experiment (:mod:`experiments.limb_stiffness.run`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from experiments.framework.budgets import Size, run_sizes
from experiments.framework.config_fields import param
from humanarm.catalog import INTEGRATORS, LIMBS, MECHANISM_FLAGS, POSTURES

if TYPE_CHECKING:
    import numpy as np

__all__ = ["LimbStiffnessConfig", "BAND_DEFAULTS", "parse_mechanisms"]

#: Per limb: (band_hz, period_s) used when the config leaves them ``auto``.
BAND_DEFAULTS = {"elbow": ((0.5, 6.0), 4.0), "wrist": ((1.0, 20.0), 2.0),
                 "finger": ((2.0, 50.0), 1.0)}

_BASE = ("hill", "tendon")


def parse_mechanisms(text: str) -> tuple[str, tuple[str, ...]]:
    """``(label, optional mechanisms)`` of a set such as ``hill+tendon``, ``+srs``,
    ``+srs+reflex`` (a leading ``+`` adds to the seed's ``hill+tendon``).

    Raises
    ------
    ValueError
        An unknown mechanism name (naming the allowed ones).
    """
    names = [n.strip() for n in text.strip().split("+") if n.strip()]
    if not names:
        raise ValueError(f"mechanisms {text!r}: empty set")
    allowed = (*_BASE, *MECHANISM_FLAGS)
    extra = []
    for n in names:
        if n not in allowed:
            raise ValueError(f"mechanisms={text}: unknown mechanism {n!r}; allowed "
                             f"{', '.join(allowed)} joined by '+'")
        if n not in _BASE and n not in extra:
            extra.append(n)
    return "+".join((*_BASE, *extra)), tuple(extra)


@dataclass(frozen=True)
class LimbStiffnessConfig:
    """Every parameter of the limb-stiffness experiment (SI units)."""

    limb: str = param("wrist", "the splinted limb", choices=tuple(LIMBS))
    cocontraction: tuple[float, ...] = param((0.0, 0.1, 0.25, 0.5, 1.0), "torque-balanced "
                                             "co-contraction levels (1: the weaker muscle "
                                             "group at full excitation)", ge=0, le=1)
    mechanisms: tuple[str, ...] = param(("hill+tendon", "+srs", "+reflex", "+srs+reflex"),
                                        "mechanism sets, '+'-joined names of hill, tendon, "
                                        "srs, stretch, gto, reflex")
    integrator: str = param("rk4", "MuJoCo integrator", choices=INTEGRATORS)
    timestep_s: float = param(0.001, "physics timestep", unit="s", gt=0, le=0.005)
    posture: str = param("neutral", "wrist/finger posture (neutral: flexion axis vertical, "
                         "pronated: palm down, gravity flexes)", choices=tuple(POSTURES))
    band_hz: tuple[float, ...] | None = param(None, "multisine band lo,hi (auto: per limb)",
                                              unit="Hz", gt=0)
    period_s: float | None = param(None, "multisine period (auto: per limb)", unit="s", gt=0)
    lines: int = param(20, "number of multisine frequencies", ge=2, le=200)
    periods: int = param(3, "periods simulated; the first is dropped as transient", ge=2,
                         le=50)
    angle_rms_rad: float = param(0.005, "predicted RMS angle of the perturbation", unit="rad",
                                 gt=0, le=0.1)
    agreement_tolerance: float = param(0.1, "largest relative difference of identified and "
                                       "linearised K counted as agreeing", gt=0)
    scene_rate_hz: float = param(30.0, "rate of the 3D limb in the Rerun recording",
                                 unit="Hz", gt=0)

    def __post_init__(self):
        for text in self.mechanisms:
            parse_mechanisms(text)
        if self.limb == "elbow" and self.posture != "neutral":
            raise ValueError("posture: the seed's elbow has no posture option (gravity off)")
        if self.band_hz is not None:
            if len(self.band_hz) != 2 or not self.band_hz[0] < self.band_hz[1]:
                raise ValueError(f"band_hz={','.join(map(str, self.band_hz))}: must be lo,hi "
                                 "with lo < hi")
        labels = [parse_mechanisms(t)[0] for t in self.mechanisms]
        for i, label in enumerate(labels):
            if label in labels[:i]:
                raise ValueError(f"mechanisms={','.join(self.mechanisms)}: "
                                 f"{self.mechanisms[labels.index(label)]!r} and "
                                 f"{self.mechanisms[i]!r} are the same set ({label})")
        nyquist = 0.5 / self.timestep_s
        if not self.band[1] < nyquist:
            raise ValueError(f"band_hz={','.join(map(str, self.band))}: hi must be below the "
                             f"Nyquist frequency {nyquist:g} Hz of timestep_s={self.timestep_s}")
        self.frequencies_hz()  # the band must hold 2 lines of the period's grid

    def sizes(self) -> list[Size]:
        """Steps, samples and memory of each identification (:func:`check_sizes`)."""
        steps = self.periods * self.period / self.timestep_s
        return [*run_sizes(steps, steps, len(self.cocontraction) * len(self.mechanisms),
                           ("period_s", "periods", "timestep_s"),
                           point_keys=("cocontraction", "mechanisms")),
                Size("samples", self.periods * self.period * self.scene_rate_hz,
                     ("period_s", "scene_rate_hz"), "3D scene frames")]

    @property
    def band(self) -> tuple[float, float]:
        return tuple(self.band_hz) if self.band_hz is not None else BAND_DEFAULTS[self.limb][0]

    @property
    def period(self) -> float:
        return self.period_s if self.period_s is not None else BAND_DEFAULTS[self.limb][1]

    def resolved(self) -> LimbStiffnessConfig:
        from dataclasses import replace
        return replace(self, band_hz=self.band, period_s=self.period)

    def frequencies_hz(self) -> np.ndarray:
        """Excited frequencies: log-uniform over the band, on the period's grid, distinct."""
        import numpy as np

        lo, hi = self.band
        df = 1.0 / self.period
        grid = np.unique(np.round(np.geomspace(lo, hi, self.lines) / df).astype(int))
        grid = grid[grid >= 1]
        if grid.size < 2:
            raise ValueError(f"band {lo}-{hi} Hz holds fewer than 2 lines of the 1/period_s = "
                             f"{df:g} Hz grid")
        return grid * df

    def preset(self, mechanisms: tuple[str, ...]):
        from humanarm.limbs import default_preset, with_mechanisms

        preset = default_preset(self.limb)
        if self.limb != "elbow" and self.posture != preset.posture:
            from dataclasses import replace
            preset = replace(preset, posture=self.posture)
        return with_mechanisms(preset, mechanisms)
