"""What the command line shows: start-up imports, headline tables, status, progress, export."""

import inspect
import io
import json
import re
import subprocess
import sys

import numpy as np
import pytest

from experiments.cli import main
from experiments.framework import executors, progress
from experiments.framework.config import build_config, describe_config
from experiments.framework.config_fields import ConfigError, used_keys
from experiments.framework.headline import format_table, status_with
from experiments.framework.trace import Trace
from experiments.registry import EXPERIMENTS

HEAVY = ("mujoco", "numba", "scipy", "control", "matplotlib", "rerun", "numpy")

_PROBE = """
import sys
from experiments.cli import main
try:
    main({argv!r})
except SystemExit:
    pass
print("HEAVY:" + ",".join(m for m in {heavy!r} if m in sys.modules))
"""


@pytest.mark.parametrize("argv", [["list"], ["--help"], ["--version"], ["run", "--help"],
                                  *(["run", name, "--help"] for name in EXPERIMENTS)],
                         ids=" ".join)
def test_start_up_commands_import_no_heavy_module(argv):
    code = _PROBE.format(argv=argv, heavy=HEAVY)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    line = proc.stdout.strip().splitlines()[-1]
    assert line == "HEAVY:", f"testbed {' '.join(argv)} imported {line[6:]}"


def test_run_help_lists_every_experiment(capsys):
    assert main(["run", "--help"]) == 0
    out = capsys.readouterr().out
    for name, e in EXPERIMENTS.items():
        assert f"{name}  " in out and e.description[:30] in out


def test_declared_sweeps_are_the_resumable_experiments():
    for e in EXPERIMENTS.values():
        assert e.sweeps == ("checkpoint_dir" in inspect.signature(e.run).parameters), e.name
        assert callable(e.headline)


def test_status_counts_the_diverged_parts():
    assert status_with("ok", ["stable", "limit_cycle", "stable"], "phases") == "ok"
    assert status_with("ok", ["stable", "diverged", "diverged"], "phases") == (
        "ok, 2 of 3 phases diverged")
    assert status_with("ok", ["ok", "failed"], "fits", bad=("diverged", "failed")) == (
        "ok, 1 of 2 fits failed")


def test_table_aligns_numbers_and_marks_missing_values():
    text = format_table([("k_crit", 1234.5678, "N/m"), ("ratio", None, ""),
                         ("agrees", True, ""), ("runs", 7, "")])
    lines = text.splitlines()
    assert lines[0].split() == ["k_crit", "1235", "N/m"]
    assert lines[1].split() == ["ratio", "-"] and lines[2].split() == ["agrees", "yes"]
    start = lines[0].index("1235")
    assert start + 3 == lines[3].index("7") == lines[1].index("-")   # numbers right-aligned
    assert lines[2].index("yes") == start                             # text left-aligned


def test_help_shows_only_used_keys_and_refuses_the_others(capsys):
    cls = EXPERIMENTS["stability-map"].config_cls
    keys = used_keys(cls)
    assert "search_tolerance" not in keys and "device_mass" not in keys
    assert "device_mass_kg" in keys and "x_param" in keys
    shown = [k for k, _, _ in describe_config(cls)]
    # each controller key is followed by its constructor arguments' row, controller.KEY
    assert shown[shown.index("controller") + 1] == "controller.KEY"
    assert [k for k in shown if k != "controller.KEY"] == keys
    with pytest.raises(ConfigError, match="search_tolerance=0.1: not used by this experiment"):
        build_config(cls, sets=["search_tolerance=0.1"])
    assert main(["run", "stability-map", "--help"]) == 0
    out = capsys.readouterr().out
    assert not re.search(r"\bissue", out, re.I) and "search_bracket" not in out


def test_executor_refused_by_experiments_that_do_not_sweep(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "sysid", "--executor", "dask", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("testbed: error: sysid does not sweep") and "\n" not in err
    assert main(["run", "limb-stiffness", "--scheduler", "tcp://x:1", "--out", str(out)]) == 2
    assert not out.exists()


def test_dask_without_the_extra_is_one_line_before_any_work(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(executors, "dask_available", lambda: False)
    out = tmp_path / "run"
    assert main(["run", "onset", "--executor", "dask", "--out", str(out)]) == 1  # environment
    err = capsys.readouterr().err.strip()
    assert err == "testbed: error: " + executors.DASK_MISSING
    assert "pip install 'haptic-testbed[dask]'" in err and not out.exists()


def test_dask_without_scheduler_runs_on_a_local_cluster_and_closes_it():
    from experiments.framework.sweep import run_jobs

    pytest.importorskip("dask.distributed")
    with executors.using("dask") as choice:
        assert choice.scheduler.startswith("tcp://")
        assert run_jobs(abs, [-1.5, 2.0, -3.0], ["a", "b", "c"], progress=False) == [
            1.5, 2.0, 3.0]
    assert executors.current().name == "local"
    from dask.distributed import Client

    with pytest.raises(OSError):   # the cluster is gone
        Client(choice.scheduler, timeout=2)


def _count(stream, **kwargs):
    with progress.progress("sweep", 4, unit="point", **kwargs) as bar:
        bar.stream, bar.interval_s = stream, 0.0
        for _ in range(4):
            bar.update()


def test_progress_off_a_terminal_is_plain_lines_and_quiet_silences_it():
    stream = io.StringIO()
    _count(stream)
    lines = stream.getvalue().splitlines()
    assert lines[0] == "sweep: 1/4 points (25 %), 0 s" and lines[-1].startswith("sweep: 4/4")
    assert "\r" not in stream.getvalue()
    progress.set_quiet(True)
    try:
        silent = io.StringIO()
        _count(silent)
        assert silent.getvalue() == ""
    finally:
        progress.set_quiet(False)


def test_progress_inside_progress_shows_only_the_outer_one():
    outer_stream, inner_stream = io.StringIO(), io.StringIO()
    with progress.progress("trials", 2, unit="trial") as outer:
        outer.stream, outer.interval_s = outer_stream, 0.0
        for _ in range(2):
            _count(inner_stream)
            outer.update()
    assert inner_stream.getvalue() == "" and "trials: 2/2" in outer_stream.getvalue()


def _trace():
    t = np.linspace(0.0, 1.0, 7)
    return Trace(t, {"angle": np.sin(t) / 3, "force": np.exp(t)}, {"angle": "rad", "force": "N"},
                 {"angle": "elbow angle"})


def test_trace_to_csv_reads_back_exactly(tmp_path):
    trace = _trace()
    path = trace.to_csv(tmp_path / "t.csv")
    header = path.read_text().splitlines()[0]
    assert header == "time_s,angle[rad],force[N]"
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(data[:, 0], trace.time_s)
    np.testing.assert_array_equal(data[:, 1], trace["angle"])
    np.testing.assert_array_equal(data[:, 2], trace["force"])


def test_trace_to_dataframe_and_without_pandas(monkeypatch):
    pd = pytest.importorskip("pandas")
    frame = _trace().to_dataframe()
    assert list(frame.columns) == ["angle[rad]", "force[N]"] and frame.index.name == "time_s"
    assert frame.attrs["units"]["force"] == "N"
    pd.testing.assert_index_equal(frame.index, pd.Index(_trace().time_s, name="time_s"))
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match=r"pip install 'haptic-testbed\[pandas\]'"):
        _trace().to_dataframe()


SHORT = ["--set", "cocontraction=0,1", "--set", "phase_duration_s=2.5", "--set",
         "ramp_period_s=2.5", "--set", "settle_s=1.0"]


def test_run_prints_its_table_show_repeats_it_export_writes_csv(tmp_path, capsys):
    out = tmp_path / "elbow"
    assert main(["run", "elbow-cocontraction", *SHORT, "--quiet", "--out", str(out)]) == 0
    printed = capsys.readouterr()
    summary = json.loads((out / "summary.json").read_text())
    assert printed.out.startswith(f"elbow-cocontraction: status {summary['status']}\n")
    assert "phase 2 (co-contraction 1): effective stiffness" in printed.out
    assert "N m/rad" in printed.out and printed.out.rstrip().endswith(str(out.resolve()))
    assert main(["show", str(out)]) == 0
    assert capsys.readouterr().out == printed.out
    assert main(["show", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == summary
    assert main(["export", str(out)]) == 0
    csv = np.loadtxt(out / "trace.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(csv[:, 0], Trace.load(out / "trace.npz").time_s)
    capsys.readouterr()
    assert main(["run", "elbow-cocontraction", *SHORT, "--quiet", "--out", str(out)]) == 0
    assert "replacing the previous run" in capsys.readouterr().err
    assert main(["show", str(tmp_path)]) == 1


def test_every_experiment_has_its_own_headline():
    from experiments.framework.headline import scalar_rows

    assert [n for n, e in EXPERIMENTS.items() if e.headline is scalar_rows] == []


def test_noise_study_headline_is_the_pole_error_per_estimator_at_its_condition():
    """The rows hold each estimator's median at 1e-4 rad and 1 s, in percent; with neither in
    the run, the condition nearest in log (1e-3 rad of 1e-6 and 1e-3; 0.5 s of 0.1 and 0.5)."""
    from experiments.arx_noise_study.config import ArxNoiseStudyConfig
    from experiments.arx_noise_study.run import headline, summarise

    config = ArxNoiseStudyConfig()
    errors = {(e, w, n): [0.01 * i, 0.01 * i + 0.02, 0.01 * i + 0.04]
              for i, e in enumerate(("ls", "iv", "oe"), start=1)
              for w in (0.1, 1.0) for n in (1e-5, 1e-4)}
    errors[("oe", 1.0, 1e-4)][1] = float("nan")          # a failed fit
    rows = headline(summarise(config, errors))
    assert rows[0][0] == "true poles" and rows[0][2] == "1/s"
    assert [r[0].split(":")[0] for r in rows[1:]] == ["ls", "iv", "oe"]
    assert all("0.0001 rad, 1 s window" in r[0] and r[2] == "%" for r in rows[1:])
    np.testing.assert_allclose([r[1] for r in rows[1:]], [3.0, 4.0, 5.0])
    assert "33% of 3 fits failed" in rows[3][0]
    errors = {("ls", w, n): [0.1] for w in (0.1, 0.5) for n in (1e-6, 1e-3)}
    rows = headline(summarise(config, errors))
    assert len(rows) == 2 and "0.001 rad, 0.5 s window" in rows[1][0]


@pytest.mark.parametrize("strengths, found", [((200.0, 5000.0), True), ((5000.0,), False)])
def test_seed_map_headline_says_whether_a_set_satisfies_every_statement(strengths, found):
    """At F_max 200 N, k 1e6, 20 rad/s every statement holds (test_seed_map); 5000 N alone
    gives none."""
    from experiments.seed_map.config import STATEMENTS, SeedMapConfig
    from experiments.seed_map.run import choose_default, headline, seed_map

    config = SeedMapConfig(strengths_n=strengths, quartic_k=(1e6,), filter_cutoffs_rad_s=(20.0,))
    grid = seed_map(config)
    summary = {"grid_points": int(grid["all"].size), "chosen_default": choose_default(config, grid),
               "holds_at_points": {s: int(grid[s].sum()) for s in (*STATEMENTS, "all")},
               "theory_simulation_mismatches": []}
    rows = {q: (v, u) for q, v, u in headline(summary)}
    assert rows["a set satisfies all four statements"] == (found, "")
    assert rows["grid points where all four hold"][0] == f"{int(found)} of {len(strengths)}"
    if found:
        assert rows["default set: muscle strength F_max"] == (200.0, "N")
        assert rows["default set: velocity-filter cut-off"] == (20.0, "rad/s")
    else:
        assert "default set: muscle strength F_max" not in rows
