"""Where the bundled data lives, in a checkout, an installed wheel or a frozen build."""

from __future__ import annotations

import sys
from importlib import resources
from pathlib import Path

FROZEN_RESOURCES = "chromocap_resources"
"""Folder of the bundled data inside a PyInstaller build (see installer/chromocap.spec)."""


def resources_root() -> Path:
    """The folder holding the bundled data (motions/ ...)."""
    bundle = getattr(sys, "_MEIPASS", None)
    if getattr(sys, "frozen", False) and bundle:
        return Path(bundle) / FROZEN_RESOURCES
    try:
        return Path(str(resources.files("chromocap.resources")))
    except ModuleNotFoundError:  # a source checkout run without installing
        return Path(__file__).resolve().parents[2] / "resources"


def resource_path(*parts: str) -> Path:
    """Path of a bundled resource, e.g. ``resource_path("motions", "jog.csm")``."""
    return resources_root().joinpath(*parts)


def demo_motion_path(name: str = "jog") -> Path:
    """The bundled CSM take called `name` (jog, sit2stand)."""
    return resource_path("motions", f"{name}.csm")
