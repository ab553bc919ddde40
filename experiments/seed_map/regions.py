"""Where the seed map's statements hold, as numbers: the ``regions`` of its ``summary.json``.

:func:`regions` reduces the map's boolean grids (:func:`experiments.seed_map.run.seed_map`)
to intervals of strength and ``k`` per filter cut-off and per step, the pairs of statements that
never hold together, and the strength above which the seed's Euler step is beyond the linear
tendon's stability limit; :mod:`experiments.seed_map.results` writes the account of the seed's
Fig 3 and Fig 4 from them, and :mod:`experiments.seed_map.report` the run's report.
:func:`paper_configuration` is the elbow experiment's default muscle, the one ``testbed paper``
runs as Fig 3 and Fig 4.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from experiments.seed_map.config import STATEMENTS, SeedMapConfig

__all__ = ["strength_crossing", "euler_artefact_strength", "intervals", "regions",
           "paper_configuration"]


def strength_crossing(values, strengths, limit) -> float | None:
    """Smallest strength at which ``values`` (increasing with strength) exceeds ``limit``,
    interpolated in log; the first strength when the first value does, ``None`` when none."""
    v, f = np.asarray(values, float), np.log(np.asarray(strengths, float))
    above = np.flatnonzero(v > limit)
    if not above.size:
        return None
    i = above[0]
    if i == 0:
        return float(np.exp(f[0]))
    t = (np.log(limit) - np.log(v[i - 1])) / (np.log(v[i]) - np.log(v[i - 1]))
    return float(np.exp(f[i - 1] + t * (f[i] - f[i - 1])))


def euler_artefact_strength(limits_s, strengths, step_s) -> float | None:
    """Strength above which the Euler step limit (falling with strength) is below ``step_s``."""
    return strength_crossing(1.0 / np.asarray(limits_s, float), strengths, 1.0 / step_s)


def intervals(mask, values) -> list[list[float]]:
    """The runs of consecutive ``True`` in ``mask`` as ``[first, last]`` of ``values``."""
    out, start = [], None
    for i, on in enumerate([*np.asarray(mask, bool), False]):
        if on and start is None:
            start = i
        elif not on and start is not None:
            out.append([float(values[start]), float(values[i - 1])])
            start = None
    return out


def _where(field, strengths, ks) -> dict:
    """A statement's region on one cut-off's ``[strength, k]`` grid: its size and the strength
    and k intervals it covers (projections)."""
    return {"points": int(field.sum()),
            "strengths_n": intervals(field.any(axis=1), strengths),
            "quartic_k": intervals(field.any(axis=0), ks)}


def regions(config: SeedMapConfig, grid: dict) -> dict:
    """Where each statement holds, as numbers for ``summary.json`` (the account is written from
    them, :mod:`experiments.document`).

    ``by_cutoff``: per filter cut-off, each statement's and ``all``'s region (:func:`_where`),
    the pairs of statements that hold together nowhere at that cut-off, the strength above
    which the linear tendon's Euler limit at full co-contraction is below the seed's step, and
    the k intervals where the quartic tendon is stable at full co-contraction at the strength
    of the elbow experiment's default (nearest grid strength). ``by_step``: per mapped step,
    per cut-off, Fig 3's strengths and the points where all four hold (both integrators at that
    step). ``stiffening``: per cut-off and strength, the linear tendon's K(0.5)/K(0) and
    K(1)/K(0) (k does not enter) and its Euler limits at co-contraction 0.5 and 1.
    """
    f, k = np.asarray(config.strengths_n), np.asarray(config.quartic_k)
    paper = paper_configuration()
    i_paper = int(np.argmin(np.abs(np.log(f / paper["muscle_strength_n"]))))
    by_cutoff, by_step, stiffening = [], [], []
    for ic, cutoff in enumerate(config.filter_cutoffs_rad_s):
        entry = {"filter_cutoff_rad_s": cutoff,
                 **{s: _where(grid[s][ic], f, k) for s in (*STATEMENTS, "all")},
                 "never_together": [[a, b] for a, b in combinations(STATEMENTS, 2)
                                    if not (grid[a][ic] & grid[b][ic]).any()],
                 "euler_artefact_above_n": euler_artefact_strength(
                     grid["linear_euler_limit_s"][ic, :, 1], f, config.seed_timestep_s),
                 "quartic_stable_k_at_paper_strength": intervals(
                     grid["quartic_max_real_1_s"][ic, i_paper] < 0, k)}
        by_cutoff.append(entry)
        stiffening.append({"filter_cutoff_rad_s": cutoff,
                           "half": grid["stiffening_linear"][ic, :, 0].tolist(),
                           "full": grid["stiffening_linear_full"][ic, :, 0].tolist(),
                           "euler_limit_half_s": grid["linear_euler_limit_s"][ic, :, 0].tolist(),
                           "euler_limit_full_s": grid["linear_euler_limit_s"][ic, :, 1].tolist()})
    for j, h in enumerate(config.timesteps_s):
        by_step.append({"timestep_s": h, "cutoffs": [
            {"filter_cutoff_rad_s": cutoff,
             "fig3_cycle_strengths_n": intervals(
                 grid["fig3_cycle_by_step"][ic, :, :, j].any(axis=1), f),
             "all_points": int(grid["all_by_step"][ic, :, :, j].sum())}
            for ic, cutoff in enumerate(config.filter_cutoffs_rad_s)]})
    return {"strengths_n": f.tolist(), "quartic_k": k.tolist(),
            "filter_cutoffs_rad_s": list(config.filter_cutoffs_rad_s),
            "timesteps_s": list(config.timesteps_s), "seed_timestep_s": config.seed_timestep_s,
            "rk4_timestep_s": config.rk4_timestep_s,
            "small_stiffening_max": config.small_stiffening_max,
            "similar_max": config.similar_max, "paper_strength_grid_n": float(f[i_paper]),
            "by_cutoff": by_cutoff, "by_step": by_step, "stiffening": stiffening}


def paper_configuration() -> dict:
    """The elbow experiment's default muscle (``testbed paper``'s Fig 3 and Fig 4 runs)."""
    from experiments.scenes.elbow_protocol_config import ElbowProtocolConfig

    cfg = ElbowProtocolConfig(tendon="quartic")
    return {"muscle_strength_n": cfg.muscle_strength_n, "quartic_tendon_k": cfg.tendon_k,
            "filter_cutoff_rad_s": cfg.filter_cutoff_rad_s,
            "linear_tendon_k": cfg.linear_tendon_k}
