"""Refining a bumped rig from a take's own labelled balls."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from chromocap.core.camera import matrix_to_rodrigues, rodrigues_to_matrix
from chromocap.core.refine import RefineError, _similarity, refine_rig
from chromocap.core.triangulation import triangulate
from tests.core.test_tracking import swinging_walk
from tests.core.test_wand import tilted_rig


def bumped(cameras, rng, degrees=5.0, mm=200.0):
    """Each camera turned by `degrees` about a random axis and moved `mm` in a random direction."""
    out = []
    for cam in cameras:
        axis = rng.normal(size=3)
        turn = rodrigues_to_matrix(axis / np.linalg.norm(axis) * np.deg2rad(degrees))
        step = rng.normal(size=3)
        position = cam.position + step / np.linalg.norm(step) * mm
        rotation = turn @ cam.rotation_matrix
        out.append(replace(cam, rotation=matrix_to_rodrigues(rotation), translation=-rotation @ position))
    return out


def aligned_rms(estimated, truth):
    """RMS 3D error (mm) after the best similarity alignment of `estimated` (N, 3) onto `truth`."""
    ok = np.all(np.isfinite(estimated), axis=1)
    scale, rotation, shift = _similarity(estimated[ok], truth[ok])
    moved = scale * estimated[ok] @ rotation.T + shift
    return float(np.sqrt(np.mean(np.sum((moved - truth[ok]) ** 2, axis=1))))


def take(rng, frames=90):
    walk = swinging_walk(frames)
    walk[:, :, 0] -= 40 * frames / 2  # walk through the middle of the volume
    truth = tilted_rig()
    pixels = np.stack([cam.project(walk.reshape(-1, 3)).reshape(frames, 12, 2) for cam in truth])
    pixels += rng.normal(0, 0.4, pixels.shape)
    return truth, walk, pixels


def test_a_bumped_rig_is_refined_from_the_take(rng, report):
    truth, walk, pixels = take(rng)
    start = bumped(truth, rng)
    result = refine_rig(start, pixels)
    flat = pixels.reshape(3, -1, 2)
    exact = aligned_rms(triangulate(truth, flat).points, walk.reshape(-1, 3))
    before = aligned_rms(triangulate(start, flat).points, walk.reshape(-1, 3))
    after = aligned_rms(triangulate(list(result.cameras), flat).points, walk.reshape(-1, 3))
    report(f"refine: take RMS {before:.1f} mm before, {after:.2f} mm after, {exact:.2f} mm with the true rig; "
           f"reprojection {np.round(result.rms_before_px, 1)} -> {np.round(result.rms_after_px, 2)} px")
    assert after <= 1.5 * exact + 1.0
    assert np.all(result.rms_after_px < 1.0) and np.all(result.rms_before_px > 5.0)
    # The world stays where the starting rig put it: centres move by the bump at most, not by metres.
    for ours, begun in zip(result.cameras, start, strict=True):
        assert np.linalg.norm(ours.position - begun.position) < 400.0


def test_too_few_shared_balls_say_so(rng):
    truth, _, pixels = take(rng, frames=10)
    pixels[1:] = np.nan
    with pytest.raises(RefineError, match="labelled in two cameras"):
        refine_rig(truth, pixels)
