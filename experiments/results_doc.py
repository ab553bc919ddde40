"""``results.md``: the results of a ``testbed paper`` run and their discussion, from its numbers.

Each section of the document is one run of :data:`experiments.paper.PAPER_RUNS`: a fixed
sentence saying what question the run answers (no numbers), the run's status, its headline
table (the study's own ``headline(summary)``), discussion sentences whose every number is
formatted from that run's ``summary.json``, and its figure. A run whose status is not ``ok``
is reported as such, without numbers; a phase or point that diverged is written as
``diverged``, never as a value.

:func:`render_results` builds the text from the paper's ``summary.json``;
:func:`write_results` writes it into the run folder, :func:`write_docs` into a documentation
folder with the figures it links (named ``<run>.png``; nothing else written, nothing deleted).
From a finished paper folder: ``python -m experiments.results_doc RUN_FOLDER DOCS_DIR``.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

from experiments.framework.headline import Row, format_value, load_summary
from experiments.framework.outpath import add_to_manifest
from experiments.registry import get_experiment
from experiments.results_adaptive import adaptive_account
from experiments.results_direction import pole_direction_account
from experiments.results_seed import (
    direction_account,
    noise_account,
    seed_map_account,
    value_text,
)

__all__ = ["SECTIONS", "Section", "render_results", "write_results", "write_docs"]


_v = value_text


def _phase_value(phase: dict, key: str, unit: str) -> str:
    """A phase's number, or ``diverged`` when the phase diverged."""
    return "diverged" if phase.get("verdict") == "diverged" else _v(phase.get(key), unit)


def _elbow(s: dict, runs: dict) -> list[str]:
    phases = s["phases"]
    parts = [f"{_phase_value(p, 'effective_stiffness_nm_rad', 'N m/rad')} at co-contraction "
             f"{p['cocontraction']:g}" + ("" if p["verdict"] == "diverged" else
                                          f" ({p['verdict'].replace('_', ' ')})")
             for p in phases]
    lines = [f"The ramp's slope (a dynamic stiffness, at the ramp's frequency) is "
             f"{'; '.join(parts)}. The model has no force-length relation, so its static "
             "stiffness is the passive joint's at every co-contraction; the slope sees the Hill "
             "damper, behind the velocity filter, in series with the tendon."]
    lines.append("Peak excursion: " + "; ".join(
        f"{_phase_value(p, 'peak_excursion_rad', 'rad')} at co-contraction "
        f"{p['cocontraction']:g}" for p in phases) + ".")
    other = runs.get("fig3_linear")
    if s.get("tendon") == "quartic" and other and other.get("status") == "ok":
        lines.append("Against the linear tendon (Fig 3): " + "; ".join(
            f"{_phase_value(q, 'effective_stiffness_nm_rad', 'N m/rad')} (quartic) against "
            f"{_phase_value(lp, 'effective_stiffness_nm_rad', 'N m/rad')} (linear) at "
            f"co-contraction {q['cocontraction']:g}"
            for q, lp in zip(phases, other["phases"], strict=False)) + ".")
    return lines


def _euler(s: dict, runs: dict) -> list[str]:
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


def _integrator(s: dict, runs: dict) -> list[str]:
    return [f"{s['matching_reference']} of {s['runs']} runs give the reference's verdicts. "
            "The study's own answer, per tendon and method:", "",
            *[f"    {line}" for line in s.get("answer", [])]]


def _sysid(s: dict, runs: dict) -> list[str]:
    shift = s.get("second_pole_shift") or {}
    truth = shift.get("truth") or {}
    if not truth:
        return []
    lines = [f"From co-contraction {shift['from_cocontraction']:g} to "
             f"{shift['to_cocontraction']:g} the truth's second pole (MuJoCo's linearisation) "
             f"moves by {_v(truth['modulus_change_1_s'], '1/s')} in modulus."]
    for w in shift.get("windows", []):
        if w.get("modulus_change_1_s") is None:  # no fit at one end (or both)
            ends = [f"co-contraction {shift[k]:g}" for k, m in
                    (("from_cocontraction", "modulus_from"), ("to_cocontraction", "modulus_to"))
                    if w.get(m) is None]
            lines.append(f"Fitted over the {w['window_s']:g} s window, the ARX model has no "
                         f"second pole at {' and '.join(ends)} (no fit), so no move to compare.")
            continue
        agree = "the same direction as" if w.get("same_direction_as_truth") else \
            "the opposite direction to"
        lines.append(f"Fitted over the {w['window_s']:g} s window, the ARX model's second pole "
                     f"moves by {_v(w['modulus_change_1_s'], '1/s')} ({agree} the truth).")
    return lines + direction_account(s, runs)


def _wall(s: dict, runs: dict) -> list[str]:
    lines = [f"The simulated onset stiffness is {_v(s['k_crit_sim'], 'N/m')} against the exact "
             f"sampled-data theory's {_v(s['k_crit_theory'], 'N/m')} (ratio "
             f"{_v(s['ratio'])}); onset frequency {_v(s['frequency_sim_hz'], 'Hz')} simulated, "
             f"{_v(s['frequency_theory_hz'], 'Hz')} in theory."]
    bounds = s.get("bounds") or {}
    if bounds.get("passivity_n_m") is not None:
        lines.append(f"The Colgate-Schenkel passivity bound is "
                     f"{_v(bounds['passivity_n_m'], 'N/m')}.")
    points = [p for p in (s.get("sweep") or {}).get("points", [])
              if p.get("k_crit_sim") is not None]
    if len(points) >= 3:
        peak = max(points, key=lambda p: p["k_crit_sim"])
        first, last = points[0], points[-1]
        lines.append(
            f"Behind the pad, stiffening the limb from {_v(first['limb_stiffness_n_m'], 'N/m')}"
            f" to {_v(peak['limb_stiffness_n_m'], 'N/m')} moves the simulated critical wall "
            f"stiffness from {_v(first['k_crit_sim'], 'N/m')} to "
            f"{_v(peak['k_crit_sim'], 'N/m')}; at {_v(last['limb_stiffness_n_m'], 'N/m')} it "
            f"is {_v(last['k_crit_sim'], 'N/m')}.")
        if peak is not first and last["k_crit_sim"] < peak["k_crit_sim"]:
            lines.append("The rise then fall is how co-contraction can push an interface into "
                         "a limit cycle: once the limb is much stiffer than the pad it acts as "
                         "ground and its damping is hidden behind the pad, so a wall tuned "
                         "stable against the relaxed limb can buzz when the limb stiffens.")
    return lines


def _map(s: dict, runs: dict) -> list[str]:
    a, c = s["agreement"], s["counts"]
    lines = [f"{a['points'] - a['disagree']} of {a['points']} points agree with the linear "
             f"theory ({a['near_boundary']} of them within {a['boundary_margin'] * 100:g} % "
             f"of a critical value); {c['stable']} stable, {c['limit_cycle']} in a sustained limit "
             f"cycle, {c['diverged']} growing when the run ended."]
    for p in a.get("disagreeing_points", []):
        lines.append(f"Disagreeing: {s['x_param']} {_v(p['x'])}, {s['y_param']} {_v(p['y'])} "
                     f"({p['status'].replace('_', ' ')}, stiffness over critical "
                     f"{_v(p.get('stiffness_over_critical'))}).")
    return lines


def _onset(s: dict, runs: dict) -> list[str]:
    if s.get("onset_sim") is None:
        return [f"No onset: {s.get('reason') or 'none found in the sweep'}."]
    if "device" not in s:
        return [f"The {s['limb']} under the {s['controller']} starts a limit cycle at "
                f"co-contraction {_v(s['onset_sim'])} in simulation; the linearised sampled "
                f"loop predicts {_v(s['onset_theory'])} (difference "
                f"{_v(s['onset_difference'])})."]
    d = s["device"]
    df = s.get("onset_df")
    return [f"On the {d['device']} device (started {_v(d['initial_offset_rad'], 'rad')} off), "
            f"the {s['limb']} under the {s['controller']} starts a limit cycle at "
            f"co-contraction {_v(s['onset_sim'])} in simulation. The ideal device's linearised "
            f"sampled loop predicts {_v(s['onset_theory'])} (MuJoCo's linearisation) and "
            f"{_v(s.get('onset_independent'))} (the independent model); the describing "
            f"functions of this device predict "
            f"{_v(df) if df is not None else 'no onset'} from the same start."]


#: What a section of ``results.md`` is: its title, the question (fixed prose, no numbers),
#: the function writing its discussion from ``(summary, all runs)`` and its figure's name.
Section = tuple[str, str, Callable[[dict, dict], list[str]], str]

SECTIONS: dict[str, Section] = {
    "fig3_linear": (
        "The elbow with a linear tendon (the seed's Fig 3)",
        "How much does co-contraction stiffen the seed's bi-muscle elbow with a linear series "
        "tendon, integrated by RK4 at a converged step?", _elbow, "elbow.png"),
    "fig4_quartic": (
        "The elbow with a quartic tendon (the seed's Fig 4)",
        "Does the quartic tendon stiffen the elbow more than the linear one, as the seed "
        "suspected, and is the co-contracted elbow still stable?", _elbow, "elbow.png"),
    "fig3_linear_euler_10ms": (
        "Fig 3 with explicit Euler at 10 ms: the integrator's limit cycle",
        "Is the seed's high-frequency limit cycle physics or the integrator? The same run "
        "with the seed's likely integrator and step.", _euler, "elbow.png"),
    "seed_map": (
        "Where the seed's statements about Fig 3 and Fig 4 hold: the seed map",
        "Over muscle strength F_max, the quartic tendon's k, the velocity filter's cut-off and "
        "the step, where does each of the seed's four statements about its elbow hold (Fig 3's "
        "high-frequency cycle at full co-contraction under explicit Euler, Fig 4's suppression "
        "of it by the quartic tendon, \"a small amount\" of stiffening, a clean RK4), does any "
        "parameter set hold all four, and which behaviour of the runs above belongs to the "
        "muscle, the tendon, the velocity filter and the integrator?", seed_map_account,
        "seed_map.png"),
    "integrator_study": (
        "Integrators and timesteps against the scipy reference",
        "Which MuJoCo integrator and timestep reproduces the reference solution (solve_ivp at "
        "tight tolerance) of the elbow's equations, for each tendon?", _integrator,
        "integrator_study.png"),
    "fig1_wrist": (
        "In-situ identification of the wrist through the PHANToM (the seed's Fig 1)",
        "Do the ARX poles identified through the device move with co-contraction the way the "
        "truth (MuJoCo's linearisation of the same scene) does?", _sysid, "pole_map.png"),
    "fig1_wrist_overdamped": (
        "Fig 1's direction: the wrist with an overdamped joint (outside the published range)",
        "The seed saw co-contraction move the second pole toward the origin on the real axis, "
        "which an underdamped wrist cannot show: does the same identification of a wrist with "
        "more passive damping move its poles the seed's way?", _sysid, "pole_map.png"),
    "pole_direction": (
        "Fig 1's direction over the passive damping, against the published range",
        "Over the passive damping BP of the splinted wrist and finger, which way does "
        "co-contraction move the dominant poles, at which BP does the relaxed pair become "
        "critically damped and the direction turn to the seed's, and on which side of the "
        "published wrist data does the seed's observation lie?", pole_direction_account,
        "pole_direction.png"),
    "fig1_finger": (
        "In-situ identification of the index finger (the seed's Regions 2 and 3)",
        "The same identification for the finger at three perturbation magnitudes.", _sysid,
        "pole_map.png"),
    "arx_noise_study": (
        "Identification under angle noise: which estimator is not biased",
        "How far does white angle noise bias the identified poles of a known joint, for least "
        "squares (ls, the seed's), instrumental variables (iv) and output error (oe), in the "
        "seed's 0.1 s and a 1 s window?", noise_account, "noise_study.png"),
    "virtual_wall": (
        "A virtual wall on a 1-DOF device: when does it start to buzz?",
        "At what wall stiffness does a sampled-data wall holding a limb through a pad start a "
        "sustained oscillation, against the exact theory, and how does that depend on the "
        "limb's stiffness?", _wall, "virtual_wall.png"),
    "stability_map": (
        "Stability map on the PHANToM",
        "Over the wrist's co-contraction and the virtual spring's stiffness, where does the "
        "PHANToM's servo loop buzz, simulated point by point and against the linearised "
        "sampled loop?", _map, "stability_map.png"),
    "stability_map_1dof": (
        "Stability map of the 1-DOF wall",
        "Over the limb's stiffness and the wall's stiffness behind a pad, where does the 1-DOF "
        "wall buzz, simulated and in theory?", _map, "stability_map.png"),
    "onset": (
        "Onset of a limit cycle on the PHANToM",
        "At what co-contraction does the PHANToM holding a splinted wrist under a virtual "
        "spring start a limit cycle, simulated and predicted?", _onset, "onset.png"),
    "adaptive_finger": (
        "Keeping the wall stable as the finger co-contracts: four strategies",
        "While the person's co-contraction ramps from relaxed to maximal and back under a "
        "virtual wall, which strategy (fixed gains, the passivity observer/controller, an "
        "energy tank, the wall scheduled on an online estimate) stays out of a limit cycle, "
        "and how much of the stable stiffness does each still render?", adaptive_account,
        "adaptive_compliance.png"),
    "adaptive_wrist": (
        "Keeping the wall stable as the wrist co-contracts",
        "The same comparison on the wrist, whose boundary lies below the task's stiffness at "
        "every level.", adaptive_account, "adaptive_compliance.png"),
    "adaptive_finger_target": (
        "Following a slowly moving target while the finger co-contracts",
        "The same comparison with the wall's surface moving slowly: which strategy keeps the "
        "limb following it without a limit cycle?", adaptive_account,
        "adaptive_compliance.png"),
    "adaptive_finger_realistic": (
        "The finger's comparison on the realistic device",
        "Do the strategies keep their verdicts with the PHANToM's joint friction and "
        "4096-count encoders, and does the online estimate still work?", adaptive_account,
        "adaptive_compliance.png"),
    "adaptive_wrist_realistic": (
        "The wrist's comparison on the realistic device",
        "The same on the wrist.", adaptive_account, "adaptive_compliance.png"),
}


def _cell(text) -> str:
    """A markdown table cell: a ``|`` in the text (``peak |angle|``) would end the cell."""
    return str(text).replace("|", "\\|")


def _table(rows: list[Row]) -> list[str]:
    out = ["| quantity | value | unit |", "|---|---|---|"]
    out += [f"| {_cell(q)} | {_cell(format_value(v))} | {_cell(u)} |" for q, v, u in rows]
    return out


def render_results(paper: dict, figure: Callable[[str, str], str | None]) -> str:
    """The markdown of ``results.md`` for the paper summary ``paper`` (``{"status", "runs"}``).

    ``figure(sub, name)`` gives the relative path of run ``sub``'s figure ``name`` as the
    document should link it, or ``None`` when there is none.
    """
    runs = paper.get("runs", {})
    lines = ["# Results", "",
             "Written by `testbed paper` from its run folder's `summary.json`: every number "
             "below is the run's own. The paper's status: "
             f"**{paper.get('status', 'unknown')}**.", ""]
    for sub, (title, question, discuss, fig) in SECTIONS.items():
        lines += [f"## {title}", "", question, ""]
        summary = runs.get(sub)
        if summary is None:
            lines += [f"Run `{sub}`: **not run** (absent from this paper's summary).", ""]
            continue
        status = summary.get("status", "unknown")
        lines += [f"Run `{sub}` (`testbed run {summary['experiment']}"
                  + "".join(f" --set {s}" for s in summary.get("set", [])) + f"`): status "
                  f"**{status}**.", ""]
        if not str(status).startswith("ok"):
            lines += [f"The run {status.replace('_', ' ')}; it has no results to report.", ""]
            continue
        lines += [*_table(get_experiment(summary["experiment"]).headline(summary)), ""]
        text = discuss(summary, runs)
        if text:
            lines += [*text, ""]
        path = figure(sub, fig)
        if path is not None:
            lines += [f"![{title}]({path})", ""]
    return "\n".join(lines)


def _in_run(folder: Path) -> Callable[[str, str], str | None]:
    """The figure links of ``results.md`` inside the run folder: ``<run>/<figure>``."""
    return lambda sub, name: f"{sub}/{name}" if (folder / sub / name).is_file() else None


def write_results(folder: Path) -> Path:
    """Write ``results.md`` into the paper run folder ``folder`` (beside its summary.json)."""
    folder = Path(folder)
    path = folder / "results.md"
    path.write_text(render_results(load_summary(folder), _in_run(folder)) + "\n")
    add_to_manifest(folder, [path])  # the testbed's: a later run into folder replaces it
    return path


def write_docs(folder: Path, docs: Path) -> list[Path]:
    """Write ``results.md`` of the paper run folder ``folder`` into ``docs`` with the figures
    it links, each as ``docs/<run>.png``; only those files are written (over earlier copies),
    nothing is deleted. Returns the files written."""
    folder, docs = Path(folder), Path(docs)
    in_run = _in_run(folder)
    docs.mkdir(parents=True, exist_ok=True)
    written = []
    for sub, (_, _, _, name) in SECTIONS.items():
        if in_run(sub, name) is not None:
            shutil.copyfile(folder / sub / name, docs / f"{sub}.png")
            written.append(docs / f"{sub}.png")
    text = render_results(load_summary(folder),
                          lambda sub, name: f"{sub}.png" if in_run(sub, name) else None)
    (docs / "results.md").write_text(text + "\n")
    return [*written, docs / "results.md"]


if __name__ == "__main__":  # pragma: no cover - a thin route to write_docs
    import sys

    if len(sys.argv) != 3:
        sys.exit("usage: python -m experiments.results_doc PAPER_RUN_FOLDER DOCS_DIR")
    for path in write_docs(Path(sys.argv[1]), Path(sys.argv[2])):
        print(path)
