"""The elbow-cocontraction runs' sections of ``results.md``
(:mod:`experiments.document`): the question, the discussion written from the run's
``summary.json``, and the figure."""

from __future__ import annotations

from experiments.framework.headline import value_text

__all__ = ["SECTIONS", "phase_value", "elbow_account", "euler_account"]

_v = value_text


def phase_value(phase: dict, key: str, unit: str) -> str:
    """A phase's number, or ``diverged`` when the phase diverged."""
    return "diverged" if phase.get("verdict") == "diverged" else _v(phase.get(key), unit)

def elbow_account(s: dict, runs: dict) -> list[str]:
    phases = s["phases"]
    parts = [f"{phase_value(p, 'effective_stiffness_nm_rad', 'N m/rad')} at co-contraction "
             f"{p['cocontraction']:g}" + ("" if p["verdict"] == "diverged" else
                                          f" ({p['verdict'].replace('_', ' ')})")
             for p in phases]
    lines = [f"The ramp's slope (a dynamic stiffness, at the ramp's frequency) is "
             f"{'; '.join(parts)}. The model has no force-length relation, so its static "
             "stiffness is the passive joint's at every co-contraction; the slope sees the Hill "
             "damper, behind the velocity filter, in series with the tendon."]
    lines.append("Peak excursion: " + "; ".join(
        f"{phase_value(p, 'peak_excursion_rad', 'rad')} at co-contraction "
        f"{p['cocontraction']:g}" for p in phases) + ".")
    other = runs.get("fig3_linear")
    if s.get("tendon") == "quartic" and other and other.get("status") == "ok":
        lines.append("Against the linear tendon (Fig 3): " + "; ".join(
            f"{phase_value(q, 'effective_stiffness_nm_rad', 'N m/rad')} (quartic) against "
            f"{phase_value(lp, 'effective_stiffness_nm_rad', 'N m/rad')} (linear) at "
            f"co-contraction {q['cocontraction']:g}"
            for q, lp in zip(phases, other["phases"], strict=False)) + ".")
    return lines

def euler_account(s: dict, runs: dict) -> list[str]:
    lines = [f"Explicit Euler at {s['timestep_s'] * 1e3:g} ms: " + "; ".join(
        f"co-contraction {p['cocontraction']:g} {p['verdict'].replace('_', ' ')}"
        for p in s["phases"]) + "."]
    for p in s["phases"]:
        lc = next((c for c in (p.get("limit_cycle") or {}).values()
                   if c["status"] == "limit_cycle"), None)
        if p["verdict"] == "limit_cycle" and lc is not None:
            lines.append(f"At co-contraction {p['cocontraction']:g} it oscillates at "
                         f"{_v(lc['frequency_hz'], 'Hz')}; the Nyquist frequency of this step "
                         f"is {_v(0.5 / s['timestep_s'], 'Hz')}.")
    ref = runs.get("fig3_linear")
    if ref and ref.get("status") == "ok":
        lines.append("The same protocol on RK4 at 1 ms (Fig 3): " + "; ".join(
            f"co-contraction {p['cocontraction']:g} {p['verdict'].replace('_', ' ')}"
            for p in ref["phases"]) + ".")
        artefact = [q["cocontraction"] for q, p in zip(s["phases"], ref["phases"],
                                                        strict=False)
                    if p["verdict"] == "stable" and q["verdict"] != "stable"]
        if artefact:
            lines.append("Where RK4 is stable and Euler is not (co-contraction "
                         + ", ".join(f"{c:g}" for c in artefact) + "), the oscillation is "
                         "the integrator's, not the model's.")
        lines.append("The linearised equations keep explicit Euler stable only below "
                     + "; ".join(
                         f"{_v(p['linear_stability']['euler_max_timestep_s'] * 1e3, 'ms')} at "
                         f"co-contraction {p['cocontraction']:g}"
                         for p in ref["phases"] if p.get("linear_stability")) + ".")
    return lines


#: run of ``testbed paper`` -> its section of ``results.md``
#: (:data:`experiments.document.Section`)
SECTIONS = {
    "fig3_linear": (
        "The elbow with a linear tendon (the seed's Fig 3)",
        "How much does co-contraction stiffen the seed's bi-muscle elbow with a linear series "
        "tendon, integrated by RK4 at a converged step?", elbow_account, "elbow.png"),
    "fig4_quartic": (
        "The elbow with a quartic tendon (the seed's Fig 4)",
        "Does the quartic tendon stiffen the elbow more than the linear one, as the seed "
        "suspected, and is the co-contracted elbow still stable?", elbow_account, "elbow.png"),
    "fig3_linear_euler_10ms": (
        "Fig 3 with explicit Euler at 10 ms: the integrator's limit cycle",
        "Is the seed's high-frequency limit cycle physics or the integrator? The same run "
        "with the seed's likely integrator and step.", euler_account, "elbow.png"),
}
