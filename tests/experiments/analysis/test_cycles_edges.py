"""The zero-crossing counter's hysteresis floor and the envelope rate's standard error, each
held at its edge against an independent computation."""

import math

import numpy as np
import pytest

from experiments.analysis.cycles import Cycles, envelope_rate, find_cycles


def _sine(amplitude: float, hz: float = 10.0, seconds: float = 1.0):
    t = np.arange(0.0, seconds, 1e-3)
    return t, amplitude * np.sin(2 * np.pi * hz * t + 0.3)


@pytest.mark.parametrize(("amplitude", "counted"), [(0.55, True), (0.45, False)])
def test_the_crossing_band_is_at_least_half_the_smallest_amplitude_wide(amplitude, counted):
    """The band's half-width is at least ``min_amplitude / 2``: a 10 Hz sine of 0.55 of
    ``min_amplitude`` crosses it (nine rising crossings after the first in 1 s), one of 0.45
    never does."""
    t, y = _sine(amplitude)
    cycles = find_cycles(t, y, min_amplitude=1.0)
    assert (cycles.up_s.size == 9) if counted else (cycles.up_s.size == 0)


def test_the_envelope_rates_standard_error_has_n_minus_two_degrees_of_freedom():
    """Against weighted least squares done by hand (weights ``a**2``, two parameters, so the
    residual variance over ``n - 2``): rate and standard error to rounding."""
    a = np.array([1.0, 0.8, 0.71, 0.52, 0.44])
    t = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    rate, se = envelope_rate(Cycles(np.zeros(0), np.zeros(0), a, t))
    w = np.sqrt(a ** 2)
    x = np.column_stack([np.ones_like(t), t]) * w[:, None]
    coef, rss, *_ = np.linalg.lstsq(x, np.log(a) * w, rcond=None)
    cov = float(rss[0]) / (a.size - 2) * np.linalg.inv(x.T @ x)
    assert rate == pytest.approx(coef[1], rel=1e-12)
    assert se == pytest.approx(math.sqrt(cov[1, 1]), rel=1e-12)
