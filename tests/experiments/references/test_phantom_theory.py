"""The independent PHANToM onset theory (``experiments.references.phantom``).

References that share no machinery with it: the 1-DOF sampled theory of
``experiments.analysis.sampled_theory`` (its own closed-loop matrix, no python-control feedback)
for the passive limb; finite differences of the Hill muscle's own law (``humanarm.muscle``) for the
analytic linearisation; the onset of MuJoCo's linearisation kept in the baselines.
"""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from experiments.analysis.sampled_theory import WallLoop
from experiments.analysis.sampled_theory import spectral_radius as wall_spectral_radius
from experiments.references import phantom as pt
from experiments.regress import BASELINES
from humanarm.catalog import LIMBS
from humanarm.limbs import default_preset
from humanarm.muscle_law import muscle_act_dot_state, muscle_force_state
from humanarm.tendon import tendon_stretch
from phantom.catalog import DEFAULT_PAD_MASS_KG
from phantom.device import cavusoglu


def test_pad_mass_is_the_coupled_scenes():
    assert pt.PAD_MASS_KG == DEFAULT_PAD_MASS_KG


@pytest.mark.parametrize("pad", [200.0, None])
def test_relaxed_limb_loop_matches_the_1dof_sampled_theory(pad):
    """At co-contraction 0 the muscles exert nothing: the loop is a mass-spring-damper behind
    a pad (or welded), the 1-DOF theory's ``pad`` (``rigid``) coupling in tangential units
    (``x = r q1``: mass ``I/r^2``, stiffness ``K/r^2``, the limb's ``J/L^2``, ``K_P/L^2``)."""
    loop = pt.LoopModel(stiffness_nm_rad=17.0, pad_stiffness_n_m=pad)
    limb = loop.limb("wrist", 0.0)
    r, ell = loop.radius_m, limb.contact_m
    common = dict(device_mass_kg=loop.device_inertia_kg_m2 / r**2,
                  device_damping_ns_m=loop.device_damping / r**2, period_s=1e-3,
                  delay_samples=1)
    if pad is None:
        wall = WallLoop(**common, coupling="rigid", limb_mass_kg=limb.inertia_kg_m2 / ell**2,
                        limb_stiffness_n_m=limb.stiffness_nm_rad / ell**2,
                        limb_damping_ns_m=limb.damping_nms_rad / ell**2)
    else:
        wall = WallLoop(**common, coupling="pad", limb_mass_kg=limb.inertia_kg_m2 / ell**2,
                        limb_stiffness_n_m=limb.stiffness_nm_rad / ell**2,
                        limb_damping_ns_m=limb.damping_nms_rad / ell**2,
                        pad_stiffness_n_m=pad, pad_damping_ns_m=0.5)
    for k in (5.0, 17.0, 60.0):
        ours = pt.spectral_radius(pt.LoopModel(stiffness_nm_rad=k, pad_stiffness_n_m=pad),
                                  "wrist", 0.0)[0]
        assert ours == pytest.approx(wall_spectral_radius(wall, k / r**2), abs=1e-10)


@pytest.mark.parametrize("limb", ["wrist", "finger", "elbow"])
def test_muscle_linearisation_matches_finite_differences_of_the_hill_law(limb):
    """``dF``, ``w1'`` and ``w2'`` against central differences of ``humanarm.muscle``'s own
    functions at the isometric equilibrium (activation held)."""
    level = 0.6
    lin = pt.limb_linear(limb, level, pad_mass_kg=None)
    preset = default_preset(limb)
    muscles = ([preset.muscle] * 2 if limb == "elbow" else
               [preset.flexor, preset.extensor])
    for m, ml in zip(muscles, lin.muscles, strict=True):
        g, d = m.gainprm(), m.dynprm()
        a = ml.force_n / m.max_force_n
        s0 = float(tendon_stretch(ml.force_n, m.tendon, m.tendon_k))
        x0 = np.array([-s0, -s0, a])           # isometric: w1 = w2 = L_ce = -stretch
        eps = 1e-9
        user = m.userprm()

        def f(x, lmt=0.0, g=g, d=d, user=user, a=a):
            return (muscle_force_state(g, d, x, lmt),
                    *muscle_act_dot_state(g, d, user, lmt, 0.0, a, x)[:2])

        cols = []
        for k in range(2):
            e = np.zeros(3)
            e[k] = eps
            cols.append((np.array(f(x0 + e)) - np.array(f(x0 - e))) / (2 * eps))
        dl = (np.array(f(x0, eps)) - np.array(f(x0, -eps))) / (2 * eps)
        p, cp, kt = ml.pole_rad_s, ml.damping_ns_m * ml.pole_rad_s, ml.tendon_n_m
        np.testing.assert_allclose(cols[0], [cp, -p - p * cp / kt, p], rtol=1e-5)
        np.testing.assert_allclose(cols[1], [-cp, p * cp / kt, -p], rtol=1e-5)
        np.testing.assert_allclose(dl, [0.0, p, 0.0], atol=1e-6 * p)
        assert f(x0)[0] == pytest.approx(ml.force_n, rel=1e-12)


def test_muscle_impedance_is_the_plant_frequency_response():
    """The lumped impedance equals what the state-space limb presents: the welded loop's
    plant at ``jw`` is ``1 / (-w^2 I + j w b + (r/L)^2 Z_limb(jw))``."""
    loop = pt.LoopModel(stiffness_nm_rad=100.0, pad_stiffness_n_m=None)
    limb = loop.limb("wrist", 0.5)
    plant = pt.continuous_plant(loop, limb)
    ratio = loop.radius_m / limb.contact_m
    for f_hz in (2.0, 13.0, 40.0):
        w = 2 * np.pi * f_hz
        lumped = pt.limb_impedance(limb, f_hz)
        z_limb = lumped["stiffness_nm_rad"] + 1j * w * lumped["damping_nms_rad"]
        inertia = loop.device_inertia_kg_m2 + limb.inertia_kg_m2 * ratio**2
        expected = 1.0 / (-w**2 * inertia + 1j * w * loop.device_damping + ratio**2 * z_limb)
        assert complex(plant(1j * w)) == pytest.approx(expected, rel=1e-9)


def test_active_wrist_muscles_damp_negatively_at_the_loop_frequency():
    """The mechanism of the weld onsets (experiments.regress): the Hill damping acts through the
    velocity filter, whose lag passes 90 degrees below the loop's 13.7 Hz, so each active
    muscle's damping there is negative and the limb's lumped damping falls below its passive
    ``B_P``."""
    passive = default_preset("wrist").damping_nms_rad
    for level in (0.0, 0.25, 0.5, 1.0):
        limb = pt.limb_linear("wrist", level, pad_mass_kg=None)
        b = float(pt.limb_impedance(limb, 13.7)["damping_nms_rad"])
        muscles = [complex(pt.muscle_impedance(m, 2j * np.pi * 13.7)) for m in limb.muscles]
        if level == 0.0:
            assert b == pytest.approx(passive) and all(z == 0 for z in muscles)
        else:
            assert b < passive and all(z.imag < 0 for z in muscles)


def test_the_theory_calls_no_mujoco(monkeypatch):
    """Run with MuJoCo's model, data, spec and step functions made to fail."""
    def boom(*args, **kwargs):
        raise AssertionError("the independent theory called MuJoCo")

    for name in ("MjModel", "MjData", "MjSpec", "mj_step", "mj_forward", "mj_fullM",
                 "mj_setState", "mj_kinematics", "mj_jacSite", "mjd_transitionFD"):
        monkeypatch.setattr(mujoco, name, boom)
    rho, freq = pt.spectral_radius(pt.LoopModel(stiffness_nm_rad=17.0), "wrist", 0.6)
    assert rho > 1.0 and 11.0 < freq < 13.0


def test_wrist_pad_onset_within_2_percent_of_mujocos_linearisation():
    """The default scenario: the baseline keeps MuJoCo's linear onset (bracket 1/160)."""
    baseline = json.loads((BASELINES / "onset-wrist-spring-pad-ideal.json").read_text())
    out = pt.independent_onset(pt.LoopModel(stiffness_nm_rad=17.0), "wrist", tolerance=1e-4)
    assert abs(out["onset"] / baseline["theory_value"] - 1) < 0.02
    assert abs(out["frequency_hz"] / baseline["frequency_theory_hz"] - 1) < 0.005


def test_device_inertia_is_cavusoglus_yaw_inertia_with_rotor_and_gimbal():
    loop = pt.LoopModel(stiffness_nm_rad=1.0)
    p = loop.params
    arm = cavusoglu.arm_mass_matrix([0.0, 0.0, 0.0])[0, 0]
    assert loop.device_inertia_kg_m2 == pytest.approx(
        arm + p.armature_kgm2[0] + sum(p.gimbal_mass_kg) * p.l1_m**2, rel=1e-12)
    assert pt.limb_linear("wrist", 0.0).inertia_kg_m2 == pytest.approx(
        default_preset("wrist").inertia_kg_m2 + pt.PAD_MASS_KG * LIMBS["wrist"].contact_m**2)


@pytest.mark.parametrize("kwargs, match", [
    (dict(limb="knee", level=0.5), "limb='knee'"),
    (dict(limb="wrist", level=1.5), "level=1.5"),
])
def test_limb_linear_rejects_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        pt.limb_linear(**kwargs)


def test_limb_linear_rejects_mechanisms_it_does_not_linearise():
    with pytest.raises(ValueError, match="only hill and tendon"):
        pt.limb_linear("wrist", 0.5, default_preset("wrist").with_mechanisms("srs"))
    with pytest.raises(ValueError, match="only hill and tendon"):
        pt.limb_linear("wrist", 0.5, default_preset("wrist").with_muscles(force_length=True))
