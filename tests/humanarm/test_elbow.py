"""The elbow experiment in MuJoCo against independent references.

References: the scipy ``solve_ivp`` solution of the same equations (experiments.references.elbow),
cross-checked between integrators; python-control's linear response for the relaxed elbow;
and the convergence order of each MuJoCo integrator.
"""

import control
import numpy as np
import pytest

from experiments.elbow_cocontraction.config import ElbowCocontractionConfig
from experiments.references.elbow import elbow_reference
from experiments.scenes.elbow_protocol import analyse_phases, simulate_elbow

SHORT = dict(cocontraction=(0.0, 0.5, 1.0), phase_duration_s=3.0, ramp_period_s=3.0,
             settle_s=1.0)


def _angle_error(cfg, rtol=1e-10, method="DOP853"):
    run = simulate_elbow(cfg)
    assert run.status == "ok", run.cause
    ref = elbow_reference(cfg.preset(), cfg.protocol(), rtol=rtol, method=method)
    t = run.trace.time_s
    return np.max(np.abs(run.trace["angle"] - ref(t)[:, 0])), run, ref


def test_rk4_linear_tendon_matches_reference():
    cfg = ElbowCocontractionConfig(**SHORT).resolved()
    err, run, ref = _angle_error(cfg)
    # RK4 at 1 ms: measured 6e-7 rad over the seed's 18 s. Its local error is O(h^5) and the
    # midpoint-sampled torque ramp adds an O(h^2) hold error of order J^-1 dT/dt h^2 / 8 per
    # corner, 3e-6 rad of impulse at most: 5e-6 rad bounds both with margin.
    assert err < 5e-6
    y = ref(run.trace.time_s)
    np.testing.assert_allclose(run.trace["angular_velocity"], y[:, 1], atol=5e-5)
    # Muscle forces reach 4.5 kN; 1e-4 relative.
    force_ref = run.trace["flexor_force"]
    assert np.max(np.abs(force_ref)) > 1000
    w1, w2, a = y[:, 2], y[:, 3], y[:, 4]
    from humanarm.muscle_law import muscle_force
    g, p = cfg.preset().muscle.gainprm(), cfg.preset().muscle.dynprm()
    f_ref = np.array([muscle_force(g, p, *s) for s in zip(w1, w2, a, strict=True)])
    assert np.max(np.abs(force_ref - f_ref)) < 1e-4 * np.max(f_ref)


def test_reference_radau_agrees_with_dop853_on_linear_tendon():
    cfg = ElbowCocontractionConfig(**SHORT).resolved()
    t = np.linspace(0, cfg.protocol().duration_s, 901)
    radau = elbow_reference(cfg.preset(), cfg.protocol(), method="Radau")(t)
    dop = elbow_reference(cfg.preset(), cfg.protocol(), method="DOP853")(t)
    assert np.max(np.abs(radau[:, 0] - dop[:, 0])) < 1e-8


def test_reference_lsoda_agrees_with_dop853_on_quartic_tendon():
    cfg = ElbowCocontractionConfig(tendon="quartic", **SHORT).resolved()
    t = np.linspace(0, cfg.protocol().duration_s, 901)
    lsoda = elbow_reference(cfg.preset(), cfg.protocol(), method="LSODA")(t)
    dop = elbow_reference(cfg.preset(), cfg.protocol(), method="DOP853")(t)
    assert np.max(np.abs(lsoda[:, 0] - dop[:, 0])) < 1e-6


def test_rk4_quartic_tendon_matches_reference():
    cfg = ElbowCocontractionConfig(tendon="quartic", timestep_s=5e-4, **SHORT).resolved()
    err, _, _ = _angle_error(cfg)
    # The quartic tendon's stretch (F/k)^(1/4) has an infinite slope at zero force, so RK4
    # converges only about first order where activation leaves zero; measured 6.4e-4 rad at
    # 0.5 ms over this 9 s protocol.
    assert err < 1e-3


@pytest.mark.parametrize("integrator, act_update, order_low, order_high", [
    ("euler", "explicit", 0.8, 1.3),
    ("euler", "exact", 0.8, 1.3),
    ("rk4", "explicit", 1.8, 5.0),
])
def test_convergence_order(integrator, act_update, order_low, order_high):
    errors = []
    for h in (2e-3, 1e-3):
        cfg = ElbowCocontractionConfig(integrator=integrator, act_update=act_update,
                                       timestep_s=h, **SHORT).resolved()
        errors.append(_angle_error(cfg)[0])
    order = np.log2(errors[0] / errors[1])
    assert order_low < order < order_high, (errors, order)


def test_relaxed_elbow_matches_linear_theory():
    """With no co-contraction the muscles carry no force: a linear J, BP, KP joint."""
    cfg = ElbowCocontractionConfig(cocontraction=(0.0,), phase_duration_s=6.0, settle_s=1.0)
    run = simulate_elbow(cfg)
    assert np.all(run.trace["flexor_force"] == 0.0)
    plant = control.tf([1.0], [cfg.inertia_kg_m2, cfg.damping_nms_rad, cfg.stiffness_nm_rad])
    t = run.trace.time_s
    resp = control.forced_response(plant, T=t, U=cfg.protocol().torque(t))
    assert np.max(np.abs(resp.outputs - run.trace["angle"])) < 1e-5


def test_seed_high_frequency_oscillation_is_produced_by_coarse_euler():
    """The seed's Fig 3: high-frequency oscillation at high co-contraction (linear tendon).

    The linearised physics is stable in every phase; explicit Euler's stability limit is 12.6 ms
    at u=0.5 and 6.6 ms at u=1, so Euler at 10 ms oscillates at the Nyquist frequency (sign
    flipping every step) in the last phase only, and the converged solution never does.
    """
    coarse = ElbowCocontractionConfig(integrator="euler", timestep_s=0.01,
                                      sample_rate_hz=100.0).resolved()
    run = simulate_elbow(coarse)
    phases = analyse_phases(coarse, run.trace, run.diverged_at_s)
    assert run.status == "ok"
    assert [p["verdict"] for p in phases[:2]] == ["stable", "stable"]
    assert phases[2]["verdict"] in ("limit_cycle", "diverged")
    assert phases[2]["limit_cycle"]["flexor_force"]["frequency_hz"] > 40
    limits = [p["linear_stability"]["euler_max_timestep_s"] for p in phases]
    assert all(p["linear_stability"]["stable"] for p in phases)
    assert limits[1] > 0.01 > limits[2]
    fine = ElbowCocontractionConfig().resolved()
    run = simulate_elbow(fine)
    assert [p["verdict"] for p in analyse_phases(fine, run.trace)] == ["stable"] * 3


def test_quartic_tendon_is_physically_unstable_at_full_cocontraction():
    """With the quartic tendon (k matched at 5 kN) the u=1 equilibrium has an unstable 4 Hz
    mode: the growing oscillation is physics, and RK4 at 1 ms shows it."""
    cfg = ElbowCocontractionConfig(tendon="quartic").resolved()
    run = simulate_elbow(cfg)
    phases = analyse_phases(cfg, run.trace)
    ls = phases[2]["linear_stability"]
    assert not ls["stable"] and 3.5 < ls["oscillatory_mode_hz"] < 4.5
    assert phases[2]["verdict"] == "diverged"
    sim_hz = phases[2]["limit_cycle"]["angle"]["frequency_hz"]
    assert abs(sim_hz - ls["oscillatory_mode_hz"]) < 0.15 * ls["oscillatory_mode_hz"]
    assert phases[0]["verdict"] == "stable"
    # Phase 2 (u = 0.5): its 3.1 Hz mode has rate -0.14 1/s linearised at zero torque, but the
    # rate-fitting detector measures the ramp-driven ringing over 8-10.5 s growing at
    # +0.077 +- 0.009 1/s (the quartic tendon's stiffness moves with the ramp's load), which the
    # old quarter-range rule called stable. Not settled: only the mode it judges is checked.
    mid = phases[1]
    mode_hz = abs(mid["linear_stability"]["eigenvalues_1_s"][1][1]) / (2 * np.pi)
    angle = mid["limit_cycle"]["angle"]
    assert abs(angle["frequency_hz"] - mode_hz) < 0.1 * mode_hz, angle["cause"]


def test_stiffness_rises_with_cocontraction():
    cfg = ElbowCocontractionConfig().resolved()
    run = simulate_elbow(cfg)
    phases = analyse_phases(cfg, run.trace)
    k = [p["effective_stiffness_nm_rad"] for p in phases]
    peaks = [p["peak_excursion_rad"] for p in phases]
    assert k[0] < k[1] < k[2]
    assert peaks[0] > peaks[1] > peaks[2]
    # Relaxed: the passive joint (KP = 1 N m/rad) seen through its damping lag.
    assert 0.5 < k[0] < 1.0
    # Co-contracted: bounded by the two tendons in series with nothing, 2 r^2 Ke + KP = 15.
    assert k[2] < 2 * cfg.moment_arm_m**2 * cfg.linear_tendon_k + cfg.stiffness_nm_rad


def test_linearised_quartic_tendon_equals_linear_tendon_of_its_tangent_stiffness():
    """At an operating point the tendon law enters only through its tangent stiffness."""
    from experiments.references.elbow_linear import linear_stability
    from humanarm.tendon import tendon_stiffness

    quartic = ElbowCocontractionConfig(tendon="quartic").resolved()
    k_tangent = tendon_stiffness(quartic.muscle_strength_n, "quartic", quartic.tendon_k)
    assert k_tangent == pytest.approx(4 * quartic.linear_tendon_k)
    linear = ElbowCocontractionConfig(linear_tendon_k=k_tangent).resolved()
    a = np.array(linear_stability(quartic.preset(), 1.0)["eigenvalues_1_s"])
    b = np.array(linear_stability(linear.preset(), 1.0)["eigenvalues_1_s"])
    np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-4)


@pytest.mark.parametrize("timestep_s", [0.008, 0.009])
def test_euler_coarse_steps_ramp_response_is_no_divergence(timestep_s):
    """The seed's elbow (linear tendon) under Euler at 8 and 9 ms, full co-contraction: the
    torque ramp's corner at 16.5 s used to leak backwards through the zero-phase 1 Hz
    high-pass into the 14-16.5 s piece, which the old detector called a growing 1.65 Hz
    oscillation ("diverged"). The high-pass is causal now and the rate a fit over the piece:
    the angle is not diverging in any piece (the joint's own 2.25 Hz mode decays at 1.9 1/s,
    eigenvalues of :func:`experiments.references.elbow_linear.linear_stability`). At 9 ms the muscle
    forces do blow up at the Nyquist frequency (55.6 Hz) from about 17.3 s: explicit Euler is
    past its linear stability bound there (6.6 ms), so that phase stays diverged, from the
    forces."""
    cfg = ElbowCocontractionConfig(integrator="euler", timestep_s=timestep_s).resolved()
    run = simulate_elbow(cfg)
    assert run.status == "ok", run.cause
    last = analyse_phases(cfg, run.trace, run.diverged_at_s)[-1]
    assert last["linear_stability"]["oscillatory_mode_hz"] == pytest.approx(2.25, abs=0.01)
    angle = last["limit_cycle"]["angle"]
    assert angle["status"] != "diverged", angle["cause"]
    if timestep_s == 0.008:
        assert last["verdict"] == "stable"
    else:
        assert last["linear_stability"]["euler_max_timestep_s"] < timestep_s
        force = last["limit_cycle"]["flexor_force"]
        assert last["verdict"] == force["status"] == "diverged", force["cause"]
        assert force["frequency_hz"] > 0.95 * 0.5 / timestep_s
        assert force["growth_rate_per_s"] > 0.5
