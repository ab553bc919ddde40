"""Unstable intervals of a sweep and the onset read from them, against a predicate whose
unstable set is known exactly (unions of intervals on [0, 1])."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from experiments.framework.intervals import (
    conservative,
    find_intervals,
    interval_text,
    onset_of,
    safe_level,
    sweep_intervals,
)

LEVELS = [float(x) for x in np.linspace(0.0, 1.0, 11)]


def _predicate(edges):
    """Unstable on [e0, e1), [e2, e3), ... (a trailing edge runs to the top)."""
    def bad(x):
        return sum(x >= e for e in edges) % 2 == 1
    return bad


def test_two_transitions_give_the_first_onset_not_the_second():
    """Stable, unstable from 0.33, stable from 0.47, unstable again from 0.71: the onset is the
    first crossing, and both intervals are reported with their brackets."""
    bad = _predicate([0.33, 0.47, 0.71])
    out = sweep_intervals(LEVELS, [bad(x) for x in LEVELS], bad, 1e-3)
    assert out["status"] == "onset"
    assert out["bracket"][0] < 0.33 <= out["bracket"][1]
    assert out["onset"] == 0.5 * (out["bracket"][0] + out["bracket"][1])
    (first, second) = out["intervals"]
    assert first["to_bracket"][0] < 0.47 <= first["to_bracket"][1]
    assert second["from_bracket"][0] < 0.71 <= second["from_bracket"][1]
    assert second["to_bracket"] is None
    for b in (first["from_bracket"], first["to_bracket"], second["from_bracket"]):
        assert 0 < b[1] - b[0] <= 1e-3


def test_unstable_at_the_lowest_level_is_its_own_status_with_the_onset_there():
    """The loop of the safety bug: unstable relaxed, stable in the middle, unstable again; the
    onset is the lowest level, never the second crossing."""
    bad = _predicate([0.0, 0.44, 0.66])
    out = sweep_intervals(LEVELS, [bad(x) for x in LEVELS], bad, 1e-3)
    assert out["status"] == "unstable_at_lowest"
    assert out["onset"] == 0.0 and out["bracket"] is None
    assert "unstable already at co-contraction 0" in out["reason"]
    assert [i["from_bracket"] is None for i in out["intervals"]] == [True, False]
    assert interval_text(out["intervals"], LEVELS) == "0-[0.4398, 0.4406], [0.6594, 0.6602]-1"


def test_the_edges_of_the_status():
    """Unstable only at the lowest level is unstable_at_lowest; unstable only at the second
    level is an onset bracketed by the first two; unstable nowhere is stable; everywhere is
    unstable_at_lowest with one interval that has no bracket at all."""
    n = len(LEVELS)
    only_first = find_intervals(LEVELS, [True] + [False] * (n - 1))
    assert onset_of(only_first, LEVELS)["status"] == "unstable_at_lowest"
    assert only_first == [{"from_bracket": None, "to_bracket": [0.0, 0.1]}]
    second = find_intervals(LEVELS, [False, True] + [False] * (n - 2))
    assert onset_of(second, LEVELS) == {"status": "onset", "onset": 0.05,
                                        "bracket": [0.0, 0.1], "reason": None}
    assert onset_of(find_intervals(LEVELS, [False] * n), LEVELS)["status"] == "stable"
    everywhere = find_intervals(LEVELS, [True] * n)
    assert everywhere == [{"from_bracket": None, "to_bracket": None}]
    assert onset_of(everywhere, LEVELS)["onset"] == 0.0


def test_bad_sweeps_are_refused():
    with pytest.raises(ValueError, match="not strictly ascending"):
        find_intervals([0.0, 0.5, 0.5], [False, True, True])
    with pytest.raises(ValueError, match="need as many"):
        find_intervals([0.0, 0.5], [False])
    with pytest.raises(ValueError, match="tolerance 0"):
        sweep_intervals(LEVELS, [False] * 10 + [True], lambda x: x > 0.95, 0.0)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=1, max_size=6, unique=True))
def test_every_interval_wider_than_the_coarse_step_is_found_and_bracketed(raw):
    """Against the predicate's exact edges: each coarse-resolved edge is bracketed to the
    tolerance around its true place, and the onset is the first edge (or 0 when the set
    contains the lowest level)."""
    edges = sorted(raw)
    bad = _predicate(edges)
    spacing = 0.1
    if any(b - a <= spacing for a, b in zip([0.0, *edges], [*edges, 1.0], strict=True)
           if b - a > 0) and len(edges) > 1:
        edges = edges[:1]                       # keep one edge: nothing narrower than a step
        bad = _predicate(edges)
    out = sweep_intervals(LEVELS, [bad(x) for x in LEVELS], bad, 1e-4)
    if bad(0.0):
        assert out["status"] == "unstable_at_lowest" and out["onset"] == 0.0
    elif any(bad(x) for x in LEVELS):
        lo, hi = out["bracket"]
        assert lo < edges[0] <= hi and hi - lo <= 1e-4
    else:
        assert out["status"] == "stable"
    found = [b for i in out["intervals"] for b in (i["from_bracket"], i["to_bracket"]) if b]
    for lo, hi in found:
        assert bad(lo) != bad(hi) and any(lo < e <= hi for e in edges)


def test_the_conservative_headline_takes_the_lowest_and_flags_the_unsafe_side():
    sim = {"status": "onset", "onset": 0.803, "bracket": [0.8, 0.806]}
    lin = {"status": "onset", "onset": 0.578, "bracket": [0.575, 0.581]}
    df = {"status": "onset", "onset": 0.902, "bracket": [0.9015, 0.9025]}
    out = conservative({"sim": sim, "lin": lin, "df": df}, 1.0, "sim")
    assert out["level"] == 0.575 and out["set_by"] == ["lin"] and out["unsafe_side"] == ["df"]
    # a prediction exactly at the simulation's first unstable level is on the unsafe side;
    # one just below it is not
    at = {"status": "onset", "onset": 0.81, "bracket": [0.806, 0.812]}
    below = {"status": "onset", "onset": 0.805, "bracket": [0.8059, 0.81]}
    assert conservative({"sim": sim, "at": at}, 1.0, "sim")["unsafe_side"] == ["at"]
    assert conservative({"sim": sim, "b": below}, 1.0, "sim")["unsafe_side"] == []
    # the simulation unstable relaxed: safe nowhere, and every prediction that is not is
    # on the unsafe side
    relaxed = {"status": "unstable_at_lowest", "onset": 0.0, "bracket": None}
    out = conservative({"sim": relaxed, "lin": lin}, 1.0, "sim")
    assert out["level"] is None and out["set_by"] == ["sim"] and out["unsafe_side"] == ["lin"]
    # stable everywhere: safe up to the top of the sweep
    stable = {"status": "stable", "onset": None, "bracket": None}
    assert safe_level(stable, 1.0) == 1.0
    assert conservative({"sim": stable, "lin": stable}, 1.0, "sim")["level"] == 1.0


def test_the_edges_of_the_safe_level_and_the_reasons():
    """An onset bracketed from the lowest level is safe up to that level (0), not safe
    nowhere; an onset without a bracket is safe up to itself; a stable sweep names what was
    stable up to the top; the reference's unsafe side without a bracket starts at its onset."""
    at_zero = {"status": "onset", "onset": 0.05, "bracket": [0.0, 0.1]}
    assert safe_level(at_zero, 1.0) == 0.0
    assert conservative({"sim": at_zero}, 1.0, "sim")["level"] == 0.0
    assert safe_level({"status": "onset", "onset": 0.3, "bracket": None}, 1.0) == 0.3
    stable = sweep_intervals(LEVELS, [False] * len(LEVELS), what="linear theory")
    assert stable["onset"] is None and stable["intervals"] == []
    assert stable["reason"] == "linear theory: stable up to co-contraction 1"
    lowest = sweep_intervals(LEVELS, [True] * len(LEVELS), what="simulation")
    assert lowest["reason"] == ("simulation: unstable already at co-contraction 0, the lowest "
                                "level swept")
    ref = {"status": "onset", "onset": 0.5, "bracket": None}
    above = {"status": "onset", "onset": 0.6, "bracket": [0.55, 0.65]}
    below = {"status": "onset", "onset": 0.4, "bracket": [0.35, 0.45]}
    out = conservative({"ref": ref, "above": above, "below": below}, 1.0, "ref")
    assert out["unsafe_side"] == ["above"] and out["reference"] == "ref"
