"""Ball centres from silhouettes of known size.

A ball lit from one side shows a sharp silhouette edge on its lit side only;
a circle fitted to that arc alone can trade its radius against its centre,
and the centre slides towards the light. Once the ball has been triangulated,
its outline in each image is known but for its position: the tangent cone of
a sphere of the balls' physical size seen from that camera, an ellipse
(elongated away from the image centre) bent by the lens. Fitting only the
position of that known outline to the blob's outline points removes the slide.

Each blob keeps the weighted moments of its silhouette points up to third
order (`blobs.OUTLINE_MOMENTS`), which is all the algebraic fit of a known
conic needs, and its outline points (`blobs.Outlines`): where part of a ball
is hidden, behind a limb, another ball or the image's edge, the edge of what
hides it is as sharp as the silhouette and pulls that fit off the centre by
a good part of a radius. `fit_hidden_outlines` fits the known outline to the
silhouette alone: points inside the outline cost little, points outside
much.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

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


HIDDEN_EDGE_PX = 1.0
"""An outline point this far inside a ball's known outline is no part of its silhouette (an occluder's edge,
a shading terminator): it costs the fit no more however far inside it lies."""
CONTAINED_PX = 1.0
"""A blob's outline reaches at most this far outside its ball's outline (a pixel's edge, blur); beyond, it
pushes the outline out."""
PRIOR_PULL = 0.02
"""How hard the triangulated point's image holds the fitted outline, per unit of outline weight, per squared
pixel: enough to choose between the two sides a sliver of a ball could be the edge of, too little to move a
well-seen outline."""
SEARCH_STEPS = np.linspace(-1.0, 1.0, 9)
"""Starting centres tried for a partly hidden ball's outline, across its blob's short axis, in ball radii
from the blob's middle: a sliver of a ball fits an outline either side of it (five starts on each of three
lines across the blob were too few: a take's RMS 4.5 mm against 3.6)."""
SEARCH_HIDDEN = 0.1
"""The starts are tried where this share of the outline's weight or more lies inside the outline first fitted."""
AMBIGUOUS_REACH = 0.5
AMBIGUOUS_COST = 1.0
"""A fit that a start `AMBIGUOUS_REACH` ball radii away or more matches within this cost (about a sharp outline
point's worth) is not taken: on ten takes the 116 views (of 21,000) so fitted erred by 2.7 px RMS, by 2.4 px as
they were."""
_ROBUST_STEPS = 10
SETTLED_PX = 1e-2
"""A fit has settled once its step is this short, pixels (a hundredth of a pixel: the centres' errors are tenths)."""


def outline_radii(shapes: np.ndarray) -> np.ndarray:
    """(M,) the mean radius in pixels of each outline (M, 2, 2) Q (`silhouette_shapes`)."""
    return np.sqrt(2.0 / (shapes[:, 0, 0] + shapes[:, 1, 1]))


@dataclass(frozen=True)
class _ViewOutlines:
    """Several views' outline points and each point's view's known outline, point by point (numpy's gathers
    per point cost more than the arithmetic, so they are made once).

    u, v : (P,) pixels from the blob's centroid; weights : (P,); a, b, d : (P,) the view's Q; radius : (P,)
    the view's outline radius, pixels; counts : (M,) points per view.
    """

    u: np.ndarray
    v: np.ndarray
    weights: np.ndarray
    a: np.ndarray
    b: np.ndarray
    d: np.ndarray
    radius: np.ndarray
    counts: np.ndarray

    @classmethod
    def of(cls, points: np.ndarray, weights: np.ndarray, counts: np.ndarray, shapes: np.ndarray,
           radii: np.ndarray) -> _ViewOutlines:
        def each(values: np.ndarray) -> np.ndarray:
            return np.repeat(values, counts)

        # Single precision: a thousandth of a pixel is far below what the fit needs, and half the memory to stream.
        return cls(*(np.asarray(a, np.float32) for a in (points[:, 0], points[:, 1], weights, each(shapes[:, 0, 0]),
                                                          each(shapes[:, 0, 1]), each(shapes[:, 1, 1]), each(radii))),
                   counts)

    def part(self, views: np.ndarray) -> _ViewOutlines:
        """The outlines of `views` (M' increasing indices) alone."""
        chosen = np.zeros(len(self.counts), bool)
        chosen[views] = True
        keep = np.repeat(chosen, self.counts)
        return _ViewOutlines(*(getattr(self, name)[keep] for name in ("u", "v", "weights", "a", "b", "d", "radius")),
                             self.counts[views])

    @cached_property
    def starts(self) -> np.ndarray:
        """(M,) each view's first point."""
        return np.cumsum(self.counts) - self.counts

    def sums(self, values: np.ndarray) -> np.ndarray:
        """(M,) each view's sum of per-point `values`."""
        return np.add.reduceat(values, self.starts)

    def offsets(self, centres: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Each point's offset (du, dv) from its view's centre `centres` (M, 2), Q (p - c) as (qu, qv)."""
        here = centres.astype(np.float32)
        du = self.u - np.repeat(here[:, 0], self.counts)
        dv = self.v - np.repeat(here[:, 1], self.counts)
        return du, dv, self.a * du + self.b * dv, self.b * du + self.d * dv

    def distances(self, centres: np.ndarray) -> np.ndarray:
        """Each point's distance outside its view's known outline centred at `centres` (M, 2), pixels
        (negative inside)."""
        du, dv, qu, qv = self.offsets(centres)
        return (np.sqrt(np.maximum(du * qu + dv * qv, 0.0)) - 1.0) * self.radius

    def costs(self, centres: np.ndarray, prior: np.ndarray, pull: np.ndarray) -> np.ndarray:
        """(M,) the fit's cost of each view's known outline centred at `centres`, held to `prior` (M, 2) by
        `pull` (M,) per squared pixel."""
        off = self.distances(centres)
        out = np.maximum(off - CONTAINED_PX, 0.0)
        squared = off * off
        fit = np.where(off > -HIDDEN_EDGE_PX, squared, HIDDEN_EDGE_PX**2)
        return self.sums(fit * self.weights + out * out) + pull * ((centres - prior) ** 2).sum(axis=1)


def fit_hidden_outlines(
    points: np.ndarray, weights: np.ndarray, counts: np.ndarray, shapes: np.ndarray, start: np.ndarray,
    prior: np.ndarray,
) -> np.ndarray:
    """Where each ball's outline of known shape sits, from its blob's outline points, where part of the ball
    may be hidden (behind a limb, another ball, the image's edge) or in shadow.

    The outline points on the ball's silhouette lie on the known outline; the others (the edge of what hides
    it, a shading terminator) lie inside it, and no point of the blob lies outside it. So a point inside the
    outline costs its squared distance up to `HIDDEN_EDGE_PX` and no more; a point outside costs its squared
    distance, and beyond `CONTAINED_PX` more still, whatever its weight; and the triangulated point's image
    holds the outline gently (`PRIOR_PULL`). Where much of the outline lies inside the one fitted from
    `start` (`SEARCH_HIDDEN`), starts across the blob are tried (`SEARCH_STEPS`) and the cheapest is fitted.

    points : (P, 2) pixels from each blob's centroid, view after view; weights : (P,) 0-1 (`Outlines`);
    counts : (M,) points per view, at least 3; shapes : (M, 2, 2) the outlines' Q in pixels
    (`silhouette_shapes`); start, prior : (M, 2) the outline's centre as fitted before and as the
    triangulated point images it, pixels from the centroid.
    Returns (M, 2) outline centres from the centroid, NaN where the fit did not settle.
    """
    radii = outline_radii(shapes)
    lines = _ViewOutlines.of(points, weights, counts, shapes, radii)
    pull = PRIOR_PULL * lines.sums(lines.weights)
    centres, settled = _settle(lines, start, prior, pull)
    inside = lines.sums(lines.weights * (lines.distances(centres) <= -HIDDEN_EDGE_PX))
    chosen = np.nonzero((inside >= SEARCH_HIDDEN * lines.sums(lines.weights)) | ~settled)[0]
    if not len(chosen):
        return np.where(settled[:, None], centres, np.nan)
    some, chosen_prior, chosen_pull = lines.part(chosen), prior[chosen], pull[chosen]
    trials = [np.where(settled[chosen, None], centres[chosen], start[chosen]), chosen_prior,
              *_starts_across(some, radii[chosen])]
    costs = np.stack([some.costs(trial, chosen_prior, chosen_pull) for trial in trials])  # (T, M')
    trials = np.stack(trials)  # (T, M', 2)
    best = trials[np.argmin(costs, axis=0), np.arange(len(chosen))]
    fitted, fitted_settled = _settle(some, best, chosen_prior, chosen_pull)
    # Where a start far from the fit costs hardly more than the fit, the blob does not tell which side of it
    # the ball is: the centre so far, between the two, stands.
    far = np.linalg.norm(trials - fitted[None], axis=-1) > AMBIGUOUS_REACH * radii[chosen][None]
    rival = np.where(far, costs, np.inf).min(axis=0)
    clear = rival - some.costs(fitted, chosen_prior, chosen_pull) >= AMBIGUOUS_COST
    centres[chosen], settled[chosen] = fitted, fitted_settled & clear
    return np.where(settled[:, None], centres, np.nan)


def _starts_across(lines: _ViewOutlines, radii: np.ndarray) -> list[np.ndarray]:
    """Centres (M, 2) to start from, `SEARCH_STEPS` ball radii (`radii`, M) from each blob's middle along its
    short axis (the outline points' spread)."""
    middle = np.stack([lines.sums(lines.u), lines.sums(lines.v)], -1) / lines.counts[:, None]
    du = lines.u - np.repeat(middle[:, 0], lines.counts)
    dv = lines.v - np.repeat(middle[:, 1], lines.counts)
    along = 0.5 * np.arctan2(2 * lines.sums(du * dv), lines.sums(du * du) - lines.sums(dv * dv))  # the long axis
    across = np.stack([-np.sin(along), np.cos(along)], -1) * radii[:, None]
    return [middle + t * across for t in SEARCH_STEPS]


def _settle(lines: _ViewOutlines, start: np.ndarray, prior: np.ndarray, pull: np.ndarray,
            ) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Newton from `start` (M, 2) on the points that cost their squared distance (`fit_hidden_outlines`):
    the centres (M, 2), and whether each settled (moved less than `SETTLED_PX` in its last step)."""
    centres = start.copy()
    settled = np.zeros(len(start), bool)
    todo = np.arange(len(start))  # the views still moving, whose outlines are `lines`
    for _ in range(_ROBUST_STEPS):
        here = centres[todo]
        du, dv, qu, qv = lines.offsets(here)
        level = np.sqrt(np.maximum(du * qu + dv * qv, np.float32(1e-12)))
        off = (level - np.float32(1.0)) * lines.radius
        fit = lines.weights * (off > -HIDDEN_EDGE_PX)
        out = off > CONTAINED_PX
        both = fit + out
        scale = -lines.radius / level  # d off / d centre = -radius (Q d) / level
        ju, jv = scale * qu, scale * qv
        a00 = lines.sums(both * ju * ju) + pull
        a01 = lines.sums(both * ju * jv)
        a11 = lines.sums(both * jv * jv) + pull
        residual = fit * off + out * (off - CONTAINED_PX)
        g0 = lines.sums(residual * ju) + pull * (here[:, 0] - prior[:, 0])
        g1 = lines.sums(residual * jv) + pull * (here[:, 1] - prior[:, 1])
        det = a00 * a11 - a01 * a01
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.stack([(a11 * g0 - a01 * g1) / det, (a00 * g1 - a01 * g0) / det], -1)
        step = np.where(np.isfinite(step), step, 0.0)
        centres[todo] = here - step
        still = np.abs(step).max(axis=1) >= SETTLED_PX
        settled[todo[~still]] = True
        if not still.any():
            break
        if still.mean() < 0.5:  # the settled views' points cost the rest's rounds no more
            lines, prior, pull = lines.part(np.nonzero(still)[0]), prior[still], pull[still]
            todo = todo[still]
    return centres, settled
