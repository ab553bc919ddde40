"""Where along a one-parameter sweep a loop is unstable: every unstable interval with its
brackets, and the onset read from them.

A sweep evaluates a verdict (unstable or not) at sorted levels. An *unstable interval* is a
maximal run of unstable levels. Each of its ends that lies inside the sweep is bracketed by the
two neighbouring levels whose verdicts differ; an end at the sweep's first or last level has
no bracket (``None``): the loop is unstable there and the sweep does not say beyond it. The
*onset* is the lower end of the first interval:

``status "onset"``
    the first interval starts inside the sweep: the onset is the midpoint of its bracket
    ``[last stable, first unstable]``;
``status "unstable_at_lowest"``
    the first interval starts at the lowest level swept: the loop is already unstable there,
    and the onset is that level (never a later crossing: a loop that buzzes with the person
    relaxed is not safe below its second transition);
``status "stable"``
    no level is unstable: no onset up to the highest level swept.

:func:`sweep_intervals` refines every bracket by bisection on the verdict; an interval
narrower than the coarse spacing between two levels of equal verdict can be missed, and the
result says so only through the coarse spacing it reports.

>>> find_intervals([0.0, 0.5, 1.0], [True, False, True])
[{'from_bracket': None, 'to_bracket': [0.0, 0.5]}, {'from_bracket': [0.5, 1.0], 'to_bracket': None}]
>>> onset_of(find_intervals([0.0, 0.5, 1.0], [True, False, True]), [0.0, 0.5, 1.0])["status"]
'unstable_at_lowest'
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

__all__ = ["STATUSES", "find_intervals", "refine_intervals", "onset_of", "sweep_intervals",
           "interval_text", "safe_level", "conservative"]

#: the statuses of :func:`onset_of`
STATUSES = ("onset", "unstable_at_lowest", "stable")


def find_intervals(levels: Sequence[float], unstable: Sequence[bool]) -> list[dict]:
    """The unstable intervals of a coarse sweep (``levels`` ascending): for each, its
    ``from_bracket`` ``[last stable, first unstable]`` (None when it starts at ``levels[0]``)
    and its ``to_bracket`` ``[last unstable, first stable]`` (None when it runs to
    ``levels[-1]``)."""
    levels, unstable = [float(x) for x in levels], [bool(u) for u in unstable]
    if len(levels) != len(unstable) or not levels:
        raise ValueError(f"{len(levels)} levels and {len(unstable)} verdicts: need as many "
                         "of each, at least one")
    if any(b <= a for a, b in zip(levels, levels[1:], strict=False)):
        raise ValueError(f"levels {levels} are not strictly ascending")
    out, current = [], None
    for i, bad in enumerate(unstable):
        if bad and current is None:
            current = {"from_bracket": None if i == 0 else [levels[i - 1], levels[i]],
                       "to_bracket": None}
        elif not bad and current is not None:
            current["to_bracket"] = [levels[i - 1], levels[i]]
            out.append(current)
            current = None
    if current is not None:
        out.append(current)
    return out


def _bisect(is_unstable: Callable[[float], bool], lo: float, hi: float, low_unstable: bool,
            tolerance: float) -> list[float]:
    """Narrow ``[lo, hi]`` (verdict ``low_unstable`` at ``lo``, the other at ``hi``)."""
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        if is_unstable(mid) == low_unstable:
            lo = mid
        else:
            hi = mid
    return [lo, hi]


def refine_intervals(intervals: list[dict], is_unstable: Callable[[float], bool],
                     tolerance: float) -> list[dict]:
    """Every bracket of ``intervals`` narrowed by bisection on ``is_unstable`` to at most
    ``tolerance`` wide, lowest first (each call of ``is_unstable`` is one evaluation)."""
    if not tolerance > 0:
        raise ValueError(f"tolerance {tolerance}: must be > 0")
    out = []
    for interval in intervals:
        lower, upper = interval["from_bracket"], interval["to_bracket"]
        out.append({
            "from_bracket": None if lower is None else _bisect(is_unstable, *lower, False,
                                                               tolerance),
            "to_bracket": None if upper is None else _bisect(is_unstable, *upper, True,
                                                             tolerance)})
    return out


def onset_of(intervals: list[dict], levels: Sequence[float], what: str = "the loop") -> dict:
    """``status`` (one of :data:`STATUSES`), ``onset``, its ``bracket`` (None at the lowest
    level or without an onset) and a ``reason`` naming ``what`` when there is no crossing."""
    lowest, highest = float(levels[0]), float(levels[-1])
    if not intervals:
        return {"status": "stable", "onset": None, "bracket": None,
                "reason": f"{what}: stable up to co-contraction {highest:g}"}
    first = intervals[0]["from_bracket"]
    if first is None:
        return {"status": "unstable_at_lowest", "onset": lowest, "bracket": None,
                "reason": f"{what}: unstable already at co-contraction {lowest:g}, the lowest "
                          "level swept"}
    return {"status": "onset", "onset": 0.5 * (first[0] + first[1]), "bracket": list(first),
            "reason": None}


def sweep_intervals(levels: Sequence[float], unstable: Sequence[bool],
                    is_unstable: Callable[[float], bool] | None = None,
                    tolerance: float | None = None, what: str = "the loop") -> dict:
    """The coarse sweep's intervals refined (when ``is_unstable`` is given) and the onset
    read from them: :func:`onset_of`'s keys plus ``intervals``."""
    intervals = find_intervals(levels, unstable)
    if is_unstable is not None:
        intervals = refine_intervals(intervals, is_unstable, tolerance)
    return {**onset_of(intervals, levels, what), "intervals": intervals}


def interval_text(intervals: list[dict], levels: Sequence[float]) -> str:
    """The intervals as ``0-[0.44, 0.45], [0.66, 0.67]-1`` (``none`` without one): each end a
    level of the sweep or the bracket it lies in.

    >>> interval_text([{"from_bracket": None, "to_bracket": [0.4, 0.5]}], [0.0, 1.0])
    '0-[0.4, 0.5]'
    """
    if not intervals:
        return "none"

    def end(bracket, level):
        return f"{level:g}" if bracket is None else f"[{bracket[0]:.4g}, {bracket[1]:.4g}]"

    return ", ".join(f"{end(i['from_bracket'], levels[0])}-{end(i['to_bracket'], levels[-1])}"
                     for i in intervals)


def safe_level(result: dict, highest: float) -> float | None:
    """The highest level ``result`` (:func:`onset_of`'s keys) shows stable below its onset:
    the bracket's stable end, ``highest`` without an onset, None when unstable at the lowest
    level (safe nowhere)."""
    status = result.get("status")
    if status == "unstable_at_lowest":
        return None
    if status == "stable" or result.get("onset") is None:
        return float(highest)
    bracket = result.get("bracket")
    return float(bracket[0]) if bracket else float(result["onset"])


def conservative(candidates: dict[str, dict], highest: float, reference: str) -> dict:
    """The most conservative of ``candidates`` (name to :func:`onset_of`'s keys; entries
    without a ``status`` are left out): ``level`` (None: safe at no level swept), ``set_by``
    (the names that give it), each candidate's safe level, and ``unsafe_side``: the names whose
    onset lies above the ``reference`` candidate's bracket, where it is already unstable.

    >>> sim = {"status": "onset", "onset": 0.80, "bracket": [0.79, 0.81]}
    >>> df = {"status": "onset", "onset": 0.90, "bracket": [0.89, 0.91]}
    >>> lin = {"status": "onset", "onset": 0.58, "bracket": [0.57, 0.59]}
    >>> c = conservative({"simulation": sim, "describing functions": df, "linear": lin}, 1.0,
    ...                  "simulation")
    >>> c["level"], c["set_by"], c["unsafe_side"]
    (0.57, ['linear'], ['describing functions'])
    """
    levels = {name: safe_level(r, highest) for name, r in candidates.items() if r.get("status")}
    lowest = min((-1.0 if v is None else v) for v in levels.values())
    set_by = [n for n, v in levels.items() if (-1.0 if v is None else v) == lowest]
    ref = candidates[reference]
    if ref.get("status") == "unstable_at_lowest":
        ref_unstable_from = -1.0
    elif ref.get("status") == "onset":
        ref_unstable_from = float((ref.get("bracket") or [ref["onset"]] * 2)[1])
    else:
        ref_unstable_from = None
    unsafe = [] if ref_unstable_from is None else [
        n for n, v in levels.items() if n != reference and v is not None
        and v >= ref_unstable_from]
    return {"level": None if lowest < 0 else lowest, "set_by": set_by, "levels": levels,
            "unsafe_side": unsafe, "reference": reference}
