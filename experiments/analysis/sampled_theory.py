"""Exact sampled-data theory of a 1-DOF virtual wall: spectral radius, critical stiffness, bounds.

The loop (docs/design.md section 5), linearised with the wall engaged:

* continuous plant from the motor force ``F`` to the device position ``x``
  (:func:`continuous_plant`): the device, mass ``m`` and viscous damping ``b``,

  - ``coupling="none"``: ``m x'' + b x' = F``;
  - ``coupling="rigid"``: a limb (mass ``m_l``, stiffness ``k_l``, damping ``b_l`` to ground)
    rigidly attached, ``(m + m_l) x'' + (b + b_l) x' + k_l x = F``;
  - ``coupling="pad"``: the limb behind a pad (stiffness ``k_p``, damping ``b_p``),
    ``m x'' = F - b x' - k_p (x - x_l) - b_p (x' - x_l')``,
    ``m_l x_l'' = k_p (x - x_l) + b_p (x' - x_l') - k_l x_l - b_l x_l'``;

* sampled exactly with a zero-order hold at period ``T`` (``control.sample_system(...,
  method="zoh")``: the force is held between ticks), :func:`discrete_plant`;
* closed by the discrete wall with ``d`` samples of delay (:func:`wall_controller`),
  ``F_k = -z^-d C(z) x_k``, ``C(z) = K + B (1 - z^-1) / T`` (optionally the velocity
  low-passed, ``(1 - a) / (1 - a z^-1)``, as in :class:`phantom.servo.loop.VelocityEstimator`).

The closed loop's spectral radius ``rho(K)`` (:func:`spectral_radius`) is below 1 exactly when
the sampled loop is asymptotically stable; :func:`critical_stiffness` finds the smallest ``K``
with ``rho = 1`` by bisection, and the oscillation frequency at onset from the angle of the
critical eigenvalue, ``f = |angle(z)| / (2 pi T)``.

Closed forms, derived here from the same model (zero-order hold, no delay) and used by the tests:

* mass-damper, ``B = 0``, ``d = 0`` (:func:`mass_damper_critical_stiffness`): with
  ``a = b/m`` and ``delta = exp(-a T)`` the ZOH plant is
  ``P(z) = [(aT - 1 + delta) z + (1 - delta - aT delta)] / (m a^2 (z - 1)(z - delta))``, the
  closed loop ``(z - 1)(z - delta) + K/(m a^2) [ ... ]`` is a quadratic whose complex pair
  reaches the unit circle when its constant term is 1 (Jury; the other two Jury conditions
  hold up to ``K ~ 24 m / T^2``):
  ``K_crit = (b^2/m) (1 - delta) / (1 - delta - aT delta)``, which tends to ``2 b / T`` as
  ``bT/m -> 0`` (``2b/T (1 + bT/(6m) + ...)``);
* pure mass, ``b = 0``, virtual damping ``B``, ``d = 0`` (:func:`mass_critical_stiffness`):
  with ``alpha = K T^2/(2m)``, ``beta = B T/(2m)`` the characteristic polynomial is
  ``z^3 + (alpha + beta - 2) z^2 + (1 + alpha) z - beta``; Jury's determinant condition
  ``1 - beta^2 > 1 + alpha + alpha beta + beta^2 - 2 beta`` gives
  ``K_crit = (2 B / T) (2m - BT) / (2m + BT)``, again ``2 B / T`` as ``T -> 0``.

Bounds from the literature (functions of their own):

* Colgate and Schenkel (1997), passivity of the sampled wall: ``b > K T / 2 + |B|``
  (:func:`passivity_bound`; with delay their frequency-domain condition is evaluated
  numerically);
* Gil et al. (2004) and Hulin et al. (2008), stability with delay, small ``T``:
  ``K < (b + B) / (T (d + 1/2))`` (:func:`gil_hulin_bound`);
* Abbott and Okamura (2005), passivity with Coulomb friction ``f_c`` and encoder resolution
  ``D``: ``K <= min(2 b / T, 2 f_c / D)`` (:func:`abbott_okamura_bound`).

Examples
--------
>>> loop = WallLoop(device_mass_kg=0.1, device_damping_ns_m=0.5, period_s=1e-3)
>>> crit = critical_stiffness(loop)
>>> round(crit.stiffness_n_m, 3), round(mass_damper_critical_stiffness(0.1, 0.5, 1e-3), 3)
(1000.834, 1000.834)
>>> round(gil_hulin_bound(0.5, 1e-3), 1), round(passivity_bound(0.5, 1e-3), 1)
(1000.0, 1000.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from experiments.analysis.catalog import COUPLINGS
from phantom.servo.discrete import low_pass_coefficient

__all__ = ["WallLoop", "CriticalStiffness", "RHO_TOLERANCE", "continuous_plant", "discrete_plant",
           "wall_controller", "closed_loop_matrix", "closed_loop", "spectral_radius",
           "critical_stiffness", "first_instability", "reference_stiffness", "static_equilibrium",
           "effective_damping", "passivity_bound", "gil_hulin_bound", "abbott_okamura_bound",
           "mass_damper_critical_stiffness", "mass_critical_stiffness"]


#: rho above 1 by more than this counts as unstable (eigenvalues are good to ~1e-14 here).
RHO_TOLERANCE = 1e-12


@dataclass(frozen=True)
class WallLoop:
    """The linearised 1-DOF loop: device, optional limb and pad, servo, wall damping (SI).

    ``wall_damping_ns_m`` is the wall's ``B``; the wall stiffness ``K`` is the argument of the
    functions below. See the module docstring for the equations.
    """

    device_mass_kg: float
    device_damping_ns_m: float
    period_s: float = 1e-3
    delay_samples: int = 0
    wall_damping_ns_m: float = 0.0
    velocity_cutoff_hz: float | None = None
    coupling: str = "none"
    limb_mass_kg: float = 0.0
    limb_stiffness_n_m: float = 0.0
    limb_damping_ns_m: float = 0.0
    pad_stiffness_n_m: float = 0.0
    pad_damping_ns_m: float = 0.0

    def __post_init__(self):
        if self.coupling not in COUPLINGS:
            raise ValueError(f"coupling={self.coupling!r}: must be one of {', '.join(COUPLINGS)}")
        if not self.device_mass_kg > 0:
            raise ValueError(f"device_mass_kg={self.device_mass_kg!r}: must be > 0")
        if not self.period_s > 0:
            raise ValueError(f"period_s={self.period_s!r}: must be > 0")
        if int(self.delay_samples) != self.delay_samples or self.delay_samples < 0:
            raise ValueError(f"delay_samples={self.delay_samples!r}: must be a whole number >= 0")
        if self.coupling == "pad" and not (self.limb_mass_kg > 0 and self.pad_stiffness_n_m > 0):
            raise ValueError("coupling='pad' needs limb_mass_kg > 0 and pad_stiffness_n_m > 0")

    def with_limb_stiffness(self, limb_stiffness_n_m: float) -> WallLoop:
        return replace(self, limb_stiffness_n_m=float(limb_stiffness_n_m))


@dataclass(frozen=True)
class CriticalStiffness:
    """Onset of instability of a :class:`WallLoop`, from :func:`critical_stiffness`.

    Parameters
    ----------
    stiffness_n_m : float
        Smallest ``K`` with spectral radius 1: 0 when the loop is unstable at every ``K``
        searched, inf when it is stable at all of them.
    frequency_hz : float
        ``|angle(z)| / (2 pi T)`` of the critical eigenvalue ``z`` (nan if none).
    eigenvalue : complex
        The closed-loop eigenvalue of largest modulus just above ``stiffness_n_m``.
    bracket : (float, float)
        Final bisection bracket (stable, unstable).
    """

    stiffness_n_m: float
    frequency_hz: float
    eigenvalue: complex
    bracket: tuple[float, float]


def continuous_plant(loop: WallLoop) -> control.StateSpace:
    """Motor force ``F`` (N) to device position ``x`` (m), continuous time.

    States: ``[x, x']`` (``coupling`` "none" or "rigid") or ``[x, x', x_l, x_l']`` ("pad").
    """
    m, b = loop.device_mass_kg, loop.device_damping_ns_m
    if loop.coupling == "none":
        a = [[0.0, 1.0], [0.0, -b / m]]
        bb = [[0.0], [1.0 / m]]
        c = [[1.0, 0.0]]
    elif loop.coupling == "rigid":
        mt = m + loop.limb_mass_kg
        a = [[0.0, 1.0], [-loop.limb_stiffness_n_m / mt,
                          -(b + loop.limb_damping_ns_m) / mt]]
        bb = [[0.0], [1.0 / mt]]
        c = [[1.0, 0.0]]
    else:
        ml, kl, bl = loop.limb_mass_kg, loop.limb_stiffness_n_m, loop.limb_damping_ns_m
        kp, bp = loop.pad_stiffness_n_m, loop.pad_damping_ns_m
        a = [[0.0, 1.0, 0.0, 0.0],
             [-kp / m, -(b + bp) / m, kp / m, bp / m],
             [0.0, 0.0, 0.0, 1.0],
             [kp / ml, bp / ml, -(kp + kl) / ml, -(bp + bl) / ml]]
        bb = [[0.0], [1.0 / m], [0.0], [0.0]]
        c = [[1.0, 0.0, 0.0, 0.0]]
    return control.ss(a, bb, c, [[0.0]])


def discrete_plant(loop: WallLoop) -> control.StateSpace:
    """:func:`continuous_plant` sampled exactly with a zero-order hold at ``loop.period_s``."""
    return control.sample_system(continuous_plant(loop), loop.period_s, method="zoh")


def wall_controller(loop: WallLoop, stiffness_n_m: float) -> control.TransferFunction:
    """The wall with its delay, ``z^-d (K + B (1 - a)(1 - z^-1) / (T (1 - a z^-1)))``, as a
    discrete transfer function from position (m) to the force (N) *resisting* it
    (``F_k = -C(z) x_k``); ``a = 0`` without velocity filter."""
    T, d, B = loop.period_s, int(loop.delay_samples), loop.wall_damping_ns_m
    alpha = low_pass_coefficient(loop.velocity_cutoff_hz, T)
    z = control.tf([1.0, 0.0], [1.0], T)
    velocity = (1.0 - alpha) * (1 - z ** -1) / (T * (1 - alpha * z ** -1))
    return (stiffness_n_m + B * velocity) * z ** (-d)


def _plant_matrices(loop: WallLoop):
    pd = discrete_plant(loop)
    return np.asarray(pd.A), np.asarray(pd.B)[:, 0], np.asarray(pd.C)[0]


def closed_loop_matrix(loop: WallLoop, stiffness_n_m: float, plant=None) -> NDArray:
    """State matrix of the sampled closed loop ``X_{k+1} = A X_k``.

    ``X = [plant states, x_{k-1}, v_{k-1} (with a filtered velocity term), c_{k-1}, ...,
    c_{k-d}]``:
    the plant, the previous measurement (backward difference), the previous filtered velocity
    and the ``d`` commands in the delay line, exactly the state of
    :class:`phantom.servo.loop.DiscreteServo` running
    :class:`phantom.controllers.builtin.VirtualWall`.
    ``plant`` is ``(Ad, Bd, Cd)`` to reuse across stiffnesses.
    """
    ad, bd, cd = plant if plant is not None else _plant_matrices(loop)
    n = ad.shape[0]
    T, d, B = loop.period_s, int(loop.delay_samples), loop.wall_damping_ns_m
    alpha = low_pass_coefficient(loop.velocity_cutoff_hz, T)
    filtered = alpha > 0.0 and B != 0.0
    i_s1 = n
    i_s2 = n + 1 if filtered else None
    i_q = n + 1 + int(filtered)
    size = i_q + d
    # c_k = K y_k + B v_k, v_k = alpha v_{k-1} + (1 - alpha)(y_k - y_{k-1}) / T
    v_row = np.zeros(size)
    v_row[:n] = (1.0 - alpha) / T * cd
    v_row[i_s1] = -(1.0 - alpha) / T
    if filtered:
        v_row[i_s2] = alpha
    c_row = B * v_row
    c_row[:n] += stiffness_n_m * cd
    u_row = -c_row if d == 0 else -np.eye(size)[i_q + d - 1]
    a = np.zeros((size, size))
    a[:n, :n] = ad
    a[:n] += np.outer(bd, u_row)
    a[i_s1, :n] = cd
    if filtered:
        a[i_s2] = v_row
    if d:
        a[i_q] = c_row
        for j in range(1, d):
            a[i_q + j, i_q + j - 1] = 1.0
    return a


def closed_loop(loop: WallLoop, stiffness_n_m: float) -> control.StateSpace:
    """The sampled closed loop as a discrete ``control.StateSpace``: input a force added to the
    motor command (N), output the device position (m); its poles are those of
    ``control.feedback(discrete_plant(loop), wall_controller(loop, K))``."""
    ad, bd, cd = _plant_matrices(loop)
    a = closed_loop_matrix(loop, stiffness_n_m, (ad, bd, cd))
    b = np.zeros((a.shape[0], 1))
    b[: ad.shape[0], 0] = bd
    c = np.zeros((1, a.shape[0]))
    c[0, : ad.shape[0]] = cd
    return control.ss(a, b, c, [[0.0]], loop.period_s)


def spectral_radius(loop: WallLoop, stiffness_n_m: ArrayLike) -> NDArray | float:
    """Largest closed-loop eigenvalue modulus at each wall stiffness (``< 1``: stable)."""
    plant = _plant_matrices(loop)
    ks = np.asarray(stiffness_n_m, dtype=float)
    out = np.array([np.max(np.abs(np.linalg.eigvals(closed_loop_matrix(loop, k, plant))))
                    for k in ks.ravel()]).reshape(ks.shape)
    return float(out) if out.ndim == 0 else out


def effective_damping(loop: WallLoop) -> float:
    """Physical damping the bounds use: ``b`` alone; ``b + b_l`` for a rigidly attached limb;
    ``b + b_pad`` for a pad (the stiff-limb limit, where the limb is ground behind the pad)."""
    b = loop.device_damping_ns_m
    if loop.coupling == "rigid":
        return b + loop.limb_damping_ns_m
    if loop.coupling == "pad":
        return b + loop.pad_damping_ns_m
    return b


def _dominant(a: NDArray) -> complex:
    eig = np.linalg.eigvals(a)
    return complex(eig[np.argmax(np.abs(eig))])


def reference_stiffness(loop: WallLoop) -> float:
    """The stiffness scale :func:`critical_stiffness` searches around (N/m).

    The Gil-Hulin estimate (:func:`gil_hulin_bound`) with :func:`effective_damping` plus the
    wall damping where it is positive (a negative one would make the estimate meaningless), or
    ``1e-3 m / T^2`` when that is not positive.
    """
    guess = gil_hulin_bound(effective_damping(loop) + max(loop.wall_damping_ns_m, 0.0),
                            loop.period_s, loop.delay_samples)
    return guess if guess > 0 else loop.device_mass_kg / loop.period_s ** 2 * 1e-3


def critical_stiffness(loop: WallLoop, *, k_min: float | None = None,
                       k_max: float | None = None, rtol: float = 1e-9,
                       grid: int = 121) -> CriticalStiffness:
    """Smallest wall stiffness ``K`` at which the sampled loop loses stability (``rho = 1``).

    ``rho(K)`` is evaluated on a geometric grid of ``grid`` points over ``[k_min, k_max]``
    (default ``1e-4`` to ``1e4`` times :func:`reference_stiffness`),
    so the *first* crossing is found even where ``rho`` crosses 1 more than once, and that
    crossing is bisected until the bracket is ``rtol`` wide (relative).

    Returns
    -------
    CriticalStiffness
    """
    T = loop.period_s
    plant = _plant_matrices(loop)
    guess = reference_stiffness(loop)
    k_min = 1e-4 * guess if k_min is None else k_min
    k_max = 1e4 * guess if k_max is None else k_max
    ks = np.geomspace(k_min, k_max, grid)

    def eigenvalue(k: float) -> complex:
        return _dominant(closed_loop_matrix(loop, k, plant))

    return first_instability(eigenvalue, ks, period_s=T, rtol=rtol)


def first_instability(eigenvalue, values: ArrayLike, *, period_s: float,
                      rtol: float) -> CriticalStiffness:
    """The smallest of ``values`` (positive, increasing) at which a sampled loop loses
    stability, bisected in ``log`` to relative width ``rtol``.

    ``eigenvalue(v)`` is the loop's dominant eigenvalue at ``v``; unstable means ``|z| > 1 +``
    :data:`RHO_TOLERANCE`. The grid is scanned first, so the *first* crossing is found even
    where ``|z|`` crosses 1 more than once. Unstable at the grid's start: ``0`` with the bracket
    ``(0, values[0])``; stable over the whole grid: ``inf``.
    """
    values = np.asarray(values, dtype=float)

    def unstable(v: float) -> bool:
        return bool(abs(eigenvalue(v)) > 1.0 + RHO_TOLERANCE)

    def frequency(z: complex) -> float:
        return abs(np.angle(z)) / (2 * math.pi * period_s)

    flags = [unstable(v) for v in values]
    if flags[0]:
        z = eigenvalue(values[0])
        return CriticalStiffness(0.0, frequency(z), z, (0.0, float(values[0])))
    if not any(flags):
        return CriticalStiffness(math.inf, math.nan, complex("nan"),
                                 (float(values[-1]), math.inf))
    i = flags.index(True)
    lo, hi = float(values[i - 1]), float(values[i])
    while hi / lo - 1.0 > rtol:
        mid = math.sqrt(lo * hi)
        if unstable(mid):
            hi = mid
        else:
            lo = mid
    z = eigenvalue(hi)
    return CriticalStiffness(0.5 * (lo + hi), frequency(z), z, (lo, hi))


def static_equilibrium(loop: WallLoop, stiffness_n_m: float,
                       push_n: float) -> tuple[float, float | None]:
    """Rest positions ``(x_device, x_limb)`` (m) with the wall engaged and a constant push.

    The push (N, into the wall) acts on the limb when there is one, else on the device; the
    wall is a spring ``K`` at ``x = 0`` (the sampled wall's static gain), the limb's spring
    rests at 0. ``x_limb`` is ``None`` without a limb and equals ``x_device`` when rigid.
    """
    K = stiffness_n_m
    if loop.coupling == "none":
        return push_n / K, None
    if loop.coupling == "rigid":
        x = push_n / (K + loop.limb_stiffness_n_m)
        return x, x
    kp, kl = loop.pad_stiffness_n_m, loop.limb_stiffness_n_m
    stiffness = np.array([[K + kp, -kp], [-kp, kp + kl]])
    x, xl = np.linalg.solve(stiffness, [0.0, push_n])
    return float(x), float(xl)


def passivity_bound(device_damping_ns_m: float, period_s: float, wall_damping_ns_m: float = 0.0,
                    delay_samples: int = 0) -> float:
    """Largest ``K`` for which the sampled wall is passive (Colgate and Schenkel 1997).

    Without delay: ``b > K T / 2 + |B|``, i.e. ``K < 2 (b - |B|) / T`` (0 if ``|B| >= b``).
    With ``d`` samples of delay, their condition
    ``b >= T / (2 (1 - cos w T)) Re{(1 - e^{-jwT}) H(e^{jwT})}`` for all ``w`` up to Nyquist,
    ``H(z) = z^-d (K + B (1 - z^-1) / T)``, is linear in ``K`` and is evaluated on a fine
    frequency grid (for ``B = 0`` it gives ``K < b / (T (d + 1/2))``).

    Examples
    --------
    >>> passivity_bound(0.5, 1e-3, 0.1)
    800.0
    >>> round(passivity_bound(0.5, 1e-3, delay_samples=1), 2)
    333.33
    """
    b, T, B = device_damping_ns_m, period_s, wall_damping_ns_m
    if delay_samples == 0:
        return max(0.0, 2.0 * (b - abs(B)) / T)
    theta = np.linspace(1e-6, math.pi, 20001)
    e = np.exp(-1j * theta)
    one_minus = 1.0 - e
    lag = e ** delay_samples
    scale = 1.0 / (2.0 * (1.0 - np.cos(theta)))
    g_k = T * scale * np.real(one_minus * lag)
    g_b = scale * np.real(one_minus ** 2 * lag)
    slack = b - B * g_b
    if np.any((g_k <= 0) & (slack < 0)):
        return 0.0
    positive = g_k > 0
    return max(0.0, float(np.min(slack[positive] / g_k[positive])))


def gil_hulin_bound(damping_ns_m: float, period_s: float, delay_samples: int = 0,
                    wall_damping_ns_m: float = 0.0) -> float:
    """Approximate stability bound ``K < (b + B) / (T (d + 1/2))`` (Gil et al. 2004, Hulin et
    al. 2008), valid for ``b T / m`` small; ``damping_ns_m`` is the physical damping (add a
    rigidly attached limb's damping to it).

    Examples
    --------
    >>> gil_hulin_bound(0.5, 1e-3, delay_samples=2)
    200.0
    """
    return (damping_ns_m + wall_damping_ns_m) / (period_s * (delay_samples + 0.5))


def abbott_okamura_bound(damping_ns_m: float, period_s: float, friction_n: float,
                         resolution_m: float) -> float:
    """Passivity with Coulomb friction and quantisation, ``K <= min(2 b / T, 2 f_c / D)``
    (Abbott and Okamura 2005); ``2 b / T`` alone when either is 0 (the second term then
    does not apply).

    Examples
    --------
    >>> abbott_okamura_bound(0.5, 1e-3, 0.05, 1e-4)
    1000.0
    >>> abbott_okamura_bound(0.5, 1e-3, 0.02, 1e-4)
    400.0
    """
    viscous = 2.0 * damping_ns_m / period_s
    if friction_n > 0 and resolution_m > 0:
        return min(viscous, 2.0 * friction_n / resolution_m)
    return viscous


def mass_damper_critical_stiffness(mass_kg: float, damping_ns_m: float,
                                   period_s: float) -> float:
    """Exact critical stiffness of a mass-damper under a ZOH wall, ``B = 0``, no delay:
    ``K = (b^2/m)(1 - delta)/(1 - delta - aT delta)``, ``a = b/m``, ``delta = exp(-aT)``
    (derivation in the module docstring; ``2 b / T`` to first order).

    Examples
    --------
    >>> round(mass_damper_critical_stiffness(1.0, 1.0, 1e-3), 2)
    2000.33
    """
    a = damping_ns_m / mass_kg
    aT = a * period_s
    delta = math.exp(-aT)
    return damping_ns_m ** 2 / mass_kg * (-math.expm1(-aT)) / (-math.expm1(-aT) - aT * delta)


def mass_critical_stiffness(mass_kg: float, wall_damping_ns_m: float, period_s: float) -> float:
    """Exact critical stiffness of a pure mass under a ZOH wall with virtual damping ``B`` on
    the backward difference, no delay: ``K = (2B/T)(2m - BT)/(2m + BT)`` (module docstring).

    Examples
    --------
    >>> round(mass_critical_stiffness(0.1, 0.5, 1e-3), 2)
    995.01
    """
    m, B, T = mass_kg, wall_damping_ns_m, period_s
    return 2.0 * B / T * (2.0 * m - B * T) / (2.0 * m + B * T)
