"""Tests of :mod:`experiments.analysis.estimators` and ``identify(..., estimator=)``.

Truth: a mass-spring-damper ``J th'' + B th' + K th = T`` (J = 3e-3 kg m^2, B = 0.05 N m s/rad,
K = 1 N m/rad: poles ``-8.33 +- 16.24j`` rad/s) sampled exactly with a zero-order hold
(python-control), driven by the seed's random torque steps of 0.01 N m (angle about 1e-2 rad),
white Gaussian noise added to the angle (:mod:`experiments.arx_noise_study.run`).
"""

import numpy as np
import pytest
from scipy import signal

from experiments.analysis.arx import fit_model
from experiments.analysis.catalog import ESTIMATORS
from experiments.analysis.identification import identify
from experiments.arx_noise_study.config import ArxNoiseStudyConfig
from experiments.arx_noise_study.run import study


def _median_errors(noise_rad, window_s, seeds=5):
    cfg = ArxNoiseStudyConfig(noise_rad=(noise_rad,), window_s=(window_s,), seeds=seeds)
    return {e: float(np.median(v)) for (e, _, _), v in study(cfg).items()}


def test_every_estimator_is_exact_without_noise():
    """At 1e-9 rad (far below any bias) all three land on the true poles to 1e-4."""
    errors = _median_errors(1e-9, 1.0, seeds=1)
    assert set(errors) == set(ESTIMATORS)
    for estimator, err in errors.items():
        assert err < 1e-4, estimator


def test_least_squares_is_biased_and_iv_oe_are_not():
    """At 1e-4 rad (1 % of the angle) in a 1 s window, 10 ms model period: least squares is
    off by more than 10 % (measured median 17 %), instrumental variables and output error
    within 5 % (measured 1.9 % and 0.7 %)."""
    errors = _median_errors(1e-4, 1.0, seeds=3)
    assert errors["ls"] > 0.10
    assert errors["iv"] < 0.05
    assert errors["oe"] < 0.05


def test_estimators_on_a_discrete_system_with_white_output_noise():
    """``y = (0.5 q^-1 + 0.25 q^-2) / (1 - 1.5 q^-1 + 0.7 q^-2) u + v``, 2000 samples, v of
    std 0.1 (about 5 % of y): IV and OE recover ``a`` within 0.02, LS does not."""
    rng = np.random.default_rng(1)
    u = rng.standard_normal(2000)
    x = signal.lfilter([0.0, 0.5, 0.25], [1.0, -1.5, 0.7], u)
    y = x + 0.1 * rng.standard_normal(u.size)
    truth = np.array([1.0, -1.5, 0.7])
    ls = fit_model("ls", u, y)
    assert np.max(np.abs(ls.a - truth)) > 0.02
    for estimator in ("iv", "oe"):
        fit = fit_model(estimator, u, y)
        assert np.max(np.abs(fit.a - truth)) < 0.02, estimator
        assert np.max(np.abs(fit.b - [0.5, 0.25])) < 0.02, estimator


def test_unknown_estimator_is_a_clear_error():
    t = np.arange(100) * 1e-3
    u = np.where(t > 0.01, 1.0, 0.0)
    with pytest.raises(ValueError, match="estimator must be one of ls, iv, oe, got 'ml'"):
        identify(t, u, u, estimator="ml")
    with pytest.raises(ValueError, match="got 'ml'"):
        fit_model("ml", u, u)


def test_sysid_takes_the_estimator_by_name():
    from experiments.framework.config import build_config
    from experiments.sysid.config import SysidConfig

    assert build_config(SysidConfig, sets=["estimator=iv"]).estimator == "iv"
    with pytest.raises(ValueError, match="estimator"):
        build_config(SysidConfig, sets=["estimator=ml"])


# --- the model period longer than the record's (a 1 ms servo, a 10 ms model) ---------------

_J, _B, _K, _T = 3e-3, 0.05, 1.0, 1e-3
_TRUTH = np.sort_complex(np.roots([_J, _B, _K]))


def _prbs_record(hold_ticks: int, n: int = 20000, seed: int = 3):
    """A +-0.1 N m PRBS held ``hold_ticks`` ticks of 1 ms through the exact zero-order hold of
    ``1 / (J s^2 + B s + K)`` (python-control, at the 1 ms tick)."""
    import control

    rng = np.random.default_rng(seed)
    u = np.repeat(np.where(rng.random(n // hold_ticks) < 0.5, -0.1, 0.1), hold_ticks)
    t = np.arange(u.size) * _T
    plant = control.sample_system(control.tf([1.0], [_J, _B, _K]), _T, method="zoh")
    return t, u, control.forced_response(plant, t, u).outputs


def _pole_error(poles) -> float:
    return float(np.max(np.abs(np.sort_complex(poles) - _TRUTH) / np.abs(_TRUTH)))


@pytest.mark.parametrize("estimator", ["ls", "iv", "oe"])
def test_a_1ms_input_is_refused_at_a_10ms_model_and_a_held_one_is_exact(estimator):
    """Decimating a PRBS that changes every tick aliases it: refused in one line naming the
    condition. The same plant driven by a PRBS held over 10 ms is identified at 10 ms to
    rounding by every estimator (the zero-order hold at 10 ms is then exact)."""
    t, u, y = _prbs_record(1)
    with pytest.raises(ValueError, match=r"sample_time_s=0.01 is 10 record periods, but the "
                       r"torque is not held over each model period \(it changes within the "
                       r"one starting at t = 0 s"):
        identify(t, u, y, sample_time_s=0.01, estimator=estimator)
    t, u, y = _prbs_record(10)
    assert _pole_error(identify(t, u, y, sample_time_s=0.01,
                                estimator=estimator).continuous_poles) < 1e-9


def test_one_tick_off_the_hold_is_refused_and_names_its_period():
    """The check's edge: a 10 ms-held input with one tick changed inside one period."""
    t, u, y = _prbs_record(10)
    u = u.copy()
    u[4003] += 1e-9
    with pytest.raises(ValueError, match=r"the one starting at t = 4 s, 1 of"):
        identify(t, u, y, sample_time_s=0.01)
    identify(t, u, y, sample_time_s=0.001)          # at the record's own period: no hold


@pytest.mark.parametrize(("estimator", "low", "high"),
                         [("ls", 0.03, 0.2), ("iv", 0.0, 0.01), ("oe", 0.0, 0.01)])
def test_anti_alias_means_of_a_1ms_input_at_a_10ms_model(estimator, low, high):
    """``anti_alias``: the input's mean over each model period. The within-period content
    left out acts as coloured equation noise: least squares is biased by it (3-20 %),
    instrumental variables and output error stay within 1 % of the true poles."""
    t, u, y = _prbs_record(1)
    error = _pole_error(identify(t, u, y, sample_time_s=0.01, estimator=estimator,
                                 anti_alias=True).continuous_poles)
    assert low < error < high


def test_an_unstable_iterate_is_reflected_from_just_outside_the_unit_circle():
    """The output-error and IV iterations simulate the last model with its unstable roots
    reflected inside (``z -> 1 / conj(z)``), from any radius above 1: 1.02 becomes 1/1.02, and
    a root inside is kept."""
    from experiments.analysis.estimators import _stabilised

    a = np.poly([1.02, 0.5])
    roots = np.sort(np.roots(_stabilised(a)).real)
    np.testing.assert_allclose(roots, [0.5, 1 / 1.02], rtol=1e-12)
    inside = np.poly([0.99, 0.5])
    np.testing.assert_array_equal(_stabilised(inside), inside)
