"""Labelled benchmark of the limit-cycle detector: synthetic signals whose truth is known.

    python bench/detector_bench.py            # under a minute on two cores
    python bench/detector_bench.py --list     # also print every misclassified signal

Each signal is a record (4 s at 1 kHz unless said otherwise) analysed by
:func:`experiments.analysis.limit_cycle.detect_limit_cycle` with its defaults (the second half
of the record, ``rate_tolerance_per_s`` 0.05 1/s) and ``min_amplitude`` 1e-3 of the signal's scale.
Truth, from the construction or the ODE's theory, is one of

``growing``      an oscillation whose envelope grows at 0.1 1/s or faster;
``sustained``    a constant-amplitude oscillation (rate within 0.01 1/s of 0), beats of
                 undamped tones, a periodic non-sinusoidal cycle, a cycle under a transient;
``decaying``     an oscillation decaying at 0.1 1/s or faster;
``no_cycle``     no oscillation: rest, noise below ``min_amplitude``, slow drifts, the forced
                 response of a well-damped system to slow ramps.

The detector's answer is mapped onto these: ``diverged`` is ``growing``, ``limit_cycle``
``sustained``, ``stable`` with a resolved negative rate (a cause saying "decaying")
``decaying``, any other ``stable`` ``no_cycle``. Families (rates in 1/s): exponentially
growing or decaying sines at 3-80 Hz; the same in white noise of 1-10 % of the amplitude;
beats of two tones (undamped, decaying, growing); a fundamental with harmonics; saturated
(clipped, up to relay-like) cycles; a cycle under a decaying transient, and the transient
alone; chirps (linear frequency sweeps 2.6 -> 3.0, 2.6 -> 3.4, 12 -> 14 Hz, over the record or
over the window only) under exponential envelopes, whose rate is that of the envelope; forced
responses of a lightly damped (the seed's elbow: 2.25 Hz, damping ratio 0.13) and of a
well-damped second-order system to triangle ramps, in closed form; Van der Pol and
Hopf normal-form oscillators integrated with ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-9),
whose cycles (``mu > 0``) or foci (``mu < 0``) are known analytically. Beside them, records
shaped like real ones (``bench/realistic_families.py``: through the encoder, ``min_amplitude``
1e-4 rad), split before any tuning into tuning families and held-out ones; the classes gain
``ended`` (a limit cycle reported with the end of its interval) and ``undetermined``, and a
record counts right only if its class, and the saturated amplitude and onset or the end time
where the family knows them, are right. The output ends with the tuning and the held-out
accuracy, one line each. Not part of the test suite; the tests of
:mod:`experiments.analysis.limit_cycle` hold the thresholds at their edges.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from realistic_families import HELD_OUT, MIN_AMPLITUDE_RAD, TUNING, realistic  # noqa: E402

from experiments.analysis.limit_cycle import detect_limit_cycle  # noqa: E402

CLASSES = ("growing", "sustained", "ended", "decaying", "no_cycle", "undetermined")
RATE_HZ = 1000.0


def _t(duration_s: float = 4.0) -> np.ndarray:
    return np.arange(0.0, duration_s, 1.0 / RATE_HZ)


def _sine(t, frequency_hz, phase=0.4):
    return np.sin(2.0 * np.pi * frequency_hz * t + phase)


def _chirp(t, f0, f1, start_s):
    """Unit sine whose frequency is ``f0`` up to ``start_s`` and then rises linearly to ``f1``
    at the record's end (a mode swept as a tendon stiffens); its envelope is exactly 1."""
    rise = (f1 - f0) / (t[-1] - start_s)
    late = np.clip(t - start_s, 0.0, None)
    return np.sin(2.0 * np.pi * (f0 * t + 0.5 * rise * late**2) + 0.4)


def _rate_label(sigma: float) -> str | None:
    if sigma >= 0.1:
        return "growing"
    if sigma <= -0.1:
        return "decaying"
    return "sustained" if abs(sigma) <= 0.01 else None


def _triangle_response(t, half_period_s, frequency_hz, zeta):
    """Response of ``x'' + 2 zeta w x' + w**2 x = w**2 u`` to a unit triangle ``u`` of
    half-period ``half_period_s`` from rest: superposed ramp responses (Ogata, *Modern Control
    Engineering*, 5th ed., sec. 5-3)."""
    w = 2.0 * np.pi * frequency_hz
    wd = w * math.sqrt(1.0 - zeta**2)
    phi = 2.0 * math.atan2(wd, -zeta * w)

    def ramp(tt):
        tt = np.clip(tt, 0.0, None)
        return tt - 2.0 * zeta / w + np.exp(-zeta * w * tt) * np.sin(wd * tt + phi) / wd

    out = np.zeros_like(t)
    for k in range(int(t[-1] / half_period_s) + 1):
        out += (1.0 if k == 0 else 2.0 * (-1) ** k) * ramp(t - k * half_period_s)
    return out / half_period_s


def _integrate(rhs, z0, t):
    sol = solve_ivp(rhs, (0.0, t[-1]), z0, method="DOP853", t_eval=t, rtol=1e-9, atol=1e-12)
    assert sol.success, sol.message
    return sol.y[0]


def signals():
    """Yield ``(family, description, t, x, scale, truth)``; ``scale`` sets ``min_amplitude``."""
    t = _t()
    rng = np.random.default_rng(20260)
    for f in (3.0, 12.0, 31.0, 80.0):
        for sigma in (-1.0, -0.3, -0.1, -0.01, 0.0, 0.01, 0.1, 0.3, 1.0):
            for phase in (0.4, 2.1):
                x = 0.01 * np.exp(sigma * t) * _sine(t, f, phase)
                yield "sine", f"{f:g} Hz, rate {sigma:g}", t, x, 0.01, _rate_label(sigma)
    for f in (12.0, 31.0):
        for sigma in (-0.3, -0.1, 0.0, 0.1, 0.3):
            for noise in (0.01, 0.03, 0.1):
                x = np.exp(sigma * t) * _sine(t, f) + noise * rng.standard_normal(t.size)
                yield "noisy sine", f"{f:g} Hz, rate {sigma:g}, noise {noise:g}", t, x, 1.0, \
                    _rate_label(sigma)
    for f1, f2, ratio in ((12, 13, 1.0), (12, 14.5, 0.5), (12, 20, 1.0), (5, 7, 0.7),
                          (31, 33, 1.0)):
        for sigma in (0.0, -0.3, 0.3):
            x = np.exp(sigma * t) * (_sine(t, f1) + ratio * _sine(t, f2, 2.0))
            yield "beats", f"{f1:g}+{f2:g} Hz x{ratio:g}, rate {sigma:g}", t, x, 1.0, \
                _rate_label(sigma)
    for f in (8.0, 20.0):
        for sigma in (-0.3, -0.1, 0.0, 0.1, 0.3):
            x = np.exp(sigma * t) * (_sine(t, f) + 0.3 * _sine(t, 2 * f, 1.0)
                                     + 0.2 * _sine(t, 3 * f, 2.0))
            yield "harmonics", f"{f:g} Hz + 2nd, 3rd, rate {sigma:g}", t, x, 1.0, \
                _rate_label(sigma)
    for f in (5.0, 12.0, 31.0):
        for gain in (1.5, 3.0, 10.0, 100.0):
            x = np.clip(gain * _sine(t, f), -1.0, 1.0)
            yield "saturated", f"{f:g} Hz clipped at 1/{gain:g}", t, x, 1.0, "sustained"
        x = np.sign(_sine(t, f)) + 0.05 * rng.standard_normal(t.size)
        yield "saturated", f"{f:g} Hz relay in 5 % noise", t, x, 1.0, "sustained"
    for ft in (5.0, 12.0, 30.0):
        for decay in (2.0, 4.0):
            for size in (5.0, 20.0):
                x = _sine(t, 12.0) + size * np.exp(-decay * t) * _sine(t, ft, 1.0)
                yield "transient", f"12 Hz cycle + {ft:g} Hz x{size:g} at -{decay:g}", t, x, \
                    1.0, "sustained"
            x = np.exp(-decay * (t - 2.0)) * _sine(t, ft, 1.0)
            yield "transient", f"{ft:g} Hz transient alone at -{decay:g}", t, x, 1.0, \
                "decaying"
    t9 = _t(9.0)
    for half in (2.0, 3.0, 4.0):
        for zeta, truth in ((0.13, "decaying"), (0.7, "no_cycle")):
            x = 0.2 * _triangle_response(t9, half, 2.25, zeta)
            corner = half * math.ceil(4.5 / half)
            window = (corner - half + 0.5, corner)
            for hp in (None, 1.0):
                yield "forced ramp", (f"triangle {half:g} s, zeta {zeta:g}, window {window}, "
                                      f"highpass {hp}"), t9, x, 0.2, truth, \
                    dict(window=window, highpass_hz=hp, edge_s=0.25 if hp else None)
    for f0, f1 in ((2.6, 3.0), (2.6, 3.4), (12.0, 14.0)):
        for sigma in (-0.3, -0.1, 0.0, 0.1, 0.3):
            for start in (0.0, 2.0):        # swept over the record, or over the window only
                x = np.exp(sigma * t) * _chirp(t, f0, f1, start)
                yield "chirp", f"{f0:g} -> {f1:g} Hz from {start:g} s, rate {sigma:g}", t, x, \
                    1.0, _rate_label(sigma)
    t2 = _t(2.0)
    for stop in (1.8, 1.85, 1.9):
        for second in (0.0, 0.2):
            # a 25 Hz ring-down stopped by friction at `stop` (its envelope linear from 1.2 s),
            # with a second mode at 13 Hz, below min_amplitude alone, stopped with it; judged
            # in a 0.5 s window ending 0.05-0.15 s later, min_amplitude a third of the ring's
            # start (as the adaptive-compliance study's windows after a dither burst)
            on = np.clip((stop - t2) / (stop - 1.2), 0.0, None)
            x = on * _sine(t2, 25.0) + second * (t2 < stop) * _sine(t2, 13.0, 0.0)
            x = x + 0.013 * rng.standard_normal(t2.size)
            yield "friction ring-down", f"25 Hz + {second:g} at 13 Hz, stops at {stop:g} s", \
                t2, x, 333.0, "decaying", dict(window=(1.45, 1.95), highpass_hz=5.0, edge_s=0.6)
    for tone, truth in ((0.0, "decaying"), (0.1, "decaying"), (0.27, "sustained")):
        # a ring-down not yet at rest at the window's end, over a sustained 13 Hz tone below
        # or above min_amplitude (0.167)
        x = np.clip((2.0 - t2) / 0.8, 0.0, None) * _sine(t2, 25.5) + tone * _sine(t2, 13.0, 0.0)
        yield "friction ring-down", f"unfinished, over a 13 Hz tone of {tone:g}", t2, x, 167.0, \
            truth, dict(window=(1.45, 1.95), highpass_hz=5.0, edge_s=0.6)
    for name, x in (("rest", np.zeros_like(t)), ("offset", np.full_like(t, 3.0)),
                    ("ramp", 0.5 * t), ("slow sine 0.1 Hz", np.sin(2 * np.pi * 0.1 * t)),
                    ("exp drift", np.exp(0.8 * t) * 1e-3),
                    ("noise below threshold", 1e-4 * rng.standard_normal(t.size))):
        yield "no cycle", name, t, x, 1.0, "no_cycle"
    t8 = _t(8.0)
    w0 = 2.0 * np.pi * 5.0
    for mu in (0.1, 0.3, 1.0, 2.0, 4.0):
        for x0 in (1.9, 3.0):
            def vdp(_, z, mu=mu):
                return [z[1], mu * w0 * (1.0 - z[0] ** 2) * z[1] - w0**2 * z[0]]
            yield "van der pol", f"mu {mu:g}, x0 {x0:g}", t8, _integrate(vdp, [x0, 0.0], t8), \
                2.0, "sustained"
    for mu in (-0.01, -0.03):                 # focus: rate mu w0 / 2 = -0.16, -0.47 1/s
        for x0 in (0.3, 0.8):
            def vdp(_, z, mu=mu):
                return [z[1], mu * w0 * (1.0 - z[0] ** 2) * z[1] - w0**2 * z[0]]
            yield "van der pol", f"mu {mu:g}, x0 {x0:g}", t8, _integrate(vdp, [x0, 0.0], t8), \
                1.0, "decaying"
    for f in (3.0, 12.0):
        w = 2.0 * np.pi * f
        for mu in (0.5, 2.0, 8.0):
            for r0 in (0.1, 2.0):
                def hopf(_, z, mu=mu, w=w):
                    r2 = z[0] ** 2 + z[1] ** 2
                    return [mu * z[0] - w * z[1] - z[0] * r2, w * z[0] + mu * z[1] - z[1] * r2]
                # cycle radius sqrt(mu); from r0 within 1e-4 of it by the window at t >= 5/mu
                tt = _t(max(4.0, 10.0 / mu))
                yield "hopf", f"{f:g} Hz, mu {mu:g}, r0 {r0:g} sqrt(mu)", tt, \
                    _integrate(hopf, [r0 * math.sqrt(mu), 0.0], tt), math.sqrt(mu), "sustained"
        for mu, r0, truth in ((-0.1, 1.0, "decaying"), (-0.3, 1.0, "decaying"),
                              (-1.0, 1.0, "decaying"), (0.3, 1e-5, "growing"),
                              (1.0, 1e-5, "growing")):
            def hopf(_, z, mu=mu, w=w):
                r2 = z[0] ** 2 + z[1] ** 2
                return [mu * z[0] - w * z[1] - z[0] * r2, w * z[0] + mu * z[1] - z[1] * r2]
            scale = r0 * math.exp(mu * 4.0) if mu > 0 else math.exp(2.0 * mu)
            yield "hopf", f"{f:g} Hz, mu {mu:g}, r0 {r0:g}", t, \
                _integrate(hopf, [r0, 0.0], t), scale, truth


def predicted_class(verdict) -> str:
    """The verdict as a bench class: ``ended`` is a limit cycle with the end of its interval."""
    if verdict.status == "diverged":
        return "growing"
    if verdict.status == "limit_cycle":
        ended = math.isfinite(getattr(verdict, "cycle_end_s", math.nan))
        return "ended" if ended else "sustained"
    if verdict.status != "stable":
        return verdict.status
    return "decaying" if verdict.cause.startswith("decaying") else "no_cycle"


UNSTABLE = ("growing", "sustained", "ended")   # truths of a loop that oscillated
SHOWN_STABLE = ("decaying", "no_cycle")        # truths and answers of a loop shown stable
ONSET_TOLERANCE_S = 0.15                        # saturation onset or cycle end, +- (s)
AMPLITUDE_RTOL = 0.15                           # saturated amplitude, relative


def field_errors(verdict, expected: dict) -> list[str]:
    """What a right class got wrong in the fields ``expected`` names."""
    errors = []
    a = getattr(verdict, "saturated_amplitude", math.nan)
    if "saturated_amplitude" in expected and not abs(a - expected["saturated_amplitude"]) \
            <= AMPLITUDE_RTOL * expected["saturated_amplitude"]:
        errors.append(f"saturated amplitude {a:.3g}, truth {expected['saturated_amplitude']:g}")
    for key, field in (("onset_s", "saturation_onset_s"), ("end_s", "cycle_end_s")):
        got = getattr(verdict, field, math.nan)
        if key in expected and not abs(got - expected[key]) <= ONSET_TOLERANCE_S:
            errors.append(f"{field} {got:.3f}, truth {expected[key]:g}")
    return errors


def labelled(held_out: bool):
    """``(family, text, t, x, min_amplitude, truth, kwargs, expected)`` of one split: the
    synthetic families above and the realistic tuning families, or the held-out families."""
    if not held_out:
        for item in signals():
            family, text, t, x, scale, truth = item[:6]
            if truth is not None:
                yield family, text, t, x, 1e-3 * scale, truth, (item[6] if len(item) > 6
                                                                 else {}), {}
    for family, text, t, x, truth, kwargs, expected in realistic(held_out):
        kwargs = {k: v for k, v in kwargs.items() if v is not None}
        yield family, text, t, x, MIN_AMPLITUDE_RAD, truth, kwargs, expected


def run(show_misses: bool) -> int:
    confusion = Counter()
    per_family = Counter()
    family_total = Counter()
    split_of = {}
    misses = []
    start = time.perf_counter()
    tuning = sorted({f(np.random.default_rng(0)).__next__()[0] for f in TUNING})
    held = sorted({f(np.random.default_rng(0)).__next__()[0] for f in HELD_OUT})
    print("split, fixed before tuning: tuning families = the synthetic ones and "
          + ", ".join(tuning) + "; held-out families = " + ", ".join(held))
    for held_out in (False, True):
        for family, text, t, x, min_amplitude, truth, kwargs, expected in labelled(held_out):
            v = detect_limit_cycle(t, x, min_amplitude=min_amplitude, **kwargs)
            guess = predicted_class(v)
            wrong = field_errors(v, expected) if guess == truth else []
            confusion[truth, guess] += 1
            family_total[family] += 1
            split_of[family] = "held-out" if held_out else "tuning"
            per_family[family] += guess == truth and not wrong
            if guess != truth or wrong:
                misses.append(f"{family}: {text}: truth {truth}, got {guess}"
                              f"{' (' + '; '.join(wrong) + ')' if wrong else ''} ({v.cause})")
    wall = time.perf_counter() - start
    n = sum(family_total.values())
    print(f"{n} labelled signals, {wall:.0f} s")
    width = max(len(c) for c in CLASSES) + 2
    print("truth \\ detector".ljust(18) + "".join(c.rjust(width) for c in CLASSES)
          + "  accuracy".rjust(12))
    for truth in CLASSES:
        row = [confusion[truth, guess] for guess in CLASSES]
        total = sum(row)
        acc = f"{confusion[truth, truth] / total:.1%}" if total else "-"
        print(truth.ljust(18) + "".join(str(r).rjust(width) for r in row) + acc.rjust(12))
    print("per family (right class and fields / records):")
    for f in family_total:
        print(f"  {split_of[f]:9s} {f:24s} {per_family[f]:4d}/{family_total[f]:<4d} "
              f"{per_family[f] / family_total[f]:6.1%}")
    crossed = sum(confusion[a, b] for a in UNSTABLE for b in SHOWN_STABLE) \
        + sum(confusion[a, b] for a in SHOWN_STABLE for b in UNSTABLE)
    print(f"stable <-> unstable confusions {crossed} (an oscillating loop called stable, or a "
          f"stable one called oscillating)")
    for split in ("tuning", "held-out"):
        fams = [f for f in family_total if split_of[f] == split]
        right = sum(per_family[f] for f in fams)
        total = sum(family_total[f] for f in fams)
        print(f"{split} accuracy".ljust(19) + f"{right / total:5.1%} (n={total})")
    if show_misses or len(misses) <= 10:
        for line in misses:
            print("  miss: " + line)
    return 0


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--list", action="store_true", help="print every misclassified signal")
    sys.exit(run(parser.parse_args().list))
