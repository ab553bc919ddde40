"""Perturbation signals for in-situ identification of a limb through the device.

The seed's experiment ("Experimental Method"): the base motor of the PHANToM applies torque
steps "of an amplitude determined by sampling from a normal distribution of zero mean, with a
fixed period of 0.1 s", and the joint's displacement is recorded; an ARX model relating the two
is then fitted (:mod:`experiments.analysis.arx`). :func:`random_torque_steps` builds that signal:

.. math::

    T(t) = L_k \\quad \\text{for } t_k \\le t < t_k + P, \\qquad
    t_k = t_0 + k P, \\qquad L_k \\sim \\mathcal{N}(\\mu, \\sigma^2),

with period ``P = period_s``, first step ``t_0 = start_s``, ``sigma = std`` and ``mu = mean``
(0 in the seed), the levels drawn from ``numpy.random.default_rng(seed)`` so that a trial can be
repeated exactly. The torque is zero before the first step and after the last (the motor is
idle outside the experiment). A piecewise-constant input held between sample instants is what
a zero-order-hold servo applies, so when ``P`` is a whole number of servo periods the sampled
signal drives a discrete-time model exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from experiments.framework.checks import is_real, positive

__all__ = ["DEFAULT_TORQUE_STD_NM", "TorqueSteps", "random_torque_steps"]

DEFAULT_TORQUE_STD_NM = 0.1
"""Default standard deviation of the step levels (N m at the joint).

The seed gives no amplitude; this is a choice. The PHANToM 1.5's base motor (Maxon RE25,
28.6 mN m continuous) through the 13.3 capstan gives about 0.38 N m continuous at the joint, so
steps of 0.1 N m standard deviation stay below it in 99.99 % of draws (3.8 sigma)."""

_GRID_TOL = 1e-9   # a time within this fraction of a period of a step time counts as at it


@dataclass(frozen=True, eq=False)
class TorqueSteps:
    """A piecewise-constant perturbation: ``levels[k]`` held over ``[step_times_s[k], +period)``.

    Parameters
    ----------
    step_times_s : numpy.ndarray, shape (n,)
        Times at which each level starts (s).
    levels : numpy.ndarray, shape (n,)
        Value held from each step time for one period (N m for a torque).
    period_s : float
        Hold period (s).
    end_s : float
        End of the signal (s): the last level is held up to here (the last step may be cut
        short), and the value is 0 from here on.
    std, mean : float
        Parameters of the normal distribution the levels were drawn from.
    seed : object
        What was given to ``numpy.random.default_rng``.
    sample_times_s, samples : numpy.ndarray or None
        The signal sampled at ``t = j dt`` over ``[0, end_s)`` when :func:`random_torque_steps`
        was given ``dt``; else None.
    """

    step_times_s: np.ndarray
    levels: np.ndarray
    period_s: float
    end_s: float
    std: float
    mean: float
    seed: object = None
    sample_times_s: np.ndarray | None = field(default=None, repr=False)
    samples: np.ndarray | None = field(default=None, repr=False)

    @property
    def start_s(self) -> float:
        """Time of the first step (s)."""
        return float(self.step_times_s[0])

    def __call__(self, t):
        """The signal at time(s) ``t``: the level of the step holding there, 0 outside.

        A time within ``1e-9`` of a period before a step time counts as at it, so that sample
        grids such as ``j * 1e-3`` change level on the sample where the step falls despite
        rounding (``300 * 1e-3 < 3 * 0.1`` in floating point).

        Parameters
        ----------
        t : float or array_like
            Time(s) (s).

        Returns
        -------
        float or numpy.ndarray
            The value(s), with the shape of ``t``.

        Examples
        --------
        >>> steps = random_torque_steps(0.3, std=1.0, seed=0)
        >>> bool(steps(0.05) == steps.levels[0]), bool(steps(0.1) == steps.levels[1])
        (True, True)
        >>> float(steps(-0.01)), float(steps(0.3))
        (0.0, 0.0)
        """
        t = np.asarray(t, dtype=float)
        k = np.floor((t - self.start_s) / self.period_s + _GRID_TOL)
        inside = (k >= 0) & (t < self.end_s - _GRID_TOL * self.period_s)
        index = np.clip(k, 0, self.levels.size - 1).astype(np.intp)
        value = np.where(inside, self.levels[index], 0.0)
        return float(value) if value.ndim == 0 else value

    def sample(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """The signal at ``t = j dt`` for ``0 <= t < end_s``.

        Parameters
        ----------
        dt : float
            Sample period (s), positive and finite.

        Returns
        -------
        t, value : numpy.ndarray
            Sample times and values.

        Raises
        ------
        ValueError
            If ``dt`` is not a positive finite number.

        Examples
        --------
        >>> t, u = random_torque_steps(0.2, std=1.0, seed=1).sample(1e-3)
        >>> t.size, int(np.count_nonzero(np.diff(u)))
        (200, 1)
        """
        dt = positive("dt", dt)
        n = int(math.floor(self.end_s / dt + _GRID_TOL * self.period_s / dt))
        t = np.arange(n) * dt
        return t, self(t)

    def as_dict(self) -> dict:
        """The signal as a JSON-friendly dict (the samples are left out).

        Returns
        -------
        dict
            Keys ``step_times_s``, ``levels``, ``period_s``, ``end_s``, ``std``, ``mean``,
            ``seed`` (``None`` unless an int).

        Examples
        --------
        >>> d = random_torque_steps(0.2, std=0.5, seed=3).as_dict()
        >>> d["step_times_s"], d["seed"]
        ([0.0, 0.1], 3)
        """
        seed = int(self.seed) if isinstance(self.seed, int | np.integer) else None
        return {"step_times_s": self.step_times_s.tolist(), "levels": self.levels.tolist(),
                "period_s": self.period_s, "end_s": self.end_s, "std": self.std,
                "mean": self.mean, "seed": seed}


def random_torque_steps(duration_s, *, period_s=0.1, std=DEFAULT_TORQUE_STD_NM, seed, dt=None,
                        mean=0.0, start_s=0.0) -> TorqueSteps:
    """The seed's perturbation: a level drawn from a normal distribution, held for each period.

    Parameters
    ----------
    duration_s : float
        Length of the perturbation (s), from ``start_s``. A duration that is not a whole number
        of periods cuts the last step short.
    period_s : float, optional
        Hold period (s); the seed's 0.1 s by default.
    std : float, optional
        Standard deviation of the levels (N m), finite and ``>= 0``. Default
        :data:`DEFAULT_TORQUE_STD_NM`.
    seed : int or numpy.random.SeedSequence or numpy.random.Generator
        Required: passed to ``numpy.random.default_rng``. The levels are
        ``mean + std * rng.standard_normal(n)``, so one seed gives one signal.
    dt : float, optional
        If given, the signal is also sampled at ``t = j dt`` over ``[0, start_s + duration_s)``
        into :attr:`TorqueSteps.sample_times_s` and :attr:`TorqueSteps.samples`.
    mean : float, optional
        Mean of the levels (N m); 0 in the seed.
    start_s : float, optional
        Time of the first step (s), ``>= 0``; the signal is 0 before it (e.g. while the limb
        settles).

    Returns
    -------
    TorqueSteps
        Step times, levels and a vectorised ``__call__(t)``.

    Raises
    ------
    ValueError
        If ``duration_s``, ``period_s`` or ``dt`` is not a positive finite number, ``std`` is
        not a finite number ``>= 0``, ``mean`` is not finite or ``start_s`` is not a finite
        number ``>= 0``.

    Examples
    --------
    >>> steps = random_torque_steps(1.0, period_s=0.1, std=0.2, seed=42, dt=1e-3)
    >>> steps.step_times_s.size, steps.samples.size
    (10, 1000)
    >>> bool(np.all(steps.samples[:100] == steps.levels[0]))
    True
    >>> again = random_torque_steps(1.0, period_s=0.1, std=0.2, seed=42)
    >>> bool(np.array_equal(again.levels, steps.levels))
    True
    """
    duration_s = positive("duration_s", duration_s)
    period_s = positive("period_s", period_s)
    if not (is_real(std) and 0.0 <= std < math.inf):
        raise ValueError(f"std must be a finite number >= 0, got {std!r}")
    if not (is_real(mean) and math.isfinite(mean)):
        raise ValueError(f"mean must be a finite number, got {mean!r}")
    if not (is_real(start_s) and 0.0 <= start_s < math.inf):
        raise ValueError(f"start_s must be a finite number >= 0, got {start_s!r}")
    if dt is not None:
        dt = positive("dt", dt)
    n = max(1, math.ceil(duration_s / period_s - _GRID_TOL))
    rng = np.random.default_rng(seed)
    levels = float(mean) + float(std) * rng.standard_normal(n)
    steps = TorqueSteps(step_times_s=float(start_s) + np.arange(n) * period_s, levels=levels,
                        period_s=period_s, end_s=float(start_s) + duration_s, std=float(std),
                        mean=float(mean), seed=seed)
    if dt is None:
        return steps
    t, value = steps.sample(dt)
    object.__setattr__(steps, "sample_times_s", t)
    object.__setattr__(steps, "samples", value)
    return steps



