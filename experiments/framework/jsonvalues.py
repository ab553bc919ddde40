"""Values made JSON-friendly: non-finite numbers as ``None``, NumPy as Python, complex as pairs.

``summary.json`` is written with ``allow_nan=False`` (:func:`experiments.framework.runfolder.
write_json`), so every NaN or infinity a result holds becomes ``null``; the analyses' ``as_dict``
methods use these helpers so that their dicts can be written as they are.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["complex_pairs", "finite_list", "finite_or_none", "jsonable"]


def jsonable(value):
    """``value`` with NaN/inf as ``None`` and numpy scalars/arrays as Python numbers/lists.

    Examples
    --------
    >>> jsonable({"a": np.array([1.0, np.inf]), "b": (np.float64(2.5), "x")})
    {'a': [1.0, None], 'b': [2.5, 'x']}
    """
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if hasattr(value, "tolist"):
        return jsonable(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def finite_or_none(value) -> float | None:
    """``float(value)``, or ``None`` when it is NaN or infinite.

    Examples
    --------
    >>> finite_or_none(np.float64(0.5)), finite_or_none(math.inf)
    (0.5, None)
    """
    value = float(value)
    return value if math.isfinite(value) else None


def finite_list(values) -> list:
    """:func:`finite_or_none` of each element of a real array."""
    return [finite_or_none(v) for v in np.asarray(values, dtype=float)]


def complex_pairs(values) -> list[dict]:
    """Each complex number as ``{"real": ..., "imag": ...}`` (non-finite parts ``None``).

    Examples
    --------
    >>> complex_pairs([1 - 2j, complex(-math.inf, 0.0)])
    [{'real': 1.0, 'imag': -2.0}, {'real': None, 'imag': 0.0}]
    """
    return [{"real": finite_or_none(complex(v).real), "imag": finite_or_none(complex(v).imag)}
            for v in values]
