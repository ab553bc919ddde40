"""The exact sampled-data theory of the virtual wall (experiments.analysis.sampled_theory).

References: closed forms derived by hand in the module docstring (mass-damper without virtual
damping, pure mass with virtual damping, both without delay), python-control's own feedback of
the sampled plant and the wall, and the literature's bounds.
"""

import math

import control
import numpy as np
import pytest

from experiments.analysis.sampled_theory import (
    WallLoop,
    closed_loop,
    closed_loop_matrix,
    critical_stiffness,
    discrete_plant,
    gil_hulin_bound,
    mass_critical_stiffness,
    mass_damper_critical_stiffness,
    passivity_bound,
    spectral_radius,
    static_equilibrium,
    wall_controller,
)

LIMB = dict(limb_mass_kg=0.1, limb_stiffness_n_m=1000.0, limb_damping_ns_m=5.0)
PAD = dict(coupling="pad", pad_stiffness_n_m=2000.0, pad_damping_ns_m=0.5, **LIMB)


def _loop(**kw):
    base = dict(device_mass_kg=0.1, device_damping_ns_m=0.5, period_s=1e-3)
    base.update(kw)
    return WallLoop(**base)


@pytest.mark.parametrize("d", [0, 1, 2])
@pytest.mark.parametrize("wall_damping", [0.0, 0.4])
@pytest.mark.parametrize("cutoff", [None, 150.0])
@pytest.mark.parametrize("coupling", ["none", "rigid", "pad"])
def test_closed_loop_poles_equal_python_control_feedback(d, wall_damping, cutoff, coupling):
    kw = {"none": {}, "rigid": dict(coupling="rigid", **LIMB), "pad": PAD}[coupling]
    loop = _loop(delay_samples=d, wall_damping_ns_m=wall_damping, velocity_cutoff_hz=cutoff,
                 **kw)
    K = 900.0
    reference = control.feedback(discrete_plant(loop), wall_controller(loop, K)).poles()
    ours = np.linalg.eigvals(closed_loop_matrix(loop, K))
    # our realisation may carry extra uncoupled states (eigenvalue 0 or the filter pole)
    for p in reference:
        assert np.min(np.abs(ours - p)) < 1e-9
    assert np.max(np.abs(ours)) == pytest.approx(np.max(np.abs(reference)), abs=1e-12)
    assert closed_loop(loop, K).dt == loop.period_s


def test_discrete_plant_is_the_hand_zoh_of_a_mass_damper():
    m, b, T = 0.1, 0.5, 1e-3
    a, delta = b / m, math.exp(-b / m * T)
    num = np.array([a * T - 1 + delta, 1 - delta - a * T * delta]) / (m * a * a)
    den = np.array([1.0, -(1 + delta), delta])
    tf = control.ss2tf(discrete_plant(_loop()))
    assert np.ravel(tf.num[0][0]) == pytest.approx(num, rel=1e-9)
    assert np.ravel(tf.den[0][0]) == pytest.approx(den, rel=1e-12)


@pytest.mark.parametrize("m, b, T", [(0.1, 0.5, 1e-3), (1.0, 2.0, 1e-3), (0.05, 1.0, 5e-4),
                                     (0.1, 5.0, 2e-3)])
def test_critical_stiffness_mass_damper_matches_the_closed_form(m, b, T):
    crit = critical_stiffness(WallLoop(m, b, T))
    exact = mass_damper_critical_stiffness(m, b, T)
    assert crit.stiffness_n_m == pytest.approx(exact, rel=1e-8)
    # the critical pair: z^2 + c1 z + 1 with c1 = -(1 + delta) + kappa (aT - 1 + delta)
    a, delta = b / m, math.exp(-b / m * T)
    c1 = -(1 + delta) + exact / (m * a * a) * (a * T - 1 + delta)
    theta = math.acos(-c1 / 2)
    assert crit.frequency_hz == pytest.approx(theta / (2 * math.pi * T), rel=1e-6)
    assert abs(crit.eigenvalue) == pytest.approx(1.0, abs=1e-8)
    # to first order in bT/m: 2 b / T (1 + bT / (6 m))
    assert exact == pytest.approx(2 * b / T * (1 + b * T / (6 * m)), rel=(b * T / m) ** 2)


@pytest.mark.parametrize("m, B", [(0.1, 0.5), (0.1, 3.0), (1.0, 20.0)])
def test_critical_stiffness_pure_mass_with_virtual_damping_matches_the_closed_form(m, B):
    T = 1e-3
    crit = critical_stiffness(WallLoop(m, 0.0, T, wall_damping_ns_m=B))
    assert crit.stiffness_n_m == pytest.approx(mass_critical_stiffness(m, B, T), rel=1e-8)
    assert crit.stiffness_n_m == pytest.approx(2 * B / T, rel=1.1 * B * T / m)


def test_no_damping_at_all_is_unstable_at_every_stiffness():
    assert critical_stiffness(WallLoop(0.1, 0.0, 1e-3)).stiffness_n_m == 0.0


@pytest.mark.parametrize("d", [0, 1, 2])
@pytest.mark.parametrize("wall_damping", [0.0, 0.5])
def test_gil_hulin_bound_approaches_the_exact_one_as_T_shrinks(d, wall_damping):
    errors = []
    for T in (1e-3, 1e-4, 1e-5):
        exact = critical_stiffness(_loop(period_s=T, delay_samples=d,
                                         wall_damping_ns_m=wall_damping)).stiffness_n_m
        errors.append(abs(exact / gil_hulin_bound(0.5, T, d, wall_damping) - 1))
    assert errors[0] < 0.01
    assert errors[1] < errors[0] / 5 and errors[2] < errors[1] / 5


@pytest.mark.parametrize("d", [0, 1, 2])
@pytest.mark.parametrize("wall_damping", [-0.2, 0.0, 0.2, 0.5])
@pytest.mark.parametrize("coupling", ["none", "rigid", "pad"])
def test_passivity_bound_is_conservative(d, wall_damping, coupling):
    kw = {"none": {}, "rigid": dict(coupling="rigid", **LIMB), "pad": PAD}[coupling]
    loop = _loop(delay_samples=d, wall_damping_ns_m=wall_damping, **kw)
    k_passive = passivity_bound(0.5, 1e-3, wall_damping, d)
    assert k_passive < critical_stiffness(loop).stiffness_n_m
    if k_passive > 0:
        assert spectral_radius(loop, k_passive) < 1.0


def test_passivity_bound_closed_forms():
    assert passivity_bound(0.5, 1e-3) == pytest.approx(1000.0)
    assert passivity_bound(0.5, 1e-3, -0.1) == pytest.approx(800.0)
    assert passivity_bound(0.5, 1e-3, 0.6) == 0.0
    for d in (1, 2, 3):  # Colgate-Schenkel's condition with z^-d: b / (T (d + 1/2))
        assert passivity_bound(0.5, 1e-3, 0.0, d) == pytest.approx(0.5 / (1e-3 * (d + 0.5)),
                                                                   rel=1e-6)


def test_rigidly_attached_limb_damping_stabilises():
    ks = [critical_stiffness(_loop(coupling="rigid", limb_mass_kg=0.1, limb_stiffness_n_m=500.0,
                                   limb_damping_ns_m=bl)).stiffness_n_m
          for bl in (0.0, 1.0, 3.0, 10.0)]
    assert np.all(np.diff(ks) > 0)
    assert ks[-1] == pytest.approx(2 * 10.5 / 1e-3, rel=0.05)


def test_pad_makes_k_crit_non_monotonic_in_limb_stiffness():
    """docs/design.md section 5: rises, then falls toward 2 (b + b_pad) / T once the limb is much
    stiffer."""
    loop = _loop(**PAD)
    kl = [100.0, 1000.0, 3000.0, 10000.0, 1e5, 1e7]
    kc = [critical_stiffness(loop.with_limb_stiffness(k)).stiffness_n_m for k in kl]
    assert kc[1] > kc[0] and kc[2] > kc[1]           # stiffening the limb stabilises at first
    assert kc[3] < 0.5 * kc[2]                        # then the limb's damping is hidden
    limit = 2 * (0.5 + 0.5) / 1e-3
    assert kc[-1] == pytest.approx(limit, rel=0.01)
    assert kc[4] == pytest.approx(limit, rel=0.03)


def test_static_equilibrium_balances_forces():
    K, push = 3000.0, 1.0
    x, xl = static_equilibrium(_loop(**PAD), K, push)
    assert K * x == pytest.approx(2000.0 * (xl - x))
    assert 2000.0 * (xl - x) + 1000.0 * xl == pytest.approx(push)
    x, _ = static_equilibrium(_loop(), K, push)
    assert x == pytest.approx(push / K)


def test_bad_loops_raise():
    with pytest.raises(ValueError, match="coupling"):
        _loop(coupling="glue")
    with pytest.raises(ValueError, match="pad"):
        _loop(coupling="pad")
    with pytest.raises(ValueError, match="delay"):
        _loop(delay_samples=-1)
