"""Describing functions of the real PHANToM's nonlinearities, and the limit cycles they predict.

The sampled loop of :mod:`experiments.references.phantom` is linear; the device is not. Three
nonlinearities, each with its describing function ``N(A)`` (the first harmonic of its output
for the input ``b + A sin wt``, over ``A``; Gelb and Vander Velde 1968, ch. 2):

Quantisation of the encoder (:func:`quantiser_df`, :class:`QuantiserNonlinearity`)
    A staircase of steps ``D`` at thresholds ``t_k``: each threshold inside ``b +- A`` adds
    ``(2 D / (pi A)) sqrt(1 - ((t_k - b) / A)^2)``. For the rounding quantiser about a tread
    (thresholds ``(k + 1/2) D``, ``b = 0``) this is Gelb and Vander Velde's
    ``N = (4 D / (pi A)) sum_{i=1}^{n} sqrt(1 - ((2i - 1) D / (2 A))^2)``, 0 below ``D/2``,
    at most ``4/pi`` (at ``A = D / sqrt 2``), tending to 1. The PHANToM's incremental encoder
    floors (thresholds ``k D``, ``D = 2 pi / (4096 n)``: 1.15e-4 rad at q1), so where the
    operating point sits between counts matters; ``offset`` is ``b`` relative to the grid.
    Quantisation is a gain of up to ``4/pi`` on small signals (Diolaiti et al. 2006 discuss its
    effect on haptic stability).
Coulomb friction of the joint (:func:`coulomb_df`, :class:`CoulombNonlinearity`)
    ``-f_c sign(v)`` on the joint velocity: a relay, ``N(V) = 4 f_c / (pi V)`` for velocity
    amplitude ``V`` (Gelb and Vander Velde). At ``V = w A`` it is a viscous damper
    ``b_eq(A, w) = 4 f_c / (pi w A)``: it acts in continuous time inside the sampled plant, so
    it is added to the plant's damping before the zero-order hold (:func:`friction_cycle`),
    which is exact for the describing-function approximation (no discrete-time surrogate).
Saturation of the motor command (``control.saturation_nonlinearity``)
    ``N = (2/pi)(asin(a/A) + (a/A) sqrt(1 - (a/A)^2))`` above the limit ``a``, 1 below.

Harmonic balance on the sampled loop (:func:`loop_frequency_response`,
:func:`series_cycle`): quantiser and saturation sit in the loop's signal path, between samples,
so the linear part is the discrete loop gain ``H(e^{jwT}) = C(e^{jwT}) P(e^{jwT})`` (servo law
with its delay times the ZOH plant), and a cycle of amplitude ``A`` at ``w`` solves
``1 + N(A) H(e^{jwT}) = 0``: ``w`` the phase crossover of ``H`` and ``N(A) = -1 / H``. For a
spring, ``-1/H`` at the crossover is ``K_crit / K``: saturation (``N <= 1``) can only meet it
above the linear onset, the quantiser (``N <= 4/pi`` about a tread) also a little below it.
``control.describing_function_response`` evaluates ``H(1j w)``, which for a discrete system is
not its frequency response: the discrete response is handed to it as an ``FRD``.

A cycle is stable (observed) when the loop's gain falls as the amplitude grows through it
(``dN/dA < 0`` where ``-1/H`` is crossed from the unstable side; Gelb and Vander Velde
1968, ch. 2): the
saturation's, and the quantiser's on the falling side of ``N``; friction's is unstable, a
threshold: below it the joint sticks and the motion decays, above it grows (to saturation).

Bounds of the literature, in the loop's units (joint torque per radian at q1): Colgate and
Schenkel (1997) ``b > K T / 2 + |B|``, Abbott and Okamura (2005) ``K <= min(2 b / T, 2 f_c /
D)`` (:func:`passivity_bounds`, from :mod:`experiments.analysis.sampled_theory`).
"""

from __future__ import annotations

import math
from dataclasses import replace

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from experiments.analysis.sampled_theory import abbott_okamura_bound, passivity_bound
from experiments.references.phantom import (
    LoopModel,
    continuous_plant,
    servo_law,
    spectral_radius,
)

__all__ = [
    "QUANTISER_KINDS",
    "quantiser",
    "quantiser_df",
    "QuantiserNonlinearity",
    "coulomb_df",
    "CoulombNonlinearity",
    "harmonic_balance_df",
    "loop_frequency_response",
    "series_cycle",
    "friction_cycle",
    "friction_onset",
    "encoder_cycle",
    "sampled_encoder_run",
    "passivity_bounds",
]

QUANTISER_KINDS = ("round", "floor")
"""Rounding quantiser (thresholds at ``(k + 1/2) D``) and floor / incremental encoder
(thresholds at ``k D``)."""


def _kind(kind: str) -> float:
    if kind not in QUANTISER_KINDS:
        raise ValueError(f"kind={kind!r}: allowed {', '.join(QUANTISER_KINDS)}")
    return 0.5 if kind == "round" else 0.0


def quantiser(x: ArrayLike, step: float, kind: str = "floor") -> NDArray[np.float64]:
    """``round(x / D) D`` or ``floor(x / D) D``."""
    shift = _kind(kind)
    return np.floor(np.asarray(x, dtype=float) / step + shift) * step


def quantiser_df(amplitude: ArrayLike, step: float, offset: float = 0.0,
                 kind: str = "round") -> NDArray[np.float64] | float:
    """Describing function of a quantiser for ``offset + A sin wt`` (module docstring).

    Exact: ``N = (2 D / (pi A)) sum_k sqrt(1 - ((t_k - b) / A)^2)`` over the thresholds ``t_k``
    with ``|t_k - b| < A``. Real (a static single-valued map has no phase).

    Examples
    --------
    >>> round(quantiser_df(1 / math.sqrt(2), 1.0), 6) == round(4 / math.pi, 6)
    True
    >>> quantiser_df(0.4, 1.0)
    0.0
    """
    if not step > 0:
        raise ValueError(f"step={step!r}: must be > 0")
    shift = _kind(kind)
    amps = np.atleast_1d(np.asarray(amplitude, dtype=float))
    if np.any(amps <= 0):
        raise ValueError("amplitude must be > 0")
    out = np.zeros(amps.shape)
    for i, a in enumerate(amps):
        k_lo = math.ceil((offset - a) / step - shift)
        k_hi = math.floor((offset + a) / step - shift)
        t = (np.arange(k_lo, k_hi + 1) + shift) * step
        u = (t - offset) / a
        u = u[np.abs(u) < 1.0]
        out[i] = 2.0 * step / (math.pi * a) * float(np.sum(np.sqrt(1.0 - u * u)))
    return float(out[0]) if np.ndim(amplitude) == 0 else out


class QuantiserNonlinearity(control.DescribingFunctionNonlinearity):
    """The quantiser as a python-control describing-function nonlinearity (about ``offset``)."""

    def __init__(self, step: float, offset: float = 0.0, kind: str = "round"):
        super().__init__()
        _kind(kind)
        self.step, self.offset, self.kind = float(step), float(offset), kind

    def __call__(self, x):
        return quantiser(self.offset + x, self.step, self.kind) - self.offset

    def _isstatic(self):
        return True

    def describing_function(self, A):
        return quantiser_df(A, self.step, self.offset, self.kind)


def coulomb_df(velocity_amplitude: ArrayLike, friction: float) -> NDArray[np.float64] | float:
    """``N(V) = 4 f_c / (pi V)``: Coulomb friction ``f_c sign(v)`` for ``v = V sin wt``.

    Examples
    --------
    >>> round(coulomb_df(2.0, math.pi), 12)
    2.0
    """
    v = np.asarray(velocity_amplitude, dtype=float)
    if np.any(v <= 0) or not friction >= 0:
        raise ValueError("velocity amplitude must be > 0 and friction >= 0")
    out = 4.0 * friction / (math.pi * v)
    return float(out) if out.ndim == 0 else out


class CoulombNonlinearity(control.DescribingFunctionNonlinearity):
    """Coulomb friction ``f_c sign(v)`` (a relay) as a python-control nonlinearity."""

    def __init__(self, friction: float):
        super().__init__()
        self.friction = float(friction)

    def __call__(self, v):
        return self.friction * np.sign(v)

    def _isstatic(self):
        return True

    def describing_function(self, A):
        return coulomb_df(A, self.friction)


def harmonic_balance_df(nonlinearity, amplitude: float, offset: float = 0.0,
                        samples: int = 20000) -> complex:
    """First harmonic of ``F(offset + A sin theta)`` over ``A``, by the midpoint rule on
    ``samples`` points of a period: ``(1/(pi A)) int F sin + j (1/(pi A)) int F cos``.
    ``nonlinearity`` is called once on the array of samples (a vectorised map)."""
    theta = (np.arange(samples) + 0.5) * (2 * math.pi / samples)
    y = np.asarray(nonlinearity(offset + amplitude * np.sin(theta)), dtype=float).ravel()
    b1 = 2.0 / samples * float(np.sum(y * np.sin(theta)))
    a1 = 2.0 / samples * float(np.sum(y * np.cos(theta)))
    return complex(b1, a1) / amplitude


def loop_frequency_response(loop: LoopModel, limb, omega_rad_s: ArrayLike
                            ) -> NDArray[np.complex128]:
    """``H(e^{jwT}) = C P``: the discrete loop gain (servo law with delay, ZOH plant)."""
    plant = control.sample_system(continuous_plant(loop, limb), loop.period_s, method="zoh")
    gain = servo_law(loop) * plant
    return np.asarray(gain(np.exp(1j * np.asarray(omega_rad_s) * loop.period_s))).ravel()


def series_cycle(loop: LoopModel, limb, nonlinearity, amplitudes: ArrayLike,
                 band_hz: tuple[float, float] = (2.0, 60.0), points: int = 1200) -> list[dict]:
    """Cycles of a nonlinearity in the loop's signal path: ``1 + N(A) H(e^{jwT}) = 0``.

    Uses ``control.describing_function_response`` on the discrete loop's response as an
    ``FRD`` over ``band_hz``. Returns each intersection's amplitude (the nonlinearity's input,
    its units), frequency (Hz) and whether it is stable (``N`` falls with ``A`` there).
    """
    omega = 2 * math.pi * np.linspace(band_hz[0], band_hz[1], points)
    h = loop_frequency_response(loop, limb, omega)
    frd = control.frd(h, omega, smooth=True)
    amps = np.asarray(amplitudes, dtype=float)
    resp = control.describing_function_response(frd, nonlinearity, amps, omega=omega,
                                                refine=False, warn_nyquist=False)
    out = []
    for a, w in resp.intersections:
        da = 1e-3 * a
        slope = (control.describing_function(nonlinearity, a + da)
                 - control.describing_function(nonlinearity, a - da)).real
        out.append({"amplitude": float(a), "frequency_hz": float(w / (2 * math.pi)),
                    "stable": bool(slope < 0)})
    return out


def friction_cycle(loop: LoopModel, limb_name: str, level: float, friction_nm: float,
                   preset=None, *, max_damping_nms_rad: float = 1.0,
                   rtol: float = 1e-6) -> dict:
    """Friction's cycle at ``level``: the equivalent damping ``b_eq`` that puts the sampled loop
    on the unit circle, and the amplitude ``A = 4 f_c / (pi w b_eq)`` it means (module doc).

    Returns ``exists`` False (with ``reason``) where the frictionless loop is already stable
    (friction only adds damping) or where even ``max_damping_nms_rad`` does not stabilise it.
    The cycle is unstable: a threshold of the initial amplitude.
    """
    rho0, _ = spectral_radius(loop, limb_name, level, preset)
    if rho0 <= 1.0:
        return {"exists": False, "reason": "the frictionless loop is stable: friction only "
                "adds damping", "amplitude_rad": None, "frequency_hz": None}
    base = loop.device_damping

    def rho(extra):
        return spectral_radius(replace(loop, device_damping_nms_rad=base + extra), limb_name,
                               level, preset)

    if rho(max_damping_nms_rad)[0] > 1.0:
        return {"exists": False, "reason": f"b_eq > {max_damping_nms_rad} N m s/rad needed",
                "amplitude_rad": None, "frequency_hz": None}
    lo, hi = 0.0, max_damping_nms_rad
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if rho(mid)[0] > 1.0:
            lo = mid
        else:
            hi = mid
    b_eq = 0.5 * (lo + hi)
    f_hz = rho(lo)[1]
    amp = 4.0 * friction_nm / (math.pi * 2 * math.pi * f_hz * b_eq)
    return {"exists": True, "reason": None, "stable": False, "equivalent_damping_nms_rad": b_eq,
            "amplitude_rad": amp, "frequency_hz": f_hz}


def friction_onset(loop: LoopModel, limb_name: str, friction_nm: float, amplitude_rad: float,
                   preset=None, *, tolerance: float = 1e-3) -> float | None:
    """Co-contraction above which an oscillation of ``amplitude_rad`` grows despite friction:
    the level where :func:`friction_cycle`'s threshold falls to ``amplitude_rad`` (the
    threshold falls with level above the linear onset). None if it stays above it up to 1.

    This is the onset a run started ``amplitude_rad`` off sees on the device with friction.
    """
    def grows(level):
        c = friction_cycle(loop, limb_name, level, friction_nm, preset, rtol=1e-4)
        return c["exists"] and c["amplitude_rad"] < amplitude_rad

    if not grows(1.0):
        return None
    lo, hi = 0.0, 1.0
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if grows(mid) else (mid, hi)
    return 0.5 * (lo + hi)


def encoder_cycle(loop: LoopModel, limb, step: float, *, anchor_offset: float = 0.0,
                  amplitudes: ArrayLike | None = None, samples: int = 4096) -> list[dict]:
    """Cycles of the floor encoder under the spring, with the mean shift they cause (dual-input
    describing function, Gelb and Vander Velde ch. 6).

    The spring pulls towards its anchor, which sits ``anchor_offset`` above a count edge; a
    cycle ``b + A sin wt`` about mean ``b`` (from the anchor) must balance in its mean,
    ``b = -P(1) K mean(Q(b + A sin))`` (``P(1)`` the plant's static compliance at q1), and in
    its first harmonic, ``1 + N(A, b) H(e^{jwT}) = 0`` at the phase crossover of ``H``.
    For each ``A`` the mean is solved by bisection, then ``N(A, b(A)) = -1/H`` is located.
    Returns each solution's amplitude, mean (rad), frequency (Hz) and stability (``N``
    falling with ``A``).
    """
    k = loop.stiffness_nm_rad
    plant = continuous_plant(loop, limb)
    compliance = float(np.real(control.dcgain(plant)))
    omega = 2 * math.pi * np.linspace(2.0, 60.0, 6000)
    h = loop_frequency_response(loop, limb, omega)
    cross = np.nonzero((h.imag[:-1] * h.imag[1:] <= 0) & (h.real[:-1] < 0))[0]
    if cross.size == 0:
        return []
    i = cross[np.argmax(-h.real[cross])]
    w_pc = float(omega[i] - h.imag[i] * (omega[i + 1] - omega[i]) / (h.imag[i + 1] - h.imag[i]))
    target = -1.0 / float(np.real(loop_frequency_response(loop, limb, [w_pc])[0]))
    theta = (np.arange(samples) + 0.5) * (2 * math.pi / samples)
    sin = np.sin(theta)

    def mean_q(b, a):
        return float(np.mean(quantiser(anchor_offset + b + a * sin, step) - anchor_offset))

    def mean_of(a):
        lo, hi = -2.0 * step - a, 2.0 * step + a     # residual b + P K mean_Q is increasing
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if mid + compliance * k * mean_q(mid, a) > 0:
                hi = mid
            else:
                lo = mid
        return 0.5 * (lo + hi)

    amps = (np.geomspace(0.02 * step, 5.0 * step, 300) if amplitudes is None
            else np.asarray(amplitudes, dtype=float))
    gain = np.array([quantiser_df(a, step, anchor_offset + mean_of(a), "floor") for a in amps])
    out = []
    for j in np.nonzero(np.diff(np.sign(gain - target)) != 0)[0]:
        a = amps[j] + (target - gain[j]) * (amps[j + 1] - amps[j]) / (gain[j + 1] - gain[j])
        out.append({"amplitude_rad": float(a), "mean_rad": mean_of(a),
                    "frequency_hz": w_pc / (2 * math.pi),
                    "stable": bool(gain[j + 1] < gain[j])})
    return out


def sampled_encoder_run(loop: LoopModel, limb, step: float, duration_s: float, *,
                        offset_rad: float = 0.002, anchor_offset: float = 0.0) -> NDArray:
    """q1 (rad, from the anchor) of the independent sampled loop with the floor encoder, tick by
    tick: the exact nonlinear response of :func:`experiments.references.phantom.continuous_plant`
    under the zero-order hold, ``tau_k = -z^-d (K + B (1 - z^-1)/T) Q(q1_k)`` (no MuJoCo).
    ``step = 0`` is the linear loop. Starts at rest with q1 displaced by ``offset_rad``."""
    plant = control.sample_system(continuous_plant(loop, limb), loop.period_s, method="zoh")
    a, b, c = np.asarray(plant.A), np.asarray(plant.B)[:, 0], np.asarray(plant.C)[0]
    k, bt, d = loop.stiffness_nm_rad, loop.damping_nms_rad / loop.period_s, loop.delay_samples
    x = np.zeros(a.shape[0])
    x[0] = offset_rad
    n = int(round(duration_s / loop.period_s))
    out = np.empty(n)
    queue = [0.0] * int(d)
    previous = None
    for i in range(n):
        out[i] = y = float(c @ x)
        meas = y if step == 0 else float(quantiser(anchor_offset + y, step)) - anchor_offset
        rate = 0.0 if previous is None else (meas - previous) / 1.0
        previous = meas
        queue.append(-(k * meas + bt * rate))
        x = a @ x + b * queue.pop(0)
    return out


def passivity_bounds(loop: LoopModel, friction_nm: float, resolution_rad: float) -> dict:
    """Colgate-Schenkel and Abbott-Okamura bounds on ``K`` (N m/rad at q1) with the device's own
    joint damping ``b`` (the limb's damping is not in them: they are the device's)."""
    b = loop.device_damping
    return {"colgate_schenkel_nm_rad": passivity_bound(b, loop.period_s, loop.damping_nms_rad,
                                                       int(loop.delay_samples)),
            "abbott_okamura_nm_rad": abbott_okamura_bound(b, loop.period_s, friction_nm,
                                                          resolution_rad),
            "stiffness_nm_rad": loop.stiffness_nm_rad}
