"""The device itself: its published parameters, kinematics, the closed-form model of the
published equations, and its MJCF model.

- :mod:`phantom.device.params`: :class:`PhantomParams`, every published number with its source.
- :mod:`phantom.device.kinematics`: forward kinematics and analytic Jacobian (numpy).
- :mod:`phantom.device.cavusoglu`: the closed-form dynamics of Cavusoglu, Feygin and Tendick 2002
(numpy).
- :mod:`phantom.device.mjcf`: the MJCF model (``models/phantom_premium_1_5``) loaded through
``mujoco.MjSpec``
  with parameter overrides, and the pose helpers.

Import a name from the module that defines it.
"""
