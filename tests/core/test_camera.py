"""Cameras: OpenCV's lens model, aniposelib's conventions, the thesis' focal length."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from chromocap.core.camera import (
    PAPER_DISTANCES_MM,
    PAPER_HEIGHT_PX,
    PAPER_OBJECT_HEIGHT_MM,
    PAPER_OBJECT_WIDTH_MM,
    PAPER_WIDTH_PX,
    Camera,
    Rig,
    fit_paper_focal_length,
    matrix_to_rodrigues,
    paper_layout,
    ring_layout,
    rodrigues_to_matrix,
)

LENSES = [np.zeros(5), np.array([-0.25, 0.08, 0.002, -0.001, -0.01]), np.array([0.1, -0.05, 0.0, 0.003, 0.0])]


def random_camera(rng, distortion) -> Camera:
    position = rng.uniform([-4000, -4000, 500], [4000, 4000, 2500])
    target = rng.uniform([-300, -300, 600], [300, 300, 1400])
    return Camera.looking_at("c", position, target, rng.uniform(400, 1200), (640, 480), distortion,
                             roll_deg=rng.uniform(-10, 10))


@pytest.mark.parametrize("distortion", LENSES)
def test_projection_matches_opencv(distortion, rng):
    cam = random_camera(rng, distortion)
    points = cam.position + rng.normal(0, 1, (500, 3)) * 200 + (cam.rotation_matrix.T @ [0, 0, 3000])
    ours = cam.project(points)
    theirs, _ = cv2.projectPoints(points, cam.rotation, cam.translation, cam.matrix, cam.distortion)
    assert np.allclose(ours, theirs.reshape(-1, 2), atol=1e-6)


@pytest.mark.parametrize("distortion", LENSES)
def test_undistort_inverts_distortion_across_the_image(distortion, rng):
    cam = random_camera(rng, distortion)
    xs, ys = np.meshgrid(np.linspace(0, 639, 33), np.linspace(0, 479, 25))
    pixels = np.stack([xs.ravel(), ys.ravel()], -1)
    normalised = cam.undistort_points(pixels)
    assert np.allclose(cam.distort_normalized(normalised), pixels, atol=1e-4)


@pytest.mark.parametrize("distortion", LENSES)
def test_the_ray_through_a_balls_image_passes_through_the_ball(distortion, rng):
    cam = random_camera(rng, distortion)
    points = rng.uniform([-800, -800, 100], [800, 800, 1900], (50, 3))
    directions = cam.ray_directions(cam.undistort_points(cam.project(points)))
    assert np.allclose(np.linalg.norm(directions, axis=1), 1.0)
    offsets = points - cam.position
    along = (offsets * directions).sum(axis=1)
    assert (along > 0).all()  # in front of the camera, not behind it
    assert np.abs(np.linalg.norm(offsets - along[:, None] * directions, axis=1)).max() < 1e-3  # mm


def test_rodrigues_agrees_with_opencv(rng):
    for _ in range(50):
        rvec = rng.normal(0, 1.2, 3)
        ours = rodrigues_to_matrix(rvec)
        theirs, _ = cv2.Rodrigues(rvec)
        assert np.allclose(ours, theirs, atol=1e-12)
        assert np.allclose(rodrigues_to_matrix(matrix_to_rodrigues(ours)), ours, atol=1e-9)
    half_turn = np.diag([1.0, -1.0, -1.0])
    assert np.allclose(rodrigues_to_matrix(matrix_to_rodrigues(half_turn)), half_turn, atol=1e-9)


def test_world_to_camera_convention_is_R_X_plus_t():
    cam = Camera.looking_at("c", [3000, 0, 1200], [0, 0, 1200], 800)
    assert np.allclose(cam.position, [3000, 0, 1200])
    assert np.allclose(cam.to_camera([[3000, 0, 1200]]), 0, atol=1e-9)
    # Looking from +X at the origin: the centre is the image centre, +Y is to the right, +Z up.
    centre, right, up = cam.project(np.array([[0, 0, 1200], [0, 100, 1200], [0, 0, 1300.0]]))
    assert np.allclose(centre, [319.5, 239.5])
    assert right[0] > centre[0] and np.isclose(right[1], centre[1])
    assert up[1] < centre[1] and np.isclose(up[0], centre[0])


def test_points_behind_the_camera_do_not_project():
    cam = Camera.looking_at("c", [3000, 0, 1200], [0, 0, 1200], 800)
    assert np.all(np.isnan(cam.project(np.array([[4000.0, 0, 1200]]))))


def test_paper_focal_length_reproduces_the_thesis_tables(report):
    focal = fit_paper_focal_length()
    report(f"fitted thesis focal length: {focal:.1f} px")
    use = PAPER_DISTANCES_MM >= 1200
    width = focal * PAPER_OBJECT_WIDTH_MM / PAPER_DISTANCES_MM[use]
    height = focal * PAPER_OBJECT_HEIGHT_MM / PAPER_DISTANCES_MM[use]
    assert np.all(np.abs(width / PAPER_WIDTH_PX[use] - 1) <= 0.05)
    assert np.all(np.abs(height / PAPER_HEIGHT_PX[use] - 1) <= 0.05)
    assert 790 < focal < 830


def test_paper_layout_is_the_thesis_rig():
    cams = paper_layout()
    assert [c.name for c in cams] == ["cam1", "cam2", "cam3"]
    positions = np.array([c.position for c in cams])
    assert np.allclose(positions[0], [3000, 0, 1200])
    assert np.allclose(np.linalg.norm(positions[:, :2], axis=1), 3000)
    assert np.allclose(positions[:, 2], 1200)
    angles = np.degrees(np.arctan2(positions[:, 1], positions[:, 0])) % 360
    assert np.allclose(np.sort(angles), [0, 120, 240])
    for cam in cams:  # horizontal optical axes aimed at the centre
        assert np.allclose(cam.project(np.array([[0, 0, 1200.0]])), [[319.5, 239.5]])
        assert np.isclose(cam.rotation_matrix[2, 2], 0, atol=1e-12)


def test_ring_layout_with_tilt_aims_at_the_target():
    cams = ring_layout(560, count=4, radius_mm=2500, height_mm=1800, aim_height_mm=900)
    for cam in cams:
        assert np.allclose(cam.project(np.array([[0, 0, 900.0]])), [[319.5, 239.5]])


def test_frustum_outlines_what_the_camera_sees():
    cam = ring_layout(560, aim_height_mm=950, distortion=np.array([-0.12, 0.02, 0, 0, 0]))[0]
    lines = cam.frustum(600.0)
    assert lines.shape == (16, 3)
    assert np.allclose(lines[0:8:2], cam.position)  # four spokes from the centre
    corners = cam.project(lines[1:8:2])
    assert np.allclose(corners, [[-0.5, -0.5], [639.5, -0.5], [639.5, 479.5], [-0.5, 479.5]], atol=0.05)
    assert np.allclose(cam.to_camera(lines[1:8:2])[:, 2], 600.0)


def test_a_rig_projects_as_each_of_its_cameras(rng):
    cams = [random_camera(rng, lens) for lens in LENSES]
    points = rng.uniform([-1500, -1500, 0], [1500, 1500, 2000], (200, 3))
    points[:5] = cams[0].position + cams[0].rotation_matrix.T @ [0, 0, -500.0]  # behind camera 0
    rig = Rig.of(cams)
    projected = rig.project(points)
    assert projected.shape == (3, 200, 2)
    for c, cam in enumerate(cams):
        assert np.allclose(projected[c], cam.project(points), equal_nan=True)
    assert np.allclose(rig.positions, [cam.position for cam in cams])
    assert Rig.of(rig) is rig and len(rig) == 3


def test_a_rigs_jacobian_is_the_derivative_of_its_projection(rng):
    cams = [random_camera(rng, lens) for lens in LENSES]
    cams[0] = Camera(cams[0].name, cams[0].size, cams[0].matrix + np.array([[0, 3.0, 0], [0, 0, 0], [0, 0, 0]]),
                     cams[0].distortion, cams[0].rotation, cams[0].translation)  # with skew
    rig = Rig.of(cams)
    points = rng.uniform([-1000, -1000, 200], [1000, 1000, 1800], (100, 3))
    points[:3] = cams[1].position + cams[1].rotation_matrix.T @ [0, 0, -500.0]  # behind camera 1
    pixels, jacobian = rig.project_with_jacobian(points)
    assert np.allclose(pixels, rig.project(points), equal_nan=True)
    assert np.isnan(jacobian[1, :3]).all() and np.isfinite(jacobian[:, 3:]).all()
    step = 1e-3
    for axis in range(3):
        shift = np.zeros(3)
        shift[axis] = step
        numeric = (rig.project(points + shift) - rig.project(points - shift)) / (2 * step)
        assert np.allclose(jacobian[:, 3:, :, axis], numeric[:, 3:], rtol=1e-5, atol=1e-6)
