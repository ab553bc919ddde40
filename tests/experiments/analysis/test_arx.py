"""Tests of :mod:`experiments.analysis.arx`, :mod:`~experiments.analysis.second_order`,
:mod:`~experiments.analysis.identification` and :mod:`experiments.analysis.perturbation`.

References, none of them the identification's own output:

- a linear second-order joint ``J th'' + B th' + K th = T`` (wrist-like: ``J = 3e-3 kg m^2``,
  ``B = 0.05 N m s/rad``, ``K = 1`` and ``10 N m/rad``), whose poles are the roots of
  ``J s^2 + B s + K``;
- the seed's equation (1), ``K / (s (s tau + 1))``, here the same joint with its spring removed:
  ``K = 1 / B = 20 rad/(N m s)``, ``tau = J / B = 0.06 s``;
- both simulated exactly at 1 kHz under a zero-order-hold torque (the seed's random steps) by
  python-control's ``sample_system(..., method="zoh")`` and ``forced_response``; that this is
  exact is itself checked against the closed-form step response of the joint;
- the encoder of the PHANToM's base joint (docs/design.md section 4): 4096 counts per motor
  revolution through the 13.3 capstan, ``q = 2 pi / (4096 * 13.3) = 1.15e-4 rad``.

Measured relative errors of the continuous poles (for the integrator-plus-lag model, of K and
tau), median / worst over 20 seeds, 10 s records (1 s records in brackets, worst only); noise
is white, 1e-5 rad standard deviation; quantised is rounding to ``q``:

=======  ==============  ==============  ==============  ==============  ==============
         noise-free      noise           quantised       noise           quantised
case     1 kHz model     1 kHz model     1 kHz model     10 ms model     10 ms model
=======  ==============  ==============  ==============  ==============  ==============
K = 1    9e-13 / 2e-12   0.010 / 0.016   0.12 / 0.17     5e-5 / 2e-4     2e-4 / 8e-4
         [4e-12]         [0.052]         [0.52]          [8e-4]          [4e-3]
K = 10   9e-14 / 3e-13   0.023 / 0.035   0.25 / 0.36     6e-5 / 2e-4     4e-4 / 7e-4
         [3e-13]         [0.081]         [0.77]          [9e-4]          [2e-3]
K, tau   8e-12 / 2e-11   0.019 / 0.030   0.18 / 0.24     1e-4 / 4e-4     5e-4 / 2e-3
         [1e-11]         [0.085]         [0.44]          [1.4e-3]        [5.6e-3]
=======  ==============  ==============  ==============  ==============  ==============

Equation-error least squares is biased by measurement noise, and at 1 kHz, where the poles
crowd toward ``z = 1``, the bias is large: with a 1 s window at 1 kHz every one of the 20
noisy or quantised integrator-plus-lag fits put its near-origin pole in the right half-plane
(by 0.005 to 0.8 rad/s), the seed's "several poles were unstable". A 10 ms model
(``identify(..., sample_time_s=0.01)``) brings the errors under 0.6 %; the tests below assert
the bound ``NOISY_RTOL`` = 1 % for it.
"""

from __future__ import annotations

import functools
import json
import math

import control
import numpy as np
import pytest

from experiments.analysis.arx import continuous_poles, discrete_poles, fit_arx
from experiments.analysis.identification import ArxIdentification, first_step_time, identify
from experiments.analysis.perturbation import random_torque_steps
from experiments.analysis.second_order import second_order_parameters

SERVO_DT = 1e-3                              # s, the PHANToM's servo period
ENCODER_Q = 2.0 * math.pi / (4096 * 13.3)    # rad per count at the base joint
NOISE_STD = 1e-5                             # rad, small white measurement noise (~q / 12)
J, B = 3e-3, 0.05                            # kg m^2, N m s/rad
STIFFNESSES = (1.0, 10.0)                    # N m/rad
LAG_GAIN, LAG_TAU = 1.0 / B, J / B           # the same joint without its spring
TORQUE_STD = 0.1                             # N m
SETTLE_S = 0.05                              # rest before the first step

NOISE_FREE_RTOL = 0.02     # the required accuracy, noise-free
NOISY_RTOL = 0.01          # stated bound with noise or quantisation, 10 ms model, 10 s record
NOISY_SAMPLE_TIME = 1e-2   # s: the model period used with noise
RECORD_S = 10.0


def joint(stiffness):
    return control.tf([1.0], [J, B, stiffness])


def integrator_lag(gain=LAG_GAIN, tau=LAG_TAU):
    return control.tf([gain], [tau, 1.0, 0.0])


@functools.cache
def response(stiffness, duration_s=RECORD_S, seed=1):
    """Exact zero-order-hold response at 1 kHz to the seed's random torque steps.

    ``stiffness=None`` is the integrator-plus-lag model."""
    plant = integrator_lag() if stiffness is None else joint(stiffness)
    sampled = control.sample_system(plant, SERVO_DT, method="zoh")
    steps = random_torque_steps(duration_s, std=TORQUE_STD, seed=seed, dt=SERVO_DT,
                                start_s=SETTLE_S)
    angle = control.forced_response(sampled, steps.sample_times_s, steps.samples).outputs
    return steps.sample_times_s, steps.samples, np.asarray(angle)


def measured(angle, kind, seed=100):
    if kind == "clean":
        return angle
    if kind == "noise":
        return angle + NOISE_STD * np.random.default_rng(seed).standard_normal(angle.size)
    if kind == "quantised":
        return ENCODER_Q * np.round(angle / ENCODER_Q)
    raise AssertionError(kind)


def true_poles(stiffness):
    return np.roots([J, B, stiffness]).astype(complex)


def pole_error(estimated, truth) -> float:
    """Worst relative error, the poles matched by sorting."""
    est, ref = np.sort_complex(estimated), np.sort_complex(truth)
    return float(np.max(np.abs(est - ref) / np.abs(ref)))


# --- the simulator is an exact reference ---------------------------------------------------

@pytest.mark.parametrize("stiffness", STIFFNESSES)
def test_zoh_simulation_matches_closed_form_step_response(stiffness):
    sigma = B / (2 * J)
    wd = math.sqrt(stiffness / J - sigma**2)
    t = np.arange(0.0, 1.0, SERVO_DT)
    u = np.full_like(t, 0.3)
    sampled = control.sample_system(joint(stiffness), SERVO_DT, method="zoh")
    y = control.forced_response(sampled, t, u).outputs
    # the held input applied at t[0] reaches the sampled output at t[1]
    exact = 0.3 / stiffness * (1 - np.exp(-sigma * t) * (np.cos(wd * t)
                                                         + sigma / wd * np.sin(wd * t)))
    assert np.max(np.abs(y - exact)) < 1e-12


# --- ARX on the linear joint -------------------------------------------------------------

@pytest.mark.parametrize("stiffness", STIFFNESSES)
def test_noise_free_joint_poles_and_parameters(stiffness):
    t, u, y = response(stiffness)
    result = identify(t, u, y)
    error = pole_error(result.continuous_poles, true_poles(stiffness))
    print(f"K={stiffness}: noise-free pole error {error:.2e}")
    assert error < NOISE_FREE_RTOL
    assert error < 1e-8        # the ARX structure is exact for a zoh-sampled 2nd-order joint
    so = result.second_order
    assert so.model == "mass_spring_damper"
    assert so.inertia == pytest.approx(J, rel=NOISE_FREE_RTOL)
    assert so.damping == pytest.approx(B, rel=NOISE_FREE_RTOL)
    assert so.stiffness == pytest.approx(stiffness, rel=NOISE_FREE_RTOL)
    assert so.natural_frequency_rad_s == pytest.approx(math.sqrt(stiffness / J), rel=1e-8)
    assert so.damping_ratio == pytest.approx(B / (2 * math.sqrt(stiffness * J)), rel=1e-8)
    assert result.dc_gain == pytest.approx(1.0 / stiffness, rel=1e-8)
    np.testing.assert_allclose(result.discrete_poles,
                               np.exp(result.continuous_poles * SERVO_DT), rtol=1e-12)


@pytest.mark.parametrize("window_length_s", [0.1, 1.0])
@pytest.mark.parametrize("stiffness", STIFFNESSES)
def test_seed_windows_from_first_step(stiffness, window_length_s):
    t, u, y = response(stiffness)
    t1 = first_step_time(t, u)
    assert t1 == pytest.approx(SETTLE_S)
    result = identify(t, u, y, window_s=(t1, t1 + window_length_s))
    assert result.window_s[0] == pytest.approx(t1)
    assert result.window_s[1] == pytest.approx(t1 + window_length_s)
    assert result.fit.rank == 4
    assert pole_error(result.continuous_poles, true_poles(stiffness)) < NOISE_FREE_RTOL


@pytest.mark.parametrize("kind", ["noise", "quantised"])
@pytest.mark.parametrize("stiffness", STIFFNESSES)
def test_noisy_joint_poles_with_decimated_model(stiffness, kind):
    t, u, y = response(stiffness)
    result = identify(t, u, measured(y, kind), sample_time_s=NOISY_SAMPLE_TIME)
    assert result.sample_time_s == pytest.approx(NOISY_SAMPLE_TIME)
    error = pole_error(result.continuous_poles, true_poles(stiffness))
    print(f"K={stiffness}, {kind}, 10 ms model: pole error {error:.2e}")
    assert error < NOISY_RTOL
    assert result.second_order.stiffness == pytest.approx(stiffness, rel=NOISY_RTOL)


@pytest.mark.parametrize("stiffness", STIFFNESSES)
def test_quantisation_biases_a_1khz_model(stiffness):
    """The equation-error bias: the reason ``sample_time_s`` exists."""
    t, u, y = response(stiffness)
    fast = identify(t, u, measured(y, "quantised"))
    error = pole_error(fast.continuous_poles, true_poles(stiffness))
    print(f"K={stiffness}, quantised, 1 kHz model: pole error {error:.2e}")
    assert error > 5 * NOISE_FREE_RTOL
    slow = identify(t, u, measured(y, "quantised"), sample_time_s=NOISY_SAMPLE_TIME)
    # consecutive samples are less alike: the regressor's conditioning improves about 10x
    assert slow.fit.condition_number < fast.fit.condition_number / 5


# --- the seed's integrator-plus-lag model --------------------------------------------------

def test_noise_free_integrator_lag_seed_window():
    t, u, y = response(None)
    t1 = first_step_time(t, u)
    result = identify(t, u, y, window_s=(t1, t1 + 1.0))
    so = result.second_order
    print(f"integrator-lag noise-free: K error {so.integrator_gain / LAG_GAIN - 1:.2e}, "
          f"tau error {so.time_constant_s / LAG_TAU - 1:.2e}, origin pole {so.poles[0]:.2e}")
    assert so.model == "integrator_lag"
    assert so.integrator_gain == pytest.approx(LAG_GAIN, rel=NOISE_FREE_RTOL)
    assert so.time_constant_s == pytest.approx(LAG_TAU, rel=NOISE_FREE_RTOL)
    assert abs(so.poles[0]) < 1e-6 * abs(so.poles[1])
    assert so.poles[1] == pytest.approx(-1.0 / LAG_TAU, rel=1e-8)
    # the mass-spring-damper reading of the same model: J = tau / K, B = 1 / K, no spring
    assert so.inertia == pytest.approx(J, rel=1e-8)
    assert so.damping == pytest.approx(B, rel=1e-8)
    assert abs(so.stiffness) < 1e-6


@pytest.mark.parametrize("kind", ["noise", "quantised"])
def test_noisy_integrator_lag_at_1khz_has_an_unstable_pole(kind):
    """The seed's observation, from the equation-error bias: the true pole is at 0."""
    t, u, y = response(None)
    so = identify(t, u, measured(y, kind), window_s=(SETTLE_S, SETTLE_S + 1.0)).second_order
    assert so.model == "integrator_lag"
    assert so.poles[0].real > 0.0
    assert abs(so.time_constant_s / LAG_TAU - 1) > NOISE_FREE_RTOL


@pytest.mark.parametrize("kind", ["noise", "quantised"])
def test_noisy_integrator_lag_with_decimated_model(kind):
    t, u, y = response(None)
    so = identify(t, u, measured(y, kind), sample_time_s=NOISY_SAMPLE_TIME).second_order
    print(f"integrator-lag {kind}: K error {so.integrator_gain / LAG_GAIN - 1:.2e}, "
          f"tau error {so.time_constant_s / LAG_TAU - 1:.2e}")
    assert so.model == "integrator_lag"
    assert so.integrator_gain == pytest.approx(LAG_GAIN, rel=NOISY_RTOL)
    assert so.time_constant_s == pytest.approx(LAG_TAU, rel=NOISY_RTOL)


# --- pole maps and second-order readings --------------------------------------------------

@pytest.mark.parametrize("poles", [
    [-8.0 + 15.0j, -8.0 - 15.0j],
    [-2.0, -50.0],
    [-0.01, -16.0],
    [3.0, -20.0],                          # unstable, as some of the seed's fits
    [-100.0 + 3000.0j, -100.0 - 3000.0j],  # close to Nyquist (3142 rad/s)
    [-5.0, -30.0 + 60.0j, -30.0 - 60.0j],
])
def test_continuous_poles_inverts_exp_sT(poles):
    s = np.asarray(poles, dtype=complex)
    a = np.poly(np.exp(s * SERVO_DT)).real
    np.testing.assert_allclose(np.sort_complex(continuous_poles(a, SERVO_DT)),
                               np.sort_complex(s), rtol=1e-9)


def test_negative_real_discrete_pole_maps_to_nyquist():
    s = continuous_poles([1.0, 0.5], SERVO_DT)
    assert s[0] == pytest.approx(math.log(0.5) / SERVO_DT + 1j * math.pi / SERVO_DT)
    assert second_order_parameters(continuous_poles([1.0, 0.2, -0.3], SERVO_DT),
                                   1.0).model == "unphysical"


def test_discrete_poles_order():
    z = discrete_poles(np.poly([0.5, 0.9 + 0.1j, 0.9 - 0.1j]).real)
    np.testing.assert_allclose(z, [0.9 + 0.1j, 0.9 - 0.1j, 0.5], rtol=1e-12)
    assert np.all(discrete_poles([1.0, -1.5, 0.56]).imag == 0.0)


def test_second_order_from_dc_gain_and_from_high_frequency_gain_agree():
    s = np.roots([J, B, 10.0])
    a = second_order_parameters(s, 0.1)
    b = second_order_parameters(s, high_frequency_gain=1.0 / J)
    for key in ("inertia", "damping", "stiffness", "natural_frequency_rad_s", "damping_ratio"):
        assert getattr(a, key) == pytest.approx(getattr(b, key), rel=1e-12)
    assert math.isnan(a.integrator_gain) and math.isnan(a.time_constant_s)


def test_overdamped_joint_reports_tau_but_not_integrator_lag():
    s = np.roots([J, B, 0.1])      # real poles -2.2 and -14.5 rad/s: ratio 0.15
    p = second_order_parameters(s, 10.0)
    assert p.model == "mass_spring_damper"
    assert p.time_constant_s == pytest.approx(-1.0 / np.min(s))
    assert p.stiffness == pytest.approx(0.1)
    assert second_order_parameters(s, 10.0, origin_ratio=0.2).model == "integrator_lag"


def test_results_are_json_friendly():
    t, u, y = response(1.0)
    result = identify(t, u, y, window_s=(0.05, 1.05))
    assert isinstance(result, ArxIdentification)
    d = json.loads(json.dumps(result.as_dict(), allow_nan=False))
    assert len(d["continuous_poles"]) == 2 and len(d["discrete_poles"]) == 2
    assert d["second_order"]["poles"][0]["imag"] == pytest.approx(
        result.continuous_poles[0].imag)
    assert set(d["second_order"]) >= {"integrator_gain", "time_constant_s", "inertia",
                                      "damping", "stiffness", "model"}
    steps = random_torque_steps(1.0, seed=3)
    assert json.loads(json.dumps(steps.as_dict(), allow_nan=False))["seed"] == 3


def test_fit_arx_general_orders():
    rng = np.random.default_rng(4)
    u = rng.standard_normal(400)
    y = np.zeros(400)
    for k in range(3, 400):   # na=3, nb=1, nk=2
        y[k] = 1.2 * y[k - 1] - 0.5 * y[k - 2] + 0.1 * y[k - 3] + 0.3 * u[k - 2]
    fit = fit_arx(u, y, na=3, nb=1, nk=2)
    np.testing.assert_allclose(fit.a, [1.0, -1.2, 0.5, -0.1], atol=1e-12)
    np.testing.assert_allclose(fit.b, [0.3], atol=1e-12)
    assert fit.n_rows == 397
    assert float(fit.transfer_function(0.01).dcgain()) == pytest.approx(fit.dc_gain)


# --- the perturbation ---------------------------------------------------------------------

def test_perturbation_reproducible():
    a = random_torque_steps(5.0, std=0.2, seed=11)
    b = random_torque_steps(5.0, std=0.2, seed=11)
    c = random_torque_steps(5.0, std=0.2, seed=12)
    assert np.array_equal(a.levels, b.levels)
    assert not np.array_equal(a.levels, c.levels)
    expected = 0.2 * np.random.default_rng(11).standard_normal(50)
    np.testing.assert_array_equal(a.levels, expected)


@pytest.mark.parametrize("period_s", [0.1, 0.05, 0.025])
def test_perturbation_period(period_s):
    steps = random_torque_steps(3.0, period_s=period_s, std=1.0, seed=2, dt=SERVO_DT,
                                start_s=0.2)
    np.testing.assert_allclose(np.diff(steps.step_times_s), period_s, rtol=1e-12)
    assert steps.step_times_s[0] == 0.2
    assert steps.samples.size == 3200
    per_step = round(period_s / SERVO_DT)
    changes = np.flatnonzero(np.diff(steps.samples)) + 1
    np.testing.assert_array_equal(changes, 200 + per_step * np.arange(changes.size))
    assert np.all(steps.samples[:200] == 0.0)
    # held over [t_k, t_k + period): at the start, in the middle and just before the end
    for k in (0, 7, steps.levels.size - 1):
        t_k = steps.step_times_s[k]
        for offset in (0.0, 0.5 * period_s, 0.999 * period_s):
            assert steps(t_k + offset) == steps.levels[k]
    assert steps(3.2) == 0.0 and steps(0.199) == 0.0
    np.testing.assert_array_equal(steps(steps.sample_times_s), steps.samples)


def test_perturbation_partial_last_step():
    steps = random_torque_steps(0.25, std=1.0, seed=0)
    assert steps.levels.size == 3
    assert steps(0.249) == steps.levels[2] and steps(0.25) == 0.0


def test_perturbation_std_and_mean():
    n = 20_000
    steps = random_torque_steps(n * 0.1, std=0.3, seed=5, mean=0.05)
    assert steps.levels.size == n
    # standard errors: std / sqrt(2 n) for the sample std, std / sqrt(n) for the mean
    assert np.std(steps.levels, ddof=1) == pytest.approx(0.3, abs=4 * 0.3 / math.sqrt(2 * n))
    assert np.mean(steps.levels) == pytest.approx(0.05, abs=4 * 0.3 / math.sqrt(n))
    assert np.all(random_torque_steps(1.0, std=0.0, seed=0).levels == 0.0)


@pytest.mark.parametrize("kwargs, name", [
    ({"duration_s": 0.0}, "duration_s"),
    ({"duration_s": -1.0}, "duration_s"),
    ({"duration_s": math.inf}, "duration_s"),
    ({"period_s": 0.0}, "period_s"),
    ({"period_s": math.nan}, "period_s"),
    ({"std": -0.1}, "std"),
    ({"std": math.inf}, "std"),
    ({"std": math.nan}, "std"),
    ({"std": "0.1"}, "std"),
    ({"dt": 0.0}, "dt"),
    ({"mean": math.inf}, "mean"),
    ({"start_s": -1.0}, "start_s"),
])
def test_perturbation_bad_arguments(kwargs, name):
    args = {"duration_s": 1.0, "seed": 0} | kwargs
    with pytest.raises(ValueError, match=name):
        random_torque_steps(args.pop("duration_s"), **args)
    with pytest.raises(ValueError, match="dt"):
        random_torque_steps(1.0, seed=0).sample(-1e-3)


# --- bad arguments ------------------------------------------------------------------------

T_GOOD = np.arange(0.0, 1.0, SERVO_DT)
U_GOOD = random_torque_steps(1.0, std=0.1, seed=0, dt=SERVO_DT).samples
Y_GOOD = np.cumsum(U_GOOD) * 1e-3


def _jittered():
    t = T_GOOD.copy()
    t[500] += 1e-4
    return t


@pytest.mark.parametrize("args, kwargs, match", [
    ((T_GOOD[:-1], U_GOOD, Y_GOOD), {}, "one length"),
    ((T_GOOD, U_GOOD, Y_GOOD[:, None]), {}, "angle must be 1-D"),
    ((_jittered(), U_GOOD, Y_GOOD), {}, "uniformly sampled"),
    ((T_GOOD[::-1], U_GOOD, Y_GOOD), {}, "strictly increasing"),
    ((T_GOOD, np.where(T_GOOD > 0.5, np.nan, U_GOOD), Y_GOOD), {}, "torque must be finite"),
    ((T_GOOD, U_GOOD, Y_GOOD), {"window_s": (2.0, 3.0)}, "outside the record"),
    ((T_GOOD, U_GOOD, Y_GOOD), {"window_s": (0.5, 0.2)}, "start < stop"),
    ((T_GOOD, U_GOOD, Y_GOOD), {"window_s": 0.5}, "window_s must be a pair"),
    ((T_GOOD, U_GOOD, Y_GOOD), {"window_s": (0.1, 0.102)}, "equations"),
    ((T_GOOD, U_GOOD, Y_GOOD), {"sample_time_s": 1.5e-3}, "integer multiple"),
    ((T_GOOD, U_GOOD, Y_GOOD), {"sample_time_s": 0.0}, "sample_time_s"),
    ((T_GOOD, np.zeros_like(U_GOOD), Y_GOOD), {}, "torque is 0"),
    ((T_GOOD, U_GOOD, Y_GOOD), {"na": -1}, "na"),
    ((T_GOOD, U_GOOD, Y_GOOD), {"nb": 0}, "nb"),
    ((T_GOOD, U_GOOD, Y_GOOD), {"nk": 1.0}, "nk"),
    ((T_GOOD, U_GOOD, Y_GOOD), {"origin_ratio": 1.5}, "origin_ratio"),
])
def test_identify_bad_arguments(args, kwargs, match):
    with pytest.raises(ValueError, match=match):
        identify(*args, **kwargs)


@pytest.mark.parametrize("call, match", [
    (lambda: fit_arx([1.0, 2.0, 3.0], [1.0, 2.0]), "one length"),
    (lambda: fit_arx(np.ones(5), np.ones(5)), "equations"),
    (lambda: fit_arx(np.zeros(50), np.ones(50)), "u is identically 0"),
    (lambda: fit_arx(np.ones(50), np.ones(50), na=True), "na"),
    (lambda: discrete_poles([0.0, 1.0]), r"a\[0\]"),
    (lambda: discrete_poles([[1.0, 0.5]]), "1-D"),
    (lambda: continuous_poles([1.0, -0.5], -1e-3), "sample_time_s"),
    (lambda: second_order_parameters([-1.0], 1.0), "two finite"),
    (lambda: second_order_parameters([-1.0, -2.0]), "exactly one"),
    (lambda: second_order_parameters([-1.0, -2.0], 1.0, high_frequency_gain=2.0),
     "exactly one"),
    (lambda: second_order_parameters([-1.0, -2.0], high_frequency_gain=math.inf),
     "high_frequency_gain"),
    (lambda: second_order_parameters([-1.0, -2.0], 1.0, origin_ratio=-0.1), "origin_ratio"),
    (lambda: first_step_time(T_GOOD, np.zeros_like(T_GOOD)), "no step"),
])
def test_analysis_bad_arguments(call, match):
    with pytest.raises(ValueError, match=match):
        call()


@pytest.mark.parametrize("call", [
    lambda: identify(T_GOOD, U_GOOD, Y_GOOD, windows=(0.0, 1.0)),
    lambda: fit_arx(U_GOOD, Y_GOOD, order=2),
    lambda: random_torque_steps(1.0, seed=0, sigma=0.1),
    lambda: random_torque_steps(1.0),                 # seed is required
    lambda: identify(T_GOOD, U_GOOD, Y_GOOD, (0.0, 1.0)),   # window_s is keyword-only
])
def test_unknown_or_positional_keywords_raise(call):
    with pytest.raises(TypeError):
        call()
