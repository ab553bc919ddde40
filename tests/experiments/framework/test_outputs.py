"""Answer first: a run's table is given before its figures are drawn, the run folder appears
only once they are written, and ``figures=False`` (``--no-figures``) writes none and says so.

The experiment here is a small one of this module's own (a damped oscillator's decay time,
against its closed form), so the order of events is seen without a simulation; the onset's
own run is held to the same order in ``tests/experiments/onset/test_onset.py``.
"""

from __future__ import annotations

import errno
import json
import math
import os
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from experiments.cli import main
from experiments.framework.errors import describe
from experiments.framework.experiment import Experiment
from experiments.framework.outpath import MARKER, has_manifest
from experiments.framework.outputs import Outputs, WriterFailed
from experiments.framework.session import run_experiment

EVENTS: list[tuple[str, bool]] = []  # (event, whether the run folder existed then)


@dataclass(frozen=True)
class DecayConfig:
    """A mass on a spring and damper: ``m x'' + b x' + k x = 0``."""

    mass_kg: float = 1.0
    damping_ns_m: float = 0.4
    stiffness_n_m: float = 100.0


def decay_run(config: DecayConfig, folder: Path, *, spawn: bool = False,
              outputs: Outputs) -> dict:
    """The envelope's time constant ``2 m / b`` (s) and the damped frequency (Hz)."""
    tau = 2 * config.mass_kg / config.damping_ns_m
    w0 = math.sqrt(config.stiffness_n_m / config.mass_kg)
    freq = math.sqrt(w0 ** 2 - tau ** -2) / (2 * math.pi)
    drawn = outputs.later("figures", ("decay.txt",), _draw, folder / "decay.txt", tau)
    return {"status": "ok", "time_constant_s": tau, "frequency_hz": freq,
            "figure": "decay.txt" if drawn else None}


def _draw(path: Path, tau: float) -> None:
    EVENTS.append(("figures", _out_exists()))
    if getattr(_draw, "interrupt", False):
        raise KeyboardInterrupt
    path.write_text(f"time constant {tau} s\n")


def headline(summary: dict) -> list:
    return [("time constant", summary["time_constant_s"], "s")]


DECAY = Experiment("decay", "a damped oscillator's decay", f"{__name__}:DecayConfig",
                   f"{__name__}:decay_run", f"{__name__}:headline", answer_first=True)
OUT: list[Path] = []


def _out_exists() -> bool:
    return OUT[0].exists()


@pytest.fixture
def out(tmp_path):
    EVENTS.clear()
    OUT[:] = [tmp_path / "runs" / "decay"]
    _draw.interrupt = False
    yield OUT[0]
    _draw.interrupt = False


def _answer(summary: dict) -> None:
    EVENTS.append(("answer", _out_exists()))


def test_the_answer_comes_before_the_figures_and_the_folder_after_both(out):
    summary = run_experiment(DECAY, DecayConfig(), out, answer=_answer)
    assert EVENTS == [("answer", False), ("figures", False)]
    assert summary["time_constant_s"] == pytest.approx(5.0)  # 2 m / b
    assert summary["frequency_hz"] == pytest.approx(math.sqrt(100 - 0.04) / (2 * math.pi))
    files = json.loads((out / MARKER).read_text())["files"]
    assert "decay.txt" in files and (out / "decay.txt").is_file()
    stored = json.loads((out / "summary.json").read_text())
    assert "skipped_files" not in stored and stored["figure"] == "decay.txt"
    assert set(stored["outputs_wall_time_s"]) == {"figures"}
    assert stored["answer_wall_time_s"] <= stored["total_wall_time_s"]


def test_interrupted_while_drawing_leaves_no_run_folder(out):
    _draw.interrupt = True
    with pytest.raises(KeyboardInterrupt):
        run_experiment(DECAY, DecayConfig(), out, answer=_answer)
    assert EVENTS == [("answer", False), ("figures", False)]
    assert not out.parent.exists()  # nor a temporary folder: the parents it made are gone


def test_without_figures_none_is_drawn_and_the_summary_and_manifest_say_so(out):
    summary = run_experiment(DECAY, DecayConfig(), out, figures=False, answer=_answer)
    assert EVENTS == [("answer", False)]
    assert summary["skipped_files"] == ["decay.txt"] and summary["figure"] is None
    assert has_manifest(out)
    assert json.loads((out / MARKER).read_text())["files"] == ["config.toml", "summary.json"]
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "config.toml", "summary.json"]


def test_figures_false_is_refused_for_an_experiment_that_draws_during_its_run(tmp_path):
    legacy = Experiment("decay", "", DECAY.config, DECAY.runner, DECAY.headliner)
    with pytest.raises(ValueError, match="draws its figures during its run"):
        run_experiment(legacy, DecayConfig(), tmp_path / "r", figures=False)
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("argv, says", [
    (["run", "pole-direction", "--no-figures"], "--no-figures: pole-direction draws its "
                                                 "figures during its run; allowed for onset"),
    (["run", "onset", "--no-figures", "--spawn"], "--no-figures with --spawn"),
])
def test_the_command_line_refuses_no_figures_where_it_cannot_apply(capsys, tmp_path, argv,
                                                                   says):
    out = tmp_path / "r"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith(f"testbed: error: {says}"), err
    assert not out.exists()


# --- writers side by side: the last queued here, the others in forked children -------------


def _write_pid(path: Path, order: list | None = None) -> None:
    path.write_text(str(os.getpid()))
    if order is not None:
        order.append(path.name)  # in a child, its own copy of the list


def test_writers_side_by_side_write_every_file_the_last_one_here(tmp_path):
    out = Outputs(tmp_path, processes=3)
    for name, label in (("a", "figures"), ("b", "figures"), ("c", "recording")):
        out.later(label, (name,), _write_pid, tmp_path / name)
    out.finish()
    pids = {name: int((tmp_path / name).read_text()) for name in "abc"}
    assert pids["c"] == os.getpid()  # the last queued (a recording that may stream) here
    assert len({pids["a"], pids["b"], os.getpid()}) == 3  # one child each
    assert out.used_processes == 3 and set(out.timings) == {"figures", "recording"}
    # two processes: the first writer in a child, the last two here (this process starts its
    # group at once; the onset queues its heaviest writer first), in the order queued
    two = Outputs(tmp_path, processes=2)
    order = []
    for name in "abc":
        two.later("figures", (name,), _write_pid, tmp_path / name, order)
    two.finish()
    pids = {name: int((tmp_path / name).read_text()) for name in "abc"}
    assert os.getpid() == pids["b"] == pids["c"] != pids["a"] and two.used_processes == 2
    assert order == ["b", "c"]  # here, in the order queued


def _finish_two(folder: Path) -> None:
    out = Outputs(folder, processes=2)
    for name in "ab":
        out.later("figures", (name,), _write_pid, folder / name)
    out.finish()
    (folder / "used").write_text(str(out.used_processes))


def test_in_a_daemonic_process_which_may_not_fork_the_writers_run_there(tmp_path):
    """A pool's worker (daemonic) may have no children: its writers run in it, in order."""
    import multiprocessing

    worker = multiprocessing.get_context("fork").Process(target=_finish_two, args=(tmp_path,),
                                                         daemon=True)
    worker.start()
    worker.join()
    assert worker.exitcode == 0
    assert (tmp_path / "a").read_text() == (tmp_path / "b").read_text() == str(worker.pid)
    assert (tmp_path / "used").read_text() == "1"


def test_a_helper_takes_the_first_writers_and_the_last_stays_here(tmp_path):
    """With a helper (the run's early worker) and two processes: every writer but the last
    in the helper, in the order queued, the last here; no child is forked."""
    from experiments.framework.children import beside

    with beside(os.getpid) as helper:
        out = Outputs(tmp_path, processes=2, helper=helper)
        for name, label in (("a", "figures"), ("b", "figures"), ("c", "recording")):
            out.later(label, (name,), _write_pid, tmp_path / name)
        out.finish()
        pids = {name: int((tmp_path / name).read_text()) for name in "abc"}
        assert pids["a"] == pids["b"] == helper() != os.getpid() == pids["c"]
        assert out.used_processes == 2 and set(out.timings) == {"figures", "recording"}
        # one process: no helper, all here; one writer: here
        for processes, names in ((1, "de"), (2, "f")):
            alone = Outputs(tmp_path, processes=processes, helper=helper)
            for name in names:
                alone.later("figures", (name,), _write_pid, tmp_path / name)
            alone.finish()
            assert {int((tmp_path / n).read_text()) for n in names} == {os.getpid()}
    with beside(os.getpid, parallel=False) as computed_here:  # no worker: as without
        assert Outputs(tmp_path, processes=2, helper=computed_here).helper is None


@pytest.mark.parametrize("writer, raised, says", [
    ("_no_space", OSError, "No space left on device: "),
    ("_unpicklable", WriterFailed, "writing the figures failed: "),
    ("_dies", WriterFailed, "the helper process writing the figures ended before"),
])
def test_a_writer_that_fails_in_the_helper_fails_the_finish_with_one_line(tmp_path, writer,
                                                                          raised, says):
    from experiments.framework.children import beside

    fn = globals()[writer]
    args = (tmp_path / "a.png",) if writer == "_no_space" else ()
    with pytest.raises(raised) as caught, beside(os.getpid) as helper:
        out = Outputs(tmp_path, processes=2, helper=helper)
        out.later("figures", (), fn, *args)
        out.later("recording", ("r",), _write_pid, tmp_path / "r")
        out.finish()
    code, message = describe(caught.value)
    assert code == 1 and "\n" not in message and message.startswith(says), message
    assert int((tmp_path / "r").read_text()) == os.getpid()  # this process's writer ran
    if raised is OSError:
        assert caught.value.errno == errno.ENOSPC and "helper process" in str(
            caught.value.__notes__)


def _no_space(path: Path) -> None:
    path.write_text("half")
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))


class _Unpicklable(RuntimeError):
    def __init__(self, what):
        super().__init__(what)
        self.lock = threading.Lock()  # cannot be pickled, so cannot be sent back


def _unpicklable() -> None:
    raise _Unpicklable("the figure's own error")


def _dies() -> None:
    os._exit(3)


@pytest.mark.parametrize("writer, args, raised, says", [
    (_no_space, ("a.png",), OSError, "No space left on device: "),
    (_unpicklable, (), WriterFailed, "writing the figures failed: "),
    (_dies, (), WriterFailed, "the process writing the figures ended (exit code 3) before"),
])
def test_a_writer_that_fails_in_a_child_fails_the_finish_with_one_line(tmp_path, writer, args,
                                                                       raised, says):
    out = Outputs(tmp_path, processes=2)
    out.later("figures", (), writer, *(tmp_path / a for a in args))
    out.later("recording", ("r",), _write_pid, tmp_path / "r")
    with pytest.raises(raised) as caught:
        out.finish()
    code, message = describe(caught.value)
    assert code == 1 and "\n" not in message and message.startswith(says), message
    if raised is OSError:  # the child's own exception: its errno and file come back
        assert caught.value.errno == errno.ENOSPC and caught.value.filename.endswith("a.png")
    if writer is _unpicklable:
        assert "_Unpicklable: the figure's own error" in message


def _fail_here() -> None:
    raise ValueError("the recording failed")


def _record_pid_then_wait(path: Path) -> None:
    path.write_text(str(os.getpid()))
    time.sleep(60)
    (path.parent / "late").write_text("written after the run failed")


def test_when_this_process_writer_fails_the_children_are_ended_first(tmp_path):
    out = Outputs(tmp_path, processes=2)
    out.later("figures", (), _record_pid_then_wait, tmp_path / "child")
    out.later("recording", (), _wait_for_then_fail, tmp_path / "child")
    with pytest.raises(ValueError, match="the recording failed"):
        out.finish()
    pid = int((tmp_path / "child").read_text())
    with pytest.raises(ProcessLookupError):  # ended and reaped, not left writing
        os.kill(pid, 0)
    assert not (tmp_path / "late").exists()


def _wait_for_then_fail(path: Path) -> None:
    for _ in range(3000):  # until the child has started its writer (30 s at most)
        if path.exists() and path.read_text():
            break
        time.sleep(0.01)
    _fail_here()


@dataclass(frozen=True)
class PooledDecayConfig(DecayConfig):
    """:class:`DecayConfig` with the ``workers`` key of a sweep: its writers run side by
    side (:func:`experiments.framework.session.writer_processes`)."""

    workers: int = 2


def pooled_decay_run(config, folder: Path, *, spawn: bool = False, outputs: Outputs) -> dict:
    summary = decay_run(config, folder, outputs=outputs)  # its figure: in a child
    outputs.later("recording", ("decay.rrd",), _record, folder / "decay.rrd")  # here
    return summary


def _record(path: Path) -> None:
    path.write_text(str(os.getpid()))


POOLED = Experiment("decay", "a damped oscillator's decay", f"{__name__}:PooledDecayConfig",
                    f"{__name__}:pooled_decay_run", f"{__name__}:headline", answer_first=True)


def test_a_run_whose_writers_run_side_by_side(out):
    summary = run_experiment(POOLED, PooledDecayConfig(), out, answer=_answer)
    assert summary["outputs_processes"] == 2
    assert EVENTS == [("answer", False)]  # the figure was drawn in a child: its event is there
    assert int((out / "decay.rrd").read_text()) == os.getpid()
    assert (out / "decay.txt").read_text() == "time constant 5.0 s\n"
    stored = json.loads((out / "summary.json").read_text())
    assert set(stored["outputs_wall_time_s"]) == {"figures", "recording"}
    assert stored["outputs_total_wall_time_s"] <= stored["total_wall_time_s"]
    assert json.loads((out / MARKER).read_text())["files"] == [
        "config.toml", "decay.rrd", "decay.txt", "summary.json"]


@pytest.mark.parametrize("fails", ["no space", "interrupt"])
def test_a_writer_failing_in_a_child_leaves_no_run_folder(out, monkeypatch, fails):
    if fails == "interrupt":
        _draw.interrupt = True
        raised = KeyboardInterrupt
    else:
        monkeypatch.setattr(sys.modules[__name__], "_draw", _no_space_draw)
        raised = OSError
    with pytest.raises(raised):
        run_experiment(POOLED, PooledDecayConfig(), out, answer=_answer)
    assert not out.parent.exists()  # nor a temporary folder: the parents it made are gone


def _no_space_draw(path: Path, tau: float) -> None:
    _no_space(path)
