"""Where the bundled data lives, in a checkout, an installed wheel or a frozen build."""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def resource_path(*parts: str) -> Path:
    """Path of a bundled resource, e.g. ``resource_path("motions", "jog.csm")``."""
    return Path(str(resources.files("chromocap.resources").joinpath(*parts)))


def demo_motion_path(name: str = "jog") -> Path:
    """The bundled CSM take called `name` (jog, sit2stand)."""
    return resource_path("motions", f"{name}.csm")
