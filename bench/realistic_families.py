"""Labelled records shaped like real ones: a joint angle of the PHANToM holding a wrist (issue 21).

Each record is ``q1`` (rad) sampled at 1 kHz and read through the encoder: the angle plus a
jitter of a fraction of a count (white, Gaussian), rounded to the quantum
``QUANTUM_RAD = 2 pi / 4096 / 13.3`` rad (a 4096-count encoder behind a 13.3:1 capstan).
``min_amplitude`` is ``MIN_AMPLITUDE_RAD`` (1e-4 rad, a callers' physical threshold) unless said
otherwise. Families (truth in brackets):

``from rest, saturating``  a cycle at 8-25 Hz growing exponentially from 1e-3 rad until the
                           motor's torque limit holds it at 0.05-0.15 rad, the envelope softly
                           saturated or the waveform clipped [sustained; the saturated amplitude
                           and the time it set in are checked];
``switched off``           a cycle that stops when the person relaxes: its amplitude decays to
                           zero mid-record (time constant 30-100 ms), the posture shifting by up
                           to 0.01 rad as it does [ended; the end time is checked];
``chirp, constant amp``    constant-amplitude cycles whose frequency sweeps 8-25 Hz [sustained];
``noise only``             the encoder at rest, jitter 0.2-2 counts [no_cycle];
``undecidable``            a sustained cycle with fewer than ``min_cycles`` (4) cycles in the
                           window, or of one or two encoder counts [undetermined];
``amplitude-modulated``    a cycle whose amplitude is modulated by 30-90 % at 1-3 Hz, at least
                           two modulation periods in the window [sustained];
``quantised``              growing, decaying and sustained cycles of 0.5-50 mrad through the
                           encoder [growing, decaying, sustained];
``drifting``               a sustained cycle on a slow posture change (a ramp, or a sine of
                           0.01-0.05 rad below 0.5 Hz), and the drift alone [sustained,
                           no_cycle].
"""

from __future__ import annotations

import math

import numpy as np

QUANTUM_RAD = 2.0 * math.pi / 4096 / 13.3
MIN_AMPLITUDE_RAD = 1e-4
RATE_HZ = 1000.0


def _t(duration_s: float = 4.0) -> np.ndarray:
    return np.arange(0.0, duration_s, 1.0 / RATE_HZ)


def encoder(x: np.ndarray, rng, jitter_counts: float = 0.3) -> np.ndarray:
    """``x`` plus a Gaussian jitter of ``jitter_counts`` counts, rounded to the quantum."""
    noisy = x + jitter_counts * QUANTUM_RAD * rng.standard_normal(x.size)
    return QUANTUM_RAD * np.round(noisy / QUANTUM_RAD)


def _phase(rng) -> float:
    return float(rng.uniform(0.0, 2.0 * math.pi))


def saturating(rng):
    t = _t()
    for f in (8.0, 12.0, 17.0, 25.0):
        for a_sat in (0.05, 0.1, 0.15):
            for rate, t_sat in ((4.0, 2.6), (10.0, 2.4), (25.0, 3.0)):
                growth = 1e-3 * np.exp(rate * (t - t_sat + math.log(a_sat / 1e-3) / rate))
                phase = 2.0 * np.pi * f * t + _phase(rng)
                clipped = bool(rng.integers(2))
                if clipped:   # the torque clips: the waveform flattens at a_sat
                    x = np.clip(growth * np.sin(phase), -a_sat, a_sat)
                else:         # the envelope saturates softly, the waveform stays a sine
                    u = growth / a_sat
                    x = a_sat * u / (1.0 + u**4) ** 0.25 * np.sin(phase)
                x = encoder(x + 0.02 * rng.uniform(-1, 1), rng)
                window = (1.0, t[-1]) if rng.integers(2) else None
                yield ("from rest, saturating",
                       f"{f:g} Hz to {a_sat:g} rad at {t_sat:g} s, rate {rate:g} 1/s"
                       f"{', clipped' if clipped else ''}, window {window}",
                       t, x, "sustained",
                       dict(window=window), dict(saturated_amplitude=a_sat, onset_s=t_sat))


def switched_off(rng):
    t = _t()
    for f in (8.0, 12.0, 20.0):
        for amp in (0.01, 0.05, 0.1):
            for t_off, tau in ((2.5, 0.03), (3.0, 0.1), (3.3, 0.05)):
                env = amp * np.exp(-np.clip(t - t_off, 0.0, None) / tau)
                shift = 0.01 * rng.uniform(-1, 1) * (1 - np.exp(-np.clip(t - t_off, 0, None)
                                                                 / 0.2))
                x = encoder(env * np.sin(2 * np.pi * f * t + _phase(rng)) + shift, rng)
                window = (1.0, t[-1]) if rng.integers(2) else None
                yield ("switched off", f"{f:g} Hz, {amp:g} rad, off at {t_off:g} s "
                       f"(tau {tau:g} s), window {window}", t, x, "ended",
                       dict(window=window), dict(end_s=t_off))


def chirps(rng):
    t = _t()
    for f0, f1 in ((8.0, 14.0), (12.0, 20.0), (20.0, 12.0), (10.0, 25.0)):
        for amp in (0.005, 0.05, 0.12):
            phase = 2 * np.pi * (f0 * t + 0.5 * (f1 - f0) / t[-1] * t**2) + _phase(rng)
            x = encoder(amp * np.sin(phase), rng)
            yield "chirp, constant amp", f"{f0:g} -> {f1:g} Hz, {amp:g} rad", t, x, \
                "sustained", {}, {}


def noise_only(rng):
    t = _t()
    for jitter in (0.2, 0.5, 1.0, 2.0):
        for _ in range(3):
            x = encoder(np.full(t.size, rng.uniform(-0.05, 0.05)), rng, jitter)
            yield "noise only", f"jitter {jitter:g} counts", t, x, "no_cycle", {}, {}


def undecidable(rng):
    t = _t()
    for f in (1.2, 1.5, 1.8):      # 2.4-3.6 cycles in the default 2 s window
        for amp in (0.01, 0.05):
            x = encoder(amp * np.sin(2 * np.pi * f * t + _phase(rng)), rng)
            yield "undecidable", f"{f:g} Hz, {amp:g} rad: < 4 cycles in the window", t, x, \
                "undetermined", {}, {}
    for counts in (1.0, 1.5, 2.0):
        for f in (12.0, 20.0):
            x = encoder(counts * QUANTUM_RAD * np.sin(2 * np.pi * f * t + _phase(rng)), rng)
            yield "undecidable", f"{f:g} Hz, {counts:g} counts", t, x, "undetermined", {}, {}


def amplitude_modulated(rng):
    t = _t()
    for fc in (10.0, 18.0):
        for amp in (0.01, 0.05):
            for depth in (0.3, 0.6, 0.9):
                for fm in (1.0, 3.0):
                    env = amp * (1.0 + depth * np.sin(2 * np.pi * fm * t + _phase(rng)))
                    x = encoder(env * np.sin(2 * np.pi * fc * t + _phase(rng)), rng)
                    yield "amplitude-modulated", f"{fc:g} Hz, {amp:g} rad, {depth:.0%} at " \
                        f"{fm:g} Hz", t, x, "sustained", {}, {}


def quantised(rng):
    t = _t()
    for f in (8.0, 15.0, 25.0):
        for amp, rate, truth in ((5e-4, 0.0, "sustained"), (5e-3, 0.0, "sustained"),
                                 (0.05, 0.0, "sustained"), (2e-3, 0.5, "growing"),
                                 (5e-3, 1.0, "growing"), (0.02, -1.0, "decaying"),
                                 (0.05, -0.5, "decaying"), (0.05, -2.0, "decaying")):
            x = amp * np.exp(rate * (t - 2.0)) * np.sin(2 * np.pi * f * t + _phase(rng))
            yield "quantised", f"{f:g} Hz, {amp:g} rad, rate {rate:g}", t, encoder(x, rng), \
                truth, {}, {}


def drifting(rng):
    t = _t()
    for f, amp in ((8.0, 0.005), (12.0, 0.02), (25.0, 0.05)):
        for size in (0.01, 0.05):
            for kind, drift in (("ramp", size * t / t[-1]),
                                ("0.1 Hz", size * np.sin(2 * np.pi * 0.1 * t + _phase(rng))),
                                ("0.45 Hz", size * np.sin(2 * np.pi * 0.45 * t + _phase(rng)))):
                x = encoder(amp * np.sin(2 * np.pi * f * t + _phase(rng)) + drift, rng)
                yield "drifting", f"{f:g} Hz {amp:g} rad on a {size:g} rad {kind} drift", t, \
                    x, "sustained", {}, {}
    for size in (0.01, 0.03, 0.05):
        for kind, drift in (("ramp", size * t / t[-1]),
                            ("0.2 Hz", size * np.sin(2 * np.pi * 0.2 * t + _phase(rng))),
                            ("0.45 Hz", size * np.sin(2 * np.pi * 0.45 * t + _phase(rng)))):
            yield "drifting", f"{size:g} rad {kind} drift alone", t, encoder(drift, rng), \
                "no_cycle", {}, {}


TUNING = (saturating, switched_off, chirps, noise_only, undecidable)
HELD_OUT = (amplitude_modulated, quantised, drifting)


def realistic(held_out: bool):
    """Yield ``(family, description, t, x, truth, kwargs, expected)`` of the tuning families
    or of the held-out ones; each family has its own seed."""
    for k, family in enumerate(HELD_OUT if held_out else TUNING):
        yield from family(np.random.default_rng(2100 + 10 * k + (5 if held_out else 0)))
