"""Tests of :mod:`humanarm.hill` against the seed's Hill law written out independently here.

Seed (docs/design.md 3.1), with ``Bh = vmax af``:

* shortening, ``v <= 0``: ``f(v) = 1 + (1 + af) v / (Bh - v)``; ``f(-vmax) = 0``,
  ``f'(0) = (1 + af) / Bh``, ``f''(0) = 2 (1 + af) / Bh**2``;
* lengthening, ``v > 0``: a cubic matching value, slope and curvature at 0, its last coefficient
  fixed by ``p`` under the "intercept" reading (``f(p vmax) = 0``) or the "plateau" reading
  (``f'(p vmax) = 0``, constant beyond).

The derivatives at zero are checked with one-sided finite-difference stencils on each side, so a
kink or a jump in curvature at ``v = 0`` cannot hide behind a central difference.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from humanarm.hill import (
    eccentric_cubic_coefficient,
    hill_factor,
    hill_force_factor,
    hill_force_velocity,
)

READINGS = ("intercept", "plateau")
READING_CODES = {"intercept": 0, "plateau": 1}  # model-format contract, humanarm/muscle.py

# Table 1 of the seed ("This simulation"): Bh = 0.66 m/s, af = 0.25, so vmax = 2.64 m/s; p = 0.2.
VMAX, AF, P = 2.64, 0.25, 0.2


def seed_slope(vmax, af):
    return (1.0 + af) / (vmax * af)


def seed_curvature(vmax, af):
    return 2.0 * (1.0 + af) / (vmax * af) ** 2


def seed_hill(v, vmax, af, p, reading):
    """The seed's law, unclipped, written independently of the module."""
    bh = vmax * af
    if v <= 0.0:
        return 1.0 + (1.0 + af) * v / (bh - v)
    d1, d2, vp = seed_slope(vmax, af), seed_curvature(vmax, af), p * vmax
    if reading == "intercept":
        if v >= vp:
            return 0.0
        # 1 + d1 vp + d2 vp^2 / 2 + c3 vp^3 = 0
        c3 = -(1.0 + d1 * vp + 0.5 * d2 * vp**2) / vp**3
    else:
        # d1 + d2 vp + 3 c3 vp^2 = 0, then held constant
        c3 = -(d1 + d2 * vp) / (3.0 * vp**2)
        v = min(v, vp)
    return 1.0 + d1 * v + 0.5 * d2 * v**2 + c3 * v**3


def one_sided_derivatives(f, h):
    """``(f(0), f'(0), f''(0))`` from samples at 0, h, 2h, 3h (h may be negative).

    Stencils exact for cubics: ``f' = (-11 f0 + 18 f1 - 9 f2 + 2 f3) / 6h`` (error O(h^3)),
    ``f'' = (2 f0 - 5 f1 + 4 f2 - f3) / h**2`` (error O(h^2)).
    """
    f0, f1, f2, f3 = (f(k * h) for k in range(4))
    slope = (-11.0 * f0 + 18.0 * f1 - 9.0 * f2 + 2.0 * f3) / (6.0 * h)
    return f0, slope, (2.0 * f0 - 5.0 * f1 + 4.0 * f2 - f3) / h**2


valid_params = st.tuples(
    st.floats(min_value=0.1, max_value=10.0),   # vmax (m/s)
    st.floats(min_value=0.05, max_value=2.0),   # af
    st.floats(min_value=0.05, max_value=1.0),   # p
)


# --- Table 1's numbers ---------------------------------------------------------------------------

@pytest.mark.parametrize("reading", READINGS)
def test_value_one_at_zero_and_zero_at_minus_vmax(reading):
    assert hill_force_velocity(0.0, VMAX, AF, P, reading) == 1.0
    assert hill_force_velocity(-VMAX, VMAX, AF, P, reading) == pytest.approx(0.0, abs=1e-15)
    assert hill_force_factor(-VMAX, VMAX, AF, P, reading) == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("reading", READINGS)
@pytest.mark.parametrize("side", [-1.0, 1.0], ids=["shortening", "lengthening"])
def test_slope_and_curvature_at_zero_table1(reading, side):
    h = side * 1e-4
    f0, d1, d2 = one_sided_derivatives(lambda v: hill_force_velocity(v, VMAX, AF, P, reading), h)
    assert f0 == 1.0
    assert d1 == pytest.approx((1 + AF) / 0.66, rel=1e-6)
    assert d2 == pytest.approx(2 * (1 + AF) / 0.66**2, rel=1e-4)


def test_intercept_reading_crosses_zero_at_p_vmax():
    vp = P * VMAX  # 0.528 m/s
    f = lambda v: hill_force_velocity(v, VMAX, AF, P, "intercept")  # noqa: E731
    assert f(vp) == pytest.approx(0.0, abs=1e-12)
    assert f(vp * (1 - 1e-6)) > 0.0
    assert f(vp * 1.5) == 0.0
    # It peaks and then falls: negative slope (negative damping) just before the intercept.
    assert f(0.9 * vp) < f(0.5 * vp)


def test_plateau_reading_value_and_flatness():
    vp = P * VMAX
    d1, d2 = (1 + AF) / 0.66, 2 * (1 + AF) / 0.66**2
    plateau = 1.0 + 2.0 / 3.0 * d1 * vp + d2 * vp**2 / 6.0
    assert round(plateau, 2) == 1.93
    f = lambda v: hill_force_velocity(v, VMAX, AF, P, "plateau")  # noqa: E731
    assert f(vp) == pytest.approx(plateau, rel=1e-14)
    for v in (vp * (1 + 1e-9), 1.0, 2.64, 100.0):
        assert f(v) == pytest.approx(plateau, rel=1e-14)
    # zero slope at vp from the left (one-sided, h < 0 measured from vp)
    _, slope_left, _ = one_sided_derivatives(lambda dv: f(vp + dv), -1e-5)
    assert slope_left == pytest.approx(0.0, abs=1e-8)


@pytest.mark.parametrize("reading", READINGS)
def test_matches_independent_reference_on_a_grid(reading):
    v = np.linspace(-2.0 * VMAX, 2.0 * P * VMAX, 2001)
    got = hill_force_velocity(v, VMAX, AF, P, reading)
    want = np.array([seed_hill(x, VMAX, AF, P, reading) for x in v])
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(hill_force_factor(v, VMAX, AF, P, reading),
                               np.maximum(want, 0.0), rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize("reading", READINGS)
def test_cubic_coefficient_matches_reference(reading):
    vp = P * VMAX
    d1, d2 = seed_slope(VMAX, AF), seed_curvature(VMAX, AF)
    want = (-(1 + d1 * vp + d2 * vp**2 / 2) / vp**3 if reading == "intercept"
            else -(d1 + d2 * vp) / (3 * vp**2))
    assert eccentric_cubic_coefficient(VMAX, AF, P, reading) == pytest.approx(want, rel=1e-14)


# --- vectorised and scalar paths -----------------------------------------------------------------

@pytest.mark.parametrize("reading", READINGS)
def test_vectorised_and_scalar_paths_agree(reading):
    rng = np.random.default_rng(0)
    v = rng.uniform(-3.0 * VMAX, 3.0 * P * VMAX, size=(7, 11))
    v[0, :3] = (0.0, -VMAX, P * VMAX)
    vec = hill_force_velocity(v, VMAX, AF, P, reading)
    assert isinstance(vec, np.ndarray) and vec.shape == v.shape
    code = READING_CODES[reading]
    for x, y in zip(v.ravel(), vec.ravel(), strict=True):
        scalar = hill_force_velocity(float(x), VMAX, AF, P, reading)
        assert isinstance(scalar, float)
        assert scalar == y == hill_factor(float(x), VMAX, AF, P, code)
    clipped = hill_force_factor(v, VMAX, AF, P, reading)
    for x, y in zip(v.ravel(), clipped.ravel(), strict=True):
        assert float(hill_force_factor(float(x), VMAX, AF, P, reading)) == y
    # a list is accepted like an array
    np.testing.assert_array_equal(hill_force_velocity(list(v[0]), VMAX, AF, P, reading), vec[0])


@pytest.mark.parametrize("func", [hill_force_velocity, hill_force_factor])
@pytest.mark.parametrize("v", [0.1, np.array([-0.1, 0.1])], ids=["scalar", "array"])
def test_invalid_reading_raises_naming_it(func, v):
    with pytest.raises(ValueError, match="eccentrik"):
        func(v, VMAX, AF, P, "eccentrik")


def test_invalid_reading_raises_in_cubic_coefficient():
    with pytest.raises(ValueError, match="'Plateau'"):
        eccentric_cubic_coefficient(VMAX, AF, P, "Plateau")


# --- properties over random valid parameters -----------------------------------------------------

@settings(max_examples=150, deadline=None)
@given(params=valid_params, reading=st.sampled_from(READINGS))
def test_continuous_to_second_derivative_at_zero(params, reading):
    vmax, af, p = params
    bh, vp = vmax * af, p * vmax
    h = 1e-3 * min(bh, vp)
    f = lambda v: hill_force_velocity(v, vmax, af, p, reading)  # noqa: E731
    left = one_sided_derivatives(f, -h)
    right = one_sided_derivatives(f, h)
    d1, d2 = seed_slope(vmax, af), seed_curvature(vmax, af)
    for f0, slope, curvature in (left, right):
        assert f0 == 1.0
        assert slope == pytest.approx(d1, rel=1e-5)
        assert curvature == pytest.approx(d2, rel=1e-4)
    # value continuity just either side of 0
    assert f(-1e-12 * bh) == pytest.approx(1.0, abs=1e-10)
    assert f(1e-12 * bh) == pytest.approx(1.0, abs=1e-10)
    # zero at -vmax for every valid parameter set
    assert f(-vmax) == pytest.approx(0.0, abs=1e-12)


@settings(max_examples=150, deadline=None)
@given(params=valid_params, reading=st.sampled_from(READINGS),
       u=st.lists(st.floats(min_value=-3.0, max_value=0.0), min_size=2, max_size=40))
def test_monotonic_on_shortening_branch(params, reading, u):
    vmax, af, p = params
    v = np.sort(np.asarray(u) * vmax)
    for func in (hill_force_velocity, hill_force_factor):
        # Non-decreasing up to rounding: neighbours one ulp apart may round 2e-16 the other way.
        assert np.all(np.diff(func(v, vmax, af, p, reading)) >= -1e-12)


@settings(max_examples=150, deadline=None)
@given(params=valid_params,
       u=st.lists(st.floats(min_value=-3.0, max_value=3.0), min_size=2, max_size=40))
def test_plateau_reading_monotonic_everywhere(params, u):
    vmax, af, p = params
    v = np.sort(np.concatenate([np.asarray(u) * vmax, np.linspace(-vmax, 2 * p * vmax, 64)]))
    f = hill_force_velocity(v, vmax, af, p, "plateau")
    # non-decreasing up to rounding on the flat top of the cubic
    assert np.all(np.diff(f) >= -1e-12 * np.max(np.abs(f)))
    vp = p * vmax
    plateau = 1.0 + 2.0 / 3.0 * seed_slope(vmax, af) * vp + seed_curvature(vmax, af) * vp**2 / 6
    assert hill_force_velocity(3.0 * vp, vmax, af, p, "plateau") == pytest.approx(plateau,
                                                                                    rel=1e-13)


@settings(max_examples=150, deadline=None)
@given(params=valid_params, reading=st.sampled_from(READINGS),
       v=st.floats(min_value=-1e6, max_value=1e6))
def test_force_factor_never_negative_and_matches_reference(params, reading, v):
    vmax, af, p = params
    got = hill_force_factor(v, vmax, af, p, reading)
    assert got >= 0.0
    want = seed_hill(v, vmax, af, p, reading)
    assert float(hill_force_velocity(v, vmax, af, p, reading)) == pytest.approx(
        want, rel=1e-12, abs=1e-12 * max(1.0, abs(want)))
    assert got == pytest.approx(max(want, 0.0), rel=1e-12, abs=1e-12)


@settings(max_examples=100, deadline=None)
@given(params=valid_params)
def test_intercept_reading_zero_at_p_vmax_and_positive_before(params):
    vmax, af, p = params
    vp = p * vmax
    f = lambda v: hill_force_velocity(v, vmax, af, p, "intercept")  # noqa: E731
    assert f(vp) == 0.0
    assert f(math.nextafter(vp, 0.0)) == pytest.approx(0.0, abs=1e-9)
    inside = np.linspace(0.0, vp, 50, endpoint=False)
    assert np.all(hill_force_velocity(inside, vmax, af, p, "intercept") > 0.0)
