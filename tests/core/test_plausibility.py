"""Plausibility of a processed take: offsets and calibration told apart."""

from __future__ import annotations

import numpy as np

from chromocap.core.camera import ring_layout
from chromocap.core.plausibility import (
    best_time_shifts,
    blind_camera_warnings,
    check_plausibility,
    unhuman_trunk_warnings,
)
from chromocap.core.skeleton import JOINTS
from chromocap.core.triangulation import triangulate


def moving_points(frames: int, rng: np.random.Generator) -> np.ndarray:
    """(F, 12, 3) a rigid body of 12 points turning and walking through the capture volume, mm."""
    body = rng.uniform([-150, -250, 100], [150, 250, 1500], (12, 3))
    t = np.arange(frames) / 30.0
    angle = 1.5 * np.sin(2 * np.pi * 0.4 * t)
    turn = np.zeros((frames, 3, 3))
    turn[:, 0, 0] = turn[:, 1, 1] = np.cos(angle)
    turn[:, 0, 1], turn[:, 1, 0] = -np.sin(angle), np.sin(angle)
    turn[:, 2, 2] = 1.0
    walk = np.stack([600 * np.sin(2 * np.pi * 0.3 * t), 400 * np.cos(2 * np.pi * 0.5 * t), 0 * t], -1)
    return np.einsum("fij,nj->fni", turn, body) + walk[:, None, :]


def project(cameras, points):
    return np.stack([cam.project(points.reshape(-1, 3)).reshape(points.shape[:-1] + (2,)) for cam in cameras])


def test_a_camera_out_of_step_is_found_with_its_shift(rng):
    cameras = ring_layout(560.0, aim_height_mm=950.0)
    points = moving_points(120, rng)
    pixels = project(cameras, points)
    pixels[1] = np.roll(pixels[1], -6, axis=0)  # camera 2 runs 6 frames ahead
    pixels[1, -6:] = np.nan
    shifts, best, at_zero = best_time_shifts(cameras, pixels)
    assert shifts[1] == -6 and shifts[2] == 0
    assert best[1] < 0.1 < at_zero[1]


def judge(cameras, pixels):
    frames = pixels.shape[1]
    tri = triangulate(cameras, pixels.reshape(len(cameras), -1, 2))
    joints = tri.points.reshape(frames, 12, 3)
    return check_plausibility(cameras, [c.name for c in cameras], pixels, joints,
                              tri.errors.reshape(frames, 12), np.isfinite(joints[..., 0]),
                              tri.views.reshape(frames, 12, len(cameras)))


def test_good_sync_and_calibration_say_nothing(rng):
    cameras = ring_layout(560.0, aim_height_mm=950.0)
    pixels = project(cameras, moving_points(90, rng)) + rng.normal(0, 0.3, (3, 90, 12, 2))
    report = judge(cameras, pixels)
    assert report.warnings == () and report.median_error_px < 0.5 and report.triangulated_share > 0.99


def test_the_wrong_rig_is_called_calibration(rng):
    filmed_by = ring_layout(560.0, aim_height_mm=950.0)
    believed = ring_layout(560.0, height_mm=1800.0, aim_height_mm=900.0, first_angle_deg=25.0)
    pixels = project(filmed_by, moving_points(90, rng))
    (warning,) = judge(believed, pixels).warnings
    assert warning.startswith("calibration:")


def test_wrong_offsets_are_called_sync(rng):
    cameras = ring_layout(560.0, aim_height_mm=950.0)
    pixels = project(cameras, moving_points(120, rng))
    pixels[2] = np.roll(pixels[2], 9, axis=0)
    pixels[2, :9] = np.nan
    (warning,) = judge(cameras, pixels).warnings
    assert warning.startswith("sync:") and "cam3 by +9 frames" in warning


def test_a_camera_that_finds_no_ball_where_the_others_find_several_is_called_blind():
    names = ["cam1", "cam2", "cam3"]
    counts = np.full((3, 60), 10)
    assert blind_camera_warnings(names, counts, 50, 40) == ()
    counts[1] = 0
    lines = blind_camera_warnings(names, counts, 50, 40)
    assert len(lines) == 1 and lines[0].startswith("detection: cam2 found no coloured ball in 60 of the 60 frames")
    # An actor who leaves a camera's view for half the take, or a camera that starts late, is no fault of it.
    counts[1, :30] = 10
    counts[1, 30:] = -1
    counts[2, 30:] = 0
    assert blind_camera_warnings(names, counts, 50, 40) == ()


def test_a_trunk_no_human_has_in_most_frames_is_called_names_gone_wrong():
    trunk = {"LSHO": [0, 170, 1450], "RSHO": [0, -170, 1450], "LHIP": [0, 125, 950], "RHIP": [0, -125, 950]}
    joints = np.full((40, 12, 3), np.nan)
    for name, xyz in trunk.items():
        joints[:, JOINTS.index(name)] = xyz
    lying = joints @ np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], float).T  # on the back: still a human's trunk
    assert unhuman_trunk_warnings(joints) == () and unhuman_trunk_warnings(lying) == ()
    crossed = joints.copy()
    shoulders = [JOINTS.index("LSHO"), JOINTS.index("RSHO")]
    crossed[:25, shoulders] = joints[:25, shoulders[::-1]]  # the two shoulders' names exchanged
    (line,) = unhuman_trunk_warnings(crossed)
    assert line.startswith("labels: the shoulders and hips make no human's trunk in 25 of the 40 frames")
    assert "[markers]" in line
    assert unhuman_trunk_warnings(crossed[:9]) == ()  # too few frames to judge
