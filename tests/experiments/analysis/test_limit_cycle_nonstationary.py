"""Tests of the non-stationary rules of :func:`experiments.analysis.limit_cycle.detect_limit_cycle`
(issue 21): saturation, a cycle that ends, undetermined records, the spectral frequency."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments.analysis import limit_cycle
from experiments.analysis.limit_cycle import FLOOR_COUNTS, detect_limit_cycle
from experiments.analysis.nonstationary import quantum, spectral_line

Q = 2.0 * math.pi / 4096 / 13.3          # the encoder's quantum at q1 (rad)
T = np.arange(0.0, 4.0, 1e-3)


def encoder(x, seed=0, jitter=0.3):
    rng = np.random.default_rng(seed)
    return Q * np.round((x + jitter * Q * rng.standard_normal(x.size)) / Q)


def test_quantum_is_found_only_on_a_lattice():
    assert quantum(encoder(0.01 * np.sin(2 * np.pi * 12 * T))) == pytest.approx(Q)
    assert quantum(0.01 * np.sin(2 * np.pi * 12 * T)) == 0.0


def test_frequency_of_a_12_hz_cycle_of_1_mrad_in_encoder_noise_within_2_percent():
    for seed in range(5):
        x = encoder(1e-3 * np.sin(2 * np.pi * 12.0 * T + seed), seed, jitter=1.0)
        v = detect_limit_cycle(T, x, min_amplitude=1e-4, unit="rad")
        assert v.status == "limit_cycle", v.cause
        assert v.frequency_hz == pytest.approx(12.0, rel=0.02)
        assert spectral_line(x[2000:] - x[2000:].mean(), 1e-3, 0.75).frequency_hz \
            == pytest.approx(12.0, rel=2e-3)


@pytest.mark.parametrize("jitter", [0.2, 1.0, 2.0])
def test_encoder_noise_alone_is_stable(jitter):
    v = detect_limit_cycle(T, encoder(np.full(T.size, 0.01), 1, jitter), min_amplitude=1e-4)
    assert v.status == "stable", v.cause


@pytest.mark.parametrize(("snr", "status"), [(limit_cycle.LINE_SNR * 0.9, "undetermined"),
                                             (limit_cycle.LINE_SNR * 1.1, "not undetermined")])
def test_line_snr_at_its_edge(snr, status, monkeypatch):
    """White noise of 1e-2 rad: its highest peak is a few times the median; the rule's
    threshold set just above or below that peak's ratio decides."""
    x = 1e-2 * np.random.default_rng(3).standard_normal(T.size)
    ratio = spectral_line(x[2000:] - x[2000:].mean(), 1e-3, 0.75).snr
    monkeypatch.setattr(limit_cycle, "LINE_SNR", ratio / snr * limit_cycle.LINE_SNR)
    v = detect_limit_cycle(T, x, min_amplitude=1e-4)
    assert (v.status == "undetermined") == (status == "undetermined"), v.cause


@pytest.mark.parametrize(("counts", "status"), [(FLOOR_COUNTS - 1.0, "undetermined"),
                                                (FLOOR_COUNTS + 1.0, "limit_cycle")])
def test_encoder_floor_at_its_edge(counts, status):
    x = encoder(counts * Q * np.sin(2 * np.pi * 12.0 * T), 2, jitter=0.0)
    v = detect_limit_cycle(T, x, min_amplitude=1e-4, unit="rad")
    assert v.status == status, v.cause


@pytest.mark.parametrize(("tail_s", "a_sat"), [(0.7, 0.05), (1.2, 0.1)])
def test_growth_then_saturation_is_a_limit_cycle(tail_s, a_sat):
    t_sat = T[-1] - tail_s
    growth = a_sat * np.exp(10.0 * (T - t_sat))
    u = growth / a_sat
    x = encoder(a_sat * u / (1 + u**4) ** 0.25 * np.sin(2 * np.pi * 12.0 * T))
    v = detect_limit_cycle(T, x, min_amplitude=1e-4, unit="rad")
    assert v.status == "limit_cycle", v.cause
    assert v.saturated_amplitude == pytest.approx(a_sat, rel=0.05)
    assert v.saturation_onset_s == pytest.approx(t_sat, abs=0.1)


def test_growth_without_saturation_stays_diverged():
    x = 1e-3 * np.exp(1.0 * T) * np.sin(2 * np.pi * 12.0 * T)
    v = detect_limit_cycle(T, x, min_amplitude=1e-4)
    assert v.status == "diverged", v.cause
    assert math.isnan(v.saturation_onset_s)


@pytest.mark.parametrize("t_off", [2.6, 3.4])
def test_a_cycle_that_ends_is_reported_with_its_interval(t_off):
    env = 0.05 * np.exp(-np.clip(T - t_off, 0.0, None) / 0.05)
    v = detect_limit_cycle(T, encoder(env * np.sin(2 * np.pi * 12.0 * T)), min_amplitude=1e-4)
    assert v.status == "limit_cycle", v.cause
    assert v.cycle_end_s == pytest.approx(t_off, abs=0.1)
    assert v.cycle_start_s == pytest.approx(2.0, abs=0.01)
    assert v.amplitude == pytest.approx(0.05, rel=0.05)


def test_a_ring_down_that_dies_out_is_not_an_ended_cycle():
    """No plateau: the envelope falls from the window's start (Coulomb friction's linear
    ring-down), so it is not a cycle that ended."""
    env = 0.05 * np.clip((3.5 - T) / 1.5, 0.0, None)
    v = detect_limit_cycle(T, env * np.sin(2 * np.pi * 12.0 * T), min_amplitude=1e-4)
    assert v.status == "stable" and v.cause.startswith("decaying"), v.cause
    assert math.isnan(v.cycle_end_s)


def test_constant_amplitude_chirp_is_a_limit_cycle():
    phase = 2 * np.pi * (12.0 * T + 0.5 * 8.0 / T[-1] * T**2)
    v = detect_limit_cycle(T, encoder(0.05 * np.sin(phase)), min_amplitude=1e-4)
    assert v.status == "limit_cycle", v.cause
    assert 16.0 < v.frequency_hz < 20.0


def test_a_cycle_on_a_slow_drift_is_found():
    drift = 0.05 * np.sin(2 * np.pi * 0.45 * T + 1.0)
    v = detect_limit_cycle(T, encoder(0.005 * np.sin(2 * np.pi * 8.0 * T) + drift),
                           min_amplitude=1e-4)
    assert v.status == "limit_cycle", v.cause
    assert v.frequency_hz == pytest.approx(8.0, rel=0.02)
