"""The 1-DOF device of ``models/device_1dof`` with every parameter set: the scene of the
virtual-wall experiment, where the sampled-data theory is exact."""

from __future__ import annotations

import mujoco

from experiments.analysis.catalog import COUPLINGS
from humanarm.catalog import mj_integrator
from humanarm.paths import model_path

__all__ = ["MODEL_NAME", "device_1dof_spec", "device_1dof_model"]

MODEL_NAME = "device_1dof"


def device_1dof_spec(*, device_mass_kg: float = 0.1, device_damping_ns_m: float = 0.5,
                     friction_n: float = 0.0, force_limit_n: float = 10.0,
                     coupling: str = "pad", limb_mass_kg: float = 0.1,
                     limb_stiffness_n_m: float = 1000.0, limb_damping_ns_m: float = 5.0,
                     pad_stiffness_n_m: float = 2000.0, pad_damping_ns_m: float = 0.5,
                     push_n: float = 1.0, timestep_s: float = 2e-4, integrator: str = "rk4",
                     scene: bool = False) -> mujoco.MjSpec:
    """``models/device_1dof`` as an :class:`mujoco.MjSpec` with every parameter set.

    ``coupling="pad"`` keeps the file's structure (limb on the ``pad`` slide joint, the limb's
    own spring-damper on the fixed tendon ``limb``); ``"rigid"`` removes the ``pad`` joint,
    so the limb body moves with the device and the tendon ``limb`` is the device joint itself;
    ``"none"`` removes the limb, and the push acts on the device.

    Examples
    --------
    >>> model = device_1dof_spec(coupling="none", device_mass_kg=0.2).compile()
    >>> model.nq, float(model.body("device").mass[0])
    (1, 0.2)
    """
    if coupling not in COUPLINGS:
        raise ValueError(f"coupling={coupling!r}: must be one of {', '.join(COUPLINGS)}")
    name = "scene.xml" if scene else f"{MODEL_NAME}.xml"
    spec = mujoco.MjSpec.from_file(str(model_path(MODEL_NAME, name)))
    spec.option.timestep = timestep_s
    spec.option.integrator = mj_integrator(integrator)
    spec.body("device").mass = device_mass_kg
    joint = spec.joint("device")
    joint.damping = [device_damping_ns_m, 0.0, 0.0]
    joint.frictionloss = friction_n
    spec.actuator("motor").ctrlrange = [-force_limit_n, force_limit_n]
    push = spec.actuator("push")
    push.biasprm = [push_n] + [0.0] * (len(push.biasprm) - 1)
    if coupling == "none":
        spec.delete(spec.tendon("limb"))
        spec.delete(spec.body("limb"))
        push.trntype = mujoco.mjtTrn.mjTRN_JOINT
        push.target = "device"
        for key in spec.keys:
            key.qpos = list(key.qpos)[:1]
        return spec
    spec.body("limb").mass = limb_mass_kg
    if coupling == "rigid":
        spec.delete(spec.tendon("limb"))
        spec.delete(spec.joint("pad"))
        tendon = spec.add_tendon(name="limb")
        tendon.wrap_joint("device", 1.0)
        for key in spec.keys:
            key.qpos = list(key.qpos)[:1]
    else:
        pad = spec.joint("pad")
        pad.stiffness = [pad_stiffness_n_m, 0.0, 0.0]
        pad.damping = [pad_damping_ns_m, 0.0, 0.0]
        tendon = spec.tendon("limb")
    tendon.stiffness = [limb_stiffness_n_m, 0.0, 0.0]
    tendon.damping = [limb_damping_ns_m, 0.0, 0.0]
    tendon.springlength = [0.0, 0.0]
    return spec


def device_1dof_model(**kwargs) -> mujoco.MjModel:
    """Compiled :func:`device_1dof_spec`."""
    return device_1dof_spec(**kwargs).compile()
