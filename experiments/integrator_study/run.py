"""Is the seed's high-co-contraction limit cycle physics or an integrator artefact?

For each tendon law, the seed's elbow protocol is run in MuJoCo with each method (integrator and
act update) at each timestep and compared with the reference solution of
:mod:`experiments.references.elbow` (``solve_ivp`` at rtol 1e-10). Methods:

``euler``, ``implicitfast``
    MuJoCo's integrator; user act states advanced by explicit Euler (``act += h act_dot``).
``euler-exact``, ``implicitfast-exact``
    the same, with the muscle's act states advanced by their exact zero-order-hold solution
    (:func:`humanarm.muscle.muscle_act_exact`).
``rk4``
    MuJoCo's fourth-order Runge-Kutta, which integrates act with the rest of the state.

Per run: the largest angle error against the reference (over the whole run, or up to a
divergence), and the per-phase verdicts of the limit-cycle detector; the reference gets the same
analysis. A method has *converged* at timestep ``h`` when at ``h`` and at every smaller timestep
studied its angle error is below ``converged_error_rad`` and its verdicts equal the reference's.

The runs are independent jobs of a sweep (:mod:`experiments.framework.sweep`): in parallel with
``workers > 1``, and resumable: run through ``testbed run integrator-study --out DIR``, each
finished run is checkpointed in ``.DIR.partial`` beside ``DIR``, an interrupted study started
again with the same ``--out`` and parameters loads those instead of repeating them, and the store
is removed once ``DIR`` is complete. The results are deterministic: the same parameters give the
same rows, traces and summary bit for bit, serially or in parallel, resumed or not, except the
fields whose names end in ``wall_time_s`` (and so the wall column of ``table.md``) and the
recording's own ids and timestamps.
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from experiments.framework import recording
from experiments.framework.config import config_to_dict
from experiments.framework.headline import Row, status_with
from experiments.framework.runfolder import write_json
from experiments.framework.sweep import Checkpoints, checkpoint_key, run_jobs
from experiments.framework.trace import Trace
from experiments.integrator_study.config import METHODS, IntegratorStudyConfig
from experiments.references.elbow import elbow_reference
from experiments.scenes.elbow_protocol import analyse_phases, elbow_trace, simulate_elbow
from experiments.scenes.elbow_protocol_config import ElbowProtocolConfig

__all__ = ["run_integrator_study", "study_key", "study_rows", "headline"]

def _phase_verdicts(phases: list[dict]) -> list[str]:
    return [p["verdict"] for p in phases]


def _last_phase(phases: list[dict]) -> dict:
    """Verdict of the last phase with the amplitude and frequency of the channel behind it."""
    channels = phases[-1].get("limit_cycle") or {}
    lc = next((c for c in channels.values() if c["status"] == phases[-1]["verdict"]), {})
    return {"last_phase_verdict": phases[-1]["verdict"],
            "last_phase_channel": next((k for k, c in channels.items() if c is lc), None),
            "last_phase_amplitude": lc.get("amplitude"),
            "last_phase_frequency_hz": lc.get("frequency_hz")}


def _run_one(job):
    """One MuJoCo run compared with its reference: its row and angle trace (in a worker)."""
    cfg, tendon, method, h, ref_verdicts = job
    run = simulate_elbow(cfg)
    phases = analyse_phases(cfg, run.trace, run.diverged_at_s)
    t = run.trace.time_s
    err = np.abs(run.trace["angle"] - _REFERENCES[tendon](t)[:, 0])
    err = float(np.max(err)) if err.size else float("nan")
    row = {
        "tendon": tendon, "method": method, "timestep_s": h, "status": run.status,
        "diverged_at_s": run.diverged_at_s,
        "max_angle_error_rad": None if run.status == "diverged" else err,
        "phase_verdicts": _phase_verdicts(phases),
        "matches_reference": _phase_verdicts(phases) == ref_verdicts,
        "wall_time_s": run.wall_time_s,
        **_last_phase(phases),
    }
    angle = Trace(t, {"angle": run.trace["angle"]}, {"angle": "rad"},
                  {"angle": run.trace.descriptions.get("angle", "")})
    return row, angle


_REFERENCES: dict = {}


def _init_worker(references):
    _REFERENCES.update(references)


def reference_run(base: ElbowProtocolConfig, rtol: float):
    """Reference state function and its per-phase analysis on a 1 kHz grid."""
    preset, protocol = base.preset(), base.protocol()
    start = time.perf_counter()
    state = elbow_reference(preset, protocol, rtol=rtol)
    wall = time.perf_counter() - start
    t = np.linspace(0.0, protocol.duration_s, int(round(protocol.duration_s * 1e3)) + 1)
    y = state(t)
    u = protocol.excitation(t)
    rec = SimpleNamespace(time_s=t, qpos=y[:, :1], qvel=y[:, 1:2], act=y[:, 2:],
                          ctrl=np.column_stack([protocol.torque(t), u, u]))
    trace = elbow_trace(preset, rec)
    return state, analyse_phases(replace(base, sample_rate_hz=1000.0), trace), wall


def study_key(config: IntegratorStudyConfig) -> str:
    """Hash of everything the study's results depend on: its resolved parameters but
    ``workers`` (serial and parallel runs agree bit for bit) and the resolved config of each
    run, so a change of the elbow's defaults also starts the study afresh."""
    runs = [config_to_dict(config.elbow(tendon, method, h)) for tendon in config.tendons
            for method in config.methods for h in sorted(config.timesteps_s)]
    return checkpoint_key("integrator-study", config, extra={"runs": runs})


store_key = study_key  # the name every resumable study gives its key (tests/experiments)


def study_rows(config: IntegratorStudyConfig, *, progress: bool = True,
               checkpoint_dir: Path | None = None):
    """Run the study: ``(rows, reference_phases, traces)``, a row and an angle trace per
    tendon x method x timestep.

    With ``checkpoint_dir``, each run's row and trace are kept there as it finishes (a
    :class:`~experiments.framework.sweep.Checkpoints` store keyed by :func:`study_key`) and runs
    already there are loaded instead of repeated, so an interrupted study resumes. The references
    are recomputed (they are deterministic and cheap next to the runs). Rows and traces are the
    same, bit for bit, serially or in parallel, resumed or not; only ``wall_time_s`` varies.
    """
    references, ref_phases = {}, {}
    for tendon in config.tendons:
        base = config.elbow(tendon, "rk4", 1e-3)
        state, phases, wall = reference_run(base, config.reference_rtol)
        references[tendon] = state
        ref_phases[tendon] = {"phases": phases, "wall_time_s": wall}
    labels = [(tendon, method, h) for tendon in config.tendons for method in config.methods
              for h in sorted(config.timesteps_s)]
    jobs = [(config.elbow(tendon, method, h), tendon, method, h,
             _phase_verdicts(ref_phases[tendon]["phases"])) for tendon, method, h in labels]
    keys = [f"{tendon}_{method}_h{h!r}" for tendon, method, h in labels]
    # Long runs first so the pool stays busy.
    order = sorted(range(len(jobs)), key=lambda i: (METHODS[labels[i][1]][0] == "rk4",
                                                    1.0 / labels[i][2]), reverse=True)
    store = None if checkpoint_dir is None else Checkpoints(checkpoint_dir, study_key(config))
    results = run_jobs(_run_one, jobs, keys, workers=config.workers, checkpoints=store,
                       order=order, initializer=_init_worker, initargs=(references,),
                       desc="integrator study", progress=progress)
    rows = [row for row, _ in results]
    traces = {label: trace for label, (_, trace) in zip(labels, results, strict=True)}
    for tendon, state in references.items():
        duration = config.phase_duration_s * len(config.cocontraction)
        t = np.linspace(0.0, duration, int(round(duration * 1e3)) + 1)
        traces[(tendon, "reference", 0.0)] = Trace(t, {"angle": state(t)[:, 0]}, {"angle": "rad"})
    return rows, ref_phases, traces


def log_study(rec, traces: dict) -> None:
    """Every run's angle on the ``sim_time`` timeline, grouped by tendon and method."""
    from experiments.framework import rerun_log

    for (tendon, method, h), trace in traces.items():
        label = "reference" if method == "reference" else f"{method} h={h * 1e3:g} ms"
        one = Trace(trace.time_s, {label: trace["angle"]}, {label: "rad"})
        rerun_log.log_trace(rec, one, root=f"study/{tendon}",
                            groups={"reference" if method == "reference" else method: [label]})


def convergence(rows: list[dict], config: IntegratorStudyConfig) -> dict:
    """Per tendon and method, the largest timestep from which every smaller one converged."""
    out: dict = {}
    for tendon in config.tendons:
        out[tendon] = {}
        for method in config.methods:
            sel = sorted((r for r in rows if r["tendon"] == tendon and r["method"] == method),
                         key=lambda r: r["timestep_s"])
            converged = None
            for r in sel:
                ok = (r["status"] == "ok" and r["matches_reference"]
                      and r["max_angle_error_rad"] < config.converged_error_rad)
                if not ok:
                    break
                converged = r["timestep_s"]
            out[tendon][method] = converged
    return out


def answer(rows, ref_phases, conv, config) -> list[str]:
    """Plain sentences: what the reference shows, and what each method adds at coarse steps."""
    lines = []
    for tendon in config.tendons:
        ref = [p["verdict"] for p in ref_phases[tendon]["phases"]]
        levels = ", ".join(f"u={u:g}: {v.replace('_', ' ')}"
                           for u, v in zip(config.cocontraction, ref, strict=True))
        lines.append(f"{tendon} tendon, reference (solve_ivp): {levels}.")
        for method in config.methods:
            bad = [r for r in rows if r["tendon"] == tendon and r["method"] == method
                   and not r["matches_reference"]]
            c = conv[tendon][method]
            conv_text = (f"converged for h <= {c * 1e3:g} ms" if c else
                         "not converged at any timestep studied")
            if bad:
                spurious = ", ".join(
                    f"{r['timestep_s'] * 1e3:g} ms: {'/'.join(r['phase_verdicts'])}"
                    for r in sorted(bad, key=lambda r: r["timestep_s"]))
                lines.append(f"  {method}: {conv_text}; differs from the reference at "
                             f"{spurious}.")
            else:
                lines.append(f"  {method}: {conv_text}; same verdicts as the reference at "
                             "every timestep.")
    return lines


def _table(rows: list[dict]) -> str:
    head = ("| tendon | method | h [ms] | status | max angle error [rad] | verdicts per phase | "
            "last phase: channel, amplitude, frequency [Hz] | wall [s] |")
    lines = [head, "|" + "---|" * 8]
    for r in rows:
        err = r["max_angle_error_rad"]
        amp, freq = r["last_phase_amplitude"], r["last_phase_frequency_hz"]
        lines.append(
            f"| {r['tendon']} | {r['method']} | {r['timestep_s'] * 1e3:g} | {r['status']} | "
            f"{'-' if err is None else f'{err:.2e}'} | {' / '.join(r['phase_verdicts'])} | "
            f"{r['last_phase_channel'] or '-'}, {'-' if amp is None else f'{amp:.2e}'}, "
            f"{'-' if freq is None else f'{freq:.1f}'} | {r['wall_time_s']:.2f} |")
    return "\n".join(lines) + "\n"


def run_integrator_study(config: IntegratorStudyConfig, folder: Path, *,
                         spawn: bool = False, checkpoint_dir: Path | None = None) -> dict:
    """Run the study into ``folder``: ``table.md``, ``rows.json``, ``integrator_study.png``.

    ``checkpoint_dir`` is the store that makes the study resumable (:func:`study_rows`);
    :func:`experiments.framework.session.run_experiment` passes the one beside the final run folder
    and removes it once that folder is in place.
    """
    from experiments.framework import rerun_log
    from experiments.integrator_study import figures as plots

    rows, ref_phases, traces = study_rows(config, checkpoint_dir=checkpoint_dir)
    conv = convergence(rows, config)
    lines = answer(rows, ref_phases, conv, config)
    (folder / "table.md").write_text(_table(rows))
    write_json(folder / "rows.json", rows)
    plots.integrator_study_figure(rows, folder / "integrator_study.png")
    (folder / "answer.txt").write_text("\n".join(lines) + "\n")
    rec = recording.open_recording(folder / "recording.rrd", recording_name="integrator-study",
                                   spawn=spawn)
    rec.send_blueprint(rerun_log.blueprint(
        {f"{t}": None for t in config.tendons}, scene_root=None, trace_root="study"))
    log_study(rec, traces)
    rec.flush()
    return {
        "status": status_with("ok", (r["status"] for r in rows), "runs"),
        "reference": {t: {"verdicts": [p["verdict"] for p in v["phases"]],
                          "wall_time_s": v["wall_time_s"]} for t, v in ref_phases.items()},
        "converged_timestep_s": conv,
        "answer": lines,
        "runs": len(rows),
        "matching_reference": sum(bool(r["matches_reference"]) for r in rows),
    }


def headline(summary: dict) -> list[Row]:
    """The reference's verdicts and each method's converged timestep, per tendon."""
    rows: list[Row] = [("runs matching the reference's verdicts",
                        f"{summary['matching_reference']} of {summary['runs']}", "")]
    for tendon, ref in summary["reference"].items():
        rows.append((f"{tendon}: reference verdicts (solve_ivp)", ", ".join(ref["verdicts"]),
                     ""))
        for method, h in summary["converged_timestep_s"][tendon].items():
            rows.append((f"{tendon}: {method} converged from", None if h is None else h * 1e3,
                         "ms"))
    return rows
