"""The frequency-sweep check and the rate's formatting of
:func:`experiments.analysis.limit_cycle.detect_limit_cycle` (its docstring, step 6)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from experiments.analysis.cycles import envelope_rate, find_cycles

_SWEEP_SEPARATION = 1.0        # modes closer than this / W (Hz) may be one swept mode


def sweep_check(tw, y, modes, k: int, judged, tol: float, span: float, min_amplitude: float):
    """The extrema's rate, when it overrules a growing fitted mode ``k`` (module docstring,
    step 6): ``(rate, se, how)``, or None when the fit's growth stands."""
    f = modes.frequency_hz
    reach = _SWEEP_SEPARATION / span
    keep = {k}                  # the chain of modes each within reach of the next
    while grown := {j for j in range(f.size) if j not in keep
                    and min(abs(f[j] - f[i]) for i in keep) < reach}:
        keep |= grown
    near = sorted(keep - {k})
    if not near:
        return None
    rest = y - sum((modes.mode(j) for j in range(f.size)
                    if modes.sigma[j] < -tol and j not in judged and j not in keep),
                   np.zeros_like(y))
    cycles = find_cycles(tw, rest, min_amplitude)
    rate, rate_se = envelope_rate(cycles)
    late = cycles.times_s >= 0.5 * (tw[0] + tw[-1])
    late_rate, _ = envelope_rate(replace(cycles, amplitudes=cycles.amplitudes[late],
                                         times_s=cycles.times_s[late]))
    if not (math.isfinite(rate) and rate <= tol and math.isfinite(late_rate)
            and late_rate <= tol):
        return None
    j = min(near, key=lambda i: abs(f[i] - f[k]))
    return rate, rate_se, (
        f", from the extrema: the fit's mode growing at {modes.sigma[k]:.3g} 1/s "
        f"({f[k]:.4g} Hz) lies {abs(f[j] - f[k]):.2g} Hz from one at {f[j]:.4g} Hz, within "
        f"{_SWEEP_SEPARATION:g}/W, and the extrema do not grow: a frequency sweep")


def pm(value: float, se: float) -> str:
    """``value +- se`` to the precision the error allows (``0 +- 0`` for an exact fit)."""
    if not (math.isfinite(se) and se > 0.0):
        return f"{value:.3g} +- 0" if abs(value) > 1e-12 else "0 +- 0"
    if abs(value) < 1e-12 and se < 1e-12:
        return "0 +- 0"
    return f"{value:.3g} +- {se:.2g}"
