"""The onset run's section of ``results.md``
(:mod:`experiments.document`): the question, the discussion written from the run's
``summary.json``, and the figure."""

from __future__ import annotations

from experiments.framework.headline import value_text

__all__ = ["SECTIONS", "onset_account"]

_v = value_text


def onset_account(s: dict, runs: dict) -> list[str]:
    verdict = [f"Verdict: {s['verdict']}."] if s.get("verdict") else []
    if s.get("status") == "unstable_at_lowest":
        return verdict
    if s.get("onset_sim") is None:
        return [*verdict, f"No onset: {s.get('reason') or 'none found in the sweep'}."]
    if "device" not in s:
        return [f"The {s['limb']} under the {s['controller']} starts a limit cycle at "
                f"co-contraction {_v(s['onset_sim'])} in simulation; the linearised sampled "
                f"loop predicts {_v(s['onset_theory'])} (difference "
                f"{_v(s['onset_difference'])})."]
    d = s["device"]
    df = s.get("onset_df")
    return [*verdict,
            f"On the {d['device']} device (started {_v(d['initial_offset_rad'], 'rad')} off), "
            f"the {s['limb']} under the {s['controller']} starts a limit cycle at "
            f"co-contraction {_v(s['onset_sim'])} in simulation. The ideal device's linearised "
            f"sampled loop predicts {_v(s['onset_theory'])} (MuJoCo's linearisation) and "
            f"{_v(s.get('onset_independent'))} (the independent model); the describing "
            f"functions of this device predict "
            f"{_v(df) if df is not None else 'no onset'} from the same start."]


#: run of ``testbed paper`` -> its section of ``results.md``
#: (:data:`experiments.document.Section`)
SECTIONS = {
    "onset": (
        "Onset of a limit cycle on the PHANToM",
        "At what co-contraction does the PHANToM holding a splinted wrist under a virtual "
        "spring start a limit cycle, simulated and predicted?", onset_account, "onset.png"),
}
