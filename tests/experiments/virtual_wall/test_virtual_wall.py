"""The virtual-wall experiment: MuJoCo onset against the exact sampled-data theory.

With friction and quantisation off the simulated loop is the theory's, so the stiffness at
which MuJoCo starts a sustained oscillation must match the spectral-radius bisection within
2 % (it does within the search's resolution, 0.1-0.25 %), across delays, with and without a
limb, and the pad's non-monotonic dependence on the limb's stiffness must show in both.
"""

import json
import tomllib

import mujoco
import numpy as np
import pytest

from experiments.analysis.sampled_theory import critical_stiffness
from experiments.cli import main
from experiments.framework.recording import read_recording
from experiments.framework.trace import Trace
from experiments.scenes.device_1dof import device_1dof_spec
from experiments.scenes.wall_1dof import search_critical_stiffness, simulate_wall
from experiments.scenes.wall_1dof_config import SHORT_NAMES
from experiments.virtual_wall.config import VirtualWallConfig
from experiments.virtual_wall.run import limb_sweep

#: Short runs: the verdict resolves the growth of the critical mode well enough for 2 %.
FAST = dict(duration_s=1.5, settle_s=0.3, search_tolerance=0.005)
FAST_SET = [f"--set={k}={v}" for k, v in FAST.items()]


def test_model_variants_compile_with_their_parameters():
    pad = device_1dof_spec(coupling="pad", pad_stiffness_n_m=1234.0, limb_damping_ns_m=3.0,
                           push_n=0.7, friction_n=0.02).compile()
    assert pad.nq == 2 and pad.jnt_stiffness[pad.joint("pad").id] == 1234.0
    assert pad.tendon_damping[pad.tendon("limb").id] == 3.0
    assert pad.actuator("push").biasprm[0] == 0.7
    assert pad.dof_frictionloss[0] == 0.02
    rigid = device_1dof_spec(coupling="rigid", limb_mass_kg=0.3).compile()
    assert rigid.nq == 1 and rigid.body("limb").mass[0] == 0.3
    none = device_1dof_spec(coupling="none").compile()
    assert none.nq == 1 and none.actuator("push").trnid[0] == none.joint("device").id
    scene = device_1dof_spec(scene=True, integrator="euler", timestep_s=1e-4).compile()
    assert scene.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert scene.opt.timestep == 1e-4


def test_push_and_limb_springs_act_as_modelled():
    """A constant 1 N push held by the limb's spring alone (no motor): x_limb = F / k_l."""
    model = device_1dof_spec(coupling="pad", limb_stiffness_n_m=500.0).compile()
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=50000)  # 10 s, damped
    limb = data.qpos[0] + data.qpos[1]
    assert limb == pytest.approx(1.0 / 500.0, rel=1e-6)


CASES = {
    "none-d0": dict(coupling="none", delay_samples=0),
    "none-d1": dict(coupling="none", delay_samples=1),
    "none-d2": dict(coupling="none", delay_samples=2),
    "none-d1-B": dict(coupling="none", delay_samples=1, wall_damping_ns_m=0.3),
    "rigid-d1": dict(coupling="rigid", delay_samples=1),
    "pad-d0": dict(coupling="pad", delay_samples=0),
    "pad-d2": dict(coupling="pad", delay_samples=2),
}


@pytest.mark.parametrize("case", CASES)
def test_simulated_onset_matches_theory_within_2_percent(case):
    config = VirtualWallConfig(**CASES[case], **FAST)
    k_theory = critical_stiffness(config.loop()).stiffness_n_m
    search = search_critical_stiffness(config, k_theory)
    assert search["k_crit_sim"] == pytest.approx(k_theory, rel=0.02)
    lo, hi = search["bracket"]
    assert hi / lo - 1 <= config.search_tolerance


def test_verdicts_on_either_side_of_the_critical_stiffness():
    config = VirtualWallConfig(coupling="none", **FAST)
    k = critical_stiffness(config.loop()).stiffness_n_m
    assert simulate_wall(config, 0.97 * k, 1.5).verdict.status == "stable"
    assert simulate_wall(config, 1.03 * k, 1.5).unstable
    # far above: the oscillation grows until the device leaves the wall and bounces: bounded
    run = simulate_wall(config, 1.5 * k, 8.0, window=(5.0, 7.99),
                        rate_tolerance_per_s=0.05)
    assert run.verdict.status == "limit_cycle"
    assert run.record.position[:, 0].min() < 0.0 < run.record.position[:, 0].max()


def test_pad_non_monotonic_dependence_in_theory_and_simulation():
    config = VirtualWallConfig(coupling="pad", limb_stiffness_sweep_n_m=(100.0, 3000.0, 1e5),
                               workers=2, **FAST)
    sweep = limb_sweep(config, progress=False)
    theory = [p["k_crit_theory"] for p in sweep["points"]]
    sim = [p["k_crit_sim"] for p in sweep["points"]]
    assert theory[1] > theory[0] > theory[2]
    assert sim[1] > sim[0] > sim[2]
    assert sweep["nonmonotonic_theory"] and sweep["nonmonotonic_sim"]
    assert sweep["max_relative_error"] < 0.02
    assert theory[2] == pytest.approx(sweep["stiff_limb_limit_n_m"], rel=0.03)


def test_passivity_controller_stabilises_an_unstable_wall():
    base = VirtualWallConfig(coupling="none", delay_samples=1, **FAST)
    k = 1.5 * critical_stiffness(base.loop()).stiffness_n_m
    window = dict(window=(3.0, 3.99), rate_tolerance_per_s=0.1)
    assert simulate_wall(base, k, 4.0, **window).verdict.status == "limit_cycle"
    guarded = VirtualWallConfig(coupling="none", delay_samples=1, passivity_control=True, **FAST)
    run = simulate_wall(guarded, k, 4.0, **window)
    assert run.verdict.status == "stable"
    assert np.max(np.abs(run.record.applied[:, 0])) < guarded.force_limit_n


def test_issue_names_are_aliases():
    config = VirtualWallConfig(device_mass=0.2, pad_stiffness=3000.0, period=5e-4,
                               timestep_s=1e-4)
    resolved = config.resolved()
    assert resolved.device_mass_kg == 0.2 and resolved.pad_stiffness_n_m == 3000.0
    assert resolved.period_s == 5e-4
    assert all(getattr(resolved, alias) is None for alias in SHORT_NAMES)
    with pytest.raises(ValueError, match="given twice"):
        VirtualWallConfig(device_mass=0.2, device_mass_kg=0.3)


@pytest.mark.parametrize("args, fragment", [
    (["--set", "timestep_s=3e-4"], "must divide the servo period"),
    (["--set", "coupling=glue"], "coupling=glue: must be one of none, rigid, pad"),
    (["--set", "delay_samples=1.5"], "delay_samples=1.5: must be an integer"),
    (["--set", "device_mass=0"], "device_mass=0: value must be in (0, inf)"),
])
def test_bad_input_is_one_line_and_no_folder(tmp_path, capsys, args, fragment):
    out = tmp_path / "run"
    assert main(["run", "virtual-wall", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and fragment in err, err
    assert not out.exists()


def test_cli_run_writes_its_folder(tmp_path):
    out = tmp_path / "wall"
    args = ["run", "virtual-wall", *FAST_SET, "--set", "coupling=none", "--set",
            "delay_samples=1", "--set", "device_damping=0.8", "--set", "limit_cycle_duration_s=4",
            "--set", "wall_stiffness_n_m=300", "--out", str(out)]
    assert main(args) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        ".testbed-run", "bode.png", "config.toml", "nyquist.png", "recording.rrd", "summary.json",
        "trace.npz", "virtual_wall.png"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["linear_limit_agrees"] is True
    assert summary["k_crit_sim"] == pytest.approx(summary["k_crit_theory"], rel=0.02)
    assert summary["ratio"] == pytest.approx(summary["k_crit_sim"] / summary["k_crit_theory"])
    assert summary["bounds"]["passivity_conservative"] is True
    assert summary["bounds"]["passivity_n_m"] < summary["k_crit_theory"]
    assert summary["below"]["status"] == "stable"
    assert summary["limit_cycle"]["status"] in ("limit_cycle", "diverged")
    assert summary["at_wall_stiffness"]["spectral_radius_theory"] < 1.0
    config = tomllib.loads((out / "config.toml").read_text())
    assert config["device_damping_ns_m"] == 0.8 and "device_damping" not in config
    trace = Trace.load(out / "trace.npz")
    assert {"position_below", "position_above", "force_above"} <= set(trace.names)
    counts = read_recording(out / "recording.rrd")
    assert counts["traces/position/position_above"] == len(trace)
    assert counts["world/device"] > 0


@pytest.mark.slow
def test_cli_default_run_with_sweep(tmp_path):
    out = tmp_path / "wall"
    assert main(["run", "virtual-wall", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert abs(summary["relative_error"]) < 0.02
    sweep = summary["sweep"]
    assert sweep["nonmonotonic_theory"] and sweep["nonmonotonic_sim"]
    assert sweep["max_relative_error"] < 0.02


@pytest.mark.slow
@pytest.mark.parametrize("integrator", ["euler", "implicitfast"])
def test_velocity_first_integrators_shift_the_onset_by_h_over_T(integrator):
    """An integrator artefact: the position leads by h/2, so k_crit -> k_crit / (1 - h/T)."""
    for h in (2e-4, 1e-4):
        config = VirtualWallConfig(coupling="none", integrator=integrator, timestep_s=h,
                                   search_bracket=1.5, **FAST)
        k_theory = critical_stiffness(config.loop()).stiffness_n_m
        k_sim = search_critical_stiffness(config, k_theory)["k_crit_sim"]
        assert k_sim == pytest.approx(k_theory / (1 - h / config.period_s), rel=0.01)


def test_open_loop_passes_through_minus_one_at_the_critical_stiffness():
    """Nyquist: ``1 + L(e^{j w T}) = 0`` at ``k_crit`` and its frequency, not 10 % away."""
    import control

    from experiments.analysis.sampled_theory import critical_stiffness, spectral_radius
    from experiments.virtual_wall.theory import open_loop

    config = VirtualWallConfig(delay_samples=1).resolved()
    crit = critical_stiffness(config.loop())
    z = np.exp(2j * np.pi * crit.frequency_hz * config.period_s)
    for factor, near_zero in ((1.0, True), (0.9, False), (1.1, False)):
        loop = open_loop(config, factor * crit.stiffness_n_m)
        assert (abs(1 + loop(z)) < 1e-6) == near_zero, factor
        poles = control.feedback(loop, 1).poles()
        assert np.max(np.abs(poles)) == pytest.approx(
            spectral_radius(config.loop(), factor * crit.stiffness_n_m), abs=1e-9)
