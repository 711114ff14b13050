"""The version of mbss, as its run records, ``mbss --version`` and its per-user folders name it."""

from __future__ import annotations

__all__ = ["package_version"]


def package_version() -> str:
    """The installed version of mbss (``"unknown"`` when it runs from a clone not installed)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("mbss")
    except PackageNotFoundError:
        return "unknown"
