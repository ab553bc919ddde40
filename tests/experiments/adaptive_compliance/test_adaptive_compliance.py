"""``testbed run adaptive-compliance`` at a short scenario (8.5 s, about 15 s to run).

The scene: the PHANToM on the finger behind a 2000 N/m pad, wall K = 110 N m/rad. Its linear
boundary (MuJoCo's linearisation of the frictionless scene closed by the sampled wall,
:func:`experiments.scenes.phantom_loop_theory.closed_loop`, itself checked against MuJoCo in the
onset
tests) is 115 relaxed and 82 at full co-contraction, so the fixed wall is above it only once
the ramp has passed level ~0.1. Measured on the ideal device: the fixed wall enters a cycle
(2.25 s of windows), the online-scheduled wall stays out (no cycle in 18 judged windows, 14
not judged while it dithers: the first 2 s and a burst every 2 s); its estimate, refreshed by
each burst, is 6 % off the boundary (median) and follows the co-contraction (117.6 relaxed,
87.2 at the top), lagging the 1 s ramp by up to one burst period (1.40 s above the boundary).
That is the scheduled wall's model of single ticks with a 0.05 N m dither (``PER_TICK``, as
the paper runs it on the ideal device). On the realistic device that model is never
confident and the summary says so; the default, blocks of 8 ticks and a 0.2 N m dither, is
confident there and stays out (the last tests).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from experiments.adaptive_compliance import run as ac
from experiments.adaptive_compliance import scoring
from experiments.adaptive_compliance.config import STRATEGIES, AdaptiveComplianceConfig
from experiments.cli import main
from experiments.framework.config import build_config
from phantom import coupled_layout

PER_TICK = dict(arx_decimate=1, dither_nm=0.05)
SHORT = dict(limb="finger", device="ideal", relaxed_s=2.5, ramp_s=1.0, hold_s=2.0,
             stiffness_nm_rad=110.0, theory_points=3, **PER_TICK)
ROW_KEYS = ("strategy", "source", "status", "limit_cycle", "time_in_cycle_s",
            "energy_in_cycle_j", "peak_torque_nm", "largest_cycle_amplitude_rad",
            "transparency_mean", "transparency_min", "time_above_boundary_s",
            "estimate_confident_fraction", "estimate_boundary_error_median",
            "task_error_rms_nm", "windows", "rendered_stiffness_nm_rad",
            "rendered_damping_nms_rad", "rendered_stiffness_relaxed_nm_rad",
            "rendered_damping_max_level_nms_rad", "commanded_stiffness_end_nm_rad")


@pytest.fixture(scope="module")
def ideal(tmp_path_factory):
    config = AdaptiveComplianceConfig(**SHORT)
    folder = tmp_path_factory.mktemp("ideal")
    return config, ac.run_adaptive_compliance(config, folder), folder


def _rows(summary):
    return {r["strategy"]: r for r in summary["strategies"]}


def test_boundary_brackets_the_task(ideal):
    _, summary, _ = ideal
    bounds = [p["linear_boundary_nm_rad"] for p in summary["theory"]]
    assert bounds[0] > 110.0 > bounds[-1] and 75.0 < bounds[-1] < 90.0


def test_scheduled_stays_out_where_fixed_enters_the_cycle(ideal):
    config, summary, _ = ideal
    rows = _rows(summary)
    fixed, scheduled = rows["fixed"], rows["scheduled"]
    assert fixed["limit_cycle"] and fixed["time_in_cycle_s"] >= 1.0
    assert fixed["largest_cycle_amplitude_rad"] > config.cycle_min_amplitude_rad
    assert not scheduled["limit_cycle"] and scheduled["time_in_cycle_s"] == 0.0
    # its estimate is refreshed every burst: over the 1 s ramp it lags by up to one burst
    # period (measured 1.40 s above the boundary, against the fixed wall's 3.77 s)
    lag, fixed_above = (r["commanded_time_above_boundary_s"] for r in (scheduled, fixed))
    assert 0.0 < lag < config.burst_every_s
    assert fixed_above > 2.0 * lag
    assert 0.3 < scheduled["estimate_confident_fraction"] < 1.0
    assert scheduled["windows_judged"] > scheduled["windows_not_judged"]


def test_scheduled_estimate_follows_the_cocontraction(ideal):
    """Relaxed and at the top within 10 % of the boundary (measured 117.6 against 115.0,
    2.3 %; 87.2 against 82.1, 6.3 %); the finding says so."""
    _, summary, _ = ideal
    r = _rows(summary)["scheduled"]
    for phase in ("relaxed", "max_level"):
        estimate, truth = r[f"estimate_{phase}_median_nm_rad"], r[f"boundary_{phase}_nm_rad"]
        assert estimate == pytest.approx(truth, rel=0.10), phase
    assert r["estimate_max_level_median_nm_rad"] < 0.8 * r["estimate_relaxed_median_nm_rad"]
    assert any(f.startswith("the estimate followed") for f in summary["findings"])
    assert any("lags a change" in f for f in summary["findings"])
    assert summary["ranking"].index("scheduled") < summary["ranking"].index("fixed")


def test_the_fixed_walls_cycle_comes_after_the_boundary_drops_below_the_task(ideal):
    config, summary, _ = ideal
    theory = summary["theory"]
    t = np.linspace(0.0, config.duration_s, 10001)
    k_lin = np.interp(scoring.cocontraction_level(config, t), [p["level"] for p in theory],
                      [p["linear_boundary_nm_rad"] for p in theory])
    crossing = t[np.argmax(k_lin < config.stiffness_nm_rad)]
    assert config.relaxed_s < crossing < config.relaxed_s + config.ramp_s
    cycles = [w for w in _rows(summary)["fixed"]["windows"] if w["in_cycle"]]
    assert cycles and min(w["stop_s"] for w in cycles) > crossing


def test_summary_fields_are_present_and_consistent(ideal):
    config, summary, folder = ideal
    assert summary["status"] == "ok" and summary["device"] == "ideal"
    assert [r["strategy"] for r in summary["strategies"]] == list(STRATEGIES)
    assert sorted(summary["ranking"]) == sorted(STRATEGIES)
    for r in summary["strategies"]:
        assert all(k in r for k in ROW_KEYS), r["strategy"]
        assert r["limit_cycle"] == (r["time_in_cycle_s"] > 0.0)
        assert 0.0 <= r["time_in_cycle_s"] <= config.duration_s
        cycles = [w for w in r["windows"] if w["in_cycle"]]
        assert r["limit_cycle"] == bool(cycles)
        assert r["windows_judged"] + r["windows_not_judged"] == len(r["windows"])
        assert r["windows_judged"] > 0
        assert 0.0 < r["transparency_min"] <= r["transparency_mean"]
        assert (r["estimate_confident_fraction"] is None) == (r["strategy"] != "scheduled")
    fixed = _rows(summary)["fixed"]
    # the fixed wall, relaxed and out of the cycle, renders its K: its least transparency is
    # about K over the relaxed boundary
    assert fixed["transparency_min"] == pytest.approx(110.0 / summary["theory"][0][
        "linear_boundary_nm_rad"], rel=0.03)
    for name in ("adaptive_compliance.png", "trace.npz", "recording.rrd"):
        assert (folder / name).stat().st_size > 0
    json.dumps(summary)
    rows = scoring.headline(summary)
    assert any("scheduled" in str(q) and "estimate confident" in str(v) for q, v, _ in rows)


def test_realistic_device_says_the_per_tick_estimate_was_never_confident(tmp_path):
    config = AdaptiveComplianceConfig(**{**SHORT, "device": "realistic",
                                         "strategies": ("fixed", "scheduled")})
    summary = ac.run_adaptive_compliance(config, tmp_path)
    scheduled = _rows(summary)["scheduled"]
    assert scheduled["estimate_confident_fraction"] == 0.0
    assert scheduled["estimate_boundary_error_median"] is None
    assert scheduled["commanded_stiffness_end_nm_rad"] == config.start_stiffness_nm_rad
    assert any("never confident" in f and "start stiffness" in f for f in summary["findings"])
    # it dithered throughout: none of its windows is judged, and the table says so
    assert scheduled["windows_judged"] == 0 and scheduled["time_exciting_s"] > 8.0
    assert summary["ranking"][-1] == "scheduled"
    text = " ".join(str(v) for _, v, _ in scoring.headline(summary))
    assert "never confident" in text and "not judged" in text


def test_the_stiffness_bounds_admit_their_edges():
    # one period of the target in the 15 s run is the slowest target admitted
    assert build_config(AdaptiveComplianceConfig, sets=["task=target",
                                                        "target_frequency_hz=0.0667"])
    config = build_config(AdaptiveComplianceConfig, sets=["stiffness_nm_rad=1e4",
                                                          "start_stiffness_nm_rad=1e4",
                                                          "damping_nms_rad=100"])
    assert (config.stiffness_nm_rad, config.damping_nms_rad) == (1e4, 100.0)
    # a dither just below the motor's stall torque at q1 (1.7157 N m) is admitted
    assert build_config(AdaptiveComplianceConfig, sets=["dither_nm=1.715"]).dither_nm == 1.715


@pytest.mark.parametrize("args, fragment", [
    (["--set", "device=sticky"], "device=sticky: must be one of ideal, realistic"),
    (["--set", "limb=knee"], "limb=knee: must be one of"),
    (["--set", "strategies=fixed,magic"], "must be one of fixed, passivity, tank, scheduled"),
    (["--set", "margin=1"], "margin=1"),
    (["--set", "window_s=40"], "window_s=40.0: must be < the run's 15 s"),
    (["--set", "stiffness_nm_rad=10001"], "stiffness_nm_rad=10001"),
    (["--set", "start_stiffness_nm_rad=10001"], "start_stiffness_nm_rad=10001"),
    (["--set", "damping_nms_rad=100.5"], "damping_nms_rad=100.5"),
    (["--set", "burst_s=1.95"], "burst_s=1.95, listen_s=0.1: must sum to more than 0 and less "
                                "than burst_every_s=2.0"),
    (["--set", "burst_s=0", "--set", "listen_s=0"], "burst_s=0.0, listen_s=0.0"),
    (["--set", "task=target", "--set", "target_amplitude_rad=0.05"],
     "target_amplitude_rad=0.05: must be < wall_preload_rad=0.05"),
    (["--set", "task=chase"], "task=chase: must be one of wall, target"),
    (["--set", "arx_decimate=3"], "arx_decimate=3: value must be one of 1, 2, 4, 8"),
    (["--set", "dither_nm=1.72"], "dither_nm=1.72: must be below the motor's stall torque "
                                  "at q1, 1.716 N m"),
    (["--set", "target_frequency_hz=2.5"], "target_frequency_hz=2.5"),
    (["--set", "task=target", "--set", "target_frequency_hz=0.066"],
     "target_frequency_hz=0.066: the target must move at least one period in the run's 15 s"),
])
def test_bad_input_is_one_line_and_no_folder(tmp_path, capsys, args, fragment):
    out = tmp_path / "run"
    assert main(["run", "adaptive-compliance", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and fragment in err, err
    assert not out.exists()


def test_a_phase_too_short_for_a_sample_is_not_measured(tmp_path):
    """A relaxed phase shorter than one co-contraction chunk has no sample: its boundary is
    reported as not measured (None), not as the NaN median of nothing."""
    config = AdaptiveComplianceConfig(relaxed_s=1e-9, ramp_s=0.5, hold_s=0.5, theory_points=2,
                                      strategies=("fixed",), workers=1)
    row = ac.run_adaptive_compliance(config, tmp_path)["strategies"][0]
    assert row["boundary_relaxed_nm_rad"] is None
    assert row["boundary_max_level_nm_rad"] > 0


def test_following_recovers_a_known_gain_lag_and_error():
    """``following`` on a synthetic q1: offset, a co-contraction term, the target at gain 0.6
    lagging 20 degrees, and white noise of 1 mrad: gain and lag to the noise's precision, the
    error the unfollowed 40 % plus the noise."""
    config = AdaptiveComplianceConfig(task="target")
    t = np.arange(0.5, config.duration_s, 1e-3)
    a, w = config.target_amplitude_rad, 2 * np.pi * config.target_frequency_hz
    lag = np.radians(20.0)
    noise = np.random.default_rng(0).normal(0.0, 1e-3, t.size)
    q1 = -0.03 + 0.004 * scoring.cocontraction_level(config, t) + 0.6 * a * np.sin(w * t - lag) \
        + noise
    out = scoring.following(config, t, q1)
    assert out["target_following_gain"] == pytest.approx(0.6, abs=2e-3)
    assert out["target_lag_deg"] == pytest.approx(20.0, abs=0.3)
    unfollowed = a * np.sin(w * t) - 0.6 * a * np.sin(w * t - lag)
    assert out["target_error_rms_rad"] == pytest.approx(
        np.sqrt(np.mean(unfollowed ** 2) + 1e-6), rel=0.01)
    assert scoring.following(config, t[:7], q1[:7])["target_following_gain"] is None


def test_the_moving_targets_following_is_the_linearised_static_gain(tmp_path):
    """Task ``target`` with a fixed wall below every boundary (K = 30 N m/rad): the limb
    follows the moving surface by ``K / (K + K_s)``, ``K_s`` the scene's static stiffness at
    q1 from MuJoCo's linearisation (10.16 N m/rad, the same relaxed and co-contracted: the
    muscles have no force-length relation), 0.747. Measured 0.8 % below it (the 0.2 Hz
    motion is not quite static); the bound is 2 %."""
    from experiments.scenes.phantom_loop_theory import operating_point

    config = AdaptiveComplianceConfig(limb="finger", device="ideal", task="target",
                                      strategies=("fixed",), stiffness_nm_rad=30.0,
                                      start_stiffness_nm_rad=5.0, theory_points=2, workers=1)
    onset = config.onset_config()
    model = onset.model()
    layout = coupled_layout.CoupledLayout.from_model(model)
    point = operating_point(onset, model, 0.0)
    response = np.linalg.lstsq(np.eye(point.a.shape[0]) - point.a, point.b_q1, rcond=None)[0]
    k_s = layout.yaw_gear / response[layout.yaw_dof]
    expected = 30.0 / (30.0 + k_s)
    row = ac.run_adaptive_compliance(config, tmp_path)["strategies"][0]
    assert not row["limit_cycle"]
    assert row["target_following_gain"] == pytest.approx(expected, rel=0.02)
    assert abs(row["target_lag_deg"]) < 2.0


def test_windows_inside_the_high_pass_start_up_are_not_windows(tmp_path, capsys):
    """Windows of 0.2 s: those with less than half after the detector's 0.6 s start-up edge
    are left out (they held no sample the detector would judge, and stopped the run with a
    traceback); the one exactly half after it is judged. From the CLI the short run is ok."""
    config = AdaptiveComplianceConfig(relaxed_s=0.2, ramp_s=0.1, hold_s=0.3, window_s=0.2)
    t = np.arange(0.0, config.duration_s, config.period_s)
    q1 = 1e-3 * np.sin(2 * np.pi * 20.0 * t)
    starts = [w[0] for w in scoring.cycle_windows(config, t, q1)]
    assert starts[:2] == pytest.approx([0.5, 0.6])  # 0.2, 0.3 and 0.4 are not windows
    out = tmp_path / "run"
    assert main(["run", "adaptive-compliance", "--set", "relaxed_s=0.2", "--set", "ramp_s=0.1",
                 "--set", "hold_s=0.3", "--set", "window_s=0.2", "--set", "strategies=fixed",
                 "--set", "theory_points=2", "--out", str(out)]) == 0
    row = json.loads((out / "summary.json").read_text())["strategies"][0]
    assert row["windows_judged"] >= 2
    # shorter still: no window at all, and the row says why it judged nothing
    short = tmp_path / "short"
    assert main(["run", "adaptive-compliance", "--set", "relaxed_s=0.2", "--set", "ramp_s=0.1",
                 "--set", "hold_s=0.1", "--set", "window_s=0.2", "--set", "strategies=fixed",
                 "--set", "theory_points=2", "--out", str(short)]) == 0
    assert "not judged (no window after the start-up)" in capsys.readouterr().out


@pytest.mark.parametrize("device, blocks", [("ideal", 1), ("realistic", 1), ("realistic", 8)])
def test_the_dither_runs_whenever_the_logged_uncertainty_is_above_the_threshold(device,
                                                                                 blocks):
    """The scheduled wall's logged uncertainty (relative std of the ARX model's b_1): no record
    above ``estimate_threshold`` without the dither, every confident record below it. Measured:
    ideal, confident records up to 0.048 (threshold 0.1); realistic with single ticks, median
    1.6 and never confident (the quantised encoder keeps it uncertain); realistic in blocks of
    8 ticks (0.2 N m), confident."""
    sets = {"device": device} if blocks == 1 else {"device": device, "arx_decimate": blocks,
                                                   "dither_nm": 0.2}
    config = AdaptiveComplianceConfig(**{**SHORT, **sets})
    law = ac.run_strategy(config, "scheduled")["law"]
    uncertainty, confident, exciting = law[:, 4], law[:, 2] == 1.0, law[:, 3] == 1.0
    assert not np.any((uncertainty > config.estimate_threshold) & ~exciting)
    assert np.all(uncertainty[confident] <= config.estimate_threshold)
    if device == "ideal" or blocks > 1:
        assert confident.mean() > 0.5
    else:
        assert not confident.any()
        assert np.median(uncertainty[np.isfinite(uncertainty)]) > 5 * config.estimate_threshold


def test_on_the_realistic_device_the_default_estimate_schedules_and_stays_out(tmp_path):
    """The default estimator on the realistic device (blocks of 8 ticks, 0.2 N m bursts):
    confident 77 % of the run, its boundary 11.5 % off the frictionless linear one (median),
    106 relaxed and 91.3 at the top against 115 and 82.1 (measured: friction's bias is larger
    co-contracted, so it follows half the drop), and the scheduled wall stays out."""
    config = AdaptiveComplianceConfig(**{**SHORT, "device": "realistic",
                                         "arx_decimate": 8, "dither_nm": 0.2,
                                         "strategies": ("fixed", "scheduled")})
    summary = ac.run_adaptive_compliance(config, tmp_path)
    scheduled = _rows(summary)["scheduled"]
    assert not scheduled["limit_cycle"] and scheduled["windows_judged"] >= 15
    assert scheduled["estimate_confident_fraction"] > 0.5
    assert scheduled["estimate_boundary_error_median"] < 0.2
    for phase in ("relaxed", "max_level"):
        estimate, truth = (scheduled[f"estimate_{phase}_median_nm_rad"],
                           scheduled[f"boundary_{phase}_nm_rad"])
        assert 0.85 < estimate / truth < 1.25, phase
    assert not any("never confident" in f for f in summary["findings"])


def test_what_each_strategy_renders_is_fitted_from_its_trace(ideal):
    """The fit against laws known exactly: the fixed wall relaxed (out of its cycle) renders
    its K = 110 N m/rad within 2 % and the sampled spring's negative damping, -K T (d + 1/2)
    = -0.165 N m s/rad (the zero-order hold and the delay: Colgate and Schenkel), within 5 %;
    the passivity controller renders the same stiffness within 3 % plus damping of its own;
    fixed-damped is the fixed wall with that damping, and renders what the passivity
    controller renders within 10 %."""
    config, summary, _ = ideal
    rows = _rows(summary)
    fixed, passive, damped = rows["fixed"], rows["passivity"], rows["fixed-damped"]
    assert fixed["rendered_stiffness_relaxed_nm_rad"] == pytest.approx(110.0, rel=0.02)
    sampled = -110.0 * config.period_s * (config.delay_samples + 0.5)
    assert fixed["rendered_damping_relaxed_nms_rad"] == pytest.approx(sampled, rel=0.05)
    assert passive["rendered_stiffness_nm_rad"] == pytest.approx(110.0, rel=0.03)
    # on the ideal finger the passivity controller holds the contact still: too little motion
    # (RMS velocity under 1 mrad/s) to fit a damping, so fixed-damped takes the wall's own
    assert passive["rendered_damping_nms_rad"] is None
    assert damped["damping_nms_rad"] == config.damping_nms_rad


def test_fixed_damped_renders_what_the_passivity_controller_renders(tmp_path):
    """On the realistic wrist the passivity controller moves enough to fit its damping: it
    renders its wall's K within 3 % plus positive damping; the fixed wall commanded that damping
    plus the sampled spring's K T (d + 1/2) renders the same stiffness within 3 % and stays out
    of the cycle as well. (The damping it renders is not the passivity controller's: with
    friction and the encoder's quantised velocity the fit depends on how the contact moves.)"""
    config = AdaptiveComplianceConfig(**{**SHORT, "limb": "wrist", "device": "realistic",
                                         "stiffness_nm_rad": 100.0, "arx_decimate": 8,
                                         "strategies": ("passivity", "fixed-damped")})
    rows = _rows(ac.run_adaptive_compliance(config, tmp_path))
    passive, damped = rows["passivity"], rows["fixed-damped"]
    assert passive["rendered_stiffness_nm_rad"] == pytest.approx(100.0, rel=0.03)
    assert passive["rendered_damping_nms_rad"] > 0.1
    assert damped["damping_nms_rad"] == pytest.approx(
        passive["rendered_damping_nms_rad"] + 100.0 * config.period_s * 1.5, rel=1e-12)
    assert damped["rendered_stiffness_nm_rad"] == pytest.approx(
        passive["rendered_stiffness_nm_rad"], rel=0.03)
    assert damped["rendered_damping_nms_rad"] > 0.0
    assert not passive["limit_cycle"] and not damped["limit_cycle"]


def test_fixed_damped_needs_the_passivity_strategy_or_its_damping(capsys):
    assert main(["run", "adaptive-compliance", "--set", "strategies=fixed,fixed-damped"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "fixed-damped takes the damping the passivity strategy" in err
    config = build_config(AdaptiveComplianceConfig, sets=[
        "strategies=fixed,fixed-damped", "fixed_damped_damping_nms_rad=0.2"])
    assert config.fixed_damped_damping_nms_rad == 0.2
