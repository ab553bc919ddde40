"""Load the PHANToM Premium 1.5 MJCF model, with parameter overrides, and read its pose.

The model (``models/phantom_premium_1_5``) is a closed chain: the forearm hangs from the upper arm
on the passive ``elbow_hinge`` and is driven through the rod ``c`` by the drive link ``df``, whose
hinge ``elbow`` is q3 measured from the base; the equality constraint ``parallelogram`` closes the
loop. Its generalised coordinates are therefore more than the device's three angles; the helpers
here translate between the two.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from humanarm.paths import model_path

__all__ = [
    "MODEL_NAME",
    "MOTOR_JOINTS",
    "PASSIVE_JOINTS",
    "GIMBAL_JOINTS",
    "TIP_SITE",
    "ORIGIN_SITE",
    "phantom_spec",
    "phantom_model",
    "joint_angles",
    "set_joint_angles",
    "tip_position",
]

MODEL_NAME = "phantom_premium_1_5"
MOTOR_JOINTS = ("yaw", "shoulder", "elbow")
"""Joints of q1, q2, q3 (q3 is the drive link ``df``, measured from the base); the actuators
share these names."""
PASSIVE_JOINTS = ("elbow_hinge", "rod_hinge")
"""Parallelogram pins: ``elbow_hinge = q3 - q2`` (forearm on upper arm), ``rod_hinge = q2 - q3``
(rod ``c`` on drive link ``df``)."""
GIMBAL_JOINTS = ("gimbal_roll", "gimbal_pitch", "gimbal_yaw")
TIP_SITE = "thimble"
ORIGIN_SITE = "origin"


def _per_joint(value: float | Sequence[float], name: str) -> tuple[float, float, float]:
    values = np.broadcast_to(np.asarray(value, dtype=float), (3,))
    if np.any(values < 0) or not np.all(np.isfinite(values)):
        raise ValueError(f"{name} must be finite and non-negative, got {value!r}")
    return tuple(float(v) for v in values)


def phantom_spec(
    *,
    scene: bool = True,
    damping_nms_per_rad: float | Sequence[float] | None = None,
    friction_nm: float | Sequence[float] | None = None,
    armature_kgm2: float | Sequence[float] | None = None,
) -> mujoco.MjSpec:
    """The PHANToM MJCF as an editable :class:`mujoco.MjSpec`, with joint overrides applied.

    Parameters
    ----------
    scene
        Load ``scene.xml`` (floor and light) rather than the bare device file, which is the one to
        ``MjSpec.attach`` into a coupled scene.
    damping_nms_per_rad, friction_nm, armature_kgm2
        Viscous damping, Coulomb friction (``frictionloss``) and reflected rotor inertia
        (``armature``) of the three motor joints (yaw, shoulder, elbow): one value for all three
        or one per joint. ``None`` keeps the model's value.

    Raises
    ------
    ValueError
        On a negative or non-finite override.
    TypeError
        On an unknown keyword.
    """
    spec = mujoco.MjSpec.from_file(
        str(model_path(MODEL_NAME, "scene.xml" if scene else f"{MODEL_NAME}.xml"))
    )
    overrides = {
        "damping": damping_nms_per_rad,
        "frictionloss": friction_nm,
        "armature": armature_kgm2,
    }
    for attribute, value in overrides.items():
        if value is None:
            continue
        for joint_name, v in zip(MOTOR_JOINTS, _per_joint(value, attribute), strict=True):
            joint = spec.joint(joint_name)
            if attribute == "damping":
                coefficients = np.array(joint.damping, dtype=float)
                coefficients[0] = v
                joint.damping = coefficients
            else:
                setattr(joint, attribute, v)
    return spec


def phantom_model(
    *,
    scene: bool = True,
    damping_nms_per_rad: float | Sequence[float] | None = None,
    friction_nm: float | Sequence[float] | None = None,
    armature_kgm2: float | Sequence[float] | None = None,
) -> mujoco.MjModel:
    """Compiled PHANToM model; see :func:`phantom_spec` for the parameters.

    Examples
    --------
    >>> model = phantom_model(damping_nms_per_rad=0.001)
    >>> float(model.joint("shoulder").damping[0])
    0.001
    """
    return phantom_spec(
        scene=scene,
        damping_nms_per_rad=damping_nms_per_rad,
        friction_nm=friction_nm,
        armature_kgm2=armature_kgm2,
    ).compile()


def joint_angles(model: mujoco.MjModel, data: mujoco.MjData, prefix: str = "") -> NDArray:
    """Device joint angles ``(q1, q2, q3)`` (rad) from the three motor joints."""
    return np.array([data.qpos[model.joint(prefix + name).qposadr[0]] for name in MOTOR_JOINTS])


def set_joint_angles(
    model: mujoco.MjModel, data: mujoco.MjData, q: ArrayLike, prefix: str = ""
) -> None:
    """Put the device at joint angles ``q = (q1, q2, q3)``, closing the parallelogram exactly.

    Writes ``qpos`` of the motor joints and of the passive pins (``q3 - q2`` and ``q2 - q3``);
    the gimbal is left as it is. Call ``mujoco.mj_forward`` (or ``mj_kinematics``) afterwards.
    """
    q1, q2, q3 = np.asarray(q, dtype=float)
    values = dict(zip(MOTOR_JOINTS, (q1, q2, q3), strict=True))
    values.update({"elbow_hinge": q3 - q2, "rod_hinge": q2 - q3})
    for name, value in values.items():
        data.qpos[model.joint(prefix + name).qposadr[0]] = value


def tip_position(
    model: mujoco.MjModel, data: mujoco.MjData, prefix: str = ""
) -> NDArray[np.float64]:
    """Finger-pad point (site ``thimble``) in the device frame (site ``origin``, at the shoulder).

    Uses ``data.site_xpos`` / ``site_xmat``, so it is current after ``mj_kinematics``. The result
    is the quantity :func:`phantom.device.kinematics.forward_kinematics` predicts.
    """
    tip = data.site(prefix + TIP_SITE)
    origin = data.site(prefix + ORIGIN_SITE)
    rotation = origin.xmat.reshape(3, 3)
    return rotation.T @ (tip.xpos - origin.xpos)
