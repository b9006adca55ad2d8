"""Wand calibration: camera poses and scale from two balls waved through the volume."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from chromocap.core.camera import Camera, matrix_to_rodrigues, rodrigues_to_matrix
from chromocap.core.wand import WandError, calibrate_wand, rotation_between_deg
from tests import rigs

WAND_MM = 500.0


def tilted_rig() -> list[Camera]:
    """Three unevenly spaced cameras at different heights, tilted and rolled, with distortion
    and principal points off the image centre."""
    return rigs.tilted_rig(((10, 1900, 600, 2.0, (331, 228)), (135, 1300, 650, -3.0, (309, 250)),
                            (245, 2300, 560, 1.0, (322, 236))), 3300.0, (-0.2, 0.05, 0.001, -0.001, 0.0))


def wand_path(frames: int, rng: np.random.Generator) -> np.ndarray:
    """(F, 2, 3) ball centres of a wand waved through the volume, millimetres."""
    t = np.arange(frames) / 30.0
    centre = np.stack([900 * np.sin(0.31 * t * 2 * np.pi + 0.3), 800 * np.sin(0.23 * t * 2 * np.pi + 1.1),
                       1050 + 650 * np.sin(0.17 * t * 2 * np.pi)], -1)
    yaw, pitch = 2 * np.pi * 0.13 * t, 1.2 * np.sin(2 * np.pi * 0.19 * t)
    direction = np.stack([np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), np.sin(pitch)], -1)
    return np.stack([centre - WAND_MM / 2 * direction, centre + WAND_MM / 2 * direction], axis=1)


def film(cameras, balls, rng, noise_px=0.3, drop=0.05):
    pixels = np.stack([cam.project(balls.reshape(-1, 3)).reshape(balls.shape[:2] + (2,)) for cam in cameras])
    pixels += rng.normal(0, noise_px, pixels.shape)
    for c, cam in enumerate(cameras):
        pixels[c][~cam.in_image(pixels[c], margin=5)] = np.nan
    pixels[rng.random(pixels.shape[:3]) < drop] = np.nan
    return pixels


def in_first_camera_frame(cameras):
    """The cameras' poses expressed with camera 1 at the origin (as the wand fit gives them)."""
    r0, t0 = cameras[0].rotation_matrix, cameras[0].translation
    out = []
    for cam in cameras:
        r = cam.rotation_matrix @ r0.T
        out.append(replace(cam, rotation=matrix_to_rodrigues(r), translation=cam.translation - r @ t0))
    return out


def unposed(cameras):
    return [replace(cam, rotation=np.zeros(3), translation=np.zeros(3)) for cam in cameras]


def test_poses_and_scale_from_the_wand_alone(rng, report):
    truth = tilted_rig()
    pixels = film(truth, wand_path(450, rng), rng)
    fit = calibrate_wand(unposed(truth), pixels, WAND_MM)
    expected = in_first_camera_frame(truth)
    rotation_errors = [rotation_between_deg(a.rotation, b.rotation) for a, b in zip(fit.cameras, expected,
                                                                                      strict=True)]
    centre_errors = [float(np.linalg.norm(a.position - b.position)) for a, b in zip(fit.cameras, expected,
                                                                                      strict=True)]
    report(f"wand: rotations off {max(rotation_errors):.3f} deg, centres off {max(centre_errors):.1f} mm, "
           f"RMS {np.round(fit.rms_px, 2)} px, length {fit.length_mean_mm:.1f} +- {fit.length_spread_mm:.1f} mm")
    assert max(rotation_errors) < 0.1 and max(centre_errors) < 5.0
    assert np.all(fit.rms_px < 0.6) and np.all(fit.views > 500)
    assert abs(fit.length_mean_mm - WAND_MM) < 1.0 and fit.length_spread_mm < 2.0


def test_a_ball_mistaken_now_and_then_does_not_spoil_the_fit(rng):
    truth = tilted_rig()
    pixels = film(truth, wand_path(450, rng), rng)
    wrong = rng.random(pixels.shape[:2]) < 0.02  # a speck taken for the first ball
    pixels[:, :, 0][wrong] += rng.uniform(-80, 80, (int(wrong.sum()), 2))
    fit = calibrate_wand(unposed(truth), pixels, WAND_MM)
    expected = in_first_camera_frame(truth)
    assert max(rotation_between_deg(a.rotation, b.rotation) for a, b in zip(fit.cameras, expected, strict=True)) < 0.3
    assert max(np.linalg.norm(a.position - b.position) for a, b in zip(fit.cameras, expected, strict=True)) < 15.0


def test_a_camera_that_never_sees_the_wand_with_another_is_named(rng):
    truth = tilted_rig()
    pixels = film(truth, wand_path(300, rng), rng)
    pixels[2, 10:] = np.nan
    with pytest.raises(WandError, match="camera cam3 .* only"):
        calibrate_wand(unposed(truth), pixels, WAND_MM)


def test_rotation_between():
    a = matrix_to_rodrigues(rodrigues_to_matrix([0.0, 0.0, 0.3]))
    assert rotation_between_deg(a, np.array([0.0, 0.0, 0.3 + np.deg2rad(2.0)])) == pytest.approx(2.0, abs=1e-6)


def test_wand_then_floor_gives_the_rig_in_its_world(rng):
    from chromocap.core.floor import floor_frame, move_world
    from chromocap.core.triangulation import triangulate

    truth = tilted_rig()
    fit = calibrate_wand(unposed(truth), film(truth, wand_path(450, rng), rng), WAND_MM)
    # The L-frame: origin ball at (200, -100), x-axis ball 600 mm along +X, y-axis ball 400 mm along +Y,
    # each 25 mm above the floor (50 mm balls), filmed still for 20 frames.
    balls = np.array([[200.0, -100.0, 25.0], [800.0, -100.0, 25.0], [200.0, 300.0, 25.0]])
    still = film(truth, np.repeat(balls[None], 20, axis=0), rng, drop=0.0)
    seen = np.nanmedian(triangulate(list(fit.cameras), still.reshape(3, -1, 2)).points.reshape(20, 3, 3), axis=0)
    rotation, origin = floor_frame(seen[0], seen[1], seen[2], 50.0, fit.cameras)
    placed = move_world(fit.cameras, rotation, origin)
    shift = np.array([200.0, -100.0, 0.0])  # the origin ball's foot in the true world
    for ours, real in zip(placed, truth, strict=True):
        assert rotation_between_deg(ours.rotation, real.rotation) < 0.5
        assert np.linalg.norm(ours.position + shift - real.position) < 25.0


def test_an_l_frame_named_the_wrong_way_round_is_refused(rng):
    from chromocap.core.floor import FloorError, floor_frame

    truth = tilted_rig()
    with pytest.raises(FloorError, match="below the floor"):
        floor_frame(np.array([0.0, 0, 25]), np.array([0.0, 400, 25]), np.array([600.0, 0, 25]), 50.0, truth)
    with pytest.raises(FloorError, match="in a line"):
        floor_frame(np.array([0.0, 0, 25]), np.array([600.0, 0, 25]), np.array([300.0, 5, 25]), 50.0, truth)
