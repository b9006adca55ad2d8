"""Triangulation of labelled 2D points from every camera that sees them.

Linear DLT on undistorted coordinates gives a start; Gauss-Newton then
minimises the reprojection error in raw pixels through the full lens model.
With three or more views, a view whose error stands far above the others is
dropped and the point solved again.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from chromocap.core.camera import Camera, Rig
from chromocap.core.linalg import solve_symmetric_3x3

OUTLIER_PX = 4.0
"""A view is an outlier candidate when its reprojection error exceeds this."""
SPREAD_RMS_PX = 2.0
"""Three or more views missing their point by this much (RMS), none by `OUTLIER_PX`: one of them may be another
ball's, the point pulled off between them (a hidden wrist's view given the hip ball in front of it: 2.0-3.1 px,
the point 18-29 mm off) ..."""
SPREAD_CLEAR = 3.0
"""... and it is left out where the others, without it, miss their point this many times less than the views
left when any other is left out."""


@dataclass(frozen=True)
class Triangulation:
    """Triangulated points.

    points : (N, 3) world millimetres, NaN where fewer than two views remain.
    errors : (N,) RMS reprojection error over the views used, pixels (NaN likewise).
    views : (N, C) bool, the cameras each point was solved from.
    """

    points: np.ndarray
    errors: np.ndarray
    views: np.ndarray


def _zero_nan(values: np.ndarray) -> np.ndarray:
    """`values` with NaN (no view, or behind a camera) as 0: np.nan_to_num without its cost per call."""
    return np.where(np.isnan(values), 0.0, values)


def _dlt(cameras: Sequence[Camera] | Rig, normalized: np.ndarray, weights: np.ndarray, weighted: bool = True,
         ) -> np.ndarray:
    """Linear triangulation. normalized (C, N, 2), weights (C, N), 0 for no view -> (N, 3),
    NaN where fewer than two views (or exactly parallel rays). With `weighted` False the
    weights are only views or none (bool, or 0 and 1)."""
    poses = Rig.of(cameras).poses  # (C, 3, 4)
    # Each view gives two rows, x * P3 - P1 and y * P3 - P2: (C, N, 2, 4), whose
    # product with (X, 1) should vanish; their least squares in X is a 3x3 system.
    rows = _zero_nan(normalized)[..., None] * poses[:, None, 2:3, :] - poses[:, None, :2, :]
    rows *= (np.sqrt(weights) if weighted else weights)[..., None, None]
    count_c, count = rows.shape[:2]
    rows = rows.transpose(1, 0, 2, 3).reshape(count, 2 * count_c, 4)
    gram = rows.transpose(0, 2, 1) @ rows  # (N, 4, 4)
    fixed = (weights > 0).sum(axis=0) >= 2
    system = np.where(fixed[:, None, None], gram[:, :3, :3], np.eye(3))
    points = solve_symmetric_3x3(system, -gram[:, :3, 3])
    return np.where(fixed[:, None] & np.isfinite(points).all(axis=1, keepdims=True), points, np.nan)


def _refine(
    rig: Rig, pixels: np.ndarray, weights: np.ndarray, points: np.ndarray,
    iterations: int = 6,
) -> np.ndarray:
    """Gauss-Newton on weighted raw-pixel reprojection error, all points at once.

    A point stops once its step falls under a micrometre; the rest go on, so
    that the last rounds cost only the few points still moving.
    """
    points = points.copy()
    active = np.arange(len(points))
    weight = np.sqrt(weights)[..., None]
    target = _zero_nan(pixels)
    for _ in range(iterations):
        base, jac = rig.project_with_jacobian(points[active])
        w = weight[:, active]
        residual = _zero_nan(base - target[:, active]) * w  # (C, N, 2)
        # Each point's 2C residuals and their (2C, 3) Jacobian, for its normal equations.
        count_c, count = residual.shape[:2]
        jac = (_zero_nan(jac) * w[..., None]).transpose(1, 0, 2, 3).reshape(count, 2 * count_c, 3)
        jac_t = jac.transpose(0, 2, 1)
        jtj = jac_t @ jac + 1e-9 * np.eye(3)
        jtr = (jac_t @ residual.transpose(1, 0, 2).reshape(count, 2 * count_c, 1))[..., 0]
        delta = solve_symmetric_3x3(jtj, -jtr)
        # A point projecting to infinity (on a camera's focal plane), or a singular system, takes no step.
        step = np.where(np.isfinite(delta), delta, 0.0)
        points[active] += step
        active = active[np.abs(step).max(axis=1) >= 1e-3]
        if not len(active):
            break
    return points


def _view_errors(rig: Rig, pixels: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(C, N) reprojection distance of each view, pixels."""
    return np.linalg.norm(rig.project(points) - pixels, axis=-1)


def _solve(cameras: Sequence[Camera], rig: Rig, pixels: np.ndarray, views: np.ndarray, weights: np.ndarray,
           ) -> np.ndarray:
    weights = np.where(views, weights, 0.0)
    normalized = np.stack([cam.undistort_points(pixels[c]) for c, cam in enumerate(cameras)])
    start = _dlt(rig, normalized, weights)
    start = np.where(np.isfinite(start), start, 0.0)
    return _refine(rig, pixels, weights, start)


def _drop_outlier_views(
    cameras: Sequence[Camera], rig: Rig, pixels: np.ndarray, views: np.ndarray, weights: np.ndarray,
    points: np.ndarray, outlier_px: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Leave-one-out: drop the one view that explains a large reprojection error, or a moderate one spread over
    all views (`SPREAD_RMS_PX`) where leaving that view out fits far better than leaving out any other."""
    err = np.where(views, _view_errors(rig, pixels, points), 0.0)
    many = views.sum(0) >= 3
    large = many & (err.max(0) > outlier_px)
    with np.errstate(invalid="ignore", divide="ignore"):
        spread = many & ~large & (np.sqrt((err**2).sum(0) / views.sum(0)) > SPREAD_RMS_PX)
    suspect = large | spread
    if not suspect.any():
        return points, views
    idx = np.nonzero(suspect)[0]
    best_err = np.full(len(idx), np.inf)
    second_err = np.full(len(idx), np.inf)
    best_cam = np.full(len(idx), -1)
    best_points = points[idx].copy()
    for c in range(len(cameras)):
        trial_views = views[:, idx].copy()
        can = trial_views[c].copy()
        if not can.any():
            continue
        trial_views[c] = False
        trial_pixels = pixels[:, idx].copy()
        trial_pixels[~trial_views] = np.nan
        trial = _solve(cameras, rig, trial_pixels, trial_views, weights[:, idx])
        trial_err = np.where(trial_views, _view_errors(rig, trial_pixels, trial), 0.0).max(0)
        better = can & (trial_err < best_err)
        second_err = np.where(better, best_err, np.where(can, np.minimum(second_err, trial_err), second_err))
        best_err[better] = trial_err[better]
        best_cam[better] = c
        best_points[better] = trial[better]
    accept = (best_cam >= 0) & (best_err <= outlier_px)
    accept &= large[idx] | (best_err * SPREAD_CLEAR <= second_err)
    points = points.copy()
    views = views.copy()
    points[idx[accept]] = best_points[accept]
    views[best_cam[accept], idx[accept]] = False
    return points, views


def triangulate(
    cameras: Sequence[Camera], pixels: np.ndarray, outlier_px: float = OUTLIER_PX,
    weights: np.ndarray | None = None,
) -> Triangulation:
    """Triangulate points seen by two or more cameras.

    Parameters
    ----------
    cameras : the C cameras, in the order of `pixels`' first axis.
    pixels : (C, N, 2) raw image pixels, NaN where a camera has no point.
    weights : (C, N) relative trust in each view (e.g. lower for a partly
        hidden ball), 1 where omitted.
    outlier_px : with three or more views and a view erring by more than
        this, the view whose removal leaves the others all within it is dropped.

    Returns
    -------
    Triangulation with points NaN where fewer than two views were available.
    """
    pixels = np.asarray(pixels, float)
    count = pixels.shape[1]
    views = np.all(np.isfinite(pixels), axis=-1)
    points = np.full((count, 3), np.nan)
    errors = np.full(count, np.nan)
    weights = np.ones(views.shape) if weights is None else np.clip(np.nan_to_num(weights), 1e-6, None)
    solvable = views.sum(0) >= 2
    if solvable.any():
        sub_pixels = pixels[:, solvable]
        sub_views = views[:, solvable]
        sub_weights = weights[:, solvable]
        rig = Rig.of(cameras)
        sub_points = _solve(cameras, rig, sub_pixels, sub_views, sub_weights)
        sub_points, sub_views = _drop_outlier_views(
            cameras, rig, sub_pixels, sub_views, sub_weights, sub_points, outlier_px,
        )
        err = np.where(sub_views, _view_errors(rig, sub_pixels, sub_points), 0.0)
        rms = np.sqrt((err**2).sum(0) / sub_views.sum(0))
        points[solvable] = sub_points
        errors[solvable] = rms
        views = views.copy()
        views[:, solvable] = sub_views
    views[:, ~solvable] = False
    return Triangulation(points, errors, views.T.copy())


def join_triangulations(parts: Sequence[Triangulation]) -> Triangulation:
    """The triangulations of consecutive runs of points, as one of all the points in order."""
    return Triangulation(*(np.concatenate([getattr(part, name) for part in parts])
                           for name in ("points", "errors", "views")))


def triangulate_normalized(cameras: Sequence[Camera] | Rig, normalized: np.ndarray) -> np.ndarray:
    """Fast linear (DLT) triangulation of already undistorted points, no refinement.

    normalized : (C, N, 2) ideal normalised coordinates (see `Camera.undistort_points`),
        NaN where a camera has no point.
    Returns (N, 3) millimetres, NaN where fewer than two cameras have the point.
    """
    normalized = np.asarray(normalized, float)
    return _dlt(cameras, normalized, np.isfinite(normalized).all(axis=-1), weighted=False)


def normalized_errors(cameras: Sequence[Camera] | Rig, normalized: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(C, N) distance between each undistorted view and the point, in pixels of
    that camera's focal length (NaN where no view)."""
    rig = Rig.of(cameras)
    local = rig.to_cameras(points)
    with np.errstate(divide="ignore", invalid="ignore"):
        ideal = local[..., :2] / local[..., 2:3]
    offset = ideal - normalized
    return np.sqrt((offset * offset).sum(axis=-1)) * rig.matrices[:, 0, 0, None]


VIEW_SIGMA_PX = 0.3
"""Spread of a whole ball's centre in its view, pixels: the views the triangulation used that show at least 95 % of
their ball sat 0.28-0.38 px RMS from its true image on random rigs 1-160 (balls of 3 to 8 px radius); at 60-80 %
shown, 0.43-0.69 px, as the weights' 1 / share predicts."""


def point_information(cameras: Sequence[Camera] | Rig, points: np.ndarray, views: np.ndarray, weights: np.ndarray,
                      sigma_px: float = VIEW_SIGMA_PX) -> np.ndarray:
    """How well the views pin down each triangulated point: the inverse of its covariance.

    points : (N, 3) millimetres (NaN where unsolved); views : (N, C) bool, the views each was solved from;
    weights : (C, N) each view's trust as in `triangulate` (a view's spread is `sigma_px` / sqrt(weight)).
    Returns (N, 3, 3) in 1/mm^2, zero where unsolved. Two views nearly in line, or far and partly hidden
    balls, leave a point little information along some direction.
    """
    _, jacobian = Rig.of(cameras).project_with_jacobian(_zero_nan(np.asarray(points, float)))  # (C, N, 2, 3)
    jacobian = _zero_nan(jacobian)
    trust = np.where(views.T, np.clip(_zero_nan(weights), 0.0, None), 0.0) / sigma_px**2  # (C, N)
    return np.einsum("cn,cnki,cnkj->nij", trust, jacobian, jacobian)
