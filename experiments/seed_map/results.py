"""The seed map's account of the seed's Fig 3 and Fig 4 in ``results.md``, from the runs' numbers.

:mod:`experiments.document` writes one section per run of ``testbed paper``; the functions
here and in :mod:`experiments.sysid.results` and :mod:`experiments.arx_noise_study.results`
write the discussion of three of them, each as ``discuss(summary, runs) -> lines``:

:func:`seed_map_account`
    the seed map (``testbed run seed-map``): where each of the seed's four statements about its
    elbow holds over ``F_max`` x quartic ``k`` x filter cut-off x step, whether any parameter
    set holds all four, and which behaviour of the paper's Fig 3, Fig 4 and Euler runs belongs
    to the muscle's strength, the tendon, the velocity filter or the integrator;
:func:`experiments.sysid.results.direction_account`
    Fig 1's direction: which way co-contraction moves the truth's dominant poles, the limb's
    damping ratio, and whether that is the seed's side; with two wrist runs of different
    damping, on which side the seed's observation lies;
:func:`experiments.arx_noise_study.results.noise_account`
    the ARX noise study: each estimator's median pole error at the reference condition against
    the target, and up to which noise each stays within it per window.

Every number is read from a summary (or is arithmetic on its numbers, such as a ratio), and
every sentence that states a result (``no parameter set holds all four``) is chosen by the
numbers, so the text stays true when the data change. The statements' names and the seed's
words are fixed prose.
"""

from __future__ import annotations

import math

from experiments.framework.headline import format_value, value_text
from experiments.seed_map.results_trajectory import (
    sample_point,
    sweep_account,
    trajectory_account,
)

__all__ = ["SECTIONS", "STATEMENT_NAMES", "seed_map_account"]

#: The seed map's statements (:data:`experiments.seed_map.run.STATEMENTS`) in prose.
STATEMENT_NAMES = {
    "fig3_cycle": "Fig 3's Euler cycle at full co-contraction only",
    "fig4_suppressed": "Fig 4's suppression of it by the quartic tendon",
    "small_stiffening": "\"a small amount\" of stiffening",
    "rk4_clean": "a clean RK4",
}


def _spans(intervals: list, unit: str, scale: float = 1.0) -> str:
    """``[[lo, hi], ...]`` as ``lo-hi unit`` joined by ``and``; ``nowhere`` when empty."""
    if not intervals:
        return "nowhere"
    parts = [format_value(lo * scale) if lo == hi else
             f"{format_value(lo * scale)}-{format_value(hi * scale)}" for lo, hi in intervals]
    return " and ".join(parts) + (f" {unit}" if unit else "")


def _same(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-6)


def _at(sample: dict, conf: dict) -> bool:
    return all(_same(sample[key], conf[key]) for key in
               ("muscle_strength_n", "quartic_tendon_k", "filter_cutoff_rad_s"))


_AXES = (("muscle_strength_n", "F_max", "N"), ("quartic_tendon_k", "k", "N/m^4"),
         ("filter_cutoff_rad_s", "the filter's cut-off", "rad/s"))


def _one_change(sample: dict, conf: dict) -> tuple[str, str, str] | None:
    """The one axis on which ``sample`` differs from ``conf`` (key, name, unit), else None."""
    diff = [axis for axis in _AXES if not _same(sample[axis[0]], conf[axis[0]])]
    return diff[0] if len(diff) == 1 else None


def _grows(rate: float) -> str:
    return "growing" if rate > 0 else "decaying"


def _verdicts(values) -> str:
    return " / ".join(str(v).replace("_", " ") for v in values)


def _regions_table(r: dict) -> list[str]:
    head = ["| cut-off [rad/s] | " + " | ".join(
        f"{STATEMENT_NAMES[s]}: F_max [N]" for s in STATEMENT_NAMES) +
        " | Fig 4's suppression: k [N/m^4] | all four: points |",
        "|---|" + "---|" * (len(STATEMENT_NAMES) + 2)]
    rows = [f"| {format_value(c['filter_cutoff_rad_s'])} | " + " | ".join(
        _spans(c[s]["strengths_n"], "") for s in STATEMENT_NAMES) +
        f" | {_spans(c['fig4_suppressed']['quartic_k'], '')} | {c['all']['points']} |"
        for c in r["by_cutoff"]]
    return head + rows


def _steps_table(r: dict) -> list[str]:
    cuts = r["filter_cutoffs_rad_s"]
    head = ["| step [ms] | " + " | ".join(
        f"Fig 3's cycle at {format_value(c)} rad/s: F_max [N]" for c in cuts)
        + " | all four, every cut-off: points |", "|---|" + "---|" * (len(cuts) + 1)]
    rows = [f"| {format_value(s['timestep_s'] * 1e3)} | " + " | ".join(
        _spans(c["fig3_cycle_strengths_n"], "") for c in s["cutoffs"]) +
        f" | {sum(c['all_points'] for c in s['cutoffs'])} |" for s in r["by_step"]]
    return head + rows


def _cutoff_entry(r: dict, cutoff: float) -> dict | None:
    return next((c for c in r["by_cutoff"] if _same(c["filter_cutoff_rad_s"], cutoff)), None)


def _verdict_of_all(s: dict, r: dict, paper: dict) -> list[str]:
    """Whether a set holds all four, and why not at the paper's cut-off."""
    counts, n = s["holds_at_points"], s["grid_points"]
    chosen = s.get("chosen_default")
    out = []
    if chosen is None:
        out.append("**No parameter set of the grid holds all four statements** "
                   f"({counts['all']} of {n} points).")
    else:
        cuts = [c["filter_cutoff_rad_s"] for c in r["by_cutoff"] if c["all"]["points"]]
        out.append(f"All four statements hold together at {counts['all']} of {n} points, at "
                   f"cut-off{'s' if len(cuts) > 1 else ''} "
                   f"{', '.join(format_value(c) for c in cuts)} rad/s only. The map's choice "
                   f"among them: F_max {value_text(chosen['muscle_strength_n'], 'N')}, k "
                   f"{value_text(chosen['quartic_tendon_k'], 'N/m^4')}, cut-off "
                   f"{value_text(chosen['filter_cutoff_rad_s'], 'rad/s')}.")
    here = _cutoff_entry(r, paper["filter_cutoff_rad_s"])
    if here is not None and here["all"]["points"] == 0:
        pairs = "; ".join(
            f"{STATEMENT_NAMES[a]} needs F_max {_spans(here[a]['strengths_n'], 'N')}, "
            f"{STATEMENT_NAMES[b]} {_spans(here[b]['strengths_n'], 'N')}"
            for a, b in here["never_together"])
        out.append(f"At the seed's cut-off of {value_text(here['filter_cutoff_rad_s'], 'rad/s')}"
                   " no point holds all four"
                   + (f": these pairs hold together nowhere: {pairs}." if pairs else
                      ", though every pair of statements holds together somewhere."))
    return out


def _muscle(s: dict, r: dict, paper: dict, runs: dict) -> list[str]:
    """The stiffening the ramp sees, against F_max."""
    ic = next((i for i, c in enumerate(r["filter_cutoffs_rad_s"])
               if _same(c, paper["filter_cutoff_rad_s"])), 0)
    st, f = r["stiffening"][ic], r["strengths_n"]
    i_paper = min(range(len(f)), key=lambda i: abs(math.log(f[i] / paper["muscle_strength_n"])))
    small = [[x, x] for x, ratio in zip(f, st["half"], strict=True)
             if ratio <= r["small_stiffening_max"]]
    merged: list[list[float]] = []
    for lo, hi in small:  # consecutive grid strengths into intervals
        if merged and f.index(lo) == f.index(merged[-1][1]) + 1:
            merged[-1][1] = hi
        else:
            merged.append([lo, hi])
    shown = sorted({0, i_paper, len(f) - 1})  # the weakest, the paper's and the strongest
    trend = ("grows with F_max" if st["half"][-1] > st["half"][0] else
             "does not grow with F_max")
    line = (f"**Muscle strength.** The linear tendon's stiffening K(0.5)/K(0) (the ramp's "
            f"slope, at {value_text(st['filter_cutoff_rad_s'], 'rad/s')}) {trend}: "
            + ", ".join(f"{value_text(st['half'][i])} at {value_text(f[i], 'N')}"
                        for i in shown)
            + " (K(1)/K(0) " + ", ".join(value_text(st["full"][i]) for i in shown)
            + "). \"A small amount\" (at most "
            f"{value_text(r['small_stiffening_max'])}) holds for F_max "
            f"{_spans(merged, 'N')}.")
    fig3 = runs.get("fig3_linear")
    if fig3 and str(fig3.get("status", "")).startswith("ok"):
        k = [p.get("effective_stiffness_nm_rad") for p in fig3["phases"]]
        if None not in k[:2] and all(p["verdict"] != "diverged" for p in fig3["phases"][:2]):
            at = (f" at {value_text(fig3['muscle_strength_n'], 'N')}"
                  if "muscle_strength_n" in fig3 else "")
            line += f" The paper's Fig 3 run{at} measures {value_text(k[1] / k[0])} by simulation."
    return [line]


def _tendon_filter(s: dict, paper: dict, r: dict, runs: dict) -> list[str]:
    """The quartic tendon's growth at the paper's configuration and what removes it."""
    base = next((x for x in s["samples"] if _at(x, paper)), None)
    if base is None:
        return []
    q, lin = base["theory"]["quartic"], base["theory"]["linear"]
    rate = q["max_real_1_s"][-1]
    lines = [f"**Tendon and velocity filter.** At the paper's configuration (F_max "
             f"{value_text(paper['muscle_strength_n'], 'N')}, quartic k "
             f"{value_text(paper['quartic_tendon_k'], 'N/m^4')}, cut-off "
             f"{value_text(paper['filter_cutoff_rad_s'], 'rad/s')}) the quartic tendon's "
             f"linearisation at full co-contraction has its largest real part at "
             f"{value_text(rate, '1/s')} ({_grows(rate)}); the linear tendon's at "
             f"{value_text(lin['max_real_1_s'][-1], '1/s')}."]
    fig4 = runs.get("fig4_quartic")
    if fig4 and "phases" in fig4:
        ls = fig4["phases"][-1].get("linear_stability") or {}
        lines[-1] += (f" The paper's Fig 4 run (RK4 at "
                      f"{value_text(fig4['timestep_s'] * 1e3, 'ms')}): "
                      f"{_verdicts(p['verdict'] for p in fig4['phases'])} at co-contraction "
                      + " / ".join(format_value(p["cocontraction"]) for p in fig4["phases"])
                      + (f"; its own linearisation at co-contraction "
                         f"{format_value(fig4['phases'][-1]['cocontraction'])} grows at "
                         f"{value_text(ls['max_real_part_1_s'], '1/s')}, "
                         f"{value_text(ls.get('oscillatory_mode_hz'), 'Hz')}"
                         if ls.get("max_real_part_1_s", 0) > 0 else "") + ".")
        lines += sweep_account(base, fig4)
    removed, kept = [], []
    for x in s["samples"]:
        axis = _one_change(x, paper)
        if axis is None:
            continue
        key, name, unit = axis
        other = x["theory"]["quartic"]["max_real_1_s"][-1]
        text = f"{name} {value_text(x[key], unit)} ({value_text(other, '1/s')})"
        (removed if other < 0 else kept).append(text)
    if rate > 0 and removed:
        lines.append("Each of these alone makes it decay: " + "; ".join(removed) + "."
                     + (" These do not: " + "; ".join(kept) + "." if kept else ""))
        if any(t.startswith("the filter's cut-off") for t in removed):
            lines.append("A faster velocity filter removing it places the growth in the "
                         "filter, the seed's numerical device for the massless contractile "
                         "element, whose lag turns the Hill damper's damping negative once "
                         "the quartic tendon is stiff: the tendon exposes it, it is not the "
                         "tendon's own.")
    elif kept:
        lines.append("Single changes sampled: " + "; ".join(kept + removed) + ".")
    here = _cutoff_entry(r, paper["filter_cutoff_rad_s"])
    if here is not None:
        lines.append(f"On the grid, at F_max {value_text(r['paper_strength_grid_n'], 'N')} and "
                     f"{value_text(here['filter_cutoff_rad_s'], 'rad/s')}, the quartic tendon is"
                     f" stable at full co-contraction for k "
                     f"{_spans(here['quartic_stable_k_at_paper_strength'], 'N/m^4')}.")
    return lines


def _integrator(s: dict, paper: dict, r: dict, runs: dict) -> list[str]:
    """The Euler artefact at the seed's step, against the paper's Euler and RK4 runs."""
    h = r["seed_timestep_s"]
    here = _cutoff_entry(r, paper["filter_cutoff_rad_s"])
    where = "; ".join(
        (value_text(c["euler_artefact_above_n"], "N") if c["euler_artefact_above_n"]
         else "no mapped strength") + f" at {value_text(c['filter_cutoff_rad_s'], 'rad/s')}"
        for c in r["by_cutoff"])
    lines = [f"**Integrator.** Under explicit Euler at {value_text(h * 1e3, 'ms')} the linear "
             f"tendon's elbow at full co-contraction leaves Euler's stability region above "
             f"F_max of {where}."]
    base = next((x for x in s["samples"] if _at(x, paper)), None)
    euler = runs.get("fig3_linear_euler_10ms")
    if base is not None and euler and "phases" in euler and _same(euler["timestep_s"], h):
        pred = base["theory"]["linear"]["predicted_euler"]
        got = ["stable" if p["verdict"] == "stable" else "unstable" for p in euler["phases"]]
        lines.append(f"For the paper's Euler run the map predicts {_verdicts(pred)} at "
                     f"co-contraction " + " / ".join(format_value(p["cocontraction"])
                                                     for p in euler["phases"])
                     + f"; the run gives {_verdicts(p['verdict'] for p in euler['phases'])}"
                     + (" (as predicted)." if got == pred else " (not as predicted)."))
        rk4 = runs.get("fig3_linear")
        if rk4 and "phases" in rk4 and got == pred and "unstable" in pred and all(
                p["verdict"] == "stable" for p in rk4["phases"]):
            lines.append("The same run on RK4 is stable at every level, so the paper's "
                         "high-frequency cycle is the integrator's: explicit Euler on the "
                         "muscle's fast real mode, which co-contraction speeds up.")
    if here is not None:
        at_paper = [st["timestep_s"] for st in r["by_step"]
                    for c in st["cutoffs"] if _same(c["filter_cutoff_rad_s"],
                                                    here["filter_cutoff_rad_s"])
                    and any(lo <= r["paper_strength_grid_n"] <= hi
                            for lo, hi in c["fig3_cycle_strengths_n"])]
        lines.append(f"At F_max {value_text(r['paper_strength_grid_n'], 'N')} and "
                     f"{value_text(here['filter_cutoff_rad_s'], 'rad/s')} Fig 3's pattern (a "
                     "cycle at full co-contraction only) appears at the mapped steps of "
                     + (", ".join(format_value(x * 1e3) for x in at_paper) + " ms"
                        if at_paper else "none") + ".")
    sim = (base or {}).get("simulation", {}).get("quartic_euler")
    if sim is not None:
        lines.append(f"The seed reports Fig 4 like Fig 3; at the paper's configuration the "
                     f"quartic tendon under Euler at {value_text(h * 1e3, 'ms')} gives "
                     f"{_verdicts(sim['verdicts'])}, peak |angle| "
                     f"{value_text(sim['max_abs_angle_rad'], 'rad')}.")
    return lines


def _confirmation(s: dict) -> list[str]:
    samples = s["samples"]
    checks = [abs(c["rho_mujoco"] - c["rho_theory"]) for x in samples
              for tendon in x["mujoco_check"].values() for c in tendon]
    points = ", ".join(sample_point(x) for x in samples)
    simulated = sum(len(x.get("simulation", {})) for x in samples)
    bad = s["theory_simulation_mismatches"]
    at_eq = s.get("equilibrium_simulation_mismatches", [])
    line = (f"Checked at {len(samples)} sampled points (F_max:k:cut-off {points}): MuJoCo's "
            f"own one-step Jacobian gives the map's spectral radius at the equilibrium within "
            f"{value_text(max(checks) if checks else None)} (absolute). Of {simulated} "
            f"simulations (both tendons, Euler and RK4), {len(bad)} disagree with the verdicts "
            "predicted along the trajectory the phase follows" + (": " + "; ".join(bad)
                                                                  if bad else "")
            + f"; {len(at_eq)} disagree with the map's, linearised at the isometric "
            "equilibrium" + (": " + "; ".join(at_eq) if at_eq else "") + ".")
    return [line, *trajectory_account(samples)]


def seed_map_account(s: dict, runs: dict) -> list[str]:
    """The seed map's section: where each statement holds, and the account of Fig 3/Fig 4."""
    r, paper = s["regions"], s["paper_configuration"]
    f, k = r["strengths_n"], r["quartic_k"]
    lines = [f"Grid: {len(f)} strengths F_max {format_value(f[0])}-{value_text(f[-1], 'N')} x "
             f"{len(k)} quartic k {format_value(k[0])}-{value_text(k[-1], 'N/m^4')} x cut-offs "
             f"{', '.join(format_value(c) for c in r['filter_cutoffs_rad_s'])} rad/s "
             f"({s['grid_points']} points), explicit Euler at the seed's "
             f"{value_text(r['seed_timestep_s'] * 1e3, 'ms')} and RK4 at "
             f"{value_text(r['rk4_timestep_s'] * 1e3, 'ms')}; \"a small amount\" read as "
             f"K(0.5)/K(0) of at most {value_text(r['small_stiffening_max'])}, the quartic "
             f"tendon's \"similar\" as within a factor {value_text(r['similar_max'])} of it.",
             "", *_verdict_of_all(s, r, paper)]
    base = next((x for x in s["samples"] if _at(x, paper)), None)
    if base is not None:
        st = base["statements"]
        held = [STATEMENT_NAMES[n] for n in STATEMENT_NAMES if st[n]]
        lines.append("At the paper's configuration (its Fig 3 and Fig 4 runs) "
                     + (", ".join(held) if held else "none of them") + " hold"
                     + ("s" if len(held) == 1 else "") + "; "
                     + (", ".join(STATEMENT_NAMES[n] for n in STATEMENT_NAMES if not st[n])
                        or "none") + " do" + ("es" if sum(not st[n] for n in STATEMENT_NAMES)
                                              == 1 else "") + " not.")
    lines += ["", "Where each statement holds, per cut-off (F_max and k intervals of the grid):",
              "", *_regions_table(r), "",
              "By step (Euler and RK4 at the same step, as the seed used one):", "",
              *_steps_table(r), ""]
    for part in (_muscle(s, r, paper, runs), _tendon_filter(s, paper, r, runs),
                 _integrator(s, paper, r, runs), _confirmation(s)):
        lines += [*part, ""]
    return lines[:-1]


#: run of ``testbed paper`` -> its section of ``results.md``
#: (:data:`experiments.document.Section`)
SECTIONS = {
    "seed_map": (
        "Where the seed's statements about Fig 3 and Fig 4 hold: the seed map",
        "Over muscle strength F_max, the quartic tendon's k, the velocity filter's cut-off and "
        "the step, where does each of the seed's four statements about its elbow hold (Fig 3's "
        "high-frequency cycle at full co-contraction under explicit Euler, Fig 4's suppression "
        "of it by the quartic tendon, \"a small amount\" of stiffening, a clean RK4), does any "
        "parameter set hold all four, and which behaviour of the runs above belongs to the "
        "muscle, the tendon, the velocity filter and the integrator?", seed_map_account,
        "seed_map.png"),
}
