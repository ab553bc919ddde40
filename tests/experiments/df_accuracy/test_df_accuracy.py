"""The df-accuracy experiment (:mod:`experiments.df_accuracy`): the distribution's arithmetic
against a hand-computed case, the unsafe-side flag at its edge, the first interval's
bisection, the statuses of a scenario unstable at the lowest level end to end, bad input."""

from __future__ import annotations

import json

import pytest

from experiments.cli import main
from experiments.df_accuracy.accuracy import compare, distribution, first_onset
from experiments.df_accuracy.config import DfAccuracyConfig
from experiments.df_accuracy.run import headline
from experiments.framework.config import build_config
from experiments.framework.config_fields import ConfigError


def onset(x, width=0.02):
    return {"status": "onset", "onset": x, "bracket": [x - width / 2, x + width / 2]}


STABLE = {"status": "stable", "onset": None, "bracket": None}
AT_LOWEST = {"status": "unstable_at_lowest", "onset": 0.0, "bracket": None}


def labelled(name, sim, df):
    return {"label": name, **compare(sim, df)}


def test_distribution_of_a_hand_computed_case():
    """Errors -0.1, 0.02, 0.06, 0.3 (n = 4): median (0.02 + 0.06) / 2 = 0.04; quartiles at
    positions 0.75 and 2.25 of the sorted errors, -0.1 + 0.75 x 0.12 = -0.01 and
    0.06 + 0.25 x 0.24 = 0.12. Unsafe: the +0.06 (df 0.56 above the bracket's 0.51) and +0.3
    (0.8 above 0.51), and the scenario whose df is stable where the simulation has an onset;
    not the +0.02 (0.52 above 0.5 but inside the 0.04-wide bracket [0.48, 0.52])."""
    rows = [labelled("a", onset(0.5), onset(0.4)),
            labelled("b", onset(0.5, 0.04), onset(0.52)),
            labelled("c", onset(0.5), onset(0.56)),
            labelled("d", onset(0.5), onset(0.8)),
            labelled("e", onset(0.3), STABLE),
            labelled("f", STABLE, onset(0.7)),
            labelled("g", STABLE, STABLE)]
    rows[3]["intervals_sim"] = [{"from_bracket": [0.4, 0.5]}, {"from_bracket": [0.8, 0.9]}]
    d = distribution(rows)
    assert d["scenarios"] == 7 and d["count"] == 4
    assert d["median"] == pytest.approx(0.04)
    assert d["q1"] == pytest.approx(-0.01) and d["q3"] == pytest.approx(0.12)
    assert d["min"] == pytest.approx(-0.1) and d["max"] == pytest.approx(0.3)
    assert d["mean_abs"] == pytest.approx((0.1 + 0.02 + 0.06 + 0.3) / 4)
    assert d["unsafe_labels"] == ["c", "d", "e"] and d["unsafe"] == 3
    assert d["unsafe_fraction"] == pytest.approx(3 / 7)
    assert d["sim_onsets"] == 5 and d["unsafe_fraction_of_sim_onsets"] == pytest.approx(3 / 5)
    assert d["largest_unsafe_error"] == pytest.approx(0.3)
    assert d["unsafe_without_df_onset"] == 1
    assert d["no_onset"] == {"simulation": ["f"], "describing functions": ["e"], "both": ["g"]}
    assert d["no_onset_count"] == 3 and d["both_at_lowest"] == 0
    assert d["several_sim_intervals"] == ["d"]


def test_an_empty_distribution_has_no_numbers():
    d = distribution([labelled("g", STABLE, STABLE)])
    assert d["count"] == 0 and d["median"] is None and d["largest_unsafe_error"] is None
    assert d["unsafe"] == 0 and d["unsafe_fraction_of_sim_onsets"] is None


@pytest.mark.parametrize("df_onset, unsafe", [(0.80, False), (0.81, False), (0.8101, True),
                                              (0.9, True), (0.0, False)])
def test_unsafe_side_is_strictly_above_the_simulated_unstable_end(df_onset, unsafe):
    """Simulated bracket [0.79, 0.81]: a df onset at its unstable end 0.81 is not above it."""
    sim = {"status": "onset", "onset": 0.80, "bracket": [0.79, 0.81]}
    df = {"status": "onset" if df_onset else "unstable_at_lowest", "onset": df_onset,
          "bracket": [df_onset - 5e-4, df_onset + 5e-4] if df_onset else None}
    out = compare(sim, df)
    assert out["unsafe"] is unsafe and out["sim_unstable_from"] == 0.81
    assert out["error"] == pytest.approx(df_onset - 0.80)


def test_unsafe_side_when_one_side_has_no_onset_or_is_unstable_at_the_lowest_level():
    both_low = compare(AT_LOWEST, AT_LOWEST)
    assert not both_low["unsafe"] and both_low["error"] == 0.0 and both_low["no_onset"] is None
    above_lowest = compare(AT_LOWEST, onset(0.05))
    assert above_lowest["unsafe"] and above_lowest["error"] == pytest.approx(0.05)
    df_stable = compare(AT_LOWEST, STABLE)
    assert df_stable["unsafe"] and df_stable["error"] is None
    assert df_stable["no_onset"] == "describing functions"
    sim_stable = compare(STABLE, onset(0.3))
    assert not sim_stable["unsafe"] and sim_stable["error"] is None
    assert sim_stable["no_onset"] == "simulation"


def test_first_onset_bisects_the_first_intervals_lower_end_only():
    calls = []

    def unstable(x):
        calls.append(x)
        return 0.3 <= x < 0.7

    levels = [0.0, 0.5, 1.0]
    out = first_onset(levels, [unstable(x) for x in levels], unstable, 0.01)
    calls = calls[3:]
    assert out["status"] == "onset" and all(0.0 < x < 0.5 for x in calls)
    lo, hi = out["bracket"]
    assert hi - lo <= 0.01 and lo < 0.3 <= hi
    assert out["intervals"][0]["to_bracket"] == [0.5, 1.0]   # left coarse
    low = first_onset(levels, [True, True, False], lambda x: pytest.fail("bisected"), 0.01)
    assert low["status"] == "unstable_at_lowest" and low["onset"] == 0.0
    assert low["bracket"] is None


def test_two_scenarios_unstable_at_the_lowest_level_end_to_end(tmp_path, capsys):
    """The wrist under a K = 25 N m/rad spring is unstable with the person relaxed (its
    linear onset is 0): both onsets are the lowest level, status unstable_at_lowest, error
    0, not on the unsafe side; the summary, figure and headline say so."""
    out = tmp_path / "dfa"
    code = main(["run", "df-accuracy", "--out", str(out), "--set", "limbs=wrist",
                 "--set", "devices=realistic", "--set", "stiffness_wrist_nm_rad=25",
                 "--set", "offsets_rad=0.05,0.1", "--set", "points=3",
                 "--set", "tolerance=0.1", "--set", "duration_s=1.5",
                 "--set", "verdict_settle_s=0.5", "--set", "workers=1"])
    assert code == 0, capsys.readouterr().err
    assert {"summary.json", "config.toml", "df_accuracy.png"} <= {p.name for p in out.iterdir()}
    summary = json.loads((out / "summary.json").read_text())
    assert [s["label"] for s in summary["scenarios"]] == ["wrist realistic K=25 A=0.05",
                                                          "wrist realistic K=25 A=0.1"]
    for s in summary["scenarios"]:
        assert s["status_sim"] == s["status_df"] == "unstable_at_lowest", s
        assert s["onset_sim"] == s["onset_df"] == 0.0 and s["error"] == 0.0
        assert not s["unsafe"] and s["runs"][0]["unstable"]
        assert "unstable already at co-contraction 0" in s["reason_sim"]
    d = summary["distribution"]
    assert d["count"] == 2 and d["both_at_lowest"] == 2 and d["unsafe"] == 0
    rows = dict((q, v) for q, v, _ in headline(summary))
    assert rows["scenarios (both with an onset)"].startswith("2 (2; 2 both unstable")
    assert rows["on the unsafe side (df above the simulation)"].startswith("0 of 2")


@pytest.mark.parametrize("sets, fragment", [
    (["limbs=elbow"], "limbs"),
    (["devices=perfect"], "devices"),
    (["offsets_rad=0.5"], "offsets_rad"),
    (["offsets_rad=0.05,0.05"], "offsets_rad"),
    (["verdict_settle_s=4"], "verdict_settle_s"),
    (["stiffness_finger_nm_rad=-1"], "stiffness_finger_nm_rad"),
])
def test_bad_input_is_one_line_exit_2_and_no_folder(tmp_path, capsys, sets, fragment):
    out = tmp_path / "run"
    args = [a for s in sets for a in ("--set", s)]
    assert main(["run", "df-accuracy", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and fragment in err, err
    assert not out.exists()
    with pytest.raises(ConfigError, match=fragment):
        build_config(DfAccuracyConfig, sets=sets)


def test_the_default_grid_has_24_scenarios_over_the_four_axes():
    config = DfAccuracyConfig()
    grid = config.scenarios()
    assert len(grid) == 24 >= 20
    assert {(s["limb"], s["device"]) for s in grid} == {
        (limb, dev) for limb in ("wrist", "finger") for dev in ("realistic", "friction_x2")}
    cfg = config.onset_config({"limb": "finger", "device": "friction_x2",
                               "stiffness_nm_rad": 21.0, "offset_rad": 0.1})
    assert cfg.friction_nm == pytest.approx(0.02) and cfg.offset_rad == 0.1
    assert cfg.counts_per_rev == 4096
