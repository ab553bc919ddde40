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
from experiments.analysis.estimators import ESTIMATORS
from experiments.analysis.identification import identify
from experiments.arx_noise_study.run import ArxNoiseStudyConfig, study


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
    from experiments.sysid.trials import SysidConfig

    assert build_config(SysidConfig, sets=["estimator=iv"]).estimator == "iv"
    with pytest.raises(ValueError, match="estimator"):
        build_config(SysidConfig, sets=["estimator=ml"])
