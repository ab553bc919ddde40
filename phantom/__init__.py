"""The device: PHANToM Premium 1.5 parameters, kinematics, encoders and its MuJoCo model.

- :mod:`phantom.params`: :class:`PhantomParams`, every published number with its source.
- :mod:`phantom.kinematics`: forward kinematics and analytic Jacobian (numpy).
- :mod:`phantom.encoder`: encoder resolution and quantisation of joint angles.
- :mod:`phantom.device`: the MJCF model (``models/phantom_premium_1_5``) loaded through
  ``mujoco.MjSpec`` with parameter overrides, and the pose helpers.
- :mod:`phantom.coupling`: one scene of the device and a splinted limb, through a pad.
- :mod:`phantom.laws`: the servo tick's laws (encoder quantisation, velocity estimate, delay
  line, saturation), written once for the Python and the compiled servo.
- :mod:`phantom.servo`: the sampled-data servo loop (encoder quantisation, velocity estimate,
  computation delay, saturation, zero-order hold) over a finer physics step.
- :mod:`phantom.compiled_servo`: the same servo as MuJoCo's compiled control callback.
- :mod:`phantom.control_law`: the controller-under-test interface (:class:`ControlLaw`,
  :func:`load_controller`).
- :mod:`phantom.controllers`: virtual spring-damper, unilateral virtual wall, and the
  Hannaford-Ryu passivity observer/controller around either, as control laws.
"""

from phantom.device import (
    joint_angles,
    phantom_model,
    phantom_spec,
    set_joint_angles,
    tip_position,
)
from phantom.encoder import counts_per_rad, encoder_counts, quantise
from phantom.kinematics import forward_kinematics, jacobian
from phantom.params import PUBLISHED_DEVICE_FIGURES, PhantomParams

__all__ = [
    "PhantomParams",
    "PUBLISHED_DEVICE_FIGURES",
    "forward_kinematics",
    "jacobian",
    "counts_per_rad",
    "encoder_counts",
    "quantise",
    "phantom_spec",
    "phantom_model",
    "joint_angles",
    "set_joint_angles",
    "tip_position",
]
