"""The device: PHANToM Premium 1.5 parameters, kinematics, encoders and its MuJoCo model.

- :mod:`phantom.device.params`: :class:`PhantomParams`, every published number with its source.
- :mod:`phantom.device.kinematics`: forward kinematics and analytic Jacobian (numpy).
- :mod:`phantom.servo.encoder`: encoder resolution and quantisation of joint angles.
- :mod:`phantom.device.mjcf`: the MJCF model (``models/phantom_premium_1_5``) loaded through
  ``mujoco.MjSpec`` with parameter overrides, and the pose helpers.
- :mod:`phantom.coupling`: one scene of the device and a splinted limb, through a pad.
- :mod:`phantom.coupled_layout`: the coupled scene's names, and a compiled scene read back
  by them (indices, the home keyframe, constraint residuals).
- :mod:`phantom.servo.laws`: the servo tick's laws (encoder quantisation, velocity estimate, delay
  line, saturation), written once for the Python and the compiled servo.
- :mod:`phantom.servo.discrete`: the servo's tick on numbers (encoder quantisation, velocity
  estimate, computation delay, saturation), no MuJoCo.
- :mod:`phantom.servo.loop`: the sampled-data servo loop (that tick, then a zero-order hold) over a
  finer physics step of a MuJoCo model.
- :mod:`phantom.servo.compiled`: the same servo as MuJoCo's compiled control callback.
- :mod:`phantom.controllers.law`: the controller-under-test interface (:class:`ControlLaw`,
  :func:`load_controller`).
- :mod:`phantom.controllers.builtin`: virtual spring-damper, unilateral virtual wall, and the
  Hannaford-Ryu passivity observer/controller around either, as control laws.
- :mod:`phantom.remedies.identification`: the in-situ estimate of the held joint's inertia, damping
  and stiffness inside the servo, and the sampled boundary of the estimated plant.
- :mod:`phantom.remedies.arx_online`: the same for a discrete ARX model, and a wall scheduled on
its loop.
- :mod:`phantom.remedies.arx_resample`: the ARX model at the servo period from one fitted at a
  coarser period (zero-order hold, the principal matrix root).
- :mod:`phantom.remedies.adaptive`: the adaptive-compliance strategies (estimator, scheduled wall,
tank
  wall) as control laws.
- :mod:`phantom.catalog`: what a config names without MuJoCo (the limbs a scene couples, the
  pad's defaults, the servo's step rule).

The names below are imported from their modules on first use, so that importing one light
module (:mod:`phantom.catalog`) does not load MuJoCo.
"""

import importlib

_HOMES = {"PhantomParams": "device.params", "PUBLISHED_DEVICE_FIGURES": "device.params",
          "forward_kinematics": "device.kinematics", "jacobian": "device.kinematics",
          "counts_per_rad": "servo.encoder", "encoder_counts": "servo.encoder",
          "quantise": "servo.encoder", "phantom_spec": "device.mjcf",
          "phantom_model": "device.mjcf", "joint_angles": "device.mjcf",
          "set_joint_angles": "device.mjcf", "tip_position": "device.mjcf"}

__all__ = list(_HOMES)


def __getattr__(name: str):
    if name in _HOMES:
        return getattr(importlib.import_module(f"{__name__}.{_HOMES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_HOMES])
