"""Limit-cycle detection: is a simulated signal at rest, in a sustained oscillation, or blowing up?

A closed haptic loop that loses stability either rings down, settles into a limit cycle (the
"buzz" of a stiff virtual wall against a co-contracted limb, DESIGN.md section 5), or grows
without bound. :func:`detect_limit_cycle` reads one signal (typically a joint angle or a tip
position) and returns a :class:`LimitCycleVerdict` saying which, with the amplitude, frequency
and growth of the oscillation and one sentence giving the reason.

Method, on the analysed window (by default the second half of the record, so that the start-up
transient is skipped):

1. Any non-finite sample anywhere in the record, or any ``|x| > divergence_amplitude``, is a
   divergence.
2. Slow content is removed: the mean and a linear trend fitted to the window, or, with
   ``highpass_hz``, a zero-phase Butterworth high-pass applied to the whole record (then the
   mean of the window), so that a slow drift such as the response to a torque ramp is not
   taken for an oscillation.
3. A peak residual below ``min_amplitude`` is at rest ("stable").
4. Zero crossings are found with hysteresis (so that noise riding on a crossing does not split
   a cycle) and located by linear interpolation between samples; each extremum between two
   crossings is refined by the parabola through its sample and their neighbours, so a sampled
   peak does not under-read by ``A (w dt)**2 / 8``. The amplitude at an extremum is half the
   mean of the swings into and out of it, ``|2 e[j] - e[j-1] - e[j+1]| / 4``, and the
   frequency is taken from as many upward as downward crossings. Both cancel a residual linear
   trend, which matters: a line fitted to ``N`` cycles of a sine picks up a slope of order
   ``A / N``, which would otherwise bias the period from upward crossings by up to
   ``0.3 / N**2`` and a plain half peak-to-peak by up to ``0.5 / N**2`` (relative).
5. The growth ratio compares the half peak-to-peak range of the last quarter of the window
   with that of the first (or, when a quarter is shorter than a period, the amplitudes at the
   last and first extrema). Growth beyond ``1 + growth_tolerance`` is a divergence, decay
   below ``1 / (1 + growth_tolerance)`` a decaying transient ("stable"), and anything between,
   over at least ``min_cycles`` complete cycles, a limit cycle: amplitude the median of the
   extrema's amplitudes, frequency from the crossings, cross-checked against the peak of the
   Hann-windowed spectrum.

Half peak-to-peak is the amplitude of a sine, and of an asymmetric cycle the mean of its
excursions on either side of the mean.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy import signal

from experiments.framework.checks import is_real

__all__ = ["STATUSES", "LimitCycleVerdict", "detect_limit_cycle"]

STATUSES = ("stable", "limit_cycle", "diverged")
"""The values :attr:`LimitCycleVerdict.status` takes."""

_MIN_SAMPLES = 16              # fewest samples accepted in the record and in the window
_SAMPLING_JITTER = 1e-2        # largest accepted |dt - median dt| / median dt
_HIGHPASS_ORDER = 4            # Butterworth order; sosfiltfilt doubles it and cancels the phase
_EDGE_PERIODS = 3.0            # record ends left out after high-pass, in periods of the cut-off
_HYSTERESIS = 0.1              # crossing band: this fraction of the window's extremes
_PERIOD_SPREAD = 0.1           # relative spread of periods above which a cycle is "irregular"
_FFT_PADDING = 8               # zero-padding factor of the spectrum used for the cross-check
_FFT_MAX_POINTS = 1 << 20      # ... up to this many points


@dataclass(frozen=True)
class LimitCycleVerdict:
    """What :func:`detect_limit_cycle` found in a signal.

    Parameters
    ----------
    status : {"stable", "limit_cycle", "diverged"}
        ``"stable"``: at rest, or a decaying transient, or motion that is not a sustained
        oscillation. ``"limit_cycle"``: an oscillation of constant amplitude (within the growth
        tolerance) over at least ``min_cycles`` cycles. ``"diverged"``: non-finite samples, the
        divergence guard exceeded, or a growing oscillation.
    amplitude : float
        Half peak-to-peak of the oscillation, in signal units: the median over cycles for a
        limit cycle; for ``"stable"`` the measured small value (peak residual, or the amplitude
        at the end of a decaying transient; ``0.0`` for a constant signal); nan when diverged.
    frequency_hz : float
        Dominant oscillation frequency (Hz); nan when no cycle was found.
    growth_ratio : float
        Amplitude at the end of the window over that at its start (see
        :func:`detect_limit_cycle`); nan when the signal is non-finite, beyond the divergence
        guard, or below ``min_amplitude``.
    cause : str
        One sentence: why this verdict.
    """

    status: str
    amplitude: float
    frequency_hz: float
    growth_ratio: float
    cause: str

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {self.status!r}")

    def as_dict(self) -> dict:
        """The verdict as a JSON-friendly dict; non-finite numbers become ``None``.

        Returns
        -------
        dict
            Keys ``status``, ``amplitude``, ``frequency_hz``, ``growth_ratio``, ``cause``.

        Examples
        --------
        >>> v = LimitCycleVerdict("stable", 0.0, math.nan, math.nan, "signal constant")
        >>> v.as_dict()["amplitude"], v.as_dict()["frequency_hz"]
        (0.0, None)
        """
        return {key: (None if isinstance(value, float) and not math.isfinite(value) else value)
                for key, value in asdict(self).items()}


@dataclass(frozen=True)
class _Cycles:
    """Zero crossings of a zero-mean signal and the amplitude at each extremum between them."""

    up_s: np.ndarray           # interpolated upward-crossing times (s)
    down_s: np.ndarray         # interpolated downward-crossing times (s)
    amplitudes: np.ndarray     # half the mean swing into and out of each interior extremum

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


def detect_limit_cycle(t, x, *, window=None, min_amplitude, divergence_amplitude=np.inf,
                       growth_tolerance=0.25, min_cycles=4, highpass_hz=None,
                       edge_s=None, unit="") -> LimitCycleVerdict:
    """Classify a signal as stable, in a limit cycle, or diverged.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times (s), strictly increasing and uniformly spaced (to 1 %).
    x : array_like, shape (n,)
        The signal, e.g. a joint angle (rad).
    window : (float, float), optional
        ``(start, stop)`` in seconds: the part of the record analysed. Default: the second half
        of the record, so that start-up transients are skipped. The checks for non-finite
        samples and for ``divergence_amplitude`` always cover the whole record.
    min_amplitude : float
        Required. Smallest oscillation amplitude (signal units) that counts as motion; a peak
        residual below it is "stable". There is no default because no scale-free rule tells a
        small limit cycle from numerical noise: callers state the physical threshold (e.g.
        ``1e-4`` rad for a joint angle).
    divergence_amplitude : float, optional
        Any ``|x|`` above this, anywhere in the record, is a divergence. Default: no guard.
    growth_tolerance : float, optional
        Relative amplitude change between the first and last quarters of the window still
        counted as sustained: growth beyond ``1 + growth_tolerance`` is "diverged", decay below
        ``1 / (1 + growth_tolerance)`` is a decaying transient ("stable"). Default 0.25.
    min_cycles : int, optional
        Fewest complete cycles in the window for a sustained oscillation to be a limit cycle.
        Default 4.
    highpass_hz : float, optional
        Cut-off (Hz) of a zero-phase Butterworth high-pass (order 4, run forwards and backwards
        over the whole record, so order 8 in magnitude and no phase shift) used instead of the
        linear detrend, so that slow drifts, e.g. the response to a 0.17 Hz torque ramp, do not
        count as oscillation. Keep it well below the oscillation frequency. The filter's edge
        transient decays over about ``0.4 / highpass_hz`` s, so samples within
        ``edge_s`` (default ``3 / highpass_hz``) of either end of the record are left out of
        the window; with the default, what is left there is of order 1e-5 of the drift.
    edge_s : float, optional
        Time (s) set aside at each end of the record after high-pass filtering. Shorten it when
        the oscillation of interest may start near the end of the record and the drift there
        is close to linear (the filter's odd-reflection padding continues a line exactly).
    unit : str, optional
        Unit of ``x``, used only in the ``cause`` sentence.

    Returns
    -------
    LimitCycleVerdict
        Status, amplitude, frequency, growth ratio and the reason.

    Raises
    ------
    ValueError
        If ``t`` and ``x`` are not 1-D arrays of one length with at least 16 samples, ``t`` is
        not finite, strictly increasing and uniform, ``window`` is not an ordered pair inside
        the record holding at least 16 samples, or a threshold, tolerance, cycle count or
        cut-off is out of range.

    Notes
    -----
    Accuracy on a sampled sine is set by the parabolic refinement of the extrema, which errs by
    at most about ``(w dt)**4 / 43``: 6e-6 at 50 samples per cycle, 3.5e-5 at 32, 1.3e-3 at
    12.8, 2 % at 6.4. Crossing times interpolated linearly are nearly exact for a sine, so the
    frequency is good to about 1e-5 with ten cycles in the window, and better with more. (The
    measured figures are in ``tests/test_limit_cycle.py``.)

    Motion above ``min_amplitude`` with fewer than two complete cycles is "stable": a drift,
    growing or not, is no oscillation; a runaway is caught by ``divergence_amplitude`` or by the
    non-finite check. A sustained oscillation with fewer than ``min_cycles``
    cycles is reported "stable" with a cause saying so; lengthen the window to confirm it.
    Broadband motion above ``min_amplitude`` (noise, chaotic chatter) is not rejected: if its
    amplitude is sustained it is a "limit_cycle", and the cause flags irregular periods and a
    spectral peak that disagrees with the zero-crossing frequency.

    Examples
    --------
    >>> t = np.arange(0.0, 4.0, 1e-3)
    >>> x = 0.012 * np.sin(2 * np.pi * 31.2 * t)
    >>> v = detect_limit_cycle(t, x, min_amplitude=1e-4, unit="rad")
    >>> v.status, round(v.amplitude, 6), round(v.frequency_hz, 3)
    ('limit_cycle', 0.012, 31.2)
    >>> v.cause
    'amplitude 0.012 rad sustained over 62 cycles at 31.2 Hz'
    >>> detect_limit_cycle(t, np.exp(-t) * x, min_amplitude=1e-4).status
    'stable'
    """
    t, x = _check_record(t, x)
    start, stop = _check_window(t, window)
    _check_thresholds(min_amplitude, divergence_amplitude, growth_tolerance, min_cycles)
    dt = float(np.median(np.diff(t)))
    if highpass_hz is not None:
        _check_highpass(highpass_hz, t, start, stop, edge_s)
        margin = _EDGE_PERIODS / highpass_hz if edge_s is None else float(edge_s)
    units = f" {unit}" if unit else ""

    bad = np.flatnonzero(~np.isfinite(x))
    if bad.size:
        i = bad[0]
        return LimitCycleVerdict("diverged", math.nan, math.nan, math.nan,
                                 f"non-finite sample ({x[i]}) at t={t[i]:.3f} s")
    over = np.flatnonzero(np.abs(x) > divergence_amplitude)
    if over.size:
        i = over[0]
        return LimitCycleVerdict(
            "diverged", math.nan, math.nan, math.nan,
            f"|x| = {abs(x[i]):.3g}{units} at t={t[i]:.3f} s, beyond divergence_amplitude "
            f"{divergence_amplitude:.3g}{units}")

    inside = (t >= start) & (t <= stop)
    if highpass_hz is not None:
        inside &= (t >= t[0] + margin) & (t <= t[-1] - margin)
        y = _highpass(x, highpass_hz, dt)[inside]
        y = y - y.mean()
    tw = t[inside]
    if highpass_hz is None:
        y = _detrend(tw, x[inside])

    peak = float(np.max(np.abs(y)))
    if np.ptp(x[inside]) == 0.0:
        return LimitCycleVerdict("stable", 0.0, math.nan, math.nan,
                                 "signal constant over the window")
    if peak < min_amplitude:
        return LimitCycleVerdict(
            "stable", peak, math.nan, math.nan,
            f"peak residual {peak:.3g}{units} in the window, below min_amplitude "
            f"{min_amplitude:.3g}{units}")

    cycles = _find_cycles(tw, y, min_amplitude)
    first, last = _end_amplitudes(tw, y, cycles)
    growth = _ratio(last, first)
    if cycles.count < 2:
        if growth > 1.0 + growth_tolerance:
            # A drift that grows without oscillating (a filter's response to a ramp corner, a
            # slow creep) is no divergence unless it leaves divergence_amplitude (above).
            return LimitCycleVerdict(
                "stable", peak, math.nan, growth,
                f"non-oscillatory drift: range grew {growth:.3g}x over the window, to "
                f"{last:.3g}{units}, with {cycles.count} complete cycle(s)")
        return LimitCycleVerdict(
            "stable", peak, cycles.frequency_hz, growth,
            f"residual {peak:.3g}{units} but {cycles.count} complete cycle(s) in the window: "
            f"no sustained oscillation (a slow drift? set highpass_hz or lengthen the window)")

    frequency = cycles.frequency_hz
    if growth > 1.0 + growth_tolerance:
        return LimitCycleVerdict(
            "diverged", math.nan, frequency, growth,
            f"growing oscillation: amplitude grew {growth:.3g}x to {last:.3g}{units} over the "
            f"window at {frequency:.4g} Hz, beyond the tolerance {1 + growth_tolerance:.3g}x")
    if growth < 1.0 / (1.0 + growth_tolerance):
        return LimitCycleVerdict(
            "stable", last, frequency, growth,
            f"decaying oscillation: amplitude fell {1 / growth:.3g}x to {last:.3g}{units} over "
            f"the window at {frequency:.4g} Hz")
    amplitude = float(np.median(cycles.amplitudes))
    if cycles.count < min_cycles:
        return LimitCycleVerdict(
            "stable", amplitude, frequency, growth,
            f"amplitude {amplitude:.3g}{units} at {frequency:.4g} Hz over only {cycles.count} "
            f"cycles, fewer than min_cycles={min_cycles}: not confirmed as a limit cycle "
            f"(lengthen the window)")
    cause = f"amplitude {amplitude:.3g}{units} sustained over {cycles.count} cycles at " \
            f"{frequency:.4g} Hz"
    warnings = _irregularities(tw, y, cycles, dt)
    if warnings:
        cause += " (" + "; ".join(warnings) + ")"
    return LimitCycleVerdict("limit_cycle", amplitude, frequency, growth, cause)


def _check_record(t, x) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.ndim != 1 or x.ndim != 1:
        raise ValueError(f"t and x must be 1-D, got shapes {t.shape} and {x.shape}")
    if t.size != x.size:
        raise ValueError(f"t and x must have one length, got len(t)={t.size} and "
                         f"len(x)={x.size}")
    if t.size < _MIN_SAMPLES:
        raise ValueError(f"the record has {t.size} samples; at least {_MIN_SAMPLES} are needed")
    if not np.all(np.isfinite(t)):
        i = int(np.flatnonzero(~np.isfinite(t))[0])
        raise ValueError(f"t must be finite, got t[{i}]={t[i]}")
    dt = np.diff(t)
    if np.any(dt <= 0.0):
        i = int(np.flatnonzero(dt <= 0.0)[0])
        raise ValueError(f"t must be strictly increasing, got t[{i}]={t[i]} and "
                         f"t[{i + 1}]={t[i + 1]}")
    step = np.median(dt)
    jitter = np.abs(dt - step) / step
    if np.max(jitter) > _SAMPLING_JITTER:
        i = int(np.argmax(jitter))
        raise ValueError(f"t must be uniformly sampled (to {_SAMPLING_JITTER:.0%}): step "
                         f"t[{i + 1}]-t[{i}]={dt[i]:.6g} s against the median {step:.6g} s")
    return t, x


def _check_window(t: np.ndarray, window) -> tuple[float, float]:
    if window is None:
        start, stop = 0.5 * (t[0] + t[-1]), float(t[-1])
    else:
        try:
            start, stop = (float(w) for w in window)
        except (TypeError, ValueError):
            raise ValueError(f"window must be a pair (start, stop) in seconds, got "
                             f"{window!r}") from None
        slack = 0.5 * (t[1] - t[0])
        if not (math.isfinite(start) and math.isfinite(stop) and start < stop):
            raise ValueError(f"window must be a finite pair with start < stop, got {window!r}")
        if start < t[0] - slack or stop > t[-1] + slack:
            raise ValueError(f"window {window!r} lies outside the record "
                             f"[{t[0]:.6g}, {t[-1]:.6g}] s")
    n = int(np.count_nonzero((t >= start) & (t <= stop)))
    if n < _MIN_SAMPLES:
        raise ValueError(f"window ({start:.6g}, {stop:.6g}) s holds {n} samples; at least "
                         f"{_MIN_SAMPLES} are needed")
    return start, stop


def _check_thresholds(min_amplitude, divergence_amplitude, growth_tolerance, min_cycles):
    if not (is_real(min_amplitude) and 0.0 < min_amplitude < math.inf):
        raise ValueError(f"min_amplitude must be a positive finite number, got "
                         f"{min_amplitude!r}")
    if not (is_real(divergence_amplitude) and divergence_amplitude > min_amplitude):
        raise ValueError(f"divergence_amplitude must be a number above min_amplitude "
                         f"({min_amplitude!r}), got {divergence_amplitude!r}")
    if not (is_real(growth_tolerance) and 0.0 < growth_tolerance < math.inf):
        raise ValueError(f"growth_tolerance must be a positive finite number, got "
                         f"{growth_tolerance!r}")
    if isinstance(min_cycles, bool) or not isinstance(min_cycles, int | np.integer) \
            or min_cycles < 1:
        raise ValueError(f"min_cycles must be an integer of at least 1, got {min_cycles!r}")


def _check_highpass(highpass_hz, t: np.ndarray, start: float, stop: float, edge_s):
    nyquist = 0.5 / float(np.median(np.diff(t)))
    if not (is_real(highpass_hz) and 0.0 < highpass_hz < nyquist):
        raise ValueError(f"highpass_hz must be a number between 0 and the Nyquist frequency "
                         f"{nyquist:.6g} Hz, got {highpass_hz!r}")
    if edge_s is not None and not (is_real(edge_s) and edge_s >= 0.0):
        raise ValueError(f"edge_s must be a number >= 0, got {edge_s!r}")
    margin = _EDGE_PERIODS / highpass_hz if edge_s is None else float(edge_s)
    start, stop = max(start, t[0] + margin), min(stop, t[-1] - margin)
    n = int(np.count_nonzero((t >= start) & (t <= stop)))
    if n < _MIN_SAMPLES:
        raise ValueError(f"highpass_hz={highpass_hz!r} leaves {n} samples in the window once "
                         f"{margin:.6g} s at each end of the record is set aside for the "
                         f"filter's edge transient; at least {_MIN_SAMPLES} are needed "
                         f"(raise highpass_hz or lengthen the record)")


def _highpass(x: np.ndarray, highpass_hz: float, dt: float) -> np.ndarray:
    """Zero-phase Butterworth high-pass, padded by one period of the cut-off at each end."""
    sos = signal.butter(_HIGHPASS_ORDER, highpass_hz, btype="highpass", fs=1.0 / dt,
                        output="sos")
    padlen = min(x.size - 1, int(round(1.0 / (highpass_hz * dt))))
    return signal.sosfiltfilt(sos, x, padlen=padlen)



def _ratio(last: float, first: float) -> float:
    if first > 0.0:
        return last / first
    return math.inf if last > 0.0 else 1.0


def _detrend(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``x`` less its least-squares line over ``t``."""
    tc = t - 0.5 * (t[0] + t[-1])
    line = np.column_stack([np.ones_like(tc), tc])
    return x - line @ np.linalg.lstsq(line, x, rcond=None)[0]


def _find_cycles(t: np.ndarray, y: np.ndarray, min_amplitude: float) -> _Cycles:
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
    peaks = np.array([_extremum(y, a + 1, b + 1, np.argmax if rise else np.argmin)
                      for a, b, rise in zip(k[:-1], k[1:], rising[:-1], strict=True)])
    amplitudes = np.abs(2.0 * peaks[1:-1] - peaks[:-2] - peaks[2:]) / 4.0
    return _Cycles(crossings[rising], crossings[~rising], amplitudes)


def _end_amplitudes(t: np.ndarray, y: np.ndarray, cycles: _Cycles) -> tuple[float, float]:
    """Amplitude at the start and at the end of the window.

    Half the peak-to-peak range of the first and of the last quarter of the window; when a
    quarter is shorter than a period, the amplitudes at the first and last interior extrema.
    """
    quarter = 0.25 * (t[-1] - t[0])
    if cycles.amplitudes.size >= 2 and cycles.frequency_hz * quarter < 1.0:
        return float(cycles.amplitudes[0]), float(cycles.amplitudes[-1])
    first = 0.5 * float(np.ptp(y[t <= t[0] + quarter]))
    last = 0.5 * float(np.ptp(y[t >= t[-1] - quarter]))
    return first, last


def _extremum(y: np.ndarray, a: int, b: int, arg) -> float:
    """Extremum of ``y[a:b]`` refined by the parabola through the sample and its neighbours."""
    i = a + int(arg(y[a:b]))
    if i == 0 or i == y.size - 1:
        return float(y[i])
    left, centre, right = y[i - 1], y[i], y[i + 1]
    curvature = left - 2.0 * centre + right
    if curvature == 0.0:
        return float(centre)
    return float(centre - (right - left) ** 2 / (8.0 * curvature))


def _irregularities(t: np.ndarray, y: np.ndarray, cycles: _Cycles, dt: float) -> list[str]:
    """Reasons to doubt that a sustained oscillation is periodic (empty when it is)."""
    notes = []
    periods = cycles.periods_s
    spread = float(np.std(periods) / np.mean(periods))
    if spread > _PERIOD_SPREAD:
        notes.append(f"irregular: cycle periods vary by {spread:.0%}")
    n = y.size
    nfft = 1 << int(math.ceil(math.log2(max(n, min(_FFT_PADDING * n, _FFT_MAX_POINTS)))))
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
