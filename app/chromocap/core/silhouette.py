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
        px, py, pz = local[:, 0], local[:, 1], local[:, 2]
        # The tangent cone: rays m with (m . P)^2 = |m|^2 (|P|^2 - r^2); on the plane z = 1, m = (x, y, 1),
        # a conic with quadratic part A = P_xy P_xy^T - apart I, linear part P_xy P_z and constant P_z^2 - apart.
        apart = (local**2).sum(axis=1) - radius_mm**2
        usable = (pz > radius_mm) & (apart > 0) & np.isfinite(local).all(axis=1)
        a00 = np.where(usable, px * px - apart, -1.0)
        a01 = np.where(usable, px * py, 0.0)
        a11 = np.where(usable, py * py - apart, -1.0)
        l0, l1 = px * pz, py * pz
        inverse_a = _inverse_2x2(np.stack([np.stack([a00, a01], -1), np.stack([a01, a11], -1)], -2))
        middle = -np.stack([inverse_a[:, 0, 0] * l0 + inverse_a[:, 0, 1] * l1,
                            inverse_a[:, 1, 0] * l0 + inverse_a[:, 1, 1] * l1], -1)  # the ellipse centre, normalised
        level = l0 * middle[:, 0] + l1 * middle[:, 1] + pz * pz - apart  # (x - m)^T A (x - m) = -level on the outline
        scale = 1.0 / np.where(usable, -level, np.nan)
        s00, s01, s11 = a00 * scale, a01 * scale, a11 * scale  # the outline's shape, normalised
        jacobian = _lens_jacobian(cam, middle)  # d pixel / d normalised
        inverse = _inverse_2x2(np.where(usable[:, None, None], jacobian, np.eye(2)))
        i00, i01, i10, i11 = inverse[:, 0, 0], inverse[:, 0, 1], inverse[:, 1, 0], inverse[:, 1, 1]
        # Q = inverse^T S inverse, written out: a stack of tiny matrix products costs far more.
        t00, t01 = s00 * i00 + s01 * i10, s00 * i01 + s01 * i11
        t10, t11 = s01 * i00 + s11 * i10, s01 * i01 + s11 * i11
        q01 = i00 * t01 + i10 * t11
        shapes[c] = np.stack([np.stack([i00 * t00 + i10 * t10, q01], -1),
                              np.stack([q01, i01 * t01 + i11 * t11], -1)], -2)
        centres[c] = np.where(usable[:, None], cam.distort_normalized(middle), np.nan)
        with np.errstate(divide="ignore", invalid="ignore"):
            ball = cam.distort_normalized(local[:, :2] / local[:, 2:3])
        shifts[c] = np.where(usable[:, None], ball - centres[c], np.nan)
    return shapes, centres, shifts


def _inverse_2x2(m: np.ndarray) -> np.ndarray:
    """(N, 2, 2) inverses (inf or NaN where singular)."""
    det = m[:, 0, 0] * m[:, 1, 1] - m[:, 0, 1] * m[:, 1, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        share = 1.0 / det
    adjugate = np.empty_like(m)
    adjugate[:, 0, 0] = m[:, 1, 1] * share
    adjugate[:, 0, 1] = -m[:, 0, 1] * share
    adjugate[:, 1, 0] = -m[:, 1, 0] * share
    adjugate[:, 1, 1] = m[:, 0, 0] * share
    return adjugate


def _lens_jacobian(cam: Camera, normalized: np.ndarray, step: float = 1e-6) -> np.ndarray:
    """(N, 2, 2) derivative of raw pixels with respect to ideal normalised coordinates."""
    base = cam.distort_normalized(normalized)
    columns = [(cam.distort_normalized(normalized + offset) - base) / step for offset in ([step, 0.0], [0.0, step])]
    return np.stack(columns, axis=-1)


def _fit_step(moments: np.ndarray, shape: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One Newton step of the known outline's centre, from the outline's moments.

    The centre c minimising the algebraic error of the conic Q around c makes
    g(c) = sum w ((p - c)^T Q (p - c) - 1) (p - c) over the outline points vanish;
    g and its derivative -2 sum w (p - c)(p - c)^T Q - (sum w e) I follow from the
    moments alone. moments : (M, 10) (`blobs.OUTLINE_MOMENTS`); shape : (M, 2, 2) Q;
    centre : (M, 2). Returns the step to subtract (M, 2), the derivative's
    determinant (M,), and g (M, 2).
    """
    s0, s_u, s_v, s_uu, s_uv, s_vv, s_uuu, s_uuv, s_uvv, s_vvv = moments.T
    a, b, d = shape[:, 0, 0], shape[:, 0, 1], shape[:, 1, 1]
    x, y = centre[:, 0], centre[:, 1]
    qc0, qc1 = a * x + b * y, b * x + d * y  # Q c
    cqc = x * qc0 + y * qc1
    # sum w e p and sum w e, with e = p^T Q p - 2 c^T Q p + c^T Q c - 1
    with_p_u = (a * s_uuu + 2 * b * s_uuv + d * s_uvv) - 2 * (s_uu * qc0 + s_uv * qc1) + (cqc - 1) * s_u
    with_p_v = (a * s_uuv + 2 * b * s_uvv + d * s_vvv) - 2 * (s_uv * qc0 + s_vv * qc1) + (cqc - 1) * s_v
    with_c = (a * s_uu + 2 * b * s_uv + d * s_vv) - 2 * (qc0 * s_u + qc1 * s_v) + (cqc - 1) * s0
    g_u, g_v = with_p_u - x * with_c, with_p_v - y * with_c
    # sum w (p - c)(p - c)^T
    m00 = s_uu - 2 * s_u * x + s0 * x * x
    m01 = s_uv - s_u * y - s_v * x + s0 * x * y
    m11 = s_vv - 2 * s_v * y + s0 * y * y
    j00 = -2 * (m00 * a + m01 * b) - with_c
    j01 = -2 * (m00 * b + m01 * d)
    j10 = -2 * (m01 * a + m11 * b)
    j11 = -2 * (m01 * b + m11 * d) - with_c
    det = j00 * j11 - j01 * j10
    with np.errstate(divide="ignore", invalid="ignore"):
        step = np.stack([(j11 * g_u - j01 * g_v) / det, (j00 * g_v - j10 * g_u) / det], -1)
    return step, det, np.stack([g_u, g_v], -1)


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
    moments, shape = moments[usable], shapes[usable]
    centre = start[usable].copy()
    for _ in range(_NEWTON_STEPS):
        step, det, _ = _fit_step(moments, shape, centre)
        solvable = np.abs(det) > 1e-12
        step = np.where(solvable[:, None], step, 0.0)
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
        # The outline's smaller semi-axis: 1 / sqrt of Q's larger eigenvalue.
        a, b, d = shapes[..., 0, 0], shapes[..., 0, 1], shapes[..., 1, 1]
        radius_px = 1.0 / np.sqrt((a + d) / 2 + np.sqrt(((a - d) / 2) ** 2 + b * b))
        near = np.linalg.norm(refit - free_centres, axis=-1) < radius_px / 3
    keep = near & np.isfinite(refit).all(axis=-1)
    return np.where(keep[..., None], refit, free_centres)
