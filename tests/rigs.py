"""Camera rigs for the tests: uneven, tilted, rolled, distorted, principal points off centre."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from chromocap.core.camera import Camera


def tilted_rig(layout: Sequence[tuple[float, float, float, float, tuple[float, float]]], radius_mm: float,
               distortion: Sequence[float]) -> list[Camera]:
    """Cameras on a circle of `radius_mm` aimed at (0, 0, 950); `layout` gives each camera's
    (azimuth deg, height mm, focal px, roll deg, principal point px) for 640x480 images."""
    cams = []
    for i, (angle, height, focal, roll, centre) in enumerate(layout):
        a = np.deg2rad(angle)
        cam = Camera.looking_at(f"cam{i + 1}", [radius_mm * np.cos(a), radius_mm * np.sin(a), height], [0, 0, 950],
                                focal, (640, 480), np.asarray(distortion, float), roll_deg=roll)
        matrix = cam.matrix.copy()
        matrix[0, 2], matrix[1, 2] = centre
        cams.append(replace(cam, matrix=matrix))
    return cams
