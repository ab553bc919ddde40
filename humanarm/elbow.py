"""The seed's bi-muscle elbow as a typed preset, compiled from ``models/human_elbow``.

The MJCF file carries Table 1's values; :func:`elbow_model` loads it with ``mujoco.MjSpec``,
writes a preset's values over it and compiles, so every number a run used is in the compiled
model its callbacks read. Joint equation (seed, Figure 2)::

    J th'' = T_applied - KP th - BP th' + r (F_flex - F_ext)
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import mujoco

from humanarm.catalog import MUSCLES, mj_integrator
from humanarm.muscle import HillMuscle, fit_keyframes, write_muscle
from humanarm.paths import model_path

__all__ = ["ElbowPreset", "elbow_spec", "elbow_model", "check_elbow_file"]

# Centre of mass of the forearm and hand from the elbow (Gossett 1994, Table 1 column 1).
_COM_M = 0.177
_MASS_KG = 1.77


@dataclass(frozen=True)
class ElbowPreset:
    """Table 1 ("This simulation") of the seed; SI units.

    ``inertia_kg_m2`` is the forearm-and-hand inertia about the elbow; the model keeps the
    mass (1.77 kg) and centre of mass (0.177 m) of Gossett 1994 and sets the inertia about the
    centre of mass to make the total equal it.
    """

    inertia_kg_m2: float = 0.07
    stiffness_nm_rad: float = 1.0
    damping_nms_rad: float = 0.3
    moment_arm_m: float = 0.059
    muscle: HillMuscle = field(default_factory=HillMuscle)

    def __post_init__(self):
        if not self.inertia_kg_m2 > _MASS_KG * _COM_M**2:
            raise ValueError(
                f"inertia_kg_m2={self.inertia_kg_m2!r}: must exceed m l^2 = "
                f"{_MASS_KG * _COM_M**2:.5f} kg m^2 (mass 1.77 kg at 0.177 m)")
        for name in ("stiffness_nm_rad", "damping_nms_rad"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name}={getattr(self, name)!r}: must be >= 0")
        if not self.moment_arm_m > 0:
            raise ValueError(f"moment_arm_m={self.moment_arm_m!r}: must be > 0")

    def with_muscle(self, **changes) -> ElbowPreset:
        return replace(self, muscle=replace(self.muscle, **changes))

    def as_dict(self) -> dict:
        return asdict(self)


def check_elbow_file(path: str | Path) -> mujoco.MjSpec:
    """Load an elbow MJCF and check it has what the preset writes into; one-line errors.

    Raises
    ------
    ValueError
        Naming the file and what is missing or malformed.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"model_file={path}: no such file")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "unreadable"
        raise ValueError(f"model_file={path}: not a valid MJCF file ({first})") from None
    missing = ["joint 'elbow'"] if spec.joint("elbow") is None else []
    missing += ["body 'forearm'"] if spec.body("forearm") is None else []
    missing += [f"actuator '{n}'" for n in ("applied_torque", *MUSCLES)
                if spec.actuator(n) is None]
    if missing:
        raise ValueError(f"model_file={path}: the elbow needs {', '.join(missing)}")
    joint = spec.joint("elbow")
    if joint.type != mujoco.mjtJoint.mjJNT_HINGE:
        raise ValueError(f"model_file={path}: joint 'elbow' is a {joint.type.name[6:].lower()} "
                         "joint; the elbow needs a hinge (angles in rad, torques in N m)")
    return spec


def elbow_spec(preset: ElbowPreset | None = None, *, integrator: str = "rk4",
               timestep_s: float = 0.001, scene: bool = True,
               model_file: str | Path | None = None) -> mujoco.MjSpec:
    """The elbow's ``MjSpec`` with ``preset`` written over the MJCF's values.

    ``model_file`` replaces the packaged ``models/human_elbow`` MJCF by a user's own, which must
    name the same joint, body and actuators (checked by :func:`check_elbow_file`).
    """
    preset = preset or ElbowPreset()
    mj_integrator(integrator)  # an unknown name: one line naming the allowed ones
    if not timestep_s > 0:
        raise ValueError(f"timestep_s={timestep_s!r}: must be > 0")
    if preset.muscle.act_update == "exact" and integrator == "rk4":
        raise ValueError("act_update='exact' needs an integrator that advances act by one Euler "
                         "step (euler, implicit, implicitfast), not rk4")
    if model_file is not None:
        spec = check_elbow_file(model_file)
    else:
        spec = mujoco.MjSpec.from_file(str(model_path(
            "human_elbow", "scene.xml" if scene else "human_elbow.xml")))
    spec.option.integrator = mj_integrator(integrator)
    spec.option.timestep = timestep_s
    joint = spec.joint("elbow")
    joint.stiffness[0] = preset.stiffness_nm_rad
    joint.damping[0] = preset.damping_nms_rad
    forearm = spec.body("forearm")
    i_com = preset.inertia_kg_m2 - _MASS_KG * _COM_M**2
    forearm.inertia = [forearm.inertia[0], i_com, i_com]
    for name, sign in zip(MUSCLES, (1.0, -1.0), strict=True):
        write_muscle(spec, name, preset.muscle, sign * preset.moment_arm_m)
    fit_keyframes(spec)
    return spec


def elbow_model(preset: ElbowPreset | None = None, **kwargs) -> mujoco.MjModel:
    """Compiled elbow model; keyword arguments as :func:`elbow_spec`."""
    return elbow_spec(preset, **kwargs).compile()
