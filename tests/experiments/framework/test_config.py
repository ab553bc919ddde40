"""Bad input gives one clear line and no run; random valid configs run; random invalid ones
always give the clear error (hypothesis)."""

import dataclasses
import math
import shutil

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from experiments.cli import main
from experiments.elbow_cocontraction.config import ElbowCocontractionConfig
from experiments.framework.config import build_config
from experiments.framework.config_fields import ConfigError
from experiments.integrator_study.config import IntegratorStudyConfig
from experiments.scenes.elbow_protocol import analyse_phases, simulate_elbow
from humanarm.paths import model_path

NUMERIC = {f.name: f for f in dataclasses.fields(ElbowCocontractionConfig)
           if f.type in ("float", "int", float, int)}


def _bounds(f):
    m = f.metadata
    return m["ge"], m["gt"], m["le"], m["lt"]


def test_unknown_keyword_raises():
    with pytest.raises(TypeError):
        ElbowCocontractionConfig(stifness_nm_rad=2.0)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_random_invalid_values_always_give_the_one_line_error(data):
    name = data.draw(st.sampled_from(sorted(NUMERIC)))
    ge, gt, le, lt = _bounds(NUMERIC[name])
    candidates = [math.nan, math.inf, -math.inf]
    if ge is not None:
        candidates.append(ge - data.draw(st.floats(1e-6, 1e6)))
    if gt is not None:
        candidates.append(gt - data.draw(st.floats(0.0, 1e6)))
    if le is not None:
        candidates.append(le + data.draw(st.floats(1e-6, 1e6)))
    if lt is not None:
        candidates.append(lt + data.draw(st.floats(0.0, 1e6)))
    value = data.draw(st.sampled_from(candidates))
    text = repr(value) if math.isfinite(value) else str(value)
    with pytest.raises(ConfigError) as err:
        build_config(ElbowCocontractionConfig, sets=[f"{name}={text}"])
    message = str(err.value)
    assert "\n" not in message and message.startswith(f"{name}={text}:")
    garbage = data.draw(st.sampled_from(["abc", "1.0.0", "", "[1,", "true"]))
    with pytest.raises(ConfigError):
        build_config(ElbowCocontractionConfig, sets=[f"{name}={garbage}"])


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tendon=st.sampled_from(["linear", "quartic"]),
       eccentric=st.sampled_from(["plateau", "intercept"]),
       method=st.sampled_from([("euler", "explicit"), ("euler", "exact"), ("rk4", "explicit"),
                               ("implicitfast", "exact"), ("implicit", "explicit")]),
       timestep_s=st.sampled_from([5e-4, 1e-3, 2e-3, 5e-3, 1e-2, 2e-2]),
       levels=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=3),
       strength=st.floats(100.0, 1e5),
       inertia=st.floats(0.06, 1.0),
       stiffness=st.floats(0.0, 50.0),
       damping=st.floats(0.0, 5.0))
def test_random_valid_configs_run_in_bounded_work(tendon, eccentric, method, timestep_s, levels,
                                                 strength, inertia, stiffness, damping):
    cfg = ElbowCocontractionConfig(
        tendon=tendon, eccentric=eccentric, integrator=method[0], act_update=method[1],
        timestep_s=timestep_s, cocontraction=tuple(levels), muscle_strength_n=strength,
        inertia_kg_m2=inertia, stiffness_nm_rad=stiffness, damping_nms_rad=damping,
        phase_duration_s=1.5, ramp_period_s=1.5, settle_s=0.5,
        sample_rate_hz=min(1000.0, 1 / timestep_s)).resolved()
    # bounded by the work, not the clock: a valid config is never more physics steps than
    # its protocol's duration over the step (the recorded samples are at most one per step)
    steps_bound = math.ceil(cfg.protocol().duration_s / cfg.timestep_s) + 1
    run = simulate_elbow(cfg)
    phases = analyse_phases(cfg, run.trace, run.diverged_at_s)
    assert run.trace.time_s.size * cfg.record_every <= steps_bound + cfg.record_every
    assert run.status in ("ok", "diverged")
    assert len(phases) == len(levels)
    for p in phases:
        assert p["verdict"] in ("stable", "limit_cycle", "diverged", "undetermined")
        if run.status == "ok":
            assert math.isfinite(p["peak_excursion_rad"])


def test_study_rejects_repeated_and_unknown_entries():
    with pytest.raises(ConfigError, match="methods=rk4,rk4: .rk4. and .rk4. are the same"):
        build_config(IntegratorStudyConfig, sets=["methods=rk4,rk4"])
    with pytest.raises(ConfigError, match="methods=leapfrog: each entry must be one of"):
        build_config(IntegratorStudyConfig, sets=["methods=leapfrog"])


def test_model_file_missing_malformed_or_incomplete(tmp_path, capsys):
    out = tmp_path / "run"
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body>")
    incomplete = tmp_path / "incomplete.xml"
    incomplete.write_text("<mujoco><worldbody><body name='forearm'><joint name='elbow'/>"
                          "<geom size='0.1'/></body></worldbody></mujoco>")
    cases = [(tmp_path / "missing.xml", "no such file"), (bad, "not a valid MJCF file"),
             (incomplete, "the elbow needs actuator 'applied_torque'")]
    for path, fragment in cases:
        code = main(["run", "elbow-cocontraction", "--set", f"model_file={path}",
                     "--out", str(out)])
        err = capsys.readouterr().err.strip()
        assert code == 2 and "\n" not in err
        assert f"model_file={path}" in err and fragment in err, err
        assert not out.exists()


def test_users_own_model_file_runs(tmp_path):
    own = tmp_path / "elbow"
    shutil.copytree(model_path("human_elbow", "scene.xml").parent, own)
    xml = own / "human_elbow.xml"
    xml.write_text(xml.read_text().replace('mass="1.77"', 'mass="1.80"'))
    cfg = build_config(ElbowCocontractionConfig, sets=[
        f"model_file={own / 'scene.xml'}", "cocontraction=0", "phase_duration_s=1.0",
        "ramp_period_s=1.0", "settle_s=0.5"])
    model = cfg.model()
    assert model.body("forearm").mass[0] == pytest.approx(1.80)
    assert simulate_elbow(cfg).status == "ok"


@pytest.mark.parametrize("experiment, setting, fragment", [
    ("sysid", "limb=knee", "limb=knee: must be one of"),
    ("limb-stiffness", "limb=knee", "limb=knee: must be one of"),
    ("sysid", "cocontraction=-0.1", "cocontraction=-0.1: each value must be in [0, 1]"),
    ("sysid", "trials=0", "trials=0: value must be in [1, 1000]"),
    ("sysid", "seed=1.5", "seed=1.5: must be an integer"),
    ("integrator-study", "timesteps_s=0", "timesteps_s=0: each value must be in (0, 0.05]"),
    ("integrator-study", "workers=inf", "workers=inf: must be an integer"),
])
def test_other_experiments_reject_bad_values(tmp_path, capsys, experiment, setting, fragment):
    out = tmp_path / "run"
    assert main(["run", experiment, "--set", setting, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and fragment in err, err
    assert not out.exists()
