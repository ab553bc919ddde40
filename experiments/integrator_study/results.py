"""The integrator study's section of ``results.md``
(:mod:`experiments.document`): the question, the discussion written from the run's
``summary.json``, and the figure."""

from __future__ import annotations

from experiments.framework.headline import value_text

__all__ = ["SECTIONS", "integrator_account"]

_v = value_text


def integrator_account(s: dict, runs: dict) -> list[str]:
    return [f"{s['matching_reference']} of {s['runs']} runs give the reference's verdicts. "
            "The study's own answer, per tendon and method:", "",
            *[f"    {line}" for line in s.get("answer", [])]]


#: run of ``testbed paper`` -> its section of ``results.md``
#: (:data:`experiments.document.Section`)
SECTIONS = {
    "integrator_study": (
        "Integrators and timesteps against the scipy reference",
        "Which MuJoCo integrator and timestep reproduces the reference solution (solve_ivp at "
        "tight tolerance) of the elbow's equations, for each tendon?", integrator_account,
        "integrator_study.png"),
}
