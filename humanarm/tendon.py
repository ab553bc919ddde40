"""Series-tendon laws of the seed's elbow model, with slack.

``x`` is the tendon stretch (m) beyond slack length; a slack tendon (``x <= 0``) carries no
force. Two laws, by name:

``"linear"``
    ``F = k x`` with ``k`` in N/m. Table 1: 2000 N/m (7 Nm/rad at the joint with
    ``r**2 = 0.0035 m**2``).
``"quartic"``
    ``F = k x**4`` with ``k`` in N/m^4, the seed's fit to the human palmaris tendon of Evans and
    Barbenel (1975). The seed gives no value; :func:`quartic_k_matching` gives the one the
    testbed uses by default.

:func:`tendon_stretch` is the exact inverse on ``F >= 0``, used to recover the contractile
length ``L_ce = L_mt - stretch(F)``. The scalar cores (``*_scalar``) are plain arithmetic so
that the MuJoCo callbacks, the reference integrator and a compiled (numba) build share them.
"""

from __future__ import annotations

import math

import numpy as np

from humanarm.catalog import TENDON_LAWS

__all__ = ["tendon_force", "tendon_stretch", "tendon_stiffness", "tendon_force_scalar",
           "tendon_stretch_scalar", "quartic_k_matching"]



def _code(law: str) -> int:
    if law not in TENDON_LAWS:
        raise ValueError(f"tendon law {law!r}: allowed {sorted(TENDON_LAWS)}")
    return TENDON_LAWS[law]


def tendon_force_scalar(x: float, law_code: int, k: float) -> float:
    """Tendon force (N) at stretch ``x`` (m): ``k x`` or ``k x**4``, zero when slack."""
    if x <= 0.0:
        return 0.0
    return k * x if law_code == 0 else k * x**4


def tendon_stretch_scalar(force: float, law_code: int, k: float) -> float:
    """Inverse of :func:`tendon_force_scalar` on ``force >= 0``; zero for ``force <= 0``."""
    if force <= 0.0:
        return 0.0
    return force / k if law_code == 0 else math.sqrt(math.sqrt(force / k))


_force = np.vectorize(tendon_force_scalar, otypes=[float])
_stretch = np.vectorize(tendon_stretch_scalar, otypes=[float])


def _scalar_or_array(out):
    return out if np.ndim(out) else float(out)


def tendon_force(x, law: str, k: float):
    """Tendon force (N) at stretch ``x`` (m), vectorised; zero when slack."""
    return _scalar_or_array(_force(x, _code(law), k))


def tendon_stretch(force, law: str, k: float):
    """Stretch (m) carrying ``force`` (N), vectorised; zero for ``force <= 0``."""
    return _scalar_or_array(_stretch(force, _code(law), k))


def tendon_stiffness(force, law: str, k: float):
    """Tangent stiffness ``dF/dx`` (N/m) at tension ``force``: ``k`` or ``4 k**(1/4) F**(3/4)``."""
    fs = np.maximum(np.asarray(force, dtype=float), 0.0)
    out = np.full_like(fs, k) if _code(law) == 0 else 4.0 * k**0.25 * fs**0.75
    return _scalar_or_array(out)


def quartic_k_matching(linear_k: float, force: float) -> float:
    """Quartic ``k`` (N/m^4) whose stretch at ``force`` equals the linear tendon's.

    ``k x**4 = F`` with ``x = F / linear_k`` gives ``k = linear_k**4 / F**3``. With the force
    taken as the muscle's maximal isometric force both tendons span the same working range; the
    quartic one is then more compliant below ``4**(-4/3) F`` (16 % of it) and up to four times
    stiffer at full force: the toe-then-stiffen shape of Evans and Barbenel's palmaris data.
    """
    return linear_k**4 / force**3
