"""Tests of :mod:`experiments.sysid`: the seed's in-situ identification against MuJoCo's
truth.

The reference for every identified pole is the eigenvalues of ``mujoco.mjd_transitionFD`` of the
same coupled scene at the same operating point (``s = ln(z) / h``), an independent computation
(finite differences of MuJoCo's step, no ARX, no encoder). The relaxed wrist through the rigid
attachment is the clean case: its q1 response is second order (the next mode weighs 1e-5 of the
pair), so every departure of a fit is the measurement's.

The agreement bound and where it comes from (relaxed wrist, rigid, friction-free device, 1 s
window from the first step, ARX model at 10 ms, six seeds; ``max_i |s_i - s_true| / |s_true|``):

=================================================  ===========  ======
source of the error, isolated                      measured     bound
=================================================  ===========  ======
model order: ARX of the *linearised* scene's        2e-5 - 3e-5  1e-3
response to the same torque
nonlinearity: ARX of the true (unquantised) q1      4e-4 - 4e-3  1e-2
the measurement: encoder-quantised q1               3e-3 - 2e-2  4e-2
=================================================  ===========  ======

The bound on the measurement is twice its worst: quantisation (1.15e-4 rad against 0.025 rad of
motion) dominates, as ``tests/experiments/analysis/test_arx.py`` found for noisy 1 kHz data; the
other two are an order of magnitude under it. With the device's Coulomb friction (0.01 N m at q1,
7.5 % of the perturbation's 0.1 N m) and no compensation the damping is overestimated and the error
rises to about 5 %; subtracting the friction model from the torque estimate brings it back under
3 %.

Perturbation magnitude (``perturbation_std_nm`` with several values, the seed's finger Regions
2 and 3): each (level, magnitude) is a condition sharing its level's operating point and truth,
and the magnitudes see the same steps scaled. The tests check that structure, and what moves
the fits with the magnitude in this model: the device's friction (the small perturbation reads
a damping ratio over twice the large one's, and the tensed wrist looks stiffer at the large
one), not the limb (without friction, from the unquantised q1, each trial reads the same
stiffness at both magnitudes to 1.2 %: measured 0.01-1.0 %, the largest the relaxed wrist's,
whose q1 amplitude reaches the coupling's geometric nonlinearity).
"""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest
import rerun as rr
import scipy.linalg

from experiments.analysis.identification import identify
from experiments.analysis.modes import dominant_modes
from experiments.cli import main
from experiments.framework.recording import read_recording
from experiments.framework.trace import Trace
from experiments.sysid.config import SysidConfig
from experiments.sysid.run import simulate_sysid
from experiments.sysid.summary import summarise

WINDOW_S = 1.0
ORDER_BOUND = 1e-3
NONLINEAR_BOUND = 1e-2
MEASUREMENT_BOUND = 4e-2
MEDIAN_BOUND = 2e-2
FRICTION_COMPENSATED_BOUND = 4e-2


def _relaxed_wrist(**changes):
    settings = dict(limb="wrist", cocontraction=(0.0,), trials=6, window_s=(WINDOW_S,),
                    duration_s=WINDOW_S, pad_stiffness_n_m=None, device_friction_nm=0.0)
    return simulate_sysid(SysidConfig(**{**settings, **changes}))


def _error(poles, truth) -> float:
    poles = np.asarray(poles, dtype=complex)
    return min(max(abs(poles[0] - truth[i]) / abs(truth[i]),
                   abs(poles[1] - truth[1 - i]) / abs(truth[1 - i])) for i in (0, 1))


@pytest.fixture(scope="module")
def relaxed_wrist():
    return _relaxed_wrist()


def test_relaxed_arx_poles_agree_with_the_linearisation(relaxed_wrist):
    condition = relaxed_wrist.conditions[0]
    truth = condition.truth.reference("none")
    # the truth is a lightly damped pair (the relaxed wrist on the device's inertia) that holds
    # nearly all of the response
    assert np.all(truth.real < 0) and abs(truth[0].imag) > 10.0
    assert condition.truth.coupled["dominant_share"] > 0.999
    errors = []
    for trial in condition.trials:
        assert trial.status == "ok"
        fit = trial.fits[0]
        assert fit["linearised_arx_relative_error"] < ORDER_BOUND
        true_q1 = identify(trial.time_s, trial.torque_estimate_nm,
                           trial.q1_rad - trial.q1_rad[0], window_s=(0.0, WINDOW_S),
                           sample_time_s=fit["sample_time_s"]).continuous_poles
        assert _error(true_q1, truth) < NONLINEAR_BOUND
        assert fit["relative_error"] < MEASUREMENT_BOUND
        errors.append(fit["relative_error"])
    assert np.median(errors) < MEDIAN_BOUND
    summary = summarise(relaxed_wrist)
    window = summary["conditions"][0]["windows"][0]
    assert window["agreement"]["relative_error"]["max"] == pytest.approx(max(errors))
    assert window["unstable_fits"] == 0


def test_friction_biases_the_raw_estimate_and_its_model_removes_it():
    raw = _relaxed_wrist(device_friction_nm=0.01)
    compensated = _relaxed_wrist(device_friction_nm=0.01, device_compensation="friction")
    truth = raw.conditions[0].truth.reference("none")
    e_raw = [t.fits[0]["relative_error"] for t in raw.conditions[0].trials]
    e_comp = [t.fits[0]["relative_error"] for t in compensated.conditions[0].trials]
    assert np.median(e_raw) > 0.03                         # friction read as damping
    raw_real = np.median([t.fits[0]["poles"][0][0] for t in raw.conditions[0].trials])
    assert raw_real < truth[0].real                        # further left: more damping
    assert max(e_comp) < FRICTION_COMPENSATED_BOUND
    assert np.median(e_comp) < np.median(e_raw) / 2


def test_device_model_subtraction_recovers_the_limb_alone(relaxed_wrist):
    """``full``: the device's q1 inertia and damping subtracted from the fit give the poles of
    the limb alone, linearised without the device (a different truth: 4.4 +- 16.6j against the
    coupled 3.8 +- 15.5j)."""
    result = _relaxed_wrist(device_compensation="full")
    condition = result.conditions[0]
    limb = condition.truth.reference("full")
    coupled = condition.truth.reference("none")
    assert _error(coupled, limb) > 0.05
    errors = [t.fits[0]["relative_error"] for t in condition.trials]
    assert max(errors) < MEASUREMENT_BOUND
    # the PHANToM's yaw inertia with its rotor: the 94.2 g apparent tip mass sideways at l1
    # (models/phantom_premium_1_5/README.md, computed there from J M^-1 J^T)
    assert result.device_q1_inertia_kgm2 == pytest.approx(0.0942 * 0.215**2, rel=2e-3)


def test_cocontraction_moves_the_second_pole_away_from_the_origin():
    """The seed's elbow, relaxed then fully co-contracted.

    For this model the second pole moves *away* from the origin, nearly parallel to the
    imaginary axis: co-contraction puts the muscles' series tendons (2 r^2 k = 14 N m/rad at
    the elbow beside the passive 1 N m/rad) in parallel with the joint, while their Hill
    damping sits behind the tendons and the slow velocity filter, hidden at these frequencies.
    So the natural frequency rises (stiffer) at a nearly unchanged real part ``-B / 2J`` (less
    damped). The seed reports its wrist's second pole moving *towards* the origin; MuJoCo's
    linearisation says which way this model goes, and the identification must follow it.
    """
    config = SysidConfig(limb="elbow", cocontraction=(0.0, 1.0), trials=3, window_s=(1.0,),
                         duration_s=1.0, pad_stiffness_n_m=None, device_friction_nm=0.0)
    summary = summarise(simulate_sysid(config))
    shift = summary["second_pole_shift"]
    truth_from = abs(complex(*shift["truth"]["from"]))
    truth_to = abs(complex(*shift["truth"]["to"]))
    assert truth_to > 3.0 * truth_from                    # the model's prediction
    assert abs(shift["truth"]["real_part_change_1_s"]) < 0.5
    window = shift["windows"][0]
    assert window["same_direction_as_truth"]
    assert window["modulus_to"] / window["modulus_from"] == pytest.approx(
        truth_to / truth_from, rel=0.1)
    assert window["modulus_to"] == pytest.approx(truth_to, rel=0.05)
    assert abs(window["real_to"] - window["real_from"]) < 0.6


def test_dominant_modes_picks_the_pair_that_shows():
    """A lightly damped pair, a fast real mode that barely shows and a slow mode the input
    cannot reach: the pair is picked, and ``ln(z) / h`` gives back the continuous poles."""
    pair = -2.0 + 15.0j
    a_c = scipy.linalg.block_diag([[pair.real, pair.imag], [-pair.imag, pair.real]],
                                  [[-500.0]], [[-0.1]])
    b_c = np.array([0.0, 1.0, 1e-3, 0.0])
    c = np.array([1.0, 0.0, 1.0, 1.0])
    h = 1e-3
    modes = dominant_modes(scipy.linalg.expm(a_c * h), b_c * h, c, h, horizon_s=1.0)
    got = np.array([complex(*p) for p in modes["dominant"]])
    np.testing.assert_allclose(sorted(got, key=lambda z: z.imag), [np.conj(pair), pair],
                               rtol=1e-9)
    assert modes["dominant_share"] > 0.99
    assert len(modes["eigenvalues_1_s"]) == 4


def test_cli_writes_its_folder(tmp_path, capsys):
    out = tmp_path / "sysid"
    args = ["run", "sysid", "--set", "trials=2", "--set", "cocontraction=0,1", "--set",
            "duration_s=1.0", "--set", "settle_s=0.5", "--out", str(out)]
    assert main(args) == 0
    assert str(out) in capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == [
        ".testbed-run", "config.toml", "pole_map.png", "recording.rrd", "summary.json",
        "trace.npz"]
    config = tomllib.loads((out / "config.toml").read_text())
    assert config["experiment"] == "sysid" and config["arx_sample_time_s"] == [0.002, 0.01]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["limb"] == "wrist"
    assert [c["cocontraction"] for c in summary["conditions"]] == [0.0, 1.0]
    for condition in summary["conditions"]:
        assert len(condition["truth_poles"]) == 2
        assert len(condition["trials"]) == 2
        for trial in condition["trials"]:
            assert [f["window"] for f in trial["fits"]] == [0.1, 1.0]
            for fit in trial["fits"]:
                assert len(fit["poles"]) == 2 and "K" in fit and "tau_s" in fit
        for window in condition["windows"]:
            for key in ("pole_1", "pole_2", "K", "tau_s", "agreement"):
                assert key in window
        # the 0.1 s fits may put a pole at z = 0 (s = -inf, null in JSON); the 1 s ones not
        assert condition["windows"][1]["pole_2"]["real"]["n"] == 2
    assert summary["coupling_residuals_max"]["weld_position_m"] < 1e-5
    assert (out / "pole_map.png").stat().st_size > 10_000
    trace = Trace.load(out / "trace.npz")
    assert trace.units["c1_t1_q1_encoder"] == "rad" and len(trace) == 1001
    q = trace["c0_t0_q1_encoder"] * 4096 * 13.3 / (2 * math.pi)
    np.testing.assert_allclose(q, np.round(q), atol=1e-6)          # whole encoder counts
    entities = read_recording(out / "recording.rrd")
    group = rr.escape_entity_path_part("u=0 q1")
    assert entities[f"traces/{group}/c0_t0_q1_encoder"] == 1001
    assert entities[f"traces/{group}/c0_t1_q1"] == 1001
    hand = rr.escape_entity_path_part("limb/hand")
    assert entities[f"scene/c0/{hand}"] == entities[f"scene/c1/{hand}"] == 31   # 1 s at 30 Hz
    assert entities["scene/c0/turret"] == 31                                 # the device too


@pytest.mark.parametrize("sets, fragment", [
    (["window_s=0.1,3"], "each window must be <= duration_s"),
    (["limb=knee"], "limb=knee: must be one of"),
    (["perturbation_std_nm=0.5"], "perturbation_std_nm=0.5: value must be in (0, 0.129]"),
    (["timestep_s=0.0003"], "must divide servo_period_s"),
    (["perturbation_std_nm=0.01,0.5"],
     "perturbation_std_nm=0.01,0.5: each value must be in (0, 0.129]"),
    (["perturbation_std_nm=0.01,0.01"],
     "perturbation_std_nm=0.01,0.01: 0.01 and 0.01 are the same value"),
    (["perturbation_std_nm=0,0.01"], "perturbation_std_nm=0,0.01: each value must be in"),
])
def test_bad_config_is_one_line_and_no_folder(cli_rejects, sets, fragment):
    err = cli_rejects("sysid", sets)
    assert fragment in err, err


# --- perturbation magnitude as a condition (the seed's finger, Regions 2 and 3) ---------------

MAGNITUDES = (0.002, 0.03)


@pytest.fixture(scope="module")
def two_magnitudes():
    """Relaxed and tensed wrist at two magnitudes, with the device's friction (0.01 N m)."""
    config = SysidConfig(limb="wrist", cocontraction=(0.0, 1.0), perturbation_std_nm=MAGNITUDES,
                         trials=3, window_s=(WINDOW_S,), duration_s=WINDOW_S)
    return simulate_sysid(config)


def test_magnitudes_are_conditions_sharing_the_level_truth(two_magnitudes):
    result = two_magnitudes
    assert [(c.level, c.perturbation_std_nm) for c in result.conditions] == [
        (0.0, 0.002), (0.0, 0.03), (1.0, 0.002), (1.0, 0.03)]
    for small, large in (result.conditions[:2], result.conditions[2:]):
        # one operating point and linearisation per level
        assert small.truth is large.truth
        np.testing.assert_array_equal(small.state, large.state)
        # paired design: the same steps, scaled (none reaches the stall torque)
        for a, b in zip(small.trials, large.trials, strict=True):
            assert a.seed == b.seed and a.saturated_steps == b.saturated_steps == 0
            np.testing.assert_allclose(b.torque_command_nm, 15.0 * a.torque_command_nm,
                                       rtol=1e-12, atol=0)
    summary = summarise(result)
    json.dumps(summary)
    assert summary["perturbation_std_nm"] == list(MAGNITUDES)
    assert [(c["cocontraction"], c["perturbation_std_nm"], c["label"])
            for c in summary["conditions"]] == [
        (0.0, 0.002, "u=0 std=0.002"), (0.0, 0.03, "u=0 std=0.03"),
        (1.0, 0.002, "u=1 std=0.002"), (1.0, 0.03, "u=1 std=0.03")]
    assert summary["second_pole_shift"]["from_cocontraction"] == 0.0
    by = summary["second_pole_shift_by_magnitude"]
    assert [b["perturbation_std_nm"] for b in by] == list(MAGNITUDES)
    assert by[0]["truth"] == summary["second_pole_shift"]["truth"]
    effect = summary["magnitude_effect"]
    assert [e["cocontraction"] for e in effect] == [0.0, 1.0]
    for e in effect:
        rows = e["windows"][0]["by_magnitude"]
        assert [r["perturbation_std_nm"] for r in rows] == list(MAGNITUDES)
        assert rows[1]["max_abs_q1_rad"] > 10 * rows[0]["max_abs_q1_rad"]


def test_friction_not_the_limb_makes_the_magnitude_effect(two_magnitudes):
    """Measured (module docstring of experiments.sysid.trials): with the device's Coulomb
    friction the small perturbation reads far more damping (relaxed: damping ratio 0.65 against
    0.24, the truth 0.24) and the tensed wrist looks stiffer at the larger one (x2.3 here, 3
    trials). Without the friction, fitting the unquantised q1, each trial reads the same
    stiffness at both magnitudes to within 1 %: the limb itself hardly changes."""
    effect = summarise(two_magnitudes)["magnitude_effect"]
    relaxed = effect[0]["windows"][0]
    small, large = relaxed["by_magnitude"]
    assert small["damping_ratio"] > 2 * large["damping_ratio"]
    assert small["relative_error"] > 0.2 and large["relative_error"] < 0.05
    assert effect[1]["windows"][0]["largest_over_smallest"]["stiffness"] > 1.5

    config = SysidConfig(limb="wrist", cocontraction=(0.0, 1.0), trials=3,
                         perturbation_std_nm=(0.002, 0.0075), window_s=(WINDOW_S,),
                         duration_s=WINDOW_S, device_friction_nm=0.0)
    result = simulate_sysid(config)
    for small, large in (result.conditions[:2], result.conditions[2:]):
        for a, b in zip(small.trials, large.trials, strict=True):
            k = [identify(t.time_s, t.torque_command_nm, t.q1_rad - t.q1_rad[0],
                          window_s=(0.0, WINDOW_S), sample_time_s=0.01).second_order.stiffness
                 for t in (a, b)]
            assert k[1] == pytest.approx(k[0], rel=0.012), (small.label, k)


def test_a_single_magnitude_is_as_before():
    scalar = SysidConfig(perturbation_std_nm=0.0075)
    assert scalar.perturbation_std_nm == (0.0075,) == SysidConfig().perturbation_std_nm
    assert scalar == SysidConfig(perturbation_std_nm=(0.0075,))
    result = _relaxed_wrist(trials=1)
    summary = summarise(result)
    assert "magnitude_effect" not in summary and "second_pole_shift_by_magnitude" not in summary
    assert summary["conditions"][0]["perturbation_std_nm"] == 0.0075
    assert "greybox" not in summary and "greybox" not in summary["conditions"][0]


def test_cli_runs_magnitude_conditions(tmp_path):
    out = tmp_path / "sysid"
    args = ["run", "sysid", "--set", "trials=2", "--set", "cocontraction=0",
            "--set", "perturbation_std_nm=0.002,0.03", "--set", "duration_s=1.0",
            "--set", "window_s=1.0", "--set", "settle_s=0.5", "--out", str(out)]
    assert main(args) == 0
    config = tomllib.loads((out / "config.toml").read_text())
    assert config["perturbation_std_nm"] == [0.002, 0.03]
    summary = json.loads((out / "summary.json").read_text())
    assert [c["label"] for c in summary["conditions"]] == ["u=0 std=0.002", "u=0 std=0.03"]
    assert (out / "pole_map.png").stat().st_size > 10_000
    trace = Trace.load(out / "trace.npz")
    np.testing.assert_allclose(trace["c1_t0_torque"], 15 * trace["c0_t0_torque"], rtol=1e-12)
    entities = read_recording(out / "recording.rrd")
    group = rr.escape_entity_path_part("u=0 std=0.03 q1")
    assert entities[f"traces/{group}/c1_t1_q1_encoder"] == 1001


def test_rk4_linearisation_is_mujocos_finite_difference_and_predicts_the_step():
    """``linearise`` differentiates RK4 steps itself (``mjd_transitionFD`` refuses RK4): on an
    implicitfast model its differences equal MuJoCo's, and on RK4 its A predicts a step."""
    import copy

    import mujoco

    from experiments.onset.config import OnsetConfig
    from experiments.scenes.operating_point import STATE, _transition_fd_rk4, linearise
    from experiments.scenes.phantom_loop_theory import operating_point
    from humanarm import HillMuscleCallbacks

    cfg = OnsetConfig(limb="wrist", integrator="implicitfast", timestep_s=5e-4)
    model = cfg.model()
    point = operating_point(cfg, model, 0.5)
    a_mj, b_mj = linearise(model, point.state, point.ctrl)
    smooth = copy.copy(model)
    smooth.dof_frictionloss[:] = 0.0
    data = mujoco.MjData(smooth)
    mujoco.mj_setState(smooth, data, point.state, STATE)
    data.ctrl[:] = point.ctrl
    a, b = np.zeros_like(a_mj), np.zeros_like(b_mj)
    with HillMuscleCallbacks():
        _transition_fd_rk4(smooth, data, a, b)
    np.testing.assert_allclose(a, a_mj, rtol=0, atol=1e-9 * np.max(np.abs(a_mj)))
    np.testing.assert_allclose(b, b_mj, rtol=0, atol=1e-9 * np.max(np.abs(b_mj)))

    cfg = OnsetConfig(limb="wrist", integrator="rk4", timestep_s=1e-3, device="ideal")
    model = cfg.model()
    point = operating_point(cfg, model, 0.5)
    a, _ = linearise(model, point.state, point.ctrl)
    data = mujoco.MjData(model)

    def step(dqvel):
        mujoco.mj_setState(model, data, point.state, STATE)
        data.ctrl[:] = point.ctrl
        data.qvel[:] += dqvel
        with HillMuscleCallbacks():
            mujoco.mj_step(model, data)
        return np.concatenate([data.qpos, data.qvel, data.act])

    dv = np.zeros(model.nv)
    dv[0] = 1e-4
    predicted = a[:, model.nv:2 * model.nv] @ dv
    actual = step(dv) - step(np.zeros(model.nv))
    np.testing.assert_allclose(actual, predicted, atol=1e-4 * np.max(np.abs(predicted)))
