"""The describing functions' onset against the simulated one: per scenario and over the grid.

Pure arithmetic on :func:`experiments.framework.intervals.onset_of` results (``status``,
``onset``, ``bracket``), no simulation, so the tests check it by hand.

Per scenario (:func:`compare`)
    ``error = onset_df - onset_sim`` in co-contraction units, where both have an onset
    (status ``onset``, or ``unstable_at_lowest`` with the onset at the lowest level, 0);
    ``unsafe``: the describing functions' onset lies *above* the simulation's unstable end
    (the upper end of its bracket, or the lowest level when the simulation is unstable
    there), so a level they call safe is already unstable in simulation; a describing
    function stable everywhere while the simulation has an onset is on the unsafe side too
    (its error undefined). Equal to the unstable end is not above it: not flagged. With the
    simulation stable nothing can be on its unsafe side.
Over the grid (:func:`distribution`)
    count, median, quartiles (numpy's linear interpolation between order statistics), min and
    max of the errors; how many and which scenarios are on the unsafe side, their fraction of
    all scenarios and of those with a simulated onset, the largest unsafe error; which
    scenarios had no onset in the simulation, in the describing functions, in both; which
    had more than one simulated unstable interval (``intervals_sim``: a verdict that changes
    back and forth along the sweep, where the first interval, and so the onset, can be a
    single level).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from experiments.framework.intervals import find_intervals, onset_of, refine_intervals

__all__ = ["first_onset", "unstable_from", "compare", "distribution"]


def first_onset(levels: Sequence[float], unstable: Sequence[bool],
                is_unstable: Callable[[float], bool], tolerance: float,
                what: str = "simulation") -> dict:
    """The onset of a coarse sweep with only its first unstable interval's lower end bisected
    (the onset is read from nothing else; the other ends keep their coarse brackets):
    :func:`experiments.framework.intervals.onset_of`'s keys plus ``intervals``."""
    intervals = find_intervals(levels, unstable)
    if intervals and intervals[0]["from_bracket"] is not None:
        (first,) = refine_intervals([{"from_bracket": intervals[0]["from_bracket"],
                                      "to_bracket": None}], is_unstable, tolerance)
        intervals[0] = {**intervals[0], "from_bracket": first["from_bracket"]}
    return {**onset_of(intervals, levels, what), "intervals": intervals}


def unstable_from(result: dict) -> float | None:
    """The lowest level a result shows unstable: its bracket's upper end (the onset itself
    without a bracket), the onset at the lowest level, None when stable."""
    if result["status"] == "stable" or result.get("onset") is None:
        return None
    bracket = result.get("bracket")
    return float(bracket[1]) if bracket else float(result["onset"])


def compare(sim: dict, df: dict) -> dict:
    """One scenario: both onsets and statuses, ``error`` (df - sim, None unless both have an
    onset), ``unsafe`` (module docstring) and ``no_onset`` (``simulation``,
    ``describing functions``, ``both`` or None)."""
    sim_has, df_has = sim.get("onset") is not None, df.get("onset") is not None
    edge = unstable_from(sim)
    unsafe = edge is not None and (not df_has or float(df["onset"]) > edge)
    no_onset = ("both" if not (sim_has or df_has) else "simulation" if not sim_has
                else "describing functions" if not df_has else None)
    return {"onset_sim": sim.get("onset"), "status_sim": sim["status"],
            "bracket_sim": sim.get("bracket"), "onset_df": df.get("onset"),
            "status_df": df["status"], "bracket_df": df.get("bracket"),
            "error": float(df["onset"]) - float(sim["onset"]) if sim_has and df_has else None,
            "sim_unstable_from": edge, "unsafe": bool(unsafe), "no_onset": no_onset}


def _stat(values: np.ndarray, q: float) -> float | None:
    return float(np.percentile(values, q)) if values.size else None


def distribution(scenarios: Sequence[dict]) -> dict:
    """The grid's distribution of :func:`compare`'s results (each with a ``label``)."""
    errors = np.array([s["error"] for s in scenarios if s["error"] is not None], dtype=float)
    unsafe = [s for s in scenarios if s["unsafe"]]
    unsafe_errors = [s["error"] for s in unsafe if s["error"] is not None]
    with_sim = [s for s in scenarios if s["onset_sim"] is not None]
    n = len(scenarios)

    def named(which):
        return [s["label"] for s in scenarios if s["no_onset"] == which]

    return {
        "scenarios": n, "count": int(errors.size),
        "median": _stat(errors, 50), "q1": _stat(errors, 25), "q3": _stat(errors, 75),
        "min": float(errors.min()) if errors.size else None,
        "max": float(errors.max()) if errors.size else None,
        "mean_abs": float(np.mean(np.abs(errors))) if errors.size else None,
        "both_at_lowest": sum(s["status_sim"] == s["status_df"] == "unstable_at_lowest"
                              for s in scenarios),
        "unsafe": len(unsafe), "unsafe_labels": [s["label"] for s in unsafe],
        "unsafe_fraction": len(unsafe) / n if n else None,
        "sim_onsets": len(with_sim),
        "unsafe_fraction_of_sim_onsets": len(unsafe) / len(with_sim) if with_sim else None,
        "largest_unsafe_error": max(unsafe_errors) if unsafe_errors else None,
        "unsafe_without_df_onset": sum(s["error"] is None for s in unsafe),
        "no_onset": {"simulation": named("simulation"),
                     "describing functions": named("describing functions"),
                     "both": named("both")},
        "no_onset_count": sum(s["no_onset"] is not None for s in scenarios),
        "several_sim_intervals": [s["label"] for s in scenarios
                                  if len(s.get("intervals_sim") or ()) > 1],
    }
