"""Input signals of the experiments, as pure functions of time.

The seed's elbow protocol (Fig 3, Fig 4): in each of its co-contraction phases the applied
torque is ramped down to ``-A`` and up to ``+A`` and back to zero, a triangle of period
``ramp_period_s`` that starts downward; co-contraction is held in each phase (0 for the first
6 s, about half from 6 to 12 s, high after 12 s).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ElbowProtocol", "triangle_wave"]


def triangle_wave(t, period: float):
    """Unit triangle: 0 at ``t = 0``, +1 at a quarter period, -1 at three quarters."""
    x = np.mod(np.asarray(t, dtype=float) / period, 1.0)
    return np.where(x < 0.25, 4 * x, np.where(x < 0.75, 2 - 4 * x, 4 * x - 4))


@dataclass(frozen=True)
class ElbowProtocol:
    """Torque ramps under stepped co-contraction; ``cocontraction[i]`` holds in phase ``i``."""

    cocontraction: tuple[float, ...] = (0.0, 0.5, 1.0)
    phase_duration_s: float = 6.0
    torque_amplitude_nm: float = 2.8
    ramp_period_s: float = 6.0

    @property
    def duration_s(self) -> float:
        return self.phase_duration_s * len(self.cocontraction)

    def torque(self, t):
        """Applied torque (N m); downward first."""
        return -self.torque_amplitude_nm * triangle_wave(t, self.ramp_period_s)

    def excitation(self, t):
        """Co-contraction level (0..1) driving both muscles."""
        phase = np.clip((np.asarray(t) // self.phase_duration_s).astype(int), 0,
                        len(self.cocontraction) - 1)
        return np.asarray(self.cocontraction, dtype=float)[phase]

    def phase_bounds(self) -> list[tuple[float, float]]:
        d = self.phase_duration_s
        return [(i * d, (i + 1) * d) for i in range(len(self.cocontraction))]

    def breakpoints(self) -> np.ndarray:
        """Times where an input has a corner or a step (for piecewise integration)."""
        quarter = self.ramp_period_s / 4
        corners = np.arange(quarter, self.duration_s, 2 * quarter)
        steps = np.arange(1, len(self.cocontraction)) * self.phase_duration_s
        return np.unique(np.concatenate([corners, steps]))
