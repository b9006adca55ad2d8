"""A camera's lens from rendered board footage: ChArUco and checkerboard."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from chromocap.core.board import BoardError, BoardSpec, calibrate_lens, find_corners
from chromocap.core.camera import Camera, rodrigues_to_matrix
from chromocap.core.synth import BoardRenderer


def webcam() -> Camera:
    cam = Camera.looking_at("cam1", [3000, 0, 1200], [0, 0, 1000], 610.0, (640, 480),
                           np.array([-0.25, 0.08, 0.0015, -0.001, 0.0]))
    matrix = cam.matrix.copy()
    matrix[0, 2], matrix[1, 2], matrix[1, 1] = 331.0, 226.0, 612.0
    return replace(cam, matrix=matrix)


def board_poses(camera: Camera, spec: BoardSpec, count: int, rng: np.random.Generator):
    """Board poses (rotation, origin) 0.8-2 m in front of `camera`, tilted, over its whole image."""
    width, height = spec.squares[0] * spec.square_mm, spec.squares[1] * spec.square_mm
    for _ in range(count):
        target = rng.uniform([60, 50], [580, 430])
        ray = np.append(camera.undistort_points(target[None])[0], 1.0)
        centre_cam = ray * rng.uniform(800, 2000) / np.linalg.norm(ray)
        tilt = rodrigues_to_matrix(rng.uniform([-0.6, -0.6, -0.35], [0.6, 0.6, 0.35]))
        rotation_cam = tilt  # board x along the image's x, y down, facing the camera, then tilted
        origin_cam = centre_cam - rotation_cam[:, 0] * width / 2 - rotation_cam[:, 1] * height / 2
        r = camera.rotation_matrix
        yield r.T @ rotation_cam, r.T @ (origin_cam - camera.translation)


@pytest.mark.parametrize("kind", ["charuco", "checkerboard"])
def test_a_lens_from_board_footage(kind, rng, report):
    spec = BoardSpec(type=kind, squares=(7, 5) if kind == "charuco" else (8, 6), square_mm=60.0, marker_mm=45.0)
    truth = webcam()
    renderer = BoardRenderer(truth, spec.image(2.0), 2.0)
    views = []
    for i, (rotation, origin) in enumerate(board_poses(truth, spec, 60, rng)):
        found = find_corners(renderer.render(rotation, origin, rng), spec, i)
        if found is not None:
            views.append(found)
    assert len(views) >= 20, len(views)
    lens = calibrate_lens(views, spec, truth.size)
    fx_error = abs(lens.matrix[0, 0] / truth.matrix[0, 0] - 1)
    pp_error = np.linalg.norm(lens.matrix[:2, 2] - truth.matrix[:2, 2])
    report(f"{kind}: {len(views)} views found, {len(lens.views)} used, RMS {lens.rms_px:.2f} px, "
           f"fx off {fx_error:.2%}, principal point off {pp_error:.1f} px, coverage {lens.coverage:.0%}")
    assert fx_error < 0.01 and pp_error < 4.0
    assert lens.rms_px < 0.5 and lens.coverage > 0.6


def test_too_few_views_say_so(rng):
    spec = BoardSpec(square_mm=60.0, marker_mm=45.0)
    truth = webcam()
    renderer = BoardRenderer(truth, spec.image(4.0), 4.0)
    rotation, origin = next(board_poses(truth, spec, 1, rng))
    view = find_corners(renderer.render(rotation, origin, rng), spec)
    assert view is not None
    with pytest.raises(BoardError, match="only 1 distinct board views"):
        calibrate_lens([view] * 10, spec, truth.size)


def test_no_board_in_a_dark_frame():
    assert find_corners(np.full((480, 640, 3), 9, np.uint8), BoardSpec()) is None


@pytest.mark.parametrize(("change", "problem"), [
    ({"type": "circles"}, "board type"), ({"marker_mm": 130.0}, "marker_mm"), ({"dictionary": "DICT_9X9"}, "aruco"),
])
def test_bad_board_settings(change, problem):
    with pytest.raises(ValueError, match=problem):
        BoardSpec(**change)
