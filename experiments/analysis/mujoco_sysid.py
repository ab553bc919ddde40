"""The optional dependency ``mujoco.sysid`` (MuJoCo's system-identification toolbox, with its
extra packages: ``pip install 'mujoco[sysid]'``): import it, or fail in one line naming what
is missing."""

from __future__ import annotations

from types import ModuleType

__all__ = ["SysidUnavailable", "require_sysid"]

# what the grey-box fit uses of mujoco.sysid (its __init__ leaves them out, silently, when an
# optional dependency is missing)
_API = ("Parameter", "ParameterDict", "ModelSequences", "TimeSeries", "SignalType",
        "build_residual_fn", "optimize", "calculate_intervals", "sysid_rollout",
        "apply_param_modifiers")


class SysidUnavailable(ImportError, ValueError):
    """``mujoco.sysid`` or one of its optional dependencies is missing (a one-line message).

    A ``ValueError`` too, so that a config asking for the grey-box fit fails validation with
    the command line's one-line error."""


def require_sysid() -> ModuleType:
    """``mujoco.sysid``, or :class:`SysidUnavailable` naming what is missing."""
    hint = "install it with: pip install 'mujoco[sysid]'"
    try:
        import mujoco.sysid as sysid
    except ImportError as exc:
        raise SysidUnavailable(f"greybox=true needs mujoco.sysid (MuJoCo >= 4.0), which does "
                               f"not import ({exc}); {hint}") from None
    missing = [name for name in _API if not hasattr(sysid, name)]
    if missing:
        cause = ""
        try:
            import mujoco.sysid._src.optimize  # noqa: F401
            import mujoco.sysid._src.parameter  # noqa: F401
        except ModuleNotFoundError as exc:
            cause = f" (no module {exc.name!r})"
        raise SysidUnavailable(f"greybox=true needs mujoco.sysid's optional dependencies"
                               f"{cause}; {hint}")
    return sysid
