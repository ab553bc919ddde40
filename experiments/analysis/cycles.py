"""Zero crossings of an oscillation, the amplitude at each extremum, and what they say.

:func:`find_cycles` finds the zero crossings with hysteresis and locates them by linear
interpolation; each extremum between two crossings is refined by the parabola through its
sample and their neighbours. The amplitude at an extremum is half the mean of the swings into
and out of it, ``|2 e[j] - e[j-1] - e[j+1]| / 4``, and the frequency is taken from as many
upward as downward crossings (both cancel a residual linear trend). :func:`envelope_rate` fits a
growth rate to the extrema and :func:`irregularities` says why a sustained oscillation may not
be periodic (step 4 of :func:`experiments.analysis.limit_cycle.detect_limit_cycle`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from experiments.analysis.damped_modes import fft_length

__all__ = ["Cycles", "envelope_rate", "find_cycles", "irregularities"]

_HYSTERESIS = 0.1              # crossing band: this fraction of the window's extremes
_PERIOD_SPREAD = 0.1           # relative spread of periods above which a cycle is "irregular"


@dataclass(frozen=True)
class Cycles:
    """Zero crossings of a zero-mean signal and the amplitude at each extremum between them."""

    up_s: np.ndarray           # interpolated upward-crossing times (s)
    down_s: np.ndarray         # interpolated downward-crossing times (s)
    amplitudes: np.ndarray     # half the mean swing into and out of each interior extremum
    times_s: np.ndarray        # ... and the time of each of those extrema (s)

    @property
    def count(self) -> int:
        """Complete cycles: pairs of crossings after the first."""
        return (self.up_s.size + self.down_s.size - 1) // 2

    @property
    def frequency_hz(self) -> float:
        """Cycles over the time they span, from as many upward as downward crossings."""
        m = min(self.up_s.size, self.down_s.size) - 1
        if m >= 1:
            span = (self.up_s[m] - self.up_s[0]) + (self.down_s[m] - self.down_s[0])
            return float(2 * m / span)
        crossings = self.up_s if self.up_s.size > 1 else self.down_s
        if crossings.size < 2:
            return math.nan
        return float((crossings.size - 1) / (crossings[-1] - crossings[0]))

    @property
    def periods_s(self) -> np.ndarray:
        return np.concatenate([np.diff(self.up_s), np.diff(self.down_s)])


def find_cycles(t: np.ndarray, y: np.ndarray, min_amplitude: float) -> Cycles:
    """Zero crossings of ``y`` with hysteresis, and the amplitude at each extremum between them.

    A crossing counts when ``y`` passes from one side of the band ``[lo, hi]`` to the other,
    the band being a fraction of the window's extremes and at least ``min_amplitude`` wide; its
    time is that of the last sign change before the far side is reached, interpolated linearly.
    """
    hi = max(_HYSTERESIS * float(np.max(y)), 0.5 * min_amplitude)
    lo = min(_HYSTERESIS * float(np.min(y)), -0.5 * min_amplitude)
    state = np.where(y > hi, 1, np.where(y < lo, -1, 0))
    marked = np.flatnonzero(state)
    turns = marked[1:][state[marked[1:]] != state[marked[:-1]]]
    rising = state[turns] == 1
    up = np.flatnonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))
    down = np.flatnonzero((y[:-1] >= 0.0) & (y[1:] < 0.0))
    k = np.empty(turns.size, dtype=int)
    k[rising] = up[np.searchsorted(up, turns[rising]) - 1]
    k[~rising] = down[np.searchsorted(down, turns[~rising]) - 1]
    crossings = t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])
    between = zip(k[:-1], k[1:], rising[:-1], strict=True)
    where = np.array([a + 1 + int((np.argmax if rise else np.argmin)(y[a + 1 : b + 1]))
                      for a, b, rise in between], dtype=int)
    peaks = np.array([_extremum(y, i) for i in where])
    amplitudes = np.abs(2.0 * peaks[1:-1] - peaks[:-2] - peaks[2:]) / 4.0
    return Cycles(crossings[rising], crossings[~rising], amplitudes, t[where[1:-1]])


def _extremum(y: np.ndarray, i: int) -> float:
    """Extremum at sample ``i`` refined by the parabola through it and its neighbours."""
    if i == 0 or i == y.size - 1:
        return float(y[i])
    left, centre, right = y[i - 1], y[i], y[i + 1]
    curvature = left - 2.0 * centre + right
    if curvature == 0.0:
        return float(centre)
    return float(centre - (right - left) ** 2 / (8.0 * curvature))


def envelope_rate(cycles: Cycles) -> tuple[float, float]:
    """Rate (1/s) and its standard error from the extrema: ``ln a_j = ln A + sigma t_j`` by
    least squares weighted by ``a_j**2`` (so the fit is that of ``a_j = A exp(sigma t_j)``,
    not ruled by the smallest extrema), standard error from the weighted residuals."""
    a, t = cycles.amplitudes, cycles.times_s
    keep = a > 0.0
    a, t = a[keep], t[keep]
    if a.size < 3:
        return math.nan, math.nan
    w = a**2 / np.sum(a**2)
    tc = t - np.sum(w * t)
    sxx = float(np.sum(w * tc**2))
    if sxx <= 0.0:
        return math.nan, math.nan
    la = np.log(a)
    rate = float(np.sum(w * tc * la) / sxx)
    resid = la - np.sum(w * la) - rate * tc
    s2 = float(np.sum(w * resid**2)) * a.size / (a.size - 2)
    return rate, math.sqrt(s2 / (sxx * a.size))


def irregularities(t: np.ndarray, y: np.ndarray, cycles: Cycles, dt: float) -> list[str]:
    """Reasons to doubt that a sustained oscillation is periodic (empty when it is)."""
    notes = []
    periods = cycles.periods_s
    spread = float(np.std(periods) / np.mean(periods))
    if spread > _PERIOD_SPREAD:
        notes.append(f"irregular: cycle periods vary by {spread:.0%}")
    n = y.size
    nfft = fft_length(n)
    spectrum = np.abs(np.fft.rfft(y * np.hanning(n), nfft))
    freqs = np.fft.rfftfreq(nfft, dt)
    span = t[-1] - t[0]
    usable = np.flatnonzero(freqs >= 1.5 / span)
    i = int(usable[np.argmax(spectrum[usable])])
    f_fft = float(freqs[i])
    if 0 < i < spectrum.size - 1 and spectrum[i - 1] > 0 and spectrum[i + 1] > 0:
        la, lb, lc = np.log(spectrum[i - 1 : i + 2])
        f_fft += 0.5 * (la - lc) / (la - 2 * lb + lc) * (freqs[1] - freqs[0])
    f_zc = cycles.frequency_hz
    if abs(f_fft - f_zc) > max(1.0 / span, 0.02 * f_zc):
        notes.append(f"spectral peak at {f_fft:.4g} Hz disagrees")
    return notes
