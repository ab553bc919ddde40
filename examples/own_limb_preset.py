"""Your own limb preset through an experiment: the onset of a stronger wrist, from Python.

A preset is a typed set of numbers (``humanarm.limbs.LimbPreset``); the coupled scene takes it
(``phantom.coupling.coupled_model(limb, limb_preset=...)``) and the onset experiment's steps
take a model (``experiments.scenes.phantom_loop_theory.theory_at``, ``simulate_level``). Here the
default
wrist is compared with a larger person's: hand inertia 0.0045 kg m^2 instead of 0.0034, both muscle
groups 1.5 times stronger (tendons scaled with them, so they stretch as much at full force).
At each co-contraction level the script prints the linearised sampled loop's spectral radius
(> 1: unstable) and, at a few levels, the closed-loop simulation's verdict::

    python examples/own_limb_preset.py                   # 3 s runs, as the onset experiment
    python examples/own_limb_preset.py --duration-s 0.6 --levels 0.2 0.9
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from experiments.onset import run as onset
from humanarm.limbs import wrist_preset
from phantom import coupling


def stronger_wrist(factor: float = 1.5, inertia_kg_m2: float = 0.0045):
    """The default wrist with heavier hand and muscles ``factor`` times stronger."""
    base = wrist_preset()

    def scaled(muscle):
        return dataclasses.replace(muscle, max_force_n=factor * muscle.max_force_n,
                                   tendon_k=factor * muscle.tendon_k)

    return dataclasses.replace(base, inertia_kg_m2=inertia_kg_m2, flexor=scaled(base.flexor),
                               extensor=scaled(base.extensor))


def model_of(config: onset.OnsetConfig, preset):
    """The onset experiment's scene with ``preset`` as the limb."""
    return coupling.coupled_model(
        config.limb, limb_preset=preset, pad_stiffness_n_m=config.pad_stiffness_n_m,
        pad_damping_ns_m=config.pad_damping_ns_m, pad_mass_kg=config.pad_mass_kg,
        integrator=config.integrator, timestep_s=config.timestep_s,
        device_friction_nm=config.friction_nm)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration-s", type=float, default=3.0,
                        help="length of each closed-loop run (s)")
    parser.add_argument("--levels", type=float, nargs="+", default=[0.0, 0.25, 0.5, 0.75, 1.0],
                        help="co-contraction levels")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    config = onset.OnsetConfig(duration_s=args.duration_s,
                               verdict_settle_s=min(1.0, args.duration_s / 3))
    presets = {"default wrist": wrist_preset(), "stronger wrist": stronger_wrist()}
    print(f"onset set-up: {config.limb}, K = {config.stiffness_nm_rad:g} N m/rad, pad "
          f"{config.pad_stiffness_n_m:g} N/m, d = {config.delay_samples}")
    print(f"{'preset':<16}{'level':>6}{'spectral radius':>17}{'simulation':>14}{'freq Hz':>9}")
    for name, preset in presets.items():
        model = model_of(config, preset)
        for level in args.levels:
            point = onset.operating_point(config, model, level)
            rho, _ = onset.spectral_radius(config, model, point)
            run = onset.simulate_level(config, model, level, point)
            print(f"{name:<16}{level:>6.2f}{rho:>17.4f}{run['status']:>14}"
                  f"{run['frequency_hz']:>9.1f}")
    print(f"({time.perf_counter() - start:.1f} s)")


if __name__ == "__main__":
    main()
