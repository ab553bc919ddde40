"""The real device's nonlinearities together (:mod:`experiments.analysis.device_describing`),
against python-control's sampled loop, each nonlinearity's own construction in
:mod:`experiments.analysis.describing`, and a fine scan."""

from __future__ import annotations

import control
import numpy as np
import pytest

from experiments.analysis import describing
from experiments.analysis import device_describing as dfm
from experiments.references.phantom import LoopModel, spectral_radius

# --- the real device's nonlinearities together ---------------------------------------------

@pytest.mark.parametrize("loop, level", [
    (LoopModel(stiffness_nm_rad=17.0), 0.3),
    (LoopModel(stiffness_nm_rad=17.0, delay_samples=0, damping_nms_rad=0.01), 0.9),
    (LoopModel(stiffness_nm_rad=100.0, pad_stiffness_n_m=None, delay_samples=3), 0.5),
])
def test_quasi_linear_loop_without_nonlinearities_is_python_controls_sampled_loop(loop, level):
    """The numpy ZOH and closed loop of ``device_radius`` against ``control.sample_system`` and
    ``control.feedback`` (:func:`experiments.references.phantom.spectral_radius`)."""
    rho, freq = spectral_radius(loop, "wrist", level)
    got = dfm.device_radius(loop, loop.limb("wrist", level), 0.01, dfm.DeviceNonlinearities())
    assert got[0] == pytest.approx(rho, abs=1e-12)
    assert got[1] == pytest.approx(freq, abs=1e-9)


def test_device_cycles_are_frictions_threshold_and_the_motor_limits_cycle():
    """Each nonlinearity alone reproduces its own construction: friction's threshold is
    :func:`friction_cycle`'s (bisection on an equivalent damper), the motor limit's stable
    cycle is python-control's ``describing_function_response`` intersection
    (:func:`series_cycle`); together, friction shrinks the motor limit's cycle."""
    loop = LoopModel(stiffness_nm_rad=17.0)
    limb = loop.limb("wrist", 1.0)
    limit = 0.129 * 13.3
    friction = dfm.device_cycles(loop, limb, dfm.DeviceNonlinearities(friction_nm=0.01))
    assert [c["stable"] for c in friction] == [False]
    reference = describing.friction_cycle(loop, "wrist", 1.0, 0.01)
    assert friction[0]["amplitude_rad"] == pytest.approx(reference["amplitude_rad"], rel=2e-3)
    assert friction[0]["frequency_hz"] == pytest.approx(reference["frequency_hz"], rel=1e-3)
    motor = dfm.device_cycles(loop, limb, dfm.DeviceNonlinearities(torque_limit_nm=limit))
    assert [c["stable"] for c in motor] == [True]
    sat = describing.series_cycle(loop, limb, control.saturation_nonlinearity(limit),
                           np.geomspace(limit, 10 * limit, 400))
    assert motor[0]["amplitude_rad"] == pytest.approx(sat[0]["amplitude"] / 17.0, rel=5e-3)
    assert motor[0]["frequency_hz"] == pytest.approx(sat[0]["frequency_hz"], rel=5e-3)
    both = dfm.device_cycles(loop, limb, dfm.DeviceNonlinearities(0.01, limit, 1.15e-4))
    assert [c["stable"] for c in both] == [False, True]
    assert both[0]["amplitude_rad"] == pytest.approx(friction[0]["amplitude_rad"], rel=2e-3)
    assert both[1]["amplitude_rad"] < motor[0]["amplitude_rad"]


def test_a_start_lasts_when_it_grows_or_decays_onto_a_stable_cycle():
    """Above the stable cycle a start decays onto it (it lasts, though the loop's radius is
    below 1 there); below friction's threshold it dies; the onset from a start falls as the
    start grows (the threshold falls with co-contraction)."""
    loop = LoopModel(stiffness_nm_rad=17.0)
    limb = loop.limb("wrist", 1.0)
    device = dfm.DeviceNonlinearities(0.01, 0.129 * 13.3, 0.0)
    threshold, cycle = (c["amplitude_rad"] for c in dfm.device_cycles(loop, limb, device))
    assert dfm.device_radius(loop, limb, 1.5 * cycle, device)[0] < 1.0
    assert dfm.start_oscillates(loop, limb, 1.5 * cycle, device)
    assert dfm.start_oscillates(loop, limb, 1.05 * threshold, device)
    assert not dfm.start_oscillates(loop, limb, 0.95 * threshold, device)
    onsets = [dfm.device_onset(loop, "wrist", device, a, tolerance=0.01)["onset"]
              for a in (0.002, 0.05, 0.1)]
    assert onsets[0] is None and onsets[1] > onsets[2] > 0.5755


def test_a_narrow_band_of_instability_below_the_start_is_found():
    """Just above the level where the motor limit's stable cycle appears, friction's threshold
    sits a few % below it (0.097 and 0.103 rad at 0.655, the band appearing near 0.650): a
    band narrower than the scan's step (a factor 1.5 from 1e-5 to 0.2 rad on 24 values), found
    by refining the scan's maximum. Truth: the cycles of a fine scan (300 amplitudes, a factor
    1.005)."""
    loop = LoopModel(stiffness_nm_rad=17.0)
    device = dfm.DeviceNonlinearities(0.01, 0.129 * 13.3, 1.153e-4)
    fine = np.geomspace(0.05, 0.2, 300)
    for level in (0.645, 0.649, 0.652, 0.655, 0.68):
        limb = loop.limb("wrist", level)
        cycles = dfm.device_cycles(loop, limb, device, amplitudes_rad=fine)
        band = [c["amplitude_rad"] for c in cycles]
        assert (len(band) == 2) is (level > 0.65), (level, band)
        if band and level < 0.66:         # narrower than half the scan's step
            assert band[1] / band[0] < 1.5 ** 0.5
        assert dfm.start_oscillates(loop, limb, 0.2, device) is bool(band), level
