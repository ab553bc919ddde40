"""Every published number the presets use, pinned against the published table itself.

The other tests check that the MJCF files and the Python presets agree with each other; a
consistent change of both (say Hill ``af`` 0.25 -> 0.30 in ``HillMuscle`` and in
``models/human_elbow``) would pass them. Here the published values are typed in from their
sources, with the citation, and each place that carries them (the raw MJCF files as shipped,
the Python presets, the compiled models, the experiments' defaults) is compared with them.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from humanarm.catalog import LIMBS
from humanarm.dynamics import filter_pole
from humanarm.elbow import ElbowPreset, elbow_model
from humanarm.limbs import finger_preset, wrist_preset
from humanarm.muscle import HillMuscle
from humanarm.paths import model_path

# --- the seed, Table 1, column "This simulation" (Elbow/forearm) -------------------------------
# "Modelling human dynamics in-situ for rehabilitation and therapy robots", Table 1:
#   J 0.07 kg m^2; KP 1 Nm/rad; BP 0.3 Nms/rad; Ke (tendon) "7 (2000 N/m at 0.0035m)";
#   Be/Bf "Hill B"; Hill af .25; Hill Bh (= af Vmax) 0.66 m/s.
# Text: "a shaping parameter p=0.2"; "a simple second order filter with a double pole giving a
# 3dB cut off at 5 rad/s"; tendon "F=Ke x" or "F=Kx^4".
SEED_TABLE1 = {"J_kg_m2": 0.07, "KP_nm_rad": 1.0, "BP_nms_rad": 0.3, "Ke_n_m": 2000.0,
               "r2_m2": 0.0035, "Ke_nm_rad": 7.0, "af": 0.25, "Bh_m_s": 0.66}
SEED_TEXT = {"p": 0.2, "filter_cutoff_rad_s": 5.0}
# Table 1, column "Gos94 Elbow/forearm" (Gossett 1994): m 1.77 kg, l 0.177 m (the model's
# forearm mass and centre of mass).
GOSSETT_1994 = {"m_kg": 1.77, "l_m": 0.177}

# --- fingertip: Hajian and Howe 1997 (J Biomech Eng 119:109), as the seed cites them ----------
# effective mass 3.5-8.7 g, damping 4-7.4 N s/m, stiffness 255-1230 N/m, both rising with force.
HAJIAN_HOWE_1997 = {"mass_kg": (3.5e-3, 8.7e-3), "damping_ns_m": (4.0, 7.4),
                    "stiffness_n_m": (255.0, 1230.0)}
# --- wrist: hand inertia about the flexion axis 2.5-4e-3 kg m^2, relaxed stiffness 0.5-1.5
# N m/rad, co-contracted several to about 20 N m/rad (*recollection*; the ranges the wrist
# README cites); passive cadaver wrists 8.6-23 N m/rad.
WRIST_RANGES = {"inertia_kg_m2": (2.5e-3, 4e-3), "relaxed_stiffness_nm_rad": (0.5, 1.5),
                "cocontracted_stiffness_nm_rad": (3.0, 20.0)}
# --- elbow: Viviani 1976 (0.8 Hz resonance, 25.2 N m/rad, 8.3 N m s/rad); forearm and hand
# inertia 0.06-0.08 kg m^2.
VIVIANI_1976 = {"stiffness_nm_rad": 25.2, "damping_nms_rad": 8.3, "resonance_hz": 0.8}
ELBOW_INERTIA_RANGE = (0.06, 0.08)
# --- PHANToM Premium 1.5: Cavusoglu, Feygin and Tendick 2002 (Presence 11(6)), link data as
# transcribed; masses kg, principal inertias 1e-4 kg m^2 in Cavusoglu's link frames.
CAVUSOGLU_2002 = {
    "l1_m": 0.215, "l2_m": 0.170, "l3_m": 0.0325, "l5_m": -0.0368, "l6_m": 0.0527,
    "mass_a_kg": 0.0202, "inertia_a": (0.4864, 0.001843, 0.4864),
    "mass_c_kg": 0.0249, "inertia_c": (0.959, 0.959, 0.0051),
    "mass_be_kg": 0.2359, "inertia_be": (11.09, 10.06, 0.591),
    "mass_df_kg": 0.1906, "inertia_df": (7.11, 0.629, 6.246),
    "inertia_base_yaw": 11.87, "capstan_ratio": (13.3, 11.2, 11.2),
}

def _raw(folder: str) -> mujoco.MjModel:
    """The MJCF as shipped (no preset written over it)."""
    return mujoco.MjModel.from_xml_path(str(model_path(folder, f"{folder}.xml")))

def _hinge_inertia(model, body: str) -> float:
    b = model.body(body)
    return float(b.inertia[2] + b.mass[0] * np.sum(np.asarray(b.ipos) ** 2))

def _check_table1(model, *, tendon_k=True):
    """The elbow ``model`` carries Table 1 (and the seed's text) to the printed digits."""
    t = SEED_TABLE1
    j = model.joint("elbow")
    assert _hinge_inertia(model, "forearm") == pytest.approx(t["J_kg_m2"], rel=1e-6)
    assert model.body("forearm").mass[0] == pytest.approx(GOSSETT_1994["m_kg"])
    assert model.body("forearm").ipos[0] == pytest.approx(GOSSETT_1994["l_m"])
    assert model.jnt_stiffness[j.id] == pytest.approx(t["KP_nm_rad"])
    assert model.dof_damping[j.dofadr[0]] == pytest.approx(t["BP_nms_rad"])
    for name, sign in (("flexor", 1), ("extensor", -1)):
        a = model.actuator(name)
        r = sign * a.gear[0]
        assert r > 0
        # "2000 N/m at 0.0035 m^2" and "7 Nm/rad" are printed to 2 and 1 significant digits
        assert float(f"{r * r:.2g}") == t["r2_m2"]
        assert a.gainprm[2] == pytest.approx(t["af"])
        assert a.gainprm[1] * a.gainprm[2] == pytest.approx(t["Bh_m_s"])
        assert a.gainprm[3] == pytest.approx(SEED_TEXT["p"])
        assert a.dynprm[0] == pytest.approx(filter_pole(SEED_TEXT["filter_cutoff_rad_s"]))
        if tendon_k:
            assert a.dynprm[3] == 0   # linear tendon F = Ke x
            assert a.dynprm[4] == pytest.approx(t["Ke_n_m"])
            assert round(r * r * a.dynprm[4]) == t["Ke_nm_rad"]

def test_shipped_elbow_mjcf_is_table1():
    _check_table1(_raw("human_elbow"))

def test_elbow_preset_and_its_compiled_model_are_table1():
    p = ElbowPreset()
    t = SEED_TABLE1
    assert (p.inertia_kg_m2, p.stiffness_nm_rad, p.damping_nms_rad) == (
        t["J_kg_m2"], t["KP_nm_rad"], t["BP_nms_rad"])
    m = HillMuscle()
    assert m.hill_af == t["af"] and m.vmax_m_s * m.hill_af == pytest.approx(t["Bh_m_s"])
    assert m.eccentric_p == SEED_TEXT["p"]
    assert m.filter_cutoff_rad_s == SEED_TEXT["filter_cutoff_rad_s"]
    assert m.tendon == "linear" and m.tendon_k == t["Ke_n_m"]
    _check_table1(elbow_model(p))

def test_elbow_experiment_defaults_are_table1():
    from experiments.elbow_cocontraction.config import ElbowCocontractionConfig
    c = ElbowCocontractionConfig()
    t = SEED_TABLE1
    assert (c.inertia_kg_m2, c.stiffness_nm_rad, c.damping_nms_rad, c.hill_af,
            c.linear_tendon_k, c.eccentric_p, c.filter_cutoff_rad_s) == (
        t["J_kg_m2"], t["KP_nm_rad"], t["BP_nms_rad"], t["af"], t["Ke_n_m"], SEED_TEXT["p"],
        SEED_TEXT["filter_cutoff_rad_s"])
    assert c.vmax_m_s * c.hill_af == pytest.approx(t["Bh_m_s"])
    _check_table1(c.model())

def test_a_consistent_change_of_af_fails_the_pin():
    """The pin is sharp: af 20 % off in the preset (and so in the compiled model) fails."""
    with pytest.raises(AssertionError):
        _check_table1(elbow_model(ElbowPreset().with_muscle(hill_af=0.30)))
    with pytest.raises(AssertionError):
        _check_table1(elbow_model(ElbowPreset(damping_nms_rad=0.36)))

def _inside(value, bounds):
    return bounds[0] <= value <= bounds[1]

@pytest.mark.parametrize("source", ["preset", "mjcf"])
def test_finger_is_hajian_and_howes_relaxed_fingertip(source):
    """Relaxed fingertip impedance at the thimble (0.09 m): Hajian and Howe's lowest values."""
    d = LIMBS["finger"].contact_m
    if source == "preset":
        p = finger_preset()
        j, k, b = p.inertia_kg_m2, p.stiffness_nm_rad, p.damping_nms_rad
    else:
        model = _raw("human_finger")
        jnt = model.joint("mcp_flexion")
        j = _hinge_inertia(model, "finger")
        k, b = model.jnt_stiffness[jnt.id], model.dof_damping[jnt.dofadr[0]]
    h = HAJIAN_HOWE_1997
    assert _inside(j / d**2, h["mass_kg"])
    # the preset aims at Hajian and Howe's lowest stiffness and damping (a relaxed finger);
    # KP = 2.0 N m/rad rounds them to 247 N/m and 3.95 N s/m at the tip, 3.2 % and 1.3 % below
    # the published minima: pinned to those minima within 4 % and 2 %
    assert k / d**2 == pytest.approx(h["stiffness_n_m"][0], rel=0.04)
    assert b / d**2 == pytest.approx(h["damping_ns_m"][0], rel=0.02)

@pytest.mark.parametrize("source", ["preset", "mjcf"])
def test_wrist_is_inside_published_ranges(source):
    if source == "preset":
        p = wrist_preset()
        j, k = p.inertia_kg_m2, p.stiffness_nm_rad
    else:
        model = _raw("human_wrist")
        j = _hinge_inertia(model, "hand")
        k = model.jnt_stiffness[model.joint("wrist_flexion").id]
    assert _inside(j, WRIST_RANGES["inertia_kg_m2"])
    assert _inside(k, WRIST_RANGES["relaxed_stiffness_nm_rad"])

def test_limb_stiffness_literature_is_the_published_table():
    from experiments.limb_stiffness.run import LITERATURE
    w, f, e = LITERATURE["wrist"], LITERATURE["finger"], LITERATURE["elbow"]
    assert w["relaxed_stiffness_nm_rad"] == WRIST_RANGES["relaxed_stiffness_nm_rad"]
    assert w["cocontracted_stiffness_nm_rad"] == WRIST_RANGES["cocontracted_stiffness_nm_rad"]
    assert w["inertia_kg_m2"] == WRIST_RANGES["inertia_kg_m2"]
    assert f["tip_stiffness_n_m"] == HAJIAN_HOWE_1997["stiffness_n_m"]
    assert f["tip_damping_ns_m"] == HAJIAN_HOWE_1997["damping_ns_m"]
    assert f["tip_mass_kg"] == HAJIAN_HOWE_1997["mass_kg"]
    assert e["inertia_kg_m2"] == ELBOW_INERTIA_RANGE
    assert _inside(SEED_TABLE1["J_kg_m2"], e["inertia_kg_m2"])
    assert _inside(VIVIANI_1976["stiffness_nm_rad"], e["cocontracted_stiffness_nm_rad"])
    assert "25.2" in e["source"] and "8.3" in e["source"] and "0.8 Hz" in e["source"]

def test_phantom_params_are_cavusoglu():
    from phantom.device.params import PhantomParams
    p, c = PhantomParams(), CAVUSOGLU_2002
    for name in ("l1_m", "l2_m", "l3_m", "l5_m", "l6_m", "mass_a_kg", "mass_c_kg", "mass_be_kg",
                 "mass_df_kg", "capstan_ratio"):
        assert getattr(p, name) == c[name], name
    for link in ("a", "c"):
        assert np.allclose(np.array(getattr(p, f"inertia_{link}_kgm2")) / 1e-4,
                           c[f"inertia_{link}"], rtol=1e-12, atol=0), link
    for link in ("be", "df"):
        assert np.allclose(np.array(getattr(p, f"inertia_{link}_published_kgm2")) / 1e-4,
                           c[f"inertia_{link}"], rtol=1e-12, atol=0), link
    # the joint-axis moment (xx) governs the joint; the other two were made physical
    assert p.inertia_be_kgm2[0] / 1e-4 == pytest.approx(c["inertia_be"][0])
    assert p.inertia_df_kgm2[0] / 1e-4 == pytest.approx(c["inertia_df"][0])
    assert p.inertia_base_yaw_kgm2 / 1e-4 == pytest.approx(c["inertia_base_yaw"])
