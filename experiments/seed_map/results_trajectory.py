"""The seed map's sampled points in ``results.md``: where the map's equilibrium, the trajectory
and the simulation part, with the samples' numbers (:mod:`experiments.seed_map.results` writes the
rest of the section; :mod:`experiments.seed_map.trajectory` computes them)."""

from __future__ import annotations

from experiments.framework.headline import format_value, value_text

__all__ = ["sample_runs", "sample_point", "trajectory_account", "sweep_account"]


def sample_runs(x: dict):
    """``(tendon, integrator, simulated run)`` of a sample."""
    for run, sim in x.get("simulation", {}).items():
        tendon, integrator = run.rsplit("_", 1)
        yield tendon, integrator, sim


def sample_point(x: dict) -> str:
    return (f"{format_value(x['muscle_strength_n'])}:{format_value(x['quartic_tendon_k'])}:"
            f"{format_value(x['filter_cutoff_rad_s'])}")


def trajectory_account(samples: list[dict]) -> list[str]:
    """Why the map's equilibrium prediction and the simulation part, with the samples'
    numbers: the operating point, RK4's non-oscillating growth, a frequency sweep."""
    out = []
    for x in samples:
        for tendon, integrator, sim in sample_runs(x):
            eq = x["theory"][tendon][f"predicted_{integrator}"]
            along = x["trajectory"][tendon]
            for i, (e, a) in enumerate(zip(eq, (p[f"predicted_{integrator}"] for p in along),
                                           strict=True)):
                if e == "unstable" and a == "stable":
                    p = along[i]
                    rho = x["theory"][tendon][f"{integrator}_rho"][i]
                    out.append(
                        f"At {sample_point(x)} ({tendon}, {integrator}, co-contraction "
                        f"{format_value(p['cocontraction'])}) the map, at the isometric "
                        f"equilibrium, has spectral radius {value_text(rho)}; the phase never "
                        "gets there: the tendon's stretch is still being taken up through the "
                        "Hill damper, both contractile elements shortening at "
                        f"{value_text(-p['velocity_m_s'][1])}-"
                        f"{value_text(-p['velocity_m_s'][0], 'm/s')} through the window, where "
                        "the force-velocity slope is lower and the fast real mode is "
                        f"{value_text(p['fast_real_1_s'][0])} to "
                        f"{value_text(p['fast_real_1_s'][1], '1/s')}; along it the step's "
                        f"spectral radius is at most {value_text(p[f'{integrator}_rho'][1])}"
                        f" (amplification e^{format_value(p[f'{integrator}_log_growth'])}): "
                        f"predicted {a}, simulated {sim['verdicts'][i]}.")
            for i, (v, d) in enumerate(zip(sim["verdicts"], sim["detector_verdicts"],
                                           strict=True)):
                if v != d:
                    out.append(f"At {sample_point(x)} ({tendon}, {integrator}, co-contraction "
                               f"{format_value(along[i]['cocontraction'])}) the detector says "
                               f"{d}, judged {v}: {sim['causes'][i]}.")
    if out:
        out.insert(0, "Where the map's equilibrium and the simulation part, and where the "
                      "detector's verdict is not the run's:")
        out = ["", out[0], "", *(f"- {line}" for line in out[1:])]
    return out


def sweep_account(base: dict, fig4: dict) -> list[str]:
    """A Fig 4 phase the detector calls diverged that the sampled point judges a sweep."""
    sim = base.get("simulation", {}).get("quartic_rk4")
    if sim is None or "extrema_rate_per_s" not in sim:
        return []
    out = []
    for i, (p, rate) in enumerate(zip(fig4["phases"], sim["extrema_rate_per_s"], strict=False)):
        if rate is not None and p["verdict"] == "diverged" == sim["detector_verdicts"][i]:
            out.append(f"The Fig 4 run's diverged at co-contraction "
                       f"{format_value(p['cocontraction'])} is the detector's reading of a "
                       "frequency sweep: the sampled point's RK4 "
                       "run, whose detector says diverged too, has extrema changing at "
                       f"{value_text(rate, '1/s')}, judged {sim['verdicts'][i]}; the "
                       "linearisation along the trajectory predicts "
                       f"{base['trajectory']['quartic'][i]['predicted_rk4']}.")
    return out
