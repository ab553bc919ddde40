"""The seed's elbow experiment (Fig 3, Fig 4): torque ramps under stepped co-contraction.

``testbed run elbow-cocontraction`` builds the bi-muscle elbow of ``models/human_elbow`` with the
configured tendon law, eccentric reading, integrator and timestep, applies the seed's protocol
(:class:`experiments.analysis.protocols.ElbowProtocol`) and reports per co-contraction phase:

``effective_stiffness_nm_rad``
    least-squares slope of applied torque against elbow angle over the phase after ``settle_s``
    (the "gradient of the position" the seed reads off Fig 3). A dynamic stiffness, not a
    static one: without a force-length relation (``HillMuscle.force_length``, off in the
    seed's configuration) the isometric force does not depend on length and the static
    stiffness is KP at every co-contraction; the slope sees the Hill damper (behind the
    velocity filter) in series with the tendon at the ramp's frequency (1/6 Hz by default);
``peak_excursion_rad``
    largest ``|angle|`` in the phase;
``limit_cycle``
    the verdict of :func:`experiments.analysis.limit_cycle.detect_limit_cycle` on the angle and on
    each muscle's force (flexor and extensor can oscillate in phase, which the angle and the net
    torque hide), each high-passed at ``highpass_hz`` so the slow ramp response does not
    count, over the pieces of the phase between the ramp's corners (after ``settle_s``, and
    ``corner_settle_s`` after each corner, whose ringing would otherwise look like growth);
    the worst piece counts, and the phase's ``verdict`` is the worst of the channels:
    ``stable``, ``limit_cycle``, or ``diverged`` (an oscillation still growing, or a
    simulation that blew up); ``unknown`` when the phase is too short to analyse;
``linear_stability``
    eigenvalues of the continuous equations linearised at the phase's isometric equilibrium
    (angle 0, torque 0, activation at the phase's level): the physics' own answer to whether
    the phase is stable, and the largest explicit-Euler timestep that is
    (:func:`experiments.references.elbow_linear.linear_stability`).
"""

from __future__ import annotations

from pathlib import Path

from experiments.elbow_cocontraction.config import ElbowCocontractionConfig
from experiments.framework import recording
from experiments.framework.headline import Row, status_with
from experiments.scenes.elbow_protocol import ElbowRun, analyse_phases, simulate_elbow
from humanarm.catalog import MUSCLES

__all__ = ["run_elbow_cocontraction", "headline"]

def run_elbow_cocontraction(config: ElbowCocontractionConfig, folder: Path, *,
                            spawn: bool = False) -> dict:
    """Simulate, analyse, and write trace, figure and recording into ``folder``; the summary."""
    from experiments.elbow_cocontraction import figures as plots

    config = config.resolved()
    run = simulate_elbow(config, progress="elbow")
    phases = analyse_phases(config, run.trace, run.diverged_at_s)
    run.trace.save(folder / "trace.npz")
    plots.elbow_figure(run, phases, folder / "elbow.png")
    log_elbow_recording(run, folder / "recording.rrd", spawn=spawn)
    summary = {
        "status": run.status if run.diverged_at_s is not None else status_with(
            "ok", (p["verdict"] for p in phases), "phases"),
        "tendon": config.tendon,
        "eccentric": config.eccentric,
        "integrator": config.integrator,
        "timestep_s": config.timestep_s,
        "act_update": config.act_update,
        "muscle_strength_n": config.muscle_strength_n,
        "wall_time_s": run.wall_time_s,
        "phases": phases,
    }
    if run.status == "diverged":
        summary.update(diverged_at_s=run.diverged_at_s, cause=run.cause)
    return summary


def headline(summary: dict) -> list[Row]:
    """Per phase: its verdict, the effective stiffness, the peak angle and any limit cycle."""
    rows: list[Row] = [("tendon, integrator", f"{summary['tendon']}, {summary['integrator']} "
                        f"at {summary['timestep_s'] * 1e3:g} ms", "")]
    for k, p in enumerate(summary["phases"], 1):
        name = f"phase {k} (co-contraction {p['cocontraction']:g})"
        rows.append((f"{name}: verdict", p["verdict"], ""))
        rows.append((f"{name}: effective stiffness", p.get("effective_stiffness_nm_rad"),
                     "N m/rad"))
        rows.append((f"{name}: peak |angle|", p.get("peak_excursion_rad"), "rad"))
        lc = next((c for c in (p.get("limit_cycle") or {}).values()
                   if c["status"] == "limit_cycle"), None)
        if p["verdict"] == "limit_cycle" and lc is not None:
            rows.append((f"{name}: limit cycle", lc["frequency_hz"], "Hz"))
    if summary.get("diverged_at_s") is not None:
        rows.append(("simulation diverged at", summary["diverged_at_s"], "s"))
    return rows


ELBOW_GROUPS = {
    "torque": ["applied_torque", "muscle_torque"],
    "angle": ["angle"],
    "activation": ["excitation", "flexor_activation", "extensor_activation"],
    "force": ["flexor_force", "extensor_force"],
}
ELBOW_LINES = [("flexor", "flexor_origin", "flexor_insertion"),
               ("extensor", "extensor_origin", "extensor_insertion")]


def log_elbow_recording(run: ElbowRun, path: Path, *, spawn: bool = False) -> None:
    """The trace, the 3D elbow with its muscles coloured by activation, and a blueprint."""
    from experiments.framework import rerun_log

    model = run.config.model()
    rec = recording.open_recording(path, recording_name="elbow-cocontraction", spawn=spawn)
    rec.send_blueprint(rerun_log.blueprint(ELBOW_GROUPS))
    rerun_log.log_trace(rec, run.trace, groups=ELBOW_GROUPS)
    rerun_log.log_mujoco_scene(
        rec, model, run.trace.time_s, run.qpos, rate_hz=run.config.scene_rate_hz,
        lines=ELBOW_LINES,
        line_values={name: run.trace[f"{name}_activation"] for name in MUSCLES})
    rec.flush()
