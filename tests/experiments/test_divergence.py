"""A diverging simulation is reported as diverged, with its time and cause, never as a number."""

import json

import mujoco
import numpy as np

from experiments.cli import main
from experiments.scenes.runner import simulate

UNSTABLE = """
<mujoco><option timestep="0.001"/>
  <worldbody><body><joint name="j" type="slide" axis="1 0 0"/>
    <geom type="sphere" size="0.05" mass="1"/></body></worldbody>
  <actuator>
    <!-- positive velocity feedback: x'' = 50 x', growth e^(50 t) -->
    <general joint="j" biastype="affine" biasprm="0 0 50" gainprm="1"/>
  </actuator>
</mujoco>"""


def test_runaway_is_caught_and_the_record_is_cut_at_the_last_good_check():
    model = mujoco.MjModel.from_xml_string(UNSTABLE)
    data = mujoco.MjData(model)
    data.qvel[0] = 1e-3
    rec = simulate(model, np.zeros((5000, 1)), data=data, max_abs_qpos=10.0)
    assert rec.status == "diverged" and "exceeded 10" in rec.cause
    # x = 2e-5 e^(50 t) passes 10 m at t = 0.26 s; checks are every 10 ms.
    assert 0.26 <= rec.diverged_at_s <= 0.28
    assert np.all(np.isfinite(rec.qpos)) and np.max(np.abs(rec.qpos)) <= 10.0
    assert rec.time_s[-1] < rec.diverged_at_s


def test_mujoco_warning_is_a_divergence(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT into the working folder
    model = mujoco.MjModel.from_xml_string(UNSTABLE)
    controls = np.zeros((100, 1))
    controls[50, 0] = np.nan
    rec = simulate(model, controls)
    assert rec.status == "diverged" and rec.cause.startswith("bad ctrl")


def test_diverged_elbow_run_summary_has_status_time_cause_and_no_numbers(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["run", "elbow-cocontraction", "--set", "integrator=euler",
                 "--set", "timestep_s=0.05", "--set", "muscle_strength_n=100000",
                 "--set", "sample_rate_hz=20", "--out", str(out)])
    assert code == 0
    assert "status diverged" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "diverged"
    assert 6.0 < summary["diverged_at_s"] < 12.0 and summary["cause"]
    assert summary["phases"][0]["verdict"] == "stable"
    for phase in summary["phases"][1:]:
        assert phase["verdict"] == "diverged" and "effective_stiffness_nm_rad" not in phase
    assert (out / "elbow.png").is_file() and (out / "recording.rrd").is_file()


def test_sweep_records_a_diverged_point_and_goes_on(tmp_path):
    out = tmp_path / "study"
    code = main(["run", "integrator-study", "--set", "methods=euler",
                 "--set", "timesteps_s=0.005,0.05", "--set", "tendons=linear",
                 "--set", "muscle_strength_n=100000", "--set", "workers=1", "--out", str(out)])
    assert code == 0
    rows = json.loads((out / "rows.json").read_text())
    by_h = {r["timestep_s"]: r for r in rows}
    assert by_h[0.05]["status"] == "diverged" and by_h[0.05]["max_angle_error_rad"] is None
    assert by_h[0.05]["diverged_at_s"] is not None
    assert by_h[0.005]["status"] == "ok" and by_h[0.005]["max_angle_error_rad"] is not None
