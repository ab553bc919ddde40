"""Tests of :mod:`experiments.sysid.greybox`: ``mujoco.sysid`` fits of the splinted limb,
with truth.

The truth for a relaxed limb is the preset's passive joint: at zero excitation the testbed
muscle's force ``a G`` is exactly 0, so the ``passive`` model (muscles deleted) is the true
scene, and a fit to the unquantised q1 recovers the preset to 1e-8 (measured 1e-9). What is left
on the encoder's q1 is the measurement. The bounds, from the worst of several fits (relaxed,
rigid weld, device friction 0.01 N m, 1 s trials; module docstring of
experiments.sysid.greybox):

==========================  ===================================  ============================
case                        measured (worst)                     bound
==========================  ===================================  ============================
wrist, std 0.0075, 2 trials K 0.31 B 0.37 J 0.44 % (seed 0);     2 % each
                            one-trial fits up to 1.2 / 0.9 / 1.6
finger, std 0.03, 2 trials  K 0.15 B 0.09 J 5.1 % (one-trial     1 % for K and B, 10 % for J
                            fits)
fitted scene's poles        0.18 % (wrist)                       1 %
==========================  ===================================  ============================

The finger's inertia is 6 % of what the motor moves at q1 and its error is quantisation-limited
(it falls as 1 / amplitude: 21 % worst at std 0.0075, 5 % at 0.03), hence the larger
perturbation and the looser bound. ``calculate_intervals``' half-widths are not bounds of the
error (white-noise assumption; the errors are up to 18 times them), so they are only checked to
be finite and positive.
"""

from __future__ import annotations

import dataclasses
import json
import math

import mujoco
import numpy as np
import pytest

from experiments.analysis.mujoco_sysid import SysidUnavailable, require_sysid
from experiments.cli import main
from experiments.sysid.config import SysidConfig
from experiments.sysid.greybox import fit_greybox
from experiments.sysid.greybox_model import PARAMETERS, fit_spec, preset_values
from experiments.sysid.run import simulate_sysid

WRIST_BOUND = 0.02
FINGER_KB_BOUND = 0.01
FINGER_J_BOUND = 0.10
POLE_BOUND = 0.01
EXACT_BOUND = 1e-6


def _relaxed(limb: str, trials: int = 2, **changes):
    cfg = SysidConfig(limb=limb, cocontraction=(0.0,), trials=trials, window_s=(1.0,),
                      duration_s=1.0, **changes)
    return cfg, simulate_sysid(cfg)


@pytest.fixture(scope="module")
def wrist():
    return _relaxed("wrist")


def test_relaxed_wrist_recovers_the_preset_from_both_starts(wrist):
    cfg, result = wrist
    fit = fit_greybox(cfg, result.conditions[0], starts=(0.5, 2.0), model=result.model)
    assert fit.status == "ok" and fit.truth_applies and fit.trials_used == [0, 1]
    assert fit.truth == preset_values("wrist")
    assert len(fit.fits) == 2
    for one in fit.fits:
        for name in PARAMETERS:
            assert abs(one.relative_error[name]) < WRIST_BOUND, (name, one.relative_error)
            assert 0 < one.ci95[name] < math.inf
            assert not one.at_bound[name]
        assert one.diverged_rollouts == 0
    # the two starts reach the same optimum
    assert max(fit.spread_between_starts().values()) < 1e-5
    assert fit.poles_relative_error < POLE_BOUND
    # the limb's linearisation reads the preset back when relaxed
    low = fit.linearised_limb[0]
    assert low["stiffness"] == pytest.approx(1.0, rel=1e-6)
    assert low["damping"] == pytest.approx(0.03, rel=1e-6)
    summary = fit.as_dict()
    json.dumps(summary)
    assert summary["relative_error"] == fit.best.relative_error


def test_unquantised_data_is_recovered_exactly(wrist):
    """From the true q1 the only difference between data and model is the parameters."""
    cfg, result = wrist
    cond = result.conditions[0]
    exact = [dataclasses.replace(t, q1_encoder_rad=t.q1_rad - t.q1_rad[0])
             for t in cond.trials]
    fit = fit_greybox(cfg, dataclasses.replace(cond, trials=exact), trials=1,
                      starts=({"stiffness": 2.0, "damping": 0.5, "inertia": 2.0},),
                      model=result.model, compare=False)
    for name in PARAMETERS:
        assert abs(fit.best.relative_error[name]) < EXACT_BOUND, fit.best.relative_error


def test_relaxed_finger_recovers_the_preset():
    cfg, result = _relaxed("finger", perturbation_std_nm=0.03)
    fit = fit_greybox(cfg, result.conditions[0], starts=(2.0,), model=result.model,
                      compare=False)
    err = fit.best.relative_error
    assert abs(err["stiffness"]) < FINGER_KB_BOUND and abs(err["damping"]) < FINGER_KB_BOUND
    assert abs(err["inertia"]) < FINGER_J_BOUND, err


def test_muscle_structure_is_the_passive_one_when_relaxed(wrist):
    """With the muscles in the model (callbacks installed for every rollout, models compiled
    outside) the relaxed scene is the same: one iteration of each lands on the same point."""
    cfg, result = wrist
    kwargs = dict(trials=1, duration_s=0.3, starts=(2.0,), max_iters=1, model=result.model,
                  compare=False)
    passive = fit_greybox(cfg, result.conditions[0], structure="passive", **kwargs)
    muscles = fit_greybox(cfg, result.conditions[0], structure="muscles", **kwargs)
    assert fit_spec(cfg, "muscles").compile().na == 6
    assert fit_spec(cfg, "passive").compile().na == 0
    for name in PARAMETERS:
        assert muscles.best.values[name] == pytest.approx(passive.best.values[name], rel=1e-7)
    assert muscles.best.cost == pytest.approx(passive.best.cost, rel=1e-7)


@pytest.mark.slow
def test_tensed_wrist_passive_fit_absorbs_the_muscles():
    """The co-contracted wrist through a passive model: far more damping and stiffness, the
    inertia driven towards zero (a Maxwell element asks for a negative one), a poor fit."""
    cfg = SysidConfig(limb="wrist", cocontraction=(1.0,), trials=2, window_s=(1.0,),
                      duration_s=1.0)
    result = simulate_sysid(cfg)
    fit = fit_greybox(cfg, result.conditions[0], model=result.model)
    summary = fit.as_dict()
    assert not fit.truth_applies and summary["relative_error"] is None
    ratio = summary["ratio_to_preset"]
    assert ratio["damping"] > 10 and ratio["stiffness"] > 2 and ratio["inertia"] < 0.1
    assert fit.best.residual_rms > 30 * 2.3e-4          # the relaxed wrist's residual
    assert fit.linearised_limb[0]["damping"] > 50 * 0.03


@pytest.mark.slow
def test_tensed_wrist_with_muscles_in_the_model_finds_the_passive_joint():
    cfg = SysidConfig(limb="wrist", cocontraction=(1.0,), trials=1, window_s=(1.0,),
                      duration_s=1.0)
    result = simulate_sysid(cfg)
    fit = fit_greybox(cfg, result.conditions[0], structure="muscles", trials=1,
                      starts=(2.0,), model=result.model)
    assert fit.truth_applies
    err = fit.best.relative_error
    assert abs(err["inertia"]) < 0.05 and abs(err["damping"]) < 0.05
    # the passive stiffness is 3 % of the tensed joint's: poorly determined
    assert abs(err["stiffness"]) < 0.6
    assert fit.poles_relative_error < POLE_BOUND


@pytest.mark.parametrize("kwargs, fragment", [
    (dict(structure="lumped"), "structure='lumped': must be one of passive, muscles"),
    (dict(trials=0), "trials=0: must be an integer >= 1"),
    (dict(duration_s=5.0), "duration_s=5.0: must be in (0, 1.0]"),
    (dict(duration_s=0.0), "duration_s=0.0: must be in (0, 1.0]"),
    (dict(duration_s=0.005), "must cover at least 10 servo periods"),
    (dict(starts=()), "starts: give at least one initial guess"),
    (dict(starts=(0.0,)), "a start factor must be a number in (0.01, 100)"),
    (dict(starts=({"mass": 2.0},)), "unknown parameter(s) ['mass']"),
    (dict(max_iters=0), "max_iters=0: must be an integer >= 1"),
])
def test_bad_arguments_raise(wrist, kwargs, fragment):
    cfg, result = wrist
    with pytest.raises(ValueError) as info:
        fit_greybox(cfg, result.conditions[0], model=result.model, **kwargs)
    assert fragment in str(info.value)


def test_condition_without_its_state_raises(wrist):
    cfg, result = wrist
    bare = dataclasses.replace(result.conditions[0], state=None)
    with pytest.raises(ValueError, match="no settled state"):
        fit_greybox(cfg, bare, model=result.model)


def test_no_usable_trial_is_a_failed_fit(wrist):
    cfg, result = wrist
    cond = result.conditions[0]
    diverged = [dataclasses.replace(t, status="diverged") for t in cond.trials]
    fit = fit_greybox(cfg, dataclasses.replace(cond, trials=diverged), model=result.model)
    assert fit.status == "failed" and "no trial" in fit.cause and not fit.fits
    assert fit.as_dict()["values"] is None


def test_missing_sysid_is_one_clear_line(monkeypatch, tmp_path, capsys):
    import mujoco.sysid

    monkeypatch.delattr(mujoco.sysid, "optimize")
    with pytest.raises(SysidUnavailable, match=r"pip install 'mujoco\[sysid\]'"):
        require_sysid()
    out = tmp_path / "run"
    assert main(["run", "sysid", "--set", "greybox=true", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "greybox=true needs mujoco.sysid" in err, err
    assert not out.exists()


def test_cli_writes_the_greybox_fit(tmp_path):
    out = tmp_path / "sysid"
    args = ["run", "sysid", "--set", "trials=1", "--set", "cocontraction=0", "--set",
            "duration_s=1", "--set", "window_s=1", "--set", "settle_s=0.5", "--set",
            "greybox=true", "--set", "greybox_trials=1", "--set", "greybox_duration_s=1",
            "--set", "greybox_starts=2", "--out", str(out)]
    assert main(args) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["greybox"]["wall_time_s"] > 0
    assert summary["greybox"]["structure"] == "passive"
    fit = summary["conditions"][0]["greybox"]
    assert fit["status"] == "ok" and fit["truth_applies"]
    for name in PARAMETERS:
        assert abs(fit["relative_error"][name]) < WRIST_BOUND
        assert fit["ci95"][name] > 0
    assert len(fit["fitted_poles"]) == 2


@pytest.mark.parametrize("sets, fragment", [
    (["greybox=true", "greybox_trials=20"], "greybox_trials=20: must be <= trials=10"),
    (["greybox=true", "greybox_duration_s=3"], "greybox_duration_s=3.0: must be <= "
                                               "duration_s=2.0"),
    (["greybox_structure=lumped"], "greybox_structure=lumped: must be one of passive, muscles"),
    (["greybox_starts=0.5,100"], "greybox_starts=0.5,100: each value must be in (0.01, 100)"),
])
def test_bad_greybox_config_is_one_line(cli_rejects, sets, fragment):
    err = cli_rejects("sysid", sets)
    assert fragment in err, err


def test_callbacks_are_not_left_installed(wrist):
    from humanarm.callbacks import callbacks_installed

    cfg, result = wrist
    # the warning handler before: None, or dm_control's once anything imported dm_control.mujoco
    # (it installs its own at import, process-wide: docs/dm_control.md)
    before = mujoco.get_mju_user_warning()
    fit_greybox(cfg, result.conditions[0], structure="muscles", trials=1, duration_s=0.1,
                starts=(1.0,), max_iters=1, model=result.model, compare=False)
    assert not callbacks_installed()
    assert mujoco.get_mju_user_warning() is before
    # and models still compile afterwards
    assert fit_spec(cfg, "muscles").compile().nu == 6
    assert np.isfinite(result.model.opt.timestep)
