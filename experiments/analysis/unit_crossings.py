"""Where a spectral radius crosses 1 along a positive parameter, bisected in its logarithm.

A loop's spectral radius (or a describing function's) is not monotonic in a gain or an
amplitude: another mode takes over, and between two crossings the loop can be stable again.
:func:`unit_crossings` scans the parameter on a grid and bisects every step of the grid across
1, so every crossing the grid resolves is returned, each with its direction.

Examples
--------
>>> import numpy as np
>>> radius = lambda k: abs(np.log10(k)) / 2     # above 1 below 0.01 and above 100
>>> above, found = unit_crossings(radius, np.geomspace(1e-3, 1e3, 13), rtol=1e-9)
>>> [(round(float(k), 6), up) for k, up in found]
[(0.01, False), (100.0, True)]
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["unit_crossings"]


def unit_crossings(radius: Callable[[float], float], grid: ArrayLike, *, rtol: float
                   ) -> tuple[np.ndarray, list[tuple[float, bool]]]:
    """Crossings of ``radius(p) = 1`` on a positive, increasing ``grid`` of ``p``.

    Returns ``above``, whether ``radius > 1`` at each grid point, and per step of the grid
    across 1 the crossing ``(p, up)`` bisected in ``log p`` to relative width ``rtol``
    (``p`` the geometric midpoint of the last bracket; ``up``: above 1 beyond ``p``).
    """
    values = np.asarray(grid, dtype=float)
    above = np.array([radius(float(p)) > 1.0 for p in values])
    crossings = []
    for i in np.flatnonzero(above[1:] != above[:-1]):
        lo, hi, up = float(values[i]), float(values[i + 1]), bool(above[i + 1])
        while hi / lo - 1.0 > rtol:
            mid = math.sqrt(lo * hi)
            if (radius(mid) > 1.0) == up:
                hi = mid
            else:
                lo = mid
        crossings.append((math.sqrt(lo * hi), up))
    return above, crossings
