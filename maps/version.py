"""quadlab's installed version, for the records that trajectory files and exports keep
(here because ``quadlab.maps`` is the package every other one may import)."""

from __future__ import annotations


def quadlab_version() -> str:
    """The installed distribution's version ('unknown' when run from an uninstalled tree)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("quadlab")
    except PackageNotFoundError:
        return "unknown"
