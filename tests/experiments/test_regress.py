"""The CI regression of limit-cycle onset: the default scenarios against the kept baselines."""

import json
import shutil

import pytest

from experiments import regress as regress_module
from experiments.cli import main
from experiments.regress import BASELINES, SCENARIOS, regress


@pytest.mark.parametrize("scenario", SCENARIOS, ids=[s.name for s in SCENARIOS])
def test_default_onsets_match_the_baselines(scenario, capsys):
    """Recomputes each scenario; fails CI when a change moves an onset beyond tolerance of its
    baseline, or the simulation away from the run's own linear theory."""
    assert regress(names=[scenario.name]) == 0, capsys.readouterr().out
    out = capsys.readouterr().out
    assert f"{scenario.name}: {scenario.key}" in out and "within tolerance" in out


def test_every_scenario_has_a_baseline_with_its_tolerance():
    for s in SCENARIOS:
        record = json.loads((BASELINES / f"{s.name}.json").read_text())
        assert record["experiment"] == s.experiment and record["key"] == s.key
        assert record["abs_tolerance"] == s.abs_tolerance
        assert record["rel_tolerance"] == s.rel_tolerance
        assert record.get("theory_key") == s.theory_key


def test_every_onset_scenario_has_an_onset_inside_the_range_matching_its_theory():
    """Each default scenario shows an onset strictly inside (0, 1), simulated within its
    tolerance of the linear theory, oscillating at the theory's frequency."""
    onsets = [s for s in SCENARIOS if s.experiment == "onset"]
    assert {tuple(sorted(set(s.sets) & {"limb=finger", "limb=elbow"})) for s in onsets} >= {
        (), ("limb=finger",), ("limb=elbow",)}
    assert any("pad_stiffness_n_m=none" in s.sets for s in onsets)
    for s in SCENARIOS:
        if s.theory_key is None:
            continue                    # the realistic device: the next test
        record = json.loads((BASELINES / f"{s.name}.json").read_text())
        value, theory = record["value"], record["theory_value"]
        assert abs(value - theory) <= s.theory_tolerance(theory), s.name
        assert record["frequency_sim_hz"] == pytest.approx(record["frequency_theory_hz"],
                                                           rel=0.01), s.name
        if s in onsets:
            assert 0.0 < value < 1.0, s.name


def test_every_onset_scenario_runs_on_both_devices_and_friction_delays_the_onset():
    """Each onset scenario runs on the realistic device (the default, its baseline alone) and
    on the ideal one (``-ideal``, against its linear theory); from the realistic 0.05 rad start
    the onset lies above the ideal device's (friction damps more than the encoder excites
    there) and below 1, and the baseline keeps the predictions beside it."""
    onsets = {s.name: s for s in SCENARIOS if s.experiment == "onset"}
    realistic = [s for s in onsets.values() if "device=ideal" not in s.sets]
    assert len(realistic) == 5 and len(onsets) == 10
    for s in realistic:
        ideal = onsets[f"{s.name}-ideal"]
        assert ideal.sets == ("device=ideal", *s.sets) and s.theory_key is None
        assert ideal.theory_key == "onset_theory"
        record = json.loads((BASELINES / f"{s.name}.json").read_text())
        ideal_record = json.loads((BASELINES / f"{ideal.name}.json").read_text())
        assert ideal_record["value"] + 0.01 < record["value"] < 1.0, s.name
        assert record["onset_theory"] == pytest.approx(ideal_record["theory_value"], abs=0.01)
        assert record["onset_independent"] == pytest.approx(record["onset_theory"], rel=0.1)


def _summary(scenario, value, theory="same", status="onset"):
    out = {scenario.key: value}
    if scenario.experiment == "onset":
        out["simulation"] = {"status": status}
    if scenario.theory_key is not None:
        out[scenario.theory_key] = value if theory == "same" else theory
    return out


def test_a_loop_unstable_at_the_lowest_level_fails_against_an_onset_within_tolerance(
        tmp_path, monkeypatch):
    """The status is compared before the value: an onset 0.005 above the sweep's lowest level
    and a loop already unstable there are within the 0.01 tolerance of each other, and are not
    the same result."""
    folder = tmp_path / "baselines"
    shutil.copytree(BASELINES, folder)
    onset = SCENARIOS[0]
    path = folder / f"{onset.name}.json"
    record = json.loads(path.read_text())
    assert record["status"] == "onset"
    path.write_text(json.dumps({**record, "value": 0.005}))
    lines = []
    monkeypatch.setattr(regress_module, "_run",
                        lambda s: _summary(s, 0.0, status="unstable_at_lowest"))
    assert regress(names=[onset.name], baselines=folder, log=lines.append) == 1
    assert lines[-1] == (f"regress: FAIL {onset.name}: the simulated sweep is "
                         f"unstable_at_lowest against baseline onset ({path})")
    monkeypatch.setattr(regress_module, "_run", lambda s: _summary(s, 0.0))
    assert regress(names=[onset.name], baselines=folder, log=lines.append) == 0
    path.write_text(json.dumps({**record, "status": "fine"}))
    with pytest.raises(regress_module.BaselineError, match="key 'status' is 'fine', must be "
                       "one of onset, unstable_at_lowest, stable"):
        regress(names=[onset.name], baselines=folder, log=lines.append)


def test_a_moved_onset_fails_naming_scenario_baseline_value_and_tolerance(tmp_path,
                                                                          monkeypatch):
    folder = tmp_path / "baselines"
    shutil.copytree(BASELINES, folder)
    onset = SCENARIOS[0]
    baseline = json.loads((folder / f"{onset.name}.json").read_text())["value"]
    moved = baseline + 0.05
    monkeypatch.setattr(regress_module, "_run", lambda s: _summary(s, moved))
    lines = []
    assert regress(names=[onset.name], baselines=folder, log=lines.append) == 1
    message = lines[-1]
    assert message.startswith(f"regress: FAIL {onset.name}: onset_sim {moved:.6g} against "
                              f"baseline {baseline:.6g}")
    assert str(folder / f"{onset.name}.json") in message and "tolerance 0.01" in message
    # No onset at all is a failure too.
    monkeypatch.setattr(regress_module, "_run", lambda s: _summary(s, None))
    assert regress(names=[onset.name], baselines=folder, log=lines.append) == 1
    assert "found no onset" in lines[-1]
    # --update rewrites the baseline deliberately, and then it passes.
    monkeypatch.setattr(regress_module, "_run", lambda s: _summary(s, moved))
    assert regress(names=[onset.name], baselines=folder, update=True, log=lines.append) == 0
    assert json.loads((folder / f"{onset.name}.json").read_text())["value"] == moved
    assert regress(names=[onset.name], baselines=folder, log=lines.append) == 0


def test_a_simulation_away_from_its_theory_fails_even_when_updating(tmp_path, monkeypatch):
    folder = tmp_path / "baselines"
    shutil.copytree(BASELINES, folder)
    onset = next(s for s in SCENARIOS if s.theory_key is not None)
    baseline = json.loads((folder / f"{onset.name}.json").read_text())["value"]
    monkeypatch.setattr(regress_module, "_run", lambda s: _summary(s, baseline, baseline + 0.02))
    for update in (False, True):
        lines = []
        assert regress(names=[onset.name], baselines=folder, update=update,
                       log=lines.append) == 1
        assert lines[-1].startswith(f"regress: FAIL {onset.name}: onset_sim {baseline:.6g} "
                                    f"against onset_theory {baseline + 0.02:.6g}")
        assert "tolerance 0.015" in lines[-1]


def test_unknown_scenario_is_a_one_line_error(capsys):
    assert main(["regress", "--scenario", "nope"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "unknown scenario 'nope'; allowed:" in err


def test_missing_baseline_fails(tmp_path, monkeypatch):
    monkeypatch.setattr(regress_module, "_run", lambda s: _summary(s, 0.5))
    lines = []
    assert regress(names=[SCENARIOS[0].name], baselines=tmp_path, log=lines.append) == 1
    assert "no baseline at" in lines[-1]
