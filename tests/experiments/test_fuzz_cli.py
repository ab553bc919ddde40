"""Fuzz test of the ``testbed run`` command line.

Random keys, values, types, TOML documents and ``--out`` targets, over every experiment, run
in a fresh temporary working folder that holds sentinel files (a thesis, a results file, links
to them, a previous run folder). Every input must end with exit code 0, 1 or 2, at most three
lines on stderr and no traceback; every sentinel must be intact and nothing may be left behind
but one complete run folder (with the testbed's marker and a ``summary.json``).

The size budgets (:data:`experiments.framework.config.BUDGETS`) are lowered for the test so
that an input that passes validation is small by construction; a tiny base configuration per
experiment (mutated by the random keys) lets some inputs through to a real simulation. Most
inputs are refused by validation before any simulation, so a few hundred fit in the suite's
budget.
"""

import contextlib
import io
import os
import shutil
import tempfile
from pathlib import Path

import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from experiments.cli import main
from experiments.framework import budgets as config_module  # name kept: derandomize's seed
from experiments.framework.config_fields import config_fields
from experiments.framework.outpath import MARKER
from experiments.registry import EXPERIMENTS

#: Lowered budgets: an accepted input simulates a few thousand steps at most.
FUZZ_BUDGETS = {"physics steps": 1e4, "samples": 1e4, "points": 8, "memory": 16 * 2**20}

#: A configuration of each experiment that fits FUZZ_BUDGETS (stability-map: none does, its
#: inputs are all refused, which exercises its validation only).
TINY = {
    "elbow-cocontraction": ["cocontraction=0", "phase_duration_s=0.6", "settle_s=0.1",
                            "ramp_period_s=0.6", "scene_rate_hz=5"],
    "integrator-study": ["methods=rk4", "timesteps_s=0.01", "tendons=linear", "cocontraction=0",
                         "phase_duration_s=2.5", "workers=1"],
    "limb-stiffness": ["cocontraction=0", "mechanisms=hill+tendon", "periods=2", "lines=2",
                       "timestep_s=0.005", "period_s=0.5", "band_hz=2,8", "scene_rate_hz=5"],
    "onset": ["points=2", "duration_s=0.3", "settle_s=0.1", "verdict_settle_s=0.1",
              "tolerance=0.4", "workers=1", "scene_rate_hz=5"],
    "sysid": ["trials=1", "cocontraction=0", "perturbation_std_nm=0.01", "duration_s=0.2",
              "window_s=0.1", "settle_s=0.1", "scene_rate_hz=5"],
    "virtual-wall": ["duration_s=0.3", "settle_s=0.1", "limit_cycle_duration_s=0.3",
                     "limb_stiffness_sweep_n_m=", "search_tolerance=0.2", "workers=1",
                     "scene_rate_hz=5"],
}

TARGETS = [".", "", "..", "./", "thesis", "thesis/..", "results.csv", "link-dir", "link-file",
           "link-cwd", "results.csv/x", "prev", "link-prev", "new", "new/deeper/run",
           ".new.partial", "prev/inner"]

SPECIAL = ["", "auto", "none", "true", "false", "0", "-0", "-1", "1", "2", "1e308", "-1e308",
           "5e-324", "1e-300", "nan", "inf", "-inf", "1" + "0" * 400, "0.01,1e-2", "1,1.0001",
           "100,2000", "+srs,srs", "[0.5]", "0,0.5,1", "rk4", "euler", "linear", "phantom",
           "1dof", "wrist", "finger", "elbow", "log", "0x10", "1_000", " 3 ", "1,", ",", "a,b"]

numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                    st.integers(-10**30, 10**30).map(str),
                    st.floats(1e-6, 10.0).map(lambda x: f"{x:.3g}"))
values = st.one_of(st.sampled_from(SPECIAL), numbers,
                   st.lists(numbers, min_size=1, max_size=4).map(",".join),
                   st.text(max_size=12))


def _keys(name):
    fields = list(config_fields(EXPERIMENTS[name].config_cls))
    return st.one_of(st.sampled_from(fields), st.sampled_from(fields), st.text(max_size=10))


toml_values = st.recursive(
    st.one_of(st.floats(allow_nan=True), st.integers(-10**400, 10**400), st.text(max_size=8),
              st.booleans()),
    lambda inner: st.one_of(st.lists(inner, max_size=3),
                            st.dictionaries(st.text(max_size=5), inner, max_size=2)),
    max_leaves=4)


@st.composite
def inputs(draw):
    name = draw(st.sampled_from(sorted(EXPERIMENTS)))
    keys = _keys(name)
    if name in TINY and draw(st.integers(0, 5)) == 0:  # a small run, perhaps mutated
        sets = TINY[name] + [f"{k}={v}" for k, v in
                             draw(st.lists(st.tuples(keys, values), max_size=1))]
        target = draw(st.sampled_from(["new", "prev", "new/deeper/run", "thesis", "."]))
        return name, sets, None, target
    sets = [f"{k}={v}" for k, v in draw(st.lists(st.tuples(keys, values), max_size=3))]
    if draw(st.booleans()):  # a bare or malformed --set
        sets.append(draw(st.text(max_size=8)))
    toml = None
    kind = draw(st.integers(0, 3))
    if kind == 0:
        toml = tomli_w.dumps(draw(st.dictionaries(keys, toml_values, max_size=3)))
    elif kind == 1:
        toml = draw(st.text(max_size=40))
    target = draw(st.one_of(st.sampled_from(TARGETS), st.sampled_from(TARGETS),
                            st.text(max_size=12)))
    return name, sets, toml, target


def _snapshot(root: Path) -> dict[str, bytes]:
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in filenames + [d for d in dirnames if os.path.islink(os.path.join(dirpath, d))]:
            p = Path(dirpath, name)
            out[str(p.relative_to(root))] = (b"->" + os.readlink(p).encode() if p.is_symlink()
                                             else p.read_bytes())
    return out


def _tree() -> Path:
    root = Path(tempfile.mkdtemp(prefix="testbed-fuzz-"))
    work = root / "work"
    (work / "thesis").mkdir(parents=True)
    (work / "thesis" / "chapter1.tex").write_text("years of work\n")
    (work / "results.csv").write_text("a,b\n1,2\n")
    (work / "prev").mkdir()
    (work / "prev" / MARKER).write_text("haptic testbed run folder\n")
    (work / "prev" / "summary.json").write_text("{}\n")
    for link, target in (("link-dir", "thesis"), ("link-file", "results.csv"),
                         ("link-cwd", "."), ("link-prev", "prev")):
        (work / link).symlink_to(target)
    (root / "outside.txt").write_text("beside the working folder\n")
    return work


TRIED = {"inputs": 0, "accepted": 0}


@settings(max_examples=200, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                 HealthCheck.data_too_large, HealthCheck.filter_too_much])
@given(case=inputs())
def test_fuzz_the_command_line(monkeypatch, case):
    name, sets, toml, target = case
    for kind, budget in FUZZ_BUDGETS.items():
        monkeypatch.setitem(config_module.BUDGETS, kind, budget)
    work = _tree()
    root = work.parent
    before = _snapshot(root)
    argv = ["run", name, *[a for s in sets for a in ("--set", s)]]
    if toml is not None:
        (root / "c.toml").write_text(toml)
        before = _snapshot(root)
        argv += ["--config", str(root / "c.toml")]
    argv += ["--out", target]
    cwd = os.getcwd()
    err, out = io.StringIO(), io.StringIO()
    try:
        os.chdir(work)
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            code = main(argv)
        after = _snapshot(root)
        TRIED["inputs"] += 1
        TRIED["accepted"] += code == 0
        assert code in (0, 1, 2), (argv, code, err.getvalue())
        lines = err.getvalue().strip().splitlines()
        assert len(lines) <= 3 and "Traceback" not in err.getvalue(), (argv, err.getvalue())
        replaced = None
        if code == 0:
            run = Path(os.path.abspath(target))
            assert (run / MARKER).is_file() and (run / "summary.json").is_file(), argv
            replaced = str(run.relative_to(root))
        for path, content in before.items():  # every sentinel intact (a replaced run aside)
            if replaced is None or not (path == replaced or path.startswith(replaced + "/")):
                assert after.get(path) == content, (argv, path, err.getvalue())
        new = {p for p in after if p not in before}
        if replaced is None:
            assert not new, (argv, sorted(new), err.getvalue())
        else:
            assert all(p.startswith(replaced + "/") for p in new), (argv, sorted(new))
        leftovers = [p for p in after if any(s in p for s in (".tmp-", ".lock", ".partial/",
                                                               ".old-", "MUJOCO_LOG"))]
        assert not leftovers, (argv, leftovers)
    finally:
        os.chdir(cwd)
        shutil.rmtree(root, ignore_errors=True)


def test_fuzz_report():
    """How many inputs the fuzz test tried (run after it; shown with ``pytest -s``)."""
    print(f"\nfuzz: {TRIED['inputs']} inputs tried, {TRIED['accepted']} ran to a run folder")
