"""Tests of :mod:`humanarm.limbs`, the new muscle mechanisms and the limb-stiffness experiment.

Independent references: the limbs' published numbers (docs/design.md 3.2), gravity's torque
``m g d cos th`` written out here, the SRS-in-series-with-tendon equation solved here by
``scipy.optimize.brentq``, the reflex chain and activation equations written out here, the
``solve_ivp`` solution of the limb ODE (:mod:`experiments.references.limb`, whose joint
equation is read from the model's numbers, not from MuJoCo's dynamics), the seed's three-state
callback reimplemented here, and the Erlang mean ``tau_d`` of a chain of lags.
"""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest
from scipy.optimize import brentq

from experiments.limb_stiffness.config import LimbStiffnessConfig, parse_mechanisms
from experiments.limb_stiffness.run import identify_limb
from experiments.references.limb import limb_equations, limb_reference
from humanarm import ElbowPreset, HillMuscleCallbacks, elbow_model
from humanarm.catalog import LIMBS
from humanarm.limbs import (
    cocontraction_ctrl,
    default_preset,
    finger_preset,
    limb_model,
    limb_spec,
    with_mechanisms,
    wrist_preset,
)
from humanarm.muscle import is_testbed_muscle, muscle_act_layout, muscle_mechanisms
from humanarm.muscle_law import MUSCLE_TAG, act_layout, muscle_act_dot, muscle_force
from humanarm.paths import model_path

OBJ = mujoco.mjtObj


def _aid(model, name):
    return mujoco.mj_name2id(model, OBJ.mjOBJ_ACTUATOR, name)


def _inertia(model):
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    return full[0, 0]


# --- the interface --------------------------------------------------------------------------

@pytest.mark.parametrize("name", sorted(LIMBS))
def test_every_limb_has_the_interface(name):
    info = LIMBS[name]
    spec = limb_spec(name)
    assert isinstance(spec, mujoco.MjSpec)
    model = spec.compile()
    assert model.njnt == 1 and model.nv == 1 and model.nq == 1  # everything else splinted
    joint = mujoco.mj_name2id(model, OBJ.mjOBJ_JOINT, info.joint)
    assert joint == 0 and model.jnt_type[joint] == mujoco.mjtJoint.mjJNT_HINGE
    site = mujoco.mj_name2id(model, OBJ.mjOBJ_SITE, info.contact_site)
    assert site >= 0 and model.site_bodyid[site] == model.jnt_bodyid[joint]
    torque = _aid(model, "applied_torque")
    assert model.actuator_trntype[torque] == mujoco.mjtTrn.mjTRN_JOINT
    assert model.actuator_gaintype[torque] == mujoco.mjtGain.mjGAIN_FIXED
    assert model.actuator_gear[torque, 0] == 1.0
    for muscle, sign in zip(info.muscles, (1, -1), strict=True):
        i = _aid(model, muscle)
        assert is_testbed_muscle(model, i)
        assert model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT
        assert model.actuator_trnid[i, 0] == joint
        assert np.sign(model.actuator_gear[i, 0]) == sign
        assert model.actuator_actnum[i] == 3
    # the contact site sits on the distal segment at the documented distance from the axis
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    lever = data.site_xpos[site] - data.xanchor[joint]
    radial = lever - (lever @ data.xaxis[joint]) * data.xaxis[joint]
    assert np.linalg.norm(radial) == pytest.approx(info.contact_m, rel=1e-12)
    assert model.key("home").id == 0 and model.key_act.shape == (1, model.na)
    assert limb_model(name).nu == model.nu


def test_unknown_limb_names_the_allowed_ones():
    with pytest.raises(ValueError, match=r"'knee'.*elbow, wrist, finger"):
        limb_spec("knee")
    with pytest.raises(ValueError, match="ElbowPreset"):
        limb_spec("elbow", wrist_preset())
    with pytest.raises(ValueError, match="finger"):
        limb_spec("finger", wrist_preset())
    with pytest.raises(ValueError, match="mechanism 'hysteresis'"):
        with_mechanisms(wrist_preset(), ["hysteresis"])
    with pytest.raises(ValueError, match="unknown mechanism 'srss'"):
        parse_mechanisms("+srss")


# --- the presets' numbers, computed from the compiled model ---------------------------------

def test_wrist_inertia_is_in_the_published_range():
    model = limb_model("wrist")
    assert _inertia(model) == pytest.approx(wrist_preset().inertia_kg_m2, rel=1e-12)
    assert 2.5e-3 <= _inertia(model) <= 4e-3
    custom = limb_model("wrist", wrist_preset(inertia_kg_m2=0.0028))
    assert _inertia(custom) == pytest.approx(0.0028, rel=1e-12)


def test_fingertip_mass_is_hajian_and_howes():
    model = limb_model("finger")
    tip_mass = _inertia(model) / LIMBS["finger"].contact_m ** 2
    assert tip_mass == pytest.approx(finger_preset().inertia_kg_m2 / 0.09**2, rel=1e-12)
    assert 3.5e-3 <= tip_mass <= 8.7e-3
    assert LIMBS["finger"].contact_m == 0.09


@pytest.mark.parametrize("name", ["wrist", "finger"])
@pytest.mark.parametrize("filename", ["xml", "scene.xml"])
def test_mjcf_defaults_equal_the_python_preset(name, filename):
    folder = LIMBS[name].model
    path = model_path(folder, f"{folder}.xml" if filename == "xml" else filename)
    plain = mujoco.MjModel.from_xml_path(str(path))
    ours = limb_model(name)
    for field in ("actuator_gainprm", "actuator_dynprm", "body_inertia", "body_mass",
                  "body_ipos"):
        np.testing.assert_allclose(getattr(plain, field), getattr(ours, field), rtol=1e-6,
                                   atol=0)
    for field in ("actuator_gear", "jnt_stiffness", "dof_damping", "actuator_actnum",
                  "actuator_ctrlrange", "opt.gravity"):
        a, b = (plain, ours)
        for part in field.split("."):
            a, b = getattr(a, part), getattr(b, part)
        np.testing.assert_array_equal(a, b)
    assert _inertia(plain) == pytest.approx(default_preset(name).inertia_kg_m2, rel=1e-5)


def test_cocontraction_is_torque_balanced():
    for name in LIMBS:
        model = limb_model(name)
        u = cocontraction_ctrl(model, 0.6)
        torques = [abs(model.actuator_gear[_aid(model, m), 0])
                   * model.actuator_gainprm[_aid(model, m), 0] * ui
                   for m, ui in zip(LIMBS[name].muscles, u, strict=True)]
        assert torques[0] == pytest.approx(torques[1], rel=1e-12)
        assert max(u) == pytest.approx(0.6)
    np.testing.assert_array_equal(cocontraction_ctrl(elbow_model(), 0.3), [0.3, 0.3])


# --- gravity ------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["wrist", "finger"])
def test_gravity_torque_by_posture(name):
    info = LIMBS[name]
    for posture, expected in (("neutral", lambda th: 0.0),
                              ("pronated", lambda th: 9.81 * info.mass_kg * info.com_m
                               * math.cos(th))):
        model = limb_model(name, replace(default_preset(name), posture=posture))
        np.testing.assert_array_equal(model.opt.gravity, [0, 0, -9.81])
        eqs = limb_equations(model, name)
        data = mujoco.MjData(model)
        for th in (-0.4, 0.0, 0.3, 1.0):
            data.qpos[0], data.qvel[0] = th, 0.0
            mujoco.mj_forward(model, data)
            # MuJoCo's bias force is minus the gravity torque (flexion positive)
            assert -data.qfrc_bias[0] == pytest.approx(expected(th), abs=1e-12)
            assert eqs.gravity_torque(th) == pytest.approx(expected(th), abs=1e-12)


# --- mechanisms off: the seed's elbow, bit for bit ------------------------------------------

def _seed_callbacks():
    """The seed's three-state callbacks exactly as the testbed had them before mechanisms."""
    def dyn(m, d, i):
        if m.actuator_dynprm[i, 9] != MUSCLE_TAG:
            return 0.0
        adr = int(m.actuator_actadr[i])
        w1, w2, a = d.act[adr:adr + 3].tolist()
        u = float(d.ctrl[i])
        lo, hi = m.actuator_ctrlrange[i].tolist()
        u = min(max(min(max(u, lo), hi), 0.0), 1.0)
        d.act_dot[adr:adr + 3] = muscle_act_dot(m.actuator_gainprm[i].tolist(),
                                                m.actuator_dynprm[i].tolist(),
                                                -float(d.actuator_length[i]), u, w1, w2, a)
        return 0.0

    def gain(m, d, i):
        if m.actuator_dynprm[i, 9] != MUSCLE_TAG:
            return 1.0
        adr = int(m.actuator_actadr[i])
        w1, w2 = d.act[adr:adr + 2].tolist()
        return muscle_force(m.actuator_gainprm[i].tolist(), m.actuator_dynprm[i].tolist(),
                            w1, w2, 1.0)
    return dyn, gain


def _run(model, use_testbed: bool) -> np.ndarray:
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    rows = []
    if use_testbed:
        block = HillMuscleCallbacks()
        block.__enter__()
    else:
        dyn, gain = _seed_callbacks()
        mujoco.set_mjcb_act_dyn(dyn)
        mujoco.set_mjcb_act_gain(gain)
    try:
        for k in range(1500):
            if k % 100 == 0:
                data.ctrl[:] = [rng.uniform(-3, 3), *rng.uniform(0, 1, 2)]
            mujoco.mj_step(model, data)
            rows.append(np.concatenate([data.qpos, data.qvel, data.act, data.actuator_force]))
    finally:
        if use_testbed:
            block.__exit__(None, None, None)
        else:
            mujoco.set_mjcb_act_dyn(None)
            mujoco.set_mjcb_act_gain(None)
    return np.array(rows)


def test_mechanisms_off_elbow_is_bit_identical_to_the_seed_model():
    preset = with_mechanisms(ElbowPreset(), ())
    assert preset == ElbowPreset()
    model = limb_model("elbow", preset)
    assert list(model.actuator_actnum) == [0, 3, 3]
    for i in (1, 2):
        assert np.all(model.actuator_gainprm[i, 5:] == 0)
        assert np.all(model.actuator_dynprm[i, 6:9] == 0)
    reference = elbow_model()
    for field in ("actuator_gainprm", "actuator_dynprm", "actuator_gear", "body_inertia"):
        np.testing.assert_array_equal(getattr(model, field), getattr(reference, field))
    seed = _run(reference, use_testbed=False)
    ours = _run(model, use_testbed=True)
    assert np.all(np.isfinite(ours)) and np.ptp(ours[:, 0]) > 0.01
    assert np.array_equal(seed, ours)


# --- act layout -------------------------------------------------------------------------------

def test_act_layout_puts_activation_last():
    for srs in (False, True):
        for stretch in (False, True):
            for gto in (False, True):
                p = wrist_preset().with_muscles(srs=srs, stretch_reflex=stretch, gto=gto)
                model = limb_model("wrist", p)
                lay = muscle_act_layout(model, "extensor")
                n = 3 + srs + 4 * (stretch or gto)
                assert model.actuator_actnum[_aid(model, "extensor")] == n
                assert list(lay.values()) == list(range(lay["w1"], lay["w1"] + n))
                assert max(lay, key=lay.get) == "activation"
                assert ("srs_reference" in lay) == srs
                assert muscle_mechanisms(model, "flexor") == tuple(
                    m for m, on in (("hill", 1), ("tendon", 1), ("srs", srs),
                                    ("stretch_reflex", stretch), ("gto", gto)) if on)
    assert act_layout(np.zeros(10), np.zeros(10)) == {"w1": 0, "w2": 1, "activation": 2}
    with pytest.raises(ValueError, match="not a testbed Hill muscle"):
        muscle_act_layout(limb_model("wrist"), "applied_torque")


def test_elbow_trace_follows_the_layout_of_a_muscle_with_mechanisms():
    from experiments.scenes.elbow_protocol import elbow_trace
    from experiments.scenes.runner import simulate

    preset = ElbowPreset().with_muscle(srs=True, stretch_reflex=True, gto=True,
                                       tendon_k=20000.0)
    model = elbow_model(preset)
    n = 800
    t = (np.arange(n) + 0.5) * model.opt.timestep
    controls = np.column_stack([np.sin(8 * t), np.full(n, 0.4), np.full(n, 0.4)])
    rec = simulate(model, controls)
    trace = elbow_trace(preset, rec, model)
    data = mujoco.MjData(model)
    for j in (100, 400, 800):
        data.qpos[:], data.qvel[:], data.act[:] = rec.qpos[j], rec.qvel[j], rec.act[j]
        data.ctrl[:] = rec.ctrl[j]
        with HillMuscleCallbacks():
            mujoco.mj_forward(model, data)
        for name in ("flexor", "extensor"):
            i = _aid(model, name)
            assert trace[f"{name}_force"][j] == pytest.approx(data.actuator_force[i],
                                                              rel=1e-12)
            assert trace[f"{name}_activation"][j] == data.act[
                muscle_act_layout(model, name)["activation"]]


# --- the mechanisms' equations, written out independently -----------------------------------

def _hill(v, vmax, af, p):  # the seed's plateau reading
    bh = vmax * af
    if v <= 0:
        return 1 + (1 + af) * v / (bh - v)
    d1, d2, vp = (1 + af) / bh, 2 * (1 + af) / bh**2, p * vmax
    c3 = -(d1 + d2 * vp) / (3 * vp**2)
    v = min(v, vp)
    return 1 + d1 * v + 0.5 * d2 * v**2 + c3 * v**3


def _expected(muscle, length_mt, velocity_mt, u, x):
    """``(force, act_dot)`` from the equations of humanarm/muscle.py, written out here."""
    pole = muscle.filter_cutoff_rad_s / math.sqrt(math.sqrt(2) - 1)
    f_max, k_t = muscle.max_force_n, muscle.tendon_k
    lay = muscle.gainprm(), muscle.dynprm()
    names = list(act_layout(*lay))
    s = dict(zip(names, x, strict=True))
    a = s["activation"]
    g_hill = f_max * max(_hill(pole * (s["w1"] - s["w2"]), muscle.vmax_m_s, muscle.hill_af,
                               muscle.eccentric_p), 0.0)
    stretch = (lambda f: f / k_t) if muscle.tendon == "linear" else (
        lambda f: (f / k_t) ** 0.25)
    if muscle.srs:
        k = muscle.srs_gamma * f_max / muscle.optimal_fibre_length_m
        delta = muscle.srs_yield_strain * muscle.optimal_fibre_length_m
        r = s["srs_reference"]

        def phi(f):
            e = length_mt - stretch(f) - r
            return f - max(a * g_hill + a * k * min(max(e, -delta), delta), 0.0)

        hi = a * (g_hill + k * delta) + 1.0
        force = 0.0 if phi(0.0) >= 0 else brentq(phi, 0.0, hi, xtol=1e-14, rtol=1e-15)
    else:
        force = a * g_hill
    l_ce = length_mt - (stretch(force) if force > 0 else 0.0)
    out = {"w1": pole * (l_ce - s["w1"]), "w2": pole * (s["w1"] - s["w2"])}
    if muscle.srs:
        e = l_ce - s["srs_reference"]
        y = min(max(e, -delta), delta)
        out["srs_reference"] = y / muscle.srs_adapt_s + (e - y) / muscle.srs_slip_s
    u_tot = u
    if muscle.reflexes:
        n, tau = muscle.reflex_lags, muscle.reflex_delay_s
        g_len = muscle.stretch_gain / muscle.optimal_fibre_length_m if muscle.stretch_reflex \
            else 0.0
        g_vel = muscle.stretch_velocity_gain_s / muscle.optimal_fibre_length_m \
            if muscle.stretch_reflex else 0.0
        g_gto = muscle.gto_gain if muscle.gto else 0.0
        prev = u * (g_len * length_mt + g_vel * velocity_mt) - g_gto * force / f_max
        for j in range(1, n + 1):
            out[f"reflex_{j}"] = (prev - s[f"reflex_{j}"]) * n / tau
            prev = s[f"reflex_{j}"]
        u_tot = min(max(u + prev, 0.0), 1.0)
    tau_a = muscle.tau_act_s if u_tot > a else muscle.tau_deact_s
    out["activation"] = (u_tot - a) / tau_a
    return force, [out[name] for name in names]


CASES = {
    "wrist_srs_reflex": ("wrist", wrist_preset().with_muscles(
        srs=True, stretch_reflex=True, gto=True, stretch_velocity_gain_s=0.05)),
    "finger_srs": ("finger", finger_preset().with_mechanisms("srs")),
    "finger_gto": ("finger", finger_preset().with_mechanisms("gto")),
    "elbow_quartic_srs_stretch": ("elbow", ElbowPreset().with_muscle(
        tendon="quartic", tendon_k=128.0, srs=True, stretch_reflex=True, reflex_lags=3)),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_callbacks_match_the_equations_written_out(case):
    name, preset = CASES[case]
    model = limb_model(name, preset, integrator="euler")
    data = mujoco.MjData(model)
    muscles = (preset.muscle, preset.muscle) if name == "elbow" else (preset.flexor,
                                                                      preset.extensor)
    rng = np.random.default_rng(17)
    yielded = elastic = 0
    with HillMuscleCallbacks():
        for _ in range(60):
            data.qpos[0] = rng.uniform(-0.3, 0.3)
            data.qvel[0] = rng.uniform(-3, 3)
            for mname in LIMBS[name].muscles:
                lay = muscle_act_layout(model, mname)
                for key, idx in lay.items():
                    data.act[idx] = rng.uniform(0, 1) if key == "activation" else (
                        rng.uniform(-0.2, 0.2) if key.startswith("reflex") else
                        rng.uniform(-0.006, 0.006))
                data.ctrl[_aid(model, mname)] = rng.uniform(-0.2, 1.2)
            mujoco.mj_forward(model, data)
            for mname, muscle in zip(LIMBS[name].muscles, muscles, strict=True):
                i = _aid(model, mname)
                lay = muscle_act_layout(model, mname)
                cols = list(lay.values())
                x = data.act[cols[0]:cols[-1] + 1].tolist()
                u = min(max(data.ctrl[i], 0.0), 1.0)
                force, act_dot = _expected(muscle, -data.actuator_length[i],
                                           -data.actuator_velocity[i], u, x)
                assert data.actuator_force[i] == pytest.approx(force, rel=1e-9, abs=1e-9)
                np.testing.assert_allclose(data.act_dot[cols[0]:cols[-1] + 1], act_dot,
                                           rtol=1e-8, atol=1e-8)
                if muscle.srs and force > 0 and muscle.tendon == "linear":
                    e = abs(-data.actuator_length[i] - force / muscle.tendon_k - x[2])
                    yielded += e > muscle.srs_yield_m
                    elastic += e <= muscle.srs_yield_m
    if preset.__class__ is not ElbowPreset and muscles[0].srs:
        assert yielded and elastic  # both branches of the yield were exercised


@pytest.mark.parametrize("name", ["wrist", "finger"])
def test_mujoco_matches_the_scipy_reference_with_every_mechanism(name):
    preset = default_preset(name).with_mechanisms("srs", "reflex")
    model = limb_model(name, preset)
    eqs = limb_equations(model, name)
    ctrl = cocontraction_ctrl(model, 0.5)
    y0 = eqs.equilibrium(ctrl)
    assert np.max(np.abs(eqs.rhs(0.0, y0, eqs.excitations(ctrl), 0.0))) < 1e-9
    # large enough to pass the SRS yield and bring in the reflexes
    amp = {"wrist": 1.2, "finger": 0.25}[name]
    freq = {"wrist": (2.0, 7.0), "finger": (6.0, 23.0)}[name]

    def torque(t):
        return amp * (np.sin(2 * np.pi * freq[0] * t) + 0.5 * np.sin(2 * np.pi * freq[1] * t))

    duration = 0.6
    ref = limb_reference(eqs, y0, ctrl, torque, duration)
    from experiments.scenes.runner import simulate

    errors = []
    for h in (0.001, 0.0005):
        model = limb_model(name, preset, timestep_s=h)
        n = int(round(duration / h))
        controls = np.zeros((n, model.nu))
        controls[:, 0] = torque((np.arange(n) + 0.5) * h)
        controls[:, 1:] = ctrl
        data = mujoco.MjData(model)
        data.qpos[0], data.qvel[0], data.act[:] = y0[0], y0[1], y0[2:]
        rec = simulate(model, controls, data=data)
        assert rec.status == "ok"
        y = ref(rec.time_s)
        errors.append(np.max(np.abs(rec.qpos[:, 0] - y[:, 0])))
    swing = np.ptp(y[:, 0])
    # the swing passes the SRS yield (0.6-0.7 mm of fibre)
    stretch = np.max(np.abs(-model.actuator_gear[2, 0] * y[:, 0]))
    assert stretch > preset.extensor.srs_yield_m
    # RK4 at 1 ms: measured 3e-4 (finger) and 2e-5 (wrist) of the swing, converging at second
    # order: the zero-order hold of the torque and the kinks of clip() (yield, excitation)
    # cost RK4 its fourth order, as the seed's ramp corners do (tests/humanarm/test_elbow.py)
    assert errors[0] < 5e-4 * swing, (errors, swing)
    assert np.log2(errors[0] / errors[1]) > 1.7, errors


# --- the reflex delay and the SRS stiffness, measured ------------------------------------------

def _held(model, data, qpos, steps):
    """Step with the joint held at ``qpos`` (a kinematic clamp), recording act."""
    rows = []
    with HillMuscleCallbacks():
        for _ in range(steps):
            data.qpos[0], data.qvel[0] = qpos, 0.0
            rows.append(data.act.copy())
            mujoco.mj_step(model, data)
    return np.array(rows)


@pytest.mark.parametrize("delay_s, lags", [(0.030, 4), (0.050, 2)])
def test_reflex_delay_measured_from_a_step_response(delay_s, lags):
    preset = wrist_preset().with_muscles(stretch_reflex=True, reflex_delay_s=delay_s,
                                         reflex_lags=lags)
    model = limb_model("wrist", preset, timestep_s=0.0002)
    eqs = limb_equations(model, "wrist")
    ctrl = cocontraction_ctrl(model, 0.4)
    y0 = eqs.equilibrium(ctrl)
    data = mujoco.MjData(model)
    data.act[:] = y0[2:]
    data.ctrl[1:] = ctrl
    step = 0.02                                     # flexion stretches the extensor
    h = model.opt.timestep
    act = _held(model, data, step, int(round(0.4 / h)))
    lay = muscle_act_layout(model, "extensor")
    z = act[:, lay[f"reflex_{lags}"]]
    final = ctrl[1] * preset.extensor.stretch_gain / preset.extensor.optimal_fibre_length_m \
        * (-model.actuator_gear[2, 0] * step)
    assert z[-1] == pytest.approx(final, rel=1e-4)
    # mean delay of the step response: integral of (1 - z / z_final)
    measured = np.trapezoid(1 - z / final, dx=h)
    assert measured == pytest.approx(delay_s, rel=0.02)
    # the excitation reaches activation after the activation lag too (10 ms rising)
    a = act[:, lay["activation"]]
    rise = (a - a[0]) / (a[-1] - a[0])
    assert np.trapezoid(1 - rise, dx=h) == pytest.approx(delay_s + 0.010, rel=0.05)
    # the whole response is the Erlang(n) distribution function of the chain of lags
    x = lags * np.arange(z.size) * h / delay_s
    erlang = 1 - np.exp(-x) * sum(x**k / math.factorial(k) for k in range(lags))
    np.testing.assert_allclose(z / final, erlang, atol=2e-3)


@pytest.mark.parametrize("name, activation", [("wrist", 0.3), ("wrist", 1.0), ("finger", 0.6)])
def test_srs_stiffness_at_small_stretch_is_k_times_activation(name, activation):
    preset = default_preset(name).with_mechanisms("srs")
    model = limb_model(name, preset)
    eqs = limb_equations(model, name)
    i = _aid(model, "extensor")
    muscle = preset.extensor
    ctrl = np.zeros(2)
    ctrl[1] = activation
    y0 = eqs.isometric_state(ctrl)
    data = mujoco.MjData(model)
    data.act[:] = y0[2:]
    data.ctrl[i] = activation
    k_srs, k_t = muscle.srs_stiffness_n_m, muscle.tendon_k
    r = -model.actuator_gear[i, 0]
    forces = []
    with HillMuscleCallbacks():
        for stretch in (0.0, 0.05 * muscle.srs_yield_m, 10.0 * muscle.srs_yield_m):
            data.qpos[0] = stretch / r
            mujoco.mj_forward(model, data)
            forces.append(data.actuator_force[i])
    assert forces[0] == pytest.approx(activation * muscle.max_force_n, rel=1e-12)
    series = (forces[1] - forces[0]) / (0.05 * muscle.srs_yield_m)
    k_measured = 1.0 / (1.0 / series - 1.0 / k_t)   # take the tendon out of the series
    assert k_measured == pytest.approx(activation * k_srs, rel=1e-9)
    # beyond the yield the spring holds a k delta
    assert forces[2] - forces[0] == pytest.approx(activation * k_srs * muscle.srs_yield_m,
                                                  rel=1e-9)
    # and the reference adapts: the short-range force relaxes with tau_adapt seen through the
    # tendon, tau_adapt (1 + a k_srs / k_t); held for three of those it is gone
    data.act[:] = y0[2:]
    held = 0.5 * muscle.srs_yield_m
    tau = muscle.srs_adapt_s * (1 + activation * k_srs / k_t)
    act = _held(model, data, held / r, int(3 * tau / model.opt.timestep))
    with HillMuscleCallbacks():
        mujoco.mj_forward(model, data)
    jump = 0.5 / 0.05 * (forces[1] - forces[0])
    assert abs(data.actuator_force[i] - forces[0]) < 0.1 * jump
    lay = muscle_act_layout(model, "extensor")
    assert act[-1, lay["srs_reference"]] - y0[2 + lay["srs_reference"]] == pytest.approx(
        held, rel=0.1)


# --- the experiment: stiffness rises with co-contraction, as published -------------------------

FAST = dict(lines=8, periods=2, cocontraction=(0.0, 0.25, 1.0))


def test_wrist_stiffness_rises_with_cocontraction_as_published():
    cfg = LimbStiffnessConfig(limb="wrist", **FAST).resolved()
    rows = [identify_limb(cfg, "+srs", c).row for c in cfg.cocontraction]
    k = [r["identified"]["stiffness_nm_rad"] for r in rows]
    assert 0.5 <= k[0] <= 1.5                       # relaxed
    assert k[0] < k[1] < k[2] and k[1] >= 3.0       # several N m/rad and up when co-contracted
    assert all(r["agrees_with_linearisation"] for r in rows)
    for r in rows:
        assert r["identified"]["stiffness_nm_rad"] == pytest.approx(
            r["linear"]["stiffness_nm_rad"], rel=0.03)
        assert r["torque_within_ctrlrange"]


def test_finger_stiffness_rises_about_linearly_with_force_as_hajian_and_howe():
    cfg = LimbStiffnessConfig(limb="finger", **FAST).resolved()
    rows = [identify_limb(cfg, "+srs", c).row for c in cfg.cocontraction]
    tip_k = np.array([r["identified"]["tip_stiffness_n_m"] for r in rows])
    force = np.array([r["muscle_force_n"]["flexor"] for r in rows])
    assert np.all(np.diff(tip_k) > 0)
    assert 200 <= tip_k[0] and tip_k[-1] <= 1230
    assert np.corrcoef(force, tip_k)[0, 1] > 0.95
    for r in rows:
        assert 3.5e-3 <= r["identified"]["tip_mass_kg"] <= 8.7e-3
        assert r["identified"]["stiffness_nm_rad"] == pytest.approx(
            r["linear"]["stiffness_nm_rad"], rel=0.03)


def test_relaxed_limb_is_its_passive_joint():
    cfg = LimbStiffnessConfig(limb="finger", **FAST).resolved()
    fit = identify_limb(cfg, "hill+tendon", 0.0).row["identified"]
    preset = finger_preset()
    assert fit["stiffness_nm_rad"] == pytest.approx(preset.stiffness_nm_rad, rel=1e-3)
    assert fit["damping_nms_rad"] == pytest.approx(preset.damping_nms_rad, rel=1e-2)
    assert fit["inertia_kg_m2"] == pytest.approx(preset.inertia_kg_m2, rel=1e-2)


def test_limb_stiffness_run_folder(tmp_path, capsys):
    from experiments.cli import main
    from experiments.framework.recording import read_recording

    out = tmp_path / "run"
    assert main(["run", "limb-stiffness", "--set", "limb=finger", "--set",
                 "cocontraction=0,0.5", "--set", "mechanisms=+srs,+srs+reflex", "--set",
                 "lines=4", "--set", "periods=2", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("limb-stiffness: status ok") and "hill+tendon+srs+reflex" in printed
    assert "| hill+tendon+srs+reflex | 0.5 |" in (out / "table.md").read_text()
    for name in ("table.md", "summary.json", "stiffness.png", "recording.rrd", "config.toml"):
        assert (out / name).is_file()
    import json
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and len(summary["rows"]) == 4
    assert summary["trend"]["hill+tendon+srs"]["stiffness_rising"]
    counts = read_recording(out / "recording.rrd")
    assert counts["identified/stiffness_nm_rad/hill_tendon_srs"] == 2
    assert any(k.startswith("world/") and v for k, v in counts.items())
    assert main(["run", "limb-stiffness", "--set", "mechanisms=+bogus", "--out",
                 str(tmp_path / "bad")]) == 2
