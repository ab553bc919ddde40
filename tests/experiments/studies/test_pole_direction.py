"""Direction of the dominant poles from relaxed to tensed: the classifier against the
mass-spring-damper's closed-form poles, and the wrist on both sides of critical damping."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.studies.pole_direction import SEED_SIDE, damping_sweep, describe_direction
from experiments.studies.sysid.trials import SysidConfig


def _msd(j, b, k):
    return np.roots([j, b, k]).astype(complex)


def test_overdamped_stiffening_moves_the_fast_pole_toward_the_origin():
    # J = 1, B = 10: K 1 -> 16 keeps B^2 > 4 J K; the fast pole (-B - sqrt(B^2 - 4K)) / 2 rises
    move = describe_direction(_msd(1, 10, 1), _msd(1, 10, 16))
    assert move["direction"] == SEED_SIDE and move["seed_side"]
    assert move["fast_pole_from_1_s"] == pytest.approx(-(10 + np.sqrt(96)) / 2)
    assert move["fast_pole_to_1_s"] == pytest.approx(-8.0)


def test_underdamped_stiffening_moves_the_pair_up_the_imaginary_axis():
    move = describe_direction(_msd(1, 1, 10), _msd(1, 1, 100))
    assert move["direction"] == "pair up the imaginary axis" and not move["seed_side"]
    assert move["pair_to_1_s"][1] == pytest.approx(np.sqrt(100 - 0.25))
    assert describe_direction(_msd(1, 10, 1), _msd(1, 10, 100))["direction"] == \
        "real pair became complex"


def test_wrist_on_both_sides_of_critical_damping():
    """The preset's BP = 0.03 (damping ratio 0.26): the pair rises; BP = 0.2 (overdamped
    relaxed): the fast real pole moves toward the origin, the seed's observation."""
    under, over = damping_sweep("wrist", (0.03, 0.2))
    assert under["direction"] == "pair up the imaginary axis"
    assert under["relaxed"]["damping_ratio"] == pytest.approx(0.26, abs=0.01)
    assert over["direction"] == SEED_SIDE
    assert over["fast_pole_to_1_s"] > 0.5 * over["fast_pole_from_1_s"]


def test_sysid_limb_damping_is_validated():
    assert SysidConfig(limb_damping_nms_rad=0.2).limb_preset().damping_nms_rad == 0.2
    assert SysidConfig().limb_preset().damping_nms_rad == 0.03
    with pytest.raises(ValueError, match="limb_damping_nms_rad=0.2: not with greybox"):
        SysidConfig(limb_damping_nms_rad=0.2, greybox=True)
