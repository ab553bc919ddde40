"""The seed map: integrators applied to the linearisation, against MuJoCo's own step and
analytic forms; the stiffness read against a time-domain simulation; statements at their edges;
bad input.

Independent references: MuJoCo's one-step Jacobian (centred differences of ``mj_step`` with
the callbacks), the RK4 stability polynomial applied to the eigenvalues, explicit Euler's
disc ``h < 2 / |lambda|`` for the fast real mode, and ``scipy.signal.lsim`` of the relaxed
elbow's second-order model.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from experiments.analysis.protocols import triangle_wave
from experiments.cli import main
from experiments.references.elbow_linear import elbow_jacobian
from experiments.seed_map.config import SeedMapConfig
from experiments.seed_map.run import (
    _statements,
    effective_stiffness,
    euler_limit,
    mujoco_transition,
    point_theory,
)
from experiments.seed_map.steps import euler_map, rk4_map, spectral_radius
from humanarm.elbow import ElbowPreset

SEED = ElbowPreset()
QUARTIC = ElbowPreset().with_muscle(tendon="quartic", tendon_k=128.0)


@pytest.mark.parametrize("preset", [SEED, QUARTIC], ids=["linear", "quartic"])
@pytest.mark.parametrize("integrator, h", [("euler", 0.01), ("rk4", 0.01), ("euler", 0.005)])
def test_maps_are_mujocos_own_step(preset, integrator, h):
    jac = elbow_jacobian(preset, 1.0)
    phi = (euler_map(jac, h, 0.07, 0.3) if integrator == "euler" else rk4_map(jac, h))
    mj = mujoco_transition(preset, 1.0, integrator, h)
    assert np.abs(mj - phi).max() < 1e-5 * np.abs(phi).max()
    assert spectral_radius(mj, h)[0] == pytest.approx(spectral_radius(phi, h)[0], rel=1e-5)


def test_rk4_map_is_the_stability_polynomial_of_the_eigenvalues():
    jac = elbow_jacobian(SEED, 1.0)
    h = 0.01
    z = h * np.linalg.eigvals(jac)
    r = 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24
    got = np.linalg.eigvals(rk4_map(jac, h))
    assert np.sort(np.abs(got)) == pytest.approx(np.sort(np.abs(r)), rel=1e-9)


def test_euler_limit_is_the_fast_real_mode_disc():
    """The seed's elbow at u = 1: fast real mode about -302 1/s, Euler's limit 2 / |lambda|
    (the map couples the mode with the semi-implicit joint: 0.2 % off the lone mode's disc)."""
    ev = np.linalg.eigvals(elbow_jacobian(SEED, 1.0))
    fast = ev[np.abs(ev.imag) < 1e-9].real.min()
    assert fast == pytest.approx(-302, rel=0.01)
    assert euler_limit(SEED, 1.0) == pytest.approx(2 / -fast, rel=5e-3)


def test_ramp_stiffness_matches_a_time_domain_simulation():
    """Relaxed elbow (muscles off): the Fourier reading equals the LS slope of an lsim run of
    1 / (J s^2 + BP s + KP) over the same window, after two periods."""
    jac = elbow_jacobian(SEED, 0.0)
    k = effective_stiffness(jac, 0.07, period_s=6.0, window_s=(2.0, 6.0))
    t = np.arange(0, 18.0, 1e-3)
    torque = -triangle_wave(t, 6.0)
    _, angle, _ = signal.lsim(signal.lti([1.0], [0.07, 0.3, 1.0]), torque, t)
    keep = (t >= 14.0) & (t < 18.0)
    slope = np.polyfit(angle[keep], torque[keep], 1)[0]
    assert k == pytest.approx(slope, rel=1e-3)
    assert k == pytest.approx(0.76, abs=0.01)


def test_unstable_linearisation_has_no_stiffness():
    jac = elbow_jacobian(QUARTIC, 1.0)
    assert np.isnan(effective_stiffness(jac, 0.07, period_s=6.0, window_s=(2.0, 6.0)))


def _point(config, f, k, c):
    return (point_theory(config, f, "linear", k, c), point_theory(config, f, "quartic", k, c))


def test_statements_at_the_seed_configuration():
    """5 kN, k = 128, 5 rad/s, Euler 10 ms: Fig 3's cycle yes; Fig 4's suppression no (the
    quartic physics grows); stiffening 13x at u = 0.5, not small; RK4 at 10 ms unclean."""
    config = SeedMapConfig()
    st = _statements(config, *_point(config, 5000.0, 128.0, 5.0))
    assert st["fig3_cycle"] and not st["fig4_suppressed"]
    assert not st["small_stiffening"] and not st["rk4_clean"]
    assert st["stiffening_linear"] == pytest.approx(13.4, rel=0.01)
    assert _statements(config, *_point(config, 5000.0, 32.0, 5.0))["fig4_suppressed"]


def test_small_stiffening_threshold_is_held_at_its_edge():
    lin, quart = _point(SeedMapConfig(), 200.0, 1e6, 20.0)
    ratio = _statements(SeedMapConfig(), lin, quart)["stiffening_linear"]
    assert _statements(SeedMapConfig(small_stiffening_max=ratio * 1.001), lin,
                       quart)["small_stiffening"]
    assert not _statements(SeedMapConfig(small_stiffening_max=ratio * 0.999), lin,
                           quart)["small_stiffening"]


def test_every_statement_holds_together_at_a_weak_muscle_and_faster_filter():
    config = SeedMapConfig()
    st = _statements(config, *_point(config, 200.0, 1e6, 20.0))
    assert all(st[s] for s in ("fig3_cycle", "fig4_suppressed", "small_stiffening",
                               "rk4_clean"))
    # and at the seed's own filter no strength gives Fig 3's cycle with a small stiffening
    lin = point_theory(config, 316.0, "linear", 1.0, 5.0)
    assert lin[1.0]["euler_rho"][config.timesteps_s.index(0.01)] <= 1


@pytest.mark.parametrize("args, fragment", [
    (["--set", "samples=5000:128"], "samples=5000:128: must be F_max:k:cutoff"),
    (["--set", "samples=a:b:c"], "samples=a:b:c: must be F_max:k:cutoff"),
    (["--set", "seed_timestep_s=0.003"], "seed_timestep_s=0.003: must be one of timesteps_s"),
    (["--set", "strengths_n=-1"], "strengths_n=-1"),
])
def test_bad_input_is_one_line(tmp_path, capsys, args, fragment):
    out = tmp_path / "run"
    assert main(["run", "seed-map", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and fragment in err, err
    assert not out.exists()
