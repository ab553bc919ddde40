"""Where each of the seed's statements about its elbow (Fig 3, Fig 4) holds.

``testbed run seed-map`` maps, over muscle strength ``F_max`` x quartic tendon ``k`` x the
velocity filter's cut-off x the integrator and its step, four statements of the seed:

``fig3_cycle``
    Fig 3 (linear tendon): "at high levels of co-contraction a high frequency limit cycle is
    induced" under the seed's explicit Euler at ``seed_timestep_s``: the step's spectral radius
    exceeds 1 at full co-contraction and not at 0 and 0.5.
``fig4_suppressed``
    Fig 4: "the non-linear tendon suppresses the limit cycle": with the quartic tendon the
    continuous linearisation is stable and the Euler step's spectral radius is below 1 at every
    level.
``small_stiffening``
    "the stiffness does increase by a small amount" (linear tendon, co-contraction 0.5), read as
    a stiffening ratio ``K(0.5) / K(0)`` of at most ``small_stiffening_max``; and for Fig 4
    "results are similar ... with possibly slightly more change in stiffness": the quartic
    tendon's ratio within a factor ``similar_max`` of the linear tendon's (the seed's
    "possibly" does not make "more" a claim).
``rk4_clean``
    the suspected artefact is the integrator's: both tendons' linearisations are stable at every
    level and RK4 at ``rk4_timestep_s`` has spectral radius below 1.

Linear theory. At each point the elbow is linearised at its isometric equilibrium per level
(:func:`experiments.references.elbow_linear.elbow_jacobian`, activation held),
``x' = A x + b T``. The integrators are applied to ``A`` as MuJoCo applies them:

* MuJoCo's ``euler``: act states by explicit Euler, the joint velocity with the joint damping
  implicit, the position from the new velocity (semi-implicit)::

      v+ = v + h J / (J + h BP) (A_v x),   act+ = act + h (A_act x),   th+ = th + h v+

  an exact linear map ``Phi_E(h)``, whose spectral radius decides;
* ``rk4``: the classical method on the whole state, ``Phi = R(hA)`` with
  ``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24``, so its eigenvalues are ``R(h lambda)``.

Both maps are checked against MuJoCo's own one-step Jacobian (centred differences of
``mj_step`` with the testbed's callbacks, :func:`mujoco_transition`) at the sampled points.

Stiffness. The seed reads stiffness off the slope of torque against angle during a ramp. Here it
is the least-squares slope of the applied torque against the linear model's periodic response to
the protocol's triangle (period ``ramp_period_s``), fitted over the same window as the
experiment's (after ``settle_s`` in the phase), computed exactly by Fourier series. The model has
no force-length relation, so its static stiffness is KP at every level: what the slope sees is
the Hill damper (force-velocity slope ``F_act f'(0)``, behind the velocity filter) in series with
the tendon, at the ramp's 0.17 Hz.

Simulation. At ``samples`` (``F_max:k:cutoff``) the elbow experiment
(:mod:`experiments.elbow_cocontraction.run`) is run with both tendons under Euler at the
seed's step and RK4 at ``rk4_timestep_s``; its per-phase verdicts, judged against scipy's
reference, are set against the prediction along the trajectory the phase follows
(:mod:`experiments.seed_map.trajectory`), and against the map's at the equilibrium. The
map's grid is linearised at the isometric equilibrium, the state each phase tends to: where a
6 s phase is still on its way there (the muscles still shortening as the tendon takes up its
stretch), the sampled points say so, with the numbers.

Default set. Among the grid points where every statement holds the run picks the one with the
smallest filter cut-off (the seed's 5 rad/s is the reference), then the strength nearest
(logarithmically) the physiological ``physiological_strength_n``, then the middle (in ``log
k``) of the feasible k at that strength; or it reports that none holds, with the numbers.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from experiments.analysis.protocols import triangle_wave
from experiments.framework.headline import Row
from experiments.references.elbow_linear import elbow_jacobian
from experiments.seed_map.config import STATEMENTS, SeedMapConfig, parse_sample
from experiments.seed_map.steps import euler_map, rk4_map, spectral_radius
from experiments.seed_map.trajectory import simulate_sample, trajectory_theory
from humanarm.elbow import ElbowPreset

__all__ = ["effective_stiffness", "point_theory", "seed_map", "choose_default", "mujoco_transition",
           "run_seed_map", "headline"]
_LEVELS = (0.0, 0.5, 1.0)


# --- stiffness seen by the ramp --------------------------------------------------------------

def effective_stiffness(jac: np.ndarray, inertia: float, *, period_s: float, window_s: tuple,
                        n: int = 1024) -> float:
    """Slope of torque against the linear model's periodic angle over ``window_s`` (N m/rad).

    The triangle torque (unit amplitude, the protocol's shape) is expanded in its Fourier series
    on ``n`` points; each harmonic goes through ``G(jw) = e_th (jw I - jac)^-1 e_w / J``. ``nan``
    when the linearisation is unstable (no periodic response).
    """
    if np.max(np.linalg.eigvals(jac).real) >= 0:
        return float("nan")
    t = np.arange(n) * period_s / n
    torque = -triangle_wave(t, period_s)
    spec = np.fft.rfft(torque)
    w = 2 * np.pi * np.fft.rfftfreq(n, period_s / n)
    m = len(jac)
    b = np.zeros(m)
    b[1] = 1.0 / inertia
    resolvent = 1j * w[:, None, None] * np.eye(m) - jac[None]
    g = np.linalg.solve(resolvent, np.broadcast_to(b, (len(w), m))[..., None])[:, 0, 0]
    angle = np.fft.irfft(spec * g, n)
    keep = (t >= window_s[0]) & (t < window_s[1])
    return float(np.polyfit(angle[keep], torque[keep], 1)[0])


def point_theory(config: SeedMapConfig, strength_n: float, tendon: str, k: float,
                 cutoff: float) -> dict:
    """Per level: continuous eigenvalues, effective stiffness, Euler and RK4 spectral radii."""
    preset = config.preset(strength_n, tendon, k, cutoff)
    window = (config.settle_s % config.ramp_period_s,
              config.phase_duration_s % config.ramp_period_s or config.ramp_period_s)
    out = {}
    for level in _LEVELS:
        jac = elbow_jacobian(preset, level)
        ev = np.linalg.eigvals(jac)
        real = ev[np.abs(ev.imag) <= 1e-9].real
        row = {"max_real_1_s": float(ev.real.max()),
               "fast_real_1_s": float(real.min()) if real.size else None,
               "stiffness_nm_rad": effective_stiffness(jac, preset.inertia_kg_m2,
                                                       period_s=config.ramp_period_s,
                                                       window_s=window)}
        for name, make in (("euler", lambda h, j=jac: euler_map(
                j, h, preset.inertia_kg_m2, preset.damping_nms_rad)),
                           ("rk4", lambda h, j=jac: rk4_map(j, h))):
            radii = [spectral_radius(make(h), h) for h in config.timesteps_s]
            row[f"{name}_rho"] = [r for r, _ in radii]
            row[f"{name}_hz"] = [f for _, f in radii]
        out[level] = row
    return out


def _statements(config: SeedMapConfig, lin: dict, quart: dict, step: int | None = None) -> dict:
    """The four statements (module docstring) from the theory of both tendons at one point.

    At the seed's steps (``seed_timestep_s`` for Euler, ``rk4_timestep_s`` for RK4), or with
    ``step`` (an index into ``timesteps_s``) at that one step for both integrators: the seed
    used a single step for its figures.
    """
    hs = list(config.timesteps_s)
    ie, ir = ((hs.index(config.seed_timestep_s), hs.index(config.rk4_timestep_s))
              if step is None else (step, step))
    k_lin = lin[0.5]["stiffness_nm_rad"] / lin[0.0]["stiffness_nm_rad"]
    k_q = quart[0.5]["stiffness_nm_rad"] / quart[0.0]["stiffness_nm_rad"]
    stable = all(t[lv]["max_real_1_s"] < 0 for t in (lin, quart) for lv in _LEVELS)
    return {
        "fig3_cycle": bool(lin[1.0]["euler_rho"][ie] > 1 and lin[0.5]["euler_rho"][ie] <= 1
                           and lin[0.0]["euler_rho"][ie] <= 1),
        "fig4_suppressed": bool(all(quart[lv]["max_real_1_s"] < 0
                                    and quart[lv]["euler_rho"][ie] <= 1 for lv in _LEVELS)),
        "small_stiffening": bool(k_lin <= config.small_stiffening_max
                                 and abs(np.log(k_q / k_lin)) <= np.log(config.similar_max)),
        "rk4_clean": bool(stable and all(t[lv]["rk4_rho"][ir] <= 1 for t in (lin, quart)
                                         for lv in _LEVELS)),
        "stiffening_linear": float(k_lin),
        "stiffening_quartic": float(k_q),
        "stiffening_linear_full": float(lin[1.0]["stiffness_nm_rad"]
                                        / lin[0.0]["stiffness_nm_rad"]),
    }


def seed_map(config: SeedMapConfig, *, progress: bool = False) -> dict:
    """The theory over the whole grid: arrays indexed ``[cutoff, strength, k]``.

    Returns a dict of numpy arrays: each statement (bool), ``all`` (bool), the two stiffening
    ratios, the linear tendon's Euler step limits at levels 0.5 and 1 (largest mapped step with
    spectral radius <= 1, by bisection on the map), and the quartic tendon's largest real part
    at full co-contraction. ``<statement>_by_step`` and ``all_by_step`` add a last axis over
    ``timesteps_s``: each statement with both integrators at that step (``_statements``).
    """
    shape = (len(config.filter_cutoffs_rad_s), len(config.strengths_n), len(config.quartic_k))
    steps = range(len(config.timesteps_s))
    out = {s: np.zeros(shape, bool) for s in STATEMENTS}
    out.update({f"{s}_by_step": np.zeros(shape + (len(steps),), bool) for s in STATEMENTS})
    out.update(stiffening_linear=np.zeros(shape), stiffening_quartic=np.zeros(shape),
               stiffening_linear_full=np.zeros(shape),
               quartic_max_real_1_s=np.zeros(shape),
               linear_euler_limit_s=np.zeros(shape[:2] + (2,)),
               linear_fast_real_1_s=np.zeros(shape[:2]))
    for ic, cutoff in enumerate(config.filter_cutoffs_rad_s):
        for i_f, strength in enumerate(config.strengths_n):
            lin = point_theory(config, strength, "linear", 0.0, cutoff)
            preset = config.preset(strength, "linear", 0.0, cutoff)
            for j, level in enumerate((0.5, 1.0)):
                out["linear_euler_limit_s"][ic, i_f, j] = euler_limit(preset, level)
            out["linear_fast_real_1_s"][ic, i_f] = lin[1.0]["fast_real_1_s"]
            for ik, k in enumerate(config.quartic_k):
                quart = point_theory(config, strength, "quartic", k, cutoff)
                st = _statements(config, lin, quart)
                for key, value in st.items():
                    out[key][ic, i_f, ik] = value
                for j in steps:
                    st = _statements(config, lin, quart, j)
                    for key in STATEMENTS:
                        out[f"{key}_by_step"][ic, i_f, ik, j] = st[key]
                out["quartic_max_real_1_s"][ic, i_f, ik] = quart[1.0]["max_real_1_s"]
            if progress:
                print(f"seed-map: cutoff {cutoff} rad/s, F_max {strength} N", flush=True)
    out["all"] = np.logical_and.reduce([out[s] for s in STATEMENTS])
    out["all_by_step"] = np.logical_and.reduce([out[f"{s}_by_step"] for s in STATEMENTS])
    return out


def euler_limit(preset: ElbowPreset, level: float, *, h_max: float = 0.1) -> float:
    """Largest step of MuJoCo's Euler with spectral radius <= 1 at ``level`` (s), by bisection.

    Taken as the first crossing from small steps; ``h_max`` when none below it.
    """
    jac = elbow_jacobian(preset, level)

    def rho(h):
        return spectral_radius(euler_map(jac, h, preset.inertia_kg_m2,
                                         preset.damping_nms_rad), h)[0]

    hs = np.geomspace(1e-4, h_max, 60)
    bad = [h for h in hs if rho(h) > 1]
    if not bad:
        return h_max
    hi = bad[0]
    lo = hs[max(0, int(np.searchsorted(hs, hi)) - 1)]
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if rho(mid) <= 1 else (lo, mid)
    return float(lo)


def choose_default(config: SeedMapConfig, grid: dict) -> dict | None:
    """The default set (module docstring) or ``None`` when no grid point has every statement."""
    ok = grid["all"]
    if not ok.any():
        return None
    ic = int(np.argmax(ok.any(axis=(1, 2))))
    strengths = np.asarray(config.strengths_n)
    feasible_f = np.flatnonzero(ok[ic].any(axis=1))
    i_f = int(feasible_f[np.argmin(np.abs(np.log(strengths[feasible_f])
                                          - np.log(config.physiological_strength_n)))])
    ks = np.flatnonzero(ok[ic, i_f])
    ik = int(ks[len(ks) // 2])
    return {"filter_cutoff_rad_s": config.filter_cutoffs_rad_s[ic],
            "muscle_strength_n": config.strengths_n[i_f],
            "quartic_tendon_k": config.quartic_k[ik],
            "feasible_k": [config.quartic_k[i] for i in ks],
            "index": [ic, i_f, ik]}


# --- MuJoCo's own transition Jacobian ----------------------------------------------------------

def mujoco_transition(preset: ElbowPreset, level: float, integrator: str,
                      timestep_s: float, *, eps: float = 1e-7) -> np.ndarray:
    """MuJoCo's one-step Jacobian at the isometric equilibrium, by centred differences of
    ``mj_step`` with the testbed's callbacks, reduced to ``[th, w, w1_f, w2_f, w1_e, w2_e]``
    (activation is decoupled from them). ``mjd_transitionFD`` would do the same but refuses
    RK4."""
    import mujoco

    from experiments.references.elbow_linear import isometric_force_n
    from humanarm.callbacks import HillMuscleCallbacks
    from humanarm.elbow import elbow_model
    from humanarm.muscle import muscle_act_layout
    from humanarm.tendon import tendon_stretch

    model = elbow_model(preset, integrator=integrator, timestep_s=timestep_s)
    base = mujoco.MjData(model)
    m = preset.muscle
    s = float(tendon_stretch(isometric_force_n(m, level), m.tendon, m.tendon_k))
    act_keep = []
    for name in ("flexor", "extensor"):
        lay = muscle_act_layout(model, name)
        base.act[lay["w1"]] = base.act[lay["w2"]] = -s
        base.act[lay["activation"]] = level
        act_keep += [lay["w1"], lay["w2"]]
    base.ctrl[:] = [0.0, level, level]

    def state(d):
        return np.concatenate([d.qpos, d.qvel, d.act[act_keep]])

    def step_from(x):
        d = mujoco.MjData(model)
        mujoco.mj_copyData(d, model, base)
        d.qpos[:], d.qvel[:] = x[:1], x[1:2]
        d.act[act_keep] = x[2:]
        mujoco.mj_step(model, d)
        return state(d)

    x0 = state(base)
    out = np.empty((len(x0), len(x0)))
    with HillMuscleCallbacks():
        for j in range(len(x0)):
            e = np.zeros(len(x0))
            e[j] = eps * max(1.0, abs(x0[j]))
            out[:, j] = (step_from(x0 + e) - step_from(x0 - e)) / (2 * e[j])
    return out


# --- simulation at sampled points ----------------------------------------------------------------

def _predicted_verdicts(lin_or_q: dict, h_index: int, key: str) -> list[str]:
    out = []
    for lv in _LEVELS:
        row = lin_or_q[lv]
        unstable = row["max_real_1_s"] > 0 or row[key][h_index] > 1
        out.append("unstable" if unstable else "stable")
    return out


def sample_report(config: SeedMapConfig, strength, k, cutoff) -> dict:
    """Theory, MuJoCo's transition Jacobian and (optionally) simulation at one point."""
    hs = list(config.timesteps_s)
    ie, ir = hs.index(config.seed_timestep_s), hs.index(config.rk4_timestep_s)
    lin = point_theory(config, strength, "linear", k, cutoff)
    quart = point_theory(config, strength, "quartic", k, cutoff)
    rep = {"muscle_strength_n": strength, "quartic_tendon_k": k, "filter_cutoff_rad_s": cutoff,
           "statements": _statements(config, lin, quart), "theory": {}, "mujoco_check": {},
           "trajectory": {}}
    for tendon, th in (("linear", lin), ("quartic", quart)):
        preset = config.preset(strength, tendon, k, cutoff)
        rep["theory"][tendon] = {
            "stiffness_nm_rad": [th[lv]["stiffness_nm_rad"] for lv in _LEVELS],
            "max_real_1_s": [th[lv]["max_real_1_s"] for lv in _LEVELS],
            "euler_rho": [th[lv]["euler_rho"][ie] for lv in _LEVELS],
            "euler_hz": [th[lv]["euler_hz"][ie] for lv in _LEVELS],
            "rk4_rho": [th[lv]["rk4_rho"][ir] for lv in _LEVELS],
            "predicted_euler": _predicted_verdicts(th, ie, "euler_rho"),
            "predicted_rk4": _predicted_verdicts(th, ir, "rk4_rho"),
            "euler_limit_s_at_1": euler_limit(preset, 1.0),
        }
        checks = []
        for integrator, h, key, ih in (("euler", config.seed_timestep_s, "euler_rho", ie),
                                       ("rk4", config.rk4_timestep_s, "rk4_rho", ir)):
            a = mujoco_transition(preset, 1.0, integrator, h)
            rho_mj = spectral_radius(a, h)[0]
            checks.append({"integrator": integrator, "timestep_s": h, "level": 1.0,
                           "rho_theory": th[1.0][key][ih], "rho_mujoco": rho_mj})
        rep["mujoco_check"][tendon] = checks
    references = {}
    for tendon in ("linear", "quartic"):
        along = trajectory_theory(config, strength, tendon, k, cutoff)
        references[tendon] = along.pop("reference")
        rep["trajectory"][tendon] = along["phases"]
    if config.simulate:
        rep["simulation"] = simulate_sample(config, strength, k, cutoff, references)
    return rep


def run_seed_map(config: SeedMapConfig, folder: Path, *, spawn: bool = False) -> dict:
    """Map, choose, confirm; write ``map.npz``, ``seed_map.png`` and ``report.md``."""
    from experiments.seed_map.figures import seed_map_figure
    from experiments.seed_map.regions import paper_configuration, regions
    from experiments.seed_map.report import write_report

    grid = seed_map(config, progress=True)
    chosen = choose_default(config, grid)
    points = [parse_sample(s) for s in config.samples]
    if chosen is not None:
        points.append((chosen["muscle_strength_n"], chosen["quartic_tendon_k"],
                       chosen["filter_cutoff_rad_s"]))
    samples = [sample_report(config, *p) for p in points]
    np.savez_compressed(folder / "map.npz", strengths_n=np.asarray(config.strengths_n),
                        quartic_k=np.asarray(config.quartic_k),
                        filter_cutoffs_rad_s=np.asarray(config.filter_cutoffs_rad_s), **grid)
    seed_map_figure(config, grid, chosen, folder / "seed_map.png")
    counts = {s: int(grid[s].sum()) for s in (*STATEMENTS, "all")}
    mismatch = _mismatches(samples)
    at_equilibrium = _mismatches(samples, along=False)
    summary = {"status": "ok", "grid_points": int(grid["all"].size), "holds_at_points": counts,
               "chosen_default": chosen,
               "no_set_holds": chosen is None,
               "paper_configuration": paper_configuration(),
               "regions": regions(config, grid),
               "samples": samples, "theory_simulation_mismatches": mismatch,
               "equilibrium_simulation_mismatches": at_equilibrium}
    write_report(config, grid, chosen, samples, folder / "report.md")
    return summary


def headline(summary: dict) -> list[Row]:
    """Whether a grid point satisfies all the seed's statements and, if so, the default set
    chosen among them; how many points satisfy each statement; the sampled simulations that
    disagree with the theory."""
    n = summary["grid_points"]
    counts = summary["holds_at_points"]
    chosen = summary["chosen_default"]
    rows: list[Row] = [("a set satisfies all four statements", chosen is not None, "")]
    if chosen is not None:
        rows += [("default set: muscle strength F_max", chosen["muscle_strength_n"], "N"),
                 ("default set: quartic tendon k", chosen["quartic_tendon_k"], "N/m^4"),
                 ("default set: velocity-filter cut-off", chosen["filter_cutoff_rad_s"],
                  "rad/s")]
    rows += [(f"grid points where {s} holds", f"{counts[s]} of {n}", "") for s in STATEMENTS]
    rows.append(("grid points where all four hold", f"{counts['all']} of {n}", ""))
    rows.append(("sampled simulations disagreeing with the theory along the trajectory",
                 len(summary["theory_simulation_mismatches"]), ""))
    if "equilibrium_simulation_mismatches" in summary:
        rows.append(("... with the map's, at the isometric equilibrium",
                     len(summary["equilibrium_simulation_mismatches"]), ""))
    return rows


def _mismatches(samples: list[dict], *, along: bool = True) -> list[str]:
    """Sampled runs whose judged verdicts disagree with the prediction along the trajectory
    (``along``) or with the map's at the isometric equilibrium."""
    out = []
    for s in samples:
        for tendon in ("linear", "quartic"):
            for integ in ("euler", "rk4"):
                sim = s.get("simulation", {}).get(f"{tendon}_{integ}")
                if sim is None:
                    continue
                pred = ([p[f"predicted_{integ}"] for p in s["trajectory"][tendon]] if along
                        else s["theory"][tendon][f"predicted_{integ}"])
                got = ["stable" if v == "stable" else "unstable" for v in sim["verdicts"]]
                if got != pred:
                    out.append(f"{s['muscle_strength_n']:g}:{s['quartic_tendon_k']:g}:"
                               f"{s['filter_cutoff_rad_s']:g} {tendon} {integ}: predicted "
                               f"{pred}, simulated {sim['verdicts']}")
    return out


def with_samples(config: SeedMapConfig, *samples: str) -> SeedMapConfig:
    """``config`` with its sampled points replaced (tests, quick runs)."""
    return replace(config, samples=tuple(samples))
