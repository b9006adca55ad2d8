"""The world frame from an L-frame of three balls lying on the floor (SPEC 5).

Origin on the floor below the origin ball, Z up (the normal of the floor the
three balls lie on), X towards the x-axis ball, Y completing a right-handed
frame (the y-axis ball on its + side).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from chromocap.core.camera import Camera, matrix_to_rodrigues


class FloorError(ValueError):
    """The three L-frame balls do not make a frame (in a line, or the cameras below the floor)."""


def floor_frame(origin: np.ndarray, x_ball: np.ndarray, y_ball: np.ndarray, ball_diameter_mm: float,
                cameras: Sequence[Camera]) -> tuple[np.ndarray, np.ndarray]:
    """The world frame an L-frame defines, in the coordinates its balls are given in.

    origin, x_ball, y_ball : (3,) ball centres, millimetres. Returns (rotation
    (3, 3) whose rows are the new X, Y, Z axes, the new origin (3,)): a point p
    has world coordinates ``rotation @ (p - origin)``.
    Raises FloorError when the balls are nearly in a line, or when the cameras
    would stand below the floor (a ball named for the wrong axis).
    """
    x_dir = np.asarray(x_ball, float) - origin
    y_dir = np.asarray(y_ball, float) - origin
    normal = np.cross(x_dir, y_dir)
    if np.linalg.norm(normal) < 0.1 * np.linalg.norm(x_dir) * np.linalg.norm(y_dir):
        raise FloorError("the three L-frame balls lie nearly in a line")
    z_axis = normal / np.linalg.norm(normal)
    x_axis = x_dir - (x_dir @ z_axis) * z_axis
    x_axis /= np.linalg.norm(x_axis)
    rotation = np.stack([x_axis, np.cross(z_axis, x_axis), z_axis])
    floor_origin = np.asarray(origin, float) - ball_diameter_mm / 2 * z_axis
    heights = np.array([rotation[2] @ (cam.position - floor_origin) for cam in cameras])
    if np.any(heights <= 0):
        raise FloorError("with these balls the cameras would stand below the floor: are the x_axis and "
                         "y_axis balls swapped?")
    return rotation, floor_origin


def move_world(cameras: Sequence[Camera], rotation: np.ndarray, origin: np.ndarray) -> list[Camera]:
    """The cameras in a new world frame where a point p becomes ``rotation @ (p - origin)``."""
    out = []
    for cam in cameras:
        r = cam.rotation_matrix @ rotation.T
        out.append(replace(cam, rotation=matrix_to_rodrigues(r), translation=cam.rotation_matrix @ origin
                           + cam.translation))
    return out
