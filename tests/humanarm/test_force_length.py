"""The active force-length relation: its analytic form, its switch, the static stiffness it gives.

References: Thelen (2003) eq. 4, ``f_L = exp(-(l - 1)^2 / gamma)``, gamma = 0.45, checked at
its optimum and at its half-force points ``l = 1 +- sqrt(gamma ln 2)``; the static stiffness of
two springs in series (force-length slope and tendon) per muscle, in closed form, against the
linearised elbow and against a MuJoCo run held at a constant torque.
"""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from experiments.references.elbow_linear import (
    isometric_force_n,
    linear_stability,
    static_stiffness,
)
from humanarm.callbacks import HillMuscleCallbacks
from humanarm.elbow import ElbowPreset, elbow_model
from humanarm.hill import force_length, force_length_factor
from humanarm.muscle import HillMuscle
from humanarm.tendon import tendon_stretch

GAMMA = 0.45   # Thelen 2003


def test_force_length_is_thelens_gaussian():
    assert force_length(1.0, GAMMA) == 1.0
    half = math.sqrt(GAMMA * math.log(2.0))
    assert force_length(np.array([1 - half, 1 + half]), GAMMA) == pytest.approx([0.5, 0.5],
                                                                               rel=1e-14)
    # slope -2 (l - 1) / gamma f_L, by central differences of the function itself
    for x in (0.7, 0.9, 1.2):
        d = (force_length(x + 1e-6, GAMMA) - force_length(x - 1e-6, GAMMA)) / 2e-6
        assert d == pytest.approx(-2 * (x - 1) / GAMMA * force_length(x, GAMMA), rel=1e-8)


def test_scalar_factor_is_the_relation_in_metres_and_off_at_zero_width():
    m = HillMuscle(force_length=True, fl_rest_length=0.85, optimal_fibre_length_m=0.1)
    g, p = m.gainprm(), m.dynprm()
    for w1 in (-0.02, 0.0, 0.01):
        assert force_length_factor(w1, g[9], p[8]) == pytest.approx(
            force_length(0.85 + w1 / 0.1, GAMMA), rel=1e-14)
    assert force_length_factor(0.3, 0.0, 0.0) == 1.0
    off = HillMuscle()
    assert off.gainprm()[9] == 0.0 and off.dynprm()[8] == 0.0


def test_bad_force_length_parameters_are_rejected():
    with pytest.raises(ValueError, match="fl_width"):
        HillMuscle(fl_width=0.0)
    with pytest.raises(ValueError, match="force_length"):
        HillMuscle(force_length=1)


def _closed_form(preset: ElbowPreset, level: float) -> float:
    """KP + 2 r^2 (k_fl k_t / (k_fl + k_t)), k_fl = a F_max f_L'(l) / L0 at the equilibrium."""
    m = preset.muscle
    force = isometric_force_n(m, level)
    l_norm = m.fl_rest_length - float(tendon_stretch(force, m.tendon, m.tendon_k)) \
        / m.optimal_fibre_length_m
    slope = -2 * (l_norm - 1) / m.fl_width * force_length(l_norm, m.fl_width)
    k_fl = level * m.max_force_n * slope / m.optimal_fibre_length_m
    k_t = m.tendon_k
    return preset.stiffness_nm_rad + 2 * preset.moment_arm_m**2 * k_fl * k_t / (k_fl + k_t)


@pytest.mark.parametrize("rest", [0.8, 0.9])
@pytest.mark.parametrize("level", [0.5, 1.0])
def test_static_stiffness_matches_springs_in_series(level, rest):
    preset = ElbowPreset().with_muscle(force_length=True, fl_rest_length=rest)
    assert static_stiffness(preset, level) == pytest.approx(_closed_form(preset, level),
                                                            rel=1e-5)


def test_without_force_length_the_static_stiffness_is_kp():
    for level in (0.0, 0.5, 1.0):
        assert static_stiffness(ElbowPreset(), level) == pytest.approx(1.0, rel=1e-6)


def test_table1_tendon_pulls_the_fibre_off_the_curve():
    """Table 1's 2000 N/m tendon stretches 2.5 m at 5 kN, 21 optimal fibre lengths: with the
    relation on, the isometric force collapses to where the fibre stays on the curve (about
    5 % of F_max) and the static stiffness is nearly the tendons' own, 2 r^2 k_t; a tendon of
    physiological strain (3.3 % of 0.2 m at F_max, Zajac 1989) keeps the force near
    F_max f_L(l_ref), and the static stiffness is then the force-length slope's."""
    seed = HillMuscle(force_length=True)
    preset = ElbowPreset(muscle=seed)
    assert isometric_force_n(seed, 1.0) < 0.06 * seed.max_force_n
    tendons = 1.0 + 2 * preset.moment_arm_m**2 * seed.tendon_k
    assert 0.8 * tendons < static_stiffness(preset, 1.0) < tendons
    assert linear_stability(preset, 1.0)["stable"]
    stiff = replace(seed, tendon_k=seed.max_force_n / (0.033 * 0.2))
    f_iso = isometric_force_n(stiff, 1.0)
    assert f_iso == pytest.approx(stiff.max_force_n * force_length(0.9, GAMMA), rel=0.05)
    preset = ElbowPreset(muscle=stiff)
    l_eq = 0.9 - f_iso / stiff.tendon_k / stiff.optimal_fibre_length_m
    k_fl = stiff.max_force_n * 2 * (1 - l_eq) / GAMMA * force_length(l_eq, GAMMA) \
        / stiff.optimal_fibre_length_m
    muscles = 1.0 + 2 * preset.moment_arm_m**2 * k_fl
    assert 0.95 * muscles < static_stiffness(preset, 1.0) < muscles


def test_mujoco_holds_a_constant_torque_with_the_static_stiffness():
    """Constant 0.05 N m at full co-contraction: the angle settles at T / K_static with the
    relation, and keeps creeping towards T / KP without it. (At 0.5 N m the 5 kN elbow with
    the relation falls into a 4.5 Hz limit cycle: its fibres sit on the Gaussian's steep tail,
    l = -0.16; at 1.5 kN it settles at T / K_static.)"""
    torque = 0.05
    out = {}
    for fl in (True, False):
        preset = ElbowPreset().with_muscle(force_length=fl)
        model = elbow_model(preset, integrator="rk4", timestep_s=0.002)
        data = mujoco.MjData(model)
        s = float(tendon_stretch(isometric_force_n(preset.muscle, 1.0), "linear", 2000.0))
        data.act[:] = [-s, -s, 1.0, -s, -s, 1.0]
        data.ctrl[:] = [torque, 1.0, 1.0]
        angles = []
        with HillMuscleCallbacks():
            for k in range(15_000):
                mujoco.mj_step(model, data)
                if k in (9_999, 14_999):
                    angles.append(float(data.qpos[0]))
        out[fl] = angles
    preset = ElbowPreset().with_muscle(force_length=True)
    k_static = static_stiffness(preset, 1.0)
    assert out[True][1] == pytest.approx(torque / k_static, rel=1e-5)
    assert out[True][1] == pytest.approx(out[True][0], rel=1e-6)      # settled
    assert out[False][1] > 3 * out[True][1]                            # still creeping to T/KP
    assert out[False][1] > 1.05 * out[False][0]
    assert linear_stability(preset, 1.0)["stable"]
