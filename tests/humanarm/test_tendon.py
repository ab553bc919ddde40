"""Tests of :mod:`humanarm.tendon`: the seed's linear and fourth-power series-tendon laws.

References written here: ``F = k x`` and ``F = k x**4`` for ``x > 0``, zero when slack; the
stiffness ``dF/dx`` is checked against a central finite difference of the force law, and the
inverse against the force law itself.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from humanarm.tendon import (
    quartic_k_matching,
    tendon_force,
    tendon_force_scalar,
    tendon_stiffness,
    tendon_stretch,
    tendon_stretch_scalar,
)

LAWS = ("linear", "quartic")
LAW_CODES = {"linear": 0, "quartic": 1}  # model-format contract, humanarm/muscle.py
LINEAR_K = 2000.0  # N/m, Table 1
MAX_FORCE = 5000.0  # N, the testbed's default muscle strength

forces = st.floats(min_value=1e-6, max_value=1e7)
stiffnesses = st.floats(min_value=1e-2, max_value=1e12)
laws = st.sampled_from(LAWS)


def reference_force(x, law, k):
    if x <= 0.0:
        return 0.0
    return k * x if law == "linear" else k * x**4


@pytest.mark.parametrize(("law", "x", "k", "force"), [
    ("linear", 0.01, 2000.0, 20.0),
    ("linear", 2.5, 2000.0, 5000.0),
    ("quartic", 0.1, 128.0, 0.0128),
    ("quartic", 2.5, 128.0, 5000.0),
])
def test_force_laws_at_known_points(law, x, k, force):
    assert tendon_force(x, law, k) == pytest.approx(force, rel=1e-14)
    assert tendon_force_scalar(x, LAW_CODES[law], k) == pytest.approx(force, rel=1e-14)


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("x", [0.0, -1e-12, -0.01, -10.0])
def test_slack_tendon_carries_no_force(law, x):
    assert tendon_force(x, law, LINEAR_K) == 0.0


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("force", [0.0, -1.0, -1e9])
def test_stretch_of_non_positive_force_is_zero(law, force):
    assert tendon_stretch(force, law, LINEAR_K) == 0.0


@pytest.mark.parametrize("law", LAWS)
def test_vectorised_matches_scalar_and_reference(law):
    x = np.linspace(-0.5, 3.0, 301).reshape(7, 43)
    got = tendon_force(x, law, 128.0)
    assert isinstance(got, np.ndarray) and got.shape == x.shape
    want = np.vectorize(lambda xi: reference_force(xi, law, 128.0))(x)
    np.testing.assert_allclose(got, want, rtol=1e-14, atol=0.0)
    assert isinstance(tendon_force(1.0, law, 128.0), float)
    assert isinstance(tendon_stretch(1.0, law, 128.0), float)
    stretch = tendon_stretch(got, law, 128.0)
    for f, s in zip(got.ravel(), stretch.ravel(), strict=True):
        assert s == tendon_stretch_scalar(float(f), LAW_CODES[law], 128.0)


@pytest.mark.parametrize("func", [tendon_force, tendon_stretch, tendon_stiffness])
def test_unknown_law_raises_naming_it(func):
    with pytest.raises(ValueError, match="'cubic'"):
        func(1.0, "cubic", LINEAR_K)


@settings(max_examples=200, deadline=None)
@given(force=forces, law=laws, k=stiffnesses)
def test_stretch_is_exact_inverse_of_force(force, law, k):
    x = tendon_stretch(force, law, k)
    assert x > 0.0
    assert abs(tendon_force(x, law, k) - force) <= 1e-12 * force
    assert abs(reference_force(x, law, k) - force) <= 1e-12 * force
    # and the other way round
    assert abs(tendon_stretch(reference_force(x, law, k), law, k) - x) <= 1e-12 * x


@settings(max_examples=200, deadline=None)
@given(force=st.floats(min_value=1e-3, max_value=1e6), law=laws, k=stiffnesses)
def test_stiffness_is_derivative_of_force(force, law, k):
    x = tendon_stretch(force, law, k)
    h = 1e-5 * x
    numeric = (reference_force(x + h, law, k) - reference_force(x - h, law, k)) / (2.0 * h)
    assert tendon_stiffness(force, law, k) == pytest.approx(numeric, rel=1e-7)
    analytic = k if law == "linear" else 4.0 * k * x**3
    assert tendon_stiffness(force, law, k) == pytest.approx(analytic, rel=1e-12)


def test_stiffness_vectorised_and_zero_for_slack_quartic():
    f = np.array([0.0, 1.0, 10.0, 5000.0])
    np.testing.assert_allclose(tendon_stiffness(f, "linear", LINEAR_K), LINEAR_K)
    q = tendon_stiffness(f, "quartic", 128.0)
    assert q[0] == 0.0
    np.testing.assert_allclose(q[1:], 4.0 * 128.0 * (f[1:] / 128.0) ** 0.75, rtol=1e-13)


@settings(max_examples=200, deadline=None)
@given(linear_k=st.floats(min_value=1.0, max_value=1e6),
       force=st.floats(min_value=1e-2, max_value=1e5))
def test_quartic_k_matching_gives_equal_stretch_at_matching_force(linear_k, force):
    k4 = quartic_k_matching(linear_k, force)
    assert tendon_stretch(force, "quartic", k4) == pytest.approx(force / linear_k, rel=1e-12)
    assert tendon_stretch(force, "quartic", k4) == pytest.approx(
        tendon_stretch(force, "linear", linear_k), rel=1e-12)


def test_quartic_k_matching_table1_and_its_documented_shape():
    k4 = quartic_k_matching(LINEAR_K, MAX_FORCE)
    assert k4 == pytest.approx(LINEAR_K**4 / MAX_FORCE**3, rel=1e-15)  # 128 N/m^4
    # four times stiffer than the linear tendon at the matching force ...
    assert tendon_stiffness(MAX_FORCE, "quartic", k4) == pytest.approx(4.0 * LINEAR_K, rel=1e-12)
    # ... and equally stiff at 4**(-4/3) of it (about 16 %), more compliant below
    crossover = 4.0 ** (-4.0 / 3.0) * MAX_FORCE
    assert tendon_stiffness(crossover, "quartic", k4) == pytest.approx(LINEAR_K, rel=1e-12)
    assert tendon_stiffness(0.5 * crossover, "quartic", k4) < LINEAR_K
