"""What a scene's config with a ``controller`` field offers, the PHANToM loop's and the 1-DOF
wall's alike: whether it names a user's controller, and how that one is built. Light: imports
no MuJoCo (``phantom.controllers.law`` only when a controller is built)."""

from __future__ import annotations

from experiments.framework.config_fields import is_controller_spec

__all__ = ["UserController"]


class UserController:
    """Mixed into a config dataclass with a ``controller`` field."""

    controller: str

    @property
    def user_controller(self) -> bool:
        """Whether the controller is a user's ``package.module:Name``."""
        return is_controller_spec(self.controller)

    @staticmethod
    def load_controller(spec: str, **kwargs):
        """The user's controller ``spec`` built with ``kwargs``
        (:func:`phantom.controllers.law.load_controller`): what
        :func:`experiments.framework.config.check_controller` builds before a run."""
        from phantom.controllers.law import load_controller

        return load_controller(spec, **kwargs)
