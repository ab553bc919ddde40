"""Parameters of the virtual-wall experiment (:mod:`experiments.virtual_wall.run`): the 1-DOF
wall scene's (:class:`experiments.scenes.wall_1dof_config.Wall1DofConfig`, which says why RK4
is the default integrator) and the experiment's run sizes."""

from __future__ import annotations

import math
from dataclasses import dataclass

from experiments.framework.budgets import Size, run_sizes
from experiments.scenes.wall_1dof_config import Wall1DofConfig

__all__ = ["VirtualWallConfig"]


@dataclass(frozen=True)
class VirtualWallConfig(Wall1DofConfig):
    """Every parameter of the virtual-wall experiment (SI units)."""

    def sizes(self) -> list[Size]:
        """Steps, runs (each sweep point's search and its two limit-cycle runs) and memory
        (:func:`check_sizes`)."""
        cfg = self.resolved()
        longest = max(cfg.duration_s, cfg.limit_cycle_duration_s)
        steps = longest / cfg.timestep_s
        search = math.ceil(math.log2(max(2.0, 2 * math.log(cfg.search_bracket)
                                         / cfg.search_tolerance)))
        runs = (len(cfg.limb_stiffness_sweep_n_m) + 1) * (search + 2)
        return [*run_sizes(steps, steps, runs,
                           ("duration_s", "limit_cycle_duration_s", "timestep_s"),
                           workers=cfg.workers,
                           point_keys=("limb_stiffness_sweep_n_m", "search_tolerance")),
                Size("samples", longest * cfg.scene_rate_hz,
                     ("limit_cycle_duration_s", "scene_rate_hz"), "3D scene frames")]
