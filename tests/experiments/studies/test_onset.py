"""``testbed run onset``: the co-contraction at which the servo loop on the PHANToM oscillates.

Tolerance sim vs theory (measured): with the defaults both bisections stop at a bracket of
width 1/160 < ``tolerance`` = 0.01 and land on the same bracket [0.575, 0.581]; the simulated
verdict resolves the spectral radius to about ``growth_rate_tolerance_per_s * T`` = 1e-6 (``T`` =
1 ms the servo period), and the radius changes by 2.9e-3 per unit of co-contraction
at the onset, so the verdict's own blur is ~0.0003 in level. The test allows ``tolerance``.
"""

import dataclasses
import json

import numpy as np
import pytest

from experiments.cli import main
from experiments.framework.rerun_log import read_recording
from experiments.framework.trace import Trace
from experiments.studies.onset import (
    OnsetConfig,
    closed_loop,
    operating_point,
    run_onset,
    spectral_radius,
    theory_at,
)

FAST = dict(points=6, duration_s=2.5, verdict_settle_s=0.8)


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("onset")
    config = OnsetConfig(**FAST)
    return config, run_onset(config, folder), folder


def test_theory_spectral_radius_crosses_one_between_the_bracket(default_run):
    config, summary, _ = default_run
    lo, hi = summary["theory"]["bracket"]
    assert hi - lo <= config.tolerance
    r_lo, r_hi = summary["theory"]["spectral_radius_bracket"]
    assert r_lo < 1.0 < r_hi
    model = config.model()
    assert theory_at(config, model, lo)["spectral_radius"] == pytest.approx(r_lo)
    assert lo <= summary["onset_theory"] <= hi


def test_simulated_onset_matches_theory(default_run):
    config, summary, _ = default_run
    assert summary["status"] == "ok" and summary["reason"] is None
    assert 0.0 < summary["onset_theory"] < 1.0
    assert abs(summary["onset_sim"] - summary["onset_theory"]) <= config.tolerance
    lo, hi = summary["simulation"]["bracket"]
    assert hi - lo <= config.tolerance


def test_relaxed_stable_tensed_oscillating(default_run):
    _, summary, _ = default_run
    relaxed, tensed = summary["points"][0], summary["points"][-1]
    assert relaxed["level"] == 0.0 and tensed["level"] == 1.0
    assert relaxed["status"] == "stable" and relaxed["spectral_radius"] < 1.0
    assert tensed["unstable"] and tensed["spectral_radius"] > 1.0
    # the oscillation is the loop's critical mode: the same frequency in both
    assert tensed["frequency_hz"] == pytest.approx(tensed["frequency_theory_hz"], rel=0.01)


def test_files_of_the_run(default_run):
    _, summary, folder = default_run
    trace = Trace.load(folder / "trace.npz")
    assert {"q1_below", "q1_above", "command_above"} <= set(trace.names)
    assert (summary["trace_runs"]["below"], summary["trace_runs"]["above"]) == tuple(
        summary["simulation"]["bracket"])
    assert (folder / "onset.png").stat().st_size > 0
    counts = read_recording(folder / "recording.rrd")
    assert counts["traces/q1/q1_above"] == len(trace)


def test_closed_loop_of_a_sampled_mass_spring():
    """The closed-loop map on a 1-DOF mass: stable for small K, unstable past the classic
    sampled-data limit (mass m, ZOH, d = 0, B = 0: any K > 0 is unstable without damping)."""
    h, m, b = 1e-4, 0.1, 0.5
    a = np.array([[1.0, h], [0.0, 1.0 - b * h / m]])
    bb = np.array([0.0, h / m])
    def rho(k):
        return max(abs(np.linalg.eigvals(closed_loop(a, bb, 0, substeps=10, gear=1.0,
                                                     stiffness=k, damping=0.0,
                                                     period_s=1e-3, delay_samples=0))))
    # Gil/Hulin: K_crit ~ 2 b / T = 1000 N/m at d = 0 (exact for m -> 0; here close)
    assert rho(500.0) < 1.0 < rho(1500.0)


def test_cli_writes_its_folder(tmp_path):
    out = tmp_path / "onset"
    args = ["run", "onset", "--set", "points=3", "--set", "duration_s=2", "--set",
            "verdict_settle_s=0.8", "--out", str(out)]
    assert main(args) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        ".testbed-run", "bode.png", "config.toml", "nyquist.png", "onset.png", "recording.rrd",
        "summary.json", "trace.npz"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and len(summary["points"]) == 3


def test_no_onset_reports_null_with_reason(tmp_path):
    config = OnsetConfig(stiffness_nm_rad=5.0, points=3, duration_s=2.0, verdict_settle_s=0.8)
    summary = run_onset(config, tmp_path)
    assert summary["onset_theory"] is None and summary["onset_sim"] is None
    assert summary["status"] == "no_onset"
    assert "stable up to co-contraction 1" in summary["reason"]
    assert summary["theory"]["reason"] == "linear theory: stable up to co-contraction 1"


def _critical_stiffness(config: OnsetConfig, level: float) -> float:
    """The spring's critical K (N m/rad) at ``level`` by bisection on the linear theory."""
    model = config.model()
    point = operating_point(config, model, level)
    lo, hi = 1.0, 1000.0
    while hi / lo > 1.0002:
        mid = (lo * hi) ** 0.5
        cfg = dataclasses.replace(config, stiffness_nm_rad=mid)
        lo, hi = (lo, mid) if spectral_radius(cfg, model, point)[0] > 1.0 else (mid, hi)
    return lo


def test_critical_stiffness_against_cocontraction_per_limb_and_coupling():
    """The theory behind the regression scenarios (README): through a weld co-contraction
    lowers every limb's critical K (its muscles damp negatively at the loop's frequency);
    behind the 200 N/m pad the finger's falls too, while the heavy elbow is ground whatever its
    muscles do (within 0.3 %), so it has no onset at any sane K."""
    def k(level, **kw):
        return _critical_stiffness(OnsetConfig(**kw), level)
    weld = dict(pad_stiffness_n_m=None)
    assert k(0.0, limb="wrist", **weld) > 1.5 * k(1.0, limb="wrist", **weld)
    assert k(0.0, limb="finger", **weld) > 1.1 * k(1.0, limb="finger", **weld)
    assert k(0.0, limb="elbow", **weld) > 1.4 * k(0.2, limb="elbow", **weld)
    assert k(0.0, limb="finger") > 1.3 * k(1.0, limb="finger")
    relaxed, tensed = k(0.0, limb="elbow"), k(1.0, limb="elbow")
    assert tensed == pytest.approx(relaxed, rel=3e-3)


def _theory_onset(config: OnsetConfig, tol: float = 2e-3) -> float:
    """The level where the linear theory's spectral radius crosses 1 (bisection)."""
    model = config.model()
    lo, hi = 0.0, 1.0
    assert spectral_radius(config, model, operating_point(config, model, lo))[0] < 1.0
    assert spectral_radius(config, model, operating_point(config, model, hi))[0] > 1.0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        unstable = spectral_radius(config, model, operating_point(config, model, mid))[0] > 1
        lo, hi = (lo, mid) if unstable else (mid, hi)
    return 0.5 * (lo + hi)


def test_default_physics_step_is_converged_for_the_onset():
    """The onset's default (RK4 at 1 ms) gives the onset of RK4 at 0.25 ms. A first-order
    integrator does not: implicitfast at 0.25 ms puts it 0.1 higher (its numerical damping,
    about w^2 h / 2 = 0.7 1/s at 12 Hz, outweighs the loop's margin), and at 0.5 ms, the
    scene's own default step, it hides the onset altogether (measured: 0.681 at 0.25 ms, 0.616
    at 0.125 ms, 0.595 at 0.0625 ms, converging at first order to RK4's 0.577)."""
    default = OnsetConfig()
    assert (default.integrator, default.timestep_s) == ("rk4", 1e-3)
    onset = _theory_onset(default)
    assert onset == pytest.approx(_theory_onset(dataclasses.replace(default, timestep_s=2.5e-4)),
                                  abs=4e-3)
    first_order = dataclasses.replace(default, integrator="implicitfast", timestep_s=2.5e-4)
    assert _theory_onset(first_order) > onset + 0.05


def test_open_loop_closes_into_the_sampled_loop_and_figures_are_written(default_run):
    """``1 / (1 + L)`` of :func:`open_loop` has the poles of :func:`closed_loop`, so its
    Nyquist curve is the one of the loop the theory's spectral radius describes."""
    import control

    from experiments.studies.onset import open_loop

    config, summary, folder = default_run
    model = config.model()
    for level in summary["theory"]["bracket"]:
        point = operating_point(config, model, level)
        poles = control.feedback(open_loop(config, model, point), 1).poles()
        rho, _ = spectral_radius(config, model, point)
        assert np.max(np.abs(poles)) == pytest.approx(rho, abs=1e-7)
    assert (folder / "bode.png").is_file() and (folder / "nyquist.png").is_file()


# --- a user's controller --------------------------------------------------------------------

_QUICK = dict(points=3, duration_s=2.0, verdict_settle_s=0.6, settle_s=0.3)


def test_user_law_equal_to_the_builtin_spring_reproduces_its_points():
    """The example's PD (no filter, no damping) with k = K / gear on the encoder zeroed at the
    operating point is the built-in spring anchored there: at co-contraction 0, 0.5 and 1 (two
    stable, one oscillating, the onset lying near 0.58) the theory's spectral radius is the
    same to rounding and so is the simulated verdict, on the compiled route."""
    from experiments.studies.onset import _point_job, loop_gains
    from phantom import coupling

    builtin = OnsetConfig(**_QUICK)
    gear = coupling.CoupledLayout.from_model(builtin.model()).yaw_gear
    user = dataclasses.replace(builtin, controller="examples.own_controller:FilteredPD",
                               controller_params=(("stiffness", builtin.stiffness_nm_rad
                                                   / gear),))
    gains = loop_gains(user, user.model())
    assert gains["linearised"] and not gains["stateful"]
    np.testing.assert_allclose(gains["stiffness_nm_rad"], builtin.stiffness_nm_rad, rtol=1e-12)
    assert abs(gains["damping_nms_rad"]) < 1e-12
    verdicts = []
    for level in (0.0, 0.5, 1.0):
        (a, _), (b, _) = _point_job((builtin, level)), _point_job((user, level))
        np.testing.assert_allclose(b["spectral_radius"], a["spectral_radius"], rtol=1e-12)
        assert (a["status"], a["unstable"]) == (b["status"], b["unstable"])
        assert b["route"] == a["route"] == "compiled"
        np.testing.assert_allclose(b["amplitude_end_rad"], a["amplitude_end_rad"], rtol=1e-6)
        verdicts.append(a["unstable"])
    assert verdicts == [False, False, True]


def test_python_controller_reports_both_real_time_factors():
    """A plain Python controller runs through ServoLoop; the summary gives its real-time
    factor and the compiled built-in spring's, measured back to back on the same scene."""
    from experiments.studies.onset import TIMING_DURATION_S, controller_summary, simulate_level

    config = OnsetConfig(**{**_QUICK, "duration_s": 0.4, "verdict_settle_s": 0.1},
                         controller="examples.own_controller:PythonPD",
                         controller_params=(("stiffness", 1.0), ("damping", 0.01)))
    model = config.model()
    run = simulate_level(config, model, 0.0)
    assert run["route"] == "python" and run["real_time_factor"] > 0
    summary = controller_summary(config, model, [run])
    timing = summary["timing"]
    assert (summary["route"], timing["route"], timing["builtin_spring_route"]) == (
        "python", "python", "compiled")
    assert timing["duration_s"] == min(TIMING_DURATION_S, config.duration_s)
    assert timing["real_time_factor"] > 0 and timing["builtin_spring_real_time_factor"] > 0
    np.testing.assert_allclose([summary["stiffness_nm_rad"], summary["damping_nms_rad"]],
                               [13.3, 0.133], rtol=1e-9)
    assert summary["arguments"] == {"stiffness": 1.0, "damping": 0.01}


def test_passivity_controller_by_name_keeps_a_buzzing_wall_stable():
    """The Hannaford-Ryu passivity controller on the PHANToM, named as on the command line:
    at co-contraction 1 with one sample of delay, the wall of K = 48 N m/rad (13.3 x 3.609 in
    motor units) on the encoder zeroed at the operating point grows (measured +0.29 1/s); the
    same wall inside the passivity controller (``phantom.controllers:PassiveWall``, the same
    arguments and the observer's from TOML values) decays (measured -1.57 1/s). Both on the
    compiled route; the linearisation calls the PO/PC stateful."""
    from experiments.framework.config import build_config
    from experiments.studies.onset import loop_gains, simulate_level

    k = ["controller.stiffness=3.609", "delay_samples=1", "duration_s=3"]
    wall = build_config(OnsetConfig, sets=["controller=phantom.controllers:VirtualWall", *k])
    passive = build_config(OnsetConfig, sets=[
        "controller=phantom.controllers:PassiveWall", *k, "controller.max_damping=inf",
        'controller.observer="held_force"'])
    assert dict(passive.controller_params) == {"stiffness": 3.609, "max_damping": float("inf"),
                                               "observer": "held_force"}
    model = wall.model()
    point = operating_point(wall, model, 1.0)
    plain, guarded = (simulate_level(c, model, 1.0, point) for c in (wall, passive))
    assert plain["route"] == guarded["route"] == "compiled"
    assert plain["unstable"] and plain["growth_rate_per_s"] > 0.1
    assert guarded["status"] == "stable" and guarded["growth_rate_per_s"] < -0.5
    assert guarded["amplitude_end_rad"] < 0.2 * plain["amplitude_end_rad"]
    assert loop_gains(passive, model)["stateful"] and not loop_gains(wall, model)["stateful"]
