"""The seed's elbow protocol in MuJoCo: one run of the co-contraction phases
(:func:`simulate_elbow`), its trace (:func:`elbow_trace`) and the verdict of each phase
(:func:`analyse_phases`); shared by the elbow experiment, the integrator study and the seed map."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from experiments.analysis.limit_cycle import detect_limit_cycle
from experiments.framework.trace import Trace
from experiments.references.elbow_linear import linear_stability
from experiments.scenes.elbow_protocol_config import ElbowProtocolConfig
from experiments.scenes.runner import simulate, step_times
from humanarm.catalog import MUSCLES
from humanarm.elbow import ElbowPreset, elbow_model
from humanarm.hill import hill_force_factor
from humanarm.muscle import muscle_act_layout
from humanarm.muscle_law import muscle_force_state
from humanarm.tendon import tendon_stretch

__all__ = ["ElbowRun", "simulate_elbow", "elbow_trace", "analyse_phases"]

_VERDICT_RANK = {"unknown": -1, "stable": 0, "undetermined": 1, "limit_cycle": 1, "diverged": 2}


@dataclass
class ElbowRun:
    """A simulated elbow run: the trace, its status and what it cost."""

    config: ElbowProtocolConfig
    trace: Trace
    status: str
    diverged_at_s: float | None
    cause: str
    wall_time_s: float
    qpos: np.ndarray = field(repr=False)


def simulate_elbow(config: ElbowProtocolConfig, *, progress: str | None = None) -> ElbowRun:
    """Run the protocol on the elbow in MuJoCo and return the named trace."""
    preset, protocol = config.preset(), config.protocol()
    model = config.model()
    h = model.opt.timestep
    t_mid = step_times(model, protocol.duration_s) + 0.5 * h
    u = protocol.excitation(t_mid)
    controls = np.column_stack([protocol.torque(t_mid), u, u])
    record_every = config.record_every
    start = time.perf_counter()
    rec = simulate(model, controls, record_every=record_every, progress=progress)
    wall = time.perf_counter() - start
    return ElbowRun(config, elbow_trace(preset, rec, model), rec.status, rec.diverged_at_s,
                    rec.cause, wall, rec.qpos)


def elbow_trace(preset: ElbowPreset, rec, model=None) -> Trace:
    """Named channels of the elbow from a :class:`~experiments.scenes.runner.SimulationRecord`.

    Each muscle's states are found through :func:`humanarm.muscle.muscle_act_layout` of the
    compiled ``model`` (default: ``elbow_model(preset)``), so a muscle with short-range
    stiffness or reflexes traces correctly; its force is then the full law
    (:func:`humanarm.muscle.muscle_force_state`).
    """
    m = preset.muscle
    pole = m.dynprm()[0]
    model = model if model is not None else elbow_model(preset)
    g, p = m.gainprm().tolist(), m.dynprm().tolist()
    trace = Trace(rec.time_s)
    trace.add("applied_torque", rec.ctrl[:, 0], "N m", "torque applied at the elbow")
    trace.add("angle", rec.qpos[:, 0], "rad", "elbow angle, flexion positive")
    trace.add("angular_velocity", rec.qvel[:, 0], "rad/s", "elbow angular velocity")
    trace.add("excitation", rec.ctrl[:, 1], "1", "co-contraction command to both muscles")
    forces = []
    for name, sign in zip(MUSCLES, (1.0, -1.0), strict=True):
        layout = muscle_act_layout(model, name)
        w1, w2, a = (rec.act[:, layout[k]] for k in ("w1", "w2", "activation"))
        v = pole * (w1 - w2)
        if m.actdim == 3 and not m.force_length:
            force = m.max_force_n * a * hill_force_factor(v, m.vmax_m_s, m.hill_af,
                                                          m.eccentric_p, m.eccentric)
        else:
            cols = list(layout.values())
            length_mt = -sign * preset.moment_arm_m * rec.qpos[:, 0]
            force = np.array([muscle_force_state(g, p, list(x), lm) for x, lm in
                              zip(rec.act[:, cols[0]:cols[-1] + 1], length_mt, strict=True)])
        forces.append(force)
        trace.add(f"{name}_activation", a, "1", f"{name} activation")
        trace.add(f"{name}_force", force, "N", f"{name} tendon force")
        trace.add(f"{name}_velocity", v, "m/s",
                  f"{name} filtered contraction velocity (negative: shortening)")
        trace.add(f"{name}_tendon_stretch", tendon_stretch(force, m.tendon, m.tendon_k), "m",
                  f"{name} tendon stretch")
    trace.add("muscle_torque", preset.moment_arm_m * (forces[0] - forces[1]), "N m",
              "net muscle torque r (F_flexor - F_extensor)")
    return trace


def _analysis_pieces(config: ElbowProtocolConfig, start: float, stop: float,
                     record_end: float):
    """``[start + settle_s, stop)`` split at the protocol's corners and steps.

    Each corner of the torque ramp rings the joint's own lightly damped mode; a piece starts
    ``corner_settle_s`` after its corner so that the ringing is seen decaying, not growing.
    Pieces keep ``lc_edge_s`` away from the record's ends (the high-pass filter's edge) and
    need 16 samples; a phase may have none.
    """
    cuts = [b for b in config.protocol().breakpoints() if start + config.settle_s < b < stop]
    edges = [start + config.settle_s, *cuts, stop]
    pieces = []
    for k, (a, b) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        a = max(a + (config.corner_settle_s if k > 0 else 0.0), config.lc_edge_s)
        b = min(b, record_end - config.lc_edge_s)
        if (b - a) * config.recorded_rate_hz >= 16:
            pieces.append((a, b))
    return pieces


def _detect(config, trace: Trace, channel: str, pieces, min_amplitude, unit):
    """Verdict on ``channel`` over the pieces in time order, with the piece that decided it.

    The worst piece counts, except that an oscillation found growing in one piece and sustained
    in a later one is a limit cycle (it grew, then saturated).
    """
    best = None
    for window in pieces:
        v = detect_limit_cycle(trace.time_s, trace[channel], window=window,
                               min_amplitude=min_amplitude, highpass_hz=config.highpass_hz,
                               edge_s=config.lc_edge_s,
                               rate_tolerance_per_s=config.lc_rate_tolerance_per_s, unit=unit)
        saturated = best is not None and best[1].status == "diverged" \
            and v.status == "limit_cycle"
        key = (_VERDICT_RANK[v.status], v.amplitude if np.isfinite(v.amplitude) else np.inf)
        if best is None or saturated or key > best[0]:
            best = (key, v, window)
    return best[1], best[2]


def analyse_phases(config: ElbowProtocolConfig, trace: Trace,
                   diverged_at_s: float | None = None) -> list[dict]:
    """Per-phase stiffness, excursion and limit-cycle verdicts (module docstring)."""
    out = []
    t = trace.time_s
    for (start, stop), level in zip(config.protocol().phase_bounds(), config.cocontraction,
                                    strict=True):
        phase = {"start_s": start, "stop_s": stop, "cocontraction": level}
        if diverged_at_s is not None and diverged_at_s < stop:
            phase.update(verdict="diverged", limit_cycle=None,
                         linear_stability=linear_stability(config.preset(), level))
            out.append(phase)
            continue
        keep = (t >= start + config.settle_s) & (t < stop)
        angle, torque = trace["angle"][keep], trace["applied_torque"][keep]
        slope = np.polyfit(angle, torque, 1)[0] if np.ptp(angle) > 0 else float("nan")
        pieces = _analysis_pieces(config, start, min(stop, float(t[-1])), float(t[-1]))
        verdicts = {}
        for channel, threshold, unit in (("angle", config.lc_min_angle_rad, "rad"),
                                         ("flexor_force", config.lc_min_force_n, "N"),
                                         ("extensor_force", config.lc_min_force_n, "N")):
            if not pieces:
                break
            verdict, window = _detect(config, trace, channel, pieces, threshold, unit)
            verdicts[channel] = {**verdict.as_dict(), "window_s": list(window)}
        worst = max((v["status"] for v in verdicts.values()), key=_VERDICT_RANK.__getitem__,
                    default="unknown")
        phase.update(
            linear_stability=linear_stability(config.preset(), level),
            effective_stiffness_nm_rad=float(slope),
            peak_excursion_rad=float(np.max(np.abs(trace["angle"][(t >= start) & (t < stop)]))),
            verdict=worst,
            limit_cycle=verdicts,
        )
        out.append(phase)
    return out
