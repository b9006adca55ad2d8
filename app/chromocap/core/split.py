"""Two touching balls of one colour seen as one blob, split into their two outlines.

Where a colour's two balls meet in an image they make one blob, whose centre
is neither ball's. Once both balls are known in 3D (from the other cameras,
or from the frames around), each one's outline in this image is known but for
its position (`silhouette.silhouette_shapes`): an ellipse of known shape. The
blob's outline is the outer arcs of the two; each outline point goes to the
nearer of the two ellipses, and each ellipse is moved onto its own points.
Points well inside the ellipse they go to are a shading terminator, not a
silhouette, and are left out (as `blobs.find_blobs` leaves them out).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SPLIT = 8
"""Flag: this camera saw the joint's ball merged with another of its colour and split the blob."""

_ROUNDS = 8
_INSIDE_TOLERANCE_PX = 0.4
_CROSSING_PX = 1.0
MIN_POINTS = 8
"""Outline points each ball must keep to be placed."""
MIN_ARC_DEGREES = 100.0
"""The arc of outline each ball keeps must span this much around it, or its position is not pinned down."""
MAX_RMS_PX = 0.8
"""A split whose outline points miss their ellipses by more than this (weighted RMS) is refused."""
MAX_SHIFT_SHARE = 0.75
"""A ball the split moves farther than this share of its radius from where it was expected is refused."""


@dataclass(frozen=True)
class SplitBlob:
    """Two balls placed in one blob.

    centres : (2, 2) the outlines' centres in raw pixels, in the order of the ellipses given.
    shares : (2,) the share of the kept outline points each ball took (how much of it shows).
    rms : weighted RMS distance of the kept points from their ellipses, pixels.
    """

    centres: np.ndarray
    shares: np.ndarray
    rms: float


def _radial_misses(points: np.ndarray, shape: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """How far each point (P, 2) lies outside the ellipse (x - centre)^T shape (x - centre) = 1, measured
    along the ray from its centre (pixels, negative inside), and its (P, 2) derivative by the point."""
    u = points - centre
    length = np.sqrt((u * u).sum(axis=1))
    qu = u @ shape
    s = np.sqrt(np.maximum((qu * u).sum(axis=1), 1e-12))
    miss = length * (1.0 - 1.0 / s)
    safe = np.maximum(length, 1e-9)[:, None]
    slope = u / safe * (1.0 - 1.0 / s)[:, None] + safe * qu / (s**3)[:, None]
    return miss, slope


def split_blob(points: np.ndarray, weights: np.ndarray, shapes: np.ndarray, centres: np.ndarray) -> SplitBlob | None:
    """Place two balls of known outline in one blob's outline.

    points : (P, 2) outline points, raw pixels; weights : (P,) their sharpness (`blobs.BlobOutline`);
    shapes : (2, 2, 2) each ball's outline matrix Q and centres : (2, 2) where each outline is expected
    (`silhouette.silhouette_shapes`). Returns the fitted outline centres, or None where the blob does
    not bear out two balls (too little of one shows, the points miss the ellipses, a ball would move
    too far from where it was expected).
    """
    if len(points) < 2 * MIN_POINTS or not np.isfinite(shapes).all() or not np.isfinite(centres).all():
        return None
    start = np.asarray(centres, float)
    fitted = start.copy()
    for _ in range(_ROUNDS):
        misses = [_radial_misses(points, shapes[i], fitted[i]) for i in range(2)]
        kept = _owned_points(misses[0][0], misses[1][0])
        for i in range(2):
            miss, slope = misses[i]
            mine = kept[i]
            if mine.sum() < MIN_POINTS:
                return None
            w = weights[mine]
            jac = -slope[mine]  # the miss falls as the centre moves towards a point
            normal = (jac * w[:, None]).T @ jac
            if abs(np.linalg.det(normal)) < 1e-9:
                return None
            fitted[i] = fitted[i] - np.linalg.solve(normal, (jac * (w * miss[mine])[:, None]).sum(axis=0))
    misses = [_radial_misses(points, shapes[i], fitted[i])[0] for i in range(2)]
    kept = _owned_points(misses[0], misses[1])
    residual = np.where(kept[1], misses[1], misses[0])
    used = kept.any(axis=0)
    rms = float(np.sqrt((weights[used] * residual[used] ** 2).sum() / max(weights[used].sum(), 1e-12)))
    radii = 1.0 / np.sqrt(np.linalg.eigvalsh(shapes).max(axis=1))  # each outline's smaller semi-axis
    for i in range(2):
        if kept[i].sum() < MIN_POINTS or _arc_degrees(points[kept[i]] - fitted[i]) < MIN_ARC_DEGREES:
            return None
    if rms > MAX_RMS_PX or (np.linalg.norm(fitted - start, axis=1) > MAX_SHIFT_SHARE * radii).any():
        return None
    counts = kept.sum(axis=1)
    return SplitBlob(fitted, counts / counts.sum(), rms)


def _owned_points(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """(2, P) which outline points belong to each ball, from their misses (P,) of the two ellipses.

    The blob's outline is where the two balls' union ends: each true outline point lies on one ellipse
    and outside the other. A point well inside its own ellipse is a shading terminator, one well inside
    the other's cannot be outline at all, and one near both (where the outlines cross) could be either.
    """
    outside = (first > -_INSIDE_TOLERANCE_PX) & (second > -_INSIDE_TOLERANCE_PX)
    crossing = (np.abs(first) < _CROSSING_PX) & (np.abs(second) < _CROSSING_PX)
    second_is_nearer = np.abs(second) < np.abs(first)
    usable = outside & ~crossing
    return np.stack([usable & ~second_is_nearer, usable & second_is_nearer])


def _arc_degrees(offsets: np.ndarray) -> float:
    """The angle (degrees) the directions of `offsets` (P, 2) span: 360 less the widest gap between them."""
    angles = np.sort(np.degrees(np.arctan2(offsets[:, 1], offsets[:, 0])))
    gaps = np.diff(np.concatenate([angles, angles[:1] + 360.0]))
    return float(360.0 - gaps.max())
