"""Blobs: 8-connected pixels of one colour class (SPEC 1.2), with ball centres.

Connected components are found on the sparse list of coloured pixels rather
than on a full-frame image, so the cost follows the number of coloured pixels,
not the frame size.

A ball lit from one side has a bright half that passes the colour gates and a
shadowed half that may not; the plain centroid of its classified pixels is
then pulled towards the light. `find_blobs` therefore also fits a circle to the
blob's outline and iteratively drops the outline points that lie well inside
the circle (the shading terminator, or the edge of an occluder): what remains
is the ball's silhouette, whose centre is unbiased by shading.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from chromocap.core.colour import (
    DIM_MIN_BLOBS,
    ColourPixels,
    DetectionSettings,
    PixelsOfFrames,
    classify_frames,
    expected_ball_brightness,
    gates_for_exposure,
)

_FIT_ITERATIONS = 5
_TERMINATOR_TOLERANCE_PX = 0.4
_MIN_FIT_AREA_PX = 12
_PROFILE_INNER = -2  # brightness profile across an edge, in pixels from the
_PROFILE_OUTER = 3  # boundary pixel: from 2 inside to 3 outside
_LUMA_BGR = np.array([0.114, 0.587, 0.299])


OUTLINE_MOMENTS = ("1", "u", "v", "uu", "uv", "vv", "uuu", "uuv", "uvv", "vvv")
"""The weighted sums kept per blob over its outline points (u, v pixels from the centroid)."""


@dataclass(frozen=True)
class Outlines:
    """The outline points of several blobs, blob after blob, kept compact (a take holds millions).

    counts : (N,) int32 points of each blob; points : (P, 2) float16 u v, pixels from the blob's
    centroid (to a hundredth of a pixel or finer within 16 px of it); weights : (P,) uint8, how
    sharp a silhouette edge each point is (0-255), 0 where the edge's profile showed no fall.
    """

    counts: np.ndarray
    points: np.ndarray
    weights: np.ndarray

    @classmethod
    def empty(cls, blobs: int = 0) -> Outlines:
        """`blobs` blobs with no outline points."""
        return cls(np.zeros(blobs, np.int32), np.empty((0, 2), np.float16), np.empty(0, np.uint8))

    @classmethod
    def join(cls, parts: Sequence[Outlines]) -> Outlines:
        """The outlines of several lists of blobs as one list."""
        return cls(*(np.concatenate([getattr(part, name) for part in parts])
                     for name in ("counts", "points", "weights")))

    def pieces(self, cuts: Sequence[int]) -> list[Outlines]:
        """The outlines of blobs cuts[i] to cuts[i + 1] (blob indices, increasing), one Outlines each."""
        ends = np.concatenate([[0], np.cumsum(self.counts)])
        return [Outlines(self.counts[a:b], self.points[ends[a]:ends[b]], self.weights[ends[a]:ends[b]])
                for a, b in zip(cuts[:-1], cuts[1:], strict=True)]


@dataclass(frozen=True)
class Blobs:
    """The blobs of one frame, largest first within no particular colour order.

    centres : (N, 2) float64 ball centre estimates, x y in raw image pixels.
    centroids : (N, 2) float64 plain centroids of the blob pixels.
    areas : (N,) int64 pixel counts.
    colours : (N,) uint8 colour class ids 1..6.
    bboxes : (N, 4) int32 x0 y0 x1 y1, inclusive pixel bounds.
    radii : (N,) float64 fitted ball radius in pixels (from the area where no fit).
    moments : (N, 10) float64 weighted moments of the silhouette's outline points about the
        centroid (see `OUTLINE_MOMENTS`), for fitting the ball's outline again once its size in
        the image is known (`core.silhouette`); NaN where there was no fit. None when not kept.
    outlines : every blob's outline points (`Outlines`), for fitting a partly hidden ball's outline
        once its size in the image is known; None when not kept.
    """

    centres: np.ndarray
    centroids: np.ndarray
    areas: np.ndarray
    colours: np.ndarray
    bboxes: np.ndarray
    radii: np.ndarray
    moments: np.ndarray | None = None
    outlines: Outlines | None = None

    def __len__(self) -> int:
        return len(self.areas)

    @classmethod
    def empty(cls) -> Blobs:
        """No blobs."""
        return cls(
            np.empty((0, 2)), np.empty((0, 2)), np.empty(0, np.int64),
            np.empty(0, np.uint8), np.empty((0, 4), np.int32), np.empty(0), np.empty((0, len(OUTLINE_MOMENTS))),
            Outlines.empty(),
        )


BLOB_FIELDS = ("centres", "centroids", "areas", "colours", "bboxes", "radii", "moments")
"""The arrays of `Blobs` with one row per blob, in order (then `outlines`)."""


def join_blob_arrays(found: Sequence[Blobs]) -> list[np.ndarray]:
    """The seven arrays of several Blobs (`BLOB_FIELDS`), each joined over the list, for passing or
    indexing many frames' blobs at once; NaN moments where a Blobs kept none."""
    full = [b if b.moments is not None else replace(b, moments=np.full((len(b), len(OUTLINE_MOMENTS)), np.nan))
            for b in found]
    return [np.concatenate([getattr(b, name) for b in full]) for name in BLOB_FIELDS]


def _component_labels(
    xs: np.ndarray, ys: np.ndarray, classes: np.ndarray, frame_ids: np.ndarray, shape: tuple[int, int],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Label 8-connected same-class components of sparse pixels of one or more frames.

    xs, ys, classes, frame_ids : (K,) the pixels, in raster order within each frame,
    frames in increasing order. shape : (height, width) shared by the frames.
    Returns the pixel order used (sorted by frame, class, then raster), the
    component id of each pixel in that order (0..M-1, in the order of each
    component's first pixel), and for the four 4-neighbours (+x, -x, +y, -y)
    of each pixel whether it is in the same component, as a (4, K) boolean
    array, and M.
    """
    height, width = shape
    # Pixels arrive in raster order; a stable sort by class keeps that within a class.
    plane = frame_ids.astype(np.int64) * 8 + classes
    order = np.argsort(plane, kind="stable")
    xs = xs[order]
    # One spare row per class plane, so that no pixel's neighbour below is the next plane's top row.
    keys = (plane[order] * (height + 1) + ys[order]) * width + xs
    count = len(keys)
    same_4 = np.zeros((4, count), bool)
    last = count - 1
    # Keys are sorted and distinct, so a pixel's right neighbour can only be the next key.
    right = np.zeros(count, bool)
    right[:-1] = (keys[1:] == keys[:-1] + 1) & (xs[:-1] < width - 1)
    head = np.nonzero(right)[0]
    same_4[0, head] = True
    same_4[1, head + 1] = True
    # Pixels joined left to right make runs, each named by its first pixel: the union-find below
    # then joins runs, a few per ball row, not pixels.
    index = np.arange(count)
    run_start = np.zeros(count, bool)
    run_start[0] = True
    run_start[1:] = ~right[:-1]
    run_of = np.maximum.accumulate(np.where(run_start, index, 0))
    run_end = np.append(run_start[1:], True)
    # Two runs on neighbouring rows touch where a pixel of the upper has one straight below, or where
    # the upper's first pixel has one below to the left, or its last pixel one below to the right.
    # The three below follow one another from where the first of them would be.
    heads, tails = [], []
    position = np.searchsorted(keys, keys + (width - 1))
    for dx in (-1, 0, 1):
        at = np.minimum(position, last)
        hit = keys[at] == keys + (width + dx)
        position = position + hit  # the next one below, if present, comes after this one
        if dx == -1:
            hit &= (xs > 0) & run_start
        elif dx == 1:
            hit &= (xs < width - 1) & run_end
        head = np.nonzero(hit)[0]
        tail = at[head]
        if dx == 0:
            same_4[2, head] = True
            same_4[3, tail] = True
        heads.append(head)
        tails.append(tail)
    a = run_of[np.concatenate(heads)]
    b = run_of[np.concatenate(tails)]
    # Neighbouring pixels of one run over another give the same pair of runs: keep one of each stretch.
    once = np.ones(len(a), bool)
    once[1:] = (a[1:] != a[:-1]) | (b[1:] != b[:-1])
    a, b = a[once], b[once]
    parent = run_of.copy()
    # Hook-and-compress union-find, vectorised over all edges at once.
    while True:
        pa, pb = parent[a], parent[b]
        differ = pa != pb
        if not differ.any():
            break
        # Hook each larger root onto a smaller one. Where several edges hook the same root, one
        # of them wins this round and the rest the next: roots only ever fall, so every component
        # still ends on its smallest pixel, at far less cost than np.minimum.at.
        pa, pb = pa[differ], pb[differ]
        parent[np.maximum(pa, pb)] = np.minimum(pa, pb)
        while True:
            grand = parent[parent]
            if np.array_equal(grand, parent):
                break
            parent = grand
    roots = parent == np.arange(count)
    compact = np.cumsum(roots) - 1
    return order, compact[parent], same_4, int(roots.sum())


def _fit_circles(
    outline: _Outline, count: int, area_radius: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Fit one circle per blob to its outline points, dropping interior points.

    count : the number of blobs N; area_radius : (N,) the radius of a disk of
    each blob's area. Returns centres relative to the centroid (N, 2), radii
    (N,), a boolean (N,) of blobs whose fit is trustworthy, and a boolean (P,)
    of the outline points the fit kept (the silhouette).
    """
    u, v, edge_blob, weight = outline.u, outline.v, outline.blob, outline.weight
    products = outline.products()
    starts = np.searchsorted(edge_blob, np.arange(count))
    use = np.ones(len(u), bool)
    for _ in range(_FIT_ITERATIONS):
        w = use * weight
        sums = np.add.reduceat(products * w, starts, axis=1)
        count_used = np.add.reduceat(use.astype(np.int64), starts)
        n, su, sv, suu, svv, suv, suz, svz, sz = sums
        # Solve [[suu suv su] [suv svv sv] [su sv n]] @ (d e f) = -(suz svz sz) by Cramer's rule.
        r0, r1, r2 = -suz, -svz, -sz
        c00 = svv * n - sv * sv
        c01 = sv * su - suv * n
        c02 = suv * sv - svv * su
        det = suu * c00 + suv * c01 + su * c02
        ok = (count_used >= 8) & (np.abs(det) > 1e-9 * np.maximum(n, 1.0) ** 3)
        safe = np.where(ok, det, 1.0)
        d = (r0 * c00 + r1 * (su * sv - suv * n) + r2 * (suv * sv - su * svv)) / safe
        e = (r0 * c01 + r1 * (suu * n - su * su) + r2 * (su * suv - suu * sv)) / safe
        f = (r0 * c02 + r1 * (suv * su - suu * sv) + r2 * (suu * svv - suv * suv)) / safe
        cu, cv = -d / 2.0, -e / 2.0
        r_squared = cu * cu + cv * cv - f
        ok &= r_squared > 0
        radius = np.where(ok, np.sqrt(np.abs(r_squared)), area_radius)
        at_u, at_v, at_radius = np.take(np.stack([cu, cv, radius]), edge_blob, axis=1)
        du, dv = u - at_u, v - at_v
        dist = np.sqrt(du * du + dv * dv) - at_radius
        use = dist > -_TERMINATOR_TOLERANCE_PX
    # A circle far off the blob's own size belongs to a merged or odd blob.
    ok &= (radius > 0.5 * area_radius) & (radius < 2.5 * area_radius)
    return np.stack([cu, cv], -1), radius, ok, use


@dataclass(frozen=True)
class _Outline:
    """Sub-pixel outline points of blobs, sorted by blob.

    u, v : (P,) pixels from the blob's centroid; weight : (P,) how sharp a
    silhouette edge each is (0-1); blob : (P,) the blob each belongs to.
    """

    u: np.ndarray
    v: np.ndarray
    weight: np.ndarray
    blob: np.ndarray

    def moments(self, use: np.ndarray, count: int) -> np.ndarray:
        """(N, 10) sums over each blob's points where `use`, weighted, of `OUTLINE_MOMENTS`."""
        u, v = self.u, self.v
        uu, uv, vv = u * u, u * v, v * v
        terms = np.stack([np.ones_like(u), u, v, uu, uv, vv, uu * u, uu * v, u * vv, vv * v])
        return np.add.reduceat(terms * (self.weight * use), np.searchsorted(self.blob, np.arange(count)), axis=1).T

    def products(self) -> np.ndarray:
        """(9, P) per-point terms of the least-squares circle fit: 1, u, v, uu, vv, uv, uz, vz, z (z = uu + vv).
        Terms first, so that each whole-array operation runs along the points."""
        u, v = self.u, self.v
        z = u * u + v * v
        return np.stack([np.ones_like(u), u, v, u * u, v * v, u * v, u * z, v * z, z])


def _first_max_row(values: np.ndarray) -> np.ndarray:
    """np.argmax(values, axis=0) of an (R, P) array without NaN, by R - 1 operations along the points:
    numpy's argmax along the first axis works column by column, several times the cost for a few rows."""
    best, row = values[0], np.zeros(values.shape[1], np.intp)
    for r in range(1, len(values)):
        row[values[r] > best] = r
        best = np.maximum(best, values[r])
    return row


def _outline_points(
    px: np.ndarray, py: np.ndarray, same: np.ndarray, blob: np.ndarray, centroids: np.ndarray,
    blob_frame: np.ndarray, frames: Sequence[np.ndarray],
) -> _Outline:
    """Where the brightness profile across each open pixel edge of the blobs falls steepest (to a
    fraction of a pixel, and whatever the brightness of that part of the ball), weighted by the
    contrast across it (sharp at a silhouette, soft at a shading terminator).

    px, py : (K,) the blobs' pixels sorted by blob; same : (4, K) whether each pixel's +x, -x,
    +y, -y neighbour is in its blob; blob : (K,) blob of each pixel; centroids : (N, 2);
    blob_frame : (N,) index into `frames` of each blob, increasing.
    """
    height, width = frames[0].shape[:2]
    # Edges pixel by pixel, and a pixel's sides in order (+x, -x, +y, -y): the pixels' order is the blobs'.
    point, side = np.nonzero(~same.T)
    step_x = np.array([1, -1, 0, 0])[side]
    step_y = np.array([0, 0, 1, -1])[side]
    bx, by = px[point], py[point]
    edge_blob = blob[point]

    steps = np.arange(_PROFILE_INNER, _PROFILE_OUTER + 1)[:, None]
    # Samples first, points second (S, P): each whole-array operation then runs along the points.
    flat = (by * width + bx).astype(np.intp) + steps * (step_y * width + step_x)
    reach = max(-_PROFILE_INNER, _PROFILE_OUTER)
    border = (bx < reach) | (bx >= width - reach) | (by < reach) | (by >= height - reach)
    if border.any():  # profiles that would leave the frame stop at its edge
        at = np.nonzero(border)[0]
        xs_profile = np.clip(bx[at] + steps * step_x[at], 0, width - 1)
        ys_profile = np.clip(by[at] + steps * step_y[at], 0, height - 1)
        flat[:, at] = ys_profile * width + xs_profile
    # Edge points come sorted by blob, and blobs by frame: each frame's points are one run.
    edge_frame = blob_frame[edge_blob]
    bounds = np.searchsorted(edge_frame, np.arange(len(frames) + 1))
    # Luma, not the max channel: video codecs keep luma sharp but blur chroma.
    runs = zip(bounds[:-1], bounds[1:], strict=True)
    profile = np.concatenate([np.take(frames[i].reshape(-1, 3), flat[:, a:b], axis=0)  # far cheaper than [y, x]
                              for i, (a, b) in enumerate(runs)], axis=1) @ _LUMA_BGR
    inner = -_PROFILE_INNER  # row of the boundary pixel itself
    # The ball just inside its edge: further in, shading may be brighter.
    v_ball = profile[inner - 1 : inner + 1].max(axis=0)
    v_dark = profile[inner + 1 :].min(axis=0)
    half = (v_ball + v_dark) / 2
    # First fall through `half` going outwards from the brightest inner sample.
    start_row = _first_max_row(profile[: inner + 1])
    rows = np.arange(len(steps) - 1)[:, None]
    after_start = rows >= start_row
    falls = (profile[:-1] >= half) & (profile[1:] < half) & after_start
    k = _first_max_row(falls)
    points = np.arange(len(k))
    has_fall = falls[k, points]  # the first fall, or row 0 where there is none
    hi, lo = profile[k, points], profile[k + 1, points]
    drop = np.maximum(hi - lo, 1e-9)
    # The edge itself is where the profile falls fastest (a blurred step's inflection), found to a
    # fraction of a pixel by a parabola through the steepest fall and its neighbours. The half-way
    # level would do for a flat ball, but a shaded ball brightens inwards from its rim, which puts
    # the half-way level, and the edge with it, too far in on the darker side.
    fall = np.where(after_start, profile[:-1] - profile[1:], -np.inf)  # at steps + 0.5
    steepest = _first_max_row(fall)
    top = fall[steepest, points]
    before = fall[np.maximum(steepest - 1, 0), points]
    after = fall[np.minimum(steepest + 1, len(rows) - 1), points]
    before = np.where(np.isfinite(before) & (steepest > 0), before, top)
    after = np.where(np.isfinite(after) & (steepest < len(rows) - 1), after, top)
    curve = before - 2 * top + after
    peak = np.clip(0.5 * (before - after) / np.where(curve < -1e-9, curve, -np.inf), -0.5, 0.5)
    shift = np.where(has_fall, steps[steepest, 0] + 0.5 + peak, 0.5)
    contrast = np.clip((v_ball - v_dark) / np.maximum(v_ball, 1.0), 0.0, 1.0)
    # A silhouette falls within a pixel or two; a shading terminator slowly.
    sharpness = np.clip(2.0 * drop / np.maximum(v_ball - v_dark, 1.0), 0.0, 1.0)
    weight = np.where(has_fall, (contrast * sharpness) ** 2, 0.0)
    u = bx + shift * step_x - centroids[edge_blob, 0]
    v = by + shift * step_y - centroids[edge_blob, 1]
    return _Outline(u, v, weight, edge_blob)


def find_blobs(pixels: ColourPixels, min_area: float, frame: np.ndarray) -> Blobs:
    """Blobs of at least `min_area` pixels among the coloured pixels of a frame.

    Parameters
    ----------
    pixels : the frame's coloured pixels (see `colour.coloured_pixels`).
    min_area : noise threshold in pixels for this image size.
    frame : (H, W, 3) uint8 BGR image the pixels come from; its brightness
        tells a silhouette edge (sharp) from a shading terminator (soft).

    Returns
    -------
    Blobs, with `centres` from the silhouette fit where it is trustworthy and
    the centroid elsewhere (blobs under 12 pixels, merged blobs).
    """
    return find_blobs_in_frames([pixels], min_area, [frame])[0]


def find_blobs_in_frames(pixels: Sequence[ColourPixels], min_area: float, frames: Sequence[np.ndarray]) -> list[Blobs]:
    """`find_blobs` for several frames of one size at once: the same blobs, one Blobs per frame,
    at a fraction of the cost per frame (every step runs once over all the frames' pixels)."""
    if not pixels:
        return []
    sizes = np.array([len(p.xs) for p in pixels])
    joined = PixelsOfFrames(
        np.concatenate([p.xs for p in pixels]), np.concatenate([p.ys for p in pixels]),
        np.concatenate([p.classes for p in pixels]), np.repeat(np.arange(len(pixels)), sizes), len(pixels),
        pixels[0].shape,
    )
    return _find_blobs_in_batch(joined, min_area, frames)


def _find_blobs_in_batch(pixels: PixelsOfFrames, min_area: float, frames: Sequence[np.ndarray]) -> list[Blobs]:
    """`find_blobs_in_frames` of the frames' pixels in one list."""
    if len(pixels.xs) == 0:
        return [Blobs.empty() for _ in range(pixels.count)]
    height, width = pixels.shape
    all_xs, all_ys, all_classes, frame_ids = pixels.xs, pixels.ys, pixels.classes, pixels.frames
    order, labels, same_4, count = _component_labels(all_xs, all_ys, all_classes, frame_ids, (height, width))
    areas = np.bincount(labels, minlength=count)
    keep = areas >= min_area
    if not keep.any():
        return [Blobs.empty() for _ in range(pixels.count)]
    new_id = np.cumsum(keep) - 1
    n_blobs = int(new_id[-1] + 1)
    on = keep[labels]
    # Sort the kept pixels by blob so that per-blob reductions are contiguous.
    by_blob = np.argsort(new_id[labels[on]], kind="stable")
    pick = np.nonzero(on)[0][by_blob]
    blob = new_id[labels[pick]]
    src = order[pick]
    px, py = all_xs[src], all_ys[src]
    same = same_4[:, pick]
    starts = np.searchsorted(blob, np.arange(n_blobs))
    areas = areas[keep]
    blob_frame = frame_ids[src[starts]]
    xs = px.astype(np.float64)
    ys = py.astype(np.float64)
    centroids = np.stack([np.add.reduceat(xs, starts), np.add.reduceat(ys, starts)], -1) / areas[:, None]
    colours = all_classes[src[starts]]
    bboxes = np.stack([
        np.minimum.reduceat(px, starts), np.minimum.reduceat(py, starts),
        np.maximum.reduceat(px, starts), np.maximum.reduceat(py, starts),
    ], -1).astype(np.int32)

    outline = _outline_points(px, py, same, blob, centroids, blob_frame, frames)
    area_radius = np.sqrt(areas / np.pi)
    offsets, radii, fitted, silhouette = _fit_circles(outline, n_blobs, area_radius)
    fitted &= areas >= _MIN_FIT_AREA_PX
    centres = np.where(fitted[:, None], centroids + offsets, centroids)
    radii = np.where(fitted, radii, area_radius)
    moments = np.where(fitted[:, None], outline.moments(silhouette, n_blobs), np.nan)
    outlines = Outlines(np.bincount(outline.blob, minlength=n_blobs).astype(np.int32),
                        np.stack([outline.u, outline.v], -1).astype(np.float16),
                        np.round(outline.weight * 255).astype(np.uint8))
    cuts = np.searchsorted(blob_frame, np.arange(pixels.count + 1))
    return [
        Blobs(centres[a:b], centroids[a:b], areas[a:b], colours[a:b], bboxes[a:b], radii[a:b], moments[a:b], lines)
        for a, b, lines in zip(cuts[:-1], cuts[1:], outlines.pieces(cuts), strict=True)
    ]


@dataclass(frozen=True)
class BlobOutline:
    """The outline of one blob in raw image pixels.

    points : (P, 2) sub-pixel outline points, x y; weights : (P,) how sharp a silhouette edge
    each is (0-1, as `find_blobs` weighs them); area : the blob's pixel count.
    """

    points: np.ndarray
    weights: np.ndarray
    area: int


_OUTLINE_MARGIN = _PROFILE_OUTER + 1
"""Pixels kept around a box so that every outline point's brightness profile lies inside the crop."""


def blob_outline(frame: np.ndarray, box: Sequence[int], colour: int, settings: DetectionSettings,
                 ) -> BlobOutline | None:
    """The outline of the largest blob of `colour` inside `box` (x0 y0 x1 y1, inclusive pixels) of a
    BGR frame, found as `find_blobs` finds it; None where the box holds no pixel of that colour."""
    height, width = frame.shape[:2]
    x0, y0 = max(int(box[0]) - _OUTLINE_MARGIN, 0), max(int(box[1]) - _OUTLINE_MARGIN, 0)
    x1, y1 = min(int(box[2]) + _OUTLINE_MARGIN, width - 1), min(int(box[3]) + _OUTLINE_MARGIN, height - 1)
    if x1 < x0 or y1 < y0:
        return None
    crop = np.ascontiguousarray(frame[y0:y1 + 1, x0:x1 + 1])
    pixels = classify_frames([crop], settings)
    mine = pixels.classes == colour
    if not mine.any():
        return None
    xs, ys, classes = pixels.xs[mine], pixels.ys[mine], pixels.classes[mine]
    order, labels, same_4, _ = _component_labels(xs, ys, classes, np.zeros(len(xs), np.int64), crop.shape[:2])
    largest = labels == np.argmax(np.bincount(labels))
    px, py = xs[order][largest], ys[order][largest]
    centroid = np.array([[px.mean(), py.mean()]])
    outline = _outline_points(px, py, same_4[:, largest], np.zeros(len(px), np.int64), centroid,
                              np.zeros(1, np.int64), [crop])
    keep = outline.weight > 0
    points = np.stack([outline.u, outline.v], axis=-1)[keep] + centroid + (x0, y0)
    return BlobOutline(points, outline.weight[keep], int(largest.sum()))


def detect_blobs(frame: np.ndarray, settings: DetectionSettings) -> Blobs:
    """Blobs of a BGR frame with the session's detection settings (gates and noise threshold)."""
    return detect_blobs_in_frames([frame], settings)[0]


BALLS_PER_FRAME = 12
"""The balls an actor wears: `blob_peaks` counts a frame's brightest blobs up to this many."""


def blob_peaks(frames: Sequence[np.ndarray], found: Sequence[Blobs]) -> np.ndarray:
    """(N,) uint8 the brightest byte in each blob's box, over the blobs `found` in (H, W, 3) uint8 `frames`
    (one Blobs per frame), each frame's brightest `BALLS_PER_FRAME` of them: how bright the camera shows its
    balls (the saturated balls, not the dim coloured things that may lie about in the background)."""
    per_frame = [np.sort([frame[y0:y1 + 1, x0:x1 + 1].max() for x0, y0, x1, y1 in blobs.bboxes.tolist()])
                 [::-1][:BALLS_PER_FRAME] for frame, blobs in zip(frames, found, strict=True)]
    return np.concatenate([np.empty(0, np.uint8), *per_frame]).astype(np.uint8)


class CameraGates:
    """One camera's colour gates: `settings` at first, lowered once the blobs of its first frames show its balls
    dim (`colour.gates_for_exposure`, judged on `colour.DIM_MIN_BLOBS` blobs or more; till then, every batch).

    gates : the DetectionSettings to detect the camera's frames with now.
    """

    def __init__(self, settings: DetectionSettings) -> None:
        self.settings = self.gates = settings
        self.judged = False
        self.shown = float("nan")  # the upper quartile of its blobs' brightest bytes, once judged dim
        self._peaks: list[np.ndarray] = []

    def judge(self, frames: Sequence[np.ndarray], found: Sequence[Blobs]) -> bool:
        """Judge the camera by the blobs `found` in `frames` (one Blobs per frame, found with `gates`) with
        those before, until judged; True where its gates were lowered now (those frames to be detected again)."""
        if self.judged:
            return False
        self._peaks.append(blob_peaks(frames, found))
        peaks = np.concatenate(self._peaks)
        self.judged = len(peaks) >= DIM_MIN_BLOBS
        self.gates = gates_for_exposure(self.settings, peaks)
        if not self.lowered:
            return False
        self.shown = float(np.percentile(peaks, 75))
        return True

    @property
    def lowered(self) -> bool:
        """Whether the camera's gates were lowered."""
        return self.gates != self.settings

    def note(self, camera: str) -> str:
        """The warning that `camera`'s gates were lowered (only once they were: `lowered`)."""
        return (f"camera {camera!r} shows its balls dim (at about {self.shown:.0f} of 255, where the gates expect "
                f"{expected_ball_brightness(self.settings):.0f}): its gates were lowered to min_value "
                f"{self.gates.min_value}, min_chroma {self.gates.min_chroma} (more light or a longer exposure would "
                f"show its balls better)")


def detect_blobs_in_frames(frames: Sequence[np.ndarray], settings: DetectionSettings,
                           bright: Sequence[np.ndarray] | None = None) -> list[Blobs]:
    """`detect_blobs` for several BGR frames of one size at once, one Blobs per frame (cheaper per frame);
    `bright` as in `colour.classify_frames`."""
    if not frames:
        return []
    height, width = frames[0].shape[:2]
    return _find_blobs_in_batch(classify_frames(frames, settings, bright), settings.min_area_for(width, height),
                                frames)
