"""``testbed paper``: its overrides (``--set RUN.KEY=VALUE``, ``--workers``) are checked before
any run and recorded in each run's ``set``; a reduced paper runs end to end and writes a
``results.md`` whose seed-map, Fig 1 direction and noise sections are the runs' own numbers.

The full reduced paper (every run, small sizes, about 3 min on one core) is marked slow; the
fast test runs the seed map, the noise study and the elbow's Fig 3 with small sizes.
"""

from __future__ import annotations

import json

import pytest

from experiments.cli import main
from experiments.document import SECTIONS
from experiments.framework.headline import format_value
from experiments.paper import PAPER_RUNS, paper_configs

#: Small sizes for every run of the paper: ``testbed paper --set`` items.
SMALL = [
    "seed_map.strengths_n=200,1500,5000", "seed_map.quartic_k=32,128",
    "seed_map.filter_cutoffs_rad_s=5,10", "seed_map.timesteps_s=0.005,0.01",
    "seed_map.samples=5000:128:5,5000:32:5,5000:128:10",
    "integrator_study.methods=euler,rk4", "integrator_study.timesteps_s=0.001,0.01",
    "integrator_study.tendons=linear",
    "fig1_wrist.trials=2", "fig1_wrist.greybox_max_iters=5", "fig1_wrist_overdamped.trials=2",
    "fig1_finger.trials=2",
    "arx_noise_study.seeds=3", "arx_noise_study.noise_rad=1e-5,1e-4",
    "virtual_wall.limb_stiffness_sweep_n_m=1000",
    "stability_map.x_points=3", "stability_map.y_points=3",
    "stability_map_1dof.x_points=3", "stability_map_1dof.y_points=3",
    "onset.points=3", "onset.tolerance=0.05",
    "df_accuracy.limbs=wrist", "df_accuracy.devices=realistic",
    "df_accuracy.stiffness_wrist_nm_rad=17", "df_accuracy.offsets_rad=0.1",
    "df_accuracy.points=3", "df_accuracy.tolerance=0.1",
]


@pytest.mark.parametrize("args, fragment", [
    (["--set", "nope.trials=2"], "--set nope.trials=2: no paper run 'nope'; one of fig3_linear"),
    (["--set", "seed_map"], "--set seed_map: expected RUN.KEY=VALUE"),
    (["--set", "seed_map.nokey=1"], "paper run seed_map: "),
    (["--set", "onset.points=1"], "paper run onset: "),
    (["--workers", "0"], "paper run integrator_study: "),
])
def test_bad_overrides_are_one_line_before_any_run(tmp_path, capsys, args, fragment):
    out = tmp_path / "paper"
    assert main(["paper", "--out", str(out), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and fragment in err, err
    assert not out.exists()


def test_overrides_go_to_their_run_after_its_own_and_workers_to_the_sweeps():
    runs = {sub: (sets, config) for sub, _, sets, config in
            paper_configs(["fig1_finger.trials=3", "onset.points=5"], workers=1)}
    assert list(runs) == [sub for sub, _, _ in PAPER_RUNS]
    assert runs["fig1_finger"][0] == ["limb=finger", "perturbation_std_nm=0.002,0.0075,0.03",
                                      "trials=3"]
    assert runs["fig1_finger"][1].trials == 3 and runs["fig1_wrist"][1].trials != 3
    assert runs["onset"][0] == ["workers=1", "points=5"] and runs["onset"][1].workers == 1
    with_workers = {sub for sub, (sets, _) in runs.items() if "workers=1" in sets}
    assert with_workers == {sub for sub, (_, config) in runs.items()
                            if hasattr(config, "workers")}
    assert {"integrator_study", "virtual_wall", "stability_map", "onset"} <= with_workers
    assert "seed_map" not in with_workers
    default = {sub: sets for sub, _, sets, _ in paper_configs()}
    assert default == {sub: sets for sub, _, sets in PAPER_RUNS}


def _check_sections(out):
    summary = json.loads((out / "summary.json").read_text())["runs"]
    text = (out / "results.md").read_text()
    seed = summary["seed_map"]
    assert seed["set"] == [s.split(".", 1)[1] for s in SMALL if s.startswith("seed_map.")]
    assert "--set strengths_n=200,1500,5000" in text  # a reduced paper says it is one
    title = SECTIONS["seed_map"][0]
    section = text.split(f"## {title}\n")[1].split("\n## ")[0]
    base = next(x for x in seed["samples"] if x["filter_cutoff_rad_s"] == 5.0
                and x["quartic_tendon_k"] == 128.0)
    rate = base["theory"]["quartic"]["max_real_1_s"][-1]
    assert f"largest real part at {format_value(rate)} 1/s (growing)" in section
    assert rate == pytest.approx(0.966, abs=0.001)  # the issue's +0.966 1/s
    cross = seed["regions"]["by_cutoff"][0]["euler_artefact_above_n"]
    assert f"above F_max of {format_value(cross)} N at 5 rad/s" in section
    return summary, text


def test_a_reduced_paper_of_the_seed_runs_end_to_end(tmp_path, monkeypatch):
    """The seed map (theory and simulation), the noise study and Fig 3's elbow, at small
    sizes, through run_paper: results.md reads their summaries."""
    import experiments.paper as paper

    keep = ("fig3_linear", "seed_map", "arx_noise_study")
    monkeypatch.setattr(paper, "PAPER_RUNS", [r for r in PAPER_RUNS if r[0] in keep])
    sets = [s for s in SMALL if s.split(".")[0] in keep]
    out = paper.run_paper(tmp_path / "paper", sets=sets, workers=1)
    summary, text = _check_sections(out)
    noise = summary["arx_noise_study"]
    ref = {r["estimator"]: r["median_pole_error"] for r in noise["rows"]
           if r["noise_rad"] == 1e-4 and r["window_s"] == 1.0}
    assert f"ls {format_value(100 * ref['ls'])} %; iv {format_value(100 * ref['iv'])} %" in text
    assert "**not run**" in text  # the runs left out say so


@pytest.mark.slow
def test_the_whole_paper_at_small_sizes(tmp_path):
    out, docs = tmp_path / "paper", tmp_path / "docs"
    docs.mkdir()
    assert main(["paper", "--out", str(out), "--docs", str(docs), "--workers", "1", "-q",
                 *[a for s in SMALL for a in ("--set", s)]]) == 0
    summary, text = _check_sections(out)
    assert set(summary) == {sub for sub, _, _ in PAPER_RUNS}
    assert "**not run**" not in text
    assert "the seed's observation lies on the overdamped side" in text
    assert (docs / "results.md").is_file() and (docs / "seed_map.png").is_file()
