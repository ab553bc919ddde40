"""The installed testbed's version, in a module light enough for ``testbed --version``."""

from __future__ import annotations

__all__ = ["testbed_version"]


def testbed_version() -> str:
    """The installed package's version (``"unknown"`` when it is not installed)."""
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("haptic-testbed")
    except PackageNotFoundError:
        return "unknown"
