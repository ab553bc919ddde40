"""Forward kinematics and Jacobian of the PHANToM Premium 1.5 (pure numpy).

With ``q3`` measured from the base (the parallelogram copies the drive-link angle onto the
forearm), the finger-pad position in the device frame (origin at the shoulder, x forward, y left,
z up) is (Cavusoglu et al. 2002, up to the choice of axes)::

    x = c1 (l1 c2 + l2 s3)
    y = s1 (l1 c2 + l2 s3)
    z = l1 s2 - l2 c3

and its Jacobian ``J = d(x, y, z) / d(q1, q2, q3)`` is::

    [[-s1 r, -l1 c1 s2, l2 c1 c3],
     [ c1 r, -l1 s1 s2, l2 s1 c3],
     [    0,     l1 c2,    l2 s3]],   r = l1 c2 + l2 s3.

Only ``l1`` and ``l2`` appear: the drive offset ``l3`` of the parallelogram does not move the tip.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from phantom.device.params import PhantomParams

__all__ = ["forward_kinematics", "jacobian"]

_DEFAULT = PhantomParams()


def forward_kinematics(
    q: ArrayLike, l1_m: float = _DEFAULT.l1_m, l2_m: float = _DEFAULT.l2_m
) -> NDArray[np.float64]:
    """Finger-pad position in the device frame (m).

    Parameters
    ----------
    q
        Joint angles ``(q1, q2, q3)`` in rad, shape ``(..., 3)``.
    l1_m, l2_m
        Upper-arm and forearm lengths.

    Returns
    -------
    ndarray, shape ``(..., 3)``

    Examples
    --------
    >>> forward_kinematics([0.0, 0.0, 0.0]).round(4).tolist()
    [0.215, 0.0, -0.17]
    """
    q = np.asarray(q, dtype=float)
    q1, q2, q3 = q[..., 0], q[..., 1], q[..., 2]
    r = l1_m * np.cos(q2) + l2_m * np.sin(q3)
    return np.stack(
        [np.cos(q1) * r, np.sin(q1) * r, l1_m * np.sin(q2) - l2_m * np.cos(q3)], axis=-1
    )


def jacobian(
    q: ArrayLike, l1_m: float = _DEFAULT.l1_m, l2_m: float = _DEFAULT.l2_m
) -> NDArray[np.float64]:
    """Analytic Jacobian ``d p / d q`` of :func:`forward_kinematics` (m/rad), of the same
    arguments.

    Returns
    -------
    ndarray, shape ``(..., 3, 3)``
        Row ``i`` is tip coordinate ``i``, column ``j`` joint ``j``.

    Examples
    --------
    >>> (jacobian([0.0, 0.0, 0.0]).round(3) + 0.0).tolist()
    [[0.0, 0.0, 0.17], [0.215, 0.0, 0.0], [0.0, 0.215, 0.0]]
    """
    q = np.asarray(q, dtype=float)
    s1, c1 = np.sin(q[..., 0]), np.cos(q[..., 0])
    s2, c2 = np.sin(q[..., 1]), np.cos(q[..., 1])
    s3, c3 = np.sin(q[..., 2]), np.cos(q[..., 2])
    r = l1_m * c2 + l2_m * s3
    zero = np.zeros_like(r)
    rows = [
        [-s1 * r, -l1_m * c1 * s2, l2_m * c1 * c3],
        [c1 * r, -l1_m * s1 * s2, l2_m * s1 * c3],
        [zero, l1_m * c2, l2_m * s3],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)
