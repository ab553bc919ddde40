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
from dataclasses import dataclass, replace

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from experiments.analysis.sampled_theory import abbott_okamura_bound, passivity_bound
from experiments.references.phantom import (
    LimbLinear,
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
    "DeviceNonlinearities",
    "device_radius",
    "device_cycles",
    "start_oscillates",
    "device_onset",
    "envelope",
    "crossing_frequency",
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


@dataclass(frozen=True)
class DeviceNonlinearities:
    """The real device's nonlinearities at q1, in the loop's units (joint side).

    ``friction_nm`` the joint's Coulomb friction, ``torque_limit_nm`` the motor's torque limit
    times the capstan ratio (``inf``: none), ``resolution_rad`` the encoder's count at the joint
    (0: exact).
    """

    friction_nm: float = 0.0
    torque_limit_nm: float = math.inf
    resolution_rad: float = 0.0


def _plant(loop: LoopModel, limb: LimbLinear):
    """``(A, b, c, i)`` of :func:`continuous_plant` as arrays, ``i`` the index of ``q1'``."""
    sys = continuous_plant(loop, limb)
    return (np.asarray(sys.A), np.asarray(sys.B)[:, 0], np.asarray(sys.C)[0],
            1 if loop.pad_stiffness_n_m is None else 2)


def _quasi_radius(plant, loop: LoopModel, gain: float, extra_damping: float
                  ) -> tuple[float, float]:
    """Spectral radius and frequency (Hz) of the sampled loop with the servo law scaled by
    ``gain`` and ``extra_damping`` (N m s/rad) added at ``q1`` before the zero-order hold:
    :func:`experiments.references.phantom.sampled_closed_loop`'s poles, in numpy (the ZOH
    through the modes of ``A``, ``V exp(Lambda T) V^-1`` and ``V ((exp(Lambda T) - 1) /
    Lambda) V^-1 b``, which assumes ``A`` diagonalisable, as a damped plant's is; the loop's
    state ``(x, y_{k-1}, c_{k-1}
    ... c_{k-d})`` as in :func:`experiments.studies.onset.closed_loop`)."""
    a, b, c, iv = plant
    a = a.copy()
    a[:, iv] -= extra_damping * b
    n, period = a.shape[0], loop.period_s
    lam, vec = np.linalg.eig(a)          # ZOH by the modes: exp(A T), int_0^T exp(A s) ds b
    lt = lam * period
    hold = np.where(np.abs(lt) < 1e-9, period, np.expm1(lt) / np.where(lt == 0, 1.0, lam))
    inv = np.linalg.inv(vec)
    ad = np.real((vec * np.exp(lt)) @ inv)
    bd = np.real((vec * hold) @ (inv @ b))
    bt = gain * loop.damping_nms_rad / period
    kc = -(gain * loop.stiffness_nm_rad + bt) * c
    d = int(loop.delay_samples)
    m = np.zeros((n + 1 + d, n + 1 + d))
    m[n, :n] = c
    if d == 0:
        m[:n, :n] = ad + np.outer(bd, kc)
        m[:n, n] = bd * bt
    else:
        m[:n, :n] = ad
        m[:n, n + d] = bd
        m[n + 1, :n], m[n + 1, n] = kc, bt
        for j in range(1, d):
            m[n + 1 + j, n + j] = 1.0
    eig = np.linalg.eigvals(m)
    z = eig[np.argmax(np.abs(eig))]
    return float(abs(z)), float(abs(np.angle(z)) / (2 * math.pi * period))


def device_radius(loop: LoopModel, limb: LimbLinear, amplitude_rad: float,
                  device: DeviceNonlinearities, *, iterations: int = 3,
                  plant=None) -> tuple[float, float]:
    """Spectral radius and frequency (Hz) of the quasi-linear loop for a q1 oscillation of
    amplitude ``A`` at the loop's own frequency: every nonlinearity replaced by its describing
    function at that amplitude, together.

    - the encoder, in the measured signal: ``N_q(A)`` (:func:`quantiser_df`, rounding about a
      tread: the mean shift of the floor is left out, which at ``A >> D`` changes ``N_q`` by
      less than ``D / A``);
    - the motor limit, on the command: ``N_s(|C(e^{jwT})| N_q A)``
      (``control.saturation_nonlinearity``); encoder and limit scale the servo law, ``K`` and
      ``B`` by ``N_q N_s``;
    - Coulomb friction, on the joint velocity ``w A``: the equivalent viscous damper
      ``4 f_c / (pi w A)`` added to the device's damping before the zero-order hold.

    ``w`` is the frequency of the dominant pole, iterated ``iterations`` times from the
    linear loop's (the describing functions depend on it through friction and the law's
    damping term). A start of amplitude ``A`` grows when the radius exceeds 1 (Gelb and Vander
    Velde 1968, ch. 2: the quasi-linear loop's stability at the amplitude decides whether the
    oscillation grows or decays there). ``plant``: :func:`continuous_plant`'s matrices for
    ``limb``, when already at hand.
    """
    if not amplitude_rad > 0:
        raise ValueError(f"amplitude_rad={amplitude_rad!r}: must be > 0")
    plant = _plant(loop, limb) if plant is None else plant
    rho, f_hz = _quasi_radius(plant, loop, 1.0, 0.0)
    saturation = (control.saturation_nonlinearity(device.torque_limit_nm)
                  if math.isfinite(device.torque_limit_nm) else None)
    n_q = (quantiser_df(amplitude_rad, device.resolution_rad) if device.resolution_rad > 0
           else 1.0)
    k, bt = loop.stiffness_nm_rad, loop.damping_nms_rad / loop.period_s
    for _ in range(iterations):
        w = 2 * math.pi * max(f_hz, 1e-3)
        n = n_q
        if saturation is not None:     # |C(e^{jwT})| = |K + B/T - (B/T) e^{-jwT}|
            law = abs(k + bt - bt * np.exp(-1j * w * loop.period_s))
            n *= float(np.real(saturation.describing_function(law * n_q * amplitude_rad)))
        b_eq = 4.0 * device.friction_nm / (math.pi * w * amplitude_rad)
        rho, f_hz = _quasi_radius(plant, loop, n, b_eq)
    return rho, f_hz


def device_cycles(loop: LoopModel, limb: LimbLinear, device: DeviceNonlinearities, *,
                  amplitudes_rad: ArrayLike | None = None, rtol: float = 1e-4) -> list[dict]:
    """The limit cycles the describing functions predict: amplitudes where
    :func:`device_radius` crosses 1, on a log scan (default 1e-5 to 1 rad, 61 values) each
    crossing bisected in ``log A`` to ``rtol``.

    A cycle is *stable* (observed) where the radius falls through 1 as ``A`` grows (the motor
    limit's), *unstable* (a threshold of the start's amplitude: friction's) where it rises.
    Returns ``amplitude_rad``, ``frequency_hz``, ``stable`` per cycle, smallest first.
    """
    amps = (np.geomspace(1e-5, 1.0, 61) if amplitudes_rad is None
            else np.asarray(amplitudes_rad, dtype=float))
    plant = _plant(loop, limb)

    def radius(a):
        return device_radius(loop, limb, a, device, plant=plant)

    grows = np.array([radius(a)[0] > 1.0 for a in amps])
    out = []
    for i in np.flatnonzero(grows[1:] != grows[:-1]):
        lo, hi, up = float(amps[i]), float(amps[i + 1]), bool(grows[i + 1])
        while hi / lo - 1.0 > rtol:
            mid = math.sqrt(lo * hi)
            if (radius(mid)[0] > 1.0) == up:
                hi = mid
            else:
                lo = mid
        a = math.sqrt(lo * hi)
        out.append({"amplitude_rad": a, "frequency_hz": radius(a)[1],
                    "stable": not up})
    return out


def start_oscillates(loop: LoopModel, limb: LimbLinear, amplitude_rad: float,
                     device: DeviceNonlinearities, *, points: int = 24) -> bool:
    """Whether an oscillation started at amplitude ``A0`` is still there at the end: it grows
    (:func:`device_radius` above 1 at ``A0``, up to the stable cycle above), or it decays onto
    a stable cycle below ``A0``, which exists exactly when the radius exceeds 1 somewhere
    below ``A0`` (the amplitude falls until the first crossing below, where the radius goes
    from above 1 to below).

    The amplitudes below are scanned on ``points`` log-spaced values from
    ``min(1e-5, A0 / 10)`` rad, and each local maximum of the radius on the scan is refined
    (bounded search in ``log A`` between its neighbours, to 0.1 %), so that a band of
    instability narrower than the scan's step (friction's threshold just below the motor
    limit's cycle, a few % apart near the onset) is found when it sits under a maximum of the
    scan; a band away from every scanned maximum can still be missed.
    """
    from scipy.optimize import minimize_scalar

    plant = _plant(loop, limb)
    logs = np.linspace(math.log(min(1e-5, 0.1 * amplitude_rad)), math.log(amplitude_rad),
                       points)

    def radius(u: float) -> float:
        return device_radius(loop, limb, math.exp(u), device, plant=plant)[0]

    rho = np.array([radius(u) for u in logs[::-1]])[::-1]
    if np.any(rho > 1.0):
        return True
    for i in range(1, points - 1):
        if rho[i] >= rho[i - 1] and rho[i] >= rho[i + 1]:
            best = minimize_scalar(lambda u: -radius(u), bounds=(logs[i - 1], logs[i + 1]),
                                   method="bounded", options={"xatol": 1e-3})
            if -best.fun > 1.0:
                return True
    return False


def device_onset(loop: LoopModel, limb_name: str, device: DeviceNonlinearities,
                 amplitude_rad: float, preset=None, *, points: int = 11,
                 tolerance: float = 1e-3) -> dict:
    """Lowest co-contraction in [0, 1] at which an oscillation started at ``amplitude_rad``
    lasts on the real device (:func:`start_oscillates`): a grid of ``points`` levels, then
    bisection of its first stable-to-unstable step to ``tolerance``. ``onset`` None (with
    ``reason``) when there is none. With friction the onset depends on the amplitude
    (friction's threshold falls with the level above the linear onset); this is the one a run
    started ``amplitude_rad`` off sees (the start's offset taken as the oscillation's
    amplitude).
    """
    def grows(level):
        return start_oscillates(loop, loop.limb(limb_name, level, preset), amplitude_rad,
                                device)

    levels = np.linspace(0.0, 1.0, points)
    unstable = [grows(x) for x in levels]
    i = next((k for k in range(1, points) if unstable[k] and not unstable[k - 1]), None)
    if i is None:
        reason = ("lasts already at co-contraction 0" if unstable[0] else
                  "decays up to co-contraction 1" if not any(unstable) else
                  "no stable-to-unstable transition")
        return {"onset": None, "bracket": None, "reason": reason,
                "amplitude_rad": amplitude_rad}
    lo, hi = float(levels[i - 1]), float(levels[i])
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if grows(mid) else (mid, hi)
    return {"onset": 0.5 * (lo + hi), "bracket": [lo, hi], "reason": None,
            "amplitude_rad": amplitude_rad}


def envelope(t, y, start_s: float, stop_s: float) -> tuple[float, float]:
    """Half the peak-to-peak and the mean of ``y`` over ``[start_s, stop_s)``."""
    m = (t >= start_s) & (t < stop_s)
    return 0.5 * float(np.ptp(y[m])), float(np.mean(y[m]))


def crossing_frequency(t, y, start_s: float, stop_s: float) -> float:
    """Frequency from the mean crossings of ``y`` over ``[start_s, stop_s)`` (Hz)."""
    m = (t >= start_s) & (t < stop_s)
    s = np.signbit(y[m] - y[m].mean())
    idx = np.nonzero(s[1:] != s[:-1])[0]
    if idx.size < 3:
        return math.nan
    return float((idx.size - 1) / 2 / (t[m][idx[-1]] - t[m][idx[0]]))
