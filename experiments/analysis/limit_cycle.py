"""Limit-cycle detection: is a simulated signal at rest, in a sustained oscillation, or blowing up?

A closed haptic loop that loses stability either rings down, settles into a limit cycle (the
"buzz" of a stiff virtual wall against a co-contracted limb, docs/design.md section 5), or grows
without bound. :func:`detect_limit_cycle` reads one signal (typically a joint angle or a tip
position) and returns a :class:`LimitCycleVerdict` saying which, with the amplitude, frequency
and growth rate (1/s, with its standard error) of the oscillation and one sentence giving the
reason.

Method, on the analysed window (by default the second half of the record, so that the start-up
transient is skipped):

1. Any non-finite sample anywhere in the record, or any ``|x| > divergence_amplitude``, is a
   divergence.
2. Slow content is removed: the mean and a linear trend fitted to the window, or, with
   ``highpass_hz``, a causal Butterworth high-pass (order 4, applied twice forwards, so order 8
   in magnitude) run over the whole record from its start, so that a slow drift such as the
   response to a torque ramp is not taken for an oscillation. The filter is causal on purpose:
   a zero-phase (forward-backward) filter answers a corner of the drift *before* the corner,
   with a response that grows towards it at the rate of the filter's poles, which reads as a
   growing oscillation at the end of a window that stops at the corner.
3. A peak residual below ``min_amplitude`` is at rest ("stable").
4. Zero crossings are found with hysteresis and located by linear interpolation; each extremum
   between two crossings is refined by the parabola through its sample and their neighbours.
   The amplitude at an extremum is half the mean of the swings into and out of it,
   ``|2 e[j] - e[j-1] - e[j+1]| / 4``, and the frequency is taken from as many upward as
   downward crossings (both cancel a residual linear trend).
5. The growth rate is a least-squares fit of damped sinusoids over the whole window (Prony's
   model, refined by Gauss-Newton as in Kay 1988, *Modern Spectral Estimation*, ch. 11):

   ``y(tau) = c0 + c1 tau + sum_k exp(sigma_k tau) (a_k cos(w_k tau) + b_k sin(w_k tau))``,

   ``tau`` the time from the window's centre. Modes are added one at a time at the highest
   peak of the Hann-windowed spectrum of what the modes so far leave unexplained, while that
   peak is at least ``_MODE_FRACTION`` of the first one (up to ``_MAX_MODES``), each time
   refitting all of them (``scipy.optimize.least_squares`` with the analytic Jacobian). The
   standard error of each ``sigma_k`` is the square root of its diagonal element of
   ``s**2 (J^T J)^-1``, ``s**2`` the residual variance (Gauss-Markov; white residuals
   assumed, so for a strongly non-sinusoidal cycle it is indicative). Two beating tones are two
   modes of rate 0, harmonics of a non-sinusoidal cycle further modes of rate 0, a transient at
   another frequency a mode of negative rate. Modes of less than one cycle in the window, or
   below ``highpass_hz``, are drift and not judged. The verdict's rate is the largest
   ``sigma_k`` among the modes whose amplitude at the end of the window is at least
   ``_MODE_FRACTION`` of the largest there (that of the largest, unless another outgrows it by
   more than ``_SIGNIFICANCE`` of its own standard errors: the harmonics of a square-ish cycle
   are fitted less well than its fundamental): a rate above ``rate_tolerance_per_s`` is a
   divergence, below ``-rate_tolerance_per_s`` a decaying transient ("stable"), each only if
   the rate is ``_SIGNIFICANCE`` standard errors from 0 (broadband noise fits modes of any
   rate, none of them resolved), and anything else, over at least ``min_cycles`` complete
   cycles, a limit cycle. When the modes explain less than ``_MIN_FIT_R2`` of the window's
   variance (broadband motion, an oscillation that sets in within the window), the rate is
   instead the slope of the log-amplitudes of the extrema against their times, by least
   squares weighted by the squared amplitude, with its standard error. Its amplitude is the
   median of the extrema's amplitudes and its frequency from the crossings, both measured after
   the decaying modes (transients, whose rate is below ``-rate_tolerance_per_s``) are
   subtracted; the crossing frequency is cross-checked against the spectrum's peak.

Because the thresholds are rates, a verdict does not depend on the window's length; a longer
window only narrows the rate's uncertainty.

Half peak-to-peak is the amplitude of a sine, and of an asymmetric cycle the mean of its
excursions on either side of the mean.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy import optimize, signal

from experiments.framework.checks import is_real

__all__ = ["STATUSES", "DEFAULT_RATE_TOLERANCE_PER_S", "LimitCycleVerdict",
           "detect_limit_cycle"]

STATUSES = ("stable", "limit_cycle", "diverged")
"""The values :attr:`LimitCycleVerdict.status` takes."""

DEFAULT_RATE_TOLERANCE_PER_S = 0.05
"""Default ``rate_tolerance_per_s``: half of 0.1 1/s, the rate the detector must resolve."""

_MIN_SAMPLES = 16              # fewest samples accepted in the record and in the window
_SAMPLING_JITTER = 1e-2        # largest accepted |dt - median dt| / median dt
_HIGHPASS_ORDER = 4            # Butterworth order; applied twice forwards (order 8 magnitude)
_EDGE_PERIODS = 3.0            # record start left out after high-pass, in periods of cut-off
_HYSTERESIS = 0.1              # crossing band: this fraction of the window's extremes
_PERIOD_SPREAD = 0.1           # relative spread of periods above which a cycle is "irregular"
_FFT_PADDING = 8               # zero-padding factor of the spectra
_FFT_MAX_POINTS = 1 << 20      # ... up to this many points
_MODE_FRACTION = 0.1           # modes kept and judged: at least this fraction of the largest
_MAX_MODES = 6                 # most damped sinusoids fitted
_MAX_EXPONENT = 60.0           # |sigma tau| beyond which a fitted envelope is held (overflow)
_MIN_FIT_R2 = 0.9              # below this share of the variance explained, the envelope fit
_SIGNIFICANCE = 3.0            # standard errors that make a rate, or a difference of rates, real


@dataclass(frozen=True)
class LimitCycleVerdict:
    """What :func:`detect_limit_cycle` found in a signal.

    Parameters
    ----------
    status : {"stable", "limit_cycle", "diverged"}
        ``"stable"``: at rest, or a decaying oscillation (rate below
        ``-rate_tolerance_per_s``), or motion that is not a sustained oscillation.
        ``"limit_cycle"``: an oscillation whose rate is within ``rate_tolerance_per_s`` of 0
        over at least ``min_cycles`` cycles. ``"diverged"``: non-finite samples, the divergence
        guard exceeded, or an oscillation growing faster than ``rate_tolerance_per_s``.
    amplitude : float
        Half peak-to-peak of the oscillation, in signal units: the median over cycles for a
        limit cycle; for ``"stable"`` the measured small value (peak residual, or the fitted
        amplitude at the end of a decaying oscillation; ``0.0`` for a constant signal); nan
        when diverged.
    frequency_hz : float
        Dominant oscillation frequency (Hz); nan when no cycle was found.
    growth_ratio : float
        ``exp(growth_rate_per_s * W)``, ``W`` the window's length: the amplitude change over
        the window the fitted rate implies; nan when no rate was fitted.
    cause : str
        One sentence: why this verdict.
    growth_rate_per_s : float
        Growth rate ``sigma`` (1/s) of the judged mode, ``exp(sigma t)`` its envelope; nan
        when none was fitted (non-finite record, beyond the guard, at rest, no oscillation).
    growth_rate_se_per_s : float
        Standard error (1/s) of ``growth_rate_per_s`` from the fit.
    """

    status: str
    amplitude: float
    frequency_hz: float
    growth_ratio: float
    cause: str
    growth_rate_per_s: float = math.nan
    growth_rate_se_per_s: float = math.nan

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {self.status!r}")

    def as_dict(self) -> dict:
        """The verdict as a JSON-friendly dict; non-finite numbers become ``None``.

        Returns
        -------
        dict
            Keys ``status``, ``amplitude``, ``frequency_hz``, ``growth_ratio``, ``cause``,
            ``growth_rate_per_s``, ``growth_rate_se_per_s``.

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


@dataclass(frozen=True)
class _Modes:
    """Damped sinusoids fitted to a window (module docstring, step 5)."""

    tau: np.ndarray            # time from the window's centre (s)
    params: np.ndarray         # c0, c1, then (sigma, omega, a, b) per mode
    se: np.ndarray             # standard errors of params
    explained: float           # share of the window's variance the fit explains (R**2)

    @property
    def sigma(self) -> np.ndarray:
        return self.params[2::4]

    @property
    def sigma_se(self) -> np.ndarray:
        return self.se[2::4]

    @property
    def frequency_hz(self) -> np.ndarray:
        return np.abs(self.params[3::4]) / (2.0 * np.pi)

    def amplitude_at(self, tau: float) -> np.ndarray:
        return np.hypot(self.params[4::4], self.params[5::4]) \
            * np.exp(np.clip(self.sigma * tau, -_MAX_EXPONENT, _MAX_EXPONENT))

    def mode(self, k: int) -> np.ndarray:
        """Samples of mode ``k`` over the window."""
        s, w, a, b = self.params[2 + 4 * k : 6 + 4 * k]
        env = np.exp(np.clip(s * self.tau, -_MAX_EXPONENT, _MAX_EXPONENT))
        return env * (a * np.cos(w * self.tau) + b * np.sin(w * self.tau))


def detect_limit_cycle(t, x, *, window=None, min_amplitude, divergence_amplitude=np.inf,
                       rate_tolerance_per_s=DEFAULT_RATE_TOLERANCE_PER_S, min_cycles=4,
                       highpass_hz=None, edge_s=None, unit="") -> LimitCycleVerdict:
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
    rate_tolerance_per_s : float, optional
        Largest ``|sigma|`` (1/s) of an oscillation ``exp(sigma t)`` still counted as
        sustained: a fitted rate above it is "diverged", below its negative a decaying
        transient ("stable"). Default 0.05 1/s, so that +-0.1 1/s is resolved. A window of
        length ``W`` then tolerates an amplitude change of ``exp(rate_tolerance_per_s W)``.
    min_cycles : int, optional
        Fewest complete cycles in the window for a sustained oscillation to be a limit cycle.
        Default 4.
    highpass_hz : float, optional
        Cut-off (Hz) of a causal Butterworth high-pass (order 4, run twice forwards over the
        whole record from its start, so order 8 in magnitude) used instead of the linear
        detrend, so that slow drifts, e.g. the response to a 0.17 Hz torque ramp, do not count
        as oscillation; modes below it are drift. Keep it well below the oscillation frequency.
        The filter's start-up transient decays over about ``1 / highpass_hz`` s, so samples
        within ``edge_s`` (default ``3 / highpass_hz``) of the record's start are left out of
        the window. A corner of the drift inside the window rings the filter's own poles
        (about ``-2.4`` 1/s at 1 Hz), which the fit sees decaying, not growing.
    edge_s : float, optional
        Time (s) set aside at the start of the record after high-pass filtering.
    unit : str, optional
        Unit of ``x``, used only in the ``cause`` sentence.

    Returns
    -------
    LimitCycleVerdict
        Status, amplitude, frequency, growth ratio and rate (with its standard error) and the
        reason.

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
    measured figures are in ``tests/experiments/analysis/test_limit_cycle.py``; the benchmark of
    labelled signals is
    ``bench/detector_bench.py``.)

    Motion above ``min_amplitude`` with fewer than two complete cycles is "stable": a drift,
    growing or not, is no oscillation; a runaway is caught by ``divergence_amplitude`` or by the
    non-finite check. A sustained oscillation with fewer than ``min_cycles``
    cycles is reported "stable" with a cause saying so; lengthen the window to confirm it.
    Broadband motion above ``min_amplitude`` (noise, chaotic chatter) is not rejected: if its
    rate is within the tolerance it is a "limit_cycle", and the cause flags irregular periods
    and a spectral peak that disagrees with the zero-crossing frequency. Two tones closer than
    about ``1 / W`` Hz cannot be told apart in a window of ``W`` s: their beat is then read as
    growth or decay.

    Examples
    --------
    >>> t = np.arange(0.0, 4.0, 1e-3)
    >>> x = 0.012 * np.sin(2 * np.pi * 31.2 * t)
    >>> v = detect_limit_cycle(t, x, min_amplitude=1e-4, unit="rad")
    >>> v.status, round(v.amplitude, 6), round(v.frequency_hz, 3), abs(v.growth_rate_per_s) < 1e-9
    ('limit_cycle', 0.012, 31.2, True)
    >>> v.cause
    'amplitude 0.012 rad sustained over 62 cycles at 31.2 Hz (rate 0 +- 0 1/s)'
    >>> v = detect_limit_cycle(t, np.exp(-0.1 * t) * x, min_amplitude=1e-4)
    >>> v.status, round(v.growth_rate_per_s, 6)
    ('stable', -0.1)
    """
    t, x = _check_record(t, x)
    start, stop = _check_window(t, window)
    _check_thresholds(min_amplitude, divergence_amplitude, rate_tolerance_per_s, min_cycles)
    dt = float(np.median(np.diff(t)))
    if highpass_hz is not None:
        _check_highpass(highpass_hz, t, start, stop, edge_s)
        margin = _EDGE_PERIODS / highpass_hz if edge_s is None else float(edge_s)
    units = f" {unit}" if unit else ""
    tol = float(rate_tolerance_per_s)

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
        inside &= t >= t[0] + margin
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

    span = float(tw[-1] - tw[0])
    floor_hz = max(1.0 / span, highpass_hz or 0.0)
    modes = _fit_modes(tw, y, dt, floor_hz)
    judged = _judged_modes(modes, floor_hz, 0.5 * span)
    if judged.size == 0:
        cycles = _find_cycles(tw, y, min_amplitude)
        return LimitCycleVerdict(
            "stable", peak, cycles.frequency_hz, math.nan,
            f"non-oscillatory drift: residual {peak:.3g}{units} with no mode of a cycle or more "
            f"in the window")
    k = _leading_mode(modes, judged, 0.5 * span)
    rate, rate_se = float(modes.sigma[k]), float(modes.sigma_se[k])
    clean = y - sum((modes.mode(j) for j in range(modes.sigma.size)
                     if modes.sigma[j] < -tol and j not in judged), np.zeros_like(y))
    cycles = _find_cycles(tw, clean, min_amplitude)
    how = ""
    if modes.explained < _MIN_FIT_R2 and cycles.amplitudes.size >= 3:
        rate, rate_se = _envelope_rate(cycles)
        how = f", from the extrema: damped sinusoids explain {modes.explained:.0%}"
    growth = math.exp(min(rate * span, 700.0))
    rate_text = f"rate {_pm(rate, rate_se)} 1/s{how}"
    if cycles.count < 2:
        return LimitCycleVerdict(
            "stable", peak, cycles.frequency_hz, growth,
            f"residual {peak:.3g}{units} but {cycles.count} complete cycle(s) in the window: "
            f"no sustained oscillation (a slow drift? set highpass_hz or lengthen the window)",
            rate, rate_se)

    frequency = cycles.frequency_hz
    resolved = abs(rate) > _SIGNIFICANCE * rate_se
    if rate > tol and resolved:
        last = float(modes.amplitude_at(0.5 * span)[k])
        return LimitCycleVerdict(
            "diverged", math.nan, frequency, growth,
            f"growing oscillation: {rate_text}, beyond the tolerance {tol:.3g} 1/s, to "
            f"{last:.3g}{units} at {modes.frequency_hz[k]:.4g} Hz", rate, rate_se)
    if rate < -tol and resolved:
        last = float(np.max(modes.amplitude_at(0.5 * span)[judged]))
        return LimitCycleVerdict(
            "stable", last, frequency, growth,
            f"decaying oscillation: {rate_text}, below -{tol:.3g} 1/s, to {last:.3g}{units} at "
            f"{modes.frequency_hz[k]:.4g} Hz", rate, rate_se)
    amplitude = float(np.median(cycles.amplitudes))
    if cycles.count < min_cycles:
        return LimitCycleVerdict(
            "stable", amplitude, frequency, growth,
            f"amplitude {amplitude:.3g}{units} at {frequency:.4g} Hz over only {cycles.count} "
            f"cycles, fewer than min_cycles={min_cycles}: not confirmed as a limit cycle "
            f"(lengthen the window)", rate, rate_se)
    cause = f"amplitude {amplitude:.3g}{units} sustained over {cycles.count} cycles at " \
            f"{frequency:.4g} Hz ({rate_text})"
    warnings = _irregularities(tw, clean, cycles, dt)
    if rate_se > tol or not resolved and abs(rate) > tol:
        warnings.append(f"rate uncertain: standard error {rate_se:.2g} 1/s above the "
                        f"tolerance")
    if warnings:
        cause += " (" + "; ".join(warnings) + ")"
    return LimitCycleVerdict("limit_cycle", amplitude, frequency, growth, cause, rate, rate_se)


def _pm(value: float, se: float) -> str:
    """``value +- se`` to the precision the error allows (``0 +- 0`` for an exact fit)."""
    if not (math.isfinite(se) and se > 0.0):
        return f"{value:.3g} +- 0" if abs(value) > 1e-12 else "0 +- 0"
    if abs(value) < 1e-12 and se < 1e-12:
        return "0 +- 0"
    return f"{value:.3g} +- {se:.2g}"


def _spectrum_peak(y: np.ndarray, dt: float, floor_hz: float,
                   exclude_hz: np.ndarray) -> tuple[float, float]:
    """Frequency (Hz) and sine amplitude of the highest Hann-windowed spectral peak above
    ``floor_hz``, away (by two bins of the window's main lobe) from ``exclude_hz``."""
    n = y.size
    nfft = 1 << int(math.ceil(math.log2(max(n, min(_FFT_PADDING * n, _FFT_MAX_POINTS)))))
    hann = np.hanning(n)
    spectrum = np.abs(np.fft.rfft(y * hann, nfft)) * 2.0 / hann.sum()
    freqs = np.fft.rfftfreq(nfft, dt)
    usable = freqs >= floor_hz
    for f in exclude_hz:
        usable &= np.abs(freqs - f) > 1.0 / (n * dt)
    if not usable.any():
        return math.nan, 0.0
    i = int(np.flatnonzero(usable)[np.argmax(spectrum[usable])])
    return float(freqs[i]), float(spectrum[i])


def _model(params: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The model of step 5 and its Jacobian with respect to ``params``."""
    jac = np.empty((tau.size, params.size))
    jac[:, 0] = 1.0
    jac[:, 1] = tau
    value = params[0] + params[1] * tau
    for j in range(2, params.size, 4):
        s, w, a, b = params[j : j + 4]
        env = np.exp(np.clip(s * tau, -_MAX_EXPONENT, _MAX_EXPONENT))
        cos, sin = env * np.cos(w * tau), env * np.sin(w * tau)
        mode = a * cos + b * sin
        value = value + mode
        jac[:, j] = tau * mode
        jac[:, j + 1] = tau * (b * cos - a * sin)
        jac[:, j + 2] = cos
        jac[:, j + 3] = sin
    return value, jac


def _fit_modes(t: np.ndarray, y: np.ndarray, dt: float, floor_hz: float) -> _Modes:
    """Damped sinusoids added one at a time at the residual's spectral peak (step 5)."""
    tau = t - 0.5 * (t[0] + t[-1])
    params = np.zeros(2)
    first = None
    residual = y
    for _ in range(_MAX_MODES):
        f, a = _spectrum_peak(residual, dt, floor_hz, np.abs(params[3::4]) / (2 * np.pi))
        if not math.isfinite(f) or (first is not None and a < _MODE_FRACTION * first):
            break
        first = a if first is None else first
        w = 2.0 * np.pi * f
        cos, sin = np.cos(w * tau), np.sin(w * tau)
        ab = np.linalg.lstsq(np.column_stack([cos, sin]), residual, rcond=None)[0]
        trial = np.concatenate([params, [0.0, w, ab[0], ab[1]]])
        fit = optimize.least_squares(lambda p: _model(p, tau)[0] - y, trial,
                                     jac=lambda p: _model(p, tau)[1], x_scale="jac",
                                     method="lm")
        params = fit.x
        residual = y - _model(params, tau)[0]
    value, jac = _model(params, tau)
    dof = max(y.size - params.size, 1)
    s2 = float(np.sum((y - value) ** 2)) / dof
    try:
        cov = np.linalg.pinv(jac.T @ jac) * s2
        se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        se = np.full(params.size, math.nan)
    explained = 1.0 - float(np.sum((y - value) ** 2) / max(np.sum(y**2), 1e-300))
    return _Modes(tau, params, se, explained)


def _leading_mode(modes: _Modes, judged: np.ndarray, tau_end: float) -> int:
    """The judged mode the verdict's rate is taken from: the largest at the end of the window,
    unless another judged mode grows faster by more than three of its standard errors."""
    k = int(judged[np.argmax(modes.amplitude_at(tau_end)[judged])])
    for j in judged:
        if modes.sigma[j] - _SIGNIFICANCE * modes.sigma_se[j] > modes.sigma[k]:
            k = int(j)
    return k


def _envelope_rate(cycles: _Cycles) -> tuple[float, float]:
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


def _judged_modes(modes: _Modes, floor_hz: float, tau_end: float) -> np.ndarray:
    """Indices of the modes the verdict is about: oscillatory (at least ``floor_hz``) and at
    the end of the window at least ``_MODE_FRACTION`` of the largest such mode there."""
    oscillatory = np.flatnonzero(modes.frequency_hz >= floor_hz)
    if oscillatory.size == 0:
        return oscillatory
    end = modes.amplitude_at(tau_end)[oscillatory]
    return oscillatory[end >= _MODE_FRACTION * end.max()]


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


def _check_thresholds(min_amplitude, divergence_amplitude, rate_tolerance_per_s, min_cycles):
    if not (is_real(min_amplitude) and 0.0 < min_amplitude < math.inf):
        raise ValueError(f"min_amplitude must be a positive finite number, got "
                         f"{min_amplitude!r}")
    if not (is_real(divergence_amplitude) and divergence_amplitude > min_amplitude):
        raise ValueError(f"divergence_amplitude must be a number above min_amplitude "
                         f"({min_amplitude!r}), got {divergence_amplitude!r}")
    if not (is_real(rate_tolerance_per_s) and 0.0 < rate_tolerance_per_s < math.inf):
        raise ValueError(f"rate_tolerance_per_s must be a positive finite number (1/s), got "
                         f"{rate_tolerance_per_s!r}")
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
    start = max(start, t[0] + margin)
    n = int(np.count_nonzero((t >= start) & (t <= stop)))
    if n < _MIN_SAMPLES:
        raise ValueError(f"highpass_hz={highpass_hz!r} leaves {n} samples in the window once "
                         f"{margin:.6g} s at the start of the record is set aside for the "
                         f"filter's edge transient; at least {_MIN_SAMPLES} are needed "
                         f"(raise highpass_hz or lengthen the record)")


def _highpass(x: np.ndarray, highpass_hz: float, dt: float) -> np.ndarray:
    """Causal Butterworth high-pass applied twice forwards, started at rest on ``x[0]``."""
    sos = signal.butter(_HIGHPASS_ORDER, highpass_hz, btype="highpass", fs=1.0 / dt,
                        output="sos")
    return signal.sosfilt(sos, signal.sosfilt(sos, x - x[0]))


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
    between = zip(k[:-1], k[1:], rising[:-1], strict=True)
    where = np.array([a + 1 + int((np.argmax if rise else np.argmin)(y[a + 1 : b + 1]))
                      for a, b, rise in between], dtype=int)
    peaks = np.array([_extremum(y, i) for i in where])
    amplitudes = np.abs(2.0 * peaks[1:-1] - peaks[:-2] - peaks[2:]) / 4.0
    return _Cycles(crossings[rising], crossings[~rising], amplitudes, t[where[1:-1]])


def _extremum(y: np.ndarray, i: int) -> float:
    """Extremum at sample ``i`` refined by the parabola through it and its neighbours."""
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
