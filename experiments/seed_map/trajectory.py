"""The seed map's sampled points along the path the simulation follows, and its judged verdicts.

The map (:mod:`experiments.seed_map.run`) linearises each phase at its isometric equilibrium
(``v = 0``, ``F = u F_max``), the state the phase tends to. A 6 s phase need not get there: the
tendon's stretch (``u F_max / k_t``, 2.5 m for the linear tendon at 5 kN) is taken up through
the Hill damper on the slow real mode (time constant about 5 s at 5 kN), so through the
analysed window both contractile elements are still shortening, at 0.07-0.19 m/s at 5 kN and
u = 1. There the force-velocity slope is ``f'(v) = (1 + af) Bh / (Bh - v)^2``, below its
``f'(0)``, and the muscle's fast real mode (which is proportional to it) is slower than at the
equilibrium: -252..-188 1/s instead of -302 1/s. Two readings follow from it:

Trajectory prediction (:func:`trajectory_theory`)
    The same equations are solved by scipy (:func:`experiments.references.elbow.elbow_reference`,
    independent of MuJoCo) over the sample's protocol; at the states the reference passes
    through in each phase's analysed window (every ``trajectory_step_s``) the equations are
    linearised again (activation held, :func:`frozen_jacobian`) and the integrators' one-step
    maps applied to them. A phase is predicted unstable where the continuous linearisation has
    a growing mode at some point of the window (the protocol's corners excite the joint mode
    directly, so the detector sees its rate at any amplitude), or where the map's spectral
    radius, multiplied over consecutive steps (:func:`largest_growth`), amplifies by more than
    ``min_growth``: the fast mode starts from what little the protocol puts into it and has
    to grow by that much to reach the detector's thresholds before the phase ends. The fast
    mode is hundreds of 1/s against a drift of tenths, so the frozen linearisation holds for
    it; the variational equation along the reference confirms the joint mode's rate too
    (``tests/experiments/seed_map/test_seed_trajectory.py``).

Judged verdicts (:func:`judge_phases`)
    The elbow experiment's detector reads oscillations. Two things it cannot see are judged
    here, each named in the verdict's ``cause``:

    * ``departed``: RK4's amplification of a real mode, ``R(h lambda)`` with ``R(z) = 1 + z +
      z^2/2 + z^3/6 + z^4/24``, is positive for every real ``z``; beyond ``h |lambda| = 2.785``
      it exceeds 1 without changing sign, so the unstable mode does not oscillate. It carries
      both muscles together (the net torque hardly moves) to faster shortening, where the
      force-velocity hyperbola is flatter, until the local fast mode is back inside RK4's
      region: a state bounded by the force-velocity law that the physics does not have. It is
      found by the muscle forces departing from the reference by more than ``departure_max``
      of ``F_max`` in the analysed window, and counts as unstable.
    * a frequency sweep read as growth: when the quartic tendon stiffens with the rising force
      the joint mode's frequency sweeps (2.6 -> 3.0 Hz over a window at 5 kN, u = 0.5), and the
      detector's fixed-frequency damped-sinusoid fit splits the decaying chirp into a fast-
      decaying and a slowly growing mode. A ``diverged`` verdict from a fitted rate is checked
      against the rate of the oscillation's extrema in the same window (high-passed as the
      detector does); where those do not grow beyond the tolerance the phase is judged by them.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from experiments.analysis.cycles import envelope_rate, find_cycles
from experiments.seed_map.config import SeedMapConfig
from experiments.seed_map.steps import euler_map, rk4_map, spectral_radius
from humanarm.catalog import MUSCLES
from humanarm.muscle_law import muscle_force

__all__ = ["sample_config", "frozen_jacobian", "trajectory_theory", "largest_growth",
           "extrema_rate", "judge_phases", "simulate_sample", "UNSTABLE_VERDICTS"]

_STATES = [0, 1, 2, 3, 5, 6]   # th, w, w1_f, w2_f, w1_e, w2_e in the reference's state
#: Judged verdicts that count as not stable.
UNSTABLE_VERDICTS = ("limit_cycle", "diverged", "departed")


def sample_config(config: SeedMapConfig, strength, tendon, k, cutoff, integrator="rk4",
                  timestep_s=0.001):
    """The elbow experiment's config of a sampled point (the seed map's protocol)."""
    from experiments.scenes.elbow_protocol_config import ElbowProtocolConfig

    return ElbowProtocolConfig(
        tendon=tendon, integrator=integrator, timestep_s=timestep_s, muscle_strength_n=strength,
        quartic_tendon_k=k, filter_cutoff_rad_s=cutoff, linear_tendon_k=config.linear_tendon_k,
        phase_duration_s=config.phase_duration_s, ramp_period_s=config.ramp_period_s,
        settle_s=config.settle_s, sample_rate_hz=min(1000.0, 1.0 / timestep_s))


def frozen_jacobian(rhs, y, level: float, *, eps: float = 1e-7) -> np.ndarray:
    """6x6 Jacobian of the elbow's equations at any state ``y`` (reference layout), over
    ``[th, w, w1_f, w2_f, w1_e, w2_e]`` with activation held at ``level``."""
    y = np.asarray(y, float)
    out = np.empty((6, 6))
    for col, k in enumerate(_STATES):
        step = eps * max(1.0, abs(y[k]))
        e = np.zeros(len(y))
        e[k] = step
        out[:, col] = (np.asarray(rhs(0.0, y + e, level))
                       - np.asarray(rhs(0.0, y - e, level)))[_STATES] / (2 * step)
    return out


def trajectory_theory(config: SeedMapConfig, strength, tendon, k, cutoff) -> dict:
    """Per phase: the frozen linearisation along the reference (module docstring).

    Returns ``phases`` (per level: the largest continuous real part, the Euler and RK4 spectral
    radii at the seed's steps, as ``[min, max]`` over the window, the fast real mode's range and
    the filtered contraction velocities of both muscles) with ``predicted_euler`` and
    ``predicted_rk4``, and ``reference``, the reference's ``state(t)``.
    """
    from experiments.references.elbow import elbow_reference, elbow_rhs

    cfg = sample_config(config, strength, tendon, k, cutoff)
    preset, protocol = cfg.preset(), cfg.protocol()
    ref = elbow_reference(preset, protocol)
    rhs = elbow_rhs(preset, protocol)
    pole = float(preset.muscle.dynprm()[0])
    he, hr = config.seed_timestep_s, config.rk4_timestep_s
    phases = []
    for (start, stop), level in zip(protocol.phase_bounds(), cfg.cocontraction, strict=True):
        ts = np.arange(start + config.settle_s, stop, config.trajectory_step_s)
        states = ref(ts)
        rows = []
        for y in states:
            jac = frozen_jacobian(rhs, y, level)
            ev = np.linalg.eigvals(jac)
            real = ev[np.abs(ev.imag) <= 1e-9].real
            rows.append((float(ev.real.max()), float(real.min()) if real.size else np.nan,
                         spectral_radius(euler_map(jac, he, preset.inertia_kg_m2,
                                                   preset.damping_nms_rad), he)[0],
                         spectral_radius(rk4_map(jac, hr), hr)[0]))
        rows = np.asarray(rows)
        velocity = pole * np.concatenate([states[:, 2] - states[:, 3],
                                          states[:, 5] - states[:, 6]])
        entry = {"cocontraction": level, "window_s": [float(ts[0]), float(stop)],
                 "max_real_1_s": [float(rows[:, 0].min()), float(rows[:, 0].max())],
                 "fast_real_1_s": [float(np.nanmin(rows[:, 1])), float(np.nanmax(rows[:, 1]))],
                 "euler_rho": [float(rows[:, 2].min()), float(rows[:, 2].max())],
                 "rk4_rho": [float(rows[:, 3].min()), float(rows[:, 3].max())],
                 "velocity_m_s": [float(velocity.min()), float(velocity.max())]}
        for name, col, h in (("euler", 2, he), ("rk4", 3, hr)):
            growth = largest_growth(np.log(rows[:, col]) * config.trajectory_step_s / h)
            entry[f"{name}_log_growth"] = growth
            unstable = entry["max_real_1_s"][1] > 0 or growth > np.log(config.min_growth)
            entry[f"predicted_{name}"] = "unstable" if unstable else "stable"
        phases.append(entry)
    return {"phases": phases, "reference": ref}


def largest_growth(log_rates) -> float:
    """Largest sum of consecutive ``log_rates`` (0 when all are negative): the log of the
    largest amplification over a stretch of the window."""
    best = run = 0.0
    for x in log_rates:
        run = max(0.0, run + float(x))
        best = max(best, run)
    return best


def _highpass(x, highpass_hz: float, dt: float):
    """The detector's high-pass: causal Butterworth of order 4, twice forwards, from rest."""
    sos = signal.butter(4, highpass_hz, btype="highpass", fs=1.0 / dt, output="sos")
    return signal.sosfilt(sos, signal.sosfilt(sos, x - x[0]))


def extrema_rate(t, x, window, highpass_hz: float, min_amplitude: float):
    """Rate (1/s) and standard error of the extrema of ``x`` high-passed as the detector does,
    over ``window``."""
    t = np.asarray(t, float)
    y = _highpass(np.asarray(x, float), highpass_hz, float(t[1] - t[0]))
    keep = (t >= window[0]) & (t <= window[1])
    return envelope_rate(find_cycles(t[keep], y[keep] - y[keep].mean(), min_amplitude))


def judge_phases(config: SeedMapConfig, cfg, trace, phases: list[dict], reference) -> list[dict]:
    """Each phase's judged verdict, ``cause`` and the departure from the reference (module
    docstring); ``phases`` from :func:`experiments.scenes.elbow_protocol.analyse_phases`."""
    t = trace.time_s
    ref = reference(np.clip(t, 0.0, None))
    preset = cfg.preset()
    f_max = preset.muscle.max_force_n
    g, p = preset.muscle.gainprm().tolist(), preset.muscle.dynprm().tolist()
    cols = {"flexor": (2, 3, 4), "extensor": (5, 6, 7)}
    ref_force = {m: np.array([muscle_force(g, p, *row[list(cols[m])]) for row in ref])
                 for m in MUSCLES}
    out = []
    for phase in phases:
        keep = (t >= phase["start_s"] + cfg.settle_s) & (t < phase["stop_s"])
        verdict, cause = phase["verdict"], "the elbow experiment's detector"
        departure = extrema = None
        if phase.get("limit_cycle") is None:
            cause = "the simulation diverged" if verdict == "diverged" else cause
        else:
            departure = max(float(np.max(np.abs(trace[f"{m}_force"][keep]
                                                - ref_force[m][keep]))) for m in MUSCLES) / f_max
            grown = [(ch, v) for ch, v in phase["limit_cycle"].items()
                     if v["status"] == "diverged" and v.get("growth_rate_per_s") is not None]
            if grown and all(v["status"] != "limit_cycle" or ch in dict(grown)
                             for ch, v in phase["limit_cycle"].items()):
                rates = {}
                for ch, v in grown:
                    threshold = cfg.lc_min_angle_rad if ch == "angle" else cfg.lc_min_force_n
                    rates[ch] = extrema_rate(trace.time_s, trace[ch], v["window_s"],
                                            cfg.highpass_hz, threshold)
                tol = cfg.lc_rate_tolerance_per_s
                if all(np.isfinite(r) and r <= tol for r, _ in rates.values()):
                    worst = max(r for r, _ in rates.values())
                    verdict = "stable" if worst < -tol else "limit_cycle"
                    ch, v = grown[0]
                    extrema = float(rates[ch][0])
                    cause = (f"the detector's fitted mode grows at {v['growth_rate_per_s']:.3g} "
                             f"1/s ({ch}), but the oscillation's extrema change at "
                             f"{rates[ch][0]:.3g} +- {rates[ch][1]:.2g} 1/s: a frequency sweep "
                             "split by the fixed-frequency fit, not growth")
            if verdict == "stable" and departure > config.departure_max:
                verdict = "departed"
                how = (" (RK4's amplification of a real mode, R(h lambda), is positive: it "
                       "grows without changing sign)" if cfg.integrator == "rk4" else "")
                cause = (f"no oscillation, but the muscle forces depart from the reference by "
                         f"up to {departure:.0%} of F_max: a non-oscillating instability"
                         f"{how}, bounded by the force-velocity law, whose slope falls as the "
                         "muscles shorten faster")
        out.append({"verdict": verdict, "detector_verdict": phase["verdict"], "cause": cause,
                    "force_departure": departure, "extrema_rate_per_s": extrema})
    return out


def simulate_sample(config: SeedMapConfig, strength, k, cutoff, references: dict) -> dict:
    """Both tendons under Euler at the seed's step and RK4 at ``rk4_timestep_s``: the
    detector's and the judged verdicts; ``references`` the reference ``state(t)`` per tendon
    (:func:`trajectory_theory`)."""
    from experiments.scenes.elbow_protocol import analyse_phases, simulate_elbow

    out = {}
    for tendon in ("linear", "quartic"):
        for integrator, h in (("euler", config.seed_timestep_s), ("rk4", config.rk4_timestep_s)):
            cfg = sample_config(config, strength, tendon, k, cutoff, integrator, h)
            run = simulate_elbow(cfg)
            phases = analyse_phases(cfg, run.trace, run.diverged_at_s)
            judged = judge_phases(config, cfg, run.trace, phases, references[tendon])
            out[f"{tendon}_{integrator}"] = {
                "status": run.status,
                "verdicts": [j["verdict"] for j in judged],
                "detector_verdicts": [p["verdict"] for p in phases],
                "causes": [j["cause"] for j in judged],
                "force_departure": [j["force_departure"] for j in judged],
                "extrema_rate_per_s": [j["extrema_rate_per_s"] for j in judged],
                "stiffness_nm_rad": [p.get("effective_stiffness_nm_rad") for p in phases],
                "peak_excursion_rad": [p.get("peak_excursion_rad") for p in phases],
                "max_abs_angle_rad": float(np.max(np.abs(run.trace["angle"]))),
            }
    return out
