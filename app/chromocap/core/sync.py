"""Lining up independently started recordings from the footage itself.

Each camera's balls are named on their own (no other camera needed), then
camera 1 is paired with each other camera at every trial offset: the offset
at which the two views of the same balls triangulate with the least error is
the one where the recordings show the same instant. The search runs coarse
to fine, and a fractional remainder (cameras are not genlocked) comes from the
shape of the error around its minimum.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from chromocap.core.camera import Camera
from chromocap.core.medians import nan_median
from chromocap.core.triangulation import normalized_errors, triangulate_normalized

COARSE_STEP = 1
"""Frames between trial offsets of the first search. Fast motion makes the dip at the true offset one or two
frames wide, so every offset is tried; a coarser grid let a cyclic motion's twin dip win."""

MIN_SHARED = 20
"""Ball views two cameras must share at an offset for it to be judged."""

MIN_OVERLAP_FRAMES = 30
MIN_OVERLAP_SHARE = 0.3
"""Two recordings must overlap by this many frames, and this share of the longer one, at a trial offset:
a short overlap (the actor standing still before the take, say) fits many offsets by chance."""

CONFIDENT_RATIO = 0.5
"""An offset is sure when its error is at most this share of the best error elsewhere (beyond a few frames)."""

MAX_SYNC_ERROR_PX = 3.0
"""A best fit worse than this is no fit: the calibration is wrong, or the footage too short."""


def pair_error(cameras: Sequence[Camera], normalized: np.ndarray, a: int, b: int, shift: int) -> float:
    """Median two-view error (px) of cameras a and b with b's points taken `shift` frames later.

    normalized : (C, F, J, 2) undistorted points, NaN where unlabelled. inf when
    the two share fewer than `MIN_SHARED` views, or overlap too little, at this shift.
    """
    frames = normalized.shape[1]
    if frames - abs(shift) < max(MIN_OVERLAP_FRAMES, MIN_OVERLAP_SHARE * frames):
        return np.inf
    # Frame f of camera a against frame f + shift of camera b, where both exist.
    first = normalized[a, max(0, -shift): frames - max(0, shift)]
    second = normalized[b, max(0, shift): frames - max(0, -shift)]
    pair = np.stack([first.reshape(-1, 2), second.reshape(-1, 2)])
    both = np.all(np.isfinite(pair), axis=(0, 2))
    if both.sum() < MIN_SHARED:
        return np.inf
    pair = pair[:, both]
    two = [cameras[a], cameras[b]]
    points = triangulate_normalized(two, pair)
    return nan_median(normalized_errors(two, pair, points))


def normalize(cameras: Sequence[Camera], pixels: np.ndarray) -> np.ndarray:
    """(C, F, J, 2) raw pixels -> ideal normalised coordinates."""
    return np.stack([cam.undistort_points(p.reshape(-1, 2)).reshape(p.shape)
                     for cam, p in zip(cameras, pixels, strict=True)])


@dataclass(frozen=True)
class SyncEstimate:
    """Offsets of every camera against camera 1.

    shifts : (C,) whole frames to add to camera 1's offset for each camera (camera 1: 0).
    errors_px : (C,) median two-view error at the best shift (camera 1: NaN).
    confidence : (C,) 1 - best error / best error beyond the dip (camera 1: 1).
    fraction : (C,) sub-frame remainder in frames (-0.5..0.5) from a parabola through the dip.
    sure : (C,) whether the answer can be trusted.
    """

    shifts: np.ndarray
    errors_px: np.ndarray
    confidence: np.ndarray
    fraction: np.ndarray
    sure: np.ndarray


def estimate_shifts(cameras: Sequence[Camera], pixels: np.ndarray, search: int) -> SyncEstimate:
    """Find each camera's shift against camera 1 within ±`search` frames.

    pixels : (C, F, J, 2) each camera's own labelled balls by video frame (all offsets 0).
    """
    normalized = normalize(cameras, pixels)
    count = len(cameras)
    shifts, fraction = np.zeros(count, int), np.zeros(count)
    errors, confidence, sure = np.full(count, np.nan), np.ones(count), np.ones(count, bool)
    for c in range(1, count):
        coarse = {s: pair_error(cameras, normalized, 0, c, s) for s in range(-search, search + 1, COARSE_STEP)}
        centre = min(coarse, key=coarse.get)
        fine = {s: pair_error(cameras, normalized, 0, c, s)
                for s in range(centre - COARSE_STEP, centre + COARSE_STEP + 1)}
        best = min(fine, key=fine.get)
        elsewhere = [e for s, e in coarse.items() if abs(s - best) > 2 * COARSE_STEP and np.isfinite(e)]
        runner_up = min(elsewhere) if elsewhere else np.inf
        shifts[c], errors[c] = best, fine[best]
        confidence[c] = 1.0 - fine[best] / runner_up if np.isfinite(runner_up) and runner_up > 0 else 0.0
        sure[c] = bool(np.isfinite(fine[best]) and fine[best] <= MAX_SYNC_ERROR_PX
                       and fine[best] <= CONFIDENT_RATIO * runner_up)
        left, right = fine.get(best - 1, np.inf), fine.get(best + 1, np.inf)
        curvature = left + right - 2 * fine[best]
        if np.isfinite(left) and np.isfinite(right) and curvature > 0:
            fraction[c] = float(np.clip(0.5 * (left - right) / curvature, -0.5, 0.5))
    return SyncEstimate(shifts, errors, confidence, fraction, sure)
