"""In-situ identification of a splinted limb's stiffness and damping under co-contraction.

``testbed run limb-stiffness`` takes a limb (``elbow``, ``wrist``, ``finger``), co-contraction
levels and mechanism sets, and for every pair:

1. builds the limb with exactly that set's mechanisms (:func:`humanarm.limbs.with_mechanisms`)
   and torque-balanced excitations (:func:`humanarm.limbs.cocontraction_ctrl`), and starts it
   at its rest state (:meth:`experiments.references.limb.LimbEquations.equilibrium`);
2. linearises the limb's equations there (central differences of the independent ODE of
   :mod:`experiments.references.limb`) and scales a small multisine torque (Schroeder phases,
   equal amplitudes on ``lines`` frequencies spread log-uniformly over ``band_hz``, each a
   whole number of cycles per ``period_s``) so that the predicted angle has RMS
   ``angle_rms_rad``;
3. applies it through ``applied_torque`` in MuJoCo for ``periods`` periods, drops the first
   (transient) and takes the impedance ``Z(j w) = T / th`` at the excited frequencies;
4. fits ``T = J th'' + B th' + K th`` to it by least squares (in the frequency domain, which for
   a periodic steady state is the same regression as in the time domain, without
   differentiating the angle): ``K - J w^2 = Re Z``, ``B w = Im Z``;
5. fits the same to the linearisation's impedance at the same frequencies (the check: the two
   agree when the perturbation is small and the integrator converged), and reports the
   linearisation's static stiffness ``1 / Re H(0)`` beside it: the spring left once the
   short-range stiffness has adapted and the Hill damping has relaxed.

Mechanism sets are written as ``+``-joined names: ``hill+tendon`` (the seed's: always on),
``+srs``, ``+reflex`` (stretch reflex and Golgi tendon organ), ``+stretch``, ``+gto``, and
combinations such as ``+srs+reflex``; a leading ``+`` adds to ``hill+tendon``.

Outputs: ``table.md``, ``summary.json`` (one row per set and level, the literature's ranges
and whether each set follows them), ``stiffness.png`` (K and B against co-contraction per
set) and ``recording.rrd`` (every run's torque, angle and activations, K and B per level, the
3D limb of the last run).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from experiments.framework import recording
from experiments.framework.headline import Row, status_with
from experiments.framework.trace import Trace
from experiments.limb_stiffness.config import LimbStiffnessConfig, parse_mechanisms
from experiments.references.limb import fit_impedance, frequency_response, limb_equations
from experiments.scenes.runner import simulate
from humanarm.catalog import LIMBS
from humanarm.limbs import cocontraction_ctrl, limb_ids, limb_model
from humanarm.muscle import muscle_act_layout

__all__ = ["LITERATURE", "identify_limb", "run_limb_stiffness", "stiffness_table", "headline"]

#: Published ranges the presets aim at (docs/design.md 3.2; *recollection* where marked there).
LITERATURE = {
    "wrist": {"relaxed_stiffness_nm_rad": (0.5, 1.5), "cocontracted_stiffness_nm_rad": (3.0, 20.0),
              "inertia_kg_m2": (2.5e-3, 4e-3),
              "source": "docs/design.md 3.2 (recollection): relaxed 0.5-1.5, co-contracted several "
                        "to about 20 N m/rad; passive cadaver wrists 8.6-23 N m/rad"},
    "finger": {"tip_stiffness_n_m": (255.0, 1230.0), "tip_damping_ns_m": (4.0, 7.4),
               "tip_mass_kg": (3.5e-3, 8.7e-3),
               "source": "Hajian and Howe 1997 (recollection, docs/design.md 3.2): stiffness and "
                         "damping rising about linearly with force"},
    "elbow": {"relaxed_stiffness_nm_rad": (0.5, 2.0), "cocontracted_stiffness_nm_rad": (10.0, 30.0),
              "inertia_kg_m2": (0.06, 0.08),
              "source": "Viviani 1976: 25.2 N m/rad, 8.3 N m s/rad at a 0.8 Hz resonance; Gomi "
                        "and Osu 1998, Bennett 1993: stiffness roughly proportional to "
                        "background torque"},
}

def multisine(t, freqs_hz, amplitude: float) -> np.ndarray:
    """``amplitude * sum_k cos(2 pi f_k t + phi_k)``, Schroeder phases (low crest factor)."""
    k = np.arange(1, len(freqs_hz) + 1)
    phase = -np.pi * k * (k - 1) / len(freqs_hz)
    t = np.asarray(t, float)[:, None]
    return amplitude * np.cos(2 * np.pi * np.asarray(freqs_hz)[None, :] * t + phase).sum(1)


@dataclass
class IdentificationRun:
    """One limb, one mechanism set, one co-contraction level."""

    label: str
    level: float
    row: dict
    trace: Trace | None = field(repr=False, default=None)
    qpos: np.ndarray | None = field(repr=False, default=None)
    model: mujoco.MjModel | None = field(repr=False, default=None)


def identify_limb(config: LimbStiffnessConfig, mechanisms: str, level: float) -> IdentificationRun:
    """Identify ``K, B, J`` of one set at one level in MuJoCo and from the linearisation."""
    label, extra = parse_mechanisms(mechanisms)
    limb = config.limb
    model = limb_model(limb, config.preset(extra), integrator=config.integrator,
                       timestep_s=config.timestep_s)
    ids = limb_ids(model, limb)
    info = LIMBS[limb]
    eqs = limb_equations(model, limb)
    ctrl = cocontraction_ctrl(model, level, info.muscles)
    y0 = eqs.equilibrium(ctrl)
    a_mat, b = eqs.linearise(y0, ctrl)
    eig = np.linalg.eigvals(a_mat)
    freqs = config.frequencies_hz()
    h_lin = frequency_response(a_mat, b, freqs)
    lin = fit_impedance(freqs, 1.0 / h_lin)
    h_dc = frequency_response(a_mat, b, [1e-6])[0]
    amplitude = config.angle_rms_rad / np.sqrt(np.sum(np.abs(h_lin) ** 2) / 2.0)

    h = model.opt.timestep
    n_per = int(round(config.period / h))
    nstep = n_per * config.periods
    t_mid = (np.arange(nstep) + 0.5) * h
    controls = np.zeros((nstep, model.nu))
    controls[:, ids["torque"]] = multisine(t_mid, freqs, amplitude)
    for name, u in zip(info.muscles, ctrl, strict=True):
        controls[:, ids[name]] = u
    data = mujoco.MjData(model)
    data.qpos[ids["qpos"]] = y0[0]
    data.qvel[ids["dof"]] = y0[1]
    data.act[:] = y0[2:]
    start = time.perf_counter()
    rec = simulate(model, controls, data=data)
    wall = time.perf_counter() - start
    lo, hi = model.actuator_ctrlrange[ids["torque"]]
    row = {
        "mechanisms": label, "cocontraction": level,
        "excitations": {m: float(u) for m, u in zip(info.muscles, ctrl, strict=True)},
        "muscle_force_n": dict(zip(info.muscles, map(float, eqs.forces(y0)), strict=True)),
        "rest_angle_rad": float(y0[0]),
        "torque_amplitude_nm": float(amplitude),
        "torque_peak_nm": float(np.max(np.abs(controls[:, ids["torque"]]))),
        "torque_within_ctrlrange": bool(np.all((controls[:, ids["torque"]] >= lo)
                                               & (controls[:, ids["torque"]] <= hi))),
        "linear": {**lin, "static_stiffness_nm_rad": float(1.0 / h_dc.real),
                   "max_real_eigenvalue_1_s": float(eig.real.max()),
                   "stable": bool(np.all(eig.real < 0))},
        "status": rec.status, "wall_time_s": wall,
    }
    trace = None
    if rec.status == "ok":
        keep = slice(n_per, nstep)
        angle = rec.qpos[keep, ids["qpos"]]
        torque = multisine(rec.time_s[keep], freqs, amplitude)
        bins = np.round(freqs * (config.periods - 1) * config.period).astype(int)
        z_sim = np.fft.rfft(torque)[bins] / np.fft.rfft(angle - angle.mean())[bins]
        sim = fit_impedance(freqs, z_sim)
        k_err = abs(sim["stiffness_nm_rad"] - lin["stiffness_nm_rad"]) / max(
            abs(lin["stiffness_nm_rad"]), 1e-12)
        row.update(identified=sim, angle_rms_rad=float(np.std(angle)),
                   stiffness_relative_difference=float(k_err),
                   agrees_with_linearisation=bool(k_err <= config.agreement_tolerance))
        trace = Trace(rec.time_s)
        trace.add("applied_torque", rec.ctrl[:, ids["torque"]], "N m", "perturbing torque")
        trace.add("angle", rec.qpos[:, ids["qpos"]], "rad", f"{info.joint} angle")
        for name in info.muscles:
            trace.add(f"{name}_activation", rec.act[:, muscle_act_layout(model, name)
                                                    ["activation"]], "1", f"{name} activation")
    else:
        row.update(identified=None, diverged_at_s=rec.diverged_at_s, cause=rec.cause,
                   agrees_with_linearisation=False)
    if limb == "finger":
        length2 = info.contact_m**2
        for key in ("linear", "identified"):
            fit = row.get(key)
            if fit:
                fit.update(tip_stiffness_n_m=fit["stiffness_nm_rad"] / length2,
                           tip_damping_ns_m=fit["damping_nms_rad"] / length2,
                           tip_mass_kg=fit["inertia_kg_m2"] / length2)
    return IdentificationRun(label, level, row, trace, rec.qpos, model)


def _trend(config: LimbStiffnessConfig, rows: list[dict]) -> dict:
    """Per set: is K rising with co-contraction, and are its ends in the literature's ranges?"""
    out = {}
    lit = LITERATURE[config.limb]
    for label in dict.fromkeys(r["mechanisms"] for r in rows):
        sel = sorted((r for r in rows if r["mechanisms"] == label),
                     key=lambda r: r["cocontraction"])
        fits = [r["identified"] or r["linear"] for r in sel]
        k = np.array([f["stiffness_nm_rad"] for f in fits])
        rising = bool(np.all(np.diff(k) > 0)) if k.size > 1 else False
        entry = {"stiffness_rising": rising,
                 "stiffness_ratio_top_to_relaxed": float(k[-1] / k[0]) if k[0] else None}
        if config.limb == "finger":
            tip = k / LIMBS["finger"].contact_m**2
            lo, hi = lit["tip_stiffness_n_m"]
            force = np.array([abs(r["muscle_force_n"]["flexor"]) for r in sel])
            slope, icpt = np.polyfit(force, tip, 1) if force.size > 1 else (np.nan, np.nan)
            linear_r = float(np.corrcoef(force, tip)[0, 1]) if force.size > 2 else None
            entry.update(tip_stiffness_n_m=[float(x) for x in tip],
                         within_range=bool(np.all((tip >= 0.8 * lo) & (tip <= hi))),
                         tip_stiffness_per_flexor_force_n_m_per_n=float(slope),
                         linearity_r=linear_r,
                         follows_literature=bool(rising and np.all(tip <= hi)
                                                 and tip[0] >= 0.8 * lo
                                                 and (linear_r or 0) > 0.9))
        else:
            relaxed = lit["relaxed_stiffness_nm_rad"]
            top = lit["cocontracted_stiffness_nm_rad"]
            entry.update(relaxed_in_range=bool(relaxed[0] <= k[0] <= relaxed[1]),
                         top_reaches_cocontracted=bool(k[-1] >= top[0]),
                         follows_literature=bool(rising and relaxed[0] <= k[0] <= relaxed[1]
                                                 and k[-1] >= top[0]))
        out[label] = entry
    return out


def stiffness_table(config: LimbStiffnessConfig, rows: list[dict]) -> str:
    """The markdown table of ``table.md``."""
    finger = config.limb == "finger"
    head = ["mechanisms", "co-contraction", "K [N m/rad]", "K lin", "B [N m s/rad]", "B lin",
            "J [kg m^2]", "K static lin", "fit residual", "status"]
    if finger:
        head[2:2] = ["K tip [N/m]", "B tip [N s/m]", "m tip [g]"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        sim, lin = r["identified"] or {}, r["linear"]

        def g(d, k, fmt):
            return format(d[k], fmt) if d and d.get(k) is not None else "-"
        status = r["status"] if r["status"] != "ok" else (
            "ok" if r["agrees_with_linearisation"] else "ok (differs from lin)")
        if not lin["stable"]:
            status += ", linearisation unstable"
        cells = [r["mechanisms"], f"{r['cocontraction']:g}", g(sim, "stiffness_nm_rad", ".3g"),
                 g(lin, "stiffness_nm_rad", ".3g"), g(sim, "damping_nms_rad", ".3g"),
                 g(lin, "damping_nms_rad", ".3g"), g(sim, "inertia_kg_m2", ".3g"),
                 g(lin, "static_stiffness_nm_rad", ".3g"), g(sim, "relative_residual", ".2f"),
                 status]
        if finger:
            mass = f"{sim['tip_mass_kg'] * 1e3:.2f}" if sim else "-"
            cells[2:2] = [g(sim, "tip_stiffness_n_m", ".0f"), g(sim, "tip_damping_ns_m", ".2f"),
                          mass]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def run_limb_stiffness(config: LimbStiffnessConfig, folder: Path, *, spawn: bool = False) -> dict:
    """Identify every set at every level; write table, figure and recording; the summary."""
    from experiments.limb_stiffness import figures as plots

    config = config.resolved()
    runs = [identify_limb(config, m, level) for m in config.mechanisms
            for level in config.cocontraction]
    rows = [r.row for r in runs]
    table = stiffness_table(config, rows)
    trend = _trend(config, rows)
    (folder / "table.md").write_text(
        f"# limb-stiffness: {config.limb}, band {config.band[0]:g}-{config.band[1]:g} Hz\n\n"
        + table)
    plots.limb_stiffness_figure(config, rows, LITERATURE[config.limb], folder / "stiffness.png")
    log_limb_recording(config, runs, folder / "recording.rrd", spawn=spawn)
    status = status_with("ok", (r["status"] for r in rows), "runs")
    return {"status": status, "limb": config.limb, "band_hz": list(config.band),
            "frequencies_hz": config.frequencies_hz().tolist(),
            "method": "multisine through applied_torque; least squares of "
                      "T = J th'' + B th' + K th at the excited frequencies; checked against "
                      "the same fit of the linearised equations",
            "literature": LITERATURE[config.limb], "trend": trend, "rows": rows}


def headline(summary: dict) -> list[Row]:
    """Identified K and B per mechanism set and co-contraction, and the literature check."""
    rows: list[Row] = [("limb, band", f"{summary['limb']}, {summary['band_hz'][0]:g}-"
                        f"{summary['band_hz'][1]:g} Hz", "")]
    for r in summary["rows"]:
        sim = r["identified"] or {}
        name = f"{r['mechanisms']}, co-contraction {r['cocontraction']:g}"
        rows.append((f"{name}: K", sim.get("stiffness_nm_rad"), "N m/rad"))
        rows.append((f"{name}: B", sim.get("damping_nms_rad"), "N m s/rad"))
    for label, t in summary["trend"].items():
        rows.append((f"{label}: follows the literature", t.get("follows_literature"), ""))
    return rows


def log_limb_recording(config: LimbStiffnessConfig, runs: list[IdentificationRun], path: Path,
                       *, spawn: bool = False) -> None:
    """Every run's traces, K and B against co-contraction, and the 3D limb of the last run."""
    import rerun as rr

    from experiments.framework import rerun_log

    rec = recording.open_recording(path, recording_name=f"limb-stiffness {config.limb}",
                                   spawn=spawn)
    groups = {"torque": ["applied_torque"], "angle": ["angle"],
              "activation": [f"{m}_activation" for m in LIMBS[config.limb].muscles]}
    for run in runs:
        if run.trace is not None:
            root = f"runs/{run.label.replace('+', '_')}/c{run.level:g}".replace(".", "_")
            rerun_log.log_trace(rec, run.trace, root=root, groups=groups)
    for label in dict.fromkeys(r.label for r in runs):
        sel = [r for r in runs if r.label == label and r.row["identified"]]
        if not sel:
            continue
        index = [rr.TimeColumn("cocontraction_pct",
                               sequence=[int(round(100 * r.level)) for r in sel])]
        for key, unit in (("stiffness_nm_rad", "N m/rad"), ("damping_nms_rad", "N m s/rad")):
            entity = f"identified/{key}/{label.replace('+', '_')}"
            rec.log(entity, rr.SeriesLines(names=f"{label} [{unit}]"), static=True)
            rec.send_columns(entity, indexes=index, columns=rr.Scalars.columns(
                scalars=[r.row["identified"][key] for r in sel]))
    last = next((r for r in reversed(runs) if r.trace is not None), None)
    if last is not None:
        lines = [(m, f"{m}_origin", f"{m}_insertion") for m in LIMBS[config.limb].muscles]
        rerun_log.log_mujoco_scene(
            rec, last.model, last.trace.time_s, last.qpos, rate_hz=config.scene_rate_hz,
            lines=lines, line_values={m: last.trace[f"{m}_activation"]
                                      for m, _, _ in lines})
    import rerun.blueprint as rrb
    rec.send_blueprint(rrb.Blueprint(rrb.Horizontal(
        rrb.Spatial3DView(origin="world", name="scene"),
        rrb.Vertical(rrb.TimeSeriesView(origin="identified/stiffness_nm_rad", name="K"),
                     rrb.TimeSeriesView(origin="identified/damping_nms_rad", name="B"))),
        rrb.BlueprintPanel(state="collapsed"), rrb.TimePanel(state="expanded")))
    rec.flush()
