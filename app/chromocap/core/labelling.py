"""Naming the joints from the blobs of one camera frame (SPEC 1.3).

Each colour is worn by the joints that `[markers]` gives it, normally one arm
joint and one leg joint. With as many blobs of a colour as joints, the higher
blob in the image goes to the joint that stands higher in an upright pose
(the thesis rule, generalised to any pairing). With fewer blobs, each blob
goes to the joint whose last known position in this camera is nearest; a
blob that no history can place is left for `label_by_other_views`, which
names it from the cameras that did see that joint.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import permutations, product

import numpy as np

from chromocap.core.blobs import Blobs
from chromocap.core.camera import Camera
from chromocap.core.medians import nan_median
from chromocap.core.skeleton import BONE_INDEX, BONE_LENGTHS_MM, JOINTS, segment_lengths, upright_rank
from chromocap.core.triangulation import Triangulation, normalized_errors, triangulate, triangulate_normalized

MULTIVIEW_MAX_ERROR_PX = 3.0
"""Largest reprojection error at which a blob is taken to be a joint other cameras saw."""


def _nearest_assignment(
    candidates: np.ndarray, joints: Sequence[int], points: np.ndarray, last_known: np.ndarray,
) -> dict[int, int]:
    """Blob index per joint minimising the total distance to last known positions.

    Only joints with a last known position take part; returns joint -> blob.
    """
    known = [j for j in joints if np.all(np.isfinite(last_known[j]))]
    if not known:
        return {}
    best: tuple[float, dict[int, int]] = (np.inf, {})
    take = min(len(known), len(candidates))
    for chosen_joints in permutations(known, take):
        cost = 0.0
        for joint, blob in zip(chosen_joints, candidates[:take], strict=True):
            cost += float(np.linalg.norm(points[blob] - last_known[joint]))
        if cost < best[0]:
            best = (cost, dict(zip(chosen_joints, candidates[:take], strict=True)))
    return best[1]


def label_blobs(
    blobs: Blobs, colour_joints: Mapping[int, Sequence[int]], last_known: np.ndarray,
) -> np.ndarray:
    """Which blob is which joint in one camera frame.

    Parameters
    ----------
    blobs : the frame's blobs.
    colour_joints : colour class id -> indices of the joints wearing it.
    last_known : (12, 2) each joint's last labelled position in this camera,
        raw pixels, NaN where never seen.

    Returns
    -------
    (12,) int blob index per joint in `skeleton.JOINTS` order, -1 where unlabelled.
    """
    assignment = np.full(len(JOINTS), -1)
    for colour, joints in colour_joints.items():
        same = np.nonzero(blobs.colours == colour)[0]
        if len(same) == 0:
            continue
        # Extra blobs of a colour are most likely fragments or noise: keep the largest.
        candidates = same[np.argsort(-blobs.areas[same], kind="stable")][: len(joints)]
        if len(joints) == 1:
            assignment[joints[0]] = candidates[0]
            continue
        ranks = [upright_rank(JOINTS[j]) for j in joints]
        if len(candidates) == len(joints) and len(set(ranks)) == len(ranks):
            by_height = sorted(joints, key=lambda j: -upright_rank(JOINTS[j]))
            top_down = candidates[np.argsort(blobs.centres[candidates, 1], kind="stable")]
            for joint, blob in zip(by_height, top_down, strict=True):
                assignment[joint] = blob
            continue
        for joint, blob in _nearest_assignment(candidates, joints, blobs.centres, last_known).items():
            assignment[joint] = blob
    return assignment


@dataclass(frozen=True)
class SpareBlobs:
    """Blobs of one camera that no joint was given, over a whole take.

    frames : (S,) session frame of each blob.
    colours : (S,) colour class ids.
    centres : (S, 2) raw pixels.
    areas : (S,) pixels.
    radii : (S,) fitted ball radii, pixels.
    """

    frames: np.ndarray
    colours: np.ndarray
    centres: np.ndarray
    areas: np.ndarray
    radii: np.ndarray

    def joined(self, more: SpareBlobs) -> SpareBlobs:
        """These blobs and `more` of the same camera, in frame order."""
        order = np.argsort(np.concatenate([self.frames, more.frames]), kind="stable")
        return SpareBlobs(*(np.concatenate([getattr(self, name), getattr(more, name)])[order]
                            for name in ("frames", "colours", "centres", "areas", "radii")))

    @classmethod
    def collect(cls, frames: list[int], colours: list[np.ndarray], centres: list[np.ndarray],
                areas: list[np.ndarray], radii: list[np.ndarray]) -> SpareBlobs:
        """Concatenate per-frame lists (each entry the spare blobs of one frame)."""
        if not frames:
            return cls(np.empty(0, int), np.empty(0, np.uint8), np.empty((0, 2)), np.empty(0, np.int64),
                       np.empty(0))
        counts = [len(c) for c in colours]
        return cls(np.repeat(np.asarray(frames, int), counts), np.concatenate(colours),
                   np.concatenate(centres).reshape(-1, 2), np.concatenate(areas), np.concatenate(radii))


def label_by_other_views(
    cameras: Sequence[Camera], points: np.ndarray, areas: np.ndarray, radii: np.ndarray,
    spares: Sequence[SpareBlobs], colour_joints: Mapping[int, Sequence[int]],
    max_error_px: float = MULTIVIEW_MAX_ERROR_PX, fixed: np.ndarray | None = None,
) -> int:
    """Name blobs that one camera could not, from what the other cameras saw.

    A blob left unlabelled in camera c (typically the only ball of its colour
    in view, with no history) is tried as each joint of its colour that camera
    c lacks in that frame, triangulated with that joint's labels in the other
    cameras. It takes the joint it agrees with (largest reprojection error at
    most `max_error_px`), if no other joint fits nearly as well.

    points : (C, F, 12, 2) labelled pixels, NaN where missing; filled in place.
    areas, radii : (C, F, 12) blob areas and fitted radii; filled in place.
    fixed : (C, F, 12) bool, views not to name (the user cleared them by hand).
    A spare blob named since the spares were listed is left as it is.
    Returns the number of blobs labelled.
    """
    cam_idx, blob_idx, joint_idx = [], [], []
    for c, spare in enumerate(spares):
        named = named_since(points[c], spare)
        for s, (frame, colour) in enumerate(zip(spare.frames, spare.colours, strict=True)):
            if named[s]:
                continue
            for j in colour_joints.get(int(colour), ()):
                if fixed is not None and fixed[c, frame, j]:
                    continue
                if np.isnan(points[c, frame, j, 0]) and np.isfinite(np.delete(points[:, frame, j, 0], c)).any():
                    cam_idx.append(c)
                    blob_idx.append(s)
                    joint_idx.append(j)
    if not cam_idx:
        return 0
    cam_idx, blob_idx, joint_idx = np.array(cam_idx), np.array(blob_idx), np.array(joint_idx)
    frames = np.array([spares[c].frames[s] for c, s in zip(cam_idx, blob_idx, strict=True)])
    trial = points[:, frames, joint_idx].copy()  # (C, M, 2)
    trial[cam_idx, np.arange(len(cam_idx))] = [spares[c].centres[s] for c, s in zip(cam_idx, blob_idx, strict=True)]
    worst = worst_reprojection(cameras, trial)
    labelled = 0
    # Best candidates first, so that a joint goes to the blob that fits it best.
    taken: set[tuple[int, int, int]] = set()
    used: set[tuple[int, int]] = set()
    for m in np.argsort(worst, kind="stable"):
        if worst[m] > max_error_px:
            break
        c, s, j, f = int(cam_idx[m]), int(blob_idx[m]), int(joint_idx[m]), int(frames[m])
        if (c, s) in used or (c, f, j) in taken:
            continue
        rivals = (cam_idx == c) & (blob_idx == s) & (np.arange(len(worst)) != m)
        if rivals.any() and worst[rivals].min() < 2.0 * worst[m]:
            continue  # two joints explain this blob about equally: leave it
        points[c, f, j] = spares[c].centres[s]
        areas[c, f, j] = spares[c].areas[s]
        radii[c, f, j] = spares[c].radii[s]
        taken.add((c, f, j))
        used.add((c, s))
        labelled += 1
    return labelled


TRADE_FIT_PX = 1.5
"""A joint that two or more other cameras see takes, in one camera, the blob its twin holds where its views, that
blob among them, all fall within this of the point they make ..."""
TRADE_NEAR_RADII = 4.0
"""... where the joint has no blob there, or one within this many times the two blobs' radii (summed) of the
twin's: two balls a few pixels apart, followed the other way round."""


def trade_with_twins(
    cameras: Sequence[Camera], per_view: Sequence[np.ndarray], spares: Sequence[SpareBlobs],
    colour_joints: Mapping[int, Sequence[int]], fixed: np.ndarray | None = None,
    max_error_px: float = MULTIVIEW_MAX_ERROR_PX, taken: Sequence[SpareBlobs] | None = None,
) -> int:
    """In a camera where a colour's joint k holds the blob that its twin j's other views point at, the two trade:
    j takes that blob, k the other blob of the colour there (one no joint has, or j's own beside it; see
    `TRADE_NEAR_RADII`), where k's other views fit it better than the blob k held, which they fit within
    `max_error_px`. Two balls of a colour a few pixels apart in one image (a fallen actor's elbow by the
    hip): the tracker can follow one onto the other there, and elimination then names the one left over
    wrongly as well. Where k is seen by this camera alone, with nothing to judge its blob by, it takes the colour's
    one other blob there (a ball of its own, apart from the one k held): a hip only one camera sees, followed onto
    the sliver of the wrist of its colour, its own ball taken from the wrist by the mending.

    per_view : (C, F, 12, ...) arrays of the named views, pixels (C, F, 12, 2) first, then their areas and radii
    (C, F, 12), then any others that go with a blob from joint to joint (NaN for a spare's); changed in place.
    spares : each camera's blobs no joint was given; fixed : (C, F, 12) views not to change (named by hand).
    taken : each camera's blobs taken from a joint since the spares were listed; only a lone k takes one.
    Returns the number of trades.
    """
    if taken is not None:
        lone_pools = [spare.joined(more) for spare, more in zip(spares, taken, strict=True)]
    else:
        lone_pools = list(spares)
    points, radii = per_view[0], per_view[2]
    named = np.isfinite(points[..., 0])  # (C, F, 12)
    found = []  # per camera and pair: (camera, frames, j, k, the other blob: a spare's index, or -1 for j's own)
    for c, spare in enumerate(spares):
        free = ~named_since(points[c], spare)
        pool = lone_pools[c]
        pool_free = ~named_since(points[c], pool)
        for colour, joints in colour_joints.items():
            if len(joints) != 2:
                continue
            one_other = _one_free_blob(pool, pool_free, colour, points.shape[1])
            for j, k in (joints, joints[::-1]):
                # k named here and by another camera, j by two others.
                here = named[c, :, k] & (named[:, :, k].sum(axis=0) >= 2)
                here &= named[:, :, j].sum(axis=0) - named[c, :, j] >= 2
                if fixed is not None:
                    here &= ~fixed[c, :, j] & ~fixed[c, :, k]
                unnamed = ~named[c, :, j]
                blobs = np.flatnonzero((spare.colours == colour) & free & (here & unnamed)[spare.frames])
                # Or j named there too, on a blob beside k's: the two balls a tangle, named the other way round.
                with np.errstate(invalid="ignore"):
                    beside = np.linalg.norm(points[c, :, j] - points[c, :, k], axis=-1) \
                        <= TRADE_NEAR_RADII * (radii[c, :, j] + radii[c, :, k])
                swapped = np.flatnonzero(here & ~unnamed & beside)
                # Or k seen by this camera alone: the colour's one other blob there.
                alone = named[c, :, k] & (named[:, :, k].sum(axis=0) == 1) & unnamed & (named[:, :, j].sum(axis=0) >= 2)
                if fixed is not None:
                    alone &= ~fixed[c, :, j] & ~fixed[c, :, k]
                lone_frames = np.flatnonzero(alone & (one_other >= 0))
                lone_blobs = one_other[lone_frames]
                frames = np.concatenate([spare.frames[blobs], swapped, lone_frames])
                found.append((np.full(len(frames), c), frames, np.full(len(frames), j), np.full(len(frames), k),
                              np.concatenate([blobs, np.full(len(swapped), -1), lone_blobs]),
                              np.arange(len(frames)) >= len(blobs) + len(swapped)))
    if not found:
        return 0
    cams, frames, js, ks, blobs, lone = (np.concatenate(column).astype(int) for column in zip(*found, strict=True))
    if not len(cams):
        return 0
    lone = lone > 0
    index = np.arange(len(cams))
    pool_of = [(spares[c], lone_pools[c])[int(alone)] for c, alone in zip(cams.tolist(), lone.tolist(), strict=True)]
    other = np.array([pool.centres[s] if s >= 0 else (np.nan, np.nan)
                      for pool, s in zip(pool_of, blobs.tolist(), strict=True)]).reshape(-1, 2)
    other = np.where((blobs < 0)[:, None], points[cams, frames, js], other)  # the blob k would take
    j_trial = points[:, frames, js].copy()
    j_trial[cams, index] = points[cams, frames, ks]  # the blob k holds
    k_trial = points[:, frames, ks].copy()
    k_now = worst_reprojection(cameras, k_trial)
    k_trial[cams, index] = other
    k_then = worst_reprojection(cameras, k_trial)
    # k's views as they are must make a point (else another camera's view of k is wrong, not this one).
    held_radius = radii[cams, frames, ks]
    other_radius = np.array([pool.radii[s] if s >= 0 else np.nan
                             for pool, s in zip(pool_of, blobs.tolist(), strict=True)]).reshape(-1)
    with np.errstate(invalid="ignore"):
        # A lone k's other blob must be a ball of its own, not a piece of j's beside the blob k held.
        apart = np.linalg.norm(other - points[cams, frames, ks], axis=-1) > held_radius + other_radius
    judged = (k_then < k_now) & (k_now <= max_error_px)
    fits = (worst_reprojection(cameras, j_trial) <= TRADE_FIT_PX) & np.where(lone, apart, judged)
    traded = 0
    done: set[tuple[int, int, int]] = set()
    for m in np.flatnonzero(fits)[np.argsort(k_then[fits], kind="stable")].tolist():
        c, f, j, k, s = int(cams[m]), int(frames[m]), int(js[m]), int(ks[m]), int(blobs[m])
        if (c, f, j) in done or (c, f, k) in done:
            continue
        spare = pool_of[m]
        for n, array in enumerate(per_view):
            held = array[c, f, k].copy()
            if s < 0:
                array[c, f, k] = array[c, f, j]
            else:  # the spare's centre, area and radius; nothing else is known of it
                array[c, f, k] = (spare.centres[s], spare.areas[s], spare.radii[s])[n] if n < 3 else np.nan
            array[c, f, j] = held
        done.update({(c, f, j), (c, f, k)})
        traded += 1
    return traded


def label_lone_balls(
    cameras: Sequence[Camera], points: np.ndarray, areas: np.ndarray, radii: np.ndarray,
    spares: Sequence[SpareBlobs], colour_joints: Mapping[int, Sequence[int]], solved: np.ndarray,
    fixed: np.ndarray | None = None, gate_share: float = 0.06, lengths: np.ndarray | None = None,
) -> int:
    """Name a ball that only one camera sees, by elimination.

    In camera c, the only unnamed blob of a colour goes to the one joint of
    that colour that camera has not named and no other cameras place in 3D:
    every other joint of the colour is named there already, or triangulated
    from the other views to somewhere in c's image farther than `gate_share`
    of its width from the blob (so it is not this ball). A ball near one
    camera, or the only one of its pair that camera sees, is then named
    although nothing can follow it in 3D. Not a blob whose ray comes nowhere
    near where the joint could be, by its neighbours placed in 3D (`RAY_MISS`,
    with `lengths`): a speck of the colour, or a stray reflection.

    points, areas, radii : (C, F, 12, ...) as in `label_by_other_views`, filled in place;
    solved : (F, 12, 3) the joints triangulated from the named views, NaN where not;
    fixed : (C, F, 12) bool, views not to name (the user cleared them by hand);
    lengths : (S,) the actor's segment lengths, millimetres (None: the rays are not checked).
    Returns the number of blobs named.
    """
    named = 0
    for c, (cam, spare) in enumerate(zip(cameras, spares, strict=True)):
        if not len(spare.frames):
            continue
        gate = gate_share * cam.size[0]
        # Each colour's spare blobs per frame: only a frame's one spare blob of a colour is named.
        key = spare.frames.astype(np.int64) * 8 + spare.colours
        _, first, count = np.unique(key, return_index=True, return_counts=True)
        for s in first[count == 1].tolist():
            f, colour = int(spare.frames[s]), int(spare.colours[s])
            joints = colour_joints.get(colour, ())
            if fixed is not None and fixed[c, f, list(joints)].any():
                continue  # the user named this colour here by hand
            if (points[c, f] == spare.centres[s]).all(axis=-1).any():
                continue  # named from the other views already (a joint's twin hidden behind it, say)
            open_ = []
            for j in joints:
                if np.isfinite(points[c, f, j, 0]):
                    continue  # named here already
                if np.isfinite(solved[f, j]).all():
                    seen_at = cam.project(solved[f, j][None])[0]
                    if np.isfinite(seen_at).all() and np.linalg.norm(seen_at - spare.centres[s]) > gate:
                        continue  # the other cameras put this joint elsewhere in the image
                open_.append(j)
            if len(open_) == 1 and len(joints) > 1:
                j = open_[0]
                miss = None if lengths is None else _ray_misfit(cam, spare.centres[s], j, solved[f], lengths)
                if miss is not None and miss > RAY_MISS:
                    continue  # no point on its ray could be this joint
                points[c, f, j] = spare.centres[s]
                areas[c, f, j] = spare.areas[s]
                radii[c, f, j] = spare.radii[s]
                named += 1
    return named


RAY_MISS = np.log(1.5)
"""A ball seen by one camera alone cannot be a joint where no point on its ray lies within half as much again
(or less) of every known neighbour's segment length (actors' skin markers stretch segments by up to 40 %)."""
_RAY_DEPTHS_MM = np.arange(300.0, 12000.0, 10.0)
"""Depths along a ray tried for where its ball could be."""


def _ray_misfit(cam: Camera, pixel: np.ndarray, joint: int, pose: np.ndarray, lengths: np.ndarray) -> float | None:
    """The least, over the points of `pixel`'s ray in `cam`, of the largest |log ratio| of that point's distance
    to each known neighbour of `joint` in `pose` (12, 3) to their segment's length in `lengths` (S,); None where
    no neighbour is known."""
    segments = [(s, int(b if a == joint else a)) for s, (a, b) in enumerate(BONE_INDEX) if joint in (a, b)]
    segments = [(s, n) for s, n in segments if np.isfinite(pose[n]).all()]
    if not segments:
        return None
    direction = cam.ray_directions(cam.undistort_points(np.asarray(pixel, float)[None]))[0]
    along = cam.position + _RAY_DEPTHS_MM[:, None] * direction
    neighbours = pose[[n for _, n in segments]]  # (N, 3)
    distance = np.linalg.norm(along[:, None] - neighbours[None], axis=-1)  # (D, N)
    misses = np.abs(np.log(np.maximum(distance, 1.0) / lengths[[s for s, _ in segments]]))
    return float(misses.max(axis=1).min())


def label_lone_pairs(
    cameras: Sequence[Camera], points: np.ndarray, areas: np.ndarray, radii: np.ndarray,
    spares: Sequence[SpareBlobs], colour_joints: Mapping[int, Sequence[int]], solved: np.ndarray,
    lengths: np.ndarray, fixed: np.ndarray | None = None,
) -> int:
    """Name the balls of a colour neither of whose two joints any camera names or places in 3D, where each
    ball is seen by one camera alone: a ball whose ray comes nowhere near where one joint could be (`RAY_MISS`,
    by that joint's known neighbours) is the other; and with one camera's ball so named, another camera's
    ball whose ray does not meet it is the first joint (a hip seen only by one camera, the wrist of its colour
    only by another).

    points, areas, radii, spares, fixed : as in `label_lone_balls`, the first three filled in place;
    solved : (F, 12, 3) joints triangulated from the named views; lengths : (S,) the actor's segment lengths,
    millimetres (a typical adult's where unmeasured). Returns the number of blobs named.
    """
    count_c, frame_count = points.shape[:2]
    lone: dict[tuple[int, int], dict[int, int]] = {}  # (frame, colour) -> camera -> spare blob
    for c, spare in enumerate(spares):
        key = spare.frames.astype(np.int64) * 8 + spare.colours
        _, first, count = np.unique(key, return_index=True, return_counts=True)
        for s in first[count == 1].tolist():
            lone.setdefault((int(spare.frames[s]), int(spare.colours[s])), {})[c] = s
    named = 0
    for (f, colour), blobs in lone.items():
        joints = tuple(colour_joints.get(colour, ()))
        if len(joints) != 2 or np.isfinite(solved[f, list(joints)]).any():
            continue
        if np.isfinite(points[:, f, list(joints)]).any() or (fixed is not None and fixed[:, f, list(joints)].any()):
            continue
        centres = {c: spares[c].centres[s] for c, s in blobs.items()}
        if any((points[c, f] == centre).all(axis=-1).any() for c, centre in centres.items()):
            continue
        ruled_out = {c: [(m := _ray_misfit(cameras[c], centre, j, solved[f], lengths)) is not None and m > RAY_MISS
                         for j in joints] for c, centre in centres.items()}
        names = {c: joints[1 - out.index(True)] for c, out in ruled_out.items() if sum(out) == 1}
        if len(names) == 1 and len(blobs) == 2:
            (known, joint), = names.items()
            other = next(c for c in blobs if c != known)
            pair = np.full((count_c, 1, 2), np.nan)
            pair[known, 0], pair[other, 0] = centres[known], centres[other]
            twin = joints[1 - joints.index(joint)]
            if not ruled_out[other][joints.index(twin)] and _views_disagree(cameras, pair):
                names[other] = twin
        if len(set(names.values())) != len(names):
            continue  # two cameras' balls named as one joint, though no view of theirs agreed on a point
        for c, j in names.items():
            s = blobs[c]
            points[c, f, j] = spares[c].centres[s]
            areas[c, f, j], radii[c, f, j] = spares[c].areas[s], spares[c].radii[s]
            named += 1
    return named


def _views_disagree(cameras: Sequence[Camera], pair: np.ndarray) -> bool:
    """Whether the two views (C, 1, 2) cannot be one ball: their point reprojects `MULTIVIEW_MAX_ERROR_PX` off."""
    return bool(worst_reprojection(cameras, pair)[0] > MULTIVIEW_MAX_ERROR_PX)


UNNAMED_VIEW = (np.nan, 0, 0.0, np.nan, np.nan)
"""What an unnamed view holds in each of the per-view arrays (pixels, area, radius, centroid, outline moments), as
in a camera's track: NaN, but 0 for the area and the radius."""


FRONT_MIN_MISS_PX = 2.0
"""A blob one joint holds in a camera goes to its twin in front (`give_to_front_twins`) only where the joint's other
views put its ball at least this far from the blob's centre (a ball seen there would be within a pixel or so) ..."""
FRONT_MISS_RATIO = 3.0
"""... and this many times farther than the twin's views, the blob among them, leave it ..."""
FRONT_ROUGH_PX = 2 * TRADE_FIT_PX
"""... (judged first, to spare the refined triangulations, by a linear point of the twin's views and the blob, which
misses them by a little more) ..."""
FRONT_LENGTH_RATIO = 1.25
"""... and where every segment from the twin's point so made to a neighbour placed in 3D is within this ratio of
the actor's own length (its median over the take; a typical adult's where never measured)."""


def give_to_front_twins(
    cameras: Sequence[Camera], per_view: Sequence[np.ndarray], colour_joints: Mapping[int, Sequence[int]],
    poses: np.ndarray, fixed: np.ndarray | None = None, max_error_px: float = MULTIVIEW_MAX_ERROR_PX,
) -> int:
    """In a camera where a colour's joint k holds a blob that is its twin j's ball in front of k's, j takes it and
    k is left hidden there.

    A seated actor's wrist in front of the knee of its colour, say: one camera sees the wrist's ball where the knee
    would be, the knee's own ball behind it. The tracker names the blob as the knee, and the wrist, which one other
    camera alone names, is left untriangulated. The blob is the twin's where all of this holds:
    - k has two views or more in the other cameras, which make a point within `max_error_px`;
    - j has a view in another camera, and that view and the blob make a point within `TRADE_FIT_PX`;
    - k's point projects off the blob's centre (`FRONT_MIN_MISS_PX`, `FRONT_MISS_RATIO`), yet within the blob's
      radius and its own ball's of it: behind the twin's ball, at least partly covered;
    - j's point is nearer the camera than k's by a ball's diameter or more;
    - j's point keeps the actor's segment lengths to its neighbours (`FRONT_LENGTH_RATIO`; two views of two balls
      can meet by chance, a partly hidden joint's ball in the camera its own).

    per_view : as in `trade_with_twins` (pixels (C, F, 12, 2), then areas and radii (C, F, 12), then any
    others), changed in place; poses : (F, 12, 3) millimetres, the joints' points as triangulated so far (NaN where
    none); fixed : (C, F, 12) views not to change (named by hand).
    Returns the number of blobs given.
    """
    points, radii = per_view[0], per_view[2]
    named = np.isfinite(points[..., 0])  # (C, F, 12)
    count_c = len(cameras)
    found = []  # (camera, frames, j, k) of each candidate
    for c in range(count_c):
        for joints in colour_joints.values():
            if len(joints) != 2:
                continue
            for j, k in (joints, joints[::-1]):
                here = named[c, :, k] & ~named[c, :, j]
                here &= (named[:, :, k].sum(axis=0) >= 3) & (named[:, :, j].sum(axis=0) >= 1)
                if fixed is not None:
                    here &= ~fixed[c, :, j] & ~fixed[c, :, k]
                frames = np.flatnonzero(here)
                found.append((np.full(len(frames), c), frames, np.full(len(frames), j), np.full(len(frames), k)))
    if not found:
        return 0
    cams, frames, js, ks = (np.concatenate(column).astype(int) for column in zip(*found, strict=True))
    # Most blobs are the joint's own ball, far from the twin's rays: a linear point of the twin's views and the blob
    # leaves them out before the refined triangulations below.
    rough = points[:, frames, js].copy()
    rough[cams, np.arange(len(cams))] = points[cams, frames, ks]
    normalized = np.stack([cam.undistort_points(views) for cam, views in zip(cameras, rough, strict=True)])
    with np.errstate(invalid="ignore"):
        misses = normalized_errors(cameras, normalized, triangulate_normalized(cameras, normalized))
    near = np.nanmax(np.where(np.isfinite(misses), misses, -1.0), axis=0) <= FRONT_ROUGH_PX
    cams, frames, js, ks = cams[near], frames[near], js[near], ks[near]
    if not len(cams):
        return 0
    index = np.arange(len(cams))
    blob = points[cams, frames, ks]  # (N, 2)
    k_views = points[:, frames, ks].copy()
    k_views[cams, index] = np.nan
    k_solved, k_fit = solved_with_worst(cameras, k_views)
    j_views = points[:, frames, js].copy()
    j_views[cams, index] = blob
    j_solved, j_fit = solved_with_worst(cameras, j_views)
    k_image = np.full((len(cams), 2), np.nan)
    k_depth, j_depth = np.full(len(cams), np.nan), np.full(len(cams), np.nan)
    for c, cam in enumerate(cameras):
        mine = cams == c
        k_image[mine] = cam.project(k_solved.points[mine])
        k_depth[mine] = cam.to_camera(k_solved.points[mine])[:, 2]
        j_depth[mine] = cam.to_camera(j_solved.points[mine])[:, 2]
    miss = np.linalg.norm(k_image - blob, axis=-1)
    blob_radius = radii[cams, frames, ks]
    with np.errstate(invalid="ignore"):
        behind_radius = blob_radius * j_depth / k_depth  # k's ball, the same size as j's, farther off
        ball_mm = 2 * blob_radius * j_depth / np.array([cameras[c].matrix[0, 0] for c in cams.tolist()])
        give = ((k_fit <= max_error_px) & (j_fit <= TRADE_FIT_PX) & (miss >= FRONT_MIN_MISS_PX)
                & (miss >= FRONT_MISS_RATIO * j_fit) & (miss <= blob_radius + behind_radius)
                & (k_depth - j_depth >= ball_mm)
                & _keeps_lengths(j_solved.points, js, poses[frames], _own_lengths(poses)))
    for m in np.flatnonzero(give).tolist():
        c, f, j, k = int(cams[m]), int(frames[m]), int(js[m]), int(ks[m])
        for array, blank in zip(per_view, UNNAMED_VIEW, strict=False):
            array[c, f, j] = array[c, f, k]
            array[c, f, k] = blank
    return int(give.sum())


TWIN_APART_MM = 100.0
"""Spare blobs of a colour in two cameras or more that make a point this far from its one named joint's are the
colour's other ball (`name_twins_from_spares`) ..."""
TWIN_LEAP_MM = 60.0
"""... which joint's, the joints' leaps where the run of such frames begins and ends tell: the naming whose
joints leap this far or more (summed), against at most `TWIN_LEAP_SHARE` of it named the other way, is wrong ..."""
TWIN_LEAP_SHARE = 0.3
TWIN_LENGTH_GAIN = 0.04
"""... and where no leap tells (neither joint placed beside the run), the naming whose segments come this much
nearer a typical adult's (mean squared log ratio) and within `TWIN_LENGTH_FIT` of it."""
TWIN_LENGTH_FIT = 0.12


def true_runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of each run of True in a (F,) bool array."""
    edges = np.diff(np.concatenate([[0], flags.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist(), strict=True))


def _leap_mm(poses: np.ndarray, run: np.ndarray, start: int, joints: tuple[int, int]) -> tuple[float, bool]:
    """(summed leap in mm of `joints` into and out of the frames (n, 12, 3) put in place of `poses` (F, 12, 3) from
    `start`, whether any was measured: the distance from the frame before to the run's first, and from its last
    to the frame after, where both are known)."""
    stop = start + len(run)
    leaps, told = 0.0, False
    for inside, outside in ((run[0], start - 1), (run[-1], stop)):
        if 0 <= outside < len(poses):
            for j in joints:
                leap = float(np.linalg.norm(inside[j] - poses[outside, j]))
                if np.isfinite(leap):
                    leaps, told = leaps + leap, True
    return leaps, told


def _typical_misfit(run: np.ndarray, joints: tuple[int, int]) -> float:
    """Mean squared log ratio to a typical adult's of the segments touching `joints` over frames (n, 12, 3)
    (each segment's median length); infinite where none is measured."""
    touching = np.flatnonzero(np.isin(BONE_INDEX, joints).any(axis=1))
    lengths = segment_lengths(run, touching)
    measured = np.isfinite(lengths).any(axis=0)
    if not measured.any():
        return np.inf
    return float(np.mean(np.log(nan_median(lengths[:, measured], axis=0) / BONE_LENGTHS_MM[touching[measured]]) ** 2))


def _which_naming(poses: np.ndarray, as_k: np.ndarray, as_j: np.ndarray, start: int,
                  joints: tuple[int, int]) -> bool | None:
    """Which of two namings of the frames (n, 12, 3) from `start` of `poses` (F, 12, 3) is right, the point in
    question placed as the colour's other joint k (`as_k`) or as the joint j (`as_j`) of `joints` (j, k): True for
    `as_j`, None where neither the joints' leaps beside the run (`TWIN_LEAP_MM`, `TWIN_LEAP_SHARE`) nor a typical
    adult's lengths (`TWIN_LENGTH_GAIN`, `TWIN_LENGTH_FIT`) tell."""
    leap_k, told_k = _leap_mm(poses, as_k, start, joints)
    leap_j, told_j = _leap_mm(poses, as_j, start, joints)
    if told_k and told_j and max(leap_k, leap_j) >= TWIN_LEAP_MM \
            and min(leap_k, leap_j) <= TWIN_LEAP_SHARE * max(leap_k, leap_j):
        return bool(leap_j < leap_k)
    fit_k, fit_j = _typical_misfit(as_k, joints), _typical_misfit(as_j, joints)
    if fit_k <= TWIN_LENGTH_FIT and fit_j - fit_k >= TWIN_LENGTH_GAIN:
        return False
    if fit_j <= TWIN_LENGTH_FIT and fit_k - fit_j >= TWIN_LENGTH_GAIN:
        return True
    return None


def name_twins_from_spares(
    cameras: Sequence[Camera], per_view: Sequence[np.ndarray], spares: Sequence[SpareBlobs],
    colour_joints: Mapping[int, Sequence[int]], poses: np.ndarray, fixed: np.ndarray | None = None,
) -> int:
    """Name a colour's other ball, seen as spare blobs in two cameras or more, where only one of the colour's
    joints is named: as the joint named nowhere, or as the named one, whose views then go to the other.

    A seated actor's elbow beside the hip of its colour: the tracker may follow the elbow's name onto the hip's
    ball, name the hip nowhere, and leave the elbow's own ball unnamed in every camera. Where, in frames with one
    joint j of a colour placed and the other, k, named by no camera, each of two cameras or more has one spare blob
    of the colour, and those make a point (`MULTIVIEW_MAX_ERROR_PX`) at least `TWIN_APART_MM` from j's, that point
    is the colour's other ball. Over each run of such frames, it is named as k, or as j with j's views named as k,
    whichever keeps the two joints from leaping where the run begins and ends (`TWIN_LEAP_MM`, `TWIN_LEAP_SHARE`),
    or, where nothing beside the run tells, whichever fits a typical adult's lengths clearly better
    (`TWIN_LENGTH_GAIN`, `TWIN_LENGTH_FIT`); else neither.

    per_view : as in `trade_with_twins`, changed in place; spares : each camera's unnamed blobs; poses : (F, 12, 3)
    mm, the joints' points as triangulated so far; fixed : (C, F, 12) views not to change (named by hand).
    Returns the number of views named.
    """
    points = per_view[0]
    count_c, frame_count = points.shape[:2]
    named = np.isfinite(points[..., 0])  # (C, F, 12)
    # Per camera and colour, the one free spare of the colour in each frame (-1 where none, or several).
    alone: dict[tuple[int, int], np.ndarray] = {}
    for c, spare in enumerate(spares):
        free = ~named_since(points[c], spare)
        for colour in colour_joints:
            alone[c, colour] = _one_free_blob(spare, free, colour, frame_count)
    done = 0
    for colour, joints in colour_joints.items():
        if len(joints) != 2:
            continue
        blob = np.stack([alone[c, colour] for c in range(count_c)])  # (C, F)
        for j, k in (joints, joints[::-1]):
            frames = np.isfinite(poses[:, j, 0]) & ~named[:, :, k].any(axis=0) & ((blob >= 0).sum(axis=0) >= 2)
            if fixed is not None:
                frames &= ~fixed[:, :, [j, k]].any(axis=(0, 2))
            if not frames.any():
                continue
            index = np.flatnonzero(frames)
            views = np.full((count_c, len(index), 2), np.nan)
            for c in range(count_c):
                has = blob[c, index] >= 0
                views[c, has] = spares[c].centres[blob[c, index[has]]]
            solved, worst = solved_with_worst(cameras, views)
            other = solved.points  # (n, 3)
            with np.errstate(invalid="ignore"):
                found = (worst <= MULTIVIEW_MAX_ERROR_PX) \
                    & (np.linalg.norm(other - poses[index, j], axis=-1) >= TWIN_APART_MM)
            point = np.full((frame_count, 3), np.nan)
            point[index[found]] = other[found]
            for start, stop in true_runs(np.isfinite(point[:, 0])):
                as_k = poses[start:stop].copy()
                as_k[:, k] = point[start:stop]
                as_j = as_k.copy()
                as_j[:, [j, k]] = as_k[:, [k, j]]
                rename = _which_naming(poses, as_k, as_j, start, (j, k))
                if rename is None:
                    continue
                if rename:  # j's views are k's ball's
                    for array, blank in zip(per_view, UNNAMED_VIEW, strict=False):
                        array[:, start:stop, k] = array[:, start:stop, j]
                        array[:, start:stop, j] = blank
                for c, spare in enumerate(spares):
                    f = start + np.flatnonzero(blob[c, start:stop] >= 0)
                    chosen = blob[c, f]
                    for n, array in enumerate(per_view):
                        array[c, f, j if rename else k] = (spare.centres, spare.areas, spare.radii)[n][chosen] \
                            if n < 3 else np.nan
                    done += len(f)
    return done


MIXED_PAIR_PX = 1.5
"""A joint named in two cameras alone whose views miss the point they make by this much (the worse of the two) ..."""
SPARE_PAIR_PX = 0.5
"""... while one of them makes a point within this, and within `SPARE_PAIR_SHARE` of that miss, with the one spare
blob of its colour in the other camera ..."""
SPARE_PAIR_SHARE = 1 / 3
MIXED_MIN_FRAMES = 3
"""... in this many frames of a run of such misses, is named on two balls at once (`part_mixed_pairs`)."""
STAYED_SHARE = 1 / 3
"""Where the run begins or ends beside a frame whose views of the joint make one point, the camera whose view
moves into the run this share as far as the other's, or less, stayed on the joint's ball."""


def _pair(count_c: int, cams: tuple[int, int], views: np.ndarray, others: np.ndarray) -> np.ndarray:
    """(C, n, 2) views (n, 2) in camera cams[0] and `others` (n, 2) in cams[1], NaN in every other camera."""
    pair = np.full((count_c, len(views), 2), np.nan)
    pair[cams[0]], pair[cams[1]] = views, others
    return pair


def _pair_miss(cameras: Sequence[Camera], cams: tuple[int, int], views: np.ndarray, others: np.ndarray) -> np.ndarray:
    """(n,) `worst_reprojection` of views (n, 2) in camera cams[0] and `others` (n, 2) in cams[1], together."""
    return worst_reprojection(cameras, _pair(len(cameras), cams, views, others))


def _stayed_on(cameras: Sequence[Camera], pixels: np.ndarray, cams: tuple[int, int], joint: int, start: int,
               stop: int) -> int | None:
    """Which of the two cameras `cams` kept its view of `joint` on the joint's ball through the run start..stop of
    two-ball frames: the one whose view moves least (`STAYED_SHARE`) between the run's ends and the frames beside
    it where the two views make one point (within `MIXED_PAIR_PX`), both ends agreeing; None where they do not
    tell. pixels : (C, F, 12, 2) named views."""
    told = set()
    for inside, beside in ((start, start - 1), (stop - 1, stop)):
        if not 0 <= beside < pixels.shape[1]:
            continue
        views = pixels[list(cams), beside, joint]  # (2, 2)
        if not np.isfinite(views).all() or _pair_miss(cameras, cams, views[:1], views[1:])[0] >= MIXED_PAIR_PX:
            continue
        steps = [float(np.linalg.norm(pixels[c, inside, joint] - pixels[c, beside, joint])) for c in cams]
        for n in (0, 1):
            if steps[n] <= STAYED_SHARE * steps[1 - n]:
                told.add(cams[n])
    return told.pop() if len(told) == 1 else None


def part_mixed_pairs(
    cameras: Sequence[Camera], per_view: Sequence[np.ndarray], spares: Sequence[SpareBlobs],
    colour_joints: Mapping[int, Sequence[int]], poses: np.ndarray, fixed: np.ndarray | None = None,
) -> list[tuple[int, int, int, int]]:
    """Part the two views of a joint that are of two balls, where one of them and a spare blob of the colour in the
    other camera are one ball.

    A seated actor's elbow beside the hip of its colour, one camera seeing both and the other the elbow alone: the
    tracker may name the hip in both, on the hip's ball in the first and on the elbow's in the second, a point
    2-14 px from either view and hundreds of millimetres off, the elbow named nowhere and its ball in the first
    camera spare. A run of such frames: joint j named in cameras c and d alone, its colour's other joint k named
    nowhere, j's views missing by `MIXED_PAIR_PX` or more, and in `MIXED_MIN_FRAMES` of them or more j's view in c
    making a point with d's one spare blob of the colour (`SPARE_PAIR_PX`, `SPARE_PAIR_SHARE`). Over the run, the
    camera whose view stayed on j's ball where the run begins or ends (`_stayed_on`) keeps it, and the other
    camera's view is named k; where the spare pairs with c's view, it is named as c's view is. Where the run's
    ends do not tell, a typical adult's lengths may (`_which_naming`); else the views stay as they are.

    per_view, spares, fixed : as in `name_twins_from_spares`, per_view changed in place; poses : (F, 12, 3) mm,
    the joints' points as triangulated so far. Returns (joint, twin, first frame, stop frame) of each run parted.
    """
    pixels = per_view[0]
    count_c, frame_count = pixels.shape[:2]
    parted = []
    for colour, joints in colour_joints.items():
        if len(joints) != 2:
            continue
        for (j, k), (c, d) in product((joints, joints[::-1]), permutations(range(count_c), 2)):
            named = np.isfinite(pixels[..., 0])  # as the runs parted so far left them
            alone = (named[c, :, j] & named[d, :, j] & (named[:, :, j].sum(axis=0) == 2)
                     & ~named[:, :, k].any(axis=0))  # (F,) j named by c and d alone, k by none
            if fixed is not None:
                alone &= ~fixed[:, :, [j, k]].any(axis=(0, 2))
            if alone.sum() < MIXED_MIN_FRAMES:
                continue
            blob = _one_free_blob(spares[d], ~named_since(pixels[d], spares[d]), colour, frame_count)
            with_spare = np.flatnonzero(alone & (blob >= 0))
            if len(with_spare) < MIXED_MIN_FRAMES:
                continue
            index = np.flatnonzero(alone)
            miss, spare_miss = np.zeros(frame_count), np.full(frame_count, np.inf)
            miss[index] = _pair_miss(cameras, (c, d), pixels[c, index, j], pixels[d, index, j])
            spare_miss[with_spare] = _pair_miss(cameras, (c, d), pixels[c, with_spare, j],
                                                spares[d].centres[blob[with_spare]])
            two_balls = alone & (miss >= MIXED_PAIR_PX)
            one_with_spare = two_balls & (spare_miss <= SPARE_PAIR_PX) & (spare_miss <= SPARE_PAIR_SHARE * miss)
            if one_with_spare.sum() < MIXED_MIN_FRAMES:
                continue
            for start, stop in true_runs(two_balls):
                run, spared = slice(start, stop), start + np.flatnonzero(one_with_spare[start:stop])
                if len(spared) < MIXED_MIN_FRAMES:
                    continue
                kept = _stayed_on(cameras, pixels, (c, d), j, start, stop)
                if kept is None:
                    as_k = poses[run].copy()
                    as_k[:, [j, k]] = np.nan
                    one_ball = _pair(count_c, (c, d), pixels[c, spared, j], spares[d].centres[blob[spared]])
                    as_k[spared - start, k] = triangulate(cameras, one_ball, outlier_px=np.inf).points
                    as_j = as_k.copy()
                    as_j[:, [j, k]] = as_k[:, [k, j]]
                    by_lengths = _which_naming(poses, as_k, as_j, start, (j, k))
                    if by_lengths is None:
                        continue
                    kept = c if by_lengths else d
                moved = d if kept == c else c
                chosen = blob[spared]
                spare_view = (spares[d].centres[chosen], spares[d].areas[chosen], spares[d].radii[chosen])
                for n, (array, blank) in enumerate(zip(per_view, UNNAMED_VIEW, strict=False)):
                    array[moved, run, k] = array[moved, run, j]
                    array[moved, run, j] = blank
                    # The spare is the ball c sees: named as c's view now is.
                    array[d, spared, j if kept == c else k] = spare_view[n] if n < 3 else np.nan
                parted.append((j, k, start, stop))
    return parted


def _own_lengths(poses: np.ndarray) -> np.ndarray:
    """(12,) each segment's median length (mm) over poses (F, 12, 3), a typical adult's where never measured."""
    own = nan_median(segment_lengths(poses), axis=0) if len(poses) else np.full(len(BONE_LENGTHS_MM), np.nan)
    return np.where(np.isfinite(own), own, BONE_LENGTHS_MM)


def _keeps_lengths(points: np.ndarray, joints: np.ndarray, poses: np.ndarray, own: np.ndarray) -> np.ndarray:
    """(N,) bool: whether each point (N, 3) mm, placed as joint `joints` (N,) in pose (N, 12, 3), keeps every segment
    to a neighbour placed there within `FRONT_LENGTH_RATIO` of the actor's own length `own` (12,) mm. A segment
    whose other end is not placed tells nothing."""
    keeps = np.ones(len(points), bool)
    for segment, ends in enumerate(BONE_INDEX):
        for end, other in (ends, ends[::-1]):
            mine = joints == end
            with np.errstate(invalid="ignore"):
                ratio = np.linalg.norm(points[mine] - poses[mine, other], axis=-1) / own[segment]
                keeps[mine] &= ~(np.abs(np.log(ratio)) > np.log(FRONT_LENGTH_RATIO))
    return keeps


def _one_free_blob(spare: SpareBlobs, free: np.ndarray, colour: int, frame_count: int) -> np.ndarray:
    """(F,) in each frame the index into `spare` of its one blob of `colour` among the `free` (S,) bool ones, -1 where
    there is none or several."""
    ours = np.flatnonzero((spare.colours == colour) & free)
    counts = np.bincount(spare.frames[ours], minlength=frame_count)
    only = np.full(frame_count, -1)
    single = ours[counts[spare.frames[ours]] == 1]
    only[spare.frames[single]] = single
    return only


def named_since(points: np.ndarray, spare: SpareBlobs) -> np.ndarray:
    """(S,) bool: which of one camera's spare blobs some joint has been given since they were listed, by
    that camera's labelled pixels (F, 12, 2)."""
    return (points[spare.frames] == spare.centres[:, None]).all(axis=-1).any(axis=-1)


def worst_reprojection(cameras: Sequence[Camera], pixels: np.ndarray) -> np.ndarray:
    """(N,) pixels: the largest distance of any view (C, N, 2) from the reprojection of the point all of them
    make together (none left out); infinite where they make none."""
    return solved_with_worst(cameras, pixels)[1]


def solved_with_worst(cameras: Sequence[Camera], pixels: np.ndarray) -> tuple[Triangulation, np.ndarray]:
    """The point all the views (C, N, 2) make together (none left out), and its `worst_reprojection`."""
    solved = triangulate(cameras, pixels, outlier_px=np.inf)
    per_view = np.linalg.norm(np.stack([cam.project(solved.points) for cam in cameras]) - pixels, axis=-1)
    worst = np.nanmax(np.where(np.isfinite(per_view), per_view, -1.0), axis=0)
    worst[~np.isfinite(solved.points[:, 0])] = np.inf
    return solved, worst
