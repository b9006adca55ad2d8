"""Ball centres from silhouettes of known size.

A ball lit from one side shows a sharp silhouette edge on its lit side only;
a circle fitted to that arc alone can trade its radius against its centre,
and the centre slides towards the light. Once the ball has been triangulated,
its outline in each image is known but for its position: the tangent cone of
a sphere of the balls' physical size seen from that camera, an ellipse
(elongated away from the image centre) bent by the lens. Fitting only the
position of that known outline to the blob's outline points removes the slide.

The outline points are not kept; each blob keeps the weighted moments of its
silhouette points up to third order (`blobs.OUTLINE_MOMENTS`), which is all
the algebraic fit of a known conic needs.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from chromocap.core.camera import Camera

_NEWTON_STEPS = 6
_STEP_PX = 1e-3  # for the numerical Jacobian of the fit equations


def silhouette_shapes(
    cameras: Sequence[Camera], points: np.ndarray, radius_mm: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The outline of a ball of `radius_mm` at each point, as each camera images it.

    points : (N, 3) world millimetres (NaN allowed).
    Returns (shape, centre, shift), each per camera and point:
    shape (C, N, 2, 2) the matrix Q with (x - centre)^T Q (x - centre) = 1 on the
    outline, in raw pixels (the lens taken as locally linear); centre (C, N, 2)
    the outline's centre in raw pixels; shift (C, N, 2) the ball centre's image
    minus the outline's centre (the ellipse is not centred on it). NaN where a
    ball is behind a camera or not known.
    """
    points = np.asarray(points, float)
    count = len(points)
    shapes = np.full((len(cameras), count, 2, 2), np.nan)
    centres = np.full((len(cameras), count, 2), np.nan)
    shifts = np.full((len(cameras), count, 2), np.nan)
    for c, cam in enumerate(cameras):
        local = cam.to_camera(points)  # (N, 3)
        distance_sq = (local**2).sum(axis=1)
        # The tangent cone: rays m with (m . P)^2 = |m|^2 (|P|^2 - r^2); on the plane z = 1, m = (x, y, 1).
        apart = distance_sq - radius_mm**2
        conic = local[:, :, None] * local[:, None, :] - apart[:, None, None] * np.eye(3)
        quad, linear, constant = conic[:, :2, :2], conic[:, :2, 2], conic[:, 2, 2]
        usable = (local[:, 2] > radius_mm) & (apart > 0) & np.isfinite(local).all(axis=1)
        quad_safe = np.where(usable[:, None, None], quad, -np.eye(2))
        middle = -np.linalg.solve(quad_safe, linear[:, :, None])[:, :, 0]  # the ellipse centre, normalised
        level = (linear * middle).sum(axis=1) + constant  # (x - m)^T A (x - m) = -level on the outline
        shape_normalized = quad_safe / np.where(usable, -level, np.nan)[:, None, None]
        jacobian = _lens_jacobian(cam, middle)  # d pixel / d normalised
        inverse = np.linalg.inv(np.where(usable[:, None, None], jacobian, np.eye(2)))
        shapes[c] = np.einsum("nki,nkl,nlj->nij", inverse, shape_normalized, inverse)
        centres[c] = np.where(usable[:, None], cam.distort_normalized(middle), np.nan)
        with np.errstate(divide="ignore", invalid="ignore"):
            ball = cam.distort_normalized(local[:, :2] / local[:, 2:3])
        shifts[c] = np.where(usable[:, None], ball - centres[c], np.nan)
    return shapes, centres, shifts


def _lens_jacobian(cam: Camera, normalized: np.ndarray, step: float = 1e-6) -> np.ndarray:
    """(N, 2, 2) derivative of raw pixels with respect to ideal normalised coordinates."""
    base = cam.distort_normalized(normalized)
    columns = [(cam.distort_normalized(normalized + offset) - base) / step for offset in ([step, 0.0], [0.0, step])]
    return np.stack(columns, axis=-1)


def _moment_tensors(moments: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Split (M, 10) outline moments into sums of 1 (M,), p (M, 2), p p^T (M, 2, 2), p p p (M, 2, 2, 2)."""
    m = moments
    second = np.stack([np.stack([m[:, 3], m[:, 4]], -1), np.stack([m[:, 4], m[:, 5]], -1)], -2)
    third = np.empty((len(m), 2, 2, 2))
    third[:, 0, 0, 0] = m[:, 6]
    third[:, 0, 0, 1] = third[:, 0, 1, 0] = third[:, 1, 0, 0] = m[:, 7]
    third[:, 0, 1, 1] = third[:, 1, 0, 1] = third[:, 1, 1, 0] = m[:, 8]
    third[:, 1, 1, 1] = m[:, 9]
    return m[:, 0], m[:, 1:3], second, third


def _fit_equations(tensors: tuple[np.ndarray, ...], shape: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """sum w ((p - c)^T Q (p - c) - 1) (p - c) over the outline points, from their moments: zero at
    the centre c (M, 2) minimising the algebraic error of the conic Q (M, 2, 2) around c."""
    total, first, second, third = tensors
    qc = np.einsum("mij,mj->mi", shape, centre)
    cqc = (centre * qc).sum(-1)
    cubic = np.einsum("mij,mijk->mk", shape, third)  # sum w (p^T Q p) p
    trace = np.einsum("mij,mji->m", shape, second)  # sum w p^T Q p
    cross = np.einsum("mij,mj->mi", second, qc)  # sum w (c^T Q p) p
    along = (qc * first).sum(-1)  # sum w c^T Q p
    with_p = cubic - 2 * cross + cqc[:, None] * first - first
    with_c = trace - 2 * along + cqc * total - total
    return with_p - centre * with_c[:, None]


def fit_known_outlines(moments: np.ndarray, shapes: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Where each blob's outline of known shape sits, from the blob's outline moments.

    moments : (M, 10) about the blob's centroid (`blobs.OUTLINE_MOMENTS`);
    shapes : (M, 2, 2) the outline's Q in pixels (`silhouette_shapes`);
    start : (M, 2) first guess relative to the centroid (the free circle fit).
    Returns (M, 2) outline centres relative to the centroid, NaN where the fit
    has no answer (no moments, no shape, or no convergence).
    """
    moments = np.asarray(moments, float)
    usable = np.isfinite(moments).all(axis=1) & np.isfinite(shapes).all(axis=(1, 2)) & np.isfinite(start).all(axis=1)
    out = np.full(start.shape, np.nan)
    if not usable.any():
        return out
    tensors = _moment_tensors(moments[usable])
    shape = shapes[usable]
    centre = start[usable].copy()
    for _ in range(_NEWTON_STEPS):
        value = _fit_equations(tensors, shape, centre)
        jacobian = np.stack([
            (_fit_equations(tensors, shape, centre + offset) - value) / _STEP_PX
            for offset in ([_STEP_PX, 0.0], [0.0, _STEP_PX])
        ], axis=-1)
        solvable = np.abs(np.linalg.det(jacobian)) > 1e-12
        step = np.zeros_like(centre)
        step[solvable] = np.linalg.solve(jacobian[solvable], value[solvable][:, :, None])[:, :, 0]
        centre = centre - step
    converged = np.isfinite(centre).all(axis=1) & (np.abs(step).max(axis=1) < 1e-3) & solvable
    out[np.nonzero(usable)[0][converged]] = centre[converged]
    return out


def refit_centres(
    cameras: Sequence[Camera], points: np.ndarray, free_centres: np.ndarray, centroids: np.ndarray,
    moments: np.ndarray, radius_mm: float,
) -> np.ndarray:
    """Ball centres in every view from outlines of the balls' known size around triangulated points.

    points : (N, 3) world millimetres; free_centres, centroids : (C, N, 2) raw pixels of the
    free circle fit and the blob centroid; moments : (C, N, 10) outline moments (NaN where none).
    Returns (C, N, 2) the image of each ball's centre: from the known outline where it fits, the
    free fit elsewhere (no moments, or the known outline would move the centre by more than a
    third of the ball's radius: a merged or cut blob).
    """
    count_c, count = free_centres.shape[:2]
    shapes, _, shifts = silhouette_shapes(cameras, points, radius_mm)
    start = (free_centres - centroids).reshape(-1, 2) - shifts.reshape(-1, 2)
    fitted = fit_known_outlines(moments.reshape(-1, moments.shape[-1]), shapes.reshape(-1, 2, 2), start)
    refit = centroids + fitted.reshape(count_c, count, 2) + shifts
    with np.errstate(invalid="ignore"):
        radius_px = 1.0 / np.sqrt(np.linalg.eigvalsh(np.where(np.isfinite(shapes), shapes, 1.0))[..., 1])
        near = np.linalg.norm(refit - free_centres, axis=-1) < radius_px / 3
    keep = near & np.isfinite(refit).all(axis=-1)
    return np.where(keep[..., None], refit, free_centres)
