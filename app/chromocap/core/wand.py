"""Camera poses and scale from a wand of two balls waved through the capture volume.

As commercial optical systems do it: every camera sees the two balls from its
own side, so no pair of cameras needs to see one flat target at once. The
relative pose of each camera pair follows from the essential matrix of the
balls they both see; the pairs are chained from camera 1 into one rig; then
one bundle adjustment refines every camera pose and every ball position, with
the wand's length holding the scale.

Poses come out in camera 1's frame (camera 1 at the origin looking along +Z);
the floor step (`core.floor`) then puts the world on the floor.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix

from chromocap.core.camera import Camera, matrix_to_rodrigues, rodrigues_to_matrix
from chromocap.core.triangulation import triangulate

MIN_SHARED_FRAMES = 15
"""A camera pair must see both balls together in this many frames for its essential matrix."""

ESSENTIAL_THRESHOLD_PX = 1.5
"""RANSAC inlier threshold for the essential matrix, in pixels of the cameras' focal length."""

LENGTH_SIGMA_MM = 1.0
"""How hard the wand's length is held in the adjustment: one millimetre weighs like one pixel."""

OUTLIER_PX = 3.0
OUTLIER_FACTOR = 6.0
"""After a first fit, an observation erring by more than OUTLIER_PX and OUTLIER_FACTOR times the
median error is taken for something else than the wand ball and left out of the second fit."""

ROBUST_SCALE_PX = 2.0
"""Residuals beyond this (pixels) count less and less (Huber): a ball mistaken for another is not fatal."""


class WandError(ValueError):
    """The wand footage cannot give the rig's poses (too few shared views, cameras not linked)."""


@dataclass(frozen=True)
class WandFit:
    """The rig's poses from wand footage.

    cameras : the cameras with their fitted poses (camera 1's frame, millimetres).
    balls : (F, 2, 3) fitted ball centres, NaN in frames not used.
    rms_px : (C,) RMS reprojection error of each camera's wand observations.
    views : (C,) wand-ball observations each camera contributed.
    lengths : (F,) distance between the two fitted balls, NaN where not used.
    """

    cameras: tuple[Camera, ...]
    balls: np.ndarray
    rms_px: np.ndarray
    views: np.ndarray
    lengths: np.ndarray

    @property
    def length_mean_mm(self) -> float:
        return float(np.nanmean(self.lengths))

    @property
    def length_spread_mm(self) -> float:
        """Standard deviation of the wand's length over the take."""
        return float(np.nanstd(self.lengths))


def _normalized(cameras: Sequence[Camera], pixels: np.ndarray) -> np.ndarray:
    """(C, F, 2, 2) raw pixels -> ideal normalised coordinates."""
    return np.stack([cam.undistort_points(p.reshape(-1, 2)).reshape(p.shape) for cam, p in zip(cameras, pixels,
                                                                                                  strict=True)])


def _relative_pose(first: np.ndarray, second: np.ndarray, focal: float) -> tuple[np.ndarray, np.ndarray]:
    """Rotation and unit translation taking camera `first`'s coordinates to `second`'s.

    first, second : (N, 2) normalised coordinates of the same balls.
    """
    essential, inliers = cv2.findEssentialMat(first, second, np.eye(3), method=cv2.RANSAC, prob=0.9999,
                                              threshold=ESSENTIAL_THRESHOLD_PX / focal)
    if essential is None or essential.shape != (3, 3):
        raise WandError("the wand views of two cameras do not fit one geometry")
    _, rotation, translation, _ = cv2.recoverPose(essential, first, second, np.eye(3), mask=inliers)
    return rotation, translation.ravel()


def _shared(seen: np.ndarray, a: int, b: int) -> np.ndarray:
    """(F, 2) bool: ball observations that cameras a and b both have."""
    return seen[a] & seen[b]


def initial_poses(cameras: Sequence[Camera], pixels: np.ndarray, length_mm: float) -> list[Camera]:
    """A first guess of every camera's pose from the wand, in camera 1's frame.

    cameras : the cameras with their intrinsics (their poses are ignored).
    pixels : (C, F, 2, 2) raw pixels of the two balls, NaN where a camera misses one.
    The cameras are linked pair by pair from camera 1, always through the pair
    that shares the most wand views; each link's scale comes from the wand's length.
    Raises WandError when some camera shares too few views with the others.
    """
    count = len(cameras)
    normalized = _normalized(cameras, pixels)
    seen = np.all(np.isfinite(pixels), axis=-1)  # (C, F, 2)
    posed: dict[int, tuple[np.ndarray, np.ndarray]] = {0: (np.eye(3), np.zeros(3))}
    while len(posed) < count:
        links = [(int(_shared(seen, a, b).all(axis=1).sum()), a, b) for a in posed for b in range(count)
                 if b not in posed]
        shared, a, b = max(links)
        if shared < MIN_SHARED_FRAMES:
            missing = sorted(set(range(count)) - set(posed))
            raise WandError(f"camera {cameras[missing[0]].name} sees both wand balls together with another camera "
                            f"in only {shared} frames (at least {MIN_SHARED_FRAMES} needed)")
        both = _shared(seen, a, b).all(axis=1)
        first = normalized[a][both].reshape(-1, 2)
        second = normalized[b][both].reshape(-1, 2)
        rotation, direction = _relative_pose(first, second, float(cameras[b].matrix[0, 0]))
        # Triangulate with a unit baseline: the wand's apparent length gives the scale.
        pair = [Camera("a", cameras[a].size, np.eye(3)),
                Camera("b", cameras[b].size, np.eye(3), rotation=matrix_to_rodrigues(rotation), translation=direction)]
        ends = triangulate(pair, np.stack([first, second])).points.reshape(-1, 2, 3)
        apparent = np.nanmedian(np.linalg.norm(ends[:, 0] - ends[:, 1], axis=-1))
        scale = length_mm / apparent
        rot_a, trans_a = posed[a]
        posed[b] = (rotation @ rot_a, rotation @ trans_a + scale * direction)
    return [replace(cam, rotation=matrix_to_rodrigues(posed[c][0]), translation=posed[c][1])
            for c, cam in enumerate(cameras)]


def pose_vector(cameras: Sequence[Camera]) -> np.ndarray:
    """The poses of every camera but the first, packed for `least_squares`: (6 (C - 1),) rvec, tvec each."""
    return np.concatenate([np.concatenate([cam.rotation, cam.translation]) for cam in cameras[1:]])


def with_poses(cameras: Sequence[Camera], vector: np.ndarray) -> list[Camera]:
    """The cameras with the poses of `pose_vector`'s packing (the first camera unchanged)."""
    poses = vector.reshape(-1, 6)
    return [cameras[0]] + [replace(cam, rotation=p[:3], translation=p[3:]) for cam, p in zip(cameras[1:], poses,
                                                                                               strict=True)]


INTRINSIC_PRIOR = np.array([0.01, 0.01, 5.0, 5.0, 0.05, 0.05])
"""How far the joint adjustment may move a lens from where its board put it (one sigma): fx and fy
as a share of themselves, the principal point in pixels, k1 and k2 as they are."""


def _intrinsics_vector(cam: Camera) -> np.ndarray:
    m, d = cam.matrix, cam.distortion
    return np.array([m[0, 0], m[1, 1], m[0, 2], m[1, 2], d[0], d[1]])


def _with_intrinsics(cam: Camera, values: np.ndarray) -> Camera:
    matrix = cam.matrix.copy()
    matrix[0, 0], matrix[1, 1], matrix[0, 2], matrix[1, 2] = values[:4]
    distortion = cam.distortion.copy()
    distortion[:2] = values[4:]
    return replace(cam, matrix=matrix, distortion=distortion)


def adjust(cameras: Sequence[Camera], pixels: np.ndarray, length_mm: float, refine_lenses: bool = False) -> WandFit:
    """Bundle adjustment of every camera pose but camera 1's and every ball position.

    Minimises the reprojection error in raw pixels through each camera's full
    lens model (robust Huber loss) together with the wand's length; camera 1
    stays where it is and the length fixes the scale, so nothing floats. With
    `refine_lenses`, each camera's fx, fy, principal point, k1 and k2 are
    refined too, held near their starting values by `INTRINSIC_PRIOR` (the
    wand's hundreds of views per camera sharpen what a board left weak).
    cameras : starting poses (e.g. from `initial_poses`); pixels : (C, F, 2, 2).
    """
    count, frames = len(cameras), pixels.shape[1]
    seen = np.all(np.isfinite(pixels), axis=-1)
    start = triangulate(cameras, pixels.reshape(count, -1, 2))
    ball_points = start.points.reshape(frames, 2, 3)
    # Frames where both balls triangulate: each ball then has two views, and the length a meaning.
    used = np.all(np.isfinite(ball_points), axis=(1, 2))
    if used.sum() < MIN_SHARED_FRAMES:
        raise WandError(f"both wand balls are seen by two cameras in only {int(used.sum())} frames")
    frame_index = np.nonzero(used)[0]
    obs_c, obs_f, obs_k = np.nonzero(seen[:, frame_index])
    observed = pixels[obs_c, frame_index[obs_f], obs_k]  # (M, 2)
    ball_of_obs = obs_f * 2 + obs_k
    pose_count = 6 * (count - 1)
    lens_count = 6 * count if refine_lenses else 0
    lenses0 = np.stack([_intrinsics_vector(cam) for cam in cameras])
    sigma = np.tile(INTRINSIC_PRIOR, (count, 1))
    sigma[:, :2] *= lenses0[:, :2]
    count_b = 2 * len(frame_index)

    def rig_of(vector: np.ndarray) -> list[Camera]:
        rig = with_poses(cameras, vector[:pose_count])
        if refine_lenses:
            lenses = vector[pose_count: pose_count + lens_count].reshape(count, 6)
            rig = [_with_intrinsics(cam, values) for cam, values in zip(rig, lenses, strict=True)]
        return rig

    def residuals(vector: np.ndarray) -> np.ndarray:
        rig = rig_of(vector)
        balls = vector[pose_count + lens_count:].reshape(-1, 3)
        projected = np.empty_like(observed)
        for c, cam in enumerate(rig):
            mine = obs_c == c
            projected[mine] = cam.project(balls[ball_of_obs[mine]])
        length = np.linalg.norm(balls[0::2] - balls[1::2], axis=-1)
        parts = [np.clip(np.nan_to_num((projected - observed).ravel(), nan=1e3), -1e3, 1e3),
                 (length - length_mm) / LENGTH_SIGMA_MM]
        if refine_lenses:
            lenses = vector[pose_count: pose_count + lens_count].reshape(count, 6)
            parts.append(((lenses - lenses0) / sigma).ravel())
        return np.concatenate(parts)

    rows_total = 2 * len(observed) + len(frame_index) + lens_count
    sparsity = lil_matrix((rows_total, pose_count + lens_count + 3 * count_b), dtype=int)
    rows = np.arange(len(observed))
    balls_at = pose_count + lens_count
    for axis in range(2):
        for c in range(count):
            mine = rows[obs_c == c]
            if c > 0:
                for p in range(6):
                    sparsity[2 * mine + axis, 6 * (c - 1) + p] = 1
            if refine_lenses:
                for p in range(6):
                    sparsity[2 * mine + axis, pose_count + 6 * c + p] = 1
        for p in range(3):
            sparsity[2 * rows + axis, balls_at + 3 * ball_of_obs + p] = 1
    length_rows = 2 * len(observed) + np.arange(len(frame_index))
    for k in range(2):
        for p in range(3):
            sparsity[length_rows, balls_at + 3 * (2 * np.arange(len(frame_index)) + k) + p] = 1
    if refine_lenses:
        prior_rows = 2 * len(observed) + len(frame_index) + np.arange(lens_count)
        sparsity[prior_rows, pose_count + np.arange(lens_count)] = 1
    start_vector = np.concatenate([pose_vector(cameras), lenses0.ravel() if refine_lenses else np.empty(0),
                                   ball_points[frame_index].ravel()])
    solution = least_squares(residuals, start_vector, jac_sparsity=sparsity.tocsr(), loss="huber",
                             f_scale=ROBUST_SCALE_PX, x_scale="jac", method="trf", max_nfev=200)
    rig = rig_of(solution.x)
    balls = np.full((frames, 2, 3), np.nan)
    balls[frame_index] = solution.x[balls_at:].reshape(-1, 2, 3)
    error = residuals(solution.x)[: 2 * len(observed)].reshape(-1, 2)
    squared = (error**2).sum(axis=1)
    rms = np.array([np.sqrt(squared[obs_c == c].mean()) if (obs_c == c).any() else np.nan for c in range(count)])
    views = np.bincount(obs_c, minlength=count)
    return WandFit(tuple(rig), balls, rms, views, np.linalg.norm(balls[:, 0] - balls[:, 1], axis=-1))


def calibrate_wand(cameras: Sequence[Camera], pixels: np.ndarray, length_mm: float,
                   refine_lenses: bool = False) -> WandFit:
    """Poses of every camera and the wand's path from wand footage alone (no starting guess).

    cameras : intrinsics per camera; pixels : (C, F, 2, 2) raw pixels of the two
    balls, NaN where unseen; refine_lenses : refine the intrinsics jointly (see `adjust`).
    Raises WandError when the footage cannot tie the rig together.
    """
    if length_mm <= 0:
        raise WandError("the wand length must be positive")
    fit = adjust(initial_poses(cameras, pixels, length_mm), pixels, length_mm)
    # A speck or another ball taken for a wand ball now and then: drop what the
    # rig contradicts and adjust again.
    errors = reprojection_errors(fit, pixels)
    typical = np.nanmedian(errors)
    wrong = errors > max(OUTLIER_PX, OUTLIER_FACTOR * typical)
    if wrong.any():
        cleaned = pixels.copy()
        cleaned[wrong] = np.nan
        pixels = cleaned
    if wrong.any() or refine_lenses:
        fit = adjust(fit.cameras, pixels, length_mm, refine_lenses)
    return fit


def reprojection_errors(fit: WandFit, pixels: np.ndarray) -> np.ndarray:
    """(C, F, 2) distance in pixels between each observed ball and its fitted position, NaN where none."""
    frames = fit.balls.shape[0]
    return np.stack([
        np.linalg.norm(cam.project(fit.balls.reshape(-1, 3)).reshape(frames, 2, 2) - observed, axis=-1)
        for cam, observed in zip(fit.cameras, pixels, strict=True)
    ])


def rotation_between_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Angle in degrees of the rotation taking Rodrigues vector `a`'s rotation to `b`'s."""
    relative = rodrigues_to_matrix(b) @ rodrigues_to_matrix(a).T
    return float(np.degrees(np.arccos(np.clip((np.trace(relative) - 1) / 2, -1.0, 1.0))))
