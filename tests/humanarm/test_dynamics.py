"""Tests of :mod:`humanarm.dynamics`: the velocity filter and activation, and their exact steps.

References: the seed's filter ``H(s) = a**2 s / (s + a)**2`` with a -3 dB cut-off at 5 rad/s
(relative to the ideal differentiator ``s``), python-control for the frequency response of the
state-space realisation, and ``scipy.integrate.solve_ivp`` at tight tolerance for the exact
one-step updates.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from humanarm.dynamics import (
    activation_derivative,
    activation_exact_step,
    activation_time_constant,
    filter_derivative,
    filter_exact_step,
    filter_pole,
    filter_velocity,
)

SOLVER = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-15}


def seed_filter(s, a):
    """The seed's velocity filter ``a**2 s / (s + a)**2``."""
    return a**2 * s / (s + a) ** 2


# --- the velocity filter -------------------------------------------------------------------------

def test_filter_pole_gives_minus_3db_at_5_rad_s():
    a = filter_pole(5.0)
    assert a == pytest.approx(7.77, abs=5e-3)
    gain = abs(seed_filter(5j, a)) / abs(5j)  # relative to the ideal differentiator
    assert gain == pytest.approx(1.0 / math.sqrt(2.0), rel=1e-14)
    assert 20.0 * math.log10(gain) == pytest.approx(-3.0103, abs=1e-4)


@pytest.mark.parametrize("cutoff", [0.5, 5.0, 50.0, 1234.5])
def test_filter_pole_scales_with_cutoff(cutoff):
    a = filter_pole(cutoff)
    s = 1j * cutoff
    assert abs(seed_filter(s, a) / s) == pytest.approx(2.0**-0.5, rel=1e-13)
    # below the cut-off the gain is larger, above it smaller
    assert abs(seed_filter(0.5 * s, a) / (0.5 * s)) > 2.0**-0.5
    assert abs(seed_filter(2.0 * s, a) / (2.0 * s)) < 2.0**-0.5


def _realisation(a):
    """(A, B, C, D) of the filter read off the module's state equations (they are linear)."""
    b = np.array(filter_derivative(0.0, 0.0, 1.0, a))
    cols = [np.array(filter_derivative(*e, 0.0, a)) for e in ((1.0, 0.0), (0.0, 1.0))]
    A = np.column_stack(cols)
    C = np.array([[filter_velocity(1.0, 0.0, a), filter_velocity(0.0, 1.0, a)]])
    return A, b.reshape(2, 1), C, np.zeros((1, 1))


def test_state_equations_are_linear_in_states_and_input():
    a = filter_pole(5.0)
    A, B, C, _ = _realisation(a)
    rng = np.random.default_rng(1)
    for w1, w2, length in rng.normal(size=(20, 3)):
        got = np.array(filter_derivative(w1, w2, length, a))
        np.testing.assert_allclose(got, A @ [w1, w2] + B[:, 0] * length, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(filter_velocity(w1, w2, a), (C @ [w1, w2])[0], rtol=1e-14)
    # the documented cascade: w1' = a (L - w1), w2' = a (w1 - w2), v = a (w1 - w2)
    np.testing.assert_array_equal(A, [[-a, 0.0], [a, -a]])
    np.testing.assert_array_equal(B, [[a], [0.0]])
    np.testing.assert_array_equal(C, [[a, -a]])


@pytest.mark.parametrize("cutoff", [5.0, 1.0, 40.0])
def test_cascaded_lags_have_the_seed_transfer_function(cutoff):
    a = filter_pole(cutoff)
    sys = control.ss(*_realisation(a))
    ref = control.tf([a**2, 0.0], [1.0, 2.0 * a, a**2])
    w = np.logspace(-3, 4, 400) * cutoff
    got = np.array([complex(sys(1j * wi)) for wi in w])
    np.testing.assert_allclose(got, seed_filter(1j * w, a), rtol=1e-12)
    np.testing.assert_allclose(got, np.array([complex(ref(1j * wi)) for wi in w]), rtol=1e-12)
    # same poles (a double pole at -a) and a zero at the origin
    np.testing.assert_allclose(np.sort_complex(sys.poles()), [-a, -a], rtol=1e-6)
    np.testing.assert_allclose(control.ss2tf(sys).zeros(), [0.0], atol=1e-9 * a)
    assert complex(sys(0.0)) == 0.0


# --- exact one-step updates against a reference integrator ---------------------------------------

# Lengths below 1e-100 m are zero for this test: solve_ivp's DOP853 fails its step-size control
# on states of order 1e-162 ("Required step size is less than spacing between numbers").
_LENGTH = st.floats(-1.0, 1.0).filter(lambda x: x == 0.0 or abs(x) >= 1e-100)


@settings(max_examples=40, deadline=None)
@given(
    w1=_LENGTH, w2=_LENGTH, length=_LENGTH, cutoff=st.floats(0.5, 50.0),
    ah=st.floats(1e-4, 5.0),
)
def test_filter_exact_step_matches_solve_ivp(w1, w2, length, cutoff, ah):
    a = filter_pole(cutoff)
    h = ah / a

    def rhs(_t, w):
        return filter_derivative(w[0], w[1], length, a)

    sol = solve_ivp(rhs, (0.0, h), [w1, w2], **SOLVER)
    assert sol.success
    got = filter_exact_step(w1, w2, length, a, h)
    scale = max(abs(w1), abs(w2), abs(length), 1e-3)
    np.testing.assert_allclose(got, sol.y[:, -1], rtol=1e-10, atol=1e-11 * scale)


def test_filter_exact_step_limits():
    a = filter_pole(5.0)
    assert filter_exact_step(0.3, -0.2, 0.1, a, 0.0) == pytest.approx((0.3, -0.2), abs=1e-15)
    assert filter_exact_step(0.3, -0.2, 0.1, a, 1e3) == pytest.approx((0.1, 0.1), abs=1e-15)
    assert filter_exact_step(0.1, 0.1, 0.1, a, 0.01) == pytest.approx((0.1, 0.1), abs=1e-15)


def seed_activation_rhs(u, a, tau_act, tau_deact):
    """``a' = (u - a) / tau``: ``tau_act`` while rising toward ``u``, ``tau_deact`` falling."""
    return (u - a) / (tau_act if u > a else tau_deact)


@settings(max_examples=40, deadline=None)
@given(
    u=st.floats(0.0, 1.0), a0=st.floats(0.0, 1.0),
    tau_act=st.floats(1e-3, 0.1), tau_deact=st.floats(1e-3, 0.2), h=st.floats(1e-5, 0.2),
)
def test_activation_exact_step_matches_solve_ivp(u, a0, tau_act, tau_deact, h):
    assert activation_derivative(u, a0, tau_act, tau_deact) == pytest.approx(
        seed_activation_rhs(u, a0, tau_act, tau_deact), rel=1e-15)
    sol = solve_ivp(lambda _t, x: [activation_derivative(u, x[0], tau_act, tau_deact)],
                    (0.0, h), [a0], **SOLVER)
    assert sol.success
    ref = solve_ivp(lambda _t, x: [seed_activation_rhs(u, x[0], tau_act, tau_deact)],
                    (0.0, h), [a0], **SOLVER)
    got = activation_exact_step(u, a0, tau_act, tau_deact, h)
    assert got == pytest.approx(sol.y[0, -1], rel=1e-10, abs=1e-12)
    assert got == pytest.approx(ref.y[0, -1], rel=1e-10, abs=1e-12)
    # it never overshoots the excitation
    assert min(a0, u) - 1e-15 <= got <= max(a0, u) + 1e-15


def test_activation_rises_with_tau_act_and_falls_with_tau_deact():
    tau_act, tau_deact = 0.010, 0.040
    assert activation_time_constant(1.0, 0.0, tau_act, tau_deact) == tau_act
    assert activation_time_constant(0.0, 1.0, tau_act, tau_deact) == tau_deact
    # one time constant: 1 - 1/e of the way there
    rise = activation_exact_step(1.0, 0.0, tau_act, tau_deact, tau_act)
    fall = activation_exact_step(0.0, 1.0, tau_act, tau_deact, tau_deact)
    assert rise == pytest.approx(1.0 - math.exp(-1.0), rel=1e-14)
    assert fall == pytest.approx(math.exp(-1.0), rel=1e-14)
    # over the same 10 ms, rising covers more ground than falling
    down = 1.0 - activation_exact_step(0.0, 1.0, tau_act, tau_deact, tau_act)
    assert rise > down == pytest.approx(1.0 - math.exp(-0.25), rel=1e-14)
    assert activation_derivative(1.0, 0.0, tau_act, tau_deact) == pytest.approx(100.0)
    assert activation_derivative(0.0, 1.0, tau_act, tau_deact) == pytest.approx(-25.0)
    assert activation_derivative(0.4, 0.4, tau_act, tau_deact) == 0.0
