"""Direction of the dominant poles from relaxed to tensed: the classifier against the
mass-spring-damper's closed-form poles, the wrist on both sides of critical damping, and the
registered sweep (``testbed run pole-direction``): its bisection against the
mass-spring-damper's analytic flip point, the limbs' relaxed poles and crossovers against
``J s^2 + BP s + KP``, and the published range."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments.analysis.pole_moves import SEED_SIDE, describe_direction
from experiments.pole_direction.config import PoleDirectionConfig
from experiments.pole_direction.run import (
    PUBLISHED,
    crossover,
    damping_sweep,
    equivalent_damping_ratio,
    headline,
    limb_poles,
    run_pole_direction,
    sweep_limb,
)
from experiments.sysid.config import SysidConfig
from humanarm.limbs import wrist_preset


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


# --- the registered sweep (testbed run pole-direction) ---------------------------------------


def _msd_direction(b, j=1.0, k_lo=1.0, k_hi=16.0):
    return describe_direction(_msd(j, b, k_lo), _msd(j, b, k_hi))["direction"]


def test_crossover_finds_the_mass_spring_dampers_flip_to_the_seeds_side():
    """J = 1, K 1 -> 16: the relaxed pair is real from B = 2 sqrt(J K_lo) = 2, the tensed one
    from B = 2 sqrt(J K_hi) = 8; the seed's side (both real) begins at 8 exactly."""
    assert _msd_direction(1.0) == "pair up the imaginary axis"
    assert _msd_direction(4.0) == "real pair became complex"
    flip = crossover(_msd_direction, 3.0, 50.0, 1e-6)
    a, b = flip["bracket_nms_rad"]
    assert a <= 8.0 <= b and b / a - 1 <= 1e-6
    assert flip["value_nms_rad"] == pytest.approx(8.0, rel=1e-6)
    assert flip["below"] == "real pair became complex" and flip["above"] == SEED_SIDE
    # the threshold at its edge: just below 8 the tensed pair is still complex
    assert _msd_direction(8.0 * (1 - 1e-6)) != SEED_SIDE
    assert _msd_direction(8.0 * (1 + 1e-6)) == SEED_SIDE
    relaxed = crossover(lambda b: _msd_direction(b) == "pair up the imaginary axis", 0.5, 3.0,
                        1e-6)
    assert relaxed["value_nms_rad"] == pytest.approx(2.0, rel=1e-6)
    with pytest.raises(ValueError, match="both"):
        crossover(_msd_direction, 9.0, 50.0, 1e-6)


def test_equivalent_damping_ratio_is_the_second_order_systems():
    assert equivalent_damping_ratio(_msd(1, 10, 1)) == pytest.approx(5.0)
    assert equivalent_damping_ratio(_msd(1, 1, 10)) == pytest.approx(1 / (2 * math.sqrt(10)))
    assert equivalent_damping_ratio([[-1.0, 0.0], [2.0, 0.0]]) is None


def test_wrist_sweep_against_its_mass_spring_damper():
    """Relaxed (no muscle force) the splinted wrist is ``J s^2 + BP s + KP``: its poles, its
    critical BP = 2 sqrt(J KP) and the published edge (damping ratio 1/sqrt 2, so BP =
    sqrt(2 J KP)) follow in closed form; the flip to the seed's side lies above that edge."""
    config = PoleDirectionConfig(limbs=("wrist",), points=9, bisect_rtol=1e-5)
    s = sweep_limb(config, "wrist")
    j, k = s["inertia_kg_m2"], s["stiffness_nm_rad"]
    assert s["relaxed_vs_msd_max_relative_error"] < 1e-8
    crit = s["relaxed_critical"]
    a, b = crit["bracket_nms_rad"]
    assert a <= 2 * math.sqrt(j * k) <= b and b / a - 1 <= 1e-5
    assert s["published"]["damping_max_nms_rad"] == pytest.approx(math.sqrt(2 * j * k),
                                                                  rel=1e-5)
    assert s["seed_side_from_nms_rad"] > s["published"]["damping_max_nms_rad"]
    assert s["seed_observation"].startswith("above the published range")
    assert s["seed_side_points_in_published_range"] == 0 < s["points_in_published_range"]
    assert s["preset"]["direction"] == "pair up the imaginary axis"
    assert s["preset"]["relaxed_damping_ratio"] == pytest.approx(
        0.03 / (2 * math.sqrt(j * k)), rel=1e-8)
    # on the limb itself, at the analytic edge: complex just below, real just above
    edge = 2 * math.sqrt(j * k)
    below = limb_poles(wrist_preset(damping_nms_rad=edge * (1 - 1e-3)), "wrist", 0.0)
    above = limb_poles(wrist_preset(damping_nms_rad=edge * (1 + 1e-3)), "wrist", 0.0)
    assert below["damping_ratio"] == pytest.approx(1.0, abs=2e-3)
    assert above["damping_ratio"] is None


def test_finger_has_no_published_range_and_says_so(tmp_path):
    assert PUBLISHED["finger"] is None
    config = PoleDirectionConfig(limbs=("finger",), points=5, damping_min_nms_rad=0.01,
                                 damping_max_nms_rad=0.2, bisect_rtol=1e-3)
    summary = run_pole_direction(config, tmp_path)
    s = summary["limbs"]["finger"]
    assert s["published"] is None and s["seed_observation"] == "no published damping range found"
    j, k = s["inertia_kg_m2"], s["stiffness_nm_rad"]
    assert s["relaxed_critical"]["value_nms_rad"] == pytest.approx(2 * math.sqrt(j * k),
                                                                   rel=1e-3)
    assert (tmp_path / "pole_direction.png").stat().st_size > 0
    rows = dict((q, v) for q, v, _ in headline(summary))
    assert rows["finger: published relaxed damping allows BP up to"] is None


@pytest.mark.parametrize("sets, match", [
    ({"damping_min_nms_rad": 0.5, "damping_max_nms_rad": 0.1}, "must be below"),
    ({"relaxed": 1.0, "tensed": 0.5}, "must be below tensed"),
    ({"limbs": ("wrist", "wrist")}, "named twice"),
])
def test_pole_direction_config_refuses_bad_values(sets, match):
    with pytest.raises(ValueError, match=match):
        PoleDirectionConfig(**sets)


def test_the_published_bound_is_where_the_resonance_peak_appears():
    """The wrist's published bound is a damping ratio below 1/sqrt 2 because its relaxed
    torque-to-angle response has a resonance: ``|1 / (K - J w^2 + j B w)|`` rises above its
    static value at small ``w`` only below that ratio (J = K = 1, B = 2 zeta)."""
    zmax = PUBLISHED["wrist"]["relaxed_damping_ratio_max"]
    w = np.array([1e-2, 3e-2])

    def gain_rises(zeta):
        g = np.abs(1.0 / (1.0 - w**2 + 2j * zeta * w))
        return bool(np.all(g > 1.0))

    assert gain_rises(zmax * (1 - 1e-3)) and not gain_rises(zmax * (1 + 1e-3))


def test_a_published_range_reaching_the_flip_puts_the_seed_inside(monkeypatch):
    """Where the seed lies is chosen by the numbers: with a bound of damping ratio 2 the
    wrist's range reaches BP = 2 * 2 sqrt(J KP), above the flip at 2 sqrt(J KP)."""
    from experiments.pole_direction import run as pole_direction

    monkeypatch.setitem(pole_direction.PUBLISHED, "wrist",
                        {**PUBLISHED["wrist"], "relaxed_damping_ratio_max": 2.0})
    s = sweep_limb(PoleDirectionConfig(limbs=("wrist",), points=7, bisect_rtol=1e-4), "wrist")
    j, k = s["inertia_kg_m2"], s["stiffness_nm_rad"]
    assert s["published"]["damping_max_nms_rad"] == pytest.approx(4 * math.sqrt(j * k),
                                                                  rel=1e-3)
    assert s["seed_observation"] == "inside the published range"
    assert 0 < s["seed_side_points_in_published_range"] < s["points_in_published_range"]
