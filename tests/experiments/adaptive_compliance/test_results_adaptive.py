"""The adaptive-compliance sections of ``results.md``: which strategies cycled and which stayed
out are read off the table, the estimate's verdict flips at its stated edge, and a strategy
that was never confident or diverged is said so without numbers of its own."""

from __future__ import annotations

import copy

import pytest

from experiments.adaptive_compliance.results import adaptive_account
from experiments.adaptive_compliance.scoring import headline


def _row(name, cycle, seconds, mean, **more):
    row = {"strategy": name, "status": "ok", "limit_cycle": cycle, "time_in_cycle_s": seconds,
           "largest_cycle_amplitude_rad": 0.002 if cycle else 0.0, "transparency_mean": mean,
           "windows_judged": 56, "windows_not_judged": 0, "peak_torque_nm": 0.72,
           "task_error_rms_nm": 0.087, "estimate_confident_fraction": None,
           "estimate_boundary_error_median": None, "commanded_stiffness_end_nm_rad": 100.0}
    return {**row, **more}


def adaptive_summary(limb="finger", device="ideal", task="wall") -> dict:
    """A summary with the keys the headline and the discussion read (numbers of a real run)."""
    scheduled = _row("scheduled", False, 0.0, 0.6805, windows_judged=45, windows_not_judged=11,
                     estimate_confident_fraction=0.7913, estimate_boundary_error_median=0.2437,
                     estimate_relaxed_median_nm_rad=118.5, estimate_max_level_median_nm_rad=112.6,
                     boundary_relaxed_nm_rad=115.0, boundary_max_level_nm_rad=82.1,
                     commanded_stiffness_end_nm_rad=78.0)
    rows = [_row("passivity", False, 0.0, 1.018, rendered_stiffness_nm_rad=98.5,
                 rendered_damping_nms_rad=0.21), scheduled, _row("tank", True, 1.5, 0.78),
            _row("fixed", True, 2.001, 1.018)]
    if task == "target":
        for r, e in zip(rows, (1.729e-3, 8.318e-3, 5.361e-3, 1.748e-3), strict=True):
            r["target_error_rms_rad"] = e
    out = {"limb": limb, "device": device, "task": task, "stiffness_nm_rad": 100.0,
           "strategies": rows, "ranking": [r["strategy"] for r in rows],
           "theory": [{"level": 0.0, "linear_boundary_nm_rad": 115.0},
                      {"level": 1.0, "linear_boundary_nm_rad": 82.1}],
           "findings": ["linear boundary 115 N m/rad relaxed, 82.1 at level 1"]}
    if task == "target":
        out.update(target_amplitude_rad=0.025, target_frequency_hz=0.2)
    return out


def _text(summary):
    return "\n".join(adaptive_account(summary, {}))


def test_cycled_and_stayed_out_are_the_tables():
    text = _text(adaptive_summary())
    assert "Entered a limit cycle: tank (1.5 s in a cycle, largest 2 mrad); fixed (2.001 s" in text
    assert ("Stayed out: passivity at K/K_lin 1.018 on average (rendering 98.5 N m/rad and "
            "0.21 N m s/rad)") in text
    assert "scheduled at K/K_lin 0.6805 on average (45 of 56 windows judged)" in text
    assert "passivity rendered the stiffest wall" in text
    s = adaptive_summary()
    for r in s["strategies"]:
        r["limit_cycle"] = False
    assert "No strategy entered a limit cycle" in _text(s)
    assert headline(adaptive_summary())[0][1] == "finger, ideal, wall, 100 N m/rad"


@pytest.mark.parametrize("top, follows", [(102.04, True), (102.06, False)])
def test_the_estimate_follows_when_it_moves_half_the_boundarys_drop(top, follows):
    """The boundary drops 115 -> 82.1 N m/rad; the estimate (118.5 relaxed) follows when it
    moves at least half that, 16.45: to 102.05 at the top, the edge held on either side."""
    s = adaptive_summary()
    s["strategies"][1]["estimate_max_level_median_nm_rad"] = top
    text = _text(s)
    assert ("follows the co-contraction" in text) is follows
    assert ("does not follow" in text) is not follows


def test_never_confident_and_diverged_say_so():
    s = adaptive_summary(device="realistic")
    s["strategies"][1].update(estimate_confident_fraction=0.0, commanded_stiffness_end_nm_rad=5.0)
    s["strategies"][3]["status"] = "diverged"
    text = _text(s)
    assert "was never confident: it stayed at 5 N m/rad" in text
    assert "Diverged: fixed." in text and "fixed (2.001" not in text


def test_the_target_task_reports_each_following_error():
    text = _text(adaptive_summary(task="target"))
    assert "passivity 1.729 mrad RMS; scheduled 8.318 mrad RMS" in text
    rows = headline(adaptive_summary(task="target"))
    assert rows[0][1] == "finger, ideal, wall moving 25 mrad at 0.2 Hz, 100 N m/rad"


def test_a_number_changed_in_the_summary_changes_the_text():
    s = adaptive_summary()
    changed = copy.deepcopy(s)
    changed["strategies"][1]["transparency_mean"] = 0.5123
    assert "0.6805" in _text(s) and "0.6805" not in _text(changed) and "0.5123" in _text(changed)
