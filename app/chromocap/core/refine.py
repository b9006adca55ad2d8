"""Refining a rig's camera poses from a take's own labelled balls.

A preset, a tape-measured ring or a rig that has been bumped is close but not
right. The take itself holds the answer: the same twelve balls seen from every
camera, and an actor whose segments keep their length. One bundle adjustment
over every camera pose (but camera 1's), every joint position and the twelve
segment lengths finds the poses that make the cameras agree; the refined rig
is then placed by a similarity transform onto the cameras it started from, so
the world keeps its floor, origin and scale as well as they were known.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix

from chromocap.core.camera import Camera
from chromocap.core.floor import move_world
from chromocap.core.skeleton import BONE_INDEX
from chromocap.core.triangulation import triangulate
from chromocap.core.wand import ROBUST_SCALE_PX, pose_vector, with_poses

SEGMENT_SIGMA_MM = 15.0
"""How much a segment's length may vary over a take (balls sit on skin that slides over the joints)."""

COARSE_TO_FINE_PX = (50.0, ROBUST_SCALE_PX)
"""Robust scales of the two adjustment passes, pixels."""

WILD_PX = 1000.0
"""Reprojection residuals are capped at this many pixels."""

START_GATE_PX = 200.0
"""Joint-frames the starting rig reprojects further than this from a view are left out."""

MIN_POINTS = 60
"""Joint-frames seen by two cameras needed before a refinement can mean anything."""


class RefineError(ValueError):
    """The take cannot refine the rig (too few balls seen by two cameras)."""


@dataclass(frozen=True)
class Refinement:
    """A refined rig.

    cameras : the refined cameras, in the starting rig's world (similarity-aligned to it).
    rms_before_px, rms_after_px : (C,) RMS reprojection error of each camera's labelled balls.
    segments_mm : (12,) fitted segment lengths in `skeleton.BONES` order.
    points : joint-frames used.
    """

    cameras: tuple[Camera, ...]
    rms_before_px: np.ndarray
    rms_after_px: np.ndarray
    segments_mm: np.ndarray
    points: int


def _similarity(source: np.ndarray, target: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Scale s, rotation R and translation t with s R source + t ~ target (Umeyama), (N, 3) each."""
    mu_s, mu_t = source.mean(axis=0), target.mean(axis=0)
    a, b = source - mu_s, target - mu_t
    u, sigma, vt = np.linalg.svd(b.T @ a / len(source))
    d = np.eye(3)
    if np.linalg.det(u @ vt) < 0:
        d[2, 2] = -1
    rotation = u @ d @ vt
    scale = float(np.trace(np.diag(sigma) @ d) / (a**2).sum() * len(source))
    return scale, rotation, mu_t - scale * rotation @ mu_s


def _place_like(cameras: Sequence[Camera], start: Sequence[Camera]) -> list[Camera]:
    """`cameras` moved (rotated, shifted and scaled as one) onto the camera centres of `start`."""
    scale, rotation, shift = _similarity(np.array([c.position for c in cameras]),
                                         np.array([c.position for c in start]))
    # A world point p of the refined rig becomes scale * R p + shift; cameras take rotation R and
    # the scale applies to their translations.
    scaled = [replace(cam, translation=cam.translation * scale) for cam in cameras]
    return move_world(scaled, rotation, -rotation.T @ shift)


def _rms_per_camera(cameras: Sequence[Camera], pixels: np.ndarray, points: np.ndarray) -> np.ndarray:
    out = []
    for cam, seen in zip(cameras, pixels, strict=True):
        error = np.linalg.norm(cam.project(points) - seen, axis=-1)
        out.append(float(np.sqrt(np.nanmean(error**2))) if np.isfinite(error).any() else np.nan)
    return np.array(out)


def refine_rig(cameras: Sequence[Camera], pixels: np.ndarray) -> Refinement:
    """Refine camera poses from a take's labelled balls.

    cameras : the starting rig (lenses are kept); pixels : (C, F, 12, 2) labelled
    raw pixels, NaN where a camera did not name a joint.
    Raises RefineError when fewer than `MIN_POINTS` joint-frames are seen by two cameras.
    """
    count, frames, joints = pixels.shape[:3]
    flat = pixels.reshape(count, -1, 2)
    seen = np.all(np.isfinite(flat), axis=-1)
    usable = seen.sum(axis=0) >= 2
    if usable.sum() < MIN_POINTS:
        raise RefineError(f"only {int(usable.sum())} joint-frames are labelled in two cameras "
                          f"(at least {MIN_POINTS} needed)")
    # Start from what the current rig triangulates, every view kept (a wrong rig contradicts them all).
    start_points = triangulate(cameras, flat, outlier_px=np.inf).points
    usable &= np.all(np.isfinite(start_points), axis=1)
    # ... but not points the starting rig puts nowhere near their views (a mislabel, or rays that
    # barely meet): they would pull the first steps astray.
    for cam, views in zip(cameras, flat, strict=True):
        with np.errstate(invalid="ignore"):
            far = np.linalg.norm(cam.project(start_points) - views, axis=-1) > START_GATE_PX
        usable &= ~far
    point_index = np.full(frames * joints, -1)
    point_index[usable] = np.arange(usable.sum())
    obs_c, obs_p = np.nonzero(seen & usable[None])
    observed = flat[obs_c, obs_p]
    obs_point = point_index[obs_p]
    # Segments with both ends among the points used, frame by frame.
    ends = point_index.reshape(frames, joints)[:, BONE_INDEX]  # (F, 12, 2)
    has_segment = np.all(ends >= 0, axis=-1)
    seg_frame, seg = np.nonzero(has_segment)
    seg_a, seg_b = ends[seg_frame, seg, 0], ends[seg_frame, seg, 1]
    pose_count, count_p = 6 * (count - 1), int(usable.sum())
    first_lengths = np.linalg.norm(start_points[usable][seg_a] - start_points[usable][seg_b], axis=-1)
    lengths0 = np.array([np.median(first_lengths[seg == s]) if (seg == s).any() else 300.0
                         for s in range(len(BONE_INDEX))])
    scale_anchor = float(np.mean(lengths0))

    def residuals(vector: np.ndarray) -> np.ndarray:
        rig = with_poses(cameras, vector[:pose_count])
        points = vector[pose_count: pose_count + 3 * count_p].reshape(-1, 3)
        lengths = vector[pose_count + 3 * count_p:]
        projected = np.empty_like(observed)
        for c, cam in enumerate(rig):
            mine = obs_c == c
            projected[mine] = cam.project(points[obs_point[mine]])
        segment = np.linalg.norm(points[seg_a] - points[seg_b], axis=-1)
        return np.concatenate([
            # A point swung behind or far beside a camera projects wildly through the lens polynomial:
            # cap its residual, so that it counts as one bad view and no more.
            np.clip(np.nan_to_num((projected - observed).ravel(), nan=WILD_PX), -WILD_PX, WILD_PX),
            (segment - lengths[seg]) / SEGMENT_SIGMA_MM,
            # The adjustment cannot tell the rig's scale: hold the actor's mean segment where it started.
            [(lengths.mean() - scale_anchor) / 1.0],
        ])

    rows = 2 * len(observed) + len(seg) + 1
    columns = pose_count + 3 * count_p + len(BONE_INDEX)
    sparsity = lil_matrix((rows, columns), dtype=int)
    obs_rows = np.arange(len(observed))
    for axis in range(2):
        for c in range(1, count):
            mine = obs_rows[obs_c == c]
            for p in range(6):
                sparsity[2 * mine + axis, 6 * (c - 1) + p] = 1
        for p in range(3):
            sparsity[2 * obs_rows + axis, pose_count + 3 * obs_point + p] = 1
    seg_rows = 2 * len(observed) + np.arange(len(seg))
    for p in range(3):
        sparsity[seg_rows, pose_count + 3 * seg_a + p] = 1
        sparsity[seg_rows, pose_count + 3 * seg_b + p] = 1
    sparsity[seg_rows, pose_count + 3 * count_p + seg] = 1
    sparsity[rows - 1, pose_count + 3 * count_p + np.arange(len(BONE_INDEX))] = 1
    vector0 = np.concatenate([pose_vector(cameras), start_points[usable].ravel(), lengths0])
    # A bumped rig starts tens of pixels off: first with a wide robust scale so that those pixels
    # still pull, then with the narrow one so that a mislabelled ball does not.
    solution = None
    for scale in COARSE_TO_FINE_PX:
        solution = least_squares(residuals, vector0 if solution is None else solution.x,
                                 jac_sparsity=sparsity.tocsr(), loss="huber", f_scale=scale, x_scale="jac",
                                 method="trf", max_nfev=200)
    refined = with_poses(cameras, solution.x[:pose_count])
    placed = _place_like(refined, cameras)
    # Both over the joint-frames the adjustment used (the starting rig throws some others anywhere).
    before = _rms_per_camera(cameras, flat[:, usable], start_points[usable])
    after = _rms_per_camera(placed, flat[:, usable], triangulate(placed, flat[:, usable]).points)
    return Refinement(tuple(placed), before, after, solution.x[pose_count + 3 * count_p:], count_p)
