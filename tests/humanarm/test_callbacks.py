"""Tests of :mod:`humanarm.callbacks` and of the compiled elbow of :mod:`humanarm.elbow`.

MuJoCo's act callbacks are process-global. Every test here leaves them as it found them (the
autouse fixture checks), and every model is compiled before a callback block is entered (the
compile trap, documented by ``test_compile_trap_*``).

Independent references: the seed's muscle law written out here (Hill hyperbola and plateau /
intercept cubic, tendon inverse, cascaded-lag filter, activation), the joint equation
``J th'' = T - KP th - BP th' + r (F_flex - F_ext)``, and a second model stepped with no
callbacks at all.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from humanarm import ElbowPreset, HillMuscle, HillMuscleCallbacks, elbow_model
from humanarm.callbacks import BACKENDS, callbacks_installed
from humanarm.muscle_law import MUSCLE_TAG, muscle_act_dot, muscle_act_exact
from humanarm.paths import model_path

KINDS = ("dyn", "gain", "bias")
GET = {"dyn": mujoco.get_mjcb_act_dyn, "gain": mujoco.get_mjcb_act_gain,
       "bias": mujoco.get_mjcb_act_bias}
SET = {"dyn": mujoco.set_mjcb_act_dyn, "gain": mujoco.set_mjcb_act_gain,
       "bias": mujoco.set_mjcb_act_bias}


@pytest.fixture(autouse=True)
def _global_callbacks_untouched():
    before = {k: GET[k]() for k in KINDS}
    yield
    after = {k: GET[k]() for k in KINDS}
    for k in KINDS:
        SET[k](before[k])
    assert after == before, "a test left MuJoCo act callbacks changed"


# --- the seed's law, written independently -------------------------------------------------------

def seed_hill(v, vmax, af, p, reading_code):
    bh = vmax * af
    if v <= 0.0:
        return 1.0 + (1.0 + af) * v / (bh - v)
    d1, d2, vp = (1.0 + af) / bh, 2.0 * (1.0 + af) / bh**2, p * vmax
    if reading_code == 0:  # intercept
        if v >= vp:
            return 0.0
        c3 = -(1.0 + d1 * vp + 0.5 * d2 * vp**2) / vp**3
    else:  # plateau
        c3 = -(d1 + d2 * vp) / (3.0 * vp**2)
        v = min(v, vp)
    return 1.0 + d1 * v + 0.5 * d2 * v**2 + c3 * v**3


def seed_muscle(preset: ElbowPreset, length_mt, u, w1, w2, a):
    """``(force, (w1', w2', a'))`` of one muscle from the seed's equations (docs/design.md 3.1)."""
    mu = preset.muscle
    pole = mu.filter_cutoff_rad_s / math.sqrt(math.sqrt(2.0) - 1.0)
    code = {"intercept": 0, "plateau": 1}[mu.eccentric]
    v = pole * (w1 - w2)
    force = mu.max_force_n * a * max(seed_hill(v, mu.vmax_m_s, mu.hill_af, mu.eccentric_p,
                                               code), 0.0)
    stretch = force / mu.tendon_k if mu.tendon == "linear" else (force / mu.tendon_k) ** 0.25
    l_ce = length_mt - stretch
    tau = mu.tau_act_s if u > a else mu.tau_deact_s
    return force, (pole * (l_ce - w1), pole * (w1 - w2), (u - a) / tau)


PRESETS = {
    "table1": ElbowPreset(),
    "intercept_quartic": ElbowPreset(
        inertia_kg_m2=0.08, stiffness_nm_rad=2.0, damping_nms_rad=0.5, moment_arm_m=0.05,
        muscle=HillMuscle(max_force_n=1500.0, vmax_m_s=3.0, hill_af=0.3, eccentric_p=0.25,
                          eccentric="intercept", filter_cutoff_rad_s=8.0, tau_act_s=0.02,
                          tau_deact_s=0.05, tendon="quartic", tendon_k=128.0)),
}


def ids(model):
    name = lambda n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n)  # noqa: E731
    return name("applied_torque"), name("flexor"), name("extensor")


def random_state(model, data, rng):
    data.qpos[:] = rng.uniform(-1.0, 1.0, model.nq)
    data.qvel[:] = rng.uniform(-5.0, 5.0, model.nv)
    torque, flex, ext = ids(model)
    for i in (flex, ext):
        adr = model.actuator_actadr[i]
        data.act[adr:adr + 2] = rng.uniform(-0.08, 0.08, 2)
        data.act[adr + 2] = rng.uniform(0.0, 1.0)
        data.ctrl[i] = rng.uniform(-0.3, 1.3)  # raw ctrl outside ctrlrange too
    data.ctrl[torque] = rng.uniform(-3.0, 3.0)


# --- (a) foreign models step exactly as without the testbed --------------------------------------

FOREIGN_XML = """
<mujoco model="foreign">
  <option timestep="0.002" integrator="{integrator}"/>
  <worldbody>
    <body>
      <joint name="a" type="hinge" axis="0 0 1" damping="0.1"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/>
      <body pos="0.3 0 0">
        <joint name="b" type="hinge" axis="0 1 0" damping="0.1"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/>
        <body pos="0.3 0 0">
          <joint name="c" type="slide" axis="1 0 0" damping="0.1"/>
          <geom type="box" size="0.03 0.03 0.03"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor" joint="a" gear="2" ctrlrange="-1 1"/>
    <position name="servo" joint="b" kp="20" ctrlrange="-1 1"/>
    <!-- user actuators that are not testbed muscles; the first carries the testbed's tag but
         the wrong actdim, the last the right actdim and dynprm layout but no tag -->
    <general name="user1" joint="c" dyntype="user" gaintype="user" biastype="user" actdim="1"
             dynprm="7.77 0.01 0.04 0 2000 0 0 0 0 {tag}" gainprm="2"/>
    <general name="user2" joint="a" dyntype="user" gaintype="user" actdim="2"/>
    <general name="user3" joint="b" dyntype="user" gaintype="user" actdim="3"
             gainprm="5000 2.64 0.25 0.2 1" dynprm="7.77 0.01 0.04 0 2000 0 0 0 0 1"/>
  </actuator>
</mujoco>
"""


def _run_foreign(model, with_testbed: bool, backend: str = "compiled") -> np.ndarray:
    data = mujoco.MjData(model)
    rng = np.random.default_rng(7)
    data.act[:] = rng.uniform(0.2, 1.0, model.na)
    rows = []

    def loop():
        for _ in range(300):
            data.ctrl[:] = rng.uniform(-1.0, 1.0, model.nu)
            mujoco.mj_step(model, data)
            rows.append(np.concatenate([data.qpos, data.qvel, data.act, data.act_dot,
                                        data.actuator_force, data.qfrc_actuator]))

    if with_testbed:
        with HillMuscleCallbacks(backend) as block:
            assert block.backend == backend
            loop()
    else:
        loop()
    return np.array(rows)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("integrator", ["Euler", "RK4", "implicitfast"])
def test_foreign_model_steps_bit_identically(integrator, backend):
    model = mujoco.MjModel.from_xml_string(
        FOREIGN_XML.format(integrator=integrator, tag=MUSCLE_TAG))
    assert list(model.actuator_actnum) == [0, 0, 1, 2, 3]
    assert not callbacks_installed()
    plain = _run_foreign(model, with_testbed=False)
    testbed = _run_foreign(model, with_testbed=True, backend=backend)
    assert np.all(np.isfinite(plain))
    assert np.array_equal(plain, testbed)  # bit-identical, not merely close
    # and the user actuators really did something (gain 1 * act)
    assert np.any(plain[:, -model.nv:] != 0.0)


# --- (b) restoring and chaining to a user's own callbacks ----------------------------------------

def _elbow_with_user_actuator():
    """The elbow plus one user actuator (actdim 1, biastype user) that belongs to the user."""
    from humanarm.elbow import elbow_spec

    spec = elbow_spec()
    act = spec.add_actuator()
    act.name = "user_act"
    act.trntype = mujoco.mjtTrn.mjTRN_JOINT
    act.target = "elbow"
    act.dyntype = mujoco.mjtDyn.mjDYN_USER
    act.gaintype = mujoco.mjtGain.mjGAIN_USER
    act.biastype = mujoco.mjtBias.mjBIAS_USER
    act.actdim = 1
    act.gear[0] = 0.5
    return spec.compile()


class UserCallbacks:
    """A user's own act callbacks that record who they were called for."""

    def __init__(self):
        self.calls = {k: [] for k in KINDS}

    def dyn(self, m, d, i):
        self.calls["dyn"].append(i)
        return -2.0 * d.act[m.actuator_actadr[i]]

    def gain(self, m, d, i):
        self.calls["gain"].append(i)
        return 3.0

    def bias(self, m, d, i):
        self.calls["bias"].append(i)
        return 0.25

    def install(self):
        SET["dyn"](self.dyn)
        SET["gain"](self.gain)
        SET["bias"](self.bias)


@pytest.mark.parametrize("backend", BACKENDS)
def test_restores_none_when_nothing_was_installed(backend):
    before = {k: GET[k]() for k in KINDS}
    assert before == {"dyn": None, "gain": None, "bias": None}
    with HillMuscleCallbacks(backend):
        assert GET["dyn"]() is not None and GET["gain"]() is not None
        assert callbacks_installed()
    assert {k: GET[k]() for k in KINDS} == before
    assert not callbacks_installed()


def test_restores_and_chains_to_a_users_callbacks():
    model = _elbow_with_user_actuator()  # compile before any Python callback is installed
    data = mujoco.MjData(model)
    user_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "user_act")
    _, flex, ext = ids(model)
    user = UserCallbacks()
    user.install()
    try:
        installed = {k: GET[k]() for k in KINDS}
        adr = model.actuator_actadr[user_id]
        data.act[adr] = 0.8
        for i in (flex, ext):
            data.act[model.actuator_actadr[i] + 2] = 0.5
        with HillMuscleCallbacks() as block:
            # the compiled callbacks cannot call Python ones: the block chose Python
            assert block.backend == "python"
            mujoco.mj_forward(model, data)
        # the user's callbacks saw only the user's actuator ...
        assert set(user.calls["dyn"]) == {user_id}
        assert set(user.calls["gain"]) == {user_id}
        assert set(user.calls["bias"]) == {user_id}
        # ... and their results were used for it
        assert data.act_dot[adr] == -2.0 * 0.8
        assert data.actuator_force[user_id] == 3.0 * 0.8 + 0.25
        # while the testbed handled its muscles (at rest: F_max * a)
        assert data.actuator_force[flex] == pytest.approx(5000.0 * 0.5, rel=1e-12)
        assert data.actuator_force[ext] == pytest.approx(5000.0 * 0.5, rel=1e-12)
        # the user's own callbacks are back, the very same objects
        for k in KINDS:
            assert GET[k]() is installed[k]
    finally:
        for k in KINDS:
            SET[k](None)


@pytest.mark.parametrize("backend", BACKENDS)
def test_nested_blocks_of_one_backend_restore_nothing_installed(backend):
    with HillMuscleCallbacks(backend) as outer:
        installed = {k: GET[k]() for k in KINDS}
        with HillMuscleCallbacks(backend) as inner:
            assert inner.backend == outer.backend == backend
        assert {k: GET[k]() for k in KINDS} == installed
    assert not callbacks_installed()


def test_unknown_backend_is_refused_in_one_line():
    with pytest.raises(ValueError, match=r"backend='cuda': must be one of compiled, python"):
        HillMuscleCallbacks("cuda")


def test_restores_on_exception_and_when_nested():
    user = UserCallbacks()
    user.install()
    try:
        installed = {k: GET[k]() for k in KINDS}
        with pytest.raises(KeyError), HillMuscleCallbacks():
            raise KeyError("boom")
        assert {k: GET[k]() for k in KINDS} == installed
        with HillMuscleCallbacks():
            outer = {k: GET[k]() for k in KINDS}
            with HillMuscleCallbacks():
                pass
            assert {k: GET[k]() for k in KINDS} == outer
        assert {k: GET[k]() for k in KINDS} == installed
    finally:
        for k in KINDS:
            SET[k](None)


def test_an_active_instance_cannot_be_entered_twice():
    block = HillMuscleCallbacks()
    with block:
        with pytest.raises(RuntimeError, match="already active"), block:
            pass
    assert not callbacks_installed()


# --- (c) the compile trap ------------------------------------------------------------------------

def test_compile_trap_inside_the_block_and_compiling_after_it():
    """MuJoCo 4 trap (docs/design.md 3.3): with a Python act callback installed, compiling a model
    that has user actuators fails ("engine error: Python exception raised"); outside the block
    compiling works again. Observed with mujoco 4.0.1: the failure needs a user actuator in the
    model being compiled; a model with only built-in actuators compiles even inside the block.
    """
    model = elbow_model()
    data = mujoco.MjData(model)
    with HillMuscleCallbacks("compiled"):
        elbow_model()  # C callbacks: no trap
    with HillMuscleCallbacks("python"):
        with pytest.raises(ValueError, match="Python exception raised"):
            elbow_model()
        mujoco.MjModel.from_xml_string(
            "<mujoco><worldbody><body><joint name='j'/><geom size='.1'/></body></worldbody>"
            "<actuator><motor joint='j'/></actuator></mujoco>")
        mujoco.mj_step(model, data)  # stepping an already compiled model still works
    after = elbow_model()
    assert after.nu == model.nu
    foreign = mujoco.MjModel.from_xml_string(FOREIGN_XML.format(integrator="Euler", tag=1))
    assert foreign.na == 6


# --- (d) forces, torque and act_dot of the elbow -------------------------------------------------

@pytest.mark.parametrize("activation", [0.0, 0.3, 1.0])
def test_force_at_rest_is_f_max_times_activation_held(activation):
    preset = ElbowPreset()
    model = elbow_model(preset)
    data = mujoco.MjData(model)
    _, flex, ext = ids(model)
    f_max, k = preset.muscle.max_force_n, preset.muscle.tendon_k
    # equilibrium: both muscles at the same activation, filter states at L_ce = 0 - F / k
    for i in (flex, ext):
        adr = model.actuator_actadr[i]
        data.act[adr:adr + 3] = (-f_max * activation / k, -f_max * activation / k, activation)
        data.ctrl[i] = activation
    with HillMuscleCallbacks():
        for _ in range(200):
            mujoco.mj_step(model, data)
            for i in (flex, ext):
                assert data.actuator_force[i] == pytest.approx(f_max * activation, rel=1e-12,
                                                               abs=1e-9)
                assert data.act[model.actuator_actadr[i] + 2] == pytest.approx(activation,
                                                                               abs=1e-15)
    assert abs(data.qpos[0]) < 1e-12 and abs(data.qvel[0]) < 1e-10


@pytest.mark.parametrize("preset_name", sorted(PRESETS))
def test_torque_force_and_act_dot_for_random_states(preset_name):
    preset = PRESETS[preset_name]
    model = elbow_model(preset, integrator="euler")
    data = mujoco.MjData(model)
    torque, flex, ext = ids(model)
    r = preset.moment_arm_m
    rng = np.random.default_rng(11)
    with HillMuscleCallbacks():
        for _ in range(50):
            random_state(model, data, rng)
            mujoco.mj_forward(model, data)
            forces = {}
            for i, sign in ((flex, 1.0), (ext, -1.0)):
                adr = model.actuator_actadr[i]
                w1, w2, a = data.act[adr:adr + 3]
                length_mt = -sign * r * data.qpos[0]
                u = min(max(data.ctrl[i], 0.0), 1.0)
                force, act_dot = seed_muscle(preset, length_mt, u, w1, w2, a)
                forces[i] = force
                assert data.actuator_force[i] == pytest.approx(force, rel=1e-12, abs=1e-9)
                np.testing.assert_allclose(data.act_dot[adr:adr + 3], act_dot, rtol=1e-10,
                                           atol=1e-12)
                np.testing.assert_array_equal(
                    data.act_dot[adr:adr + 3],
                    muscle_act_dot(model.actuator_gainprm[i], model.actuator_dynprm[i],
                                   -data.actuator_length[i], u, w1, w2, a))
            tau_muscles = r * (forces[flex] - forces[ext])
            assert data.qfrc_actuator[0] == pytest.approx(
                data.ctrl[torque] + tau_muscles, rel=1e-12, abs=1e-9)
            # the joint equation J th'' = T - KP th - BP th' + r (F_flex - F_ext)
            rhs = (data.ctrl[torque] - preset.stiffness_nm_rad * data.qpos[0]
                   - preset.damping_nms_rad * data.qvel[0] + tau_muscles)
            assert data.qacc[0] == pytest.approx(rhs / preset.inertia_kg_m2, rel=1e-9, abs=1e-9)


# --- (e) the exact act update --------------------------------------------------------------------

@pytest.mark.parametrize("integrator", ["euler", "implicitfast", "implicit"])
def test_exact_act_update_lands_on_muscle_act_exact(integrator):
    preset = ElbowPreset().with_muscle(act_update="exact")
    model = elbow_model(preset, integrator=integrator)
    data = mujoco.MjData(model)
    _, flex, ext = ids(model)
    h = model.opt.timestep
    rng = np.random.default_rng(5)
    with HillMuscleCallbacks():
        for _ in range(30):
            random_state(model, data, rng)
            mujoco.mj_forward(model, data)
            expected = {}
            for i in (flex, ext):
                adr = model.actuator_actadr[i]
                w1, w2, a = data.act[adr:adr + 3]
                u = min(max(data.ctrl[i], 0.0), 1.0)
                expected[i] = muscle_act_exact(model.actuator_gainprm[i],
                                               model.actuator_dynprm[i],
                                               -data.actuator_length[i], u, w1, w2, a, h)
            mujoco.mj_step(model, data)
            for i in (flex, ext):
                adr = model.actuator_actadr[i]
                np.testing.assert_allclose(data.act[adr:adr + 3], expected[i], rtol=0, atol=1e-12)


def test_exact_act_update_refused_with_rk4():
    with pytest.raises(ValueError, match="rk4"):
        elbow_model(ElbowPreset().with_muscle(act_update="exact"), integrator="rk4")


# --- (f) the compiled model carries the preset, the MJCF the preset's defaults -------------------

def _expected_prm(preset: ElbowPreset):
    mu = preset.muscle
    gain = np.zeros(10)
    gain[:5] = (mu.max_force_n, mu.vmax_m_s, mu.hill_af, mu.eccentric_p,
                {"intercept": 0, "plateau": 1}[mu.eccentric])
    dyn = np.zeros(10)
    dyn[:6] = (mu.filter_cutoff_rad_s / math.sqrt(math.sqrt(2.0) - 1.0), mu.tau_act_s,
               mu.tau_deact_s, {"linear": 0, "quartic": 1}[mu.tendon], mu.tendon_k,
               {"explicit": 0, "exact": 1}[mu.act_update])
    dyn[9] = MUSCLE_TAG
    return gain, dyn


def _total_inertia(model):
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    return full[0, 0]


def _check_model_carries(model, preset, pole_rtol=1e-15):
    torque, flex, ext = ids(model)
    gain, dyn = _expected_prm(preset)
    for i, sign in ((flex, 1.0), (ext, -1.0)):
        np.testing.assert_array_equal(model.actuator_gainprm[i], gain)
        np.testing.assert_allclose(model.actuator_dynprm[i][0], dyn[0], rtol=pole_rtol)
        np.testing.assert_array_equal(model.actuator_dynprm[i][1:], dyn[1:])
        np.testing.assert_array_equal(model.actuator_gear[i], [sign * preset.moment_arm_m,
                                                               0, 0, 0, 0, 0])
        np.testing.assert_array_equal(model.actuator_ctrlrange[i], [0.0, 1.0])
        assert model.actuator_actnum[i] == 3
    assert model.actuator_gear[torque][0] == 1.0
    joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "elbow")
    assert model.jnt_stiffness[joint] == preset.stiffness_nm_rad
    assert model.dof_damping[model.jnt_dofadr[joint]] == preset.damping_nms_rad
    assert _total_inertia(model) == pytest.approx(preset.inertia_kg_m2, rel=1e-12)


@pytest.mark.parametrize("preset_name", sorted(PRESETS))
def test_elbow_model_carries_the_preset(preset_name):
    preset = PRESETS[preset_name]
    model = elbow_model(preset, integrator="implicitfast", timestep_s=0.0005)
    _check_model_carries(model, preset)
    assert model.opt.timestep == 0.0005
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST


def test_default_total_inertia_is_table1():
    assert _total_inertia(elbow_model()) == pytest.approx(0.07, rel=1e-12)


@pytest.mark.parametrize("filename", ["human_elbow.xml", "scene.xml"])
def test_mjcf_defaults_equal_the_python_preset(filename):
    """The MJCF, loaded on its own, carries ``ElbowPreset()``; the pole is written to 6 digits."""
    model = mujoco.MjModel.from_xml_path(str(model_path("human_elbow", filename)))
    _check_model_carries(model, ElbowPreset(), pole_rtol=1e-6)
    default = elbow_model()
    assert model.opt.timestep == default.opt.timestep
    assert model.opt.integrator == default.opt.integrator
    np.testing.assert_array_equal(model.opt.gravity, [0.0, 0.0, 0.0])
