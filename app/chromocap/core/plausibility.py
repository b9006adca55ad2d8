"""Does a processed take look like a person filmed by a calibrated, synchronised rig?

A calibration from another rig or offsets that were never set still give
numbers; this module looks at them the way an operator would (reprojection
error, how much of what was seen could be triangulated, whether the
actor's segments keep their length) and names the likely cause.

The two usual causes are told apart by what shifting one camera in time does:
when some shift of its labelled points makes the cameras agree far better,
the offsets are wrong; when none does, the calibration is.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from chromocap.core.camera import Camera
from chromocap.core.medians import nan_median
from chromocap.core.skeleton import segment_lengths
from chromocap.core.sync import normalize, pair_error
from chromocap.core.tracking import human_trunk

MAX_MEDIAN_ERROR_PX = 2.0
"""A calibrated rig reprojects ball centres within a pixel or so; twice that is suspect."""

MIN_TRIANGULATED_SHARE = 0.8
"""Of the joint-frames two cameras labelled, at least this share should triangulate."""

MIN_VIEWS_USED = 0.8
"""Of a camera's labelled balls that were triangulated, at least this share should agree with the
other views (triangulation drops a view the others contradict)."""

MAX_SEGMENT_SPREAD = 0.15
"""Median relative deviation of a rigid segment's length over the take (a real actor: a few per cent)."""

SEGMENT_RANGE_MM = (80.0, 800.0)
"""Median lengths outside this are not a human segment (scale or calibration wrong)."""

SYNC_SEARCH_FRAMES = 45
"""How far (in frames, either way) a camera is shifted to look for a better fit in time."""

SYNC_GAIN = 0.5
"""A shift must at least halve the median pair error to count as evidence of wrong offsets."""

BLIND_SHARE = 0.9
"""A camera that finds no ball in this share of the frames where the others find several is called blind."""

SEVERAL_BALLS = 4
"""The balls a frame must show in the other cameras (on average) to count against a camera that finds none."""


def blind_camera_warnings(names: Sequence[str], blob_counts: np.ndarray, min_value: int, min_chroma: int,
                          ) -> tuple[str, ...]:
    """A line for each camera that finds no coloured ball in nearly every frame (`BLIND_SHARE`) where the
    other cameras find several (`SEVERAL_BALLS`): too dark a camera, or gates (`min_value`, `min_chroma`,
    SPEC 4 `[detection]`) too strict for its footage, would otherwise leave it out without a word.

    blob_counts : (C, F) blobs found in each camera's frame, -1 where the camera has no such frame.
    """
    counts = np.asarray(blob_counts)
    lines = []
    for c, name in enumerate(names):
        others = np.delete(counts, c, axis=0)
        has_frame = others >= 0
        found = np.where(has_frame, others, 0)
        others_see = has_frame.any(axis=0) & (found.sum(axis=0) >= SEVERAL_BALLS * has_frame.sum(axis=0))
        frames = others_see & (counts[c] >= 0)
        blind = frames & (counts[c] == 0)
        if frames.sum() >= 5 and blind.sum() >= BLIND_SHARE * frames.sum():
            per_frame = found[:, frames].sum() / has_frame[:, frames].sum()
            lines.append(f"detection: {name} found no coloured ball in {int(blind.sum())} of the {int(frames.sum())} "
                         f"frames where the other cameras found {per_frame:.0f} each, and adds nothing to the take: "
                         f"if the actor was in its view, it is too dark or its focus is off; raise its exposure or "
                         f"lower the [detection] gates in session.toml (min_value {min_value}, min_chroma "
                         f"{min_chroma})")
    return tuple(lines)


UNHUMAN_SHARE = 0.5
"""A take whose trunk has no human's shape in this share of the frames that show all of it is named wrongly ..."""

UNHUMAN_MIN_FRAMES = 10
"""... judged where at least this many frames show the whole trunk."""


def unhuman_trunk_warnings(joints: np.ndarray) -> tuple[str, ...]:
    """A line where the shoulders and hips of a take (F, 12, 3) millimetres, NaN where unknown, make no human's
    trunk (`tracking.human_trunk`: shoulder and hip lines far from parallel, or askew to the spine) in most of
    the frames that show all four (`UNHUMAN_SHARE`, `UNHUMAN_MIN_FRAMES`): whatever the pose, that is names
    gone wrong, most often a `[markers]` table that gives some joint another joint's colour."""
    human, known = human_trunk(joints)
    shown = int(known.sum())
    unhuman = int((known & ~human).sum())
    if shown < UNHUMAN_MIN_FRAMES or unhuman < UNHUMAN_SHARE * shown:
        return ()
    return (f"labels: the shoulders and hips make no human's trunk in {unhuman} of the {shown} frames that show "
            f"all four (their lines crossed or askew): joints are named wrongly; check that [markers] in "
            f"session.toml gives each joint the colour of the ball the actor wears there",)


@dataclass(frozen=True)
class PlausibilityReport:
    """What processing's numbers say about the rig.

    median_error_px : median RMS reprojection error of triangulated joint-frames.
    triangulated_share : triangulated / joint-frames labelled in two or more cameras.
    segment_spread : median over segments of the relative deviation of their length.
    suggested_shifts : (C,) frames to add to each camera's offset for a better fit
        in time (0 for the reference camera and where no better shift was found).
    warnings : lines for the user, each starting with the likely cause.
    """

    median_error_px: float
    triangulated_share: float
    segment_spread: float
    suggested_shifts: tuple[int, ...]
    warnings: tuple[str, ...]


def _segment_spread(joints: np.ndarray) -> tuple[float, float]:
    """(median relative deviation of segment lengths, median segment length in mm) over (F, 12, 3)."""
    lengths = segment_lengths(joints)  # (F, B)
    usable = np.isfinite(lengths).sum(0) >= 5
    if not usable.any():
        return np.nan, np.nan
    lengths = lengths[:, usable]
    median = nan_median(lengths, axis=0)
    spread = nan_median(np.abs(lengths / median - 1.0), axis=0)
    return nan_median(spread), nan_median(median)


def best_time_shifts(cameras: Sequence[Camera], pixels: np.ndarray, search: int = SYNC_SEARCH_FRAMES,
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each camera against camera 0: the shift in frames that best fits the two in time.

    pixels : (C, F, J, 2) labelled raw pixels, NaN where unlabelled.
    Returns (shifts (C,), error at the best shift (C,), error at shift 0 (C,)), errors in pixels;
    camera 0's entries are 0 / NaN.
    """
    normalized = normalize(cameras, pixels)
    count = len(cameras)
    shifts = np.zeros(count, int)
    best = np.full(count, np.nan)
    at_zero = np.full(count, np.nan)
    for c in range(1, count):
        errors = {s: pair_error(cameras, normalized, 0, c, s) for s in range(-search, search + 1)}
        shift = min(errors, key=errors.get)
        shifts[c], best[c], at_zero[c] = shift, errors[shift], errors[0]
    return shifts, best, at_zero


def check_plausibility(
    cameras: Sequence[Camera], names: Sequence[str], pixels: np.ndarray, joints: np.ndarray,
    errors: np.ndarray, measured: np.ndarray, views: np.ndarray,
) -> PlausibilityReport:
    """Judge a processed take.

    pixels : (C, F, 12, 2) labelled raw pixels; joints : (F, 12, 3) triangulated mm;
    errors : (F, 12) RMS reprojection px; measured : (F, 12) bool triangulated;
    views : (F, 12, C) bool, the cameras each joint-frame was triangulated from.
    """
    has_view = np.all(np.isfinite(pixels), axis=-1)  # (C, F, 12)
    labelled = has_view.sum(0) >= 2  # (F, 12)
    offered = has_view & measured[None]
    with np.errstate(invalid="ignore", divide="ignore"):
        used = (views.transpose(2, 0, 1) & offered).sum(axis=(1, 2)) / offered.sum(axis=(1, 2))
    seen = int(labelled.sum())
    share = float(measured[labelled].mean()) if seen else 0.0
    median_error = nan_median(errors[measured]) if measured.any() else np.nan
    spread, segment_mm = _segment_spread(np.where(measured[..., None], joints, np.nan))
    problems = []
    if seen == 0:
        problems.append("no joint was labelled in two cameras")
    else:
        if not np.isfinite(median_error) or median_error > MAX_MEDIAN_ERROR_PX:
            problems.append(f"the median reprojection error is {median_error:.1f} px")
        if share < MIN_TRIANGULATED_SHARE:
            problems.append(f"only {share:.0%} of the joints two cameras saw could be triangulated")
        for c in np.nonzero(used < MIN_VIEWS_USED)[0]:
            problems.append(f"{names[c]}'s balls disagree with the other cameras in {1 - used[c]:.0%} of frames")
        if np.isfinite(spread) and spread > MAX_SEGMENT_SPREAD:
            problems.append(f"segment lengths vary by {spread:.0%} over the take")
        if np.isfinite(segment_mm) and not SEGMENT_RANGE_MM[0] <= segment_mm <= SEGMENT_RANGE_MM[1]:
            problems.append(f"the actor's segments are {segment_mm:.0f} mm long on average")
    shifts = np.zeros(len(cameras), int)
    warnings = []
    if problems and seen:
        found, best, at_zero = best_time_shifts(cameras, pixels)
        better = (found != 0) & (best < SYNC_GAIN * at_zero)
        shifts = np.where(better, found, 0)
        what = "; ".join(problems)
        if better.any():
            moves = ", ".join(f"{names[c]} by {shifts[c]:+d} frames" for c in np.nonzero(better)[0])
            warnings.append(
                f"sync: the cameras look out of step ({what}); the footage fits better with the offsets of "
                f"{moves}: set them with Sync here or the offset boxes, or fix [[cameras]] offset in session.toml")
        else:
            warnings.append(
                f"calibration: the cameras do not agree on where the balls are ({what}); is calibration.toml "
                f"from this rig, and has a camera moved since? Recalibrate, or check the offsets if the "
                f"recordings started apart")
    return PlausibilityReport(median_error, share, spread, tuple(int(s) for s in shifts), tuple(warnings))
