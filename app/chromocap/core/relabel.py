"""Naming mistakes of one camera, found afterwards from the actor's own segment lengths (and from views
that disagree with the other cameras', `disagreeing_runs`).

Where only two cameras see a colour's two joints, a wrong pairing of their
blobs can agree just as well as the right one (two rays of two different balls
meet by chance), and a seated actor with hands in the lap gives the skeleton's
typical lengths nothing to choose by. The take itself knows better: over the
whole take each segment keeps the actor's own length, so a run of frames in
which one camera's two blobs of a colour went to each other's joints shows
as segments far from their take-long lengths, even when the actor sits still.
Swapping the two names in that camera, and only there, brings them back.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, fields
from functools import partial

import numpy as np

from chromocap.core.camera import Camera, Rig
from chromocap.core.labelling import (
    MULTIVIEW_MAX_ERROR_PX,
    SpareBlobs,
    named_since,
    solved_with_worst,
    true_runs,
    worst_reprojection,
)
from chromocap.core.linalg import solve_symmetric_3x3
from chromocap.core.medians import nan_median
from chromocap.core.skeleton import BONE_INDEX, BONE_LENGTHS_MM, JOINT_INDEX, JOINTS, segment_lengths
from chromocap.core.tracking import (
    SWAP_BOTH_SEEN,
    SWAP_GAIN,
    SWAP_MIN_GAIN,
    both_seen,
    fresh_runs,
    lengths_outside,
    lone_swap_gain,
    run_and_swapped,
    segment_rigidity,
    worst_errors,
)
from chromocap.core.triangulation import Triangulation, normalized_errors, triangulate, triangulate_normalized

Solve = Callable[[np.ndarray], Triangulation]
"""Triangulates (C, N, 2) raw pixels, NaN where none, as `triangulate` does (each point on its own)."""

UNMEASURED = 0.15
"""Misfit of a segment not measured in a frame (an end unseen): hiding a joint is no way to fit."""
SUSPECT = 0.5
"""A run whose segments miss their take-long lengths by this much (summed |log ratio|, per frame) is retried."""
FIX_SHARE = 0.5
"""A swap is taken when it leaves at most this share of the run's misfit ..."""
FIX_GAIN = 0.3
"""... and lowers it by at least this much."""


def take_lengths(points: np.ndarray) -> np.ndarray:
    """(S,) each segment's median length over the take (frames where both ends are known), NaN where never.

    points : (F, 12, 3) millimetres, NaN where unknown.
    """
    return nan_median(segment_lengths(points), axis=0)


def _segment_misfits(points: np.ndarray, joints: Sequence[int], lengths: np.ndarray) -> np.ndarray:
    """(F, S) per frame (F, 12, 3), |log(length / take-long length)| of each segment touching `joints` that
    has a take-long length; NaN where not measured."""
    segments = np.nonzero(np.isin(BONE_INDEX, joints).any(axis=1) & np.isfinite(lengths))[0]
    measured = segment_lengths(points, segments)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.abs(np.log(np.maximum(measured, 1.0) / lengths[segments]))


def frame_misfits(points: np.ndarray, joints: Sequence[int], lengths: np.ndarray) -> np.ndarray:
    """(F,) per frame (F, 12, 3), the summed |log(length / take-long length)| of the segments touching
    `joints`; a segment not measured costs `UNMEASURED`."""
    deviation = _segment_misfits(points, joints, lengths)
    return np.where(np.isfinite(deviation), deviation, UNMEASURED).sum(axis=1)


def compared_misfits(run: np.ndarray, other: np.ndarray, joints: Sequence[int],
                     lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`frame_misfits` (F,) of two versions (F, 12, 3) of the same frames, a segment unmeasured in both left out
    of both: the two then say how much better one fits (a hip no second camera sees, its three segments never
    measured, would otherwise hold either at 0.45 at the least)."""
    ours, theirs = _segment_misfits(run, joints, lengths), _segment_misfits(other, joints, lengths)
    either = np.isfinite(ours) | np.isfinite(theirs)

    def misfits(deviation: np.ndarray) -> np.ndarray:
        return np.where(either, np.where(np.isfinite(deviation), deviation, UNMEASURED), 0.0).sum(axis=1)

    return misfits(ours), misfits(theirs)


def run_misfit(points: np.ndarray, joints: Sequence[int], lengths: np.ndarray) -> float:
    """`frame_misfits` averaged over the frames (F, 12, 3); 0 for none."""
    return float(frame_misfits(points, joints, lengths).mean()) if len(points) else 0.0


def camera_swaps(
    cameras: Sequence[Camera], pixels: np.ndarray, points: np.ndarray, fresh: np.ndarray,
    colour_joints: Mapping[int, Sequence[int]], min_frames: int = 3, solve: Solve | None = None,
) -> list[tuple[int, int, int, int, int]]:
    """Runs of frames where one camera gave a colour's two joints each other's blobs.

    Runs start where a joint of the colour was named afresh (as in
    `tracking.swapped_runs`), or are the stretches of frames whose segments miss
    their lengths. A run whose segments miss the take-long lengths
    (`SUSPECT`) is triangulated again with the two names swapped in each
    camera in turn; the best swap is kept where it fits far better
    (`FIX_SHARE`, `FIX_GAIN`; `compared_misfits`), and better than the
    run exchanged in every camera (`_better_everywhere`).

    cameras : the C cameras; pixels : (C, F, 12, 2) labelled raw pixels, NaN where none;
    points : (F, 12, 3) their triangulation; fresh : (F, 12) bool. solve : triangulates (C, N, 2) raw pixels
    as `triangulate` does (by default, `triangulate` itself).
    Returns (joint, other joint, first frame, stop frame, camera) for each run to swap.
    """
    lengths = take_lengths(points)
    out = []
    by_pair: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for j, k, start, stop in fresh_runs(fresh, colour_joints):
        by_pair.setdefault((j, k), []).append((start, stop))
    # Every run's trials, one per camera, triangulated together:
    # (joints, start, stop, camera, the pair's views (C, n, 2, 2) exchanged in that camera).
    trials: list[tuple[tuple[int, int], int, int, int, np.ndarray]] = []
    for (j, k), runs in by_pair.items():
        joints = (j, k)
        # A camera may also follow a joint onto its twin's ball midway through a run: the frames that
        # miss their lengths, taken alone.
        runs += [run for run in true_runs(frame_misfits(points, joints, lengths) >= SUSPECT) if run not in runs]
        for start, stop in runs:
            if stop - start < min_frames:
                continue
            if run_misfit(points[start:stop], joints, lengths) < SUSPECT:
                continue
            trials += [(joints, start, stop, c, trial)
                       for c, trial in _exchanged_in_each_camera(pixels[:, start:stop][:, :, [j, k]])]
    solved = _with_pairs_triangulated(solve or partial(triangulate, cameras), [
        (points[start:stop], joints, views) for joints, start, stop, _, views in trials])
    # run -> (misfit, camera, misfit as named, the run so swapped) of its best swap
    best: dict[tuple[tuple[int, int], int, int], tuple[float, int, float, np.ndarray]] = {}
    for (joints, start, stop, c, _), swapped in zip(trials, solved, strict=True):
        named, misfit = (float(m.mean()) for m in compared_misfits(points[start:stop], swapped, joints, lengths))
        if (joints, start, stop) not in best or misfit < best[joints, start, stop][0]:
            best[joints, start, stop] = (misfit, c, named, swapped)
    fixes: dict[tuple[int, int], list[tuple[float, int, int, int]]] = {}  # joints -> (misfit removed, start, stop, c)
    for (joints, start, stop), (misfit, c, named, swapped) in best.items():
        if misfit <= FIX_SHARE * named and named - misfit >= FIX_GAIN and not _better_everywhere(
                points, swapped, joints, start, stop, lengths):
            fixes.setdefault(joints, []).append(((named - misfit) * (stop - start), start, stop, c))
    for (j, k), found in fixes.items():
        # The runs overlap (a stretch inside a run): the fix that gains most is kept, and none over it.
        kept: list[tuple[int, int]] = []
        for _, start, stop, c in sorted(found, reverse=True):
            if all(stop <= a or start >= b for a, b in kept):
                kept.append((start, stop))
                out.append((j, k, start, stop, c))
    return sorted(out)


def _better_everywhere(points: np.ndarray, swapped: np.ndarray, joints: tuple[int, int], start: int, stop: int,
                       lengths: np.ndarray) -> bool:
    """Whether the run start..stop of `points` (F, 12, 3) fits at least as well with its pair exchanged in every
    camera (the same points under each other's names) as `swapped`, exchanged in one: a run every camera followed
    swapped, which the finders of whole runs judge. Exchanged in one camera alone, its views then disagree and
    are left out, and a joint left unknown fits its segments cheaply (a falling wrist and the knee of its
    colour, each at the other's ball in all three cameras, swapped in one of them: 98.6 -> 99.2 % right, yet
    the knee 770 mm off)."""
    _, everywhere = run_and_swapped(points, *joints, start, stop)
    one, every = compared_misfits(swapped, everywhere, joints, lengths)
    return bool(every.mean() <= one.mean())


def steadier_camera_swaps(
    cameras: Sequence[Camera], pixels: np.ndarray, points: np.ndarray, fresh: np.ndarray,
    colour_joints: Mapping[int, Sequence[int]], min_frames: int = 3, solve: Solve | None = None,
) -> list[tuple[int, int, int, int, int]]:
    """Runs of frames in which one camera gave a colour's two joints each other's blobs from the run's first
    frame, found by their segments' steadiness.

    Where two cameras alone see a colour's two joints, both pairings of their blobs agree in the images;
    a run named wrongly for the whole take misses no take-long length (`camera_swaps`: the lengths are its
    own), but its segments wander as the actor moves, as rigid ones do not. A run (`tracking.fresh_runs`)
    whose two joints two cameras alone see, triangulated in most of its frames (and so once swapped), is
    swapped in the camera that makes it steadiest, where that is far steadier (`tracking.SWAP_GAIN`,
    `tracking.SWAP_MIN_GAIN`; a run already steady is left alone). Both ways are triangulated alike, a view
    that misses the others left out: a third camera's view of one ball under the other's name (a seated elbow's
    ball, seen by two cameras, named as the hip by the one that sees the hip alone) would otherwise spoil the
    right camera's swap (0.20 against 0.17 as named, linearly; 0.05 against 0.11 with the view left out).
    Not where the same points exchanged in every camera are steadier still: both cameras followed the pair
    swapped, which the finders of whole runs judge.

    cameras, pixels, points, fresh, solve : as in `camera_swaps`.
    Returns (joint, other joint, first frame, stop frame, camera) for each run to swap.
    """
    solve = solve or partial(triangulate, cameras)
    candidates = []  # (joints, start, stop, views (C, n, 2, 2))
    for j, k, start, stop in fresh_runs(fresh, colour_joints):
        joints = (j, k)
        views = pixels[:, start:stop][:, :, [j, k]]  # (C, n, 2, 2)
        # With three views of a ball, triangulation leaves a wrong one out; with two it cannot tell.
        two_views = (np.isfinite(views[..., 0]).sum(axis=0) == 2).all(axis=1).mean() >= SWAP_BOTH_SEEN
        if stop - start >= min_frames and two_views and segment_rigidity(points[start:stop], joints) > SWAP_MIN_GAIN:
            candidates.append((joints, start, stop, views))
    as_named = _with_pairs_triangulated(solve, [(points[start:stop], joints, views)
                                                for joints, start, stop, views in candidates])
    trials = []  # (candidate, camera, the run triangulated with the pair exchanged in that camera's views)
    for number, ((joints, start, stop, views), kept) in enumerate(zip(candidates, as_named, strict=True)):
        if both_seen(kept, joints) and segment_rigidity(kept, joints) > SWAP_MIN_GAIN:  # else steady already
            trials += [(number, c, (points[start:stop], joints, trial))
                       for c, trial in _exchanged_in_each_camera(views)]
    best: dict[int, tuple[float, int]] = {}  # candidate -> (steadiness, camera) of its steadiest swap
    for (number, c, _), swapped in zip(trials, _with_pairs_triangulated(solve, [t[2] for t in trials]), strict=True):
        joints = candidates[number][0]
        if both_seen(swapped, joints):
            best[number] = min(best.get(number, (np.inf, -1)), (segment_rigidity(swapped, joints), c))
    out = []
    for number, (steadiness, c) in sorted(best.items()):
        joints, start, stop, _ = candidates[number]
        # Exchanged in every camera instead, the same points under each other's names: a run every camera
        # followed swapped, which the finders of whole runs judge.
        _, everywhere = run_and_swapped(as_named[number], *joints, 0, stop - start)
        if (_far_steadier(steadiness, segment_rigidity(as_named[number], joints))
                and steadiness < segment_rigidity(everywhere, joints)):
            out.append((*joints, start, stop, c))
    return out


PASSED_GROW_GAIN = 0.1
"""A stretch found passed takes in the frames beside it that fit by this much better exchanged (summed |log ratio|)."""
PASSED_SHARE = 0.6
"""A stretch is exchanged in every camera where that leaves at most this share of its misfit (and lowers it by
`FIX_GAIN`): an elbow and the hip of its colour passing in a hop, followed onto each other for 20 frames, 1.06
as named against 0.56 exchanged; the stretches named right that miss their lengths in the sweeps' takes
come out worse exchanged."""


def passed_stretches(
    points: np.ndarray, colour_joints: Mapping[int, Sequence[int]], min_frames: int = 3,
) -> list[tuple[int, int, int, int]]:
    """Stretches of frames where every camera followed a colour's two joints onto each other's balls as they
    passed, midway through a run: frames whose segments miss their take-long lengths (`SUSPECT`) that fit far
    better with the two joints' points exchanged (`PASSED_SHARE`, `FIX_GAIN`). The finders of whole runs cannot
    see such a stretch, nor `camera_swaps`, which exchanges one camera's views at a time.

    points : (F, 12, 3) triangulated joints, millimetres.
    Returns (joint, other joint, first frame, stop frame) for each stretch to swap.
    """
    lengths = take_lengths(points)
    out = []
    for joints in colour_joints.values():
        if len(joints) != 2:
            continue
        j, k = joints
        as_named = frame_misfits(points, (j, k), lengths)
        as_exchanged = frame_misfits(run_and_swapped(points, j, k, 0, len(points))[1], (j, k), lengths)
        better_exchanged = as_exchanged + PASSED_GROW_GAIN <= as_named
        passed = np.zeros(len(points), bool)
        for start, stop in true_runs(as_named >= SUSPECT):
            if stop - start < min_frames:
                continue
            named, misfit = as_named[start:stop].mean(), as_exchanged[start:stop].mean()
            if misfit <= PASSED_SHARE * named and named - misfit >= FIX_GAIN:
                # The frames either side that fit better exchanged too, though too many of their segments go
                # unmeasured to look suspect, passed with it.
                while start > 0 and better_exchanged[start - 1]:
                    start -= 1
                while stop < len(points) and better_exchanged[stop]:
                    stop += 1
                passed[start:stop] = True
        out += [(j, k, start, stop) for start, stop in true_runs(passed)]  # stretches grown into one another are one
    return sorted(out)


def _exchanged_in_each_camera(views: np.ndarray) -> Iterator[tuple[int, np.ndarray]]:
    """(camera, a copy of `views` (C, n, 2, 2), two joints' views of n frames, with the two exchanged in that
    camera) for each camera with a view of either."""
    for c in range(len(views)):
        if np.isfinite(views[c, ..., 0]).any():
            trial = views.copy()
            trial[c] = trial[c][:, ::-1]
            yield c, trial


_BATCH_POINTS = 4096
"""`_with_pairs_triangulated` solves trials together up to this many points at a time: the calls' cost is
spread, and a long take's runs (thousands of frames each) are still solved one at a time (memory)."""


def _with_pairs_triangulated(solve: Solve,
                             trials: Sequence[tuple[np.ndarray, tuple[int, int], np.ndarray]]) -> list[np.ndarray]:
    """For each (frames (n, 12, 3), two joints, their views (C, n, 2, 2), raw pixels, NaN where none): a copy of
    the frames with the two joints triangulated from those views by `solve`, a view that misses the others' point
    left out. Short trials are solved together (`_BATCH_POINTS`; each point is solved on its own)."""
    out: list[np.ndarray] = []
    batch: list[tuple[np.ndarray, tuple[int, int], np.ndarray]] = []

    def solve_batch() -> None:
        solved = solve(np.concatenate([views.reshape(len(views), -1, 2) for _, _, views in batch], axis=1)).points
        at = 0
        for run, joints, views in batch:
            copy = run.copy()
            copy[:, list(joints)] = solved[at:at + 2 * views.shape[1]].reshape(-1, 2, 3)
            at += 2 * views.shape[1]
            out.append(copy)
        batch.clear()

    for trial in trials:
        if batch and 2 * (sum(views.shape[1] for _, _, views in batch) + trial[2].shape[1]) > _BATCH_POINTS:
            solve_batch()
        batch.append(trial)
    if batch:
        solve_batch()
    return out


SEGMENT_OFF = np.log(1.2)
"""A segment this far (in log ratio) from its take-long length is wrong in that frame; a joint whose segments
miss theirs by this much on average is doubted."""


def doubtful_joints(points: np.ndarray, views: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """(F, 12) bool: joints seen by two cameras only that are two rays met by chance: off their own path
    (`JUMP_MM`), or with no known frame near enough to trace one, with segments that miss their take-long
    lengths by `SEGMENT_OFF` on average, one of them to a joint that fits its other segments (where neither
    end fits another, both are blamed, and the path tells); or twice as far off the line between the frames
    either side; or in a short run that breaks off their path (`broken_runs`).

    With three views a wrong one is left out by triangulation; with two, a blob of another ball still
    gives a point, and only the skeleton tells. The blame goes to the joint that fits nothing well, not
    to its neighbour, which fits elsewhere.
    points : (F, 12, 3) millimetres; views : (F, 12) cameras each point was solved from; lengths : (S,).
    """
    measured = segment_lengths(points)  # (F, S)
    with np.errstate(divide="ignore", invalid="ignore"):
        deviation = np.abs(np.log(np.maximum(measured, 1.0) / lengths))
    known = np.isfinite(measured) & np.isfinite(lengths)
    deviation = np.where(known, deviation, 0.0)
    off = known & (deviation > SEGMENT_OFF)
    count = np.zeros(points.shape[:2])
    total = np.zeros(points.shape[:2])
    for s, (a, b) in enumerate(BONE_INDEX):
        for joint in (a, b):
            count[:, joint] += known[:, s]
            total[:, joint] += deviation[:, s]
    blamed = np.zeros(points.shape[:2], bool)
    for s, (a, b) in enumerate(BONE_INDEX):
        # The neighbour across a segment that misses, if it fits another segment, is not to blame; where
        # neither end fits another, both are, and their paths below tell which broke off.
        a_fits, b_fits = _fits_elsewhere(known, off, a, s), _fits_elsewhere(known, off, b, s)
        blamed[:, a] |= off[:, s] & (b_fits | ~a_fits)
        blamed[:, b] |= off[:, s] & (a_fits | ~b_fits)
    with np.errstate(invalid="ignore", divide="ignore"):
        far = total / count > SEGMENT_OFF
    doubted = blamed & far & (views == 2)
    # A real joint moves smoothly, whatever its segments say (markers slide on the skin): only a point
    # off the path its own neighbouring frames trace is two rays meeting by chance, or a point with no
    # neighbours at all, which nothing but its segments vouches for.
    for f, j in np.argwhere(doubted).tolist():
        expected = expected_position(points[:, j], doubted[:, j], f)
        if np.linalg.norm(points[f, j] - expected) <= JUMP_MM:
            doubted[f, j] = False
    return doubted | strays(points, views, lengths)


def strays(points: np.ndarray, views: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """(F, 12) bool: two-view points that leave their joint's path, however well they fit their segments:
    `spikes`, and `broken_runs` judged with the take-long segment `lengths` (S,). points : (F, 12, 3)
    millimetres, NaN where unknown; views : (F, 12) cameras each point was solved from."""
    return (spikes(points) & (views == 2)) | broken_runs(points, views, lengths)


TRUNK_JOINTS = np.array([j in ("LSHO", "RSHO", "LHIP", "RHIP") for j in JOINTS])
"""(12,) the shoulders and hips, which move with the trunk: half as far off their path as a limb's joints."""


def spikes(points: np.ndarray) -> np.ndarray:
    """(F, 12) bool: points off the line between the nearest known frames either side (within `_NEIGHBOURS`)
    by more than a limb's joint strays in that time, `JUMP_MM` for every frame from one to the other (twice it
    between a point's two neighbouring frames), half that for the trunk's joints. Over three frames the real
    takes' wrists stray up to 126 mm from the line and their ankles 174 mm, their hips 58 mm; a hip given the
    ball of the wrist swinging past it, 206 mm. points : (F, 12, 3) millimetres, NaN where unknown."""
    count = len(points)
    known = np.isfinite(points).all(axis=-1)  # (F, 12)
    if count < 3:
        return np.zeros(known.shape, bool)
    frames = np.arange(count)[:, None]
    before = np.maximum.accumulate(np.where(known, frames, -count), axis=0)  # the last known at or before
    after = np.minimum.accumulate(np.where(known, frames, 2 * count)[::-1], axis=0)[::-1]
    before = np.concatenate([np.full((1, known.shape[1]), -count), before[:-1]])  # strictly before
    after = np.concatenate([after[1:], np.full((1, known.shape[1]), 2 * count)])  # strictly after
    near = (frames - before <= _NEIGHBOURS) & (after - frames <= _NEIGHBOURS) & known
    joint = np.arange(known.shape[1])[None, :]
    a, b = np.clip(before, 0, count - 1), np.clip(after, 0, count - 1)
    span = np.maximum(b - a, 1)
    line = points[a, joint] + (points[b, joint] - points[a, joint]) * ((frames - a) / span)[..., None]
    limit = JUMP_MM * span * np.where(TRUNK_JOINTS, 0.5, 1.0)
    with np.errstate(invalid="ignore"):
        off = np.linalg.norm(points - line, axis=-1)
        # Off the line, and away from both ends of it: where a run of wrong points ends, the first right one
        # is off the line from the last wrong one, but not away from the next right one.
        apart = np.minimum(np.linalg.norm(points - points[a, joint], axis=-1),
                           np.linalg.norm(points - points[b, joint], axis=-1)) > 0.8 * off
        stray = np.where(near & apart, off / limit, 0.0)
    # A spike also bends the lines its neighbours are judged by: only the one straying most is to blame.
    return (stray > 1.0) & (stray >= stray[a, joint]) & (stray >= stray[b, joint])


JUMP_MM = 80.0
"""A doubted point this far off the path of its neighbouring frames is rejected (limbs accelerate less
than this in a frame's time squared at video rates, but for impacts)."""
_NEIGHBOURS = 6
"""Frames each side searched for a joint's path."""


MAX_BROKEN_RUN = 30
"""Known frames of two-view points a run may hold and still be taken for rays met by chance where it breaks off
another run of its joint at least twice as long (a seated knee named on the shoulder's ball of its colour
from the first frame: 24 frames, then a jump of 930 mm to where the knee goes on for 66)."""


def broken_runs(points: np.ndarray, views: np.ndarray, lengths: np.ndarray | None = None) -> np.ndarray:
    """(F, 12) bool: short runs of two-view points that break off a longer run of their joint.

    A joint's path breaks between two known frames (up to `_NEIGHBOURS` apart) where the step between them
    outruns the steps on either side by more than `JUMP_MM` for every frame spanned and one (half that for
    the trunk): the joint would have to jump there and stop again. A limb that starts, stops or strikes the
    ground changes its speed gradually over those steps; a hip given another ball's rays for a few frames
    jumps 150 mm and back. Of the two runs a break parts, the one of at most `MAX_BROKEN_RUN` known frames,
    all from two views and no more than half the other's length (in known frames), is the wrong one; with
    the take-long segment
    `lengths` (S,), so is one no longer than the other whose segments miss them clearly worse (`SUSPECT`,
    `FIX_GAIN`: a hip given a wrist's rays for 15 frames, beside 18 of its own before it is lost again).
    points : (F, 12, 3) millimetres, NaN where unknown; views : (F, 12) cameras each point was solved from.
    """
    broken = np.zeros(points.shape[:2], bool)
    for joint in range(points.shape[1]):
        frames = np.flatnonzero(np.isfinite(points[:, joint]).all(axis=1))
        if len(frames) < 3:
            continue
        track = points[frames, joint]
        gaps = np.diff(frames)
        close = gaps <= _NEIGHBOURS
        steps = np.linalg.norm(np.diff(track, axis=0), axis=1)  # (K - 1,) between neighbouring known frames
        speeds = np.where(close, steps / gaps, np.nan)
        # The faster of the steps either side (NaN where a side has none).
        before = np.concatenate([[np.nan], speeds[:-1]])
        after = np.concatenate([speeds[1:], [np.nan]])
        with np.errstate(invalid="ignore"):
            neighbour = np.fmax(before, after)
            excess = steps - neighbour * gaps
        limit = JUMP_MM * (gaps + 1) * (0.5 if TRUNK_JOINTS[joint] else 1.0)
        breaks = close & (excess > limit)  # NaN excess (no step either side) is no break
        if not breaks.any():
            continue
        # Runs of known frames, parted by breaks and by gaps too long to judge across.
        cuts = np.flatnonzero(breaks | ~close) + 1
        starts, stops = np.concatenate([[0], cuts]), np.concatenate([cuts, [len(frames)]])
        two_views = views[frames, joint] == 2
        for k in np.flatnonzero(breaks).tolist():
            left = int(np.searchsorted(stops, k + 1))  # the run ending at known frame k
            for short, other in ((left, left + 1), (left + 1, left)):
                a, b = starts[short], stops[short]
                if not (b - a <= MAX_BROKEN_RUN and b - a <= stops[other] - starts[other] and two_views[a:b].all()):
                    continue
                if 2 * (b - a) <= stops[other] - starts[other] or (
                        lengths is not None and _misfits_clearly_worse(
                            points[frames[a:b]], points[frames[starts[other]:stops[other]]], joint, lengths)):
                    broken[frames[a:b], joint] = True
    return broken


def _misfits_clearly_worse(run: np.ndarray, other: np.ndarray, joint: int, lengths: np.ndarray) -> bool:
    """Whether `joint`'s segments miss their take-long `lengths` over frames `run` (n, 12, 3) by `SUSPECT` and
    by `FIX_GAIN` more than over frames `other`."""
    misfit = run_misfit(run, [joint], lengths)
    return misfit >= SUSPECT and misfit - run_misfit(other, [joint], lengths) >= FIX_GAIN


def expected_position(track: np.ndarray, doubted: np.ndarray, frame: int) -> np.ndarray:
    """Where `track` (F, 3) should be at `frame` from up to two undoubted known frames on each side
    within `_NEIGHBOURS` (interpolated, else extrapolated at constant velocity); NaN without any."""
    usable = np.isfinite(track).all(axis=1) & ~doubted
    before = [g for g in range(frame - 1, max(frame - _NEIGHBOURS, 0) - 1, -1) if usable[g]][:2]
    after = [g for g in range(frame + 1, min(frame + _NEIGHBOURS + 1, len(track))) if usable[g]][:2]
    if before and after:
        a, b = before[0], after[0]
        return track[a] + (track[b] - track[a]) * (frame - a) / (b - a)
    side = before or after
    if len(side) == 2:
        a, b = side
        return track[a] + (track[a] - track[b]) * (frame - a) / (a - b)
    return track[side[0]] if side else np.full(3, np.nan)


def _fits_elsewhere(known: np.ndarray, off: np.ndarray, joint: int, segment: int) -> np.ndarray:
    """(F,) whether `joint` has a measured segment other than `segment` that keeps its length."""
    others = [s for s, ends in enumerate(BONE_INDEX) if joint in ends and s != segment]
    return (known[:, others] & ~off[:, others]).any(axis=1)


DISAGREE_PX = 4.0
"""Two cameras' views of one joint disagree when the point they make misses either by more than this ..."""
AGREE_PX = 2.0
"""... and agree, exchanged with the twin's view, when it misses neither by more than this."""
DECIDE_MISFIT = 0.05
"""Where exchanging in either of two cameras makes the views agree, the one kept must fit the actor's take-long
lengths by this much better (`run_misfit`): a seated elbow and the hip beside it fit 0.581 and 0.582, a jogger's
wrist over the hip 0.62 and 0.70. It must fit this much better, too, than the same points with the two joints'
names the other way round."""


_JUDGED_FRAMES = 1000
"""Frames whose views `disagreeing_runs` judges in one pass: some 20 MB of working arrays with three cameras."""


def _camera_pairs(count_c: int) -> list[tuple[int, int]]:
    """Every pair of cameras (c, d), c < d, in the order `_two_view_errors` gives them."""
    return [(c, d) for c in range(count_c) for d in range(c + 1, count_c)]


def _two_view_errors(rig: Rig, views: np.ndarray) -> np.ndarray:
    """(P, 4, N) for every pair of cameras (c, d), c < d, in order: the larger reprojection error (pixels) of the
    point made by c's and d's views of joint 0, of joint 1, of c's joint 0 with d's joint 1, and of c's joint 1
    with d's joint 0; -inf where a view is missing. views : (C, N, 2, 2) two joints' undistorted views.

    Linear triangulation as `triangulation.triangulate_normalized`, each view's share of its normal equations
    worked out once and added up for each pairing."""
    count_c, count = views.shape[:2]
    poses = rig.poses  # (C, 3, 4)
    seen = np.isfinite(views[..., 0])  # (C, N, 2)
    rows = np.where(seen[..., None], views, 0.0)[..., None] * poses[:, None, None, 2:3, :] - poses[:, None, None, :2, :]
    # (C, N, 2, 3, 4): each view's two rows' outer products summed, the rows of the 3x3 system and its right side.
    shares = rows[..., 0, :3, None] * rows[..., 0, None, :] + rows[..., 1, :3, None] * rows[..., 1, None, :]
    pairs = _camera_pairs(count_c)
    combos = ((0, 0), (1, 1), (0, 1), (1, 0))  # (c's joint, d's joint)
    firsts = np.array([(c, mine) for c, _ in pairs for mine, _ in combos])
    seconds = np.array([(d, theirs) for _, d in pairs for _, theirs in combos])
    gram = shares[firsts[:, 0], :, firsts[:, 1]] + shares[seconds[:, 0], :, seconds[:, 1]]  # (P*4, N, 3, 4)
    made = seen[firsts[:, 0], :, firsts[:, 1]] & seen[seconds[:, 0], :, seconds[:, 1]]  # (P*4, N)
    system = gram[..., :3].copy()
    system[~made] = np.eye(3)
    points = solve_symmetric_3x3(system.reshape(-1, 3, 3), -gram[..., 3].reshape(-1, 3)).reshape(*made.shape, 3)
    worst = np.full(made.shape, -np.inf)
    for cams, joint in ((firsts[:, 0], firsts[:, 1]), (seconds[:, 0], seconds[:, 1])):
        local = points @ rig.rotations[cams].transpose(0, 2, 1) + rig.translations[cams][:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            offset = local[..., :2] / local[..., 2:3] - views[cams, :, joint]
        error = np.sqrt((offset * offset).sum(axis=-1)) * rig.matrices[cams, 0, 0][:, None]
        worst = np.maximum(worst, np.where(made & np.isfinite(error), error, -np.inf))
    return np.where(made & np.isfinite(points).all(axis=-1), worst, -np.inf).reshape(len(pairs), len(combos), count)


def _judged(rig: Rig, views: np.ndarray) -> np.ndarray:
    """(3, C, N) bool for two joints' undistorted views (C, N, 2, 2): each camera's views disagree with another
    camera's as named and agree exchanged; the other way round (its names confirmed); and either can be told
    (some other camera's views make a point with its views both as named and exchanged)."""
    count_c = views.shape[0]
    wrong, right, told = np.zeros((3, *views.shape[:2]), bool)
    errors = _two_view_errors(rig, views)  # -inf where not made
    pairs = _camera_pairs(count_c)
    for (c, d), (same, crossed) in zip(pairs, errors.reshape(len(pairs), 2, 2, -1), strict=True):
        for way, (one, other) in ((wrong, (same, crossed)), (right, (crossed, same))):
            worst_other = other.max(axis=0)
            way[[c, d]] |= (one.max(axis=0) > DISAGREE_PX) & (worst_other < AGREE_PX) & (worst_other > -np.inf)
        told[[c, d]] |= (same.max(axis=0) > -np.inf) & (crossed.max(axis=0) > -np.inf)
    return np.stack([wrong, right, told])


def _far_steadier(steadiness: float, than: float) -> bool:
    """Whether segments of summed relative spread `steadiness` are far steadier than ones of `than`
    (`tracking.SWAP_GAIN`, `tracking.SWAP_MIN_GAIN`)."""
    return steadiness < SWAP_GAIN * than and than - steadiness > SWAP_MIN_GAIN


def disagreeing_runs(
    cameras: Sequence[Camera], pixels: np.ndarray, points: np.ndarray, fresh: np.ndarray,
    colour_joints: Mapping[int, Sequence[int]], min_frames: int = 3,
) -> list[tuple[int, int, int, int, int]]:
    """Runs of frames where one camera followed a colour's two joints onto each other's balls, found where
    its views disagree with another camera's as named and agree exchanged.

    Where a colour's two balls pass close in one camera's image its 2D following can take each onto the
    other's ball while the other cameras keep them; two views of two balls make no point, and where three
    views see one the wrong one is left out, so the 3D joints may look right while the camera's names are
    not. Per frame and pair of cameras, the views of each joint are triangulated as named and exchanged in
    one of them: they disagree as named (`DISAGREE_PX`) and agree exchanged (`AGREE_PX`). A stretch of such
    frames (at least `min_frames`) is exchanged in the one camera that leaves fewest such frames, then fits the
    actor's take-long segment lengths best (a camera seeing one of the balls has its name exchanged); not where
    the lengths fit as well with the joints the other way round, as when that camera alone was right and the
    others all followed wrongly, which the finders of whole runs judge. Where exchanging in another camera leaves
    the segments far steadier (`_far_steadier`), that camera is taken instead: the take-long lengths may be those
    of the points the wrong names made over most of the take. Widened over the frames on either side
    that cannot tell (the balls too near), as far as the tracker's run goes, and taken only where the camera's
    names are confirmed right on either side or the run ends there.

    cameras, pixels, points, fresh : as in `camera_swaps`.
    Returns (joint, other joint, first frame, stop frame, camera) for each run to swap.
    """
    rig = Rig.of(cameras)
    count_c = len(cameras)
    lengths = take_lengths(points)
    every_view = np.stack([cam.undistort_points(pixels[c].reshape(-1, 2)).reshape(pixels.shape[1:])
                           for c, cam in enumerate(cameras)])  # (C, F, 12, 2)
    twins = [tuple(joints) for joints in colour_joints.values() if len(joints) == 2]
    frame_count = pixels.shape[1]
    if not twins or not frame_count:
        return []
    # Every colour's frames judged together, a bounded stretch of frames at a time (memory): (3, C, colours, F).
    everything_judged = np.concatenate([
        _judged(rig, np.concatenate([every_view[:, first:first + _JUDGED_FRAMES, list(pair)] for pair in twins],
                                    axis=1)).reshape(3, count_c, len(twins), -1)
        for first in range(0, frame_count, _JUDGED_FRAMES)], axis=-1)
    tracked_runs = fresh_runs(fresh, colour_joints)
    out = []
    for pair, (j, k) in enumerate(twins):
        normalized = every_view[:, :, [j, k]]  # (C, F, 2, 2)
        named, confirmed, told = everything_judged[:, :, pair]
        seen = np.isfinite(normalized[..., 0])  # (C, F, 2)
        # A camera seeing one of the balls may have named it the twin, one seeing both followed each onto the other.
        runs = [(a, b) for jj, kk, a, b in tracked_runs if (jj, kk) == (j, k)]
        run_starts, run_stops = [a for a, _ in runs], [b for _, b in runs]
        found: list[tuple[int, int, int, int]] = []  # (frames that told, first frame, stop frame, camera)
        for start, stop in true_runs(named.any(axis=0)):
            if stop - start < min_frames:
                continue
            # (frames still disagreeing, misfit, camera, misfit the other way round, steadiness) per camera
            candidates = []
            for c in np.nonzero(named[:, start:stop].any(axis=1))[0].tolist():
                trial = normalized[:, start:stop].copy()
                trial[c] = trial[c][:, ::-1]
                left = int(_judged(rig, trial)[0].any(axis=0).sum())
                swapped = points[start:stop].copy()
                swapped[:, [j, k]] = np.stack([triangulate_normalized(rig, trial[:, :, m]) for m in (0, 1)], axis=1)
                # Exchanging in every other camera instead agrees as well, with the joints' names the other way
                # round: the one camera right where the others all followed wrongly.
                swapped_back = swapped.copy()
                swapped_back[:, [j, k]] = swapped[:, [k, j]]
                candidates.append((left, run_misfit(swapped, (j, k), lengths), c,
                                   run_misfit(swapped_back, (j, k), lengths), segment_rigidity(swapped, (j, k))))
            best = min(candidates)
            if best[0] > (stop - start) // 4:
                continue  # no one camera's exchange settles most of the stretch
            steadiest = min((cand for cand in candidates if cand[0] == best[0]), key=lambda cand: cand[4])
            if _far_steadier(steadiest[4], best[4]):
                # Both views of each ball agree only in the camera exchanged, and the take-long lengths may be
                # those of the two-view points the wrong names made elsewhere: the steady segments tell.
                best = steadiest
            else:
                rivals = [misfit for left, misfit, cam, *_ in candidates if cam != best[2] and left == best[0]]
                if any(misfit - best[1] < DECIDE_MISFIT for misfit in [*rivals, best[3]]):
                    continue  # the lengths cannot tell which camera followed wrongly (a seated elbow beside its hip)
            c = best[2]
            told_frames = stop - start
            # Where the two balls were too near to tell, the camera's swap may have begun sooner or end later:
            # over the frames its views make points both ways and nothing confirms its names, as far as the
            # tracker's run goes, and as long as the camera names the same of the two joints (where it names the
            # one ball it sees the other joint instead, its following changed names there).
            first_frame = max(a for a in run_starts if a <= start)
            last_frame = min(b for b in run_stops if b >= stop)
            unsure = told[c] & ~confirmed[c]
            while start > first_frame and unsure[start - 1] and (seen[c, start - 1] == seen[c, start]).all():
                start -= 1
            while stop < last_frame and unsure[stop] and (seen[c, stop] == seen[c, stop - 1]).all():
                stop += 1
            # Taken only where the camera's names are confirmed right on either side, or the tracker named the
            # colour afresh there: a swap that began or ended where nothing tells is left to the finders that
            # judge whole runs.
            if (start == first_frame or confirmed[c, start - 1]) and (stop == last_frame or confirmed[c, stop]):
                found.append((told_frames, start, stop, c))
        # Stretches widened over the same frames are one run, swapped once (twice would undo it): as the longest of
        # them tells, a short one judged on three frames giving way.
        kept: list[tuple[int, int]] = []
        for _, start, stop, c in sorted(found, key=lambda run: -run[0]):
            if all(stop <= a or start >= b for a, b in kept):
                kept.append((start, stop))
                out.append((j, k, start, stop, c))
    return sorted(out)


ODD_PX = 8.0
"""Where a colour's other joint is named by no camera, a camera's view of the one joint is of the other ball in a
frame where it misses by more than this the point the other cameras' views make, those views agreeing to within
`AGREE_PX`, and better than the views left when any other camera is left out instead ..."""
ODD_SHARE = 0.8
"""... in at least this share of a run's frames that can tell (three views or more) ..."""
ODD_MIN_FRAMES = 3
"""... and in at least this many of them. A ball half hidden by the body moves its view's centre by a few pixels;
the two balls of a colour are tens of pixels apart (a seated actor's wrist on the thigh, 44 pixels from the
knee whose name one camera followed it under)."""


def odd_camera_runs(
    cameras: Sequence[Camera], pixels: np.ndarray, points: np.ndarray, fresh: np.ndarray,
    colour_joints: Mapping[int, Sequence[int]],
) -> list[tuple[int, int, int, int, int]]:
    """Runs where one camera followed a colour's other ball under the name the other cameras give the one ball
    they see, the colour's other joint named by no camera.

    Where the tracker names one joint of a colour only (the other's ball hidden in a camera, say), one camera may
    follow the twin's ball under that name, or two may where the joint's own ball is hidden from them. The
    views joined make a point a few pixels off, which the triangulation keeps; two views of the two balls may
    even meet by chance. The finders of swapped names judge that point, and a colour's two joints would need
    naming in two cameras to show the disagreement `disagreeing_runs` finds. Here, per frame of a tracker's
    run with three views or more, each camera's view is set against the point the other cameras' views make:
    the odd one out is the camera whose others agree best, where they agree and its view misses (`ODD_PX`,
    `ODD_SHARE`, `ODD_MIN_FRAMES`). Where the others' point fits a body better as the twin (`tracking.lone_swap_gain`,
    over the frames that tell), the others' views are the twin's and that camera keeps its name; where it fits
    better as named, that camera's views are the twin's; where the lengths cannot tell, the odd camera's views are
    judged as rays (`_ray_judgement`), and where those cannot tell either, nothing is swapped.

    cameras, pixels, points, fresh : as in `camera_swaps`.
    Returns (joint, other joint, first frame, stop frame, camera) for each run of a camera to swap.
    """
    rig = Rig.of(cameras)
    count_c = len(cameras)
    out: list[tuple[int, int, int, int, int]] = []
    if count_c < 3:
        return out
    for j, k, start, stop in fresh_runs(fresh, colour_joints):
        for one, other in ((j, k), (k, j)):
            seen = np.isfinite(pixels[:, start:stop, one, 0])  # (C, n)
            told = seen.sum(axis=0) >= 3
            if np.isfinite(pixels[:, start:stop, other, 0]).any() or told.sum() < ODD_MIN_FRAMES:
                continue
            views = np.stack([cam.undistort_points(pixels[c, start:stop, one]) for c, cam in enumerate(cameras)])
            made, agreement, miss = [], [], []  # per camera left out: the others' point, their worst error, its miss
            for c in range(count_c):
                rest = views.copy()
                rest[c] = np.nan
                point = triangulate_normalized(rig, rest)  # (n, 3)
                made.append(point)
                agreement.append(np.where(told & seen[c], worst_errors(rig, rest, point), np.inf))
                miss.append(normalized_errors(rig, views, point)[c])
            agreement_c, miss_c = np.array(agreement), np.array(miss)  # (C, n)
            odd_one = np.argmin(agreement_c, axis=0)
            frames = np.arange(stop - start)
            odd = (agreement_c[odd_one, frames] < AGREE_PX) & (miss_c[odd_one, frames] > ODD_PX)
            votes = np.bincount(odd_one[odd], minlength=count_c)
            c = int(np.argmax(votes))
            if votes[c] < max(ODD_MIN_FRAMES, ODD_SHARE * told.sum()):
                continue
            tells = told & seen[c]
            run = points[start:stop][tells]
            run[:, one] = made[c][tells]
            swapped = run.copy()
            swapped[:, [one, other]] = run[:, [other, one]]
            own_lengths = partial(lengths_outside, points, start, stop)
            if lone_swap_gain(run, swapped, (one, other), own_lengths) is not None:
                odd_named = False
            elif lone_swap_gain(swapped, run, (one, other), own_lengths) is not None:
                odd_named = True
            else:
                odd_named = _ray_judgement(cameras[c], views[c][tells], run, (one, other), _mirrored(own_lengths()))
                if odd_named is None:
                    continue
            if odd_named:
                out.append((j, k, start, stop, c))
            else:
                out.extend((j, k, start, stop, d) for d in range(count_c) if d != c and seen[d].any())
    return sorted(out)


def lone_view_runs(
    cameras: Sequence[Camera], pixels: np.ndarray, points: np.ndarray, fresh: np.ndarray,
    colour_joints: Mapping[int, Sequence[int]],
) -> list[tuple[int, int, int, int, slice]]:
    """Runs where a colour's one joint is triangulated and its twin named by one camera alone, the two named the
    other way round in every camera, which the views' rays tell.

    A seated actor's elbow beside the hip of its colour: two cameras see the elbow's ball and name it as the hip, the
    third sees the hip's alone and names it as the elbow, and the segments of the point the two make fit either
    joint. The lone view is a ray: judged as in `odd_camera_runs` (`_ray_judgement`: the ray's joint at its best
    depth, the actor's lengths outside the run, mirror images, a typical adult's), where the two named the other way
    round fit clearly better, they are swapped over the run in every camera. The lone view must be one camera's in
    `ODD_SHARE` of the frames that place the joint, and in `ODD_MIN_FRAMES` or more.

    cameras, pixels, points, fresh : as in `camera_swaps`.
    Returns (joint, other joint, first frame, stop frame, slice(None)) for each run to swap.
    """
    out: list[tuple[int, int, int, int, slice]] = []
    for j, k, start, stop in fresh_runs(fresh, colour_joints):
        for one, other in ((j, k), (k, j)):
            placed = np.isfinite(points[start:stop, one, 0]) & ~np.isfinite(points[start:stop, other, 0])
            alone = np.isfinite(pixels[:, start:stop, other, 0])  # (C, n)
            camera = np.argmax(alone, axis=0)
            frames = np.arange(stop - start)
            tells = placed & (alone.sum(axis=0) == 1) & ~np.isfinite(pixels[camera, start + frames, one, 0])
            if not tells.any():
                continue
            c = int(np.bincount(camera[tells]).argmax())
            tells &= camera == c
            if tells.sum() < max(ODD_MIN_FRAMES, ODD_SHARE * placed.sum()):
                continue
            ray = cameras[c].undistort_points(pixels[c, start:stop, other][tells])
            lengths = _mirrored(lengths_outside(points, start, stop))
            if _ray_judgement(cameras[c], ray, points[start:stop][tells], (one, other), lengths) is False:
                out.append((j, k, start, stop, slice(None)))
                break
    return out


RAY_GAIN = 0.04
"""Where the lengths of the point alone cannot tell (`odd_camera_runs`), the odd camera's view is judged as a ray:
the naming whose segments, the ray's joint at the depth along it that fits best, come this much nearer the actor's
lengths (mean squared log ratio per segment measured) ..."""
RAY_FIT = 0.03
"""... and within this of them (the lengths a mixture of the actor's own, mirror images' and a typical adult's: a
seated actor's elbow named right this way misses by 0.02) ..."""
RAY_RATIO = 3.0
"""... and this many times nearer, is taken."""
RAY_DEPTHS_MM = np.arange(300.0, 12000.0, 5.0)
"""Depths along a camera's ray at which a ball seen by that camera alone is tried."""


def _mirror(name: str) -> str:
    """The joint's name on the body's other side (LSHO <-> RSHO)."""
    return {"L": "R", "R": "L"}[name[0]] + name[1:]


MIRROR_PAIRS = [(JOINTS.index(n), JOINTS.index(_mirror(n))) for n in JOINTS if n[0] == "L"]
"""Each left joint's index with its twin's on the right."""
MIRROR_EVIDENCE_MM = 30.0
"""A body whose knees sit this far behind the line from hip to ankle, and its elbows as far ahead of the line from
shoulder to wrist (medians over a run), is named as its mirror image: in the recorded takes, walking, hopping,
sprinting, sitting down or lying, the knees sit 106-201 mm ahead and the elbows 38-153 mm behind (means)."""
MIRROR_MIN_FRAMES = 10
"""Frames a run needs with its trunk and a limb known before its chirality is judged."""


def mirror_symmetric(colour_joints: Mapping[int, Sequence[int]]) -> bool:
    """Whether every colour is on a joint and its twin on the body's other side: then the whole body named as
    its mirror image (every left joint as its right twin) fits every view and every segment as well."""
    twins = {frozenset(pair) for pair in MIRROR_PAIRS}
    return all(frozenset(joints) in twins for joints in colour_joints.values())


def _facing(points: np.ndarray, left: int, right: int, spine: np.ndarray) -> np.ndarray:
    """(F, 3) unit vectors the way the body faces, from its left-right axis (`left` minus `right` joint) and
    its spine, in any pose; NaN where unknown."""
    facing = np.cross(points[:, left] - points[:, right], spine)
    with np.errstate(invalid="ignore", divide="ignore"):
        return facing / np.linalg.norm(facing, axis=-1, keepdims=True)


def chirality(points: np.ndarray) -> np.ndarray:
    """(F,) millimetres by which the knees sit ahead of the line from hip to ankle and the elbows behind the line
    from shoulder to wrist, along the way the body faces (averaged over the limbs known): positive as a body
    bends, negative for its mirror image; NaN without the trunk or any limb. points : (F, 12, 3) mm."""
    shoulders = (points[:, JOINT_INDEX["LSHO"]] + points[:, JOINT_INDEX["RSHO"]]) / 2
    spine = shoulders - (points[:, JOINT_INDEX["LHIP"]] + points[:, JOINT_INDEX["RHIP"]]) / 2
    facing = {"HIP": _facing(points, JOINT_INDEX["LHIP"], JOINT_INDEX["RHIP"], spine),
              "SHO": _facing(points, JOINT_INDEX["LSHO"], JOINT_INDEX["RSHO"], spine)}
    terms = []
    for root, middle, end, sign in (("HIP", "KNE", "ANK", 1.0), ("SHO", "ELB", "WRI", -1.0)):
        for side in "LR":
            a, m, b = (points[:, JOINT_INDEX[side + part]] for part in (root, middle, end))
            terms.append(sign * np.einsum("fk,fk->f", m - (a + b) / 2, facing[root]))
    return _mean_of_known(np.stack(terms))


def mirrored_body_runs(points: np.ndarray, colour_joints: Mapping[int, Sequence[int]],
                       ) -> list[tuple[int, int, int, int]]:
    """(j, k, start, stop) for every left-right pair over each run of frames (between frames where no joint is
    known) whose body is named as its mirror image (`chirality` below -`MIRROR_EVIDENCE_MM`, median over at
    least `MIRROR_MIN_FRAMES` frames): only where every colour is on a joint and its twin (`mirror_symmetric`);
    otherwise the mirror image would not fit the views' colours. points : (F, 12, 3) millimetres."""
    if not mirror_symmetric(colour_joints):
        return []
    evidence = chirality(points)
    runs = []
    for start, stop in true_runs(np.isfinite(points).all(axis=-1).any(axis=1)):
        told = evidence[start:stop][np.isfinite(evidence[start:stop])]
        if len(told) >= MIRROR_MIN_FRAMES and np.median(told) < -MIRROR_EVIDENCE_MM:
            runs += [(j, k, start, stop) for j, k in MIRROR_PAIRS]
    return runs


_SEGMENT_NAMES = [{JOINTS[a], JOINTS[b]} for a, b in BONE_INDEX.tolist()]
MIRROR_SEGMENT = np.array([_SEGMENT_NAMES.index({_mirror(n) for n in names}) for names in _SEGMENT_NAMES])
"""(12,) each segment's mirror image on the body's other side (the shoulders' and the hips' their own)."""


def _mirrored(own: np.ndarray) -> np.ndarray:
    """(12,) the actor's segment lengths `own` (12,) mm, where NaN (never measured) its mirror image's; where
    neither, a typical adult's."""
    own = np.where(np.isfinite(own), own, own[MIRROR_SEGMENT])
    return np.where(np.isfinite(own), own, BONE_LENGTHS_MM)


def _segments_but(joint: int, leave_out: int) -> np.ndarray:
    """(S,) indices into `BONE_INDEX` of the segments from `joint` to each of its neighbours but `leave_out`."""
    return np.array([s for s, ends in enumerate(BONE_INDEX.tolist()) if joint in ends and leave_out not in ends], int)


def _squared_misses(poses: np.ndarray, joint: int, lengths: np.ndarray, leave_out: int) -> np.ndarray:
    """(n, S) squared log ratio to `lengths` (12,) of the S segments from `joint` to its neighbours but `leave_out`,
    in poses (n, 12, 3) (NaN where a neighbour is not placed)."""
    touching = _segments_but(joint, leave_out)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.log(segment_lengths(poses, touching) / lengths[touching]) ** 2


def _on_ray(camera: Camera, normalized: np.ndarray, poses: np.ndarray, joint: int, lengths: np.ndarray,
            leave_out: int) -> np.ndarray:
    """`_squared_misses` of `joint` placed in each pose (n, 12, 3) on the camera's ray through its view `normalized`
    (n, 2), ideal normalised coordinates, at the depth (`RAY_DEPTHS_MM`) whose segments fit `lengths` best."""
    touching = _segments_but(joint, leave_out)
    others = np.where(BONE_INDEX[touching, 0] == joint, BONE_INDEX[touching, 1], BONE_INDEX[touching, 0])
    directions = camera.ray_directions(normalized)
    out = np.full((len(poses), len(touching)), np.nan)
    for first in range(0, len(poses), _RAY_CHUNK):  # (chunk, depths, segments) at a time: a long run's stay small
        part = slice(first, first + _RAY_CHUNK)
        tried = camera.position + RAY_DEPTHS_MM[None, :, None] * directions[part, None]  # (n, D, 3)
        with np.errstate(invalid="ignore", divide="ignore"):
            misses = np.log(np.linalg.norm(tried[:, :, None] - poses[part, None, others], axis=-1)
                            / lengths[touching]) ** 2  # (n, D, S)
        best = np.argmin(np.nan_to_num(misses, nan=0.0).sum(axis=2), axis=1)
        out[part] = misses[np.arange(len(best)), best]
    return out


_RAY_CHUNK = 64
"""Frames of a run whose depths along the ray are tried together (about 10 MB of arrays)."""


def _ray_judgement(camera: Camera, normalized: np.ndarray, run: np.ndarray, joints: tuple[int, int],
                   lengths: np.ndarray) -> bool | None:
    """Whether a camera's views `normalized` (n, 2) of joint `one` (joints = (one, other)) are the other joint's ball,
    the other cameras' point for `one` in frames `run` (n, 12, 3) then the other's: True where the segments fit
    `lengths` (12,) clearly better with the ray's ball as `other` (`RAY_GAIN`, `RAY_FIT`, `RAY_RATIO`; each ray's
    joint at its best depth), False where clearly better the other way round, None where they cannot tell (or
    fewer than two segments a frame are measured either way)."""
    one, other = joints
    as_twin = run.copy()
    as_twin[:, other] = run[:, one]
    # The camera's ball as the twin: `one` where the others put it, `other` on the ray; or the other way round.
    odd_is_twin = np.concatenate([_squared_misses(run, one, lengths, other),
                                  _on_ray(camera, normalized, run, other, lengths, one)], axis=1)
    others_are_twin = np.concatenate([_squared_misses(as_twin, other, lengths, one),
                                      _on_ray(camera, normalized, as_twin, one, lengths, other)], axis=1)
    if min(np.isfinite(odd_is_twin).sum(), np.isfinite(others_are_twin).sum()) < 2 * len(run):
        return None
    fit_odd, fit_others = float(np.nanmean(odd_is_twin)), float(np.nanmean(others_are_twin))
    if _clearly_nearer(fit_odd, fit_others):
        return True
    if _clearly_nearer(fit_others, fit_odd):
        return False
    return None


def _clearly_nearer(fit: float, other: float) -> bool:
    """Whether a naming whose rays fit the lengths to `fit` (mean squared log ratio) is clearly better than one that
    fits to `other` (`RAY_FIT`, `RAY_GAIN`, `RAY_RATIO`)."""
    return fit <= RAY_FIT and other - fit >= RAY_GAIN and other >= RAY_RATIO * fit


def lone_pair_runs(
    cameras: Sequence[Camera], pixels: np.ndarray, points: np.ndarray, colour_joints: Mapping[int, Sequence[int]],
) -> list[tuple[int, int, int, int, int]]:
    """Runs where one camera alone sees both balls of a colour and named them the other way round, which their
    rays tell.

    A lying actor's shoulder and the knee of its colour, seen by one camera only at the take's start: nothing
    places either in 3D, and the camera named them by elimination, frame by frame. Each ball's ray is judged as
    in `_ray_judgement` (each joint at the depth along its ray whose segments, to the neighbours the other cameras
    place, fit the actor's lengths outside the run best): where the two named the other way round fit clearly
    better (`RAY_GAIN`, `RAY_FIT`, `RAY_RATIO`), they are swapped in that camera over the run. A run is the frames,
    `ODD_MIN_FRAMES` or more in a row, where that camera names both and no other camera either.

    cameras, pixels : as in `camera_swaps`; points : (F, 12, 3) the joints triangulated from the named views.
    Returns (joint, twin, first frame, stop frame, camera) for each run to swap in that camera.
    """
    named = np.isfinite(pixels[..., 0])  # (C, F, 12)
    out: list[tuple[int, int, int, int, int]] = []
    for joints in colour_joints.values():
        if len(joints) != 2:
            continue
        j, k = joints
        for c, camera in enumerate(cameras):
            elsewhere = np.delete(named, c, axis=0)[..., [j, k]].any(axis=(0, 2))
            alone = named[c, :, j] & named[c, :, k] & ~elsewhere
            for start, stop in true_runs(alone):
                if stop - start < ODD_MIN_FRAMES:
                    continue
                run = points[start:stop]
                seen_j, seen_k = (camera.undistort_points(pixels[c, start:stop, n]) for n in (j, k))
                lengths = _mirrored(lengths_outside(points, start, stop))
                as_named = np.concatenate([_on_ray(camera, seen_j, run, j, lengths, k),
                                           _on_ray(camera, seen_k, run, k, lengths, j)], axis=1)
                as_swapped = np.concatenate([_on_ray(camera, seen_k, run, j, lengths, k),
                                             _on_ray(camera, seen_j, run, k, lengths, j)], axis=1)
                if np.isfinite(as_named).sum() < len(run):
                    continue  # too few neighbours placed to judge by (one can: the ray may pass nowhere near it)
                if _clearly_nearer(float(np.nanmean(as_swapped)), float(np.nanmean(as_named))):
                    out.append((j, k, start, stop, c))
    return out


PAIRED_MISS_PX = 0.5
"""A joint seen by two cameras whose views miss their point by this much (RMS) ..."""
PAIRED_SHARE = 1 / 3
"""... while one of them, given to the twin, makes a point with the twin's views that misses by at most this share of
it ..."""
PAIRED_MIN_FRAMES = 3
"""... over at least this many frames in a row, the twin's new point moving smoothly (`JUMP_MM` a frame)."""


def twin_paired_views(
    cameras: Sequence[Camera], pixels: np.ndarray, points: np.ndarray, errors: np.ndarray, views: np.ndarray,
    colour_joints: Mapping[int, Sequence[int]],
) -> list[tuple[int, int, int, int, int]]:
    """Runs where one camera named the ball of a colour's other joint as this joint, which two cameras see, while
    the twin's own views pair with that view: it is the twin's ball (or, where the twin's view is in the joint's
    other camera, the two named the other way round there: the body tells which).

    A lying actor's shoulder seen by one camera alone, its twin the hip seen by two, one of which names the hip's
    ball as the shoulder: the shoulder's two views are two rays of two balls meeting by chance, a point half a pixel or
    more off its views that still fits the body (a hundred millimetres off along a ray), and the hip is left with
    one view. The hip's view and that camera's ball are one ball: their point misses by a fraction of that.
    A single frame can pair by chance too, so only runs of them count; and the ball the two views share is the
    twin's only where its point fits the twin's segments by `FIX_GAIN` better than the joint's. Where it fits
    the joint's better and the twin's view is in the camera of the joint's other view, that camera named the two
    the other way round: they are swapped there. Elsewhere nothing is.

    pixels : (C, F, 12, 2) named views; points : (F, 12, 3) their points, millimetres; errors : (F, 12) RMS
    reprojection errors of those, pixels; views : (F, 12, C) the cameras each was solved from. Returns (joint,
    twin, first frame, stop frame, camera) for each run whose names to swap in that camera.
    """
    seen = np.isfinite(pixels[..., 0])  # (C, F, 12)
    lengths = take_lengths(points)
    out: list[tuple[int, int, int, int, int]] = []
    for joints in colour_joints.values():
        if len(joints) != 2:
            continue
        for j, k in (joints, joints[::-1]):
            two_views = views[:, j].sum(axis=1) == 2
            with np.errstate(invalid="ignore"):
                missing = two_views & (errors[:, j] >= PAIRED_MISS_PX) & (seen[:, :, k].sum(axis=0) == 1)
            for c in range(len(cameras)):
                frames = np.flatnonzero(missing & views[:, j, c] & ~seen[c, :, k])
                if len(frames) < PAIRED_MIN_FRAMES:
                    continue
                trial = pixels[:, frames, k].copy()
                trial[c] = pixels[c, frames, j]
                paired = triangulate(cameras, trial)
                with np.errstate(invalid="ignore"):
                    pairs = paired.errors <= PAIRED_SHARE * errors[frames, j]
                candidate = np.zeros(len(points), bool)
                candidate[frames[pairs]] = True
                at = np.full((len(points), 3), np.nan)
                at[frames] = paired.points
                for start, stop in true_runs(candidate):
                    steps = np.linalg.norm(np.diff(at[start:stop], axis=0), axis=1)
                    if stop - start < PAIRED_MIN_FRAMES or (steps > JUMP_MM).any():
                        continue
                    as_twin, as_joint = points[start:stop].copy(), points[start:stop].copy()
                    as_twin[:, k], as_twin[:, j] = at[start:stop], np.nan
                    as_joint[:, j], as_joint[:, k] = at[start:stop], np.nan
                    twin_misfit, joint_misfit = (m.mean() for m in compared_misfits(as_twin, as_joint, (j, k), lengths))
                    if twin_misfit + FIX_GAIN <= joint_misfit:
                        out.append((j, k, start, stop, c))
                        continue
                    other = views[start:stop, j].copy()  # (n, C): the joint's other view's camera
                    other[:, c] = False
                    other_cameras = np.flatnonzero(other.any(axis=0))
                    if (joint_misfit + FIX_GAIN <= twin_misfit and len(other_cameras) == 1
                            and other[:, other_cameras[0]].all() and seen[other_cameras[0], start:stop, k].all()):
                        out.append((j, k, start, stop, int(other_cameras[0])))
    return sorted(out)


CROSS_SHARE = 0.25
"""A camera's two views of a colour cross from one frame to the next where, named the other way round, they would
move at most this share of what they move as named ..."""
CROSS_RADII = 3.0
"""... which is at least this many ball radii (two balls a camera sees near each other can be named either way)."""
CONFIRM_PX = 1.0
"""A view is borne out where its joint's point, made with it and another camera's view, misses them by at most this."""
UNCONFIRMED_SHARE = 0.25
"""Views across a crossing are swapped where at most this share of them is borne out ..."""
CONFIRMED_SHARE = 0.6
"""... and at least this share of the views on the crossing's other side is."""
CROSSED_FRAMES = 30
"""Runs swapped so are at most this long."""


def crossed_view_runs(
    pixels: np.ndarray, radii: np.ndarray, errors: np.ndarray, views: np.ndarray,
    colour_joints: Mapping[int, Sequence[int]],
) -> list[tuple[int, int, int, int, int]]:
    """Runs where one camera named a colour's two balls the other way round, seen where the camera's views of the
    two cross at the run's ends: from the frame before to the first (or from the last to the frame after), the
    view named one joint goes on as the other's a fraction of a pixel away (`CROSS_SHARE`, `CROSS_RADII`).

    Balls one camera alone sees are named by elimination, frame by frame; where the actor starts with a wrist and
    hip of one colour seen by one camera only, the two can be named the other way round until a second camera
    sees them, and there, in that camera's image, each name jumps onto the other ball. Of the two sides of such a
    crossing, the side whose views the other cameras bear out (`CONFIRM_PX`, `CONFIRMED_SHARE`) keeps its names
    and the other, hardly borne out (`UNCONFIRMED_SHARE`, at most `CROSSED_FRAMES` long), is swapped.

    pixels : (C, F, 12, 2) named views; radii : (C, F, 12) their blobs' radii, pixels; errors : (F, 12) RMS
    reprojection errors of the joints' points; views : (F, 12, C) the cameras each was solved from.
    Returns (joint, twin, first frame, stop frame, camera) for each run to swap in that camera.
    """
    count_c, frame_count = pixels.shape[:2]
    with np.errstate(invalid="ignore"):
        borne_out = (np.moveaxis(views, -1, 0) & (views.sum(axis=-1) >= 2)[None]
                     & (errors <= CONFIRM_PX)[None])  # (C, F, 12)
    out: list[tuple[int, int, int, int, int]] = []
    for joints in colour_joints.values():
        if len(joints) != 2:
            continue
        j, k = joints
        for c in range(count_c):
            a, b = pixels[c, :, j], pixels[c, :, k]  # (F, 2)
            named = np.isfinite(a[:, 0]) | np.isfinite(b[:, 0])
            if named.sum() < 2:
                continue
            with np.errstate(invalid="ignore"):
                kept = np.stack([np.linalg.norm(a[1:] - a[:-1], axis=1), np.linalg.norm(b[1:] - b[:-1], axis=1)])
                crossed = np.stack([np.linalg.norm(a[1:] - b[:-1], axis=1), np.linalg.norm(b[1:] - a[:-1], axis=1)])
                radius = np.fmax(radii[c, :, j], radii[c, :, k])  # (F,)
                moved, swapped = _mean_of_known(kept), _mean_of_known(crossed)
                crossing = (swapped <= CROSS_SHARE * moved) & (moved >= CROSS_RADII * radius[1:])
            events = (np.flatnonzero(crossing) + 1).tolist()  # first frames after a crossing
            if not events:
                continue
            bounds = [0, *events, frame_count]
            confirmed = borne_out[c, :, j] | borne_out[c, :, k]
            shares = [confirmed[s:e][named[s:e]].mean() if named[s:e].any() else np.nan
                      for s, e in zip(bounds[:-1], bounds[1:], strict=True)]
            for number, (start, stop) in enumerate(zip(bounds[:-1], bounds[1:], strict=True)):
                if not shares[number] <= UNCONFIRMED_SHARE or stop - start > CROSSED_FRAMES:
                    continue
                # Its crossings' other sides: each borne out, and none left unknown where the run has two.
                sides = [shares[n] for n in (number - 1, number + 1) if 0 <= n < len(shares)]
                if sides and all(side >= CONFIRMED_SHARE for side in sides):
                    out.append((j, k, start, stop, c))
    return sorted(out)


def _mean_of_known(values: np.ndarray) -> np.ndarray:
    """(N,) the mean of each column of (R, N) `values` over its finite entries, NaN where none (no warning)."""
    known = np.isfinite(values)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(known, values, 0.0).sum(axis=0) / known.sum(axis=0)


REPAIR_OFF_MM = 40.0
"""A two-view point this far from where its path says it should be may be the wrong pairing of views ..."""
REPAIR_GAIN = 2.0
"""... and a third camera's blob of its colour, unnamed or a lone view of the twin, takes the place of one of its
views where the point that pair makes lies this many times nearer the path, and within `REPAIR_OFF_MM` of it (at
random rig 40's wrist striking the floor, 56 mm off against 22: the path bends there, and three times missed it)."""


@dataclass(frozen=True)
class Repair:
    """A joint's view of the wrong ball exchanged for a third camera's view (`repaired_pairings`).

    frame, joint; camera : where the blob is named as the joint; centre, area, radius : the blob; held_by : the
    joint of its colour that camera named it as (a lone view, unnamed now), or -1 for an unnamed blob; dropped :
    the camera whose view of the joint is unnamed.
    """

    frame: int
    joint: int
    camera: int
    centre: tuple[float, float]
    area: float
    radius: float
    held_by: int
    dropped: int


def free_blobs(pixels: np.ndarray, spares: Sequence[SpareBlobs]) -> tuple[np.ndarray, SpareBlobs]:
    """The blobs of every camera's `spares` that no joint has been given since (by the named views, pixels
    (C, F, 12, 2)), in one SpareBlobs camera after camera, and each blob's camera (S,)."""
    free = [~named_since(pixels[c], spare) for c, spare in enumerate(spares)]
    cameras = np.concatenate([np.full(int(m.sum()), c) for c, m in enumerate(free)]).astype(int)
    return cameras, SpareBlobs(*(np.concatenate([getattr(spare, field.name)[m]
                                                 for spare, m in zip(spares, free, strict=True)])
                                 for field in fields(SpareBlobs)))


def repaired_pairings(
    cameras: Sequence[Camera], per_view: Sequence[np.ndarray], spares: Sequence[SpareBlobs],
    colour_joints: Mapping[int, Sequence[int]], points: np.ndarray, fixed: np.ndarray | None = None,
    max_error_px: float = MULTIVIEW_MAX_ERROR_PX,
) -> list[Repair]:
    """Two-view points made of the wrong pair of views, each with a third camera's blob that makes the right one.

    Where two cameras nearly in line see a ball, the view a third camera gives of its colour's other ball (a hip in
    front of the wrist) can agree with either of theirs, and the tracker, its prediction off (the wrist striking the
    floor), may pair the wrong two. The point then leaves its path by tens of millimetres for a frame or two, while
    the third camera's view of the ball, left unnamed or named as the twin by elimination (its only view), pairs
    with the other view on the path. Such a pair takes the point's place where it lies `REPAIR_GAIN` times nearer
    the path (traced by the joint's frames around, none of them such a point) and within `REPAIR_OFF_MM` of it, and
    the point is off by more than that.

    per_view : (pixels (C, F, 12, 2) raw, areas, radii (C, F, 12)) of the named views; spares : per camera, the
    blobs no joint has (those named since are skipped); points : (F, 12, 3) the joints as last triangulated,
    millimetres, which trace the paths; fixed : (C, F, 12) views named by hand, which stay.
    """
    pixels, areas, radii = per_view[:3]
    count_c, frame_count = pixels.shape[:2]
    colour_of = np.zeros(len(JOINTS), int)
    for colour, joints in colour_joints.items():
        colour_of[list(joints)] = colour
    views = np.isfinite(pixels[..., 0])  # (C, F, 12)
    count = views.sum(axis=0)
    locked = fixed.any(axis=0) if fixed is not None else np.zeros(count.shape, bool)
    # The blobs that could be a joint's in a third camera: those no joint has, and the joints' only views.
    lone_c, lone_f, lone_k = np.nonzero(views & (count == 1) & ~locked)
    free_camera, free = free_blobs(pixels, spares)
    lone = {"frames": lone_f, "colours": colour_of[lone_k], "centres": pixels[lone_c, lone_f, lone_k],
            "areas": areas[lone_c, lone_f, lone_k], "radii": radii[lone_c, lone_f, lone_k]}
    offered = {name: np.concatenate([getattr(free, name), lone[name]]) for name in lone}
    offer_frame, offer_colour = offered["frames"].astype(int), offered["colours"].astype(int)
    offer_centre = offered["centres"].reshape(-1, 2)
    offer_camera = np.concatenate([free_camera, lone_c]).astype(int)
    offer_holder = np.concatenate([np.full(len(free_camera), -1), lone_k]).astype(int)
    trials = []  # (offer, joint, kept view, dropped view), for each two-view joint an offer's camera lacks
    for j in range(len(JOINTS)):
        wanted = ((offer_colour == colour_of[j]) & (colour_of[j] > 0) & (count[offer_frame, j] == 2)
                  & ~views[offer_camera, offer_frame, j] & ~locked[offer_frame, j])
        for o in np.flatnonzero(wanted):
            seen = np.flatnonzero(views[:, offer_frame[o], j])
            trials.extend([(o, j, seen[0], seen[1]), (o, j, seen[1], seen[0])])
    if not trials:
        return []
    table = np.array(trials, int)
    frames = offer_frame[table[:, 0]]
    rows = np.arange(len(trials))
    trial_pixels = np.full((count_c, len(trials), 2), np.nan)
    trial_pixels[offer_camera[table[:, 0]], rows] = offer_centre[table[:, 0]]
    trial_pixels[table[:, 2], rows] = pixels[table[:, 2], frames, table[:, 1]]
    solved, worst = solved_with_worst(cameras, trial_pixels)
    solved, agree = solved.points, worst <= max_error_px
    now_pixels = np.where(views[:, frames, table[:, 1], None], pixels[:, frames, table[:, 1]], np.nan)
    now = triangulate(cameras, now_pixels, outlier_px=np.inf).points  # the pairs as they are
    doubted = np.zeros((frame_count, len(JOINTS)), bool)
    doubted[frames[agree], table[agree, 1]] = True
    best: dict[tuple[int, int], tuple[float, int]] = {}
    for m in np.flatnonzero(agree):
        f, j = int(frames[m]), int(table[m, 1])
        expected = expected_position(points[:, j], doubted[:, j], f)
        if not np.isfinite(expected).all():
            continue
        off_now, off_then = np.linalg.norm(now[m] - expected), np.linalg.norm(solved[m] - expected)
        better = off_now > REPAIR_OFF_MM and off_then <= REPAIR_OFF_MM and REPAIR_GAIN * off_then < off_now
        if better and ((f, j) not in best or off_then < best[(f, j)][0]):
            best[(f, j)] = (float(off_then), int(m))
    repairs, used = [], set()
    for _, m in sorted(best.values()):  # nearest the path first; an offer serves one joint
        o = int(table[m, 0])
        if o not in used:
            used.add(o)
            repairs.append(Repair(int(offer_frame[o]), int(table[m, 1]), int(offer_camera[o]),
                                  tuple(float(v) for v in offer_centre[o]), float(offered["areas"][o]),
                                  float(offered["radii"][o]), int(offer_holder[o]), int(table[m, 3])))
    return repairs


EXPLAINED_MIN_FRAMES = 3
"""A camera's run of a joint's name is the twin's where at least this many of its frames show it
(`twin_explained_runs`) ..."""
EXPLAINED_SHARE = 0.5
"""... and at least this share of the frames that can tell ..."""
EXPLAINED_AGAINST = 0.25
"""... and at most this many frames per frame that shows it deny it (the view misses the twin's point)."""


def _joins(cameras: Sequence[Camera], pixels: np.ndarray, frames: np.ndarray, camera: int, joint: int, twin: int,
           max_error_px: float) -> np.ndarray:
    """(n,) bool: at `frames`, whether `camera`'s view of `joint` (pixels (C, F, 12, 2)) falls within `max_error_px`
    of the point it makes with the twin's views in the other cameras."""
    trial = pixels[:, frames, twin].copy()
    trial[camera] = pixels[camera, frames, joint]
    return worst_reprojection(cameras, trial) <= max_error_px


def twin_explained_runs(
    cameras: Sequence[Camera], pixels: np.ndarray, spares: Sequence[SpareBlobs], fresh: np.ndarray,
    colour_joints: Mapping[int, Sequence[int]], max_error_px: float = CONFIRM_PX,
) -> list[tuple[int, int, int, int, int]]:
    """Runs where one camera named the twin's ball as a joint two cameras see, told by a better explanation of every
    view: that camera's view joins the twin's point, and the joint's other view pairs with a third camera's unnamed
    blob of the colour.

    Two rays of two balls can meet by chance, and the tracker, pairing one camera's view of a shoulder with another
    camera's view of the hip of its colour, follows the hip there for a whole run, the segment to the knee fitting
    (random rig 247, lying: the hip 250-370 mm off for 33 frames). When a third camera sees the hip, its view cannot
    join that point and stays unnamed, while it pairs with the hip's other view within a pixel, and the first
    camera's view falls on the shoulder's point made by the two other cameras. Per frame of a tracker's run
    (`fresh_runs`) where the joint has two views, one of them in camera c, and the twin two or more elsewhere, the
    frame tells for the twin where both hold within `max_error_px`, and against where c's view misses the twin's
    point. Where enough frames tell for it and few against (`EXPLAINED_MIN_FRAMES`, `EXPLAINED_SHARE`,
    `EXPLAINED_AGAINST`), the whole run is swapped in camera c, the frames that cannot tell too: the tracker
    followed one ball through them.

    pixels : (C, F, 12, 2) named views, raw pixels; spares : per camera, the blobs no joint has (those named since
    are skipped); fresh : (F, 12) the tracker's fresh namings. Returns (joint, twin, first frame, stop frame,
    camera) for each run whose names to swap in that camera.
    """
    count_c = len(cameras)
    seen = np.isfinite(pixels[..., 0])  # (C, F, 12)
    count = seen.sum(axis=0)
    blob_camera, free = free_blobs(pixels, spares)
    blob_frame, blob_colour = free.frames.astype(int), free.colours.astype(int)
    blob_centre = free.centres.reshape(-1, 2)
    frame_count = pixels.shape[1]
    out: list[tuple[int, int, int, int, int]] = []
    for colour, joints in colour_joints.items():
        if len(joints) != 2:
            continue
        runs = fresh_runs(fresh, {colour: joints})
        run_of = np.zeros(frame_count, int)  # each frame's run
        for r, (_, _, start, stop) in enumerate(runs):
            run_of[start:stop] = r
        for one, other in (joints, joints[::-1]):
            for c in range(count_c):
                frames = np.flatnonzero((count[:, one] == 2) & seen[c, :, one] & ~seen[c, :, other]
                                        & (count[:, other] >= 2))
                if len(frames) < EXPLAINED_MIN_FRAMES:
                    continue
                # The joint's other view with a third camera's unnamed blob: one trial per blob.
                kept = seen[:, frames, one].copy()
                kept[c] = False
                kept_camera = np.argmax(kept, axis=0)  # (n,) the joint's other view's camera
                at = np.full(frame_count, -1)
                at[frames] = np.arange(len(frames))
                offers = np.flatnonzero((blob_colour == colour) & (at[blob_frame] >= 0) & (blob_camera != c))
                offers = offers[blob_camera[offers] != kept_camera[at[blob_frame[offers]]]]
                if len(offers) < EXPLAINED_MIN_FRAMES:
                    continue
                row = at[blob_frame[offers]]
                pair = np.full((count_c, len(offers), 2), np.nan)
                pair[blob_camera[offers], np.arange(len(offers))] = blob_centre[offers]
                pair[kept_camera[row], np.arange(len(offers))] = pixels[kept_camera[row], frames[row], one]
                pairs = np.zeros(len(frames), bool)
                np.logical_or.at(pairs, row, worst_reprojection(cameras, pair) <= max_error_px)
                told = np.bincount(run_of[frames], minlength=len(runs))
                # That camera's view with the twin's views: first where a blob pairs (the votes), then over the
                # runs those could carry, everywhere (the frames against).
                joins = np.zeros(len(frames), bool)
                joins[pairs] = _joins(cameras, pixels, frames[pairs], c, one, other, max_error_px)
                votes = np.bincount(run_of[frames], weights=joins, minlength=len(runs))
                likely = (votes >= EXPLAINED_MIN_FRAMES) & (votes >= EXPLAINED_SHARE * told)
                rest = ~pairs & likely[run_of[frames]]
                joins[rest] = _joins(cameras, pixels, frames[rest], c, one, other, max_error_px)
                against = np.bincount(run_of[frames], weights=~joins & (pairs | rest), minlength=len(runs))
                for r in np.flatnonzero(likely & (against <= EXPLAINED_AGAINST * votes)):
                    out.append((*runs[r], c))
    return sorted(out)
