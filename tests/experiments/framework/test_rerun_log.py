"""Tests of experiments.framework.rerun_log: write .rrd files, read them back, check what is in
them."""

from __future__ import annotations

import sys

import mujoco
import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from experiments.framework import recording
from experiments.framework import rerun_log as rl
from experiments.framework.trace import Trace
from humanarm.elbow import elbow_model

LINES = [("flexor", "flexor_origin", "flexor_insertion"),
         ("extensor", "extensor_origin", "extensor_insertion")]
GROUPS = {"angle": ["elbow_angle"], "torque": ["applied_torque"]}

linux_only = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="the display check is for Linux (X11/Wayland)")


@pytest.fixture(autouse=True)
def strict_rerun():
    """Malformed log calls raise instead of warning and dropping data."""
    before = rr.strict_mode()
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(before)


@pytest.fixture(scope="module")
def elbow():
    return elbow_model()


def synthetic_trace(n: int = 250, dt_s: float = 0.004) -> Trace:
    t = np.arange(n) * dt_s
    return Trace(
        t,
        {"elbow_angle": 0.5 * np.sin(2 * np.pi * t), "applied_torque": 2.8 * np.cos(t),
         "flexor_activation": np.linspace(0, 1, n)},
        {"elbow_angle": "rad", "applied_torque": "N m", "flexor_activation": ""},
        {"elbow_angle": "joint angle", "applied_torque": "applied torque",
         "flexor_activation": "flexor activation"})


def chunk_column(path, entity: str, column: str) -> list:
    """All values of one column of one entity in an .rrd, in sim_time order."""
    rows = []
    for chunk in RrdReader(path).stream():
        if chunk.entity_path.lstrip("/") != entity:
            continue
        batch = chunk.to_record_batch()
        if column not in batch.schema.names:
            continue
        values = batch.column(column).to_pylist()
        if "sim_time" in batch.schema.names:
            times = batch.column("sim_time").to_pylist()
            values = [v for _, v in sorted(zip(times, values, strict=True))]
        rows.extend(values)
    return rows


@pytest.fixture
def recorded(tmp_path, elbow):
    """A trace and a 1 s elbow sweep at 1 kHz, logged to one file."""
    path = tmp_path / "run.rrd"
    trace = synthetic_trace()
    time_s = np.arange(1001) * 0.001
    qpos = 0.8 * np.sin(2 * np.pi * time_s)
    activation = time_s / time_s[-1]
    rec = recording.open_recording(path, recording_name="test run")
    rl.log_trace(rec, trace, groups=GROUPS)
    rl.log_mujoco_scene(rec, elbow, time_s, qpos, lines=LINES,
                        line_values={"flexor": activation})
    rec.send_blueprint(rl.blueprint([*GROUPS, "other"]))
    rec.disconnect()
    return {"path": path, "trace": trace, "time_s": time_s, "qpos": qpos}


def test_trace_rows_and_paths(recorded):
    counts = recording.read_recording(recorded["path"])
    n = len(recorded["trace"])
    assert counts["traces/angle/elbow_angle"] == n
    assert counts["traces/torque/applied_torque"] == n
    assert counts["traces/other/flexor_activation"] == n
    static = recording.read_recording(recorded["path"], static=True)
    assert static["traces/angle/elbow_angle"] == 1  # the SeriesLines styling


def test_trace_values_and_series_names(recorded):
    path, trace = recorded["path"], recorded["trace"]
    logged = np.concatenate(chunk_column(path, "traces/angle/elbow_angle", "Scalars:scalars"))
    np.testing.assert_allclose(logged, trace["elbow_angle"])
    assert chunk_column(path, "traces/angle/elbow_angle", "SeriesLines:names") == [
        ["elbow angle [rad]"]]
    assert chunk_column(path, "traces/torque/applied_torque", "SeriesLines:names") == [
        ["applied torque [N m]"]]
    assert chunk_column(path, "traces/other/flexor_activation", "SeriesLines:names") == [
        ["flexor activation"]]


def test_scene_transforms_at_the_decimated_rate(recorded):
    counts = recording.read_recording(recorded["path"])
    # 1 s at 30 Hz: frames at 0, 1/30, ..., 30/30 s
    assert len(rl.decimate(recorded["time_s"], 30.0)) == 31
    for body in ("world/upper_arm", "world/forearm", "world/lines/flexor",
                 "world/lines/extensor"):
        assert counts[body] == 31, body
    static = recording.read_recording(recorded["path"], static=True)
    for geom in ("world/upper_arm/humerus", "world/forearm/forearm", "world/forearm/hand"):
        assert static[geom] == 1, geom
        assert counts[geom] == 0, geom


def test_forearm_rotation_is_the_elbow_angle_about_z(recorded):
    quats = np.array(chunk_column(recorded["path"], "world/forearm", "Transform3D:quaternion"))
    quats = quats.reshape(-1, 4)
    idx = rl.decimate(recorded["time_s"], 30.0)
    half = recorded["qpos"][idx] / 2
    expected = np.stack([0 * half, 0 * half, np.sin(half), np.cos(half)], axis=1)  # xyzw
    np.testing.assert_allclose(quats, expected, atol=1e-6)


def test_capsule_spans_the_mjcf_fromto(recorded):
    """Rerun's capsule runs from its translation along its z axis for its length."""
    path = recorded["path"]
    entity = "world/forearm/forearm"
    start = np.array(chunk_column(path, entity, "Capsules3D:translations")).reshape(3)
    quat = np.array(chunk_column(path, entity, "Capsules3D:quaternions")).reshape(4)
    length = np.array(chunk_column(path, entity, "Capsules3D:lengths")).item()
    radius = np.array(chunk_column(path, entity, "Capsules3D:radii")).item()
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, quat[[3, 0, 1, 2]])
    end = start + length * rot.reshape(3, 3)[:, 2]
    ends = sorted([tuple(np.round(start, 6)), tuple(np.round(end, 6))])
    assert ends == [(0.02, 0.0, 0.0), (0.28, 0.0, 0.0)]  # fromto="0.02 0 0 0.28 0 0"
    assert radius == pytest.approx(0.03)


def test_line_colour_follows_activation(recorded):
    path = recorded["path"]
    colors = [c[0] for c in chunk_column(path, "world/lines/flexor", "LineStrips3D:colors")]
    rgba = [((c >> 24) & 255, (c >> 16) & 255, (c >> 8) & 255) for c in colors]
    assert rgba[0] == (0, 0, 255)  # activation 0: blue
    assert rgba[-1] == (255, 0, 0)  # activation 1: red
    strips = chunk_column(path, "world/lines/flexor", "LineStrips3D:strips")
    np.testing.assert_allclose(strips[0][0][0], [-0.24, 0.035, 0.0], atol=1e-6)  # origin site


def test_blueprint_is_in_the_file(recorded):
    assert len(RrdReader(recorded["path"]).blueprints()) == 1


@pytest.mark.parametrize("scene_root", ["world", None])
def test_blueprint_builds(scene_root):
    assert isinstance(rl.blueprint(GROUPS, scene_root=scene_root), rr.blueprint.Blueprint)


def test_blueprint_needs_something_to_show():
    with pytest.raises(ValueError, match="empty"):
        rl.blueprint([], scene_root=None)


def test_default_blueprint_via_open_recording(tmp_path):
    path = tmp_path / "bp.rrd"
    rec = recording.open_recording(path, default_blueprint=rl.blueprint(GROUPS))
    rl.log_trace(rec, synthetic_trace(10), groups=GROUPS)
    rec.disconnect()
    assert len(RrdReader(path).blueprints()) == 1
    assert recording.read_recording(path)["traces/angle/elbow_angle"] == 10


@pytest.mark.parametrize(("groups", "match"), [
    ({"angle": ["no_such_channel"]}, "does not have"),
    ({"a": ["elbow_angle"], "b": ["elbow_angle"]}, "in groups"),
])
def test_bad_groups_raise(tmp_path, groups, match):
    rec = recording.open_recording(tmp_path / "bad.rrd")
    with pytest.raises(ValueError, match=match):
        rl.log_trace(rec, synthetic_trace(5), groups=groups)
    rec.disconnect()


def test_scene_rejects_mismatched_inputs(tmp_path, elbow):
    rec = recording.open_recording(tmp_path / "bad.rrd")
    t = np.arange(10) * 0.01
    with pytest.raises(ValueError, match="qpos has shape"):
        rl.log_mujoco_scene(rec, elbow, t, np.zeros(9))
    with pytest.raises(ValueError, match="no site"):
        rl.log_mujoco_scene(rec, elbow, t, np.zeros(10), lines=[("x", "nowhere", "flexor_origin")])
    with pytest.raises(ValueError, match="not in lines"):
        rl.log_mujoco_scene(rec, elbow, t, np.zeros(10), line_values={"flexor": np.zeros(10)})
    rec.disconnect()


@pytest.mark.parametrize(("n", "dt_s", "rate_hz", "expected"), [
    (1001, 0.001, 30.0, 31),  # floor(1 s * 30 Hz) + 1
    (2001, 0.001, 25.0, 51),
    (100, 0.01, 1000.0, 100),  # faster than the samples: every sample
    (100, 0.01, None, 100),
    (1, 0.01, 30.0, 1),
])
def test_decimate_counts(n, dt_s, rate_hz, expected):
    idx = rl.decimate(np.arange(n) * dt_s, rate_hz)
    assert len(idx) == expected
    assert idx[0] == 0


def test_activation_color_endpoints():
    np.testing.assert_array_equal(rl.activation_color([-1.0, 0.0, 0.5, 1.0, 2.0]),
                                  [[0, 0, 255], [0, 0, 255], [128, 0, 128], [255, 0, 0],
                                   [255, 0, 0]])


@linux_only
def test_replay_without_display_says_how_to_view(tmp_path, recorded, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert recording.replay(recorded["path"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "no display" in err
    assert f"rerun {recorded['path']}" in err
    assert f"rerun --web-viewer {recorded['path']}" in err


def test_replay_without_viewer_binary(recorded, monkeypatch, capsys):
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(recording, "viewer_executable", lambda: None)
    assert recording.replay(recorded["path"]) == 1
    err = capsys.readouterr().err
    assert "no `rerun` viewer executable" in err
    assert "--web-viewer" in err


def test_replay_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError):
        recording.replay(tmp_path / "missing.rrd")


def test_read_recording_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError):
        recording.read_recording(tmp_path / "missing.rrd")


@linux_only
def test_spawn_without_display_raises(tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match="no display"):
        recording.open_recording(tmp_path / "live.rrd", spawn=True)


def test_viewer_executable_is_found():
    exe = recording.viewer_executable()
    assert exe is not None and "rerun" in exe
