"""The real device's nonlinearities together, by their describing functions around the
independent sampled loop (:mod:`experiments.references.phantom`, no MuJoCo).

The PHANToM's friction, encoder and motor limit act at once on ``q1``; each one's describing
function is :mod:`experiments.analysis.describing`'s (the quantiser's, Coulomb friction's
equivalent damper ``4 f_c / (pi w A)``, python-control's saturation). Here they are put into the
sampled loop together (:func:`device_radius`; at many amplitudes at once
:func:`device_radii`), and from the quasi-linear loop's spectral radius
against the oscillation's amplitude come the predicted cycles (:func:`device_cycles`), whether
a start of a given amplitude lasts (:func:`start_oscillates`) and the co-contraction at which
it starts to (:func:`device_onset`), the predictions the onset experiment reports for the
realistic device (:mod:`experiments.onset.device`; Gelb and Vander Velde 1968, ch. 2).
:func:`envelope` and :func:`crossing_frequency` read a simulated cycle's amplitude and frequency.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from experiments.analysis.unit_crossings import unit_crossings
from experiments.framework.intervals import sweep_intervals
from experiments.references.phantom import LimbLinear, LoopModel, continuous_plant

__all__ = ["DeviceNonlinearities", "device_radius", "device_radii", "device_cycles",
           "start_oscillates", "device_onset", "envelope", "crossing_frequency"]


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


def _quasi_radii(plant, loop: LoopModel, gain: np.ndarray, extra_damping: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Spectral radii and frequencies (Hz) of the sampled loop with the servo law scaled by
    ``gain[i]`` and ``extra_damping[i]`` (N m s/rad) added at ``q1`` before the zero-order
    hold, for every ``i`` at once (arrays of one length ``N``):
    :func:`experiments.references.phantom.sampled_closed_loop`'s poles, in numpy (the ZOH
    through the modes of ``A``, ``V exp(Lambda T) V^-1`` and ``V ((exp(Lambda T) - 1) /
    Lambda) V^-1 b``, which assumes ``A`` diagonalisable, as a damped plant's is; the loop's
    state ``(x, y_{k-1}, c_{k-1} ... c_{k-d})`` as in
    :func:`experiments.scenes.phantom_loop_theory.closed_loop`), the ``N`` loops stacked
    through numpy's batched ``eig``, ``inv``, ``matmul`` and ``eigvals``, each loop in the
    arithmetic (real or complex) and with the moduli (``hypot``) of its own 2-D evaluation."""
    a0, b, c, iv = plant
    gain = np.asarray(gain, dtype=float)
    extra = np.asarray(extra_damping, dtype=float)
    count, n, period = extra.size, a0.shape[0], loop.period_s
    a = np.repeat(a0[None], count, axis=0)
    a[:, :, iv] -= extra[:, None] * b
    lam, vec = np.linalg.eig(a)
    ad, bd = np.empty((count, n, n)), np.empty((count, n))
    real = np.all(lam.imag == 0.0, axis=1)   # 2-D eig answers these in real arithmetic
    if real.any():
        ad[real], bd[real] = _zoh(lam[real].real, vec[real].real, b, period)
    if not real.all():
        ad[~real], bd[~real] = _zoh(lam[~real], vec[~real], b, period)
    bt = gain * loop.damping_nms_rad / period
    kc = -(gain * loop.stiffness_nm_rad + bt)[:, None] * c
    d = int(loop.delay_samples)
    m = np.zeros((count, n + 1 + d, n + 1 + d))
    m[:, n, :n] = c
    if d == 0:
        m[:, :n, :n] = ad + bd[:, :, None] * kc[:, None, :]
        m[:, :n, n] = bd * bt[:, None]
    else:
        m[:, :n, :n] = ad
        m[:, :n, n + d] = bd
        m[:, n + 1, :n], m[:, n + 1, n] = kc, bt
        for j in range(1, d):
            m[:, n + 1 + j, n + j] = 1.0
    eig = np.linalg.eigvals(m)
    size = _modulus(eig)
    top = np.arange(count), np.argmax(size, axis=1)
    return size[top], np.abs(np.angle(eig[top])) / (2 * math.pi * period)


def _zoh(lam: np.ndarray, vec: np.ndarray, b: np.ndarray, period: float
         ) -> tuple[np.ndarray, np.ndarray]:
    """``exp(A T)`` and ``int_0^T exp(A s) ds b`` of a stack of plants from their modes
    (eigenvalues ``lam``, eigenvectors ``vec``): ``V exp(Lambda T) V^-1`` and
    ``V ((exp(Lambda T) - 1) / Lambda) V^-1 b``."""
    lt = lam * period
    hold = np.where(np.abs(lt) < 1e-9, period, np.expm1(lt) / np.where(lt == 0, 1.0, lam))
    inv = np.linalg.inv(vec)
    return (np.real((vec * np.exp(lt)[:, None, :]) @ inv),
            np.real((vec * hold[:, None, :]) @ (inv @ b)[:, :, None])[:, :, 0])


def _modulus(z: np.ndarray) -> np.ndarray:
    """``|z|`` elementwise by ``hypot``, as Python's ``abs`` of each complex element gives it
    (numpy's ``abs`` of a complex array can differ from it in the last bit)."""
    return np.hypot(z.real, z.imag)


def device_radii(loop: LoopModel, limb: LimbLinear, amplitudes_rad: ArrayLike,
                 device: DeviceNonlinearities, *, iterations: int = 3, plant=None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`device_radius` at every amplitude of ``amplitudes_rad`` (rad) at once: the
    spectral radii and the frequencies (Hz), arrays of the amplitudes' shape, each element
    the one :func:`device_radius` gives at that amplitude (the same arithmetic, the loops
    stacked)."""
    import control  # here: python-control (and scipy.signal) only where a loop's DF is taken

    from experiments.analysis.describing import quantiser_df

    amps = np.asarray(amplitudes_rad, dtype=float)
    bad = amps[~(amps > 0)]
    if bad.size:
        raise ValueError(f"amplitude_rad={float(bad.flat[0])!r}: must be > 0")
    flat = amps.ravel()
    plant = _plant(loop, limb) if plant is None else plant
    rho1, f1 = _quasi_radii(plant, loop, np.ones(1), np.zeros(1))
    rho, f_hz = np.full(flat.size, rho1[0]), np.full(flat.size, f1[0])
    saturation = (control.saturation_nonlinearity(device.torque_limit_nm)
                  if math.isfinite(device.torque_limit_nm) else None)
    n_q = (np.atleast_1d(quantiser_df(flat, device.resolution_rad))
           if device.resolution_rad > 0 else np.ones(flat.size))
    k, bt = loop.stiffness_nm_rad, loop.damping_nms_rad / loop.period_s
    for _ in range(iterations):
        w = 2 * math.pi * np.maximum(f_hz, 1e-3)
        n = n_q
        if saturation is not None:     # |C(e^{jwT})| = |K + B/T - (B/T) e^{-jwT}|
            law = _modulus(k + bt - bt * np.exp(-1j * w * loop.period_s))
            n = n * np.array([float(np.real(saturation.describing_function(x)))
                              for x in law * n_q * flat])
        b_eq = 4.0 * device.friction_nm / (math.pi * w * flat)
        rho, f_hz = _quasi_radii(plant, loop, n, b_eq)
    return rho.reshape(amps.shape), f_hz.reshape(amps.shape)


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
    ``limb``, when already at hand. Many amplitudes at once: :func:`device_radii`.
    """
    if not amplitude_rad > 0:
        raise ValueError(f"amplitude_rad={amplitude_rad!r}: must be > 0")
    rho, f_hz = device_radii(loop, limb, [amplitude_rad], device, iterations=iterations,
                             plant=plant)
    return float(rho[0]), float(f_hz[0])


def device_cycles(loop: LoopModel, limb: LimbLinear, device: DeviceNonlinearities, *,
                  amplitudes_rad: ArrayLike | None = None, rtol: float = 1e-4) -> list[dict]:
    """The limit cycles the describing functions predict: amplitudes where
    :func:`device_radius` crosses 1, on a log scan (default 1e-5 to 1 rad, 61 values) each
    crossing bisected in ``log A`` to ``rtol`` (the scan, and the bisections of all the
    crossings, each step evaluated at once by :func:`device_radii`).

    A cycle is *stable* (observed) where the radius falls through 1 as ``A`` grows (the motor
    limit's), *unstable* (a threshold of the start's amplitude: friction's) where it rises.
    Returns ``amplitude_rad``, ``frequency_hz``, ``stable`` per cycle, smallest first.
    """
    amps = (np.geomspace(1e-5, 1.0, 61) if amplitudes_rad is None
            else np.asarray(amplitudes_rad, dtype=float))
    plant = _plant(loop, limb)

    def radii(a):
        return device_radii(loop, limb, a, device, plant=plant)

    _, crossings = unit_crossings(lambda a: radii(a)[0], amps, rtol=rtol, vectorised=True)
    if not crossings:
        return []
    freqs = radii([a for a, _ in crossings])[1]
    return [{"amplitude_rad": a, "frequency_hz": float(f), "stable": not up}
            for (a, up), f in zip(crossings, freqs, strict=True)]


def start_oscillates(loop: LoopModel, limb: LimbLinear, amplitude_rad: float,
                     device: DeviceNonlinearities, *, points: int = 24) -> bool:
    """Whether an oscillation started at amplitude ``A0`` is still there at the end: it grows
    (:func:`device_radius` above 1 at ``A0``, up to the stable cycle above), or it decays onto
    a stable cycle below ``A0``, which exists exactly when the radius exceeds 1 somewhere
    below ``A0`` (the amplitude falls until the first crossing below, where the radius goes
    from above 1 to below).

    The amplitudes below are scanned on ``points`` log-spaced values from
    ``min(1e-5, A0 / 10)`` rad (at once, :func:`device_radii`), and each local maximum of the
    radius on the scan is refined (bounded search in ``log A`` between its neighbours, to
    0.1 %), so that a band of instability narrower than the scan's step (friction's threshold
    just below the motor limit's cycle, a few % apart near the onset) is found when it sits
    under a maximum of the scan; a band away from every scanned maximum can still be missed.
    """
    from scipy.optimize import minimize_scalar

    plant = _plant(loop, limb)
    logs = np.linspace(math.log(min(1e-5, 0.1 * amplitude_rad)), math.log(amplitude_rad),
                       points)

    def radius(u: float) -> float:
        return device_radius(loop, limb, math.exp(u), device, plant=plant)[0]

    rho = device_radii(loop, limb, [math.exp(u) for u in logs], device, plant=plant)[0]
    if np.any(rho > 1.0):
        return True
    linear_up_to = _linear_up_to(loop, device, plant)
    for i in range(1, points - 1):
        if math.exp(logs[i + 1]) <= linear_up_to:  # the radius is rho[i] <= 1 all through
            continue
        if rho[i] >= rho[i - 1] and rho[i] >= rho[i + 1]:
            best = minimize_scalar(lambda u: -radius(u), bounds=(logs[i - 1], logs[i + 1]),
                                   method="bounded", options={"xatol": 1e-3})
            if -best.fun > 1.0:
                return True
    return False


def _linear_up_to(loop: LoopModel, device: DeviceNonlinearities, plant) -> float:
    """An amplitude (rad) below which every describing function of ``device`` is exactly
    the identity, so that :func:`device_radii` gives the linear loop's radius there, bit for
    bit (0 where none is: friction, or an encoder, acts at every amplitude): without friction
    and encoder, the motor limit's ``N_s = 1`` while ``|C| A`` stays within the limit
    (python-control's saturation returns 1.0 there), ``|C|`` at the linear loop's frequency,
    which the iteration then keeps; a part in 1e9 short of the limit, so that a last bit of
    ``|C|`` cannot matter. :func:`start_oscillates` refines no maximum below it."""
    if device.friction_nm != 0.0 or device.resolution_rad != 0.0:
        return 0.0
    if not math.isfinite(device.torque_limit_nm):
        return math.inf
    f1 = _quasi_radii(plant, loop, np.ones(1), np.zeros(1))[1][0]
    w = 2 * math.pi * max(f1, 1e-3)
    bt = loop.damping_nms_rad / loop.period_s
    law = abs(loop.stiffness_nm_rad + bt - bt * complex(math.cos(w * loop.period_s),
                                                       -math.sin(w * loop.period_s)))
    return (1.0 - 1e-9) * device.torque_limit_nm / law


def device_onset(loop: LoopModel, limb_name: str, device: DeviceNonlinearities,
                 amplitude_rad: float, preset=None, *, points: int = 11,
                 tolerance: float = 1e-3, lasts=None) -> dict:
    """Lowest co-contraction in [0, 1] at which an oscillation started at ``amplitude_rad``
    lasts on the real device (:func:`start_oscillates`): a grid of ``points`` levels, then
    bisection of every end of its unstable intervals to ``tolerance``
    (:func:`experiments.framework.intervals.sweep_intervals`; ``onset`` 0 when the start lasts
    with the person relaxed, None with ``reason`` when it lasts nowhere). With friction the
    onset depends on the amplitude (friction's threshold falls with the level above the linear
    onset); this is the one a run started ``amplitude_rad`` off sees (the start's offset taken
    as the oscillation's amplitude). ``lasts(level, amplitude_rad)``: that verdict, when the
    caller keeps the ones it has already computed (the onset's predictions, at several
    offsets and at the sweep's levels).
    """
    def grows(level):
        if lasts is not None:
            return lasts(level, amplitude_rad)
        return start_oscillates(loop, loop.limb(limb_name, level, preset), amplitude_rad,
                                device)

    levels = np.linspace(0.0, 1.0, points)
    found = sweep_intervals(levels, [grows(x) for x in levels], grows, tolerance,
                            "describing functions")
    return {**found, "amplitude_rad": amplitude_rad}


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
