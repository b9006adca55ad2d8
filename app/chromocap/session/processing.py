"""Headless processing of a session: videos in, labelled 2D points and 3D joints out.

Each camera's video is decoded and its blobs found in its own worker
process; the joints are then named across all cameras and frames, and the
labelled points triangulated in one vectorised pass.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from contextlib import nullcontext
from dataclasses import dataclass, replace
from typing import Any, TypeVar

import numpy as np

from chromocap.core.blobs import OUTLINE_MOMENTS, Blobs, Outlines, blob_outline, join_blob_arrays
from chromocap.core.camera import Camera, Rig
from chromocap.core.choices import LABELLINGS
from chromocap.core.cleanup import FILLED, MEASURED, CleanupSettings, clean
from chromocap.core.colour import DetectionSettings
from chromocap.core.corrections import CORRECTED, apply_corrections
from chromocap.core.labelling import (
    UNNAMED_VIEW,
    SpareBlobs,
    give_to_front_twins,
    label_blobs,
    label_by_other_views,
    label_lone_balls,
    label_lone_pairs,
    name_twins_from_spares,
    part_mixed_pairs,
    trade_with_twins,
)
from chromocap.core.medians import nan_median
from chromocap.core.plausibility import blind_camera_warnings, check_plausibility, unhuman_trunk_warnings
from chromocap.core.relabel import (
    Repair,
    Solve,
    camera_swaps,
    crossed_view_runs,
    disagreeing_runs,
    doubtful_joints,
    expected_position,
    lone_pair_runs,
    lone_view_runs,
    mirrored_body_runs,
    odd_camera_runs,
    passed_stretches,
    repaired_pairings,
    steadier_camera_swaps,
    strays,
    take_lengths,
    twin_explained_runs,
    twin_paired_views,
)
from chromocap.core.silhouette import fit_hidden_outlines, outline_radii, refit_centres, silhouette_shapes
from chromocap.core.skeleton import BONE_LENGTHS_MM, JOINTS, joint_colours
from chromocap.core.split import SPLIT, split_blob
from chromocap.core.tracking import (
    MERGE_MARGIN_PX,
    MERGED,
    LabelTracker,
    carried_lone_frames,
    carried_over_runs,
    handed_over_runs,
    inverted_runs,
    leading_runs,
    misproportioned_beginnings,
    misproportioned_colours,
    renamings,
    sandwiched_runs,
    steadier_runs,
    swapped_runs,
    twisted_runs,
)
from chromocap.core.triangulation import (
    OUTLIER_PX,
    Triangulation,
    join_triangulations,
    point_information,
    triangulate,
)
from chromocap.session.detection import (  # noqa: F401 (Cancelled and open_session: processing's own API)
    CameraWorkers,
    Cancelled,
    Detections,
    OpenedSession,
    ProgressCallback,
    SpareWorkers,
    open_session,
)
from chromocap.session.outputs import JointTrack
from chromocap.session.video import open_recording

DEFAULT_CLEANUP = CleanupSettings()

@dataclass(frozen=True)
class CameraTrack:
    """Labelled detections of one camera over the session.

    points : (F, 12, 2) blob centres, raw pixels, NaN where a joint is unlabelled.
    areas : (F, 12) blob areas in pixels (0 where unlabelled).
    radii : (F, 12) fitted ball radius in pixels, 0 where unlabelled.
    flags : (F, 12) uint8 `core.tracking` flags (merged blobs, ambiguous views).
    has_image : (F,) whether the video has a frame at each session frame.
    spare : the blobs no joint was given in this camera's own pass.
    centroids : (F, 12, 2) the named blobs' pixel centroids, NaN where unlabelled.
    moments : (F, 12, 10) the named blobs' outline moments (`blobs.OUTLINE_MOMENTS`), NaN where none.
    (Both None for a take read back from its outputs.)
    """

    points: np.ndarray
    areas: np.ndarray
    radii: np.ndarray
    has_image: np.ndarray
    spare: SpareBlobs
    flags: np.ndarray
    centroids: np.ndarray | None = None
    moments: np.ndarray | None = None


@dataclass(frozen=True)
class ProcessResult:
    """Everything processing found.

    track : the 3D joints, after gap filling and smoothing if asked for.
    errors : (F, 12) RMS reprojection error in pixels, NaN where not triangulated.
    views : (F, 12, C) cameras used per joint-frame.
    cameras : the C per-camera tracks, in session camera order.
    status : (F, 12) `core.cleanup` bits: measured, filled, smoothed (0 = missing).
    suspect : (F, 12) a segment touching the joint changed length abruptly.
    gates : per camera, the detection settings its blobs were found with (lower than the session's
    for a camera that showed its balls dim); empty where not known.
    """

    track: JointTrack
    errors: np.ndarray
    views: np.ndarray
    cameras: tuple[CameraTrack, ...]
    status: np.ndarray
    suspect: np.ndarray
    warnings: tuple[str, ...] = ()
    gates: tuple[DetectionSettings, ...] = ()

    @property
    def measured(self) -> np.ndarray:
        """(F, 12) bool: the joint was triangulated (not filled in)."""
        return (self.status & MEASURED) > 0

    @property
    def filled(self) -> np.ndarray:
        """(F, 12) bool: the joint was filled in across a gap."""
        return (self.status & FILLED) > 0

    def summary(self) -> str:
        """One line on what was found, the same in the command line and the window."""
        frames, joints = self.status.shape
        return (f"{frames} frames, {int(self.measured.sum())} of {frames * joints} joint-frames triangulated, "
                f"{int(self.filled.sum())} filled")


def label_paper(blobs: list[Blobs | None], colour_joints: dict[int, tuple[int, ...]]) -> np.ndarray:
    """The thesis' labelling in one camera: the higher of two blobs is the upper joint,
    a lone blob the nearest last-seen joint. Returns (F, 12) blob indices, -1 where none."""
    assignment = np.full((len(blobs), len(JOINTS)), -1)
    last_known = np.full((len(JOINTS), 2), np.nan)
    for f, found in enumerate(blobs):
        if found is None:
            continue
        assignment[f] = label_blobs(found, colour_joints, last_known)
        named = assignment[f] >= 0
        last_known[named] = found.centres[assignment[f, named]]
    return assignment


def _camera_track(blobs: list[Blobs | None], assignment: np.ndarray, flags: np.ndarray) -> CameraTrack:
    """Points, areas, radii, centroids and outline moments of the named blobs, and the blobs left unnamed.

    blobs : one camera's Blobs per session frame (None where it has no image);
    assignment : (F, 12) blob index per joint, -1 where none.
    """
    has_image = np.array([b is not None for b in blobs], bool)
    found = [b for b in blobs if b is not None]
    counts = np.array([len(b) if b is not None else 0 for b in blobs])
    first = np.concatenate([[0], np.cumsum(counts)])  # each frame's first blob in the take's list
    # The take's blobs in one list, with one blank blob at the end for the joints not named.
    blank = Blobs(np.full((1, 2), np.nan), np.full((1, 2), np.nan), np.zeros(1, np.int64), np.zeros(1, np.uint8),
                  np.zeros((1, 4), np.int32), np.zeros(1), np.full((1, len(OUTLINE_MOMENTS)), np.nan))
    centres, centroids, areas, colours, _, radii, moments = join_blob_arrays([*found, blank])
    named = assignment >= 0
    which = np.where(named, first[:-1, None] + assignment, first[-1])  # (F, 12) into the list
    used = np.zeros(first[-1], bool)
    used[which[named]] = True
    spare = np.nonzero(~used)[0]
    leftover = SpareBlobs(np.searchsorted(first, spare, side="right") - 1, colours[spare], centres[spare],
                          areas[spare], radii[spare])
    return CameraTrack(centres[which], areas[which], radii[which], has_image, leftover, flags, centroids[which],
                       moments[which])


OTHER_BALL_PX = 12.0
"""A left-out view whose blob lies farther than this (and than its ball's diameter) from the point's image
shows another ball: a partly hidden ball's centre errs by its radius at most."""


WHOLE_BALL_SHARE = 0.75
"""A blob showing this much of its ball's disk or more is that whole ball (up to `MERGED_SHARE`): its centre
errs by far less than the ball's radius, which a partly hidden ball's may."""
MERGED_SHARE = 1.3
"""A blob larger than its ball's disk by this much may be two balls merged: its centre lies between them."""


def _views_of_other_balls(cameras: list[Camera], solved: Triangulation, pixels: np.ndarray, radii: np.ndarray,
                          whole: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """(C, N) bool: the named views that triangulation left out of a solved point and that lie too far
    from its image to be that ball (`OTHER_BALL_PX`); with `whole`, (C, N) the blobs' areas and the share of
    its ball's disk each shows (`visible_share`), also a blob showing a whole ball (`WHOLE_BALL_SHARE`) that
    lies farther from the image than that ball's radius (and `OUTLIER_PX`): another ball of the colour, in
    front of the joint's own, hidden one, or beside it. pixels : (C, N, 2) raw; radii : (C, N) pixels."""
    left_out = np.isfinite(pixels[..., 0]) & ~solved.views.T & np.isfinite(solved.points).all(axis=1)
    if not left_out.any():
        return left_out
    with np.errstate(invalid="ignore", divide="ignore"):
        error = np.linalg.norm(Rig.of(cameras).project(solved.points) - pixels, axis=-1)
        other = error > np.maximum(OTHER_BALL_PX, 2 * radii)
        if whole is not None:
            areas, share = whole
            # The disk's radius in the image, from the blob's area and the share of the disk it shows.
            beyond = error > np.maximum(np.sqrt(areas / (np.pi * share)), OUTLIER_PX)
            other |= (share >= WHOLE_BALL_SHARE) & (share <= MERGED_SHARE) & beyond
        return left_out & other


def _unname(per_view: tuple[np.ndarray, ...], views: np.ndarray) -> None:
    """Take the names of `views` (C, F * 12) bool away in `per_view` (as in `_mend_names`), in place."""
    count_c = views.shape[0]
    for array, blank in zip(per_view, UNNAMED_VIEW, strict=True):
        array.reshape(count_c, views.shape[1], -1)[views] = blank


def _uncorrected(runs: list[tuple[int, int, int, int, int | slice]],
                 corrected: np.ndarray) -> list[tuple[int, int, int, int, int | slice]]:
    """The runs (joint, twin, start, stop, camera(s)) none of whose views the user named by hand (`corrected`,
    (C, F, 12) bool)."""
    return [(j, k, start, stop, c) for j, k, start, stop, c in runs if not corrected[c, start:stop][..., [j, k]].any()]


def _same_views(run: tuple[int, int, int, int, int | slice], other: tuple[int, int, int, int, int | slice]) -> bool:
    """Whether two runs (joint, twin, start, stop, camera) swap some of the same views (exchanging them twice
    would undo both)."""
    (j, k, start, stop, c), (j2, k2, start2, stop2, c2) = run, other
    return {j, k} == {j2, k2} and c == c2 and start < stop2 and start2 < stop


def _mend_names(
    cameras: list[Camera], per_view: tuple[np.ndarray, ...], first: Triangulation, fresh: np.ndarray,
    colour_joints: dict[int, tuple[int, ...]], corrected: np.ndarray, solve: Solve,
) -> tuple[Triangulation, list[SpareBlobs]]:
    """Mend, over the whole take, the names the tracker got wrong frame by frame, and triangulate again
    where they changed: runs named the other way round from the run after them, a ball going on across
    (`carried_over_runs`); runs followed under swapped names (in every camera, then in one); views of other
    balls the triangulation left out; and two-view points the actor's own segment lengths deny.

    per_view : the labelled views' pixels (C, F, 12, 2) first, then their areas, radii, centroids and
    outline moments, each (C, F, 12, ...), changed in place. first : the pixels' triangulation.
    corrected : (C, F, 12) bool, views the user named by hand: never changed here. solve : triangulates
    them again. Returns the triangulation of the mended names and, per camera, the blobs unnamed here.
    """
    pixels = per_view[0]
    count_c, frame_count = pixels.shape[:2]
    flat_pixels = pixels.reshape(count_c, -1, 2)

    def joints_of(solved: Triangulation) -> np.ndarray:
        return solved.points.reshape(frame_count, len(JOINTS), 3)

    # A ball that goes on under its twin's name where the tracker named the colour afresh: the later names stand.
    carried, fresh = carried_over_runs(joints_of(first), first.errors.reshape(frame_count, len(JOINTS)), fresh,
                                       colour_joints)
    carried = _uncorrected([(*run, slice(None)) for run in carried], corrected)
    swapped = np.zeros((count_c, frame_count, len(JOINTS)), bool)  # named the other way round from the tracker

    def exchange(runs: list[tuple[int, int, int, int, int | slice]]) -> None:
        _swap_names(per_view, runs)
        for j, k, start, stop, c in runs:
            swapped[c, start:stop, [j, k]] ^= True

    if carried:
        exchange(carried)
        first = solve(flat_pixels)
    # Where one joint of a colour was named afresh beside its followed twin, both keep their names (right or wrong).
    renamed = renamings(joints_of(first), fresh, colour_joints)
    finders = (
        # Every colour on a joint and its twin, the whole body named as its mirror image: knees bent backwards.
        lambda: [(*run, slice(None)) for run in mirrored_body_runs(joints_of(first), colour_joints)],
        # Several colours named the other way round from the first frame to the last show in the body's proportions.
        lambda: [(*run, slice(None)) for run in misproportioned_colours(joints_of(first), fresh, colour_joints)],
        # Several colours named the other way round at once from the take's first frame, until named right again.
        lambda: [(*run, slice(None)) for run in misproportioned_beginnings(joints_of(first), fresh, colour_joints)],
        # A run one camera followed onto the twin's balls shows in views that disagree with the other cameras'.
        lambda: disagreeing_runs(cameras, pixels, joints_of(first), fresh, colour_joints),
        # A camera following the twin's ball under the name the others give the one they see misses their point.
        lambda: odd_camera_runs(cameras, pixels, joints_of(first), fresh, colour_joints),
        # A twin named by one camera alone, both named the other way round everywhere, shows along its view's ray.
        lambda: lone_view_runs(cameras, pixels, joints_of(first), fresh, colour_joints),
        # A run named swapped shows in a trunk no human could have, in any pose.
        lambda: [(*run, slice(None)) for run in twisted_runs(joints_of(first), renamed, colour_joints)],
        # A run named upside down shows once the actor stands.
        lambda: [(*run, slice(None)) for run in inverted_runs(joints_of(first), renamed, colour_joints)],
        # A run one camera named swapped from its start, fitting its own lengths, shows in wandering segments (before
        # the whole-run swaps: where two cameras alone see the pair, swapping both only exchanges the wrong points).
        lambda: steadier_camera_swaps(cameras, pixels, joints_of(first), fresh, colour_joints, solve=solve),
        # A run followed under swapped names shows in wandering segment lengths.
        lambda: [(*run, slice(None)) for run in swapped_runs(joints_of(first), fresh, colour_joints)],
        # A ball followed under its twin's name as the two pass shows in the handovers that bracket it.
        lambda: [(*run, slice(None)) for run in handed_over_runs(
            joints_of(first), first.errors.reshape(frame_count, len(JOINTS)), colour_joints)],
        # A run one camera named swapped shows in segments far from the actor's own lengths: swapped there.
        lambda: camera_swaps(cameras, pixels, joints_of(first), fresh, colour_joints, solve=solve),
        # A run followed under swapped names shows in a segment a body keeps rigid, wandering as named.
        lambda: [(*run, slice(None)) for run in steadier_runs(joints_of(first), fresh, colour_joints)],
        # Two balls of a colour passing, followed onto each other in every camera midway through a run.
        lambda: [(*run, slice(None)) for run in passed_stretches(joints_of(first), colour_joints)],
        # A joint placed for one frame alone on the ball its twin goes on with: the two named the other way round there.
        lambda: [(*run, slice(None)) for run in carried_lone_frames(joints_of(first), colour_joints)],
        # A camera naming the twin's ball as a joint two cameras see: its view pairs with the twin's, not the joint's.
        lambda: twin_paired_views(cameras, pixels, joints_of(first), first.errors.reshape(frame_count, len(JOINTS)),
                                  first.views.reshape(frame_count, len(JOINTS), count_c), colour_joints),
    )
    for find in finders:  # each judges the names as the ones before it left them
        runs = _uncorrected(find(), corrected)
        if runs:
            exchange(runs)
            first = solve(flat_pixels)
    # A short run between two swapped runs of its colour in a camera was too short to show it: swapped too; and so
    # was a take's short first run, before a swapped run, whose ball goes on in it under the twin's name.
    between = _uncorrected(sandwiched_runs(swapped, fresh, colour_joints)
                           + leading_runs(pixels, swapped, fresh, colour_joints), corrected)
    if between:
        _swap_names(per_view, between)
        first = solve(flat_pixels)
    # The triangulation left out these views: named wrongly, they must not show under that name either.
    wrong = _views_of_other_balls(cameras, first, flat_pixels, per_view[2].reshape(count_c, -1))
    # Two views of two balls that met by chance: the actor's own segment lengths deny the point.
    met_by_chance = doubtful_joints(joints_of(first), first.views.sum(axis=1).reshape(frame_count, len(JOINTS)),
                                    take_lengths(joints_of(first)))
    wrong |= met_by_chance.reshape(1, -1) & np.isfinite(flat_pixels[..., 0])
    wrong &= ~corrected.reshape(count_c, -1)
    freed = _unnamed_blobs(per_view, wrong.reshape(count_c, frame_count, len(JOINTS)), colour_joints)
    _unname(per_view, wrong)
    return (solve(flat_pixels) if met_by_chance.any() else first), freed


def _repair_pairings(per_view: tuple[np.ndarray, ...], repairs: list[Repair]) -> None:
    """`relabel.repaired_pairings`' exchanges made in `per_view` (as in `_mend_names`), in place: each joint's
    dropped view unnamed, and the blob named as the joint (its lone view unnamed first where a twin held it)."""
    pixels, areas, radii = per_view[:3]
    gone = np.zeros(pixels.shape[:3], bool)
    for repair in repairs:
        gone[repair.dropped, repair.frame, repair.joint] = True
        if repair.held_by >= 0:
            gone[repair.camera, repair.frame, repair.held_by] = True
    _unname(per_view, gone.reshape(len(pixels), -1))
    for repair in repairs:
        view = (repair.camera, repair.frame, repair.joint)
        pixels[view] = repair.centre
        areas[view] = repair.area
        radii[view] = repair.radius


def _unnamed_blobs(per_view: tuple[np.ndarray, ...], views: np.ndarray,
                   colour_joints: dict[int, tuple[int, ...]]) -> list[SpareBlobs]:
    """Per camera, the blobs of the named `views` (C, F, 12) bool about to be unnamed, as `SpareBlobs` (the joint's
    colour the blob's): a blob taken from the wrong joint is still a ball, perhaps its twin's."""
    colour_of = joint_colours(colour_joints).astype(np.uint8)  # as blobs' colours are
    pixels, areas, radii = per_view[:3]
    out = []
    for c in range(len(views)):
        frames, joints = np.nonzero(views[c])
        out.append(SpareBlobs(frames, colour_of[joints], pixels[c, frames, joints], areas[c, frames, joints],
                              radii[c, frames, joints]))
    return out


def _lone_rays(cameras: Sequence[Camera], pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The camera centre and unit ray (world frame, millimetres), each (F, 12, 3), of every joint-frame
    named in exactly one camera of the (C, F, 12, 2) named `pixels`; NaN elsewhere."""
    named = np.isfinite(pixels[..., 0])
    lone = named & (named.sum(axis=0) == 1)
    origins = np.full(pixels.shape[1:3] + (3,), np.nan)
    directions = np.full_like(origins, np.nan)
    for c, cam in enumerate(cameras):
        if lone[c].any():
            directions[lone[c]] = cam.ray_directions(cam.undistort_points(pixels[c][lone[c]]))
            origins[lone[c]] = cam.position
    return origins, directions


def _lengths_or_typical(points: np.ndarray) -> np.ndarray:
    """(S,) each segment's median length over the take's joints (F * 12, 3), a typical adult's where never
    measured."""
    lengths = take_lengths(points.reshape(-1, len(JOINTS), 3))
    return np.where(np.isfinite(lengths), lengths, BONE_LENGTHS_MM)


def _swap_names(per_view: tuple[np.ndarray, ...], runs: list[tuple[int, int, int, int, int | slice]]) -> None:
    """Give joints j and k each other's views in frames start..stop of the camera(s) given, in every array."""
    for j, k, start, stop, cameras in runs:
        for array in per_view:
            array[cameras, start:stop, [j, k]] = array[cameras, start:stop, [k, j]]


SPLIT_MARGIN_PX = 2.0
"""Two balls' expected outlines this close (or overlapping) in an image may have made one blob there."""
_MERGED_AREA_SHARE = 1.2
"""A blob that two balls made is at least this much larger than the larger ball alone."""


PAIR_MISS_PX = 3.5
"""A point of two views that miss it by this much (RMS) or more is of two balls' rays: over the pairing sweeps'
takes all 51 such points lay 68-346 mm from the ball, and no point within 30 mm of its ball missed by more than
3.42 px (a few points of two balls' rays miss by less, 2-3.5 px, and are left to the other checks) ..."""
PAIR_MISS_SHARE = 5.0
"""... or, where the calibration is looser, by this many times the take's typical miss."""


def _drop_late_strays(per_view: tuple[np.ndarray, ...], solved: Triangulation, corrected: np.ndarray) -> Triangulation:
    """`solved` without its two-view points that leave their path (`relabel.strays`) or whose views miss them
    (`PAIR_MISS_PX`), whose views lose their names: a view named after the names were mended (a split blob, a
    lone ball) can make a point of two balls' rays with a view named wrongly, which the mending never saw.
    per_view : as in `_mend_names`, changed in place; corrected : (C, F, 12) views named by hand, which stay
    (and keep their point)."""
    count_c, frame_count = per_view[0].shape[:2]
    views = solved.views.reshape(frame_count, len(JOINTS), count_c)
    points = solved.points.reshape(frame_count, len(JOINTS), 3)
    pairs = views.sum(axis=-1) == 2
    typical = float(nan_median(solved.errors)) if np.isfinite(solved.errors).any() else 0.0
    with np.errstate(invalid="ignore"):
        missed = solved.errors.reshape(frame_count, len(JOINTS)) > max(PAIR_MISS_PX, PAIR_MISS_SHARE * typical)
    missed &= pairs
    late = (strays(points, views.sum(axis=-1), take_lengths(points)) | missed) & ~corrected.any(axis=0)
    if not late.any():
        return solved
    _unname(per_view, (views & late[..., None]).transpose(2, 0, 1).reshape(count_c, -1))
    dropped = late.reshape(-1)
    return Triangulation(np.where(dropped[:, None], np.nan, solved.points), np.where(dropped, np.nan, solved.errors),
                         solved.views & ~dropped[:, None])


def _split_merged_views(
    opened: OpenedSession, detected: list[list[Blobs | None]], per_view: tuple[np.ndarray, ...], flags: np.ndarray,
    joints: np.ndarray, radius_mm: float, colour_joints: dict[int, tuple[int, ...]], corrected: np.ndarray,
    gates: Sequence[DetectionSettings],
) -> int:
    """Split the blobs where two balls of one colour met in an image into the two balls (`core.split`),
    and name each from its own part: the tracker could name neither from one blob.

    detected : each camera's Blobs per session frame, found with its `gates`; per_view : as in `_mend_names`,
    changed in place;
    flags : (C, F, 12) tracking flags, SPLIT set (MERGED cleared) where a view was split; joints :
    (F, 12, 3) the first triangulation, millimetres. Returns the number of views named so.
    """
    cameras = opened.cameras
    count_c, frame_count = flags.shape[:2]
    joints = joints.copy()
    unknown = ~np.isfinite(joints).all(axis=-1)  # (F, 12)
    # Where a ball the tracker saw merged is not triangulated, the frames around it tell where it was; so
    # they do for one whose twin is known (hidden from all cameras but one, whose one blob of the colour
    # may be the twin's name on it), though not well enough to split a blob by.
    twin_known = np.zeros_like(unknown)
    for pair in colour_joints.values():
        if len(pair) == 2:
            twin_known[:, list(pair)] = ~unknown[:, list(pair[::-1])]
    merged = (flags & MERGED).any(axis=0) & unknown
    guessed = twin_known & unknown & ~merged
    for f, j in zip(*np.nonzero(merged | guessed), strict=True):
        joints[f, j] = expected_position(joints[:, j], np.zeros(frame_count, bool), int(f))
    guessed &= np.isfinite(joints).all(axis=-1)
    rig = Rig.of(cameras)
    flat = joints.reshape(-1, 3)
    images = rig.project(flat).reshape(count_c, frame_count, len(JOINTS), 2)
    depth, focal = _depths(cameras, flat)
    with np.errstate(invalid="ignore", divide="ignore"):
        ball_px = (focal * radius_mm / depth).reshape(count_c, frame_count, len(JOINTS))
    candidates = []
    for colour, pair in colour_joints.items():
        if len(pair) != 2:
            continue
        j, k = pair
        with np.errstate(invalid="ignore"):
            apart = np.linalg.norm(images[:, :, j] - images[:, :, k], axis=-1)
            touching = apart < ball_px[:, :, j] + ball_px[:, :, k] + SPLIT_MARGIN_PX
        touching &= ~(corrected[:, :, j] & corrected[:, :, k])
        candidates += [(int(c), int(f), colour, j, k) for c, f in zip(*np.nonzero(touching), strict=True)]
    splitter = _ViewSplitter(opened, per_view, flags, joints, images, ball_px, radius_mm, corrected,
                             depth.reshape(count_c, frame_count, len(JOINTS)), guessed, gates)
    named = 0
    for c in sorted({c for c, *_ in candidates}):
        with open_recording(opened.session.video_path(c), opened.session.fps) as video:
            for _, f, colour, j, k in (m for m in candidates if m[0] == c):
                named += splitter.split(video, c, f, detected[c][f], colour, (j, k))
    return named


class _ViewSplitter:
    """`_split_merged_views`' inputs over the whole take, to split one camera frame's blob at a time.

    per_view, flags, corrected : as `_split_merged_views` has them (the first two changed in place);
    joints : (F, 12, 3) mm, with the frames around a merged ball's standing in for it; images :
    (C, F, 12, 2) their pixels; ball_px : (C, F, 12) the balls' radii there, pixels; depth : (C, F, 12)
    their depths, millimetres; guessed : (F, 12) joints placed from the frames around only because their
    twin is known there; gates : each camera's detection settings.
    """

    def __init__(self, opened: OpenedSession, per_view: tuple[np.ndarray, ...], flags: np.ndarray,
                 joints: np.ndarray, images: np.ndarray, ball_px: np.ndarray, radius_mm: float,
                 corrected: np.ndarray, depth: np.ndarray, guessed: np.ndarray,
                 gates: Sequence[DetectionSettings]) -> None:
        self.opened, self.per_view, self.flags, self.corrected = opened, per_view, flags, corrected
        self.joints, self.images, self.ball_px, self.radius_mm = joints, images, ball_px, radius_mm
        self.depth, self.guessed, self.gates = depth, guessed, gates

    def split(self, video: Any, c: int, f: int, found: Blobs | None, colour: int, pair: tuple[int, int]) -> int:
        """Split camera `c`'s blob of `colour` at session frame `f` (`video` its recording, `found` its
        blobs there) where both joints of `pair` lie on it; the number of views named."""
        if found is None or not len(found):
            return 0
        j, k = pair
        ball_px = self.ball_px[c, f]
        with np.errstate(invalid="ignore"):
            reach = found.radii[:, None] + MERGE_MARGIN_PX
            near = np.linalg.norm(found.centres[:, None] - self.images[c, f][[j, k]][None], axis=-1) <= reach
            big = found.areas >= _MERGED_AREA_SHARE * np.pi * np.nanmax(ball_px[[j, k]]) ** 2
        on_both = (found.colours == colour) & near.all(axis=1)
        # A joint placed from the frames around only because its twin is known is not good enough to split by.
        merged = np.nonzero(on_both & big & ~self.guessed[f, [j, k]].any())[0]
        if not len(merged) and on_both.sum() == 1:
            return self._name_front(c, f, found, int(np.argmax(on_both)), pair)
        frame = video.read(f + self.opened.session.cameras[c].offset) if len(merged) else None
        if frame is None:
            return 0
        blob = int(merged[0])
        outline = blob_outline(frame, found.bboxes[blob], colour, self.gates[c])
        if outline is None:
            return 0
        shapes, centres, shifts = silhouette_shapes([self.opened.cameras[c]], self.joints[f][[j, k]], self.radius_mm)
        split = split_blob(outline.points, outline.weights, shapes[0], centres[0])
        if split is None:
            return 0
        pixels, areas, radii, centroids, moments = self.per_view
        flags = self.flags
        named = 0
        for slot, joint in enumerate(pair):
            if self.corrected[c, f, joint]:
                continue
            centre = split.centres[slot] + shifts[0, slot]
            pixels[c, f, joint] = centroids[c, f, joint] = centre
            areas[c, f, joint] = max(1, round(outline.area * split.shares[slot]))
            radii[c, f, joint] = ball_px[joint]
            moments[c, f, joint] = np.nan  # placed already from its known outline
            flags[c, f, joint] = (flags[c, f, joint] & (0xFF ^ MERGED)) | SPLIT
            named += 1
        return named

    def _name_front(self, c: int, f: int, found: Blobs, blob: int, pair: tuple[int, int]) -> int:
        """Give camera `c`'s blob `blob` at frame `f`, on which both joints of `pair` lie but no bigger than one
        ball, to the joint nearer the camera: the other is hidden behind it. Its twin loses the blob if it had
        it. Returns 1 where the blob was given, else 0."""
        depth = self.depth[c, f, list(pair)]
        if not np.isfinite(depth).all():
            return 0
        if self.guessed[f, list(pair)].any() and abs(depth[0] - depth[1]) < 2 * self.radius_mm:
            return 0  # a joint placed from the frames around tells no nearer order than a ball's size
        front, back = pair if depth[0] < depth[1] else pair[::-1]
        pixels, areas, radii, centroids, moments = self.per_view
        if self.corrected[c, f, front] or self.corrected[c, f, back] or np.isfinite(pixels[c, f, front, 0]):
            return 0
        if np.allclose(pixels[c, f, back], found.centres[blob]):
            for array, blank in zip(self.per_view, UNNAMED_VIEW, strict=True):
                array[c, f, back] = blank
        pixels[c, f, front], centroids[c, f, front] = found.centres[blob], found.centroids[blob]
        areas[c, f, front], radii[c, f, front] = found.areas[blob], found.radii[blob]
        moments[c, f, front] = found.moments[blob] if found.moments is not None else np.nan
        self.flags[c, f, front] &= 0xFF ^ MERGED
        return 1


KNOWN_OUTLINE_PASSES = 1
"""Rounds of fitting each ball's known outline around its triangulated point, then triangulating again
(a second round moved the takes' RMS by 0.01 mm at most)."""

BALL_SIZE_TOLERANCE = 0.25
"""The balls' size measured from the footage may differ from [calibration.balls] by this share before it is said."""


def _ball_sizes_mm(cameras: list[Camera], points: np.ndarray, areas: np.ndarray, radii: np.ndarray,
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each view's ball radius in millimetres as its blob shows it (fitted pixel radius x depth / focal
    length), NaN where a view has no blob or its point lies behind the camera (wrong there); with the
    depths (C, N) and focal lengths (C, 1) used.

    points : (N, 3) triangulated; areas, radii : (C, N) blob areas and fitted pixel radii.
    """
    depth, focal = _depths(cameras, points)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where((areas > 0) & (depth > 0), radii * depth / focal, np.nan), depth, focal


def _depths(cameras: list[Camera], points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each camera's depth (C, N) millimetres of points (N, 3), and its focal length (C, 1) pixels."""
    return (np.stack([cam.to_camera(points)[:, 2] for cam in cameras]),
            np.array([cam.matrix[0, 0] for cam in cameras])[:, None])


def _view_weights(share: np.ndarray) -> np.ndarray:
    """(C, N) the trust in each view of a ball showing `share` (C, N) of its disk: a partly hidden ball's centre
    is less certain."""
    return np.clip(share, 0.05, 1.0) ** 2


def _ball_radius(opened: OpenedSession, points: np.ndarray, areas: np.ndarray, radii: np.ndarray,
                 ) -> tuple[float, str | None]:
    """The balls' radius in millimetres: `[calibration.balls]`'s, or the footage's with a warning
    where they disagree by more than `BALL_SIZE_TOLERANCE` (another set of balls, a wrong setting).

    points : (N, 3) first triangulation; areas, radii : (C, N) blob areas and fitted pixel radii.
    """
    configured = opened.session.ball_diameter_mm / 2
    sizes, _, _ = _ball_sizes_mm(opened.cameras, points, areas, radii)
    if np.isfinite(sizes).sum() < 50:
        return configured, None
    measured = nan_median(sizes)
    if abs(measured / configured - 1) <= BALL_SIZE_TOLERANCE:
        return configured, None
    return measured, (f"the balls look {2 * measured:.0f} mm across in the footage but [calibration.balls] "
                      f"diameter_mm is {2 * configured:g}: ball centres are fitted for the size the footage shows")


def visible_share(cameras: list[Camera], points: np.ndarray, areas: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """How much of each detected ball's disk the blob shows, from the ball's true size.

    The ball's radius in millimetres is estimated from the data itself (the
    median of fitted pixel radius x depth / focal length); each view's
    expected disk then follows from its depth. A partly hidden ball shows a
    smaller share, and its centre is less certain.

    points : (N, 3) first triangulation; areas, radii : (C, N) per view.
    Returns (C, N) share, NaN where a view has no detection or no depth.
    """
    sizes, depth, focal = _ball_sizes_mm(cameras, points, areas, radii)
    with np.errstate(invalid="ignore", divide="ignore"):
        if not np.isfinite(sizes).any():
            return np.full(areas.shape, np.nan)
        radius_mm = nan_median(sizes)
        expected = np.pi * (focal * radius_mm / depth) ** 2
        return np.where((areas > 0) & (depth > 0), areas / expected, np.nan)


SHARED_POINTS = 2000
"""Points from which work on each is shared with a spare worker (fewer cost more to send than to solve)."""

Part = TypeVar("Part")


def _in_halves(spare: SpareWorkers | None, call: Callable[..., Part], count: int,
               args_of: Callable[[slice], tuple[Any, ...]], join: Callable[[Part, Part], Part]) -> Part:
    """call(*args_of(points)) for `count` points, each point's answer its own: the first half of the
    points in a spare camera worker while this process does the rest, the halves' answers then joined.
    Once the videos are decoded, the workers' cores would stand idle while this process finishes alone."""
    if spare is None or count < SHARED_POINTS:
        return call(*args_of(slice(None)))
    first = spare.beside(call, *args_of(slice(None, count // 2)))
    rest = call(*args_of(slice(count // 2, None)))
    return join(first(), rest)


def _triangulate(spare: SpareWorkers | None, cameras: list[Camera], pixels: np.ndarray,
                 weights: np.ndarray | None = None) -> Triangulation:
    """`triangulate`, shared with a spare worker (`_in_halves`)."""
    def args_of(part: slice) -> tuple[Any, ...]:
        return cameras, pixels[:, part], OUTLIER_PX, None if weights is None else weights[:, part]

    return _in_halves(spare, triangulate, pixels.shape[1], args_of, lambda a, b: join_triangulations([a, b]))


def _refit_centres(spare: SpareWorkers | None, cameras: list[Camera], points: np.ndarray, free_centres: np.ndarray,
                   centroids: np.ndarray, moments: np.ndarray, radius_mm: float) -> np.ndarray:
    """`silhouette.refit_centres`, shared with a spare worker (`_in_halves`)."""
    return _in_halves(spare, refit_centres, len(points),
                      lambda part: (cameras, points[part], free_centres[:, part], centroids[:, part], moments[:, part],
                                    radius_mm),
                      lambda a, b: np.concatenate([a, b], axis=1))


HIDDEN_FIT_FRAMES = 256
"""Session frames whose views' outlines are fitted at a time (`_fit_hidden_balls`): a long take's outline points,
gathered at once, would take hundreds of megabytes."""
MIN_OUTLINE_POINTS = 5
"""Outline points a blob needs for its ball's outline to be fitted to them."""
SLIVER_SHARE = 0.2
"""A blob showing less of its ball's disk than this is a sliver, and which side of it the ball lies on its outline
seldom tells: its centre so far, between the two, stands. On ten takes the 110 slivers' fits erred by 5.1 px RMS
against 5.6 px as they were, but 12 by more than 6 px against 3."""


def _views_outlines(blobs: list[Blobs | None], centres: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The outline points of the blob each view is the centre of, in one camera.

    blobs : the camera's Blobs for each of F frames (None where no image); centres : (F, 12, 2) the views'
    blob centres (NaN where none). Returns points (P, 2) float16 pixels from each blob's centroid and weights
    (P,) float32 0-1, view after view, and counts (F * 12,) points per view (0 where the view is no blob's
    centre, or its blob kept no outline).
    """
    frames, joints = centres.shape[:2]
    per_frame = np.array([0 if b is None or b.outlines is None else len(b) for b in blobs])
    counts = np.zeros((frames, joints), np.int64)
    if not per_frame.any():
        return np.empty((0, 2), np.float16), np.empty(0, np.float32), counts.reshape(-1)
    kept = [b for b in blobs if b is not None and b.outlines is not None]
    lines = Outlines.join([b.outlines for b in kept])
    # Each frame's blob centres side by side (NaN beyond its last), to find each view's blob among them.
    own = np.arange(per_frame.max())[None] < per_frame[:, None]  # (F, B)
    padded = np.full((*own.shape, 2), np.nan)
    padded[own] = np.concatenate([b.centres for b in kept])
    same = (padded[:, None] == centres[:, :, None]).all(axis=-1)  # (F, 12, B)
    found = same.any(axis=-1)
    blob = (np.cumsum(per_frame) - per_frame)[:, None] + same.argmax(axis=-1)  # (F, 12) into the joined list
    counts[found] = lines.counts[blob[found]]
    first = (np.cumsum(lines.counts) - lines.counts)[blob[found]]  # each found view's first point
    index = np.arange(counts.sum()) + np.repeat(first - (np.cumsum(counts[found]) - counts[found]), counts[found])
    return lines.points[index], lines.weights[index] / np.float32(255), counts.reshape(-1)


def _fit_hidden_balls(
    spare: SpareWorkers, cameras: list[Camera], detected: list[list[Blobs | None]], points: np.ndarray,
    free_centres: np.ndarray, centres: np.ndarray, centroids: np.ndarray, areas: np.ndarray, eligible: np.ndarray,
    radius_mm: float,
) -> np.ndarray:
    """Ball centres in every view from the outline of each ball's known size fitted to its blob's outline points,
    where part of it may be hidden (`silhouette.fit_hidden_outlines`): `HIDDEN_FIT_FRAMES` at a time, each
    camera's in a spare worker while this process gathers the next (or here, one at a time, with none).

    detected : each camera's Blobs per session frame; points : (F * 12, 3) triangulated joints, millimetres,
    whose images hold the outlines (`silhouette.PRIOR_PULL`); free_centres : (C, F * 12, 2) the views' blob
    centres; centres : (C, F * 12, 2) the centres so far (the start); centroids : (C, F * 12, 2); areas :
    (C, F * 12) the blobs' pixels; eligible : (C, F * 12) the views whose blobs may be fitted.
    Returns (C, F * 12, 2): the fitted centres where the fit settled within a ball's radius of the start and
    the blob is no sliver (`SLIVER_SHARE`), the centres so far elsewhere.
    """
    frame_count = len(detected[0])
    out = centres.copy()
    fits = []  # per camera and stretch: its views, where an outline centred on their centroids puts the ball, the fit
    bounds = np.linspace(0, frame_count, -(-frame_count // HIDDEN_FIT_FRAMES) + 1).astype(int)
    for begin, end in zip(bounds[:-1], bounds[1:], strict=True):
        part = slice(begin * len(JOINTS), end * len(JOINTS))
        shapes, outline_centres, shifts = silhouette_shapes(cameras, points[part], radius_mm)
        for c in range(len(cameras)):
            gathered, weights, counts = _views_outlines(
                detected[c][begin:end], free_centres[c, part].reshape(end - begin, len(JOINTS), 2))
            # Where the point's image lies farther than the ball's radius from the view (another ball's, or the
            # rig is off), the triangulation says nothing of where on its blob the ball lies.
            with np.errstate(invalid="ignore"):
                usable = (eligible[c, part] & (counts >= MIN_OUTLINE_POINTS) & np.isfinite(shapes[c]).all(axis=(1, 2))
                          & np.isfinite(outline_centres[c]).all(axis=1) & np.isfinite(centres[c, part]).all(axis=1)
                          & (np.linalg.norm(outline_centres[c] + shifts[c] - centres[c, part], axis=1)
                             < outline_radii(shapes[c])))
            if not usable.any():
                continue
            which = np.nonzero(usable)[0]
            keep = np.repeat(usable, counts)
            middle = centroids[c, part][which] + shifts[c, which]
            args = (gathered[keep], weights[keep], counts[which], shapes[c, which], centres[c, part][which] - middle,
                    outline_centres[c, which] + shifts[c, which] - middle)
            fitted = spare.beside(fit_hidden_outlines, *args)
            fits.append((c, part.start + which, middle, outline_radii(shapes[c, which]),
                         fitted if spare.there else fitted()))
    for c, views, middle, radius_px, fitted in fits:
        placed = middle + (fitted() if callable(fitted) else fitted)
        with np.errstate(invalid="ignore"):
            taken = ((np.linalg.norm(placed - centres[c, views], axis=1) < radius_px)
                     & (areas[c, views] >= SLIVER_SHARE * np.pi * radius_px**2))
        out[c, views[taken]] = placed[taken]
    return out


def process_session(
    opened: OpenedSession, progress: ProgressCallback | None = None, stop: threading.Event | None = None,
    use_processes: bool = True, start_method: str | None = None, labelling: str = "tracking",
    cleanup: CleanupSettings = DEFAULT_CLEANUP, workers: CameraWorkers | None = None,
) -> ProcessResult:
    """Detect, label and triangulate every session frame.

    Each camera is analysed in its own worker (`detection.CameraWorkers`: a
    process by default, a thread with `use_processes=False`; `start_method`
    picks how processes start, by default "fork" where it is safe and "spawn"
    elsewhere, as in a GUI), or by `workers` already started on `opened`.
    `labelling` is "tracking" (joints followed in 3D across views and time,
    see `core.tracking`) or "paper" (the thesis rule, camera by camera).
    `cleanup` says how long a gap to fill and whether to smooth. `progress(done, total)` is called from the
    calling thread about twenty times a second; setting `stop` cancels
    (raises Cancelled).
    """
    if labelling not in LABELLINGS:
        raise ValueError(f"labelling must be one of {LABELLINGS}")
    session = opened.session
    frame_count = opened.session_frames
    stop = stop or threading.Event()
    colour_joints = session.colour_joints()
    count_c = len(session.cameras)
    tracker = LabelTracker(opened.cameras, colour_joints, frame_count) if labelling != "paper" else None

    def track_ready(detections: Detections) -> None:
        # Label the frames every camera has delivered while the videos go on decoding.
        if tracker is not None and detections.ready > tracker.frames_added:
            tracker.add([[detections.blobs[c][f] for c in range(count_c)]
                         for f in range(tracker.frames_added, detections.ready)])

    # Workers handed in are their giver's to stop; they still serve the finishing as spares.
    own = workers is None
    with CameraWorkers(session, use_processes, start_method) if own else nullcontext(workers) as started:
        analysed = started.gather(opened, progress, stop, track_ready)
        track_ready(analysed)
        return _finish(opened, analysed, tracker, labelling, cleanup, progress, started.spare)


def _finish(
    opened: OpenedSession, analysed: Detections, tracker: LabelTracker | None, labelling: str,
    cleanup: CleanupSettings, progress: ProgressCallback | None, spare: SpareWorkers,
) -> ProcessResult:
    """`process_session` once every camera's blobs are in: labels mended, balls' centres refitted,
    joints triangulated and cleaned (with `spare` workers sharing the triangulations)."""
    session = opened.session
    frame_count = opened.session_frames
    colour_joints = session.colour_joints()
    count_c = len(session.cameras)

    def solve(pixels: np.ndarray, weights: np.ndarray | None = None) -> Triangulation:
        return _triangulate(spare, opened.cameras, pixels, weights)

    total = analysed.total
    detected = analysed.blobs
    warnings = list(opened.warnings) + [line for problems in analysed.problems for line in problems or ()]
    blob_counts = np.array([[-1 if b is None else len(b) for b in frames] for frames in detected])
    warnings += blind_camera_warnings([c.name for c in session.cameras], blob_counts, session.detection.min_value,
                                      session.detection.min_chroma)
    if progress is not None:
        progress(total, total)
    if tracker is None:
        assignment = np.stack([label_paper(blobs, colour_joints) for blobs in detected], axis=1)
        flags = np.zeros(assignment.shape, np.uint8)
    else:
        tracked = tracker.result()
        assignment, flags = tracked.assignment, tracked.flags
    apply_corrections(assignment, flags, session.corrections, [c.name for c in session.cameras])
    tracks = [_camera_track(detected[c], assignment[:, c], flags[:, c]) for c in range(count_c)]
    pixels = np.stack([t.points for t in tracks])  # (C, F, 12, 2)
    blob_areas = np.stack([t.areas for t in tracks])
    blob_radii = np.stack([t.radii for t in tracks])
    centroids = np.stack([t.centroids for t in tracks])
    moments = np.stack([t.moments for t in tracks])
    view_flags = np.stack([t.flags for t in tracks])  # (C, F, 12)
    # From here on the tracks hold views of the stacked arrays, which the steps below change in place, not
    # arrays of their own: a long take's copies of them would be tens of megabytes more at the peak.
    tracks = tuple(replace(t, points=pixels[c], areas=blob_areas[c], radii=blob_radii[c], flags=view_flags[c],
                           centroids=centroids[c], moments=moments[c]) for c, t in enumerate(tracks))
    per_view = (pixels, blob_areas, blob_radii, centroids, moments)  # the named views, changed in place below
    spares = [t.spare for t in tracks]  # each camera's blobs its own pass named no joint
    if labelling != "paper":
        own = pixels.copy()
        label_by_other_views(opened.cameras, pixels, blob_areas, blob_radii, spares, colour_joints)
        # A blob named from the other views kept no outline moments here: it keeps its free fit.
        moments[~(pixels == own).all(axis=-1)] = np.nan
    flat_pixels = pixels.reshape(count_c, -1, 2)
    first = solve(flat_pixels)
    if labelling != "paper":
        # What the user corrected by hand stays as they left it.
        corrected = (view_flags & CORRECTED) > 0  # (C, F, 12)
        # A joint named on two balls, one camera's view and a spare blob of its colour in the other one ball.
        fresh = tracked.fresh.copy()
        parted = part_mixed_pairs(opened.cameras, per_view, spares, colour_joints,
                                  first.points.reshape(frame_count, len(JOINTS), 3), corrected)
        if parted:
            first = solve(flat_pixels)
        for j, k, start, stop in parted:  # the two named afresh over the run, as the tracker marks a naming
            fresh[start, [j, k]] = True
            if stop < frame_count:
                fresh[stop, [j, k]] = True
        # A colour's other ball, unnamed in every camera, where the tracker named only one of its joints.
        if name_twins_from_spares(opened.cameras, per_view, spares, colour_joints,
                                  first.points.reshape(frame_count, len(JOINTS), 3), corrected):
            first = solve(flat_pixels)
        first, freed = _mend_names(opened.cameras, per_view, first, fresh, colour_joints, corrected, solve)
        # A blob the twin holds in one camera where the joint's other views point: the two trade there.
        trade_with_twins(opened.cameras, per_view, spares, colour_joints, corrected, taken=freed)
        # Balls only one camera sees, named by elimination: they add no 3D, but they are those joints.
        lone = pixels.copy()
        lengths = _lengths_or_typical(first.points)
        label_lone_balls(opened.cameras, pixels, blob_areas, blob_radii, spares, colour_joints,
                         first.points.reshape(frame_count, len(JOINTS), 3), corrected, lengths=lengths)
        # A twin named now by elimination, by one camera alone, and both named the other way round everywhere.
        lone_swaps = _uncorrected(lone_view_runs(opened.cameras, pixels,
                                                 first.points.reshape(frame_count, len(JOINTS), 3), fresh,
                                                 colour_joints), corrected)
        if lone_swaps:
            _swap_names(per_view, lone_swaps)
        # A colour neither of whose joints is known, each ball seen by one camera alone: the rays tell which.
        label_lone_pairs(opened.cameras, pixels, blob_areas, blob_radii, spares, colour_joints,
                         first.points.reshape(frame_count, len(JOINTS), 3), lengths,
                         corrected)
        # Views of joints named only now (the tracker refused them beside a joint it had named wrongly).
        label_by_other_views(opened.cameras, pixels, blob_areas, blob_radii, spares, colour_joints,
                             fixed=corrected)
        # A camera naming the twin's ball as a joint two cameras see, where a third camera's unnamed blob makes the
        # joint's point with its other view: the twin's ball there, over the tracker's run; the blob is then named.
        explained = _uncorrected(twin_explained_runs(opened.cameras, pixels, spares, fresh,
                                                     colour_joints), corrected)
        if explained:
            _swap_names(per_view, explained)
            label_by_other_views(opened.cameras, pixels, blob_areas, blob_radii, spares,
                                 colour_joints, fixed=corrected)
        # A colour's first run whose ball goes on, in a camera, under the twin's name, now every view is named.
        leading = _uncorrected(leading_runs(pixels, None, fresh, colour_joints), corrected)
        if leading:
            _swap_names(per_view, leading)
        # A twin's ball in front of a joint's, named as that joint in the one camera: the twin's.
        give_to_front_twins(opened.cameras, per_view, colour_joints,
                            first.points.reshape(frame_count, len(JOINTS), 3), corrected)
        # Two cameras nearly in line paired with the wrong one of a third's: its unnamed blob makes the path's point.
        # (The blobs the mending freed are such blobs too: the tracker may have named the ball as the twin.)
        unnamed = [spare.joined(more) for spare, more in zip(spares, freed, strict=True)]
        _repair_pairings(per_view, repaired_pairings(opened.cameras, per_view, unnamed, colour_joints,
                                                     first.points.reshape(frame_count, len(JOINTS), 3), corrected))
        moments[~(pixels == lone).all(axis=-1)] = np.nan
    radius_mm, note = _ball_radius(opened, first.points, blob_areas.reshape(count_c, -1),
                                   blob_radii.reshape(count_c, -1))
    if note:
        warnings.append(note)
    if labelling != "paper":
        _split_merged_views(opened, detected, per_view, view_flags,
                            first.points.reshape(frame_count, len(JOINTS), 3), radius_mm, colour_joints, corrected,
                            analysed.gates)
    free_centres = flat_pixels.copy()
    for done in range(1, KNOWN_OUTLINE_PASSES + 1):
        flat_pixels[...] = _refit_centres(spare, opened.cameras, first.points, free_centres,
                                          centroids.reshape(count_c, -1, 2),
                                          moments.reshape(count_c, -1, len(OUTLINE_MOMENTS)), radius_mm)
        if done < KNOWN_OUTLINE_PASSES:  # the last round's depths serve the weights below as they are
            first = solve(flat_pixels)
    flat_pixels[...] = _fit_hidden_balls(spare, opened.cameras, detected, first.points, free_centres, flat_pixels,
                                         centroids.reshape(count_c, -1, 2), blob_areas.reshape(count_c, -1),
                                         np.isfinite(moments.reshape(count_c, -1, len(OUTLINE_MOMENTS))).all(axis=-1),
                                         radius_mm)

    def solve_weighted(points: np.ndarray) -> tuple[np.ndarray, Triangulation]:
        """Each view's visible share (C, F * 12) with the balls at `points` (F * 12, 3), and the views
        triangulated weighted by it."""
        share = visible_share(opened.cameras, points, blob_areas.reshape(count_c, -1), blob_radii.reshape(count_c, -1))
        return share, solve(flat_pixels, _view_weights(share))

    share, result = solve_weighted(first.points)
    if labelling != "paper":
        solved = (result.errors.reshape(frame_count, len(JOINTS)), result.views.reshape(frame_count, len(JOINTS), -1))
        so_far = result.points.reshape(frame_count, len(JOINTS), 3)
        # A camera naming the twin's ball as a joint two cameras see (the twin's views named last, by elimination,
        # say): that view pairs with the twin's, not with the joint's.
        paired = _uncorrected(twin_paired_views(opened.cameras, pixels, so_far, *solved, colour_joints), corrected)
        # Balls one camera alone sees, named by elimination the other way round: their names cross in its image.
        crossed = _uncorrected(crossed_view_runs(pixels, blob_radii, *solved, colour_joints), corrected)
        # Both balls of a colour seen by one camera alone, named the other way round: their rays tell.
        lone_pairs = _uncorrected(lone_pair_runs(opened.cameras, pixels, so_far, colour_joints), corrected)
        exchanged = list(paired)
        for run in crossed + lone_pairs:
            if not any(_same_views(run, other) for other in exchanged):  # swapped twice, views go back
                exchanged.append(run)
        if exchanged:
            _swap_names(per_view, exchanged)
            share, result = solve_weighted(result.points)
        result = _drop_late_strays(per_view, result, corrected)
        # The triangulation left these out, and they cannot be its ball: their names go (the points stay).
        elsewhere = _views_of_other_balls(opened.cameras, result, flat_pixels, blob_radii.reshape(count_c, -1),
                                          (blob_areas.reshape(count_c, -1), share))
        _unname(per_view, elsewhere & ~corrected.reshape(count_c, -1))
    # How well each point's views pin it down, each view trusted as in its triangulation (the shares again:
    # points named late had none at the start), a view whose share is unknown the least.
    share = visible_share(opened.cameras, result.points, blob_areas.reshape(count_c, -1),
                          blob_radii.reshape(count_c, -1))
    information = point_information(opened.cameras, result.points, result.views,
                                    _view_weights(np.nan_to_num(share, nan=0.0)))
    cleaned = clean(result.points.reshape(frame_count, len(JOINTS), 3), session.fps, cleanup,
                    _lone_rays(opened.cameras, pixels), information.reshape(frame_count, len(JOINTS), 3, 3))
    track = JointTrack(np.arange(frame_count), cleaned.joints, session.fps)
    errors = result.errors.reshape(frame_count, len(JOINTS))
    report = check_plausibility(opened.cameras, [c.name for c in session.cameras], pixels,
                                result.points.reshape(frame_count, len(JOINTS), 3), errors,
                                (cleaned.status & MEASURED) > 0,
                                result.views.reshape(frame_count, len(JOINTS), len(tracks)))
    return ProcessResult(
        track,
        errors,
        result.views.reshape(frame_count, len(JOINTS), len(tracks)),
        tracks,
        cleaned.status,
        cleaned.suspect,
        tuple(warnings) + report.warnings + unhuman_trunk_warnings(result.points.reshape(frame_count, len(JOINTS), 3)),
        tuple(analysed.gates),
    )
