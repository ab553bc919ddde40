"""The person's names and tables, importable without MuJoCo or numpy.

What an experiment's config offers as choices (limbs, postures, mechanisms, tendon laws,
readings of the eccentric branch, integrators) lives here, once, so that ``testbed run NAME
--help`` can list them without loading the simulation (docs/design.md, "Start-up"). The
modules that use them (:mod:`humanarm.elbow`, :mod:`humanarm.limbs`, :mod:`humanarm.hill`,
:mod:`humanarm.tendon`, :mod:`phantom.coupling`) import them from here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["INTEGRATORS", "mj_integrator", "MUSCLES", "LimbInfo", "LIMBS", "POSTURES",
           "MECHANISM_FLAGS", "TENDON_LAWS", "ECCENTRIC_READINGS"]

#: MuJoCo integrators by the names the testbed accepts (:func:`mj_integrator` gives MuJoCo's
#: value).
INTEGRATORS = ("euler", "rk4", "implicit", "implicitfast")


def mj_integrator(name: str):
    """MuJoCo's ``mjtIntegrator`` value of the integrator ``name`` (one of :data:`INTEGRATORS`).

    Raises
    ------
    ValueError
        ``name`` is not one of :data:`INTEGRATORS`.

    Examples
    --------
    >>> mj_integrator("rk4").name
    'mjINT_RK4'
    """
    if name not in INTEGRATORS:
        raise ValueError(f"integrator={name!r}: allowed {sorted(INTEGRATORS)}")
    import mujoco

    return getattr(mujoco.mjtIntegrator, f"mjINT_{name.upper()}")


#: The muscle actuators of every limb, flexor first.
MUSCLES = ("flexor", "extensor")

#: Tendon laws by name; the value is the code stored in the compiled model (``dynprm[3]``).
TENDON_LAWS = {"linear": 0, "quartic": 1}

#: Readings of the seed's shaping parameter ``p``, by name; the value is the code stored in the
#: compiled model (``actuator_gainprm[4]``).
ECCENTRIC_READINGS = {"intercept": 0, "plateau": 1}

#: Postures of the wrist and finger: root-body orientation (MuJoCo quaternion, wxyz).
POSTURES = {"neutral": (1.0, 0.0, 0.0, 0.0),
            "pronated": (math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0)}

#: Switchable mechanisms by the name used on the command line -> HillMuscle flags.
MECHANISM_FLAGS = {"srs": ("srs",), "stretch": ("stretch_reflex",), "gto": ("gto",),
                   "reflex": ("stretch_reflex", "gto")}


@dataclass(frozen=True)
class LimbInfo:
    """What the rest of the testbed needs to know of a limb model."""

    name: str
    model: str                 # folder under models/ (and the MJCF's base name)
    joint: str                 # the studied hinge
    contact_site: str          # where a thimble or splint couples
    muscles: tuple[str, ...]   # Hill muscle actuators, flexor first
    segment_body: str          # the moving (distal) body
    root_body: str             # the splinted body the posture turns
    mass_kg: float             # of the moving segment
    com_m: float               # its centre of mass from the hinge, along the segment
    contact_m: float           # distance of the contact site from the hinge
    torque_actuator: str = "applied_torque"


LIMBS: dict[str, LimbInfo] = {
    "elbow": LimbInfo("elbow", "human_elbow", "elbow", "contact", MUSCLES, "forearm",
                      "upper_arm", 1.77, 0.177, 0.34),
    "wrist": LimbInfo("wrist", "human_wrist", "wrist_flexion", "contact", MUSCLES, "hand",
                      "forearm", 0.445, 0.0681, 0.075),
    "finger": LimbInfo("finger", "human_finger", "mcp_flexion", "contact", MUSCLES, "finger",
                       "metacarpus", 0.016, 0.04, 0.09),
}
