"""The seed map's ``report.md``: the account of Fig 3 and Fig 4 from the run's own numbers.

Every number in the report is read from the map
(:func:`experiments.seed_map.run.seed_map`) and the sampled points
(:func:`experiments.seed_map.run.sample_report`) of the same run; the text only says which
mechanism each number belongs to (muscle, tendon, velocity filter, integrator).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from experiments.seed_map.regions import euler_artefact_strength, paper_configuration

__all__ = ["write_report"]


def _fmt(x, digits=3):
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "unstable"
    return f"{x:.{digits}g}"


def _sample_rows(samples):
    rows = ["| F_max [N] | k [N/m^4] | cut-off [rad/s] | tendon | K at u = 0 / 0.5 / 1 "
            "(theory) [N m/rad] | K simulated (RK4) | max Re at u = 1 [1/s] | Euler rho at "
            "u = 1 | verdicts: at the equilibrium / along the trajectory / simulated | RK4 rho "
            "at u = 1 | MuJoCo rho "
            "(Euler, RK4) |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in samples:
        for tendon in ("linear", "quartic"):
            th = s["theory"][tendon]
            sim = s.get("simulation", {})
            rk = sim.get(f"{tendon}_rk4")
            eu = sim.get(f"{tendon}_euler")
            k_sim = " / ".join(_fmt(x) for x in rk["stiffness_nm_rad"]) if rk else "-"
            along = s["trajectory"][tendon]
            verdicts = "; ".join(
                f"{name}: " + " ".join(th[f"predicted_{name}"]) + " / "
                + " ".join(p[f"predicted_{name}"] for p in along) + " / "
                + (" ".join(run["verdicts"]) if run else "-")
                for name, run in (("euler", eu), ("rk4", rk)))
            checks = s["mujoco_check"][tendon]
            mj = ", ".join(f"{c['rho_mujoco']:.4f}" for c in checks)
            rows.append(
                f"| {s['muscle_strength_n']:g} | {s['quartic_tendon_k']:g} | "
                f"{s['filter_cutoff_rad_s']:g} | {tendon} | "
                f"{' / '.join(_fmt(x) for x in th['stiffness_nm_rad'])} | {k_sim} | "
                f"{th['max_real_1_s'][2]:.3g} | {th['euler_rho'][2]:.4f} | {verdicts} | "
                f"{th['rk4_rho'][2]:.4f} | {mj} |")
    return rows


def write_report(config, grid: dict, chosen: dict | None, samples: list[dict],
                 path: Path) -> Path:
    """Write the account (module docstring) to ``path``."""
    f = np.asarray(config.strengths_n)
    k = np.asarray(config.quartic_k)
    cut = config.filter_cutoffs_rad_s
    h = config.seed_timestep_s
    lines = ["# The seed's elbow, Fig 3 and Fig 4: where each statement holds", "",
             f"Grid: {len(f)} strengths {f[0]:g}-{f[-1]:g} N x {len(k)} quartic k "
             f"{k[0]:g}-{k[-1]:g} N/m^4 x filter cut-offs {', '.join(f'{c:g}' for c in cut)}"
             f" rad/s; the seed's Euler step {h * 1e3:g} ms, RK4 at "
             f"{config.rk4_timestep_s * 1e3:g} ms; 'a small amount': K(0.5)/K(0) <= "
             f"{config.small_stiffening_max:g}; 'similar': quartic and linear stiffening "
             f"within a factor {config.similar_max:g}.", "",
             "## Where each statement holds", ""]
    lines += ["| cut-off [rad/s] | Fig 3 cycle: F_max [N] | small stiffening (linear): F_max "
              "[N] | Euler limit at u = 1 below the step above F_max [N] | points where all "
              "hold |", "|---|---|---|---|---|"]
    for ic, c in enumerate(cut):
        fig3 = f[grid["fig3_cycle"][ic].any(axis=1)]
        small = f[grid["stiffening_linear"][ic, :, 0] <= config.small_stiffening_max]
        cross = euler_artefact_strength(grid["linear_euler_limit_s"][ic, :, 1], f, h)
        n_all = int(grid["all"][ic].sum())
        lines.append(f"| {c:g} | {_span(fig3)} | {_span(small)} | {_fmt(cross)} | {n_all} |")
    lines += ["", "Stiffening ratio of the linear tendon (theory: the ramp's slope, the Hill "
              "damper in series with the tendon at 0.17 Hz), at the first cut-off:", "",
              "| F_max [N] | " + " | ".join(f"{x:g}" for x in f[::4]) + " |",
              "|---|" + "---|" * len(f[::4]),
              "| K(0.5)/K(0) | " + " | ".join(
                  f"{x:.3g}" for x in grid["stiffening_linear"][0, ::4, 0]) + " |",
              "| K(1)/K(0) | " + " | ".join(
                  f"{x:.3g}" for x in grid["stiffening_linear_full"][0, ::4, 0]) + " |",
              "| Euler limit at u = 1 [ms] | " + " | ".join(
                  f"{x * 1e3:.3g}" for x in grid["linear_euler_limit_s"][0, ::4, 1]) + " |",
              ""]
    if chosen is None:
        lines += ["## No parameter set has every statement", "",
                  "No grid point satisfies all four statements together; the table above "
                  "gives, per cut-off, where each one holds.", ""]
    else:
        lines += ["## The set where all hold", "",
                  f"All four statements hold at {int(grid['all'].sum())} of "
                  f"{grid['all'].size} grid points, only at cut-offs "
                  f"{_span(np.asarray(cut)[grid['all'].any(axis=(1, 2))])}"
                  " rad/s and strengths "
                  f"{_span(f[grid['all'].any(axis=(0, 2))])} N. Chosen (smallest cut-off, "
                  "strength nearest "
                  f"{config.physiological_strength_n:g} N, middle of the feasible k): "
                  f"F_max = {chosen['muscle_strength_n']:g} N, k = "
                  f"{chosen['quartic_tendon_k']:g} N/m^4 (feasible "
                  f"{_span(np.asarray(chosen['feasible_k']))}), cut-off "
                  f"{chosen['filter_cutoff_rad_s']:g} rad/s. Reproduce with `testbed run "
                  f"elbow-cocontraction --set muscle_strength_n={chosen['muscle_strength_n']:g}"
                  f" --set filter_cutoff_rad_s={chosen['filter_cutoff_rad_s']:g} --set "
                  "integrator=euler --set timestep_s="
                  f"{h:g}` (and `--set tendon=quartic --set quartic_tendon_k="
                  f"{chosen['quartic_tendon_k']:g}`).", ""]
    lines += ["## Sampled points: theory, MuJoCo's own step Jacobian, simulation", ""]
    lines += _sample_rows(samples)
    lines += ["", "Verdicts per phase (u = 0, 0.5, 1). At the equilibrium (the map's): the "
              "step's spectral radius above 1 or the continuous linearisation unstable at the "
              "isometric equilibrium. Along the trajectory: the same at the states scipy's "
              "reference passes through in the analysed window, the step's amplification "
              f"over consecutive steps above {config.min_growth:.3g}. Simulated: the elbow "
              "experiment's detector, judged against the reference (a run whose muscle forces "
              f"depart from it by more than {config.departure_max:.0%} of F_max without "
              "oscillating is 'departed'; a growth the detector fits but the extrema do not "
              "show is judged by the extrema).", ""]
    lines += _disagreements(samples)
    lines += _account(config, grid, samples)
    path.write_text("\n".join(lines) + "\n")
    return path


def _disagreements(samples) -> list[str]:
    """Each phase where the map's equilibrium, the trajectory and the judged verdict part."""
    out = []
    for s in samples:
        for key, sim in s.get("simulation", {}).items():
            tendon, name = key.rsplit("_", 1)
            eq = s["theory"][tendon][f"predicted_{name}"]
            for i, p in enumerate(s["trajectory"][tendon]):
                if eq[i] == p[f"predicted_{name}"] and sim["verdicts"][i] \
                        == sim["detector_verdicts"][i]:
                    continue
                out.append(f"- {s['muscle_strength_n']:g}:{s['quartic_tendon_k']:g}:"
                           f"{s['filter_cutoff_rad_s']:g} {tendon} {name}, u = "
                           f"{p['cocontraction']:g}: equilibrium {eq[i]}, trajectory "
                           f"{p[f'predicted_{name}']} (rho {p[f'{name}_rho'][0]:.4f}-"
                           f"{p[f'{name}_rho'][1]:.4f}, fast mode {p['fast_real_1_s'][0]:.4g} to "
                           f"{p['fast_real_1_s'][1]:.4g} 1/s, contraction velocity "
                           f"{p['velocity_m_s'][0]:.3g} to {p['velocity_m_s'][1]:.3g} m/s); "
                           f"detector {sim['detector_verdicts'][i]}, judged "
                           f"{sim['verdicts'][i]}: {sim['causes'][i]}")
    return [*out, ""] if out else []


def _span(values) -> str:
    values = np.asarray(values)
    if not values.size:
        return "none"
    return f"{values.min():g}-{values.max():g}" if values.size > 1 else f"{values[0]:g}"


def _same(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-9 * abs(b)


def _account(config, grid, samples) -> list[str]:
    """Which behaviour belongs to which mechanism, with the run's numbers (the Hill damper, the
    static stiffness, the tendons' ceiling and the ramp's frequency from the elbow's preset)."""
    f = np.asarray(config.strengths_n)
    h = config.seed_timestep_s
    ic0 = 0
    cross = euler_artefact_strength(grid["linear_euler_limit_s"][ic0, :, 1], f, h)
    paper = paper_configuration()
    seed = next((s for s in samples if _same(s["muscle_strength_n"], paper["muscle_strength_n"])
                 and _same(s["filter_cutoff_rad_s"], paper["filter_cutoff_rad_s"])
                 and _same(s["quartic_tendon_k"], paper["quartic_tendon_k"])), None)
    preset = config.preset(paper["muscle_strength_n"], "linear", paper["quartic_tendon_k"],
                           paper["filter_cutoff_rad_s"])
    m = preset.muscle
    damper = (1 + m.hill_af) / (m.hill_af * m.vmax_m_s)
    ceiling = preset.stiffness_nm_rad + 2 * preset.moment_arm_m ** 2 * config.linear_tendon_k
    out = ["## Account: muscle, tendon, velocity filter, integrator", ""]
    out += ["- **Muscle (Hill damper).** The force-velocity slope F_act f'(0) = F_act (1 + af)/"
            f"(af vmax) is a damper of {_fmt(damper)} s/m per newton of activation. Without a "
            "force-length relation the isometric force does not depend on length, so the "
            f"static stiffness is KP = {_fmt(preset.stiffness_nm_rad)} N m/rad at every "
            "co-contraction; what the ramp's slope shows is this damper in series with the "
            f"tendon at the ramp's {_fmt(1 / config.ramp_period_s, 2)} Hz. Its "
            "size follows F_max: K(0.5)/K(0) = "
            f"{grid['stiffening_linear'][ic0, 0, 0]:.3g} at {f[0]:g} N to "
            f"{grid['stiffening_linear'][ic0, -1, 0]:.3g} at {f[-1]:g} N (K(1)/K(0) "
            f"{grid['stiffening_linear_full'][ic0, 0, 0]:.3g} to "
            f"{grid['stiffening_linear_full'][ic0, -1, 0]:.3g}); the ceiling is the two "
            f"tendons, KP + 2 r^2 k_t = {_fmt(ceiling)} N m/rad."]
    out += ["- **Velocity filter.** The damper acts on the filtered velocity. Its loop with "
            "the tendon is the muscle's fast real mode, -a (1 + a F_act f'(0) / k_t) (a the "
            "filter's double pole): it grows with a^2, so a faster filter brings the Euler "
            "artefact down to weaker muscles. Above the corner the filter's lag turns the "
            "damper's damping negative: a stiff series (quartic tendon at high force) lifts "
            "the joint mode there and the physics itself grows (the quartic tendon's 4 Hz "
            "mode)."]
    if seed is not None:
        q = seed["theory"]["quartic"]
        lin = seed["theory"]["linear"]
        out += [f"  At the elbow experiment's configuration ({paper['muscle_strength_n']:g} N, "
                f"k = {paper['quartic_tendon_k']:g}, {paper['filter_cutoff_rad_s']:g} rad/s) "
                f"the quartic tendon's largest real part at u = 1 is "
                f"{q['max_real_1_s'][2]:.3g} 1/s; the linear tendon's "
                f"{lin['max_real_1_s'][2]:.3g} 1/s."]
    for s in samples:
        if not _same(s["muscle_strength_n"], paper["muscle_strength_n"]):
            continue
        if _same(s["quartic_tendon_k"], paper["quartic_tendon_k"]) \
                and not _same(s["filter_cutoff_rad_s"], paper["filter_cutoff_rad_s"]):
            out += [f"  With the cut-off at {s['filter_cutoff_rad_s']:g} rad/s it is "
                    f"{s['theory']['quartic']['max_real_1_s'][2]:.3g} 1/s."]
        if not _same(s["quartic_tendon_k"], paper["quartic_tendon_k"]) \
                and _same(s["filter_cutoff_rad_s"], paper["filter_cutoff_rad_s"]):
            out += [f"  With k = {s['quartic_tendon_k']:g} N/m^4 it is "
                    f"{s['theory']['quartic']['max_real_1_s'][2]:.3g} 1/s (stiffness "
                    + " / ".join(_fmt(x) for x in s["theory"]["quartic"]["stiffness_nm_rad"])
                    + " N m/rad)."]
    out += [f"- **Tendon.** The linear {config.linear_tendon_k:g} N/m tendon caps the "
            "stiffening; the quartic "
            "tendon's tangent stiffness 4 k^(1/4) F^(3/4) grows with force. It changes Fig 4 "
            "through the two mechanisms above: a stiffer series slows the fast real mode "
            "(which is why it removes the Euler artefact) and lifts the joint mode into the "
            "filter's negative damping (which is why, at large k F, the physics grows)."]
    out += [f"- **Integrator.** MuJoCo's Euler advances the act states by explicit Euler: "
            f"the fast real mode leaves its disc when h |lambda| > 2, a Nyquist-frequency "
            f"oscillation. At {config.filter_cutoffs_rad_s[0]:g} rad/s and {h * 1e3:g} ms "
            f"this needs F_max above {_fmt(cross)} N. RK4 leaves its region at "
            f"h |lambda| > 2.785, so at the seed's step it is clean only in a band of "
            f"strengths; at 1 ms it is clean wherever the physics is stable."]
    return out
