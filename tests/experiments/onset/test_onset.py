"""``testbed run onset``: the co-contraction at which the servo loop on the PHANToM oscillates.

Tolerance sim vs theory (measured): with the defaults both bisections stop at a bracket of
width 1/160 < ``tolerance`` = 0.01 and land on the same bracket [0.575, 0.581]; the simulated
verdict resolves the spectral radius to about ``growth_rate_tolerance_per_s * T`` = 1e-6 (``T`` =
1 ms the servo period), and the radius changes by 2.9e-3 per unit of co-contraction
at the onset, so the verdict's own blur is ~0.0003 in level. The test allows ``tolerance``.
"""

import dataclasses
import json
import os
import time

import numpy as np
import pytest

from experiments.cli import main
from experiments.framework.config import build_config
from experiments.framework.recording import read_recording
from experiments.framework.trace import Trace
from experiments.onset.config import OnsetConfig
from experiments.onset.report import headline
from experiments.onset.run import run_onset
from experiments.scenes.phantom_loop import simulate_level, start_closed_loop
from experiments.scenes.phantom_loop_theory import (
    closed_loop,
    loop_gains,
    operating_point,
    spectral_radius,
    theory_at,
)
from phantom import coupled_layout
from phantom.catalog import substeps_per_period
from phantom.coupled_layout import CoupledLayout
from phantom.device.params import PhantomParams

FAST = dict(points=6, duration_s=2.5, verdict_settle_s=0.8, device="ideal")


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("onset")
    config = OnsetConfig(**FAST)
    return config, run_onset(config, folder), folder


def test_theory_spectral_radius_crosses_one_between_the_bracket(default_run):
    config, summary, _ = default_run
    lo, hi = summary["theory"]["bracket"]
    assert hi - lo <= config.tolerance
    r_lo, r_hi = summary["theory"]["spectral_radius_bracket"]
    assert r_lo < 1.0 < r_hi
    model = config.model()
    assert theory_at(config, model, lo)["spectral_radius"] == pytest.approx(r_lo)
    assert summary["onset_theory"] == 0.5 * (lo + hi)  # the midpoint, not an end


def test_simulated_onset_matches_theory(default_run):
    config, summary, _ = default_run
    assert summary["status"] == "ok" and summary["reason"] is None
    assert 0.0 < summary["onset_theory"] < 1.0
    assert abs(summary["onset_sim"] - summary["onset_theory"]) <= config.tolerance
    lo, hi = summary["simulation"]["bracket"]
    assert hi - lo <= config.tolerance


def test_relaxed_stable_tensed_oscillating(default_run):
    _, summary, _ = default_run
    relaxed, tensed = summary["points"][0], summary["points"][-1]
    assert relaxed["level"] == 0.0 and tensed["level"] == 1.0
    assert relaxed["status"] == "stable" and relaxed["spectral_radius"] < 1.0
    assert tensed["unstable"] and tensed["spectral_radius"] > 1.0
    # the oscillation is the loop's critical mode: the same frequency in both
    assert tensed["frequency_hz"] == pytest.approx(tensed["frequency_theory_hz"], rel=0.01)


def test_files_of_the_run(default_run):
    _, summary, folder = default_run
    trace = Trace.load(folder / "trace.npz")
    assert {"q1_below", "q1_above", "command_above"} <= set(trace.names)
    assert (summary["trace_runs"]["below"], summary["trace_runs"]["above"]) == tuple(
        summary["simulation"]["bracket"])
    assert (folder / "onset.png").stat().st_size > 0
    counts = read_recording(folder / "recording.rrd")
    assert counts["traces/q1/q1_above"] == len(trace)


def test_closed_loop_of_a_sampled_mass_spring():
    """The closed-loop map on a 1-DOF mass: stable for small K, unstable past the classic
    sampled-data limit (mass m, ZOH, d = 0, B = 0: any K > 0 is unstable without damping)."""
    h, m, b = 1e-4, 0.1, 0.5
    a = np.array([[1.0, h], [0.0, 1.0 - b * h / m]])
    bb = np.array([0.0, h / m])
    def rho(k):
        return max(abs(np.linalg.eigvals(closed_loop(a, bb, 0, substeps=10, gear=1.0,
                                                     stiffness=k, damping=0.0,
                                                     period_s=1e-3, delay_samples=0))))
    # Gil/Hulin: K_crit ~ 2 b / T = 1000 N/m at d = 0 (exact for m -> 0; here close)
    assert rho(500.0) < 1.0 < rho(1500.0)


#: where the watched writers below say what they saw: ``{"path": Path, "out": Path}``
_WATCH: dict = {}


def _watched(name: str, *args, **kwargs):
    """A writer of :mod:`experiments.onset.run` (``name``), after a line of what it saw (its
    process, the clock, whether the run folder was in place) in ``_WATCH["path"]``; module
    level, so it is pickled to the process that draws it."""
    import experiments.onset.run as onset_run

    with _WATCH["path"].open("a") as f:
        f.write(json.dumps([name, os.getpid(), time.monotonic(), _WATCH["out"].exists()])
                + "\n")
    return getattr(onset_run, f"_original_{name}")(*args, **kwargs)


def _watched_figure(*args, **kwargs):
    return _watched("onset_figure", *args, **kwargs)


def _watched_loops(*args, **kwargs):
    return _watched("_open_loop_figures", *args, **kwargs)


def test_cli_writes_its_folder_and_prints_the_table_before_drawing(tmp_path, capsys,
                                                                    monkeypatch):
    """The table is on stdout before the figures are drawn; the run folder is not yet in
    place then (its line comes last). With ``workers=2`` (the default) the open loops and
    ``onset.png`` are drawn in the process that made the predictions (it has imported
    python-control and matplotlib), the recording in this one, beside it."""
    import experiments.onset.run as onset_run
    from experiments.framework import headline as headline_module

    out = tmp_path / "onset"
    _WATCH.update(path=tmp_path / "seen.jsonl", out=out)
    for name, watched in (("onset_figure", _watched_figure),
                          ("_open_loop_figures", _watched_loops)):
        monkeypatch.setattr(onset_run, f"_original_{name}", getattr(onset_run, name),
                            raising=False)
        monkeypatch.setattr(onset_run, name, watched)
    answered = []
    text = headline_module.answer_text
    monkeypatch.setattr(headline_module, "answer_text",
                        lambda *a: answered.append(time.monotonic()) or text(*a))
    args = ["run", "onset", "--set", "points=3", "--set", "duration_s=2", "--set",
            "verdict_settle_s=0.8", "--out", str(out)]
    assert main(args) == 0
    seen = [json.loads(line) for line in _WATCH["path"].read_text().splitlines()]
    assert [name for name, *_ in seen] == ["_open_loop_figures", "onset_figure"]
    assert len({pid for _, pid, _, _ in seen}) == 1 and seen[0][1] != os.getpid()
    assert len(answered) == 1 and all(when > answered[0] for _, _, when, _ in seen)
    assert not any(existed for *_, existed in seen)
    printed = capsys.readouterr().out
    assert printed.startswith("onset: status ok: safe up to")
    assert printed.strip().splitlines()[-1] == f"run folder: {out.resolve()}"
    assert sorted(p.name for p in out.iterdir()) == [
        ".testbed-run", "bode.png", "config.toml", "nyquist.png", "onset.png", "recording.rrd",
        "summary.json", "trace.npz"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and len(summary["points"]) == 3
    assert summary["figure"] == "onset.png" and "skipped_files" not in summary
    assert set(summary["outputs_wall_time_s"]) == {"figures", "recording"}
    assert summary["outputs_processes"] == 2


def test_no_figures_writes_the_answer_and_data_only(tmp_path, capsys):
    """``--no-figures``: no figure and no recording, the manifest and the summary say so, and
    ``testbed show`` prints the table the run printed."""
    out = tmp_path / "onset"
    args = ["run", "onset", "--quiet", "--no-figures", "--set", "points=3", "--set",
            "duration_s=2", "--set", "verdict_settle_s=0.8", "--set", "cycle_check_s=0",
            "--set", "device=ideal", "--out", str(out)]
    assert main(args) == 0
    printed = capsys.readouterr().out
    names = ["config.toml", "summary.json", "trace.npz"]
    assert sorted(p.name for p in out.iterdir()) == [".testbed-run", *names]
    assert json.loads((out / ".testbed-run").read_text())["files"] == names
    summary = json.loads((out / "summary.json").read_text())
    assert summary["figure"] is None
    assert summary["skipped_files"] == ["bode.png", "nyquist.png", "onset.png",
                                        "recording.rrd"]
    assert summary["status"] == "ok" and summary["onset_sim"] is not None
    assert main(["show", str(out)]) == 0
    assert capsys.readouterr().out == printed


def test_the_sweep_needs_neither_matplotlib_rerun_nor_control():
    """The run module and a first closed-loop run import no plotting, recording or
    python-control (they come after the sweep: the predictions, then the figures)."""
    import subprocess
    import sys

    code = ("import sys; import experiments.onset.run; "
            "from experiments.onset.config import OnsetConfig; "
            "from experiments.scenes.phantom_loop import simulate_level; "
            "c = OnsetConfig(duration_s=1.0, verdict_settle_s=0.5); "
            "r = simulate_level(c, c.model(), 0.0); "
            "print('HEAVY', [m for m in ('matplotlib', 'rerun', 'control') "
            "if m in sys.modules], r['status'])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert "HEAVY [] stable" in out, out


def test_no_onset_reports_null_with_reason(tmp_path):
    config = OnsetConfig(stiffness_nm_rad=5.0, points=3, duration_s=2.0, verdict_settle_s=0.8)
    summary = run_onset(config, tmp_path)
    assert summary["onset_theory"] is None and summary["onset_sim"] is None
    assert summary["status"] == "no_onset"
    assert "stable up to co-contraction 1" in summary["reason"]
    assert summary["theory"]["reason"] == "linear theory: stable up to co-contraction 1"


def _critical_stiffness(config: OnsetConfig, level: float) -> float:
    """The spring's critical K (N m/rad) at ``level`` by bisection on the linear theory."""
    model = config.model()
    point = operating_point(config, model, level)
    lo, hi = 1.0, 1000.0
    while hi / lo > 1.0002:
        mid = (lo * hi) ** 0.5
        cfg = dataclasses.replace(config, stiffness_nm_rad=mid)
        lo, hi = (lo, mid) if spectral_radius(cfg, model, point)[0] > 1.0 else (mid, hi)
    return lo


def test_critical_stiffness_against_cocontraction_per_limb_and_coupling():
    """The theory behind the regression scenarios (README): through a weld co-contraction
    lowers every limb's critical K (its muscles damp negatively at the loop's frequency);
    behind the 200 N/m pad the finger's falls too, while the heavy elbow is ground whatever its
    muscles do (within 0.3 %), so it has no onset at any sane K."""
    def k(level, **kw):
        return _critical_stiffness(OnsetConfig(**kw), level)
    weld = dict(pad_stiffness_n_m=None)
    assert k(0.0, limb="wrist", **weld) > 1.5 * k(1.0, limb="wrist", **weld)
    assert k(0.0, limb="finger", **weld) > 1.1 * k(1.0, limb="finger", **weld)
    assert k(0.0, limb="elbow", **weld) > 1.4 * k(0.2, limb="elbow", **weld)
    assert k(0.0, limb="finger") > 1.3 * k(1.0, limb="finger")
    relaxed, tensed = k(0.0, limb="elbow"), k(1.0, limb="elbow")
    assert tensed == pytest.approx(relaxed, rel=3e-3)


def _theory_onset(config: OnsetConfig, tol: float = 2e-3) -> float:
    """The level where the linear theory's spectral radius crosses 1 (bisection)."""
    model = config.model()
    lo, hi = 0.0, 1.0
    assert spectral_radius(config, model, operating_point(config, model, lo))[0] < 1.0
    assert spectral_radius(config, model, operating_point(config, model, hi))[0] > 1.0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        unstable = spectral_radius(config, model, operating_point(config, model, mid))[0] > 1
        lo, hi = (lo, mid) if unstable else (mid, hi)
    return 0.5 * (lo + hi)


def test_default_physics_step_is_converged_for_the_onset():
    """The onset's default (RK4 at 1 ms) gives the onset of RK4 at 0.25 ms. A first-order
    integrator does not: implicitfast at 0.25 ms puts it 0.1 higher (its numerical damping,
    about w^2 h / 2 = 0.7 1/s at 12 Hz, outweighs the loop's margin), and at 0.5 ms, the
    scene's own default step, it hides the onset altogether (measured: 0.681 at 0.25 ms, 0.616
    at 0.125 ms, 0.595 at 0.0625 ms, converging at first order to RK4's 0.577)."""
    default = OnsetConfig()
    assert (default.integrator, default.timestep_s) == ("rk4", 1e-3)
    onset = _theory_onset(default)
    assert onset == pytest.approx(_theory_onset(dataclasses.replace(default, timestep_s=2.5e-4)),
                                  abs=4e-3)
    first_order = dataclasses.replace(default, integrator="implicitfast", timestep_s=2.5e-4)
    assert _theory_onset(first_order) > onset + 0.05


@pytest.mark.parametrize("lines", [2, 3])
def test_the_onset_figure_keeps_its_labels_inside_and_its_title_above(default_run, tmp_path,
                                                                      monkeypatch, lines):
    """The onset figure's fixed margins (:func:`experiments.onset.report.figure_margins`):
    every text drawn lies inside the figure and the title (two lines; three with a user's
    controller's arguments) above both axes and their titles; no label goes through
    mathtext (the log axis's are plain text, :mod:`experiments.framework.plots`)."""
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_agg import RendererAgg
    from matplotlib.mathtext import MathTextParser

    import experiments.framework.plots as plots
    import experiments.onset.report as report

    config, summary, _ = default_run
    if lines == 3:
        text = report.device_text
        monkeypatch.setattr(report, "device_text", lambda d: text(d) + "\nk_gain=0.5 N m/rad")
    kept, drawn, parsed, close = [], [], [], plt.close
    monkeypatch.setattr(plots.plt, "close", kept.append)  # pyplot's own: kept to look at
    parse, draw_text = MathTextParser.parse, RendererAgg.draw_text
    monkeypatch.setattr(MathTextParser, "parse",
                        lambda self, s, *a, **k: parsed.append(s) or parse(self, s, *a, **k))
    try:
        report.onset_figure(config, summary["points"], summary["theory"],
                            summary["simulation"], tmp_path / "onset.png",
                            predicted={"describing": summary["describing"],
                                       "independent": summary["independent"]},
                            device=summary["device"])
        fig, = kept
        monkeypatch.setattr(RendererAgg, "draw_text",
                            lambda self, gc, x, y, s, prop, angle, ismath=False, mtext=None:
                            drawn.append(mtext) or draw_text(self, gc, x, y, s, prop, angle,
                                                             ismath, mtext))
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        title = fig._suptitle.get_window_extent(renderer)
        assert fig.get_suptitle().count("\n") + 1 == lines and parsed == []
        for text in filter(None, drawn):
            box = text.get_window_extent(renderer)
            assert (box.x0 >= -1 and box.x1 <= fig.bbox.x1 + 1 and box.y0 >= -1
                    and box.y1 <= fig.bbox.y1 + 1), text.get_text()
        for ax in fig.axes:
            top = max(ax.bbox.y1, ax.title.get_window_extent(renderer).y1)
            assert title.y0 > top, (title.y0, top)
    finally:
        for fig in kept:
            close(fig)


def test_open_loop_closes_into_the_sampled_loop_and_figures_are_written(default_run):
    """``1 / (1 + L)`` of :func:`open_loop` has the poles of :func:`closed_loop`, so its
    Nyquist curve is the one of the loop the theory's spectral radius describes."""
    import control

    from experiments.scenes.phantom_loop_theory import open_loop

    config, summary, folder = default_run
    model = config.model()
    for level in summary["theory"]["bracket"]:
        point = operating_point(config, model, level)
        poles = control.feedback(open_loop(config, model, point), 1).poles()
        rho, _ = spectral_radius(config, model, point)
        assert np.max(np.abs(poles)) == pytest.approx(rho, abs=1e-7)
    assert (folder / "bode.png").is_file() and (folder / "nyquist.png").is_file()


# --- the realistic device (the default) ------------------------------------------------------

REALISTIC = dict(points=3, duration_s=2.5, verdict_settle_s=0.8)


@pytest.fixture(scope="module")
def realistic_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("onset_realistic")
    config = OnsetConfig(**REALISTIC)
    return config, run_onset(config, folder), folder


def _without_timings(value):
    if isinstance(value, dict):
        return {k: _without_timings(v) for k, v in value.items()
                if k not in ("timings_s",) and "wall_time" not in k and "real_time" not in k}
    if isinstance(value, list):
        return [_without_timings(v) for v in value]
    return value


def test_beside_and_one_after_another_give_the_same_summary(realistic_run, tmp_path):
    """With two workers the predictions, the theory's bisection and the checks run in a
    process beside the sweep and the simulation's bisection; with one, here one after
    another: the same summary (the checks ran: the cycle check and the small start)."""
    config, summary, _ = realistic_run
    assert summary["timings_s"]["beside"] is True
    assert summary["cycle_check"]["checked"] and summary["small_start"] is not None
    serial = run_onset(dataclasses.replace(config, workers=1), tmp_path)
    assert serial["timings_s"]["beside"] is False
    assert _without_timings(json.loads(json.dumps(serial, default=str))) == _without_timings(
        json.loads(json.dumps(summary, default=str)))


@pytest.mark.parametrize("figures", [True, False])
def test_the_main_process_never_imports_python_control(tmp_path, figures):
    """With ``workers=2`` the predictions import python-control in the process beside the
    sweep, which then draws the figures: the main process imports neither it nor matplotlib,
    with figures (they are written) or without."""
    import subprocess
    import sys

    sets = [a for k, v in FAST.items() for a in ("--set", f"{k}={v}")]
    code = ("import sys; from experiments.cli import main; "
            "code = main(sys.argv[1:]); "
            "print('HEAVY', [m for m in ('control', 'matplotlib') if m in sys.modules]); "
            "sys.exit(code)")
    out = subprocess.run([sys.executable, "-c", code, "run", "onset", *sets,
                          *([] if figures else ["--no-figures"]),
                          "--quiet", "--out", str(tmp_path / "run")], capture_output=True,
                         text=True, check=True).stdout
    assert "HEAVY []" in out, out
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["timings_s"]["beside"] is True and summary["onset_df"] is not None
    names = ("bode.png", "nyquist.png", "onset.png")
    if figures:
        assert all((tmp_path / "run" / name).stat().st_size > 0 for name in names)
    else:
        assert set(names) <= set(summary["skipped_files"])


def test_the_default_device_is_the_realistic_one_and_the_summary_says_what_ran(realistic_run):
    """The summary's device is read back from the model and the servo that ran: the published
    friction and damping, 4096 counts a motor turn through the 13.3 capstan, the RE25's peak
    torque; the run's encoder readings are whole counts."""
    config, summary, _ = realistic_run
    p = PhantomParams()
    assert config.device == "realistic"
    d = summary["device"]
    assert d["device"] == "realistic"
    assert d["joint_friction_nm"] == p.joint_friction_nm == 0.01
    assert d["joint_damping_nms_rad"] == p.joint_damping_nms_per_rad
    assert d["encoder_counts_per_rev"] == 4096
    assert d["encoder_resolution_rad"] == pytest.approx(2 * np.pi / (4096 * 13.3), rel=1e-12)
    assert d["motor_torque_limit_nm"] == p.motor_stall_torque_nm
    assert d["initial_offset_rad"] == 0.05
    model = config.model()
    _, servo, _ = start_closed_loop(config, model, operating_point(config, model, 1.0))
    assert servo["encoder_resolution"] == d["encoder_resolution_rad"]
    run = simulate_level(config, model, 1.0)
    counts = run["record"].measured[:, 0] / d["encoder_resolution_rad"]
    assert np.allclose(counts, np.round(counts), atol=1e-6)
    assert np.max(np.abs(run["record"].applied[:, 0])) <= d["motor_torque_limit_nm"]


def test_realistic_summary_reports_simulation_both_linear_theories_and_describing_functions(
        realistic_run):
    """Friction holds the onset above the ideal device's linear theories (MuJoCo's and the
    independent one, within 1 %), the describing functions predict an onset for the 0.05 rad
    start and none for a 2 mrad one (and the simulation agrees at level 1 from 2 mrad)."""
    _, summary, _ = realistic_run
    ideal = summary["onset_theory"]
    assert summary["onset_independent"] == pytest.approx(ideal, rel=0.01)
    assert summary["onset_sim"] > ideal + 0.1
    assert summary["onset_df"] is not None and summary["onset_df"] > ideal
    by_offset = {o["offset_rad"]: o["onset"] for o in summary["describing"]["onset_by_offset"]}
    assert by_offset[0.002] is None and by_offset[0.05] == summary["onset_df"]
    small = summary["small_start"]
    assert small["offset_rad"] == 0.002 and not small["unstable"] and not small["df_start_lasts"]
    assert summary["df_existence"]["agreed"] == summary["df_existence"]["levels"] == 3


# tolerances of the describing functions' stable cycle (motor limit with friction, wrist
# behind the pad, co-contraction 1) against the simulated one: measured -1.3 % in amplitude
# (the relay describing function of friction and the saturation's first harmonic) and
# +0.43 % in frequency; a tolerance is at its edge when the error lies in (tol/2, tol]
AMPLITUDE_TOLERANCE = 0.02
FREQUENCY_TOLERANCE = 0.005


def test_describing_functions_cycle_against_the_simulated_one_at_the_tolerance_edge(
        realistic_run):
    _, summary, _ = realistic_run
    check = summary["cycle_check"]
    assert check["checked"] and check["level"] == 1.0 and check["status"] == "limit_cycle"
    # settled: the last second's amplitude within 0.2 % of the second before
    assert check["sim_amplitude_rad"] == pytest.approx(check["sim_previous_amplitude_rad"],
                                                       rel=2e-3)
    for error, tol in ((check["amplitude_error"], AMPLITUDE_TOLERANCE),
                       (check["frequency_error"], FREQUENCY_TOLERANCE)):
        assert tol / 2 < abs(error) <= tol, (error, tol)


def test_realistic_headline_shows_the_device_and_every_prediction(realistic_run):
    from experiments.onset.report import headline

    rows = {q: v for q, v, _ in headline(realistic_run[1])}
    assert rows["device"].startswith("realistic: friction 0.01 N m, 4096 counts/rev")
    for key in ("onset, simulated on this device (start 0.05 rad)",
                "onset, ideal device, MuJoCo linearisation",
                "onset, ideal device, independent theory (Cavusoglu)",
                "onset, describing functions (this device, start 0.05 rad)",
                "cycle at 1: amplitude, DF / simulated", "cycle at 1: frequency, DF / simulated"):
        assert key in rows, key


def test_ideal_device_is_the_linear_device_of_before():
    """``device=ideal`` builds today's device: no friction, an exact encoder, the servo's
    own motor limit (ctrlrange), a 2 mrad start."""
    config = OnsetConfig(device="ideal")
    model = config.model()
    assert np.all(model.dof_frictionloss[:3] == 0.0)
    _, servo, _ = start_closed_loop(config, model, operating_point(config, model, 0.0))
    assert servo["encoder_resolution"] == 0.0 and servo["force_limits"] is None
    assert config.offset_rad == 0.002
    # a key overrides the device's value
    assert OnsetConfig(device="ideal", device_friction_nm=0.01).model().dof_frictionloss[0] == (
        0.01)


def test_bad_device_is_refused_in_one_line(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "onset", "--set", "device=bogus", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "device=bogus" in err and "realistic, ideal" in err
    assert not out.exists()


# --- a user's controller --------------------------------------------------------------------

# on the ideal device: the built-in spring reads q1 itself, a user's law an encoder zeroed at
# the operating point, so with 4096-count quantisation the two laws see different count grids
_QUICK = dict(points=3, duration_s=2.0, verdict_settle_s=0.6, settle_s=0.3, device="ideal")


def test_user_law_equal_to_the_builtin_spring_reproduces_its_points():
    """The example's PD (no filter, no damping) with k = K / gear on the encoder zeroed at the
    operating point is the built-in spring anchored there: at co-contraction 0, 0.5 and 1 (two
    stable, one oscillating, the onset lying near 0.58) the theory's spectral radius is the
    same to rounding and so is the simulated verdict, on the compiled route."""
    from experiments.onset.run import _point_job
    from experiments.scenes.phantom_loop_theory import loop_gains

    builtin = OnsetConfig(**_QUICK)
    gear = coupled_layout.CoupledLayout.from_model(builtin.model()).yaw_gear
    user = dataclasses.replace(builtin, controller="examples.own_controller:FilteredPD",
                               controller_params=(("stiffness", builtin.stiffness_nm_rad
                                                   / gear),))
    gains = loop_gains(user, user.model())
    assert gains["linearised"] and not gains["stateful"]
    np.testing.assert_allclose(gains["stiffness_nm_rad"], builtin.stiffness_nm_rad, rtol=1e-12)
    assert abs(gains["damping_nms_rad"]) < 1e-12
    verdicts = []
    for level in (0.0, 0.5, 1.0):
        (a, _), (b, _) = _point_job((builtin, level)), _point_job((user, level))
        np.testing.assert_allclose(b["spectral_radius"], a["spectral_radius"], rtol=1e-12)
        assert (a["status"], a["unstable"]) == (b["status"], b["unstable"])
        assert b["route"] == a["route"] == "compiled"
        np.testing.assert_allclose(b["amplitude_end_rad"], a["amplitude_end_rad"], rtol=1e-6)
        verdicts.append(a["unstable"])
    assert verdicts == [False, False, True]


def test_python_controller_reports_both_real_time_factors():
    """A plain Python controller runs through ServoLoop; the summary gives its real-time
    factor and the compiled built-in spring's, measured back to back on the same scene."""
    from experiments.scenes.phantom_loop import (
        TIMING_DURATION_S,
        controller_summary,
        simulate_level,
    )

    config = OnsetConfig(**{**_QUICK, "duration_s": 0.4, "verdict_settle_s": 0.1},
                         controller="examples.own_controller:PythonPD",
                         controller_params=(("stiffness", 1.0), ("damping", 0.01)))
    model = config.model()
    run = simulate_level(config, model, 0.0)
    assert run["route"] == "python" and run["real_time_factor"] > 0
    summary = controller_summary(config, model, [run])
    timing = summary["timing"]
    assert (summary["route"], timing["route"], timing["builtin_spring_route"]) == (
        "python", "python", "compiled")
    assert timing["duration_s"] == min(TIMING_DURATION_S, config.duration_s)
    assert timing["real_time_factor"] > 0 and timing["builtin_spring_real_time_factor"] > 0
    np.testing.assert_allclose([summary["stiffness_nm_rad"], summary["damping_nms_rad"]],
                               [13.3, 0.133], rtol=1e-9)
    assert summary["arguments"] == {"stiffness": 1.0, "damping": 0.01}


def test_a_users_controller_runs_on_the_realistic_device_by_default(realistic_run):
    """A user's law on the default device: its encoder is zeroed at the operating point and
    counts whole 4096-count steps of the capstan's joint, its command is clamped at the motor
    limit, and it is the device's friction that stops a 2 mrad start at co-contraction 1
    (where the same law is unstable from 0.05 rad, as the built-in spring is)."""
    from experiments.scenes.phantom_loop_theory import loop_gains

    builtin, summary, _ = realistic_run
    model = builtin.model()
    gear = coupled_layout.CoupledLayout.from_model(model).yaw_gear
    user = dataclasses.replace(builtin, controller="examples.own_controller:FilteredPD",
                               controller_params=(("stiffness", builtin.stiffness_nm_rad
                                                   / gear),))
    assert user.device == "realistic"
    assert loop_gains(user, model)["stiffness_nm_rad"] == pytest.approx(17.0, rel=1e-12)
    point = operating_point(user, model, 1.0)
    _, servo, _ = start_closed_loop(user, model, point)
    step = 2 * np.pi / (4096 * 13.3)
    assert servo["encoder_resolution"] == pytest.approx(step, rel=1e-12)
    assert servo["encoder_offset"] == point.q1_rad
    run = simulate_level(user, model, 1.0, point)
    counts = run["record"].measured[:, 0] / servo["encoder_resolution"]
    assert np.allclose(counts, np.round(counts), atol=1e-6)
    assert np.max(np.abs(run["record"].applied[:, 0])) <= summary["device"][
        "motor_torque_limit_nm"]
    assert run["unstable"] and run["route"] == "compiled"
    small = simulate_level(dataclasses.replace(user, initial_offset_rad=0.002), model, 1.0,
                           point)
    assert not small["unstable"]
    ideal = dataclasses.replace(user, device="ideal")
    assert simulate_level(ideal, ideal.model(), 1.0)["unstable"]


def test_the_results_discussion_names_the_device_and_every_prediction(realistic_run):
    """``testbed paper``'s onset section: the device and its start, the simulated onset, both
    linear ones and the describing functions', as the headline prints them; a summary from
    before the device key keeps the linear device's sentence and rows."""
    from experiments.document import SECTIONS
    from experiments.framework.headline import format_value
    from experiments.onset.report import headline

    summary = realistic_run[1]
    verdict, text = SECTIONS["onset"][2](summary, {})
    assert verdict == f"Verdict: {summary['verdict']}."
    assert verdict.startswith("Verdict: safe up to co-contraction ")
    assert text.startswith("On the realistic device (started 0.05 rad off)")
    for key in ("onset_sim", "onset_theory", "onset_independent", "onset_df"):
        assert format_value(summary[key]) in text, key
    old = {k: v for k, v in summary.items()
           if k not in ("device", "describing", "safe_up_to", "verdict")}
    assert "linearised sampled loop predicts" in SECTIONS["onset"][2](old, {})[-1]
    assert [r[0] for r in headline(old)][1:3] == ["onset, simulated", "onset, linearised theory"]


def test_passivity_controller_by_name_keeps_a_buzzing_wall_stable():
    """The Hannaford-Ryu passivity controller on the PHANToM, named as on the command line:
    at co-contraction 1 with one sample of delay, the wall of K = 48 N m/rad (13.3 x 3.609 in
    motor units) on the encoder zeroed at the operating point grows (measured +0.29 1/s); the
    same wall inside the passivity controller (``phantom.remedies.passivity:PassiveWall``, the same
    arguments and the observer's from TOML values) decays (measured -1.57 1/s). Both on the
    compiled route; the linearisation calls the PO/PC stateful."""
    from experiments.framework.config import build_config
    from experiments.scenes.phantom_loop import simulate_level
    from experiments.scenes.phantom_loop_theory import loop_gains

    # on the ideal device, where the rates above were measured
    k = ["controller.stiffness=3.609", "delay_samples=1", "duration_s=3", "device=ideal"]
    wall = build_config(OnsetConfig, sets=["controller=phantom.controllers.builtin:VirtualWall",
    *k])
    passive = build_config(OnsetConfig, sets=[
        "controller=phantom.remedies.passivity:PassiveWall", *k, "controller.max_damping=inf",
        'controller.observer="held_force"'])
    assert dict(passive.controller_params) == {"stiffness": 3.609, "max_damping": float("inf"),
                                               "observer": "held_force"}
    model = wall.model()
    point = operating_point(wall, model, 1.0)
    plain, guarded = (simulate_level(c, model, 1.0, point) for c in (wall, passive))
    assert plain["route"] == guarded["route"] == "compiled"
    assert plain["unstable"] and plain["growth_rate_per_s"] > 0.1
    assert guarded["status"] == "stable" and guarded["growth_rate_per_s"] < -0.5
    assert guarded["amplitude_end_rad"] < 0.2 * plain["amplitude_end_rad"]
    assert loop_gains(passive, model)["stateful"] and not loop_gains(wall, model)["stateful"]


@pytest.mark.parametrize("key, edge, beyond", [("stiffness_nm_rad", "1e4", "10001"),
                                               ("damping_nms_rad", "100", "100.5"),
                                               ("damping_nms_rad", "-100", "-100.5")])
def test_the_gains_bounds_admit_their_edges_and_refuse_beyond(tmp_path, capsys, key, edge,
                                                              beyond):
    """K up to 1e4 N m/rad (the motor's limit 1.5 encoder counts from the operating point),
    |B| up to 100 N m s/rad: the edge builds, one step beyond is one line, exit 2, no folder."""
    assert getattr(build_config(OnsetConfig, sets=[f"{key}={edge}"]), key) == float(edge)
    out = tmp_path / "run"
    assert main(["run", "onset", "--set", f"{key}={beyond}", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and f"{key}={beyond}" in err and not out.exists()


def test_a_loop_unstable_with_the_person_relaxed_is_never_ok(tmp_path, capsys):
    """The wrist under a spring 1.5 times the default (25.5 N m/rad) on the ideal device: the
    linear theory's critical K is 18.1 relaxed, 25.6 near co-contraction 0.5 and 16.4 past 0.6,
    so the loop is unstable relaxed, stable in a window around 0.5 and unstable again. The
    onset is co-contraction 0 with a status of its own, both intervals are reported, the
    simulation's brackets agree with the theory's, and the first line says so."""
    out = tmp_path / "k255"
    assert main(["run", "onset", "--quiet", "--set", "device=ideal", "--set",
                 "stiffness_nm_rad=25.5", "--set", "points=6", "--set", "duration_s=2.5",
                 "--set", "verdict_settle_s=0.8", "--out", str(out)]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith("onset: status unstable_at_lowest: UNSTABLE with the person "
                            "relaxed")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "unstable_at_lowest"
    assert summary["onset_sim"] == 0.0 and summary["simulation"]["bracket"] is None
    assert summary["safe_up_to"]["level"] is None
    sim, theory = summary["simulation"]["intervals"], summary["theory"]["intervals"]
    assert len(sim) == len(theory) == 2
    assert sim[0]["from_bracket"] is None and sim[1]["to_bracket"] is None
    tol = OnsetConfig().tolerance
    for a, b in ((sim[0]["to_bracket"], theory[0]["to_bracket"]),
                 (sim[1]["from_bracket"], theory[1]["from_bracket"])):
        assert 0.4 < a[0] < 0.7 and abs(a[0] - b[0]) <= tol


def test_the_theory_closes_the_loop_with_the_laws_own_state(tmp_path):
    """A PD whose velocity is low-passed at 20 Hz (examples/own_controller.py), on the ideal
    device: linearised with its filter's state, the theory's onset is the simulation's (the
    same bracket); its instantaneous response alone (12 % of the damping, no lag: how the
    theory took it before) calls co-contraction 0.6 unstable, where the simulation and the
    law with its state are stable. The table says which law the theory used."""
    config = build_config(OnsetConfig, sets=[
        "device=ideal", "controller=examples.own_controller:FilteredPD",
        "controller.stiffness=1.278", "controller.damping=0.0002", "controller.cutoff_hz=20",
        *(f"{k}={v}" for k, v in FAST.items() if k != "device")])
    summary = run_onset(config, tmp_path)
    assert summary["controller_run"]["states"] == 1
    assert abs(summary["onset_theory"] - summary["onset_sim"]) <= config.tolerance
    model = config.model()
    point = operating_point(config, model, 0.6)
    gains = loop_gains(config, model)
    assert spectral_radius(config, model, point)[0] < 1.0
    assert not next(p for p in summary["points"] if p["level"] == pytest.approx(0.6))["unstable"]
    layout = CoupledLayout.from_model(model)
    instantaneous = closed_loop(point.a, point.b_q1, layout.yaw_dof,
                                substeps=substeps_per_period(config.period_s,
                                                             model.opt.timestep),
                                gear=layout.yaw_gear, stiffness=gains["stiffness_nm_rad"],
                                damping=gains["damping_nms_rad"], period_s=config.period_s,
                                delay_samples=config.delay_samples)
    assert max(abs(np.linalg.eigvals(instantaneous))) > 1.0
    rows = dict((q, v) for q, v, _ in headline(summary))
    assert rows["theory's law"].startswith("with its 1 state(s)")


def test_the_first_line_never_calls_an_undetermined_relaxed_record_stable_or_unstable():
    from experiments.onset.report import verdict_text

    sim = {"status": "unstable_at_lowest", "onset": 0.0, "bracket": None}
    safe = {"level": None, "set_by": ["simulation (this device)"]}
    assert verdict_text(sim, safe, 0.05, "undetermined").startswith(
        "NOT SHOWN STABLE with the person relaxed")
    assert verdict_text(sim, safe, 0.05, "diverged").startswith(
        "UNSTABLE with the person relaxed")
    ok = {"status": "onset", "onset": 0.8, "bracket": [0.79, 0.81]}
    assert verdict_text(ok, {"level": 0.575, "set_by": ["linear theory"]}, 0.05) == (
        "safe up to co-contraction 0.575 (set by linear theory)")


def test_show_prints_the_table_without_the_simulations_modules(default_run):
    """``testbed show`` of an onset folder reads its summary and prints the headline: it
    imports neither MuJoCo, matplotlib nor scipy.signal (the table is not the simulation)."""
    import subprocess
    import sys

    from experiments.framework.jsonvalues import jsonable

    _, summary, run = default_run
    folder = run.parent / "shown"
    folder.mkdir(exist_ok=True)
    (folder / "summary.json").write_text(json.dumps(jsonable({"experiment": "onset",
                                                              **summary})))
    code = ("import sys; from experiments.cli import main; code = main(['show', sys.argv[1]]); "
            "heavy = [m for m in ('mujoco', 'matplotlib', 'scipy.signal') if m in sys.modules]; "
            "print('HEAVY', heavy); sys.exit(code)")
    out = subprocess.run([sys.executable, "-c", code, str(folder)], capture_output=True,
                         text=True, check=True).stdout
    assert out.startswith("onset: status ok: safe up to co-contraction")
    assert "HEAVY []" in out
