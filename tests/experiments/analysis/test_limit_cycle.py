"""Tests of :mod:`experiments.analysis.limit_cycle`: the stable / limit-cycle / diverged verdict.

References written here, none of them the detector's own output:

- synthetic signals whose amplitude, frequency and envelope are known in closed form (sines,
  exponentially growing and decaying sines ``exp(sigma t) sin(w t)``, whose growth rate is
  ``sigma`` and growth ratio over a window of length ``W`` is ``exp(sigma W)``; beats, square
  waves, transients);
- the Hopf normal form ``r' = r (mu - r**2)``, ``theta' = omega``: for ``mu > 0`` its limit cycle
  is the circle ``r = sqrt(mu)`` travelled at exactly ``omega / (2 pi)`` Hz; for ``mu < 0`` the
  origin is a stable focus;
- the Van der Pol oscillator ``x'' - mu (1 - x**2) x' + x = 0``, whose limit cycle for small
  ``mu`` has amplitude ``2 + mu**2 / 96 + O(mu**4)`` and angular frequency
  ``1 - mu**2 / 16 + 17 mu**4 / 3072 + ...`` (Poincare-Lindstedt; Andersen and Geer 1982).

Both ODEs are integrated with ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-9, atol 1e-12).
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from experiments.analysis import limit_cycle
from experiments.analysis.limit_cycle import STATUSES, LimitCycleVerdict, detect_limit_cycle

SINE_AMPLITUDE_RTOL = 0.01     # required accuracy of the amplitude of a sampled sine
SINE_FREQUENCY_RTOL = 0.005    # ... and of its frequency


def sine(t, amplitude, frequency_hz, phase=0.4, offset=0.0):
    return offset + amplitude * np.sin(2.0 * np.pi * frequency_hz * t + phase)


def window_growth(sigma, t):
    """Growth of ``exp(sigma t)`` over the samples of the default window (second half of ``t``)."""
    inside = t[t >= 0.5 * (t[0] + t[-1])]
    return math.exp(sigma * (inside[-1] - inside[0]))


def hopf_radius(mu, r0, t):
    """Exact radius of the Hopf normal form (``u = r**2`` obeys ``u' = 2 u (mu - u)``)."""
    growth = np.exp(2.0 * mu * t)
    return np.sqrt(mu * r0**2 * growth / (mu + r0**2 * (growth - 1.0)))


def hopf(mu, omega):
    def rhs(_, z):
        x, y = z
        r2 = x * x + y * y
        return [mu * x - omega * y - x * r2, omega * x + mu * y - y * r2]
    return rhs


def van_der_pol(mu):
    def rhs(_, z):
        x, v = z
        return [v, mu * (1.0 - x * x) * v - x]
    return rhs


def integrate(rhs, z0, duration_s, dt_s):
    t = np.arange(0.0, duration_s, dt_s)
    sol = solve_ivp(rhs, (0.0, t[-1]), z0, method="DOP853", t_eval=t, rtol=1e-9, atol=1e-12)
    assert sol.success, sol.message
    return sol.t, sol.y[0]


# --- synthetic signals ---------------------------------------------------------------------

@pytest.mark.parametrize("amplitude", [1e-3, 1.0, 50.0])
@pytest.mark.parametrize(("frequency_hz", "rate_hz", "duration_s"), [
    (0.5, 100.0, 40.0),        # 200 samples per cycle, 10 cycles in the window
    (7.3, 1000.0, 6.0),        # 137 samples per cycle
    (31.2, 1000.0, 2.0),       # the seed's buzz band at the servo rate: 32 samples per cycle
    (31.2, 400.0, 2.0),        # coarse: 12.8 samples per cycle
])
def test_sine_amplitude_and_frequency(amplitude, frequency_hz, rate_hz, duration_s):
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    x = sine(t, amplitude, frequency_hz, phase=1.3, offset=0.7 * amplitude)
    v = detect_limit_cycle(t, x, min_amplitude=1e-3 * amplitude)
    assert v.status == "limit_cycle", v.cause
    assert v.amplitude == pytest.approx(amplitude, rel=SINE_AMPLITUDE_RTOL)
    assert v.frequency_hz == pytest.approx(frequency_hz, rel=SINE_FREQUENCY_RTOL)
    assert v.growth_ratio == pytest.approx(1.0, abs=0.01)
    assert "disagrees" not in v.cause and "irregular" not in v.cause


@pytest.mark.parametrize(("amplitude", "frequency_hz", "highpass_hz"), [
    (0.01, 31.2, 3.0),
    (0.002, 31.2, 3.0),
    (0.01, 7.3, 1.0),
])
def test_sine_on_slow_ramp_needs_the_highpass(amplitude, frequency_hz, highpass_hz):
    """A 0.17 Hz drift (the seed's torque-ramp rate) plus a ramp, 50-250x the oscillation."""
    t = np.arange(0.0, 20.0, 1e-3)
    drift = 0.5 * np.sin(2.0 * np.pi * 0.17 * t + 1.0) + 0.3 * t
    x = drift + sine(t, amplitude, frequency_hz)
    v = detect_limit_cycle(t, x, min_amplitude=1e-4, highpass_hz=highpass_hz, unit="rad")
    assert v.status == "limit_cycle", v.cause
    assert v.amplitude == pytest.approx(amplitude, rel=SINE_AMPLITUDE_RTOL)
    assert v.frequency_hz == pytest.approx(frequency_hz, rel=SINE_FREQUENCY_RTOL)
    # without the high-pass the linear detrend leaves the drift, which hides the cycle from
    # the crossings; the drift is then removed below 2 Hz and the cycle still found (issue 21:
    # a cycle on a drift was called stable)
    without = detect_limit_cycle(t, x, min_amplitude=1e-4)
    assert without.status == "limit_cycle", without.cause
    assert "under a drift" in without.cause


@pytest.mark.parametrize(("sigma", "status", "word"), [
    (-0.2, "stable", "decaying"),
    (-0.6, "stable", "decaying"),
    (0.2, "diverged", "growing"),
    (0.6, "diverged", "growing"),
])
def test_exponential_envelope(sigma, status, word):
    """``exp(sigma t) sin(w t)``: the fitted rate is ``sigma`` (the model is exact, so to
    rounding), the growth ratio ``exp(sigma W)`` and the amplitude of a decay its envelope at
    the window's end."""
    frequency_hz = 7.3
    t = np.arange(0.0, 20.0, 1e-3)
    x = np.exp(sigma * t) * sine(t, 0.05, frequency_hz)
    v = detect_limit_cycle(t, x, min_amplitude=1e-4)
    assert v.status == status, v.cause
    assert word in v.cause
    assert v.growth_rate_per_s == pytest.approx(sigma, abs=1e-9)
    assert v.growth_rate_se_per_s < 1e-9
    assert v.growth_ratio == pytest.approx(window_growth(sigma, t), rel=1e-6)
    assert v.frequency_hz == pytest.approx(frequency_hz, rel=SINE_FREQUENCY_RTOL)
    if status == "diverged":
        assert math.isnan(v.amplitude)
    else:
        assert v.amplitude == pytest.approx(0.05 * math.exp(sigma * t[-1]), rel=1e-6)


@pytest.mark.parametrize("std", [1e-6, 1e-5])
def test_white_noise_below_threshold_is_stable(std):
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 10.0, 1e-3)
    x = 0.3 + std * rng.standard_normal(t.size)
    v = detect_limit_cycle(t, x, min_amplitude=1e-4)
    assert v.status == "stable", v.cause
    assert 0.0 < v.amplitude < 1e-4
    assert math.isnan(v.frequency_hz) and math.isnan(v.growth_ratio)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("index", [1234, 5000, 9999])
def test_non_finite_sample_diverges_at_its_time(bad, index):
    t = np.arange(0.0, 10.0, 1e-3)
    x = sine(t, 0.01, 31.2)
    x[index] = bad
    x[index + 1 :] = np.nan
    v = detect_limit_cycle(t, x, min_amplitude=1e-4)
    assert v.status == "diverged"
    assert f"t={t[index]:.3f} s" in v.cause
    assert math.isnan(v.amplitude) and math.isnan(v.frequency_hz)


@pytest.mark.parametrize("x", [
    np.full(2000, 0.0),
    np.full(2000, -1234.5),
    2.0 + 0.5 * np.arange(2000) * 1e-3,        # an exact ramp: detrended away
])
def test_constant_or_ramp_is_stable(x):
    t = np.arange(x.size) * 1e-3
    v = detect_limit_cycle(t, x, min_amplitude=1e-6)
    assert v.status == "stable", v.cause
    assert v.amplitude < 1e-12
    assert math.isnan(v.frequency_hz)


def test_constant_reports_zero_amplitude():
    t = np.arange(1000) * 1e-3
    assert detect_limit_cycle(t, np.full(1000, 3.0), min_amplitude=1e-6).amplitude == 0.0


def test_divergence_amplitude_guards_the_whole_record():
    t = np.arange(0.0, 4.0, 1e-3)
    x = sine(t, 1.0, 5.0) * (t < 1.0)          # large only in the first half
    v = detect_limit_cycle(t, x, min_amplitude=1e-4, divergence_amplitude=0.5)
    assert v.status == "diverged"
    first = t[np.argmax(np.abs(x) > 0.5)]
    assert f"t={first:.3f} s" in v.cause and "divergence_amplitude" in v.cause
    assert detect_limit_cycle(t, x, min_amplitude=1e-4).status == "stable"


def test_non_oscillatory_growth_is_drift_unless_it_leaves_the_divergence_bound():
    t = np.arange(0.0, 10.0, 1e-3)
    x = np.exp(0.8 * t)
    v = detect_limit_cycle(t, x, min_amplitude=1e-4)
    assert v.status == "stable"
    assert "non-oscillatory drift" in v.cause
    assert detect_limit_cycle(t, x, min_amplitude=1e-4, divergence_amplitude=1e3).status \
        == "diverged"


@pytest.mark.parametrize(("min_cycles", "status"), [(2, "limit_cycle"), (4, "undetermined")])
def test_min_cycles(min_cycles, status):
    t = np.arange(0.0, 8.0, 1e-3)               # 3.2 cycles in the window (4 s, 0.8 Hz)
    v = detect_limit_cycle(t, sine(t, 0.1, 0.8), min_amplitude=1e-4, min_cycles=min_cycles)
    assert v.status == status, v.cause
    assert v.amplitude == pytest.approx(0.1, rel=SINE_AMPLITUDE_RTOL)
    if status == "undetermined":     # too short to decide: never "stable" (issue 21)
        assert "min_cycles=4" in v.cause and v.cause.startswith("too short")


def test_window_selects_the_analysed_part():
    t = np.arange(0.0, 10.0, 1e-3)
    x = sine(t, 0.02, 12.0) * (t < 5.0)        # oscillates, then rests
    assert detect_limit_cycle(t, x, min_amplitude=1e-4).status == "stable"
    v = detect_limit_cycle(t, x, min_amplitude=1e-4, window=(0.5, 4.5))
    assert v.status == "limit_cycle"
    assert v.amplitude == pytest.approx(0.02, rel=SINE_AMPLITUDE_RTOL)
    assert v.frequency_hz == pytest.approx(12.0, rel=SINE_FREQUENCY_RTOL)


def test_broadband_motion_is_flagged():
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 10.0, 1e-3)
    v = detect_limit_cycle(t, 1e-2 * rng.standard_normal(t.size), min_amplitude=1e-4)
    # no spectral line stands out of white noise: undetermined (it was a "limit_cycle" with
    # irregular periods, the misreading of noise issue 21 names), never stable
    assert v.status == "undetermined", v.cause
    assert "no spectral line" in v.cause


# --- oscillators with known limit cycles ---------------------------------------------------

@pytest.mark.parametrize(("mu", "frequency_hz"), [(0.25, 1.0), (1.0, 4.0), (4.0, 15.0)])
@pytest.mark.parametrize("start", ["inside", "outside"])
def test_hopf_limit_cycle(mu, frequency_hz, start):
    """Radius ``sqrt(mu)``, frequency ``omega / 2 pi``, both exact.

    From ``r0 = 0.1 sqrt(mu)`` the relative radius error is ``49.5 exp(-2 mu t)``
    (:func:`hopf_radius`), below 1e-5 by ``t = 8 / mu``, where the default window (the second
    half of ``16 / mu`` s) starts. Sampled at 50 points per cycle, the parabolic peak
    refinement errs by at most about ``6e-6``.
    """
    r0 = (0.1 if start == "inside" else 2.0) * math.sqrt(mu)
    t, x = integrate(hopf(mu, 2.0 * np.pi * frequency_hz), [r0, 0.0], 16.0 / mu,
                     1.0 / (50.0 * frequency_hz))
    v = detect_limit_cycle(t, x, min_amplitude=1e-4)
    assert v.status == "limit_cycle", v.cause
    assert v.amplitude == pytest.approx(math.sqrt(mu), rel=1e-5)
    assert v.frequency_hz == pytest.approx(frequency_hz, rel=1e-7)
    assert v.growth_ratio == pytest.approx(1.0, abs=1e-5)


@pytest.mark.parametrize(("mu", "word"), [(-0.5, "below min_amplitude"), (-0.05, "decaying")])
def test_hopf_stable_focus(mu, word):
    """From ``r0 = 1`` the exact radius is under 1e-4 throughout the window (20-40 s) for
    mu = -0.5 and still ringing down for mu = -0.05, where ``r' = r (mu - r**2)`` makes the
    local rate ``mu - r**2``, between its values at the window's ends."""
    frequency_hz = 2.0
    t, x = integrate(hopf(mu, 2.0 * np.pi * frequency_hz), [1.0, 0.0], 40.0, 5e-3)
    v = detect_limit_cycle(t, x, min_amplitude=1e-4)
    assert v.status == "stable", v.cause
    assert word in v.cause
    if mu == -0.05:
        r_first, r_last = hopf_radius(mu, 1.0, np.array([20.0, 40.0]))
        assert mu - r_first**2 < v.growth_rate_per_s < mu - r_last**2
        # one exponential through an envelope whose rate changes by r_first**2 - r_last**2
        # (0.0065 1/s) over the window W = 20 s: off at its end by about that times W / 8
        assert v.amplitude == pytest.approx(hopf_radius(mu, 1.0, t[-1]), rel=0.02)
        assert v.frequency_hz == pytest.approx(frequency_hz, rel=1e-5)
    else:
        assert v.amplitude < hopf_radius(mu, 1.0, 20.0)


@pytest.mark.parametrize("x0", [0.5, 3.0])
def test_van_der_pol_small_mu(x0):
    """mu = 0.1: the O(mu**2) corrections are 1.0e-4 in amplitude and -6.25e-4 in frequency
    (relative); the next terms are 1.9e-7 and 5.5e-7, so the tolerances below (1e-5 absolute,
    1e-5 relative) resolve the mu**2 terms by a factor of 10 and more.

    The cycle attracts at rate ``mu`` (averaged amplitude equation ``a' = mu a (1 - a**2/4) / 2``),
    so after the 200 s before the window the start is forgotten to ``exp(-20)``.
    """
    mu = 0.1
    t, x = integrate(van_der_pol(mu), [x0, 0.0], 400.0, 0.02)
    v = detect_limit_cycle(t, x, min_amplitude=1e-4)
    assert v.status == "limit_cycle", v.cause
    assert v.amplitude == pytest.approx(2.0 + mu**2 / 96.0, abs=1e-5)
    assert v.frequency_hz == pytest.approx((1.0 - mu**2 / 16.0) / (2.0 * np.pi), rel=1e-5)
    assert abs(2.0 * np.pi * v.frequency_hz - 1.0) > mu**2 / 32.0


# --- the verdict object --------------------------------------------------------------------

@pytest.mark.parametrize("x", [
    np.full(1000, 1.0),
    sine(np.arange(1000) * 1e-3, 0.1, 20.0),
    np.where(np.arange(1000) > 700, np.nan, 0.0),
])
def test_as_dict_is_json(x):
    t = np.arange(x.size) * 1e-3
    v = detect_limit_cycle(t, x, min_amplitude=1e-4)
    d = v.as_dict()
    assert set(d) == {"status", "amplitude", "frequency_hz", "growth_ratio", "cause",
                      "growth_rate_per_s", "growth_rate_se_per_s", "saturated_amplitude",
                      "saturation_onset_s", "cycle_start_s", "cycle_end_s"}
    assert d["status"] in STATUSES
    json.dumps(d, allow_nan=False)
    for key in ("amplitude", "frequency_hz", "growth_ratio", "growth_rate_per_s",
                "growth_rate_se_per_s"):
        value = getattr(v, key)
        assert d[key] == (value if math.isfinite(value) else None)


def test_verdict_rejects_unknown_status():
    with pytest.raises(ValueError, match="'oscillating'"):
        LimitCycleVerdict("oscillating", 1.0, 1.0, 1.0, "")


# --- bad arguments -------------------------------------------------------------------------

T = np.arange(0.0, 10.0, 1e-3)
X = sine(T, 0.01, 31.2)


def jittered():
    t = T.copy()
    t[5000] += 0.5e-3
    return t


@pytest.mark.parametrize(("t", "x", "kwargs", "message"), [
    (T, X[:-1], {}, "len(t)=10000 and len(x)=9999"),
    (T, X.reshape(100, 100), {}, "(100, 100)"),
    (T[:10], X[:10], {}, "10 samples"),
    (T[::-1], X, {}, "strictly increasing"),
    (jittered(), X, {}, "t[5000]-t[4999]=0.0015"),
    (np.where(T > 5, np.nan, T), X, {}, "t[5001]=nan"),
    (T, X, {"window": (0.0, 20.0)}, "window (0.0, 20.0) lies outside"),
    (T, X, {"window": (-1.0, 5.0)}, "window (-1.0, 5.0) lies outside"),
    (T, X, {"window": (6.0, 3.0)}, "(6.0, 3.0)"),
    (T, X, {"window": (5.0, 5.005)}, "holds 6 samples"),
    (T, X, {"window": (1.0, 2.0, 3.0)}, "(1.0, 2.0, 3.0)"),
    (T, X, {"window": 5.0}, "got 5.0"),
    (T, X, {"min_amplitude": 0.0}, "min_amplitude must be a positive finite number, got 0.0"),
    (T, X, {"min_amplitude": -1e-4}, "got -0.0001"),
    (T, X, {"min_amplitude": np.nan}, "got nan"),
    (T, X, {"min_amplitude": np.inf}, "got inf"),
    (T, X, {"min_amplitude": "1e-4"}, "got '1e-4'"),
    (T, X, {"divergence_amplitude": 1e-5}, "divergence_amplitude must be a number above "
                                           "min_amplitude (0.0001), got 1e-05"),
    (T, X, {"rate_tolerance_per_s": 0.0}, "rate_tolerance_per_s must be a positive finite "
                                          "number (1/s), got 0.0"),
    (T, X, {"rate_tolerance_per_s": -0.25}, "got -0.25"),
    (T, X, {"min_cycles": 0}, "min_cycles must be an integer of at least 1, got 0"),
    (T, X, {"min_cycles": 2.5}, "got 2.5"),
    (T, X, {"min_cycles": True}, "got True"),
    (T, X, {"highpass_hz": 0.0}, "highpass_hz must be a number between 0 and the Nyquist "
                                 "frequency 500 Hz, got 0.0"),
    (T, X, {"highpass_hz": 600.0}, "got 600.0"),
    (T, X, {"highpass_hz": 0.25}, "highpass_hz=0.25 leaves 0 samples"),
])
def test_bad_arguments_name_the_value(t, x, kwargs, message):
    kwargs = {"min_amplitude": 1e-4, **kwargs}
    with pytest.raises(ValueError, match=re.escape(message)):
        detect_limit_cycle(t, x, **kwargs)


def test_min_amplitude_is_required_and_unknown_keywords_raise():
    with pytest.raises(TypeError, match="min_amplitude"):
        detect_limit_cycle(T, X)
    with pytest.raises(TypeError, match="min_amplitud"):
        detect_limit_cycle(T, X, min_amplitud=1e-4)
    with pytest.raises(TypeError):
        detect_limit_cycle(T, X, 1e-4)


# --- growth rates: the reference cases, and each threshold at its edge --------------------

T4 = np.arange(0.0, 4.0, 1e-3)                 # a 4 s record at 1 kHz


@pytest.mark.parametrize(("sigma", "status", "word"), [
    (0.1, "diverged", "growing"),
    (-0.1, "stable", "decaying"),
    (0.0, "limit_cycle", "sustained"),
])
def test_a_rate_of_a_tenth_per_second_is_resolved(sigma, status, word):
    """A 12 Hz sine on the default window (2 s) of a 4 s record: the rate is exact."""
    v = detect_limit_cycle(T4, np.exp(sigma * T4) * sine(T4, 0.01, 12.0), min_amplitude=1e-4)
    assert v.status == status, v.cause
    assert word in v.cause
    assert v.growth_rate_per_s == pytest.approx(sigma, abs=1e-9)


@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize(("rate", "sustained"), [(0.07, False), (0.035, True)])
def test_rate_tolerance_at_its_edge(sign, rate, sustained):
    """The default tolerance 0.05 1/s sits between 0.035 (sustained) and 0.07 (growing or
    decaying): doubling it (0.1) calls 0.07 sustained, halving it (0.025) calls 0.035 not."""
    x = np.exp(sign * rate * T4) * sine(T4, 0.01, 12.0)
    v = detect_limit_cycle(T4, x, min_amplitude=1e-4)
    expected = "limit_cycle" if sustained else ("diverged" if sign > 0 else "stable")
    assert v.status == expected, v.cause


@pytest.mark.parametrize("duration_s", [2.0, 4.0, 16.0])
@pytest.mark.parametrize(("rate", "status"), [(0.07, "diverged"), (0.035, "limit_cycle"),
                                              (-0.07, "stable")])
def test_verdict_does_not_depend_on_the_window_length(duration_s, rate, status):
    """Windows of 1, 2 and 8 s: the amplitude changes by 3.6 % to 75 % over them, the verdict
    not at all (the old relative tolerance called all 1 s windows sustained)."""
    t = np.arange(0.0, duration_s, 1e-3)
    v = detect_limit_cycle(t, np.exp(rate * t) * sine(t, 0.01, 12.0), min_amplitude=1e-4)
    assert v.status == status, v.cause
    assert v.growth_rate_per_s == pytest.approx(rate, abs=1e-9)


@pytest.mark.parametrize(("ratio", "status"), [(0.14, "diverged"), (0.07, "limit_cycle")])
def test_mode_fraction_at_its_edge(ratio, status):
    """A 12 Hz limit cycle with a 20 Hz mode growing at 0.2 1/s that ends at ``ratio`` of it:
    judged (growing) at 14 % of the largest mode, ignored at 7 %; with ``_MODE_FRACTION``
    doubled (0.2) the 14 % mode is ignored, halved (0.05) the 7 % one is judged."""
    growing = ratio * 0.01 * np.exp(0.2 * (T4 - T4[-1])) * sine(T4, 1.0, 20.0, phase=0.1)
    v = detect_limit_cycle(T4, sine(T4, 0.01, 12.0) + growing, min_amplitude=1e-4)
    assert v.status == status, v.cause


@pytest.mark.parametrize(("amplitude", "status"), [(1.4e-3, "limit_cycle"), (0.7e-3, "stable")])
def test_min_amplitude_at_its_edge(amplitude, status):
    v = detect_limit_cycle(T4, sine(T4, amplitude, 12.0), min_amplitude=1e-3)
    assert v.status == status, v.cause


@pytest.mark.parametrize(("second_hz", "second"), [(13.0, 1.0), (14.5, 0.6), (31.0, 0.3)])
def test_beats_of_undamped_tones_are_sustained(second_hz, second):
    """Two undamped tones 1 to 19 Hz apart, equal or not: two modes of rate 0."""
    x = sine(T4, 0.01, 12.0) + sine(T4, 0.01 * second, second_hz, phase=2.0)
    v = detect_limit_cycle(T4, x, min_amplitude=1e-4)
    assert v.status == "limit_cycle", v.cause
    assert abs(v.growth_rate_per_s) < 1e-6


def test_beats_of_decaying_modes_decay():
    x = np.exp(-0.3 * T4) * (sine(T4, 0.01, 12.0) + sine(T4, 0.01, 13.0, phase=2.0))
    v = detect_limit_cycle(T4, x, min_amplitude=1e-4)
    assert v.status == "stable" and "decaying" in v.cause, v.cause
    assert v.growth_rate_per_s == pytest.approx(-0.3, abs=1e-6)


@pytest.mark.parametrize("transient_hz", [5.0, 12.0, 30.0])
def test_limit_cycle_under_a_decaying_transient(transient_hz):
    """A 12 Hz cycle of 0.01 under a transient 20x larger at the start, decaying at 3 1/s
    (at the window's start 0.05 of its size, at its end 1e-4): the cycle is found, with its
    amplitude to 1 % once the transient mode is subtracted."""
    transient = 0.2 * np.exp(-3.0 * T4) * sine(T4, 1.0, transient_hz, phase=1.0)
    v = detect_limit_cycle(T4, sine(T4, 0.01, 12.0) + transient, min_amplitude=1e-4)
    assert v.status == "limit_cycle", v.cause
    assert v.amplitude == pytest.approx(0.01, rel=0.01)
    assert v.frequency_hz == pytest.approx(12.0, rel=SINE_FREQUENCY_RTOL)


def test_square_cycle_is_sustained():
    """A relay-like (saturated) cycle: odd harmonics 1/3, 1/5, ... are modes of rate 0. (The
    parabolic refinement over-reads the corner of a flat top by about 1 %.)"""
    x = 0.01 * np.clip(4.0 * np.sin(2.0 * np.pi * 12.0 * T4), -1.0, 1.0)
    v = detect_limit_cycle(T4, x, min_amplitude=1e-4)
    assert v.status == "limit_cycle", v.cause
    assert v.amplitude == pytest.approx(0.01, rel=0.02)
    assert abs(v.growth_rate_per_s) < 0.01


def damped_ramp_response(t, ramp_s, frequency_hz=2.25, zeta=0.13):
    """Exact response of ``x'' + 2 zeta w x' + w**2 x = w**2 u`` to a triangle ``u`` of unit
    height and half-period ``ramp_s`` (superposed ramp responses, Ogata 2010 sec. 5-3)."""
    w = 2.0 * np.pi * frequency_hz
    wd = w * math.sqrt(1.0 - zeta**2)

    def ramp(tt):                 # response to u = tt (tt >= 0), zero before
        tt = np.clip(tt, 0.0, None)
        phi = 2.0 * math.atan2(wd, -zeta * w)
        return tt - 2.0 * zeta / w + np.exp(-zeta * w * tt) * np.sin(wd * tt + phi) / wd
    out = np.zeros_like(t)
    for k, c in enumerate([1.0, -2.0, 2.0, -2.0, 2.0]):
        out += c * ramp(t - k * ramp_s) / ramp_s
    return out


@pytest.mark.parametrize("highpass_hz", [None, 1.0])
def test_forced_response_to_a_slow_ramp_is_no_limit_cycle(highpass_hz):
    """A lightly damped 2.25 Hz mode (the seed's elbow at full co-contraction) driven by a
    triangle of 3 s half-period, the window ending at a corner: each corner rings the mode,
    which decays; no limit cycle, no divergence, with or without the high-pass."""
    t = np.arange(0.0, 9.0, 1e-3)
    x = 0.2 * damped_ramp_response(t, 3.0)
    v = detect_limit_cycle(t, x, min_amplitude=1e-4, window=(3.5, 6.0), highpass_hz=highpass_hz,
                           edge_s=0.25 if highpass_hz else None)
    assert v.status == "stable", v.cause


@pytest.mark.parametrize("seed", range(3))
def test_a_window_of_few_samples_fits_no_more_unknowns_than_samples(seed):
    """20 samples (a run cut short, as the elbow's at 5 ms steps): the damped-mode fit adds
    modes only while it has at least as many samples as unknowns (Levenberg-Marquardt needs
    that), and the detector gives a verdict instead of scipy's ValueError."""
    from experiments.analysis.damped_modes import fit_damped_modes

    rng = np.random.default_rng(seed)
    t = np.arange(20) * 5e-3
    y = rng.standard_normal(20)
    modes = fit_damped_modes(t, y - y.mean(), 5e-3, 1.0 / (t[-1] - t[0]))
    assert 2 < modes.params.size <= y.size
    verdict = detect_limit_cycle(t, y, min_amplitude=1e-6, window=(0.0, float(t[-1])))
    assert verdict.status in STATUSES


def _friction_ring_down(stop=1.85, second=3e-4):
    """A 25 Hz ring-down whose envelope falls linearly from 1.5 mrad at 1.2 s to rest at
    ``stop`` (Coulomb friction stops it in finite time), with a 13 Hz mode of ``second`` that
    stops with it: the shape of the PHANToM's ring-down after a dither burst."""
    t = np.arange(0.0, 2.0, 1e-3)
    on = np.clip((stop - t) / (stop - 1.2), 0.0, None)
    x = 1.5e-3 * on * np.sin(2 * np.pi * 25.0 * t + 0.4) + second * (t < stop) * np.sin(
        2 * np.pi * 13.0 * t)
    return t, x


RING = dict(window=(1.45, 1.95), highpass_hz=5.0, edge_s=0.6)


@pytest.mark.parametrize("stop, second, before", [(1.8, 3e-4, "diverged"),
                                                  (1.85, 2e-4, "limit_cycle")])
def test_an_oscillation_that_died_out_in_the_window_is_stable(stop, second, before,
                                                              monkeypatch):
    """Step 7: at rest over the window's last quarter, it is stable whatever its fitted rate;
    without the rule (its tail the whole window, whose peak is above ``min_amplitude``) the
    unresolved fit reads these as ``before`` (as in the detector bench's 'friction ring-down'
    family)."""
    t, x = _friction_ring_down(stop, second)
    v = detect_limit_cycle(t, x, min_amplitude=5e-4, **RING)
    assert v.status == "stable" and v.cause.startswith("decaying oscillation that died out")
    assert v.amplitude < 5e-4
    monkeypatch.setattr(limit_cycle, "_TAIL", 1.0)
    assert detect_limit_cycle(t, x, min_amplitude=5e-4, **RING).status == before


def test_died_out_rule_held_at_its_edge():
    """The rule compares the residual's peak over the last quarter with ``min_amplitude``:
    just above that peak the oscillation has died out; just below it, it has not."""
    t, x = _friction_ring_down(1.85)
    tail = detect_limit_cycle(t, x, min_amplitude=5e-4, **RING).amplitude
    assert "died out" in detect_limit_cycle(t, x, min_amplitude=tail * (1 + 1e-9),
                                            **RING).cause
    assert "died out" not in detect_limit_cycle(t, x, min_amplitude=tail * (1 - 1e-9),
                                                **RING).cause


def test_a_cycle_just_above_min_amplitude_never_dies_out():
    t = np.arange(0.0, 2.0, 1e-3)
    x = sine(t, 5.05e-4, 25.0)
    v = detect_limit_cycle(t, x, min_amplitude=5e-4, **RING)
    assert v.status == "limit_cycle"


def _unfinished_ring_down(tone):
    """A 25.5 Hz ring-down of 3 mrad whose linear envelope reaches rest at 2.0 s, after the
    window, over a sustained 13 Hz tone of amplitude ``tone``."""
    t = np.arange(0.0, 2.0, 1e-3)
    ring = 3e-3 * np.clip((2.0 - t) / 0.8, 0.0, None) * np.sin(2 * np.pi * 25.5 * t + 0.4)
    return t, ring + tone * np.sin(2 * np.pi * 13.0 * t)


@pytest.mark.parametrize("tone", [0.0, 3e-4, 4e-4])
def test_what_does_not_decay_below_min_amplitude_is_no_cycle(tone):
    """Step 7's second rule: the ring-down is not at rest at the window's end, the fit splits
    its linear envelope into close modes of unresolved rate, and only the tone (below
    ``min_amplitude`` 0.5 mrad) lasts: stable, with the lasting part measured within 15 % of
    the tone (0.269 for 0.3 mrad, 0.369 for 0.4, measured). Without the rule 0.3 and 0.4 mrad were
    read as limit cycles (measured; the detector bench's 'unfinished' ring-downs)."""
    t, x = _unfinished_ring_down(tone)
    v = detect_limit_cycle(t, x, min_amplitude=5e-4, **RING)
    assert v.status == "stable" and v.cause.startswith("decaying oscillation")
    if tone:
        assert v.amplitude == pytest.approx(tone, rel=0.15)


def test_a_tone_above_min_amplitude_under_the_ring_down_is_still_a_cycle():
    t, x = _unfinished_ring_down(5.5e-4)
    assert detect_limit_cycle(t, x, min_amplitude=5e-4, **RING).status == "limit_cycle"


def test_lasting_modes_rule_held_at_its_edge():
    t, x = _unfinished_ring_down(4e-4)
    left = detect_limit_cycle(t, x, min_amplitude=5e-4, **RING).amplitude
    below = detect_limit_cycle(t, x, min_amplitude=left * (1 + 1e-9), **RING)
    above = detect_limit_cycle(t, x, min_amplitude=left * (1 - 1e-9), **RING)
    assert "does not decay" in below.cause and "does not decay" not in above.cause
