"""The df-accuracy experiment's section of ``results.md`` (:mod:`experiments.document`): the
question, the discussion written from the run's ``summary.json``, and the figure."""

from __future__ import annotations

__all__ = ["SECTIONS", "df_accuracy_account"]


def _co(value) -> str:
    return "none" if value is None else f"{value:+.3f}"


def df_accuracy_account(s: dict, runs: dict) -> list[str]:
    d = s["distribution"]
    lines = []
    if d["count"]:
        lines.append(
            f"Over {d['scenarios']} scenarios ({', '.join(s['grid']['limbs'])} x "
            f"{', '.join(s['grid']['devices'])} x two spring stiffnesses x start amplitudes "
            f"{', '.join(f'{a:g}' for a in s['grid']['offsets_rad'])} rad), {d['count']} have an "
            f"onset in both the simulation and the describing functions; their error df - sim "
            f"has median {_co(d['median'])} co-contraction, quartiles {_co(d['q1'])} and "
            f"{_co(d['q3'])}, and ranges from {_co(d['min'])} to {_co(d['max'])}"
            + (f" ({d['both_at_lowest']} of them both unstable at the lowest level, error 0)."
               if d["both_at_lowest"] else "."))
    else:
        lines.append(f"None of the {d['scenarios']} scenarios has an onset in both the "
                     "simulation and the describing functions.")
    if d["unsafe"]:
        worst = (f"; the largest error on that side is {_co(d['largest_unsafe_error'])}"
                 if d["largest_unsafe_error"] is not None else "")
        none = (f", {d['unsafe_without_df_onset']} of them with no describing-function onset "
                f"at all where the simulation has one" if d["unsafe_without_df_onset"] else "")
        lines.append(
            f"The describing functions' onset is on the unsafe side of the simulation (above "
            f"its bracket's unstable end) in {d['unsafe']} of {d['scenarios']} scenarios "
            f"({d['unsafe']} of the {d['sim_onsets']} with a simulated onset{none}){worst}: "
            f"{'; '.join(d['unsafe_labels'])}. A level the describing functions call safe is "
            "not safe there without the simulation.")
    else:
        lines.append("In no scenario is the describing functions' onset on the unsafe side of "
                     "the simulation.")
    no = d["no_onset"]
    for key, text in (("simulation", "no simulated onset (stable up to 1)"),
                      ("describing functions", "no describing-function onset"),
                      ("both", "no onset in either")):
        if no[key]:
            lines.append(f"{len(no[key])} with {text}: {'; '.join(no[key])}.")
    return lines


#: run of ``testbed paper`` -> its section of ``results.md``
#: (:data:`experiments.document.Section`)
SECTIONS = {
    "df_accuracy": (
        "How far can the describing functions' onset be trusted?",
        "Over limbs, devices, spring stiffnesses and start amplitudes, how far is the "
        "describing functions' onset from the simulated one, and on which side?",
        df_accuracy_account, "df_accuracy.png"),
}
