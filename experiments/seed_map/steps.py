"""One step of the integrators the seed map applies to a linearisation ``x' = A x``.

MuJoCo's ``euler`` and ``rk4`` as exact linear maps (:mod:`experiments.seed_map.run`'s
docstring says how each treats the states); checked against MuJoCo's own one-step Jacobian in
the seed map's sampled points.
"""

from __future__ import annotations

import numpy as np

__all__ = ["euler_map", "rk4_map", "spectral_radius"]


def euler_map(jac: np.ndarray, h: float, inertia: float, damping: float) -> np.ndarray:
    """One step of MuJoCo's Euler on ``x' = jac x`` (states ``[th, w, act...]``, the
    docstring of :mod:`experiments.seed_map.run`): explicit act, implicit joint damping,
    position from the new velocity."""
    n = jac.shape[0]
    eye = np.eye(n)
    phi = eye + h * jac
    phi[1] = eye[1] + h * inertia / (inertia + h * damping) * jac[1]
    phi[0] = eye[0] + h * phi[1]
    return phi


def rk4_map(jac: np.ndarray, h: float) -> np.ndarray:
    """One classical RK4 step on ``x' = jac x``: ``R(h jac)``."""
    z = h * jac
    z2 = z @ z
    return np.eye(len(z)) + z + z2 / 2 + z2 @ z / 6 + z2 @ z2 / 24


def spectral_radius(phi: np.ndarray, h: float) -> tuple[float, float]:
    """``(rho, frequency_hz)`` of the discrete map's largest eigenvalue."""
    ev = np.linalg.eigvals(phi)
    i = int(np.argmax(np.abs(ev)))
    return float(abs(ev[i])), float(abs(np.angle(ev[i])) / (2 * np.pi * h))
