"""Reliability: runs are deterministic, and sweeps survive SIGINT and SIGKILL and resume.

The only fields allowed to differ between two runs of the same config are those whose names end
in ``wall_time_s``; everything else (traces, rows, summaries) must agree bit for bit.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from experiments.cli import main
from experiments.framework.children import beside
from experiments.framework.jsonvalues import jsonable
from experiments.framework.sweep import (
    Checkpoints,
    checkpoint_folder,
    run_jobs,
    worker_pool,
)
from experiments.framework.trace import Trace
from experiments.integrator_study.config import IntegratorStudyConfig
from experiments.integrator_study.run import study_rows

ROOT = Path(__file__).resolve().parents[3]
ELBOW = ["--set", "cocontraction=0,1", "--set", "phase_duration_s=2.5", "--set",
         "ramp_period_s=2.5", "--set", "settle_s=1.0"]
#: A small study through the command line: 5 methods x 2 tendons x 1 timestep = 10 runs.
STUDY = ["--set", "timesteps_s=0.01", "--set", "phase_duration_s=3", "--set", "workers=2"]
STUDY_RUNS = 10
SMALL = dict(methods=("euler", "rk4"), timesteps_s=(0.005, 0.01), tendons=("linear",),
             phase_duration_s=3.0)


def without_wall_times(value):
    """``value`` with every dict key ending in ``wall_time_s`` dropped, recursively."""
    if isinstance(value, dict):
        return {k: without_wall_times(v) for k, v in value.items()
                if not k.endswith("wall_time_s")}
    if isinstance(value, list | tuple):
        return [without_wall_times(v) for v in value]
    return value


def read_json(path: Path):
    return json.loads(path.read_text())


def assert_same_traces(a: dict, b: dict):
    assert a.keys() == b.keys()
    for label in a:
        np.testing.assert_array_equal(a[label].time_s, b[label].time_s, err_msg=str(label))
        assert a[label].names == b[label].names
        for name in a[label].names:
            np.testing.assert_array_equal(a[label][name], b[label][name], err_msg=str(label))


def assert_same_study_folder(a: Path, b: Path):
    assert without_wall_times(read_json(a / "rows.json")) == \
        without_wall_times(read_json(b / "rows.json"))
    assert without_wall_times(read_json(a / "summary.json")) == \
        without_wall_times(read_json(b / "summary.json"))
    for name in ("answer.txt", "config.toml"):
        assert (a / name).read_text() == (b / name).read_text(), name


def siblings(out: Path) -> list[str]:
    """Everything beside ``out`` that belongs to it (the folder, its temp folders, its store)."""
    return sorted(p.name for p in out.parent.iterdir()
                  if p.name == out.name or p.name.startswith(f".{out.name}."))


# --- the store and the job runner ---------------------------------------------------------------


def _square(job):
    return {"x": job, "x2": job * job, "nan": float("nan")}, None


def test_run_jobs_keeps_job_order_and_resumes(tmp_path):
    store = Checkpoints(tmp_path / ".s.partial", "k1")
    keys = [f"p{i}" for i in range(6)]
    order = [5, 3, 1, 0, 2, 4]
    first = run_jobs(_square, list(range(6)), keys, workers=2, checkpoints=store, order=order,
                     progress=False)
    assert [r["x"] for r, _ in first] == list(range(6))
    assert np.isnan(first[2][0]["nan"])  # the store keeps NaN
    assert store.keys() == sorted(keys)
    (store.path / "p4.json").unlink()
    again = run_jobs(_square, list(range(6)), keys, workers=1, checkpoints=store,
                     progress=False)
    assert json.dumps(again) == json.dumps(first)
    # Another configuration starts afresh and removes the old one's points.
    other = Checkpoints(tmp_path / ".s.partial", "k2")
    assert other.keys() == [] and not store.path.exists()
    with pytest.raises(ValueError, match="unique key"):
        run_jobs(_square, [1, 2], ["a", "a"])
    with pytest.raises(ValueError, match="checkpoint key"):
        other.save("../evil", {})


def _fail_on_three(job):
    if job == 3:
        raise ValueError("job 3 failed")
    return _square(job)


def test_a_failing_job_stops_the_sweep_and_keeps_the_finished_points(tmp_path):
    store = Checkpoints(tmp_path / ".s.partial", "k1")
    with pytest.raises(ValueError, match="job 3 failed"):
        run_jobs(_fail_on_three, list(range(4)), [f"p{i}" for i in range(4)], workers=2,
                 checkpoints=store, progress=False)
    assert "p3" not in store.keys() and set(store.keys()) <= {"p0", "p1", "p2"}
    assert all(store.load(k)[0]["x2"] == int(k[1:]) ** 2 for k in store.keys())


def _square_where(job):
    record, trace = _square(job)
    return {**record, "pid": os.getpid()}, trace


def _without_pid(results):
    return [{k: v for k, v in r.items() if k != "pid"} for r, _ in results]


def test_a_worker_pool_serves_every_sweep_of_its_block_with_the_same_results():
    """Two sweeps in one ``worker_pool`` run on the same two workers and return what a fresh
    pool per sweep and a serial run return; outside the block each sweep has its own."""
    jobs_a, jobs_b = list(range(5)), [2.5, -1.0, 7.0]
    keys_a, keys_b = [f"a{i}" for i in jobs_a], [f"b{i}" for i in range(3)]
    with worker_pool(2) as pool:
        a = run_jobs(_square_where, jobs_a, keys_a, workers=2, progress=False)
        b = run_jobs(_square_where, jobs_b, keys_b, workers=2, progress=False)
        assert pool.sweeps == 2
    assert pool.pool is None  # ended with the block
    pids = {r["pid"] for r, _ in a + b}
    assert len(pids) <= 2 and os.getpid() not in pids
    fresh_a = run_jobs(_square_where, jobs_a, keys_a, workers=2, progress=False)
    fresh_b = run_jobs(_square_where, jobs_b, keys_b, workers=2, progress=False)
    assert not {r["pid"] for r, _ in fresh_a} & {r["pid"] for r, _ in fresh_b}
    serial = run_jobs(_square_where, jobs_a, keys_a, workers=1, progress=False)
    assert json.dumps(_without_pid(a)) == json.dumps(_without_pid(fresh_a)) == \
        json.dumps(_without_pid(serial))
    assert json.dumps(_without_pid(b)) == json.dumps(_without_pid(fresh_b))
    assert [r["x2"] for r, _ in b] == [6.25, 1.0, 49.0]


def test_a_failed_sweep_ends_the_pool_and_the_next_sweep_starts_another():
    with worker_pool(2) as pool:
        with pytest.raises(ValueError, match="job 3 failed"):
            run_jobs(_fail_on_three, list(range(4)), [f"p{i}" for i in range(4)], workers=2,
                     progress=False)
        assert pool.pool is None
        again = run_jobs(_square, list(range(4)), [f"p{i}" for i in range(4)], workers=2,
                         progress=False)
        assert [r["x2"] for r, _ in again] == [0, 1, 4, 9]
        with pytest.raises(ValueError, match="workers=0"):
            with worker_pool(0):
                pass


def _pid_after(seconds, path=None):
    if path is not None:
        Path(path).write_text(str(os.getpid()))
    time.sleep(seconds)
    return os.getpid()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_beside_computes_in_another_process_or_here_and_returns_the_same():
    with beside(_square, 3) as result:
        record, trace = result()
    assert (record["x2"], trace) == (9, None)
    with beside(_pid_after, 0.0) as result:
        assert result() != os.getpid()  # a forked worker
    calls = []

    def here(x):
        calls.append(os.getpid())
        return x * 2

    with beside(here, 4, parallel=False) as result:
        assert calls == []  # not before it is asked for
        assert (result(), result()) == (8, 8)
    assert calls == [os.getpid()]  # once, in this process


def test_beside_raises_what_its_worker_raised():
    with pytest.raises(ValueError, match="job 3 failed"):
        with beside(_fail_on_three, 3) as result:
            result()


def test_leaving_beside_early_ends_its_worker(tmp_path):
    """A block left before the result (an exception, an interruption) leaves no worker
    computing."""
    path = tmp_path / "pid"
    with pytest.raises(RuntimeError, match="left early"):
        with beside(_pid_after, 60.0, path):
            deadline = time.monotonic() + 30
            while not path.exists() and time.monotonic() < deadline:
                time.sleep(0.02)
            raise RuntimeError("left early")
    pid = int(path.read_text())
    deadline = time.monotonic() + 10
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(pid)


def _imported_here(name):
    import sys

    return name in sys.modules, os.getpid()


def test_later_jobs_go_to_the_same_worker_after_the_first():
    """``submit``: the worker that computed ``fn`` runs the later job, with what ``fn``
    imported (the onset's figures after its predictions)."""
    with beside(_pid_after, 0.0) as result:
        assert result.parallel
        first = result()
        assert result.submit(_pid_after, 0.0).result() == first
        assert result.submit(_imported_here, "time").result() == (True, first)
    with beside(_square, 2, parallel=False) as here:
        assert not here.parallel
        with pytest.raises(RuntimeError, match="no worker to submit to"):
            here.submit(_square, 3)


def test_leaving_beside_with_a_later_job_running_ends_its_worker(tmp_path):
    """The block left while a submitted job still runs (the writers' failure here) ends the
    worker rather than waiting for it."""
    path = tmp_path / "pid"
    started = time.monotonic()
    with beside(_pid_after, 0.0) as result:
        result()
        result.submit(_pid_after, 60.0, path)
        deadline = time.monotonic() + 30
        while not path.exists() and time.monotonic() < deadline:
            time.sleep(0.02)
    pid = int(path.read_text())
    deadline = time.monotonic() + 10
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(pid) and time.monotonic() - started < 40


# --- determinism --------------------------------------------------------------------------------


def test_elbow_twice_is_bit_identical(tmp_path):
    runs = [tmp_path / "a", tmp_path / "b"]
    for out in runs:
        assert main(["run", "elbow-cocontraction", *ELBOW, "--out", str(out)]) == 0
    with np.load(runs[0] / "trace.npz") as a, np.load(runs[1] / "trace.npz") as b:
        assert sorted(a.files) == sorted(b.files) and "angle" in a.files
        for name in a.files:
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    summaries = [read_json(out / "summary.json") for out in runs]
    assert "wall_time_s" in summaries[0] and "total_wall_time_s" in summaries[0]
    assert without_wall_times(summaries[0]) == without_wall_times(summaries[1])


def test_study_serial_parallel_and_resumed_are_bit_identical(tmp_path):
    serial = study_rows(IntegratorStudyConfig(**SMALL, workers=1), progress=False)
    store = tmp_path / ".study.partial"
    parallel = study_rows(IntegratorStudyConfig(**SMALL, workers=2), progress=False,
                          checkpoint_dir=store)
    assert without_wall_times(serial[0]) == without_wall_times(parallel[0])
    assert without_wall_times(serial[1]) == without_wall_times(parallel[1])
    assert_same_traces(serial[2], parallel[2])
    # Resume from a store that lost half its points: the kept ones are loaded, not rerun
    # (a rerun would not reproduce their wall times), and the result is the same.
    (points,) = [p for p in store.iterdir() if p.is_dir()]
    kept = sorted(points.glob("*.json"))[::2]
    for f in sorted(points.glob("*.json")):
        if f not in kept:
            f.unlink()
    resumed = study_rows(IntegratorStudyConfig(**SMALL, workers=1), progress=False,
                         checkpoint_dir=store)
    assert without_wall_times(resumed[0]) == without_wall_times(serial[0])
    assert_same_traces(resumed[2], serial[2])
    by_label = {(r["tendon"], r["method"], r["timestep_s"]): r for r in resumed[0]}
    for f in kept:
        row = read_json(f)
        assert by_label[(row["tendon"], row["method"], row["timestep_s"])] == row
    # A different config does not reuse them, and replaces them.
    kept_wall_times = {read_json(f)["wall_time_s"] for f in kept}
    changed = study_rows(IntegratorStudyConfig(**{**SMALL, "timesteps_s": (0.01,)}, workers=1),
                         progress=False, checkpoint_dir=store)
    assert not {r["wall_time_s"] for r in changed[0]} & kept_wall_times
    assert not points.exists() and len(list(store.glob("*/*.json"))) == 2


# --- interrupted command-line sweeps ------------------------------------------------------------


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("reference") / "study"
    assert main(["run", "integrator-study", *STUDY, "--out", str(out)]) == 0
    return out


def _default_sigint() -> None:
    """In the study's process: SIGINT as an interactive shell leaves it. A test runner started
    in the background inherits SIGINT ignored, Python keeps an inherited SIG_IGN, and the study
    would then run to its end under Ctrl-C.

    And the study at a low priority (nice 10): its ten points take about 0.3 s of CPU, so on a
    loaded machine a test process descheduled for that long after the first checkpoint would
    signal a study that has already finished (exit 0, seen once in CI and twice under load);
    niced, the study waits for the CPU behind the test instead."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    os.nice(10)


def _start_study(out: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "experiments.cli", "run", "integrator-study", *STUDY,
         "--out", str(out)], cwd=ROOT, start_new_session=True, stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)


def _point_files(store: Path) -> list[Path]:
    """The finished points' records (``.NAME.XXXX.json`` are files being written)."""
    return [f for f in store.glob("*/*.json") if not f.name.startswith(".")]


def _wait_for_points(proc: subprocess.Popen, store: Path, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not _point_files(store):
        assert proc.poll() is None, f"study ended before a checkpoint: {proc.communicate()}"
        assert time.monotonic() < deadline, "no checkpoint within the timeout"
        time.sleep(0.005)


def _live_members(pgid: int) -> list[int]:
    """Processes of group ``pgid`` that are still running (zombies are dead)."""
    live = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(fields[2]) == pgid and fields[0] not in "ZX":
            live.append(int(stat.parent.name))
    return live


def _end_group(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(timeout=30)


def _points(store: Path) -> dict[str, dict]:
    """Every point in the store, each checked whole: its record and its trace load."""
    out = {}
    for f in _point_files(store):
        out[f.stem] = read_json(f)
        assert len(Trace.load(f.with_suffix(".npz"))["angle"]) > 0
    return out


def _resume_and_check(out: Path, before: dict[str, dict], uninterrupted: Path) -> None:
    assert 0 < len(before) < STUDY_RUNS, "interrupted too late to test resuming"
    proc = subprocess.run([sys.executable, "-m", "experiments.cli", "run", "integrator-study",
                           *STUDY, "--out", str(out)], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert f"{len(before)} of {STUDY_RUNS} points loaded" in proc.stderr
    assert siblings(out) == [out.name]  # no store, no temporary folder left
    # The checkpointed runs were loaded, not recomputed: their wall times are the stored ones.
    rows = {(r["tendon"], r["method"], r["timestep_s"]): r for r in read_json(out / "rows.json")}
    for row in before.values():
        assert rows[(row["tendon"], row["method"], row["timestep_s"])] == jsonable(row)
    assert_same_study_folder(out, uninterrupted)


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_sigkill_leaves_no_folder_and_resumes(tmp_path, uninterrupted):
    out = tmp_path / "study"
    store = checkpoint_folder(out)
    proc = _start_study(out)
    try:
        _wait_for_points(proc, store)
        os.kill(proc.pid, signal.SIGKILL)
        assert proc.wait(timeout=30) == -signal.SIGKILL
        deadline = time.monotonic() + 10.0
        while _live_members(proc.pid):  # the workers die with the main process
            assert time.monotonic() < deadline, f"orphan workers {_live_members(proc.pid)}"
            time.sleep(0.05)
    finally:
        _end_group(proc)
    assert not out.exists()
    before = _points(store)
    _resume_and_check(out, before, uninterrupted)


def test_sigint_exits_130_keeps_store_and_resumes(tmp_path, uninterrupted):
    out = tmp_path / "study"
    store = checkpoint_folder(out)
    proc = _start_study(out)
    try:
        _wait_for_points(proc, store)
        os.killpg(proc.pid, signal.SIGINT)  # as Ctrl-C does: the whole process group
        at_signal = len(_point_files(store)) if store.is_dir() else "no store"
        _, err = proc.communicate(timeout=60)
    finally:
        _end_group(proc)
    assert proc.returncode == 130, (f"points when signalled: {at_signal}", err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "interrupted" in lines[0] and str(out) in lines[0], err
    assert siblings(out) == [store.name]  # no run folder, no temporary folder
    before = _points(store)
    _resume_and_check(out, before, uninterrupted)
