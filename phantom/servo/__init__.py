"""The servo's tick (encoders, velocity estimate, computation delay, saturation, zero-order hold),
in Python and compiled.

- :mod:`phantom.servo.encoder`: encoder resolution and quantisation of joint angles.
- :mod:`phantom.servo.laws`: the tick's laws, written once for the Python and the compiled servo.
- :mod:`phantom.servo.discrete`: the tick on numbers, no MuJoCo.
- :mod:`phantom.servo.loop`: the sampled-data servo loop (the tick, then a zero-order hold) over a
MuJoCo model.
- :mod:`phantom.servo.compiled`: the same servo as MuJoCo's compiled control callback.

Import a name from the module that defines it.
"""
