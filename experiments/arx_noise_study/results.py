"""The ARX noise study's section of ``results.md`` (:mod:`experiments.document`): each
estimator's median pole error at the reference condition against the target, and up to which
noise each stays within it per window."""

from __future__ import annotations

import math

from experiments.framework.headline import format_value, value_text

__all__ = ["SECTIONS", "noise_account"]


def _same(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-6)


def noise_account(s: dict, runs: dict) -> list[str]:
    """Each estimator against the target, per window and noise."""
    rows, target = s["rows"], s["target_pole_error"]
    ref = s["reference_condition"]
    estimators = list(dict.fromkeys(r["estimator"] for r in rows))
    noises = sorted({r["noise_rad"] for r in rows})
    trials = max(r["trials"] for r in rows)
    truth = ", ".join(f"{format_value(re)}{'+' if im >= 0 else '-'}{format_value(abs(im))}j"
                      for re, im in s["truth_poles"])
    lines = [f"Truth: poles {truth} 1/s; {trials} seeds per condition, angle noise "
             f"from {format_value(noises[0])} to {value_text(noises[-1], 'rad')}, windows "
             + ", ".join(f"{format_value(w)} s" for w in sorted({r['window_s'] for r in rows}))
             + f". The target: a median pole error of {value_text(100 * target, '%')} or less at"
             f" {value_text(ref['noise_rad'], 'rad')} in a {value_text(ref['window_s'], 's')}"
             " window."]
    at_ref = {r["estimator"]: r["median_pole_error"] for r in rows
              if _same(r["noise_rad"], ref["noise_rad"]) and _same(r["window_s"],
                                                                   ref["window_s"])}
    if at_ref:
        met = [e for e, v in at_ref.items() if v is not None and v <= target]
        lines.append("At the reference condition the median pole error is " + "; ".join(
            f"{e} {value_text(None if v is None else 100 * v, '%')}" for e, v in at_ref.items())
            + ". The target is met by " + (", ".join(met) if met else "no estimator")
            + (f" and not by {', '.join(e for e in at_ref if e not in met)}"
               if len(met) < len(at_ref) and met else "") + ".")
    for window in sorted({r["window_s"] for r in rows}):
        parts = []
        for e in estimators:
            mine = sorted((r for r in rows if r["estimator"] == e and r["window_s"] == window),
                          key=lambda r: r["noise_rad"])
            within = []  # the noise levels up to the first one off the target
            for r in mine:
                if r["median_pole_error"] is None or r["median_pole_error"] > target:
                    break
                within.append(r["noise_rad"])
            worst = mine[-1]
            err = worst["median_pole_error"]
            parts.append(f"{e} " + (f"from the least noise up to {value_text(max(within), 'rad')}"
                                    if within else "not even at the least noise")
                         + f" ({value_text(None if err is None else 100 * err, '%')}"
                         f" at {value_text(worst['noise_rad'], 'rad')}"
                         + (f", {worst['failed_share']:.0%} of fits failed"
                            if worst["failed_share"] else "") + ")")
        lines.append(f"In the {format_value(window)} s window the median stays within the "
                     "target with " + "; ".join(parts) + ".")
    return lines


#: run of ``testbed paper`` -> its section of ``results.md``
#: (:data:`experiments.document.Section`)
SECTIONS = {
    "arx_noise_study": (
        "Identification under angle noise: which estimator is not biased",
        "How far does white angle noise bias the identified poles of a known joint, for least "
        "squares (ls, the seed's), instrumental variables (iv) and output error (oe), in the "
        "seed's 0.1 s and a 1 s window?", noise_account, "noise_study.png"),
}
