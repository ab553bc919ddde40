"""Any splinted limb's equations, read from its compiled model: scipy reference, equilibrium,
linearisation.

The state is ``y = [th, w, act...]`` with ``act`` in MuJoCo's order (each muscle's layout from
:func:`humanarm.muscle.muscle_act_layout`). The joint equation is written out here from the
model's numbers, not from MuJoCo's dynamics::

    J w' = T - KP (th - th_ref) - BP w + sum_i r_i F_i + T_g(th)

``J`` is the moving body's inertia about the hinge (its inertia tensor and centre of mass,
parallel-axis theorem, plus armature), ``KP``, ``th_ref``, ``BP`` the joint's stiffness,
spring reference and damping, ``r_i`` each muscle's gear, and ``T_g`` gravity's torque about
the hinge axis computed from the body's pose at ``th`` (quaternion algebra on ``body_pos``,
``body_quat``, ``jnt_pos``, ``jnt_axis``). Each muscle's act states follow
:func:`humanarm.muscle.muscle_act_dot_state` with ``L_mt = -r_i th``, ``L_mt' = -r_i w``, and
its force is :func:`humanarm.muscle.muscle_force_state`. Joint limits are not modelled: the
reference holds inside the joint's range.

This is the independent check of MuJoCo's integration, transmission, gravity and callback
plumbing for every limb and mechanism (``tests/humanarm/test_limbs.py``); the muscle law itself is
checked against equations written out in the tests.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np
from scipy.optimize import fsolve

from experiments.references.elbow import solve_piecewise
from humanarm.catalog import LIMBS
from humanarm.limbs import limb_ids
from humanarm.muscle import is_testbed_muscle, muscle_act_layout
from humanarm.muscle_law import act_layout, muscle_act_dot_state, muscle_force_state
from humanarm.tendon import tendon_stretch_scalar

__all__ = ["LimbEquations", "limb_equations", "limb_reference", "frequency_response",
           "fit_impedance"]


def _quat_rotate(q, v):
    res = np.zeros(3)
    mujoco.mju_rotVecQuat(res, np.asarray(v, float), np.asarray(q, float))
    return res


def _quat_mul(a, b):
    res = np.zeros(4)
    mujoco.mju_mulQuat(res, np.asarray(a, float), np.asarray(b, float))
    return res


def _axis_angle_quat(axis, angle):
    res = np.zeros(4)
    mujoco.mju_axisAngle2Quat(res, np.asarray(axis, float), float(angle))
    return res


class LimbEquations:
    """The ODE of a one-hinge limb model (module docstring); ``rhs(t, y, u, torque)``.

    Parameters
    ----------
    model : mujoco.MjModel
        A compiled limb model (one hinge, muscles and the ``applied_torque`` motor).
    limb : str
        Its name in :data:`humanarm.limbs.LIMBS`.
    """

    def __init__(self, model: mujoco.MjModel, limb: str):
        if model.njnt != 1 or model.jnt_type[0] != mujoco.mjtJoint.mjJNT_HINGE:
            raise ValueError("a limb model has exactly one hinge")
        info = LIMBS[limb]
        ids = limb_ids(model, limb)
        self.limb, self.model = limb, model
        j = ids["joint"]
        body = int(model.jnt_bodyid[j])
        self.muscles = list(info.muscles)
        self.muscle_ids = [ids[m] for m in self.muscles]
        for i in self.muscle_ids:
            if not is_testbed_muscle(model, i):
                raise ValueError(f"actuator {i} is not a testbed muscle")
        self.torque_gear = float(model.actuator_gear[ids["torque"], 0])
        self.kp = float(model.jnt_stiffness[j])
        self.th_ref = float(model.qpos_spring[model.jnt_qposadr[j]])
        self.bp = float(model.dof_damping[ids["dof"]])
        # inertia about the hinge axis, in the body frame
        axis = np.asarray(model.jnt_axis[j], float)
        anchor = np.asarray(model.jnt_pos[j], float)
        com = np.asarray(model.body_ipos[body], float)
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, np.asarray(model.body_iquat[body], float))
        rot = rot.reshape(3, 3)
        i_body = rot @ np.diag(model.body_inertia[body]) @ rot.T
        mass = float(model.body_mass[body])
        c = com - anchor
        i_hinge = i_body + mass * (c @ c * np.eye(3) - np.outer(c, c))
        self.inertia = float(axis @ i_hinge @ axis) + float(model.dof_armature[ids["dof"]])
        # world pose of the body frame at th = 0 (the parents are fixed)
        pos, quat = np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
        chain = []
        b = body
        while b != 0:
            chain.append(b)
            b = int(model.body_parentid[b])
        for b in reversed(chain):
            pos = pos + _quat_rotate(quat, model.body_pos[b])
            quat = _quat_mul(quat, model.body_quat[b])
        self._pose = (pos, quat)
        self._axis, self._anchor, self._com, self._mass = axis, anchor, com, mass
        self.gravity = np.asarray(model.opt.gravity, float).copy()
        self.axis_world = _quat_rotate(quat, axis)
        self.gears = [float(model.actuator_gear[i, 0]) for i in self.muscle_ids]
        self.gainprm = [model.actuator_gainprm[i].tolist() for i in self.muscle_ids]
        self.dynprm = [model.actuator_dynprm[i].tolist() for i in self.muscle_ids]
        self.userprm = [model.actuator_user[i].tolist() if model.nuser_actuator >= 3
                        else [0.0, 0.0, 0.0] for i in self.muscle_ids]
        self.act_slices = []
        for m in self.muscles:
            idx = list(muscle_act_layout(model, m).values())
            self.act_slices.append(slice(2 + idx[0], 2 + idx[-1] + 1))
        self.nstate = 2 + model.na
        self.ctrl_limited = [bool(model.actuator_ctrllimited[i]) for i in self.muscle_ids]
        self.ctrl_range = [model.actuator_ctrlrange[i].tolist() for i in self.muscle_ids]

    def state_names(self) -> list[str]:
        names = ["angle", "angular_velocity"]
        for m, gp, dp in zip(self.muscles, self.gainprm, self.dynprm, strict=True):
            names += [f"{m}_{k}" for k in act_layout(gp, dp)]
        return names

    def gravity_torque(self, th: float) -> float:
        """Gravity's torque about the hinge (N m) at angle ``th``."""
        if not np.any(self.gravity):
            return 0.0
        pos, quat = self._pose
        q = _quat_mul(quat, _axis_angle_quat(self._axis, th))
        lever = _quat_rotate(q, self._com - self._anchor)
        return float(np.cross(lever, self._mass * self.gravity) @ self.axis_world)

    def excitations(self, ctrl) -> list[float]:
        """Muscle excitations as the callbacks see them: ctrlrange, then [0, 1]."""
        out = []
        for u, limited, (lo, hi) in zip(ctrl, self.ctrl_limited, self.ctrl_range, strict=True):
            u = float(u)
            if limited:
                u = min(max(u, lo), hi)
            out.append(min(max(u, 0.0), 1.0))
        return out

    def forces(self, y) -> list[float]:
        return [muscle_force_state(gp, dp, list(y[s]), -r * float(y[0]))
                for r, gp, dp, s in zip(self.gears, self.gainprm, self.dynprm, self.act_slices,
                                        strict=True)]

    def rhs(self, t, y, u, torque: float) -> np.ndarray:
        """``dy/dt`` with muscle excitations ``u`` (clamped) and applied ``torque`` (N m)."""
        th, w = float(y[0]), float(y[1])
        out = np.empty(self.nstate)
        tau = (self.torque_gear * torque - self.kp * (th - self.th_ref) - self.bp * w
               + self.gravity_torque(th))
        for r, gp, dp, up, s, ui in zip(self.gears, self.gainprm, self.dynprm, self.userprm,
                                        self.act_slices, u, strict=True):
            x = list(y[s])
            tau += r * muscle_force_state(gp, dp, x, -r * th)
            out[s] = muscle_act_dot_state(gp, dp, up, -r * th, -r * w, ui, x)
        out[0] = w
        out[1] = tau / self.inertia
        return out

    def isometric_state(self, ctrl, th: float = 0.0) -> np.ndarray:
        """The muscles' isometric state at angle ``th`` (at rest: ``w = 0``, no stretch
        beyond the SRS reference, reflex chain settled), for excitations ``ctrl``."""
        u = self.excitations(ctrl)
        y = np.zeros(self.nstate)
        y[0] = th
        for r, gp, dp, up, s, ui in zip(self.gears, self.gainprm, self.dynprm, self.userprm,
                                        self.act_slices, u, strict=True):
            lay = act_layout(gp, dp)
            g_gto = up[2] if dp[6] > 0 else 0.0
            l_mt = -r * th
            s_len = ui * up[0] * l_mt if dp[6] > 0 else 0.0
            a = min(max((ui + s_len) / (1.0 + g_gto), 0.0), 1.0)
            force = gp[0] * a
            l_ce = l_mt - tendon_stretch_scalar(force, int(dp[3]), dp[4])
            x = np.zeros(len(lay))
            for name, k in lay.items():
                if name == "activation":
                    x[k] = a
                elif name.startswith("reflex_"):
                    x[k] = s_len - g_gto * a
                else:
                    x[k] = l_ce
            y[s] = x
        return y

    def equilibrium(self, ctrl, torque: float = 0.0) -> np.ndarray:
        """Rest state for excitations ``ctrl`` and a constant ``torque`` (solved from the
        isometric state at the angle where the passive spring, gravity and the muscles'
        isometric torque balance)."""
        u = self.excitations(ctrl)

        def residual(z):
            th = float(z[0])
            y = self.isometric_state(ctrl, th)
            return [self.rhs(0.0, y, u, torque)[1]]

        th = 0.0
        if abs(residual([0.0])[0]) > 1e-12:
            th = float(fsolve(residual, [0.0], xtol=1e-14)[0])
        y = self.isometric_state(ctrl, th)
        # polish the whole state (the SRS reference and reflex chain settle with it)
        f = lambda z: self.rhs(0.0, z, u, torque)  # noqa: E731
        z, info, ok, _ = fsolve(f, y, xtol=1e-13, full_output=True)
        return z if ok == 1 and np.max(np.abs(f(z))) < 1e-9 else y

    def linearise(self, y0, ctrl, torque: float = 0.0, *, eps: float = 1e-7):
        """Central-difference Jacobian ``A = df/dy`` and input column ``b = df/dT`` at ``y0``.

        Activation's rate switches between ``1/tau_act`` and ``1/tau_deact`` at equilibrium;
        central differences take their mean, the describing function of small oscillations.
        """
        u = self.excitations(ctrl)
        a_mat = np.empty((self.nstate, self.nstate))
        for k in range(self.nstate):
            h = eps * max(1.0, abs(y0[k]))
            e = np.zeros(self.nstate)
            e[k] = h
            a_mat[:, k] = (self.rhs(0.0, y0 + e, u, torque)
                           - self.rhs(0.0, y0 - e, u, torque)) / (2 * h)
        b = (self.rhs(0.0, y0, u, torque + 1e-3) - self.rhs(0.0, y0, u, torque - 1e-3)) / 2e-3
        return a_mat, b


def limb_equations(model: mujoco.MjModel, limb: str) -> LimbEquations:
    """:class:`LimbEquations` of a compiled limb model."""
    return LimbEquations(model, limb)


def limb_reference(eqs: LimbEquations, y0, ctrl, torque: Callable[[float], float],
                   t_stop: float, *, breakpoints=(), rtol: float = 1e-10, atol: float = 1e-12,
                   method: str = "DOP853"):
    """Solve the limb's ODE from ``y0`` with constant excitations ``ctrl`` and ``torque(t)``.

    Integrated piece by piece between ``breakpoints`` (steps or corners of the torque).
    Returns ``state(time_s) -> (n, nstate)`` (dense output).
    """
    u = eqs.excitations(ctrl)
    edges = np.unique(np.concatenate([[0.0], np.asarray(breakpoints, float), [t_stop]]))
    return solve_piecewise(lambda t, z: eqs.rhs(t, z, u, float(torque(t))),
                           edges[(edges >= 0) & (edges <= t_stop)], y0, rtol=rtol, atol=atol,
                           method=method)


def frequency_response(a_mat, b, freqs_hz, output: int = 0) -> np.ndarray:
    """``H(j w) = e_output^T (j w I - A)^-1 b``: angle per unit torque (rad/N m)."""
    n = a_mat.shape[0]
    out = np.empty(len(freqs_hz), complex)
    for k, f in enumerate(freqs_hz):
        x = np.linalg.solve(2j * np.pi * f * np.eye(n) - a_mat, b)
        out[k] = x[output]
    return out


def fit_impedance(freqs_hz, impedance) -> dict:
    """Least-squares ``K, B, J`` of ``Z(j w) = K - J w^2 + j B w`` (the regression
    ``T = J th'' + B th' + K th`` at the given frequencies), with the relative residual."""
    w = 2 * np.pi * np.asarray(freqs_hz, float)
    z = np.asarray(impedance, complex)
    design = np.column_stack([np.ones_like(w), -w**2])
    (k, j), *_ = np.linalg.lstsq(design, z.real, rcond=None)
    b = float(np.sum(z.imag * w) / np.sum(w**2))
    model = k - j * w**2 + 1j * b * w
    resid = float(np.linalg.norm(z - model) / np.linalg.norm(z))
    return {"stiffness_nm_rad": float(k), "damping_nms_rad": b, "inertia_kg_m2": float(j),
            "relative_residual": resid}
