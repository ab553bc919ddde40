"""Describing functions (``experiments.analysis.describing``) against their analytic forms and
against harmonic balance of the nonlinearity on a sine (python-control's numerical evaluation and a
midpoint rule of our own)."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from experiments.analysis import describing as dfm
from experiments.references.phantom import LoopModel, spectral_radius


def _gelb_quantiser(a: float, d: float) -> float:
    """Gelb and Vander Velde's rounding quantiser, about a tread."""
    if a < d / 2:
        return 0.0
    n = int(math.floor(a / d + 0.5))
    return 4 * d / (math.pi * a) * sum(math.sqrt(1 - ((2 * i - 1) * d / (2 * a)) ** 2)
                                       for i in range(1, n + 1))


@pytest.mark.parametrize("a", [0.3, 0.51, 1 / math.sqrt(2), 0.9, 1.7, 3.2, 10.4])
def test_quantiser_df_is_gelb_vander_velde_and_the_first_harmonic(a):
    assert dfm.quantiser_df(a, 1.0) == pytest.approx(_gelb_quantiser(a, 1.0), abs=1e-12)
    q = dfm.QuantiserNonlinearity(1.0)
    numeric = complex(np.asarray(
        control.describing_function(q, a, num_points=4000, try_method=False)).item())
    assert numeric.real == pytest.approx(dfm.quantiser_df(a, 1.0), abs=2e-3)
    assert abs(numeric.imag) < 1e-3


@pytest.mark.parametrize("offset", [0.0, 0.13, 0.5, 0.77])
@pytest.mark.parametrize("a", [0.2, 0.6, 1.3, 2.6])
def test_floor_quantiser_df_about_any_offset_is_its_first_harmonic(a, offset):
    q = dfm.QuantiserNonlinearity(1e-4, offset * 1e-4, "floor")
    hb = dfm.harmonic_balance_df(q, a * 1e-4, samples=200000)
    assert dfm.quantiser_df(a * 1e-4, 1e-4, offset * 1e-4, "floor") == pytest.approx(
        hb.real, abs=2e-3)
    assert abs(hb.imag) < 2e-3


def test_quantiser_df_peaks_at_4_over_pi():
    amps = np.linspace(0.5001, 5, 20000)
    n = dfm.quantiser_df(amps, 1.0)
    assert n.max() == pytest.approx(4 / math.pi, rel=1e-6)
    assert amps[np.argmax(n)] == pytest.approx(1 / math.sqrt(2), abs=1e-3)
    assert dfm.quantiser_df(500.0, 1.0) == pytest.approx(1.0, abs=1e-5)


@pytest.mark.parametrize("v", [1e-3, 0.2, 7.0])
def test_coulomb_df_is_the_relays_first_harmonic(v):
    f = dfm.CoulombNonlinearity(0.01)
    hb = dfm.harmonic_balance_df(f, v, samples=200000)
    assert dfm.coulomb_df(v, 0.01) == pytest.approx(hb.real, rel=1e-4)
    assert complex(np.asarray(control.describing_function(f, v)).item()).real == pytest.approx(
        4 * 0.01 / (math.pi * v), rel=1e-12)


@pytest.mark.parametrize("a", [0.5, 1.0, 1.3, 4.0])
def test_python_controls_saturation_df_is_the_closed_form(a):
    sat = control.saturation_nonlinearity(1.0)
    r = min(1.0, 1.0 / a)
    closed = 2 / math.pi * (math.asin(r) + r * math.sqrt(1 - r * r))
    analytic = complex(np.asarray(control.describing_function(sat, a)).item())
    assert analytic.real == pytest.approx(closed, rel=1e-12)
    assert dfm.harmonic_balance_df(sat, a, samples=200000).real == pytest.approx(closed,
                                                                                  abs=1e-6)


def _critical_stiffness(level: float) -> float:
    lo, hi = 5.0, 17.0
    while hi - lo > 1e-7:
        mid = 0.5 * (lo + hi)
        if spectral_radius(LoopModel(stiffness_nm_rad=mid), "wrist", level)[0] > 1.0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def test_saturation_cycle_on_the_sampled_loop_solves_n_equals_kcrit_over_k():
    """Above the onset the saturation's cycle is where ``N(A) K = K_crit``: the harmonic balance
    through the FRD of the discrete loop agrees with a bisection on the spectral radius."""
    loop = LoopModel(stiffness_nm_rad=17.0)
    limb = loop.limb("wrist", 1.0)
    limit = 0.129 * 13.3
    sat = control.saturation_nonlinearity(limit)
    (cycle,) = dfm.series_cycle(loop, limb, sat, np.geomspace(limit, 10 * limit, 120))
    n = complex(np.asarray(control.describing_function(sat, cycle["amplitude"])).item()).real
    assert n * 17.0 == pytest.approx(_critical_stiffness(1.0), rel=2e-3)
    assert cycle["stable"]
    assert 11.0 < cycle["frequency_hz"] < 12.5


def test_friction_cycle_exists_only_above_the_linear_onset_and_shrinks_with_level():
    loop = LoopModel(stiffness_nm_rad=17.0)
    below = dfm.friction_cycle(loop, "wrist", 0.5, 0.01)
    assert not below["exists"] and "stable" in below["reason"]
    a = [dfm.friction_cycle(loop, "wrist", x, 0.01)["amplitude_rad"] for x in (0.7, 0.85, 1.0)]
    assert a[0] > a[1] > a[2] > 0
    # twice the friction, twice the threshold (N is linear in f_c)
    assert dfm.friction_cycle(loop, "wrist", 1.0, 0.02)["amplitude_rad"] == pytest.approx(
        2 * a[2], rel=1e-4)


def test_passivity_bounds_in_joint_units():
    b = dfm.passivity_bounds(LoopModel(stiffness_nm_rad=17.0, delay_samples=0), 0.01, 1.15e-4)
    assert b["colgate_schenkel_nm_rad"] == pytest.approx(2 * 0.0005 / 1e-3)
    assert b["abbott_okamura_nm_rad"] == pytest.approx(min(1.0, 2 * 0.01 / 1.15e-4))


def test_bad_quantiser_input():
    with pytest.raises(ValueError, match="kind='ceil'"):
        dfm.quantiser_df(1.0, 1.0, kind="ceil")
    with pytest.raises(ValueError, match="step=0"):
        dfm.quantiser_df(1.0, 0)


def test_sampled_run_without_encoder_grows_at_the_spectral_radius():
    """The tick-by-tick loop (step 0) against the closed loop's dominant pole: above the onset
    the envelope grows as ``rho^n`` once the other modes have gone."""
    loop = LoopModel(stiffness_nm_rad=17.0)
    limb = loop.limb("wrist", 0.8)
    y = dfm.sampled_encoder_run(loop, limb, 0.0, 7.0)
    rho, _ = spectral_radius(loop, "wrist", 0.8)
    early, late = (0.5 * np.ptp(y[i:i + 500]) for i in (4000, 6000))
    assert late / early == pytest.approx(rho ** 2000, rel=0.005)


def test_friction_onset_is_where_the_threshold_meets_the_start_amplitude():
    """From 2 mrad the friction threshold (47 mrad or more) is never reached: no onset, as the
    simulation finds; from 60 mrad the onset is where the threshold is 60 mrad."""
    loop = LoopModel(stiffness_nm_rad=17.0)
    assert dfm.friction_onset(loop, "wrist", 0.01, 0.002) is None
    level = dfm.friction_onset(loop, "wrist", 0.01, 0.06)
    assert 0.5755 < level < 1.0
    for x, above in ((level - 2e-3, True), (level + 2e-3, False)):
        assert (dfm.friction_cycle(loop, "wrist", x, 0.01)["amplitude_rad"] > 0.06) is above
