"""The seed map's sampled points along the reference trajectory, and the judged verdicts.

Each explanation of a disagreement between the map (linearised at the isometric equilibrium)
and the simulation is held at its edge: a point where the equilibrium and the trajectory part,
either side of where the simulation starts to show the instability; RK4's non-oscillating
growth into a state bounded by the force-velocity law, either side of its onset; and a
frequency sweep that the detector's fit reads as growth. Independent references: scipy's
``solve_ivp`` reference of the same equations, the closed form of the fast real mode
``-a (1 + a u F_max f'(v) / k_t)`` with the Hill slope ``f'(v) = (1 + af) Bh / (Bh - v)^2``,
and synthetic chirps of known envelope.
"""

from __future__ import annotations

import numpy as np
import pytest

from experiments.references.elbow_linear import elbow_jacobian
from experiments.scenes.elbow_protocol import analyse_phases, simulate_elbow
from experiments.seed_map.config import SeedMapConfig
from experiments.seed_map.steps import rk4_map, spectral_radius
from experiments.seed_map.trajectory import (
    extrema_rate,
    frozen_jacobian,
    judge_phases,
    largest_growth,
    sample_config,
    trajectory_theory,
)

CONFIG = SeedMapConfig()


def _simulated(strength, cutoff, integrator, tendon="linear", k=128.0):
    theory = trajectory_theory(CONFIG, strength, tendon, k, cutoff)
    cfg = sample_config(CONFIG, strength, tendon, k, cutoff, integrator, 0.01)
    run = simulate_elbow(cfg)
    return theory, cfg, run, analyse_phases(cfg, run.trace, run.diverged_at_s)


def _run(strength, cutoff, integrator, tendon="linear", k=128.0):
    theory, cfg, run, phases = _simulated(strength, cutoff, integrator, tendon, k)
    return theory, phases, judge_phases(CONFIG, cfg, run.trace, phases, theory["reference"])


def test_departure_threshold_is_held_at_its_edge():
    """The bounded RK4 state at 1100 N, 10 rad/s: judged departed just below its departure,
    stable just above it; a stable run (Euler at 1500 N, 5 rad/s) departs by under 1 %."""
    from dataclasses import replace

    theory, cfg, run, phases = _simulated(1100.0, 10.0, "rk4")
    d = judge_phases(CONFIG, cfg, run.trace, phases, theory["reference"])[2]["force_departure"]
    for factor, verdict in ((0.99, "departed"), (1.01, "stable")):
        config = replace(CONFIG, departure_max=factor * d)
        assert judge_phases(config, cfg, run.trace, phases,
                            theory["reference"])[2]["verdict"] == verdict
    _, _, judged = _run(1500.0, 5.0, "euler")
    assert max(j["force_departure"] for j in judged if j["force_departure"] is not None) < 0.01


def test_the_phase_never_reaches_the_equilibrium_so_its_fast_mode_is_slower():
    """5 kN, 5 rad/s, u = 1: both muscles still shorten through the window, where the Hill
    slope is lower; the fast mode follows the closed form at the trajectory's velocity, and
    RK4 at 10 ms (1.41 per step at the equilibrium) is inside its region all along."""
    preset = CONFIG.preset(5000.0, "linear", 128.0, 5.0)
    m = preset.muscle
    theory = trajectory_theory(CONFIG, 5000.0, "linear", 128.0, 5.0)
    full = theory["phases"][2]
    assert full["velocity_m_s"][1] < -0.06          # shortening throughout the window
    ref = theory["reference"](np.arange(14.0, 18.0, 0.5))
    pole = m.dynprm()[0]
    bh = m.vmax_m_s * m.hill_af
    for y in ref:
        v = pole * (y[2] - y[3])
        slope = (1 + m.hill_af) * bh / (bh - v) ** 2
        closed = -pole * (1 + pole * m.max_force_n * slope / m.tendon_k)
        assert full["fast_real_1_s"][0] * 1.05 < closed < full["fast_real_1_s"][1] * 0.95
    jac = elbow_jacobian(preset, 1.0)
    assert spectral_radius(rk4_map(jac, 0.01), 0.01)[0] == pytest.approx(1.410, abs=1e-3)
    assert full["rk4_rho"][1] < 1 and full["predicted_rk4"] == "stable"


@pytest.mark.parametrize("strength, shows", [(4050.0, False), (4100.0, True)])
def test_euler_artefact_shows_where_the_trajectory_amplifies_enough(strength, shows):
    """Linear tendon, Euler at 10 ms, 5 rad/s: the equilibrium is beyond Euler's disc above
    3232 N, the trajectory's states only late in the phase; the simulated cycle appears where
    the steps' amplification over that stretch passes ``min_growth`` (e^17.2), not before."""
    preset = CONFIG.preset(strength, "linear", 128.0, 5.0)
    from experiments.seed_map.run import euler_limit

    assert euler_limit(preset, 1.0) < 0.01                     # the map: unstable
    theory, _, judged = _run(strength, 5.0, "euler")
    full = theory["phases"][2]
    assert full["euler_rho"][1] > 1
    assert bool(full["euler_log_growth"] > np.log(CONFIG.min_growth)) is shows
    assert full["predicted_euler"] == ("unstable" if shows else "stable")
    assert bool(judged[2]["verdict"] != "stable") is shows


@pytest.mark.parametrize("strength, departs", [(1050.0, False), (1100.0, True)])
def test_rk4_grows_without_oscillating_into_a_state_the_hill_curve_bounds(strength, departs):
    """Linear tendon, RK4 at 10 ms, 10 rad/s: R(z) > 0 for real z, so the unstable fast mode
    does not oscillate and the detector calls the phase stable; the muscle forces leave the
    reference (bounded by the force-velocity law), which the judged verdict reports."""
    z = np.linspace(-8.0, -2.79, 50)
    r = np.array([rk4_map(np.array([[x / 0.01]]), 0.01)[0, 0] for x in z])
    assert r == pytest.approx(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24, rel=1e-12)
    assert np.all(r > 1)                      # beyond 2.785 it grows, and keeps its sign
    theory, phases, judged = _run(strength, 10.0, "rk4")
    full = theory["phases"][2]
    assert full["predicted_rk4"] == ("unstable" if departs else "stable")
    assert phases[2]["verdict"] == "stable"                  # the detector sees nothing
    if departs:
        assert judged[2]["verdict"] == "departed"
        assert judged[2]["force_departure"] > 3 * CONFIG.departure_max
        assert "force-velocity law" in judged[2]["cause"]
    else:
        assert judged[2]["verdict"] == "stable"
        assert judged[2]["force_departure"] < 0.1 * CONFIG.departure_max


def test_largest_growth_is_the_largest_consecutive_sum():
    assert largest_growth([-1.0, 2.0, -0.5, 3.0, -10.0, 1.0]) == pytest.approx(4.5)
    assert largest_growth([-1.0, -2.0]) == 0.0


@pytest.mark.parametrize("sigma", [-0.2, 0.2])
def test_extrema_rate_of_a_sweeping_mode_is_its_envelope(sigma):
    """A 2.6 -> 3.0 Hz sweep, as the quartic tendon's joint mode at 5 kN, u = 0.5: the extrema
    give the envelope's rate either side of the tolerance."""
    t = np.arange(0.0, 12.0, 0.001)
    f = 2.6 + 0.4 * np.clip((t - 8.0) / 2.5, 0.0, 1.0)
    x = 0.01 * np.exp(sigma * (t - 8.0)) * np.sin(2 * np.pi * np.cumsum(f) * 0.001)
    rate, se = extrema_rate(t, x, (8.0, 10.5), 1.0, 1e-4)
    assert rate == pytest.approx(sigma, abs=0.02)
    assert se < 0.02


def test_a_frequency_sweep_is_not_judged_growth():
    """Quartic tendon 5 kN, 128 N/m^4, 5 rad/s, u = 0.5: the joint mode decays along the
    reference (-0.47 .. -0.18 1/s) while its frequency sweeps; the detector's fixed-frequency
    fit finds a growing mode, which the detector itself now checks against the extrema (of the
    simulation and of scipy's reference), which decay."""
    from experiments.analysis.limit_cycle import detect_limit_cycle

    theory, cfg, run, phases = _simulated(5000.0, 5.0, "rk4", "quartic", 128.0)
    judged = judge_phases(CONFIG, cfg, run.trace, phases, theory["reference"])
    assert phases[1]["verdict"] == "stable"
    assert judged[1]["verdict"] == "stable"
    v = detect_limit_cycle(run.trace.time_s, run.trace["angle"], window=(8.0, 10.5),
                           min_amplitude=cfg.lc_min_angle_rad, highpass_hz=cfg.highpass_hz,
                           edge_s=cfg.lc_edge_s, rate_tolerance_per_s=cfg.lc_rate_tolerance_per_s)
    assert v.status == "stable" and "frequency sweep" in v.cause, v.cause
    assert theory["phases"][1]["predicted_rk4"] == "stable"
    t = np.arange(0.0, 12.0, 0.001)
    rate, _ = extrema_rate(t, theory["reference"](t)[:, 0], (8.0, 10.5), 1.0, 1e-4)
    assert rate < -0.05                      # the detector's tolerance
    # at full co-contraction the physics grows (the filter's negative damping): still diverged
    assert judged[2]["verdict"] == "diverged" and theory["phases"][2]["max_real_1_s"][0] > 0.5


def test_a_hand_written_rk4_lands_in_the_same_bounded_state():
    """The classical RK4 written out on the reference's equations (no MuJoCo) at 10 ms, 5 kN,
    10 rad/s: at full co-contraction both muscles shorten at about 1 m/s with forces near
    1.2 kN, MuJoCo's state, while scipy's reference has 4.4 kN; the state's own step is inside
    RK4's region (it is bounded there), the reference's is far outside."""
    from experiments.references.elbow import elbow_rhs

    cfg = sample_config(CONFIG, 5000.0, "linear", 128.0, 10.0, "rk4", 0.01)
    preset, protocol = cfg.preset(), cfg.protocol()
    rhs = elbow_rhs(preset, protocol)
    h, y = 0.01, np.zeros(8)
    for n in range(int(round(17.5 / h))):
        t = n * h
        u = float(protocol.excitation(t + 0.5 * h))

        def f(tt, yy, u=u):
            return np.asarray(rhs(tt, yy, u))
        k1 = f(t, y)
        k2 = f(t + h / 2, y + h / 2 * k1)
        k3 = f(t + h / 2, y + h / 2 * k2)
        k4 = f(t + h, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    pole = preset.muscle.dynprm()[0]
    from humanarm.muscle_law import muscle_force

    g, p = preset.muscle.gainprm().tolist(), preset.muscle.dynprm().tolist()
    forces = [muscle_force(g, p, *y[2:5]), muscle_force(g, p, *y[5:8])]
    theory = trajectory_theory(CONFIG, 5000.0, "linear", 128.0, 10.0)
    ref = theory["reference"](17.5)[0]
    ref_force = muscle_force(g, p, *ref[2:5])
    assert ref_force > 4000.0
    assert all(800.0 < fo < 1600.0 for fo in forces)
    assert pole * (y[2] - y[3]) < -0.8 and pole * (y[5] - y[6]) < -0.8
    rho_here = spectral_radius(rk4_map(frozen_jacobian(rhs, y, 1.0), h), h)[0]
    assert rho_here <= 1.0 < theory["phases"][2]["rk4_rho"][0]


def test_the_frozen_linearisation_is_the_variational_equation_for_the_joint_mode():
    """Quartic tendon, 5 kN, u = 0.5, window 8-10.5 s: a perturbation started on the joint
    mode and carried by the variational equation along scipy's reference decays at the rate
    of the frozen eigenvalues' mean (-0.27 1/s), not at the detector's fitted +0.06."""
    from scipy.integrate import solve_ivp

    from experiments.references.elbow import elbow_rhs

    cfg = sample_config(CONFIG, 5000.0, "quartic", 128.0, 5.0)
    preset, protocol = cfg.preset(), cfg.protocol()
    rhs = elbow_rhs(preset, protocol)
    ref = trajectory_theory(CONFIG, 5000.0, "quartic", 128.0, 5.0)["reference"]
    t0, t1 = 8.0, 10.5
    ev, vec = np.linalg.eig(frozen_jacobian(rhs, ref(t0)[0], 0.5))
    i = int(np.argmax(np.where(ev.imag > 1.0, ev.real, -np.inf)))
    start = vec[:, i] / vec[0, i]

    def variational(t, z):
        return frozen_jacobian(rhs, ref(t)[0], 0.5) @ z

    sol = solve_ivp(variational, (t0, t1), start.astype(complex), rtol=1e-8, atol=1e-10,
                    dense_output=True)
    ts = np.linspace(t0, t1, 400)
    rate = np.polyfit(ts, np.log(np.abs(sol.sol(ts)[0])), 1)[0]
    frozen = []
    for t in np.linspace(t0, t1, 11):
        e = np.linalg.eigvals(frozen_jacobian(rhs, ref(t)[0], 0.5))
        frozen.append(e[e.imag > 1.0].real.max())
    assert rate == pytest.approx(np.mean(frozen), abs=0.03)
    assert rate < -0.15
