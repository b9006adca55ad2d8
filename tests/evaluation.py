"""Scoring processing results against a synthetic session's ground truth."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chromocap.session.demo import GroundTruth
from chromocap.session.processing import ProcessResult

VISIBLE_SHARE = 0.5
"""A ball counts as visible in a camera when this share of its disk is unhidden and in the image."""


@dataclass(frozen=True)
class Score:
    """How well a result matches the truth.

    rms_mm : RMS 3D error over triangulated joint-frames visible in >= 2 cameras.
    completeness : share of joint-frames visible in >= 2 cameras that were triangulated.
    label_accuracy : share of labelled 2D detections that sit on the ball they are named for.
    detections : number of labelled detections.
    worst_mm : largest 3D error among the scored joint-frames.
    longest_swap : most consecutive frames one camera named a joint wrongly.
    recall : share of the visible ball views (at least `VISIBLE_SHARE` of the disk) found and rightly named.
    """

    rms_mm: float
    completeness: float
    label_accuracy: float
    detections: int
    worst_mm: float
    longest_swap: int
    recall: float = float("nan")

    def summary(self) -> str:
        return (f"RMS {self.rms_mm:.2f} mm (worst {self.worst_mm:.1f}), "
                f"{100 * self.completeness:.2f} % triangulated, "
                f"{100 * self.label_accuracy:.2f} % of {self.detections} detections labelled right, "
                f"longest swap {self.longest_swap} frames, {100 * self.recall:.1f} % of visible ball views found "
                f"and named")


def score(result: ProcessResult, truth: GroundTruth, colour_of_joint: np.ndarray, tolerance_px: float = 6.0,
          cameras: list | None = None) -> Score:
    """Compare a result with ground truth.

    colour_of_joint : (12,) colour class id of each joint (from the session's markers).
    A labelled detection of joint j is right when j's true ball is the nearest
    true ball of that colour seen there (at least `VISIBLE_SHARE` of it; the
    nearest of all where none seen is near enough) and lies within
    `tolerance_px`. With `cameras`, a
    ball seen large (near a camera) may be off by up to its own image radius:
    the visible sliver of a mostly hidden ball is centred off the ball's centre,
    and it is still that ball.
    """
    visible = truth.visible >= VISIBLE_SHARE  # (C, F, 12)
    seen_twice = visible.sum(0) >= 2  # (F, 12)
    joints = result.track.joints
    done = result.measured
    scored = seen_twice & done
    err = np.linalg.norm(joints - truth.balls, axis=-1)
    rms = float(np.sqrt(np.mean(err[scored] ** 2))) if scored.any() else float("nan")
    worst = float(err[scored].max()) if scored.any() else float("nan")
    completeness = float(scored.sum() / max(seen_twice.sum(), 1))

    points = np.stack([t.points for t in result.cameras])  # (C, F, 12, 2)
    labelled = np.isfinite(points[..., 0])
    c_idx, f_idx, j_idx = np.nonzero(labelled)
    p = points[c_idx, f_idx, j_idx]  # (D, 2)
    all_true = truth.pixels[c_idx, f_idx]  # (D, 12, 2)
    dist = np.linalg.norm(all_true - p[:, None, :], axis=-1)
    same_colour = colour_of_joint[None, :] == colour_of_joint[j_idx][:, None]
    dist = np.where(same_colour & np.isfinite(dist), dist, np.inf)
    allowed = np.full(len(j_idx), tolerance_px)
    if cameras is not None:
        from chromocap.core.synth import BALL_RADIUS_MM

        for c, cam in enumerate(cameras):
            mine = c_idx == c
            depth = cam.to_camera(truth.balls[f_idx[mine], j_idx[mine]])[:, 2]
            allowed[mine] = np.maximum(tolerance_px, cam.matrix[0, 0] * BALL_RADIUS_MM / depth)
    rows = np.arange(len(j_idx))
    # A ball hidden behind its twin of one colour (less than `VISIBLE_SHARE` of it seen) makes no blob of its
    # own: where the two project nearly onto each other, the blob is the one in front, whichever is nearer.
    seen_dist = np.where(visible[c_idx, f_idx], dist, np.inf)
    nearest_seen = np.argmin(seen_dist, axis=1)  # joint 0 where none is seen: judged by `seen_dist`, not `dist`
    shown = np.where(seen_dist[rows, nearest_seen] <= allowed, nearest_seen, np.argmin(dist, axis=1))
    right = (shown == j_idx) & (dist[rows, j_idx] <= allowed)
    accuracy = float(right.mean()) if len(right) else float("nan")
    wrong = np.zeros(labelled.shape, bool)
    wrong[c_idx[~right], f_idx[~right], j_idx[~right]] = True
    named_right = np.zeros(labelled.shape, bool)
    named_right[c_idx[right], f_idx[right], j_idx[right]] = True
    recall = float(named_right[visible].mean()) if visible.any() else float("nan")
    return Score(rms, completeness, accuracy, int(len(right)), worst, _longest_run(wrong), recall)


def _longest_run(flags: np.ndarray) -> int:
    """Longest run of True along axis 1 of a (C, F, J) array."""
    longest = 0
    run = np.zeros((flags.shape[0], flags.shape[2]), int)
    for f in range(flags.shape[1]):
        run = np.where(flags[:, f], run + 1, 0)
        longest = max(longest, int(run.max(initial=0)))
    return longest
