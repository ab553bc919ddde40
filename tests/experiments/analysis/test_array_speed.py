"""The array-speed describing functions, crossings and damped-mode fit against their
point-by-point references (:mod:`tests.experiments.analysis.scalar_reference`, bit for bit),
python-control's sampled loop with the published saturation describing function, and
analytic crossings and rates."""

from __future__ import annotations

import math
from dataclasses import replace

import control
import numpy as np
import pytest

from experiments.analysis import damped_modes
from experiments.analysis import device_describing as dfm
from experiments.analysis.describing import quantiser_df
from experiments.analysis.unit_crossings import unit_crossings
from experiments.references.phantom import LoopModel, sampled_closed_loop
from tests.experiments.analysis import scalar_reference as ref

LIMIT_NM = 0.129 * 13.3
COUNT_RAD = 1.153e-4
DEFAULT = LoopModel(stiffness_nm_rad=17.0)

CASES = {   # loop, level, device, amplitudes (rad)
    "friction-dominated small amplitudes": (
        DEFAULT, 1.0, dfm.DeviceNonlinearities(friction_nm=0.01), np.geomspace(1e-6, 1e-3, 9)),
    "saturation-dominated large amplitudes": (
        DEFAULT, 1.0, dfm.DeviceNonlinearities(torque_limit_nm=LIMIT_NM),
        np.geomspace(0.05, 3.0, 9)),
    "all three, through the encoder's dead zone": (
        DEFAULT, 0.7, dfm.DeviceNonlinearities(0.01, LIMIT_NM, COUNT_RAD),
        np.geomspace(2e-5, 0.3, 12)),
    "no delay, a damper in the law": (
        LoopModel(stiffness_nm_rad=17.0, delay_samples=0, damping_nms_rad=0.01), 0.9,
        dfm.DeviceNonlinearities(0.01, LIMIT_NM, COUNT_RAD), np.geomspace(1e-4, 1.0, 7)),
    "welded, three ticks late": (
        LoopModel(stiffness_nm_rad=100.0, pad_stiffness_n_m=None, delay_samples=3), 0.5,
        dfm.DeviceNonlinearities(0.01, LIMIT_NM, 0.0), np.geomspace(1e-4, 1.0, 7)),
}


@pytest.mark.parametrize("case", CASES)
def test_device_radii_are_the_point_by_point_radii_bit_for_bit(case):
    loop, level, device, amps = CASES[case]
    limb = loop.limb("wrist", level)
    rho, freq = dfm.device_radii(loop, limb, amps, device)
    expected = np.array([ref.device_radius(loop, limb, a, device) for a in amps])
    assert np.array_equal(rho, expected[:, 0]) and np.array_equal(freq, expected[:, 1])
    assert dfm.device_radius(loop, limb, float(amps[3]), device) == tuple(expected[3])
    if case.startswith("friction"):     # friction's damper holds every small start
        assert np.all(rho < 1.0)
    if case.startswith("saturation"):   # the limit's gain falls through 1 across the scan
        assert rho[0] > 1.0 > rho[-1]


def _saturation_df(x: float, limit: float) -> float:
    """Gelb and Vander Velde's saturation describing function for an input amplitude ``x``."""
    if x <= limit:
        return 1.0
    r = limit / x
    return 2.0 / math.pi * (math.asin(r) + r * math.sqrt(1.0 - r * r))


def _independent_radius(loop, limb, amplitude, device, iterations=3):
    """The quasi-linear loop built as a new :class:`LoopModel` (the law's ``K`` and ``B``
    scaled, friction's damper added to the device's) and sampled by python-control."""
    def radius(model):
        poles = control.poles(sampled_closed_loop(model, limb))
        z = poles[np.argmax(np.abs(poles))]
        return abs(z), abs(np.angle(z)) / (2 * math.pi * loop.period_s)

    rho, f_hz = radius(loop)
    k, bt, t = loop.stiffness_nm_rad, loop.damping_nms_rad / loop.period_s, loop.period_s
    for _ in range(iterations):
        w = 2 * math.pi * max(f_hz, 1e-3)
        n = quantiser_df(amplitude, device.resolution_rad) if device.resolution_rad else 1.0
        if math.isfinite(device.torque_limit_nm):
            law = abs(complex(k + bt - bt * math.cos(w * t), bt * math.sin(w * t)))
            n *= _saturation_df(law * n * amplitude, device.torque_limit_nm)
        extra = 4.0 * device.friction_nm / (math.pi * w * amplitude)
        rho, f_hz = radius(replace(loop, stiffness_nm_rad=n * k, damping_nms_rad=n * bt * t,
                                   device_damping_nms_rad=loop.device_damping + extra))
    return rho, f_hz


@pytest.mark.parametrize("case", ["saturation-dominated large amplitudes",
                                  "all three, through the encoder's dead zone",
                                  "welded, three ticks late"])
def test_device_radii_are_python_controls_quasi_linear_loop(case):
    loop, level, device, amps = CASES[case]
    limb = loop.limb("wrist", level)
    rho, freq = dfm.device_radii(loop, limb, amps[::3], device)
    for a, r, f in zip(amps[::3], rho, freq, strict=True):
        want = _independent_radius(loop, limb, a, device)
        assert r == pytest.approx(want[0], abs=1e-9) and f == pytest.approx(want[1], abs=1e-6)


def test_device_radii_refuse_a_non_positive_amplitude():
    with pytest.raises(ValueError, match=r"amplitude_rad=0\.0: must be > 0"):
        dfm.device_radii(DEFAULT, DEFAULT.limb("wrist", 0.5), [0.01, 0.0],
                         dfm.DeviceNonlinearities())


def test_cycles_starts_and_onset_are_the_point_by_point_ones():
    """No crossing (the ideal device), two crossings bisected together (friction's threshold
    and the motor limit's cycle), a crossing in the grid's last step, and the starts and the
    onset that rest on them."""
    limb = DEFAULT.limb("wrist", 1.0)
    device = dfm.DeviceNonlinearities(0.01, LIMIT_NM, COUNT_RAD)
    assert dfm.device_cycles(DEFAULT, DEFAULT.limb("wrist", 0.3), device) == [] \
        == ref.device_cycles(DEFAULT, DEFAULT.limb("wrist", 0.3), device)
    both = dfm.device_cycles(DEFAULT, limb, device)
    assert both == ref.device_cycles(DEFAULT, limb, device)
    assert [c["stable"] for c in both] == [False, True]
    threshold, cycle = (c["amplitude_rad"] for c in both)
    last_step = np.append(np.geomspace(1e-3, 0.99 * cycle, 12), 1.02 * cycle)
    at_end = dfm.device_cycles(DEFAULT, limb, device, amplitudes_rad=last_step)
    assert at_end == ref.device_cycles(DEFAULT, limb, device, amplitudes_rad=last_step)
    assert [c["stable"] for c in at_end] == [False, True]
    assert at_end[1]["amplitude_rad"] == pytest.approx(cycle, rel=2e-4)
    for start in (0.95 * threshold, 1.05 * threshold, 1.5 * cycle):
        assert dfm.start_oscillates(DEFAULT, limb, start, device) \
            is ref.start_oscillates(DEFAULT, limb, start, device) is (start > threshold)
    assert dfm.device_onset(DEFAULT, "wrist", device, 0.05, tolerance=0.02) \
        == ref.device_onset(DEFAULT, "wrist", device, 0.05, tolerance=0.02)


@pytest.mark.parametrize("grid, crossings", [
    (np.geomspace(0.009, 101.0, 9), [(0.01, False), (100.0, True)]),   # first and last step
    (np.geomspace(0.1, 10.0, 7), []),
    (np.array([0.5, 200.0]), [(100.0, True)]),                          # one step, the grid
])
def test_unit_crossings_vectorised_bisect_as_point_by_point(grid, crossings):
    """``|log10 k| / 2`` crosses 1 at 0.01 (falling) and 100 (rising)."""
    def radius(k):
        return np.abs(np.log10(k)) / 2.0

    above, found = unit_crossings(radius, grid, rtol=1e-9, vectorised=True)
    ref_above, ref_found = ref.unit_crossings(lambda k: float(radius(k)), grid, rtol=1e-9)
    assert np.array_equal(above, ref_above) and found == ref_found
    assert unit_crossings(lambda k: float(radius(k)), grid, rtol=1e-9)[1] == ref_found
    assert [up for _, up in found] == [up for _, up in crossings]
    for (k, _), (want, _) in zip(found, crossings, strict=True):
        assert k == pytest.approx(want, rel=1e-9)


def _signals():
    rng = np.random.default_rng(7)
    t = np.arange(2000) * 1e-3
    tau = t - t.mean()
    square = np.sign(np.sin(2 * np.pi * 6.0 * t)) * 0.8 + 0.05 * np.sin(2 * np.pi * 1.1 * t)
    return t, {
        "decaying sine": (np.exp(-0.7 * tau) * np.sin(2 * np.pi * 9.0 * t + 0.3), -0.7),
        "two tones, one growing": (np.exp(0.4 * tau) * np.sin(2 * np.pi * 5.0 * t)
                                   + 0.5 * np.cos(2 * np.pi * 13.0 * t), 0.4),
        "sine in noise": (np.sin(2 * np.pi * 7.0 * t) + 0.05 * rng.standard_normal(t.size),
                          None),
        "clipped cycle, many modes": (np.clip(square, -0.6, 0.6), None),
        "white noise": (rng.standard_normal(t.size), None),
    }


@pytest.mark.parametrize("name", list(_signals()[1]))
def test_damped_mode_fit_is_scipys_least_squares_to_rounding(name):
    """The compiled lmder (its own QR, sums and pseudo-inverse) lands where scipy's MINPACK
    does, to rounding: the parameters to 1e-13 of the unit signals, the standard errors to
    1e-9 relative where they are above rounding (noise-free fits have ~1e-16)."""
    t, signals = _signals()
    y, rate = signals[name]
    got = damped_modes.fit_damped_modes(t, y, 1e-3, 0.5)
    want = ref.fit_damped_modes(t, y, 1e-3, 0.5)
    assert got.params.size == want.params.size
    np.testing.assert_allclose(got.params, want.params, rtol=0.0, atol=1e-13)
    np.testing.assert_allclose(got.se, want.se, rtol=1e-9, atol=1e-14)
    assert got.explained == pytest.approx(want.explained, abs=1e-13)
    assert got.converged and want.converged      # scipy's status, MINPACK's info: converged
    if rate is not None:       # noise-free: the first mode's rate is the construction's
        assert got.sigma[0] == pytest.approx(rate, abs=1e-8)


IDEAL = dfm.DeviceNonlinearities(torque_limit_nm=LIMIT_NM)   # the motor limit alone


def test_below_the_linear_amplitude_the_radius_is_the_linear_loops_bit_for_bit():
    """Without friction and encoder the radius is the linear loop's up to
    ``_linear_up_to`` (the motor limit's knee at ``|C|``, a part in 1e9 short), exactly,
    and not just above the knee."""
    for level in (0.0, 0.6, 1.0):
        limb = DEFAULT.limb("wrist", level)
        plant = dfm._plant(DEFAULT, limb)
        knee = dfm._linear_up_to(DEFAULT, IDEAL, plant)
        linear = dfm.device_radius(DEFAULT, limb, 1e-3, dfm.DeviceNonlinearities(), plant=plant)
        below = dfm.device_radii(DEFAULT, limb, [1e-6, 0.3 * knee, knee], IDEAL, plant=plant)
        assert all((r, f) == linear for r, f in zip(*below, strict=True))
        assert dfm.device_radius(DEFAULT, limb, 1.01 * knee, IDEAL, plant=plant) != linear
    assert dfm._linear_up_to(DEFAULT, dfm.DeviceNonlinearities(), plant) == math.inf
    for acting in (dfm.DeviceNonlinearities(friction_nm=0.01, torque_limit_nm=LIMIT_NM),
                   dfm.DeviceNonlinearities(torque_limit_nm=LIMIT_NM, resolution_rad=COUNT_RAD)):
        assert dfm._linear_up_to(DEFAULT, acting, plant) == 0.0


def test_starts_on_the_ideal_device_skip_only_refinements_that_cannot_matter(monkeypatch):
    """The ideal device's radius is flat below the motor limit's knee, where every scanned
    point is a maximum; those are not refined (the radius there is the linear one, at most 1)
    and the verdicts and the onset are the point-by-point reference's, which refines them
    all."""
    import scipy.optimize

    calls = []
    searched = scipy.optimize.minimize_scalar

    def counted(*args, **kwargs):
        calls.append(1)
        return searched(*args, **kwargs)

    monkeypatch.setattr(scipy.optimize, "minimize_scalar", counted)   # ours, imported there
    monkeypatch.setattr(ref, "minimize_scalar", counted)
    for level in (0.0, 0.5, 0.9, 1.0):
        limb = DEFAULT.limb("wrist", level)
        for start in (0.002, 0.05, 0.2, 1.0):
            for device in (IDEAL, dfm.DeviceNonlinearities()):
                assert dfm.start_oscillates(DEFAULT, limb, start, device) \
                    is ref.start_oscillates(DEFAULT, limb, start, device)
    calls.clear()
    ours = dfm.device_onset(DEFAULT, "wrist", IDEAL, 0.05, tolerance=0.02)
    refined = len(calls)
    assert ours == ref.device_onset(DEFAULT, "wrist", IDEAL, 0.05, tolerance=0.02)
    assert refined < len(calls) - refined   # the reference refined many more
