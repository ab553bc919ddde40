"""The z-width experiment (:mod:`experiments.z_width`): the simulated Z-width boundary on the
1-DOF device against the exact sampled-data theory, the Colgate-Schenkel bound where it is
the boundary and where it is not, the search, bad input and a small end-to-end run."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import pytest

from experiments.analysis.sampled_theory import (
    WallLoop,
    critical_stiffness,
    mass_critical_stiffness,
    passivity_bound,
)
from experiments.cli import main
from experiments.framework.config import build_config
from experiments.framework.config_fields import ConfigError
from experiments.scenes.wall_1dof import simulate_wall
from experiments.z_width.config import ZWidthConfig
from experiments.z_width.curves import bisect_boundary, wall_point
from experiments.z_width.run import headline


@pytest.mark.parametrize("delay, damping", [(0, 0.0), (0, 1.0), (1, -0.25), (1, 1.0)])
def test_bare_device_boundary_is_the_exact_theory_within_1_percent(delay, damping):
    """The simulated largest stable K, by bisection on the verdict, is the exact z-domain
    boundary within 1 % without delay and with one sample of delay."""
    zw = ZWidthConfig(delay_samples_1dof=delay)
    point, _ = wall_point((zw.wall_config("bare", damping, "fixed"), "bare", "fixed",
                           damping, zw.max_widenings))
    assert point["k_crit_sim"] is not None, point["note"]
    assert abs(point["sim_over_theory"] - 1.0) <= 0.01, point
    lo, hi = point["bracket"]
    assert lo < point["k_crit_theory"] * 1.01 and hi > point["k_crit_theory"] * 0.99


def test_behind_the_pad_the_boundary_is_the_exact_theory():
    zw = ZWidthConfig()
    point, _ = wall_point((zw.wall_config("cocontracted", 0.5, "fixed"), "cocontracted",
                           "fixed", 0.5, zw.max_widenings))
    assert abs(point["sim_over_theory"] - 1.0) <= 0.01, point


def test_the_verdict_flips_at_the_theory_edge():
    """1 % either side of the exact boundary: stable below, a limit cycle above."""
    cfg = ZWidthConfig().wall_config("bare", 0.5, "fixed")
    k = critical_stiffness(cfg.loop()).stiffness_n_m
    model = cfg.model()
    assert not simulate_wall(cfg, 0.99 * k, cfg.duration_s, model=model).unstable
    assert simulate_wall(cfg, 1.01 * k, cfg.duration_s, model=model).unstable


def test_colgate_schenkel_is_the_boundary_only_for_b_nonpositive_on_the_bare_device():
    """``b > K T / 2 + |B|`` is a passivity condition. On the bare device (a mass with its
    damping b, no delay) the exact stability boundary is ``~ 2 (b + B) / T``, so the two agree
    (within 1 %) for B <= 0 and part for B > 0, where passivity loses |B| and stability gains
    B; with one sample of delay the numerical Colgate-Schenkel bound agrees at B = 0; behind
    the pad (the pad's damping adds to b: about half the boundary) and for a pure mass
    (b = 0, where it is 0) it is below it."""
    b, T = 0.5, 1e-3
    for delay, damping in ((0, 0.0), (0, -0.25), (1, 0.0)):
        loop = WallLoop(0.1, b, T, delay_samples=delay, wall_damping_ns_m=damping)
        exact = critical_stiffness(loop).stiffness_n_m
        assert passivity_bound(b, T, damping, delay) == pytest.approx(exact, rel=0.01)
    for damping in (0.25, 1.0):
        exact = critical_stiffness(WallLoop(0.1, b, T, wall_damping_ns_m=damping)).stiffness_n_m
        assert passivity_bound(b, T, damping) < 0.5 * exact
        assert exact == pytest.approx(2 * (b + damping) / T, rel=0.01)
    padded = ZWidthConfig().wall_config("cocontracted", 0.0, "fixed").loop()
    assert passivity_bound(b, T) < 0.6 * critical_stiffness(padded).stiffness_n_m
    assert passivity_bound(0.0, T, 0.5) == 0.0 < mass_critical_stiffness(0.1, 0.5, T)


def test_bisection_brackets_and_reports_no_boundary():
    found = bisect_boundary(lambda k: k > 7.3, 5.0, factor=1.25, tolerance=0.01,
                            max_widenings=6)
    lo, hi = found["bracket"]
    assert lo <= 7.3 < hi and hi / lo - 1 <= 0.01
    assert math.isclose(found["k_crit_sim"], 7.3, rel_tol=0.01)
    none = bisect_boundary(lambda k: False, 5.0, factor=2.0, tolerance=0.01, max_widenings=3)
    assert none["k_crit_sim"] is None and none["bracket"][1] == math.inf
    assert none["note"].startswith("stable up to")


@pytest.mark.parametrize("sets, fragment", [
    (["damping_1dof_ns_m=abc"], "damping_1dof_ns_m"),
    (["strategies=tank"], "strategies"),
    (["settle_1dof_s=3"], "settle_1dof_s"),
    (["cocontraction=1.5"], "cocontraction"),
])
def test_bad_input_is_one_line_exit_2_and_no_folder(tmp_path, capsys, sets, fragment):
    out = tmp_path / "run"
    args = [a for s in sets for a in ("--set", s)]
    assert main(["run", "z-width", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and fragment in err, err
    assert not out.exists()
    with pytest.raises(ConfigError, match=fragment):
        build_config(ZWidthConfig, sets=sets)


def test_small_run_writes_summary_figure_and_headline(tmp_path, capsys):
    out = tmp_path / "zw"
    code = main(["run", "z-width", "--out", str(out), "--set", "scenes=1dof",
                 "--set", "levels_1dof=bare", "--set", "damping_1dof_ns_m=0,0.5",
                 "--set", "strategies=fixed", "--set", "tolerance_1dof=0.05",
                 "--set", "workers=1"])
    assert code == 0, capsys.readouterr().err
    assert {"summary.json", "config.toml", "z_width.png"} <= {p.name for p in out.iterdir()}
    summary = json.loads((out / "summary.json").read_text())
    (curve,) = summary["curves"]
    assert [p["damping"] for p in curve["points"]] == [0.0, 0.5]
    for p in curve["points"]:
        assert {"k_crit_sim", "k_crit_theory", "colgate_schenkel", "sim_over_theory",
                "colgate_schenkel_over_theory"} <= set(p)
        assert abs(p["sim_over_theory"] - 1) <= 0.05
    assert curve["colgate_schenkel_within_1pct_at"] == [0.0]
    rows = headline(summary)
    assert rows[0][0] == "1-DOF bare, fixed: widest K" and "at B 0.5" in rows[0][1]


@pytest.mark.slow
def test_phantom_spring_boundary_follows_the_linear_theory():
    """On the ideal PHANToM the fixed spring's simulated boundary is the linearised loop's
    (co-contracted wrist, B = 0) within the bisection's few per cent."""
    from experiments.z_width.curves import phantom_point, settle_job

    zw = ZWidthConfig(tolerance_phantom=0.02)
    cfg = zw.phantom_config(0.0, "fixed")
    point, _ = settle_job((cfg, 1.0))
    result, _ = phantom_point((cfg, point, 1.0, "fixed", 0.0, replace(zw)))
    assert result["k_crit_theory"] == pytest.approx(14.83, rel=0.01)
    assert abs(result["sim_over_theory"] - 1) <= 0.03, result
