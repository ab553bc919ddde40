"""The seed map's regions: intervals of a mask, the log-interpolated crossing against power laws
(where it is exact), the Euler-artefact strength against a direct bisection of the step limit on
the elbow's own linearisation, and the regions of a hand-built grid.

Independent references: a power law ``v = c F^p``, on which interpolation in ``log F`` and
``log v`` is exact; :func:`experiments.seed_map.run.euler_limit` (bisection of the Euler
map's spectral radius at one strength, no grid).
"""

from __future__ import annotations

import numpy as np
import pytest

from experiments.seed_map.config import STATEMENTS, SeedMapConfig
from experiments.seed_map.regions import (
    euler_artefact_strength,
    intervals,
    paper_configuration,
    regions,
    strength_crossing,
)
from experiments.seed_map.run import euler_limit, seed_map


@pytest.mark.parametrize("mask, expected", [
    ([True, True, False, True], [[1.0, 2.0], [4.0, 4.0]]),
    ([False, False, False, False], []),
    ([True, True, True, True], [[1.0, 4.0]]),
    ([False, True, False, False], [[2.0, 2.0]]),
])
def test_intervals_are_the_runs_of_true(mask, expected):
    assert intervals(mask, [1.0, 2.0, 3.0, 4.0]) == expected


def test_crossing_of_a_power_law_is_exact():
    f = np.logspace(2, 4, 9)
    v = 3e-4 * f ** 2
    limit = 3e-4 * 1234.0 ** 2
    assert strength_crossing(v, f, limit) == pytest.approx(1234.0, rel=1e-12)
    assert strength_crossing(v, f, v[0] / 2) == pytest.approx(f[0])  # above from the start
    assert strength_crossing(v, f, v[-1] * 2) is None


def test_euler_artefact_strength_of_a_limit_falling_as_one_over_f():
    """A fast real mode ``-c F`` has Euler limit ``2 / (c F)``: the step ``h`` leaves the disc
    above ``F = 2 / (c h)``."""
    f = np.logspace(2, 4, 5)
    c = 0.06
    assert euler_artefact_strength(2 / (c * f), f, 0.01) == pytest.approx(2 / (c * 0.01),
                                                                         rel=1e-12)
    assert euler_artefact_strength(2 / (c * f), f, 1.0) == pytest.approx(f[0])
    assert euler_artefact_strength(2 / (c * f), f, 1e-6) is None


def test_euler_artefact_strength_is_where_the_elbows_own_limit_is_the_seed_step():
    """On a coarse grid of strengths the interpolated crossing of the linear tendon's Euler
    limit at full co-contraction is, to within 2 %, the strength at which a direct bisection of
    the step limit gives the seed's 10 ms (the issue: about 3.4 kN)."""
    config = SeedMapConfig(strengths_n=(2000.0, 3000.0, 4000.0, 5000.0), quartic_k=(128.0,),
                           filter_cutoffs_rad_s=(5.0,), timesteps_s=(0.01,), samples=(),
                           simulate=False)
    grid = seed_map(config)
    r = regions(config, grid)
    cross = r["by_cutoff"][0]["euler_artefact_above_n"]
    assert 3000.0 < cross < 4000.0
    preset = config.preset(cross, "linear", 128.0, 5.0)
    assert euler_limit(preset, 1.0) == pytest.approx(config.seed_timestep_s, rel=0.02)
    # the grid's own limits are the direct bisection's at each strength
    for i, f in enumerate(config.strengths_n):
        direct = euler_limit(config.preset(f, "linear", 128.0, 5.0), 1.0)
        assert grid["linear_euler_limit_s"][0, i, 1] == pytest.approx(direct, rel=1e-3)


def _grid(config, fields):
    shape = (len(config.filter_cutoffs_rad_s), len(config.strengths_n), len(config.quartic_k))
    steps = len(config.timesteps_s)
    grid = {s: np.zeros(shape, bool) for s in (*STATEMENTS, "all")}
    grid.update({f"{s}_by_step": np.zeros(shape + (steps,), bool)
                 for s in (*STATEMENTS, "all")})
    grid.update(stiffening_linear=np.ones(shape), stiffening_linear_full=np.ones(shape),
                quartic_max_real_1_s=-np.ones(shape),
                linear_euler_limit_s=np.ones(shape[:2] + (2,)))
    for key, (index, value) in fields.items():
        grid[key][index] = value
    return grid


def test_regions_of_a_hand_built_grid():
    config = SeedMapConfig(strengths_n=(100.0, 1000.0, 5000.0), quartic_k=(1.0, 10.0, 100.0),
                           filter_cutoffs_rad_s=(5.0, 20.0), timesteps_s=(0.005, 0.01),
                           samples=(), simulate=False)
    fig3 = np.zeros((3, 3), bool)
    fig3[1:, :] = True  # 1000 and 5000 N, every k
    small = np.zeros((3, 3), bool)
    small[0, 1:] = True  # 100 N, k 10 and 100
    unstable_k = np.array([0.5, -1.0, 0.2])  # quartic at 5000 N: stable at k = 10 only
    grid = _grid(config, {"fig3_cycle": ((0,), fig3), "small_stiffening": ((0,), small),
                          "rk4_clean": ((slice(None),), True),
                          "quartic_max_real_1_s": ((0, 2), unstable_k),
                          "fig3_cycle_by_step": ((0, slice(None), slice(None), 1), fig3)})
    grid["linear_euler_limit_s"][0, :, 1] = [0.05, 0.02, 0.005]
    grid["stiffening_linear"][0, :, 0] = [1.2, 4.0, 13.0]
    r = regions(config, grid)
    c5, c20 = r["by_cutoff"]
    assert c5["fig3_cycle"] == {"points": 6, "strengths_n": [[1000.0, 5000.0]],
                                "quartic_k": [[1.0, 100.0]]}
    assert c5["small_stiffening"]["strengths_n"] == [[100.0, 100.0]]
    assert c5["small_stiffening"]["quartic_k"] == [[10.0, 100.0]]
    assert ["fig3_cycle", "small_stiffening"] in c5["never_together"]
    assert ["fig3_cycle", "fig4_suppressed"] in c5["never_together"]  # fig4 nowhere
    assert ["fig3_cycle", "rk4_clean"] not in c5["never_together"]
    assert c20["fig3_cycle"]["points"] == 0 and c20["euler_artefact_above_n"] is None
    # 1/limit is 50 at 1000 N and 200 at 5000 N: 100 (10 ms) at 1000 * 5^(1/2)
    assert c5["euler_artefact_above_n"] == pytest.approx(1000.0 * 5 ** 0.5)
    assert r["paper_strength_grid_n"] == 5000.0 == paper_configuration()["muscle_strength_n"]
    assert c5["quartic_stable_k_at_paper_strength"] == [[10.0, 10.0]]
    assert r["by_step"][1]["cutoffs"][0]["fig3_cycle_strengths_n"] == [[1000.0, 5000.0]]
    assert r["by_step"][0]["cutoffs"][0]["fig3_cycle_strengths_n"] == []
    assert r["stiffening"][0]["half"] == [1.2, 4.0, 13.0]


@pytest.mark.parametrize("linear_k, ceiling", [(2000.0, "14.9"), (1000.0, "7.96")])
def test_the_reports_account_computes_its_constants(tmp_path, linear_k, ceiling):
    """report.md's account: the Hill damper (1 + af) / (af vmax) = 1.25 / 0.66 = 1.89 s/m per
    newton, KP, the ramp's 1/6 Hz and the tendons' ceiling KP + 2 r^2 k_t from the config, not
    typed in; the paper's sample found by the elbow experiment's defaults."""
    from experiments.seed_map.report import write_report
    from experiments.seed_map.run import sample_report

    config = SeedMapConfig(strengths_n=(1000.0, 5000.0), quartic_k=(32.0, 128.0),
                           filter_cutoffs_rad_s=(5.0,), timesteps_s=(0.01,), samples=(),
                           simulate=False, linear_tendon_k=linear_k)
    grid = seed_map(config)
    samples = [sample_report(config, 5000.0, k, 5.0) for k in (128.0, 32.0)]
    write_report(config, grid, None, samples, tmp_path / "report.md")
    text = (tmp_path / "report.md").read_text()
    assert "a damper of 1.89 s/m per newton" in text
    assert "KP = 1 N m/rad" in text and "at the ramp's 0.17 Hz" in text
    assert f"KP + 2 r^2 k_t = {ceiling} N m/rad" in text
    assert f"The linear {linear_k:g} N/m tendon" in text
    assert "At the elbow experiment's configuration (5000 N, k = 128, 5 rad/s)" in text
    assert "With k = 32 N/m^4 it is" in text
