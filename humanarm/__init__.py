"""The person: Hill muscle law, tendon laws, activation and velocity-filter dynamics, the MuJoCo
callbacks that make them actuators, and limb presets (elbow, wrist, finger).

The names below are imported from their modules on first use, so that importing one light
module (:mod:`humanarm.catalog`, :mod:`humanarm.paths`) does not load MuJoCo.
"""

import importlib

_HOMES = {"HillMuscle": "muscle", "muscle_act_layout": "muscle",
          "HillMuscleCallbacks": "callbacks",
          "ElbowPreset": "elbow", "elbow_model": "elbow", "elbow_spec": "elbow",
          "LIMBS": "catalog", "LimbPreset": "limbs", "limb_spec": "limbs", "limb_model": "limbs",
          "wrist_preset": "limbs", "finger_preset": "limbs", "cocontraction_ctrl": "limbs"}

__all__ = list(_HOMES)


def __getattr__(name: str):
    if name in _HOMES:
        return getattr(importlib.import_module(f"{__name__}.{_HOMES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_HOMES])
