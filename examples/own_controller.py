"""Your own controller, in its own file, under test on the PHANToM from the command line.

Two controllers of the base joint ``q1``, written as a user would:

``FilteredPD``
    a PD with a first-order low-pass on the velocity, as a :class:`phantom.controllers.law.
    ControlLaw`: its law is plain Python that numba compiles into the servo's callback (no
    Python per servo tick), and its filter is the law's own state vector;
``PythonPD``
    the same PD without the filter as a plain Python object with ``reset()`` and
    ``__call__(t, x, v)``: it runs tick by tick in Python (:class:`phantom.servo.loop.ServoLoop`).

What a controller sees and returns on the PHANToM (``testbed run onset``, ``stability-map``):
``x`` is ``q1`` in rad from the operating point (the encoder is zeroed there, as the device's
incremental encoders are at calibration), ``v`` the servo's velocity estimate in rad/s; the
result is the base motor's torque command in N m, which the capstan's gear of 13.3 multiplies
at ``q1``. So ``stiffness=1.278`` renders ``13.3 x 1.278 = 17`` N m/rad at the joint, the
built-in spring's default. Run from the repository's folder (the module is found from the
working folder)::

    testbed run onset --set controller=examples.own_controller:FilteredPD \\
        --set controller.stiffness=1.278 --set controller.cutoff_hz=200

    python examples/own_controller.py      # the laws' slopes, as the onset's theory sees them
"""

from __future__ import annotations

import math

from phantom.controllers.law import ControlLaw

__all__ = ["filtered_pd_law", "FilteredPD", "PythonPD"]


def filtered_pd_law(t, x, v, state, params):
    """``F = -(k x + b v_f)``, ``v_f = a v_f + (1 - a) v`` (``a = 0``: ``v_f = v``, no state);
    ``params = (k, b, a)``, ``state = (v_f,)``."""
    stiffness, damping, alpha = params[0], params[1], params[2]
    if alpha > 0.0:
        state[0] = alpha * state[0] + (1.0 - alpha) * v
        return -stiffness * x - damping * state[0]
    return -stiffness * x - damping * v


class FilteredPD(ControlLaw):
    """A PD on ``q1`` with its velocity low-passed at ``cutoff_hz`` (motor units).

    Parameters
    ----------
    stiffness : float
        ``k``, motor torque per joint angle (N m/rad at the motor command; ``13.3 k`` at q1).
    damping : float
        ``b``, motor torque per joint velocity (N m s/rad at the motor command).
    cutoff_hz : float, optional
        Cut-off of the velocity's first-order low-pass ``a = exp(-2 pi f_c T)``; none: the
        servo's estimate as it is.
    period_s : float
        The servo period ``T`` the filter is discretised for (the PHANToM's 1 kHz).
    """

    def __init__(self, stiffness: float, damping: float = 0.0, cutoff_hz: float | None = None,
                 period_s: float = 1e-3):
        if cutoff_hz is not None and not cutoff_hz > 0:
            raise ValueError(f"cutoff_hz={cutoff_hz!r}: must be > 0 (or none)")
        alpha = 0.0 if cutoff_hz is None else math.exp(-2.0 * math.pi * cutoff_hz * period_s)
        super().__init__(filtered_pd_law, params=(stiffness, damping, alpha),
                         initial_state=(0.0,))


class PythonPD:
    """``F = -(k x + b v)`` as any Python object: the interpreted route."""

    def __init__(self, stiffness: float, damping: float = 0.0):
        self.stiffness, self.damping = float(stiffness), float(damping)

    def reset(self) -> None:
        """Nothing to forget: the law has no state."""

    def __call__(self, t, x, v):
        return -self.stiffness * x - self.damping * v


if __name__ == "__main__":
    from phantom.controllers.law import linearise_controller

    gear = 13.3
    for name, controller in (("FilteredPD, no filter", FilteredPD(1.278, 0.002)),
                             ("FilteredPD, 200 Hz", FilteredPD(1.278, 0.002, cutoff_hz=200.0)),
                             ("PythonPD", PythonPD(1.278, 0.002))):
        lin = linearise_controller(controller)
        print(f"{name:<22} K_eff {-gear * lin.dforce_dx:8.4f} N m/rad  B_eff "
              f"{-gear * lin.dforce_dv:8.5f} N m s/rad  stateful {lin.stateful}")
