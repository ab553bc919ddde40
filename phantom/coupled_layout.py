"""The coupled scene's names, and a model built with them read back by name.

:func:`phantom.coupling.coupled_spec` names the parts it adds (the pad body, its slides and
site, the weld, the limb's prefix and contact, the ``home`` keyframe, a text recording the
limb); this module holds those names, so that the builder and every reader share them, and
reads a compiled coupled model: :class:`CoupledLayout` (indices of its parts),
:func:`reset_coupled` (the ``home`` keyframe), :func:`pad_deflection` and
:func:`coupling_residuals` (how far its constraints are open), which :mod:`phantom.coupling` uses.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from humanarm.catalog import MUSCLES
from phantom.catalog import STUDIED_JOINTS
from phantom.device import mjcf as device

__all__ = [
    "LIMB_PREFIX",
    "CONTACT_SITE",
    "APPLIED_TORQUE",
    "PAD_BODY",
    "PAD_SITE",
    "PAD_JOINTS",
    "PAD_WELD",
    "HOME_KEY",
    "LIMB_TEXT",
    "CoupledLayout",
    "reset_coupled",
    "pad_deflection",
    "coupling_residuals",
]

LIMB_PREFIX = "limb/"
CONTACT_SITE = "contact"
APPLIED_TORQUE = "applied_torque"
PAD_BODY = "pad"
PAD_SITE = "pad"
PAD_JOINTS = ("pad_x", "pad_y", "pad_z")
PAD_WELD = "pad_weld"
HOME_KEY = "home"
LIMB_TEXT = "testbed_limb"
"""Name of the model's text element holding the limb's name (:meth:`CoupledLayout.from_model`)."""


def _text(model: mujoco.MjModel, name: str) -> str:
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, name)
    if i < 0:
        raise ValueError(f"model has no text {name!r}: not built by phantom.coupling")
    adr, size = int(model.text_adr[i]), int(model.text_size[i])
    raw = model.text_data[adr:adr + size]
    raw = bytes(raw) if not isinstance(raw, bytes | str) else raw
    return (raw.decode() if isinstance(raw, bytes) else raw).rstrip("\x00")


@dataclass(frozen=True)
class CoupledLayout:
    """Indices of a coupled model's parts (named accessors instead of magic numbers).

    Build with :meth:`from_model`. ``*_qpos`` index ``qpos``, ``*_dof`` index ``qvel``/``qacc``,
    ``*_actuator`` index ``ctrl``; site and equality fields are ids.
    """

    limb: str
    yaw_qpos: int
    yaw_dof: int
    yaw_actuator: int
    yaw_gear: float
    limb_joint: str
    limb_qpos: int
    limb_dof: int
    muscle_actuators: tuple[int, ...]
    applied_torque_actuator: int
    pad_dofs: tuple[int, ...]
    thimble_site: int
    pad_site: int
    contact_site: int
    pad_weld: int
    parallelogram: int

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> CoupledLayout:
        """The layout of a model built by :func:`coupled_spec`."""
        limb = _text(model, LIMB_TEXT)
        yaw = model.joint(device.MOTOR_JOINTS[0])
        joint = model.joint(LIMB_PREFIX + STUDIED_JOINTS[limb])
        act_yaw = model.actuator(device.MOTOR_JOINTS[0])
        pad = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, PAD_BODY)
        pad_dofs = () if pad < 0 else tuple(
            int(model.joint(n).dofadr[0]) for n in PAD_JOINTS)
        return cls(
            limb=limb, yaw_qpos=int(yaw.qposadr[0]), yaw_dof=int(yaw.dofadr[0]),
            yaw_actuator=int(act_yaw.id), yaw_gear=float(act_yaw.gear[0]),
            limb_joint=joint.name, limb_qpos=int(joint.qposadr[0]),
            limb_dof=int(joint.dofadr[0]),
            muscle_actuators=tuple(int(model.actuator(LIMB_PREFIX + n).id) for n in MUSCLES),
            applied_torque_actuator=int(model.actuator(LIMB_PREFIX + APPLIED_TORQUE).id),
            pad_dofs=pad_dofs,
            thimble_site=int(model.site(device.TIP_SITE).id),
            pad_site=int(model.site(PAD_SITE).id),
            contact_site=int(model.site(LIMB_PREFIX + CONTACT_SITE).id),
            pad_weld=int(model.equality(PAD_WELD).id),
            parallelogram=int(model.equality("parallelogram").id),
        )

    @property
    def rigid(self) -> bool:
        """Whether the coupling is the weld alone (no pad springs)."""
        return not self.pad_dofs


def reset_coupled(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Reset ``data`` to the ``home`` keyframe (chains closed, contact on thimble) and forward."""
    mujoco.mj_resetDataKeyframe(model, data, model.key(HOME_KEY).id)
    mujoco.mj_forward(model, data)


def pad_deflection(model: mujoco.MjModel, data: mujoco.MjData,
                   layout: CoupledLayout | None = None) -> NDArray[np.float64]:
    """Contact-site minus thimble-site position (m, world frame); current after kinematics."""
    layout = layout or CoupledLayout.from_model(model)
    return data.site_xpos[layout.contact_site] - data.site_xpos[layout.thimble_site]


def coupling_residuals(model: mujoco.MjModel, data: mujoco.MjData,
                       layout: CoupledLayout | None = None) -> dict[str, float]:
    """How far the coupled scene's constraints are open, and the pad's deflection.

    Returns
    -------
    dict
        ``weld_position_m``: distance between sites ``pad`` and the limb's ``contact``;
        ``weld_angle_rad``: angle between their frames; ``parallelogram_m``: distance between
        the device's ``rod_end`` and ``rod_pin`` (the open parallelogram); ``pad_deflection_m``:
        distance between thimble and contact (the pad's stretch; equal to the weld's opening
        when rigid).
    """
    layout = layout or CoupledLayout.from_model(model)
    pad, contact = layout.pad_site, layout.contact_site
    rel = data.site_xmat[pad].reshape(3, 3).T @ data.site_xmat[contact].reshape(3, 3)
    cos = np.clip((np.trace(rel) - 1.0) / 2.0, -1.0, 1.0)
    rod_end, rod_pin = model.site("rod_end").id, model.site("rod_pin").id
    return {
        "weld_position_m": float(np.linalg.norm(data.site_xpos[pad] - data.site_xpos[contact])),
        "weld_angle_rad": float(np.arccos(cos)),
        "parallelogram_m": float(np.linalg.norm(data.site_xpos[rod_end]
                                                - data.site_xpos[rod_pin])),
        "pad_deflection_m": float(np.linalg.norm(pad_deflection(model, data, layout))),
    }
