"""The account of the seed in ``results.md`` (:mod:`experiments.seed_map.results`): built from small
summaries, every number is the summary's, and every sentence stating a result turns with the
data (a set that holds all four statements, a growth that a faster filter removes, a prediction
the Euler run bears out, the seed's side of Fig 1, an estimator meeting the target). One test
builds the seed map's section from the real map on a small grid."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from experiments.arx_noise_study.results import noise_account
from experiments.seed_map.results import seed_map_account
from experiments.sysid.results import damping_ratio, direction_account

PAPER = {"muscle_strength_n": 5000.0, "quartic_tendon_k": 128.0, "filter_cutoff_rad_s": 5.0,
         "linear_tendon_k": 2000.0}


def _where(points, strengths, ks):
    return {"points": points, "strengths_n": strengths, "quartic_k": ks}


def _sample(f, k, c, quartic_rate, statements=None, simulation=None):
    theory = {tendon: {"stiffness_nm_rad": [0.76, 10.2, 12.3], "max_real_1_s": [-1.0, -0.5, r],
                       "predicted_euler": ["stable", "stable", "unstable"],
                       "predicted_rk4": ["stable", "stable", "stable"]}
              for tendon, r in (("linear", -0.014), ("quartic", quartic_rate))}
    out = {"muscle_strength_n": f, "quartic_tendon_k": k, "filter_cutoff_rad_s": c,
           "statements": statements or {"fig3_cycle": True, "fig4_suppressed": False,
                                        "small_stiffening": False, "rk4_clean": False},
           "theory": theory,
           "mujoco_check": {t: [{"rho_theory": 1.05, "rho_mujoco": 1.0501}]
                            for t in ("linear", "quartic")}}
    out["trajectory"] = {tendon: [
        {"cocontraction": c, "predicted_euler": pe, "predicted_rk4": "stable",
         "velocity_m_s": [-0.19, -0.065], "fast_real_1_s": [-251.8, -188.2],
         "euler_rho": [0.9998, rho], "rk4_rho": [0.9998, 0.9998],
         "euler_log_growth": growth, "rk4_log_growth": 0.0}
        for c, pe, rho, growth in ((0.0, "stable", 0.98, 0.0), (0.5, "stable", 0.9997, 0.0),
                                   (1.0, "unstable", 1.515, 85.0))]
        for tendon in ("linear", "quartic")}
    if simulation is not None:
        out["simulation"] = simulation
    return out


def seed_map_summary() -> dict:
    """A seed-map summary of a 3 x 2 x 2 x 2 grid: no set holds all four at 5 rad/s."""
    by_cutoff = [
        {"filter_cutoff_rad_s": 5.0,
         "fig3_cycle": _where(2, [[3160.0, 5000.0]], [[1.0, 128.0]]),
         "fig4_suppressed": _where(4, [[100.0, 5000.0]], [[1.0, 1.0]]),
         "small_stiffening": _where(2, [[100.0, 100.0]], [[1.0, 128.0]]),
         "rk4_clean": _where(3, [[100.0, 3160.0]], [[1.0, 128.0]]),
         "all": _where(0, [], []), "never_together": [["fig3_cycle", "small_stiffening"]],
         "euler_artefact_above_n": 3232.0,
         "quartic_stable_k_at_paper_strength": [[1.0, 1.0]]},
        {"filter_cutoff_rad_s": 20.0,
         "fig3_cycle": _where(1, [[100.0, 100.0]], [[1.0, 128.0]]),
         "fig4_suppressed": _where(2, [[100.0, 100.0]], [[1.0, 128.0]]),
         "small_stiffening": _where(2, [[100.0, 100.0]], [[1.0, 128.0]]),
         "rk4_clean": _where(2, [[100.0, 100.0]], [[1.0, 128.0]]),
         "all": _where(0, [], []), "never_together": [],
         "euler_artefact_above_n": None, "quartic_stable_k_at_paper_strength": [[1.0, 128.0]]},
    ]
    sim = {"quartic_euler": {"verdicts": ["stable", "diverged", "diverged"],
                             "detector_verdicts": ["stable", "diverged", "diverged"],
                             "causes": ["the elbow experiment's detector"] * 3,
                             "max_abs_angle_rad": 36.18},
           "linear_euler": {"verdicts": ["stable", "stable", "limit_cycle"],
                            "detector_verdicts": ["stable", "stable", "limit_cycle"],
                            "causes": ["the elbow experiment's detector"] * 3,
                            "max_abs_angle_rad": 2.65}}
    return {
        "status": "ok", "grid_points": 24, "chosen_default": None, "no_set_holds": True,
        "holds_at_points": {"fig3_cycle": 3, "fig4_suppressed": 6, "small_stiffening": 4,
                            "rk4_clean": 5, "all": 0},
        "paper_configuration": PAPER,
        "regions": {
            "strengths_n": [100.0, 3160.0, 5000.0], "quartic_k": [1.0, 128.0],
            "filter_cutoffs_rad_s": [5.0, 20.0], "timesteps_s": [0.001, 0.01],
            "seed_timestep_s": 0.01, "rk4_timestep_s": 0.01, "small_stiffening_max": 2.0,
            "similar_max": 1.5, "paper_strength_grid_n": 5000.0, "by_cutoff": by_cutoff,
            "by_step": [{"timestep_s": h, "cutoffs": [
                {"filter_cutoff_rad_s": 5.0, "fig3_cycle_strengths_n": f5, "all_points": 0},
                {"filter_cutoff_rad_s": 20.0, "fig3_cycle_strengths_n": [], "all_points": 0}]}
                for h, f5 in ((0.001, []), (0.01, [[3160.0, 5000.0]]))],
            "stiffening": [{"filter_cutoff_rad_s": c, "half": [1.18, 10.9, 13.44],
                            "full": [1.51, 14.2, 16.24],
                            "euler_limit_half_s": [0.2, 0.02, 0.013],
                            "euler_limit_full_s": [0.2, 0.009, 0.0066]} for c in (5.0, 20.0)]},
        "samples": [_sample(5000.0, 128.0, 5.0, 0.9658, simulation=sim),
                    _sample(5000.0, 128.0, 10.0, -0.01481),
                    _sample(5000.0, 32.0, 5.0, -0.01467),
                    _sample(1500.0, 128.0, 5.0, 0.0123)],
        "theory_simulation_mismatches": [],
    }


def _elbow_runs():
    def phases(verdicts, ks):
        return [{"cocontraction": c, "verdict": v, "effective_stiffness_nm_rad": k,
                 "linear_stability": {"max_real_part_1_s": -0.01 if v != "diverged" else 0.9658,
                                      "oscillatory_mode_hz": 3.979}}
                for c, v, k in zip((0.0, 0.5, 1.0), verdicts, ks, strict=True)]
    return {
        "fig3_linear": {"status": "ok", "muscle_strength_n": 5000.0, "timestep_s": 0.001,
                        "phases": phases(["stable"] * 3, [0.7595, 11.95, 12.94])},
        "fig4_quartic": {"status": "ok, 2 of 3 phases diverged", "timestep_s": 0.001,
                         "phases": phases(["stable", "diverged", "diverged"], [0.76, 16, 0.3])},
        "fig3_linear_euler_10ms": {"status": "ok", "timestep_s": 0.01, "phases": phases(
            ["stable", "stable", "limit_cycle"], [0.7578, 12.11, 14.09])},
    }


def _text(summary, runs=None):
    return "\n".join(seed_map_account(summary, _elbow_runs() if runs is None else runs))


def test_no_set_holds_is_said_only_when_none_does():
    s = seed_map_summary()
    text = _text(s)
    assert "**No parameter set of the grid holds all four statements** (0 of 24 points)" in text
    assert ("Fig 3's Euler cycle at full co-contraction only needs F_max 3160-5000 N, "
            "\"a small amount\" of stiffening 100 N") in text
    chosen = copy.deepcopy(s)
    chosen["chosen_default"] = {"muscle_strength_n": 200.0, "quartic_tendon_k": 3.16e6,
                                "filter_cutoff_rad_s": 20.0}
    chosen["holds_at_points"]["all"] = 2
    chosen["regions"]["by_cutoff"][1]["all"] = _where(2, [[100.0, 100.0]], [[1.0, 128.0]])
    other = _text(chosen)
    assert "No parameter set" not in other
    assert "All four statements hold together at 2 of 24 points, at cut-off 20 rad/s only" in other
    assert "F_max 200 N, k 3.16e+06 N/m^4, cut-off 20 rad/s" in other


def test_the_pairs_that_never_hold_together_come_from_the_summary():
    s = seed_map_summary()
    s["regions"]["by_cutoff"][0]["never_together"] = []
    text = _text(s)
    assert "every pair of statements holds together somewhere" in text
    assert "needs F_max" not in text


def test_the_growth_and_what_removes_it_follow_the_samples():
    s = seed_map_summary()
    text = _text(s)
    assert "largest real part at 0.9658 1/s (growing)" in text
    assert ("Each of these alone makes it decay: the filter's cut-off 10 rad/s (-0.01481 1/s); "
            "k 32 N/m^4 (-0.01467 1/s). These do not: F_max 1500 N (0.0123 1/s).") in text
    assert "places the growth in the filter" in text
    assert "k 1 N/m^4" in text  # quartic_stable_k_at_paper_strength
    # without the faster-filter sample's decay the filter is not blamed
    s["samples"][1]["theory"]["quartic"]["max_real_1_s"][-1] = 0.2
    other = _text(s)
    assert "places the growth in the filter" not in other
    assert "k 32 N/m^4 (-0.01467 1/s). These do not: the filter's cut-off 10 rad/s" in other
    # a decaying paper configuration has no growth to remove
    s["samples"][0]["theory"]["quartic"]["max_real_1_s"][-1] = -0.3
    assert "Each of these alone" not in _text(s)


def test_the_numbers_are_the_summarys():
    s = seed_map_summary()
    before = _text(s)
    s["regions"]["stiffening"][0]["half"][0] = 1.234
    s["regions"]["by_cutoff"][0]["euler_artefact_above_n"] = 2345.0
    after = _text(s)
    assert "1.18 at 100 N" in before and "1.234 at 100 N" in after and "1.18 at" not in after
    assert "above F_max of 3232 N at 5 rad/s; no mapped strength at 20 rad/s" in before
    assert "2345 N at 5 rad/s" in after
    assert "The paper's Fig 3 run at 5000 N measures 15.73 by simulation" in before
    assert "| 5 | 3160-5000 | 100-5000 | 100 | 100-3160 | 1 | 0 |" in before
    assert "| 10 | 3160-5000 | nowhere | 0 |" in before


def test_the_euler_run_is_called_the_integrators_only_when_the_map_predicted_it():
    runs = _elbow_runs()
    text = _text(seed_map_summary(), runs)
    assert "the run gives stable / stable / limit cycle (as predicted)" in text
    assert "the paper's high-frequency cycle is the integrator's" in text
    runs["fig3_linear_euler_10ms"]["phases"][1]["verdict"] = "limit_cycle"
    other = _text(seed_map_summary(), runs)
    assert "(not as predicted)" in other and "is the integrator's" not in other
    runs = _elbow_runs()
    runs["fig3_linear"]["phases"][2]["verdict"] = "limit_cycle"  # RK4 not clean
    assert "is the integrator's" not in _text(seed_map_summary(), runs)
    assert "peak |angle| 36.18 rad" in text


def test_mismatches_are_counted_against_the_trajectory_and_the_equilibrium():
    s = seed_map_summary()
    s["samples"][0]["simulation"]["quartic_euler"]["verdicts"] = ["stable", "diverged",
                                                                 "stable"]
    s["theory_simulation_mismatches"] = ["5000:128:5 quartic euler: ..."]
    s["equilibrium_simulation_mismatches"] = ["5000:128:5 quartic euler: ...", "x", "y"]
    text = _text(s)
    assert ("2 simulations (both tendons, Euler and RK4), 1 disagree with the verdicts "
            "predicted along the trajectory the phase follows: 5000:128:5 quartic euler: ...; "
            "3 disagree with the map's, linearised at the isometric equilibrium") in text
    assert "within 0.0001 (absolute)" in text


def test_each_disagreement_is_explained_with_its_numbers():
    """The equilibrium predicts the cycle, the trajectory does not: the operating point's
    numbers; a judged verdict other than the detector's: its cause."""
    s = seed_map_summary()
    sample = s["samples"][0]
    sample["theory"]["linear"]["euler_rho"] = [0.97, 0.99, 1.05]
    sample["trajectory"]["linear"][2].update(predicted_euler="stable", euler_log_growth=3.4)
    sample["simulation"]["linear_euler"].update(
        verdicts=["stable", "stable", "stable"], detector_verdicts=["stable", "stable",
                                                                    "stable"])
    sample["simulation"]["quartic_euler"].update(
        verdicts=["stable", "stable", "diverged"],
        causes=["d", "a frequency sweep split by the fixed-frequency fit", "d"])
    text = _text(s)
    assert ("At 5000:128:5 (linear, euler, co-contraction 1) the map, at the isometric "
            "equilibrium, has spectral radius 1.05; the phase never gets there") in text
    assert ("shortening at 0.065-0.19 m/s through the window, where the force-velocity "
            "slope is lower and the fast real mode is -251.8 to -188.2 1/s; along it the "
            "step's spectral radius is at most 1.515 (amplification e^3.4): predicted stable, "
            "simulated stable.") in text
    assert ("At 5000:128:5 (quartic, euler, co-contraction 0.5) the detector says diverged, "
            "judged stable: a frequency sweep split by the fixed-frequency fit.") in text
    assert "the phase never gets there" not in _text(seed_map_summary())


def test_the_section_from_the_real_map_on_a_small_grid():
    """Real theory (no simulation): the seed's configuration grows at +0.966 1/s, a cut-off
    of 10 rad/s removes it, and the paper's configuration holds Fig 3's cycle only."""
    from experiments.seed_map.config import SeedMapConfig
    from experiments.seed_map.regions import paper_configuration, regions
    from experiments.seed_map.run import choose_default, sample_report, seed_map

    config = SeedMapConfig(strengths_n=(200.0, 5000.0), quartic_k=(32.0, 128.0),
                           filter_cutoffs_rad_s=(5.0, 10.0), timesteps_s=(0.005, 0.01),
                           samples=("5000:128:5",), simulate=False)
    grid = seed_map(config)
    summary = {"grid_points": int(grid["all"].size), "chosen_default": choose_default(config,
                                                                                      grid),
               "holds_at_points": {s: int(grid[s].sum()) for s in ("all",)},
               "paper_configuration": paper_configuration(), "regions": regions(config, grid),
               "samples": [sample_report(config, 5000.0, 128.0, c) for c in (5.0, 10.0)],
               "theory_simulation_mismatches": []}
    text = "\n".join(seed_map_account(summary, {}))
    assert summary["chosen_default"] is None and "No parameter set" in text
    assert "largest real part at 0.9658 1/s (growing)" in text
    assert "the filter's cut-off 10 rad/s (-0.01" in text
    assert "5000:128:5, 5000:128:10" in text
    assert ("At the paper's configuration (its Fig 3 and Fig 4 runs) Fig 3's Euler cycle at "
            "full co-contraction only holds;") in text


@pytest.mark.parametrize("j, b, k", [(3e-3, 0.05, 1.0), (3e-3, 0.2, 1.0), (0.07, 0.3, 1.0)])
def test_damping_ratio_is_b_over_2_sqrt_jk(j, b, k):
    roots = np.roots([j, b, k])
    pair = [[r.real, r.imag] for r in roots]
    assert damping_ratio(pair) == pytest.approx(b / (2 * np.sqrt(j * k)), rel=1e-9)


def _sysid(bp, relaxed, tensed, direction, seed_side):
    d = {"direction": direction, "seed_side": seed_side}
    if seed_side:
        d.update(fast_pole_from_1_s=relaxed[0][0], fast_pole_to_1_s=tensed[0][0])
    else:
        d.update(pair_from_1_s=relaxed[0], pair_to_1_s=tensed[0])
    window = {"window_s": 1.0, "agreement": {"relative_error": {"median": 0.6}}}
    return {"experiment": "sysid", "status": "ok", "limb": "wrist", "limb_damping_nms_rad": bp,
            "conditions": [{"cocontraction": c, "truth_poles": p, "windows": [window]}
                           for c, p in ((0.0, relaxed), (1.0, tensed))],
            "second_pole_shift": {"from_cocontraction": 0.0, "to_cocontraction": 1.0,
                                  "direction": d}}


def _wrists():
    under = _sysid(0.03, [[-3.8, 15.5], [-3.8, -15.5]], [[-2.0, 87.6], [-2.0, -87.6]],
                   "pair up the imaginary axis", False)
    over = _sysid(0.2, [[-44.6, 0.0], [-4.0, 0.0]], [[-13.5, 0.0], [-9.0, 0.0]],
                  "fast real pole toward the origin", True)
    return {"fig1_wrist": under, "fig1_wrist_overdamped": over}


def test_fig1_direction_and_the_seed_side_follow_the_two_wrists():
    runs = _wrists()
    over = "\n".join(direction_account(runs["fig1_wrist_overdamped"], runs))
    under = "\n".join(direction_account(runs["fig1_wrist"], runs))
    assert "BP 0.2 N m s/rad has damping ratio 1.819 relaxed" in over
    assert "the fast real pole moves -44.6 1/s -> -13.5 1/s" in over
    assert "That is the seed's observation" in over
    assert "the seed's observation lies on the overdamped side" in over
    assert "With BP 0.03 N m s/rad (damping ratio 0.2381)" in over
    assert "The seed reports the fast real pole moving toward the origin instead" in under
    assert "lies on" not in under
    assert "60 % at co-contraction 0; 60 % at co-contraction 1" in under
    runs["fig1_wrist_overdamped"]["status"] = "failed"
    assert "lies on" not in "\n".join(direction_account(runs["fig1_wrist_overdamped"], runs))


def noise_summary() -> dict:
    rows = [{"estimator": e, "window_s": w, "noise_rad": n, "median_pole_error": m,
             "p10_pole_error": m / 2, "p90_pole_error": 2 * m, "failed_share": 0.0,
             "trials": 20}
            for e, table in (("ls", {1.0: (0.001, 0.15), 0.1: (0.08, 2.0)}),
                             ("oe", {1.0: (0.0001, 0.0029), 0.1: (0.01, 0.9)}))
            for w, (m1, m2) in table.items() for n, m in ((1e-5, m1), (1e-4, m2))]
    return {"status": "ok", "truth_poles": [[-8.333, 16.24], [-8.333, -16.24]],
            "target_pole_error": 0.05, "reference_condition": {"noise_rad": 1e-4,
                                                               "window_s": 1.0},
            "rows": rows}


def test_noise_account_is_the_rows_and_the_target_at_its_edge():
    s = noise_summary()
    text = "\n".join(noise_account(s, {}))
    assert "ls 15 %; oe 0.29 %. The target is met by oe and not by ls." in text
    assert ("In the 0.1 s window the median stays within the target with ls not even at the "
            "least noise (200 % at 0.0001 rad); oe from the least noise up to 1e-05 rad") in text
    assert "20 seeds per condition" in text
    ls_ref = next(r for r in s["rows"] if r["estimator"] == "ls" and r["window_s"] == 1.0
                  and r["noise_rad"] == 1e-4)
    ls_ref["median_pole_error"] = 0.05  # at the target: met
    assert "The target is met by ls, oe." in "\n".join(noise_account(s, {}))
    ls_ref["median_pole_error"] = 0.0501
    assert "met by oe and not by ls" in "\n".join(noise_account(s, {}))
    s["target_pole_error"] = 0.1  # the target is the summary's
    assert "met by ls, oe" in "\n".join(noise_account(s, {}))


def test_fit_errors_name_the_magnitude_when_a_level_has_several():
    runs = _wrists()
    finger = copy.deepcopy(runs["fig1_wrist"])
    finger["limb"] = "finger"
    window = {"window_s": 1.0, "agreement": {"relative_error": {"median": 0.25}}}
    finger["conditions"] = [{"cocontraction": c, "perturbation_std_nm": m,
                             "truth_poles": [[-3.8, 15.5], [-3.8, -15.5]], "windows": [window]}
                            for c in (0.0, 1.0) for m in (0.002, 0.03)]
    text = "\n".join(direction_account(finger, {"fig1_finger": finger}))
    assert ("25 % at co-contraction 0 (0.002 N m steps); 25 % at co-contraction 0 (0.03 N m "
            "steps); 25 % at co-contraction 1 (0.002 N m steps)") in text
    assert "N m steps" not in "\n".join(direction_account(runs["fig1_wrist"], runs))


def test_fig4s_diverged_at_half_is_named_a_sweep_only_when_the_sample_judges_one():
    s = seed_map_summary()
    s["samples"][0]["simulation"]["quartic_rk4"] = {
        "verdicts": ["stable", "stable", "diverged"],
        "detector_verdicts": ["stable", "diverged", "diverged"],
        "causes": ["d", "a frequency sweep split by the fixed-frequency fit", "d"],
        "extrema_rate_per_s": [None, -0.276, None], "max_abs_angle_rad": 1.0}
    text = _text(s)
    assert ("The Fig 4 run's diverged at co-contraction 0.5 is the detector's reading of a "
            "frequency sweep: the sampled point's RK4 run, whose detector says diverged too, "
            "has extrema changing at -0.276 1/s, judged stable; the linearisation along the "
            "trajectory predicts stable.") in text
    assert "diverged at co-contraction 1 is" not in text
    s["samples"][0]["simulation"]["quartic_rk4"]["extrema_rate_per_s"] = [None] * 3
    assert "frequency sweep: the sampled point" not in _text(s)
