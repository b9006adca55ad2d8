"""Joint identity across views and time, for poses the thesis rule cannot name.

The thesis names the higher of two same-coloured blobs as the upper-body
joint, so its actor must stand. Here every joint is followed in 3D: each frame
its position is predicted from the last ones (constant velocity), projected
into every camera, and each camera's blobs of that colour go to the nearest
predictions. A joint with no prediction (the first frame, or after a long
loss) is found again from the views together: every way of giving the
cameras' blobs to the colour's joints is triangulated, and the assignment the
cameras agree on wins; only the mirror ambiguity (both joints swapped in
every camera, which fits equally well) falls back on the upright rule, now in
3D. Where a camera cannot tell two joints apart (their predictions nearly
meet, or their balls merge into one blob), it names neither rather than guess,
and the other cameras decide.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import permutations, product

import numpy as np

from chromocap.core.blobs import Blobs
from chromocap.core.camera import Camera
from chromocap.core.skeleton import JOINTS, upright_rank
from chromocap.core.triangulation import normalized_errors, triangulate_normalized

LABELLINGS = ("tracking", "paper")
"""How joints are named: followed in 3D across views and time, or the thesis rule per camera."""

MERGED = 1
"""Flag: two joints' balls merged into one blob in this camera; neither is named."""
AMBIGUOUS = 2
"""Flag: this camera could not tell two joints apart; neither is named from it."""

MAX_PREDICTION_AGE = 8
"""Frames a joint may go unseen in 3D and still be predicted."""
GATE_FRACTION = 0.06
"""A blob farther than this share of the image width from a prediction is not that joint."""
AMBIGUITY_PX = 2.5
"""A swap that costs less than this many pixels more than the best assignment is ambiguous."""
AGREEMENT_PX = 4.0
"""Views agree on a point when each reprojects within this many pixels."""


@dataclass(frozen=True)
class TrackedLabels:
    """Which blob is which joint, per frame and camera.

    assignment : (F, C, 12) blob index in that camera frame's Blobs, -1 where none.
    flags : (F, C, 12) uint8, MERGED and AMBIGUOUS bits.
    """

    assignment: np.ndarray
    flags: np.ndarray


def _match_predictions(
    blobs: Blobs, candidates: np.ndarray, joints: list[int], predicted: np.ndarray, gate: float,
) -> tuple[dict[int, int], int]:
    """Give one camera's blobs of one colour to the predicted joints.

    Returns joint -> blob for confident matches, and a flag for the rest.
    """
    centres = blobs.centres[candidates]
    dist = np.linalg.norm(centres[None, :, :] - predicted[joints][:, None, :], axis=-1)  # (J, B)
    options = list(candidates) + [-1]
    best_cost, best = np.inf, None
    scored = []
    for choice in product(range(len(options)), repeat=len(joints)):
        taken = [k for k in choice if k < len(candidates)]
        if len(taken) != len(set(taken)):
            continue
        cost = 0.0
        for j, k in enumerate(choice):
            cost += dist[j, k] if k < len(candidates) and dist[j, k] <= gate else gate
        scored.append((cost, choice))
        if cost < best_cost:
            best_cost, best = cost, choice
    if best is None:
        return {}, 0
    matched = {joints[j]: int(options[k]) for j, k in enumerate(best) if k < len(candidates) and dist[j, k] <= gate}
    if len(joints) == 2 and len(matched) == 2:
        swapped = (best[1], best[0])
        swap_cost = sum(dist[j, k] for j, k in enumerate(swapped))
        if swap_cost - best_cost < AMBIGUITY_PX:
            return {}, AMBIGUOUS
    if len(joints) == 2 and len(matched) <= 1:
        # Both predictions on one blob much bigger than a ball: two balls merged.
        near = dist <= blobs.radii[candidates][None, :] + 3.0
        both = near.all(axis=0)
        if both.any() and (len(candidates) == 1 or not near[:, ~both].any()):
            return {}, MERGED
    return matched, 0


def _uprightness(
    hypotheses: list[tuple], joints: list[int], frame_blobs: Sequence[Blobs | None], points: np.ndarray,
    solved: np.ndarray,
) -> np.ndarray:
    """How well each hypothesis fits an upright actor: the only way to tell an
    assignment from its mirror image (the colour's two joints swapped everywhere).

    +2 when both joints are triangulated and the higher-ranked one is higher in
    3D; +1 for each camera showing both where it is higher in the image.
    """
    out = np.zeros(len(hypotheses))
    if len(joints) != 2:
        return out
    ranks = [upright_rank(JOINTS[j]) for j in joints]
    if ranks[0] == ranks[1]:
        return out
    upper, lower = (0, 1) if ranks[0] > ranks[1] else (1, 0)
    for h, hypothesis in enumerate(hypotheses):
        if solved[h].all():
            out[h] += 2.0 if points[h, upper, 2] > points[h, lower, 2] else -2.0
        for c, option in enumerate(hypothesis):
            if option[upper] >= 0 and option[lower] >= 0:
                above = frame_blobs[c].centres[option[upper], 1] < frame_blobs[c].centres[option[lower], 1]
                out[h] += 1.0 if above else -1.0
    return out


def _initialise(
    cameras: Sequence[Camera], frame_blobs: Sequence[Blobs | None], frame_normalized: Sequence[np.ndarray | None],
    free: list[list[int]], joints: list[int],
) -> dict[tuple[int, int], int]:
    """Name a colour's joints that have no prediction, from all views together.

    free : per camera, indices of this colour's blobs not yet given to a joint.
    Returns (camera, joint) -> blob.
    """
    per_camera = []
    for blobs_idx in free:
        options = [tuple(-1 for _ in joints)]
        for count in range(1, min(len(joints), len(blobs_idx)) + 1):
            for chosen in permutations(blobs_idx, count):
                for slots in permutations(range(len(joints)), count):
                    option = [-1] * len(joints)
                    for slot, b in zip(slots, chosen, strict=True):
                        option[slot] = b
                    options.append(tuple(option))
        per_camera.append(sorted(set(options)))
    hypotheses = list(product(*per_camera))
    if len(hypotheses) <= 1:
        return {}
    count_c = len(cameras)
    pixels = np.full((count_c, len(hypotheses) * len(joints), 2), np.nan)
    for h, hypothesis in enumerate(hypotheses):
        for c, option in enumerate(hypothesis):
            for slot, b in enumerate(option):
                if b >= 0:
                    pixels[c, h * len(joints) + slot] = frame_normalized[c][b]
    points = triangulate_normalized(cameras, pixels)
    errors = normalized_errors(cameras, pixels, points)
    worst = np.nanmax(np.where(np.isfinite(errors), errors, -1.0), axis=0).reshape(len(hypotheses), len(joints))
    views = np.isfinite(pixels[..., 0]).sum(0).reshape(len(hypotheses), len(joints))
    solved = views >= 2
    agree = np.all(~solved | (worst <= AGREEMENT_PX), axis=1)
    if not agree.any():
        return {}
    # Views that agree on a point count fully; a blob no other view confirms, a little.
    used = np.where(solved, views, 0).sum(1) + 0.5 * (views == 1).sum(1)
    err = np.where(solved, worst, 0).sum(1)
    upright = _uprightness(hypotheses, joints, frame_blobs, points.reshape(len(hypotheses), len(joints), 3), solved)
    score = np.where(agree & (solved.any(axis=1)), used * 1e6 + upright * 1e3 - err, -np.inf)
    best = int(np.argmax(score))
    if not np.isfinite(score[best]):
        return {}
    hypothesis = hypotheses[best]
    out = {}
    for c, option in enumerate(hypothesis):
        for slot, b in enumerate(option):
            if b >= 0 and solved[best, slot]:
                out[(c, joints[slot])] = b
    return out


def _undistort_all(cameras: Sequence[Camera], blobs: Sequence[Sequence[Blobs | None]]) -> list[list[np.ndarray | None]]:
    """Every blob centre in ideal normalised coordinates, one undistortion call per camera."""
    out: list[list[np.ndarray | None]] = [[None] * len(cameras) for _ in blobs]
    for c, cam in enumerate(cameras):
        found = [(f, b) for f, frame in enumerate(blobs) if (b := frame[c]) is not None]
        if not found:
            continue
        flat = cam.undistort_points(np.concatenate([b.centres for _, b in found]).reshape(-1, 2))
        splits = np.cumsum([len(b) for _, b in found])[:-1]
        for (f, _), part in zip(found, np.split(flat, splits), strict=True):
            out[f][c] = part
    return out


def track_labels(
    cameras: Sequence[Camera], blobs: Sequence[Sequence[Blobs | None]], colour_joints: Mapping[int, Sequence[int]],
) -> TrackedLabels:
    """Label every camera's blobs over a take, following the joints in 3D.

    blobs : per frame, per camera, the Blobs found (None where a camera has no image).
    Returns the blob index of each joint in each camera frame.
    """
    frames, count_c = len(blobs), len(cameras)
    assignment = np.full((frames, count_c, len(JOINTS)), -1)
    flags = np.zeros((frames, count_c, len(JOINTS)), np.uint8)
    last = np.full((len(JOINTS), 3), np.nan)
    velocity = np.zeros((len(JOINTS), 3))
    age = np.full(len(JOINTS), 10**6)
    gates = [GATE_FRACTION * cam.size[0] for cam in cameras]
    normalized = _undistort_all(cameras, blobs)
    colours = {int(k): list(v) for k, v in colour_joints.items()}
    for f in range(frames):
        frame_blobs = blobs[f]
        # Constant velocity, but not carried on blindly through a long gap.
        reach = np.minimum(age + 1, 3)[:, None]
        predicted3d = np.where((age <= MAX_PREDICTION_AGE)[:, None], last + velocity * reach, np.nan)
        has_prediction = np.all(np.isfinite(predicted3d), axis=1)
        for c, cam in enumerate(cameras):
            b = frame_blobs[c]
            if b is None or not len(b) or not has_prediction.any():
                continue
            predicted = np.full((len(JOINTS), 2), np.nan)
            predicted[has_prediction] = cam.project(predicted3d[has_prediction])
            for colour, joints in colours.items():
                candidates = np.nonzero(b.colours == colour)[0]
                wanted = [j for j in joints if np.all(np.isfinite(predicted[j]))]
                if not len(candidates) or not wanted:
                    continue
                candidates = candidates[np.argsort(-b.areas[candidates], kind="stable")][: len(joints) + 1]
                matched, flag = _match_predictions(b, candidates, wanted, predicted, gates[c])
                for j, blob in matched.items():
                    assignment[f, c, j] = blob
                if flag:
                    flags[f, c, wanted] |= flag
        named_views = (assignment[f] >= 0).sum(axis=0)
        for colour, joints in colours.items():
            # Joints with no prediction, or whose prediction no two cameras bore out.
            lost = [j for j in joints if not has_prediction[j] or named_views[j] < 2]
            if not lost:
                continue
            free: list[list[int]] = [[] for _ in range(count_c)]
            for c in range(count_c):
                assignment[f, c, lost] = -1  # a lone match is retried with the others
            for c in range(count_c):
                b = frame_blobs[c]
                if b is not None:
                    taken = set(assignment[f, c][assignment[f, c] >= 0].tolist())
                    idx = [int(i) for i in np.nonzero(b.colours == colour)[0] if int(i) not in taken]
                    idx.sort(key=lambda i: -b.areas[i])
                    free[c] = idx[: len(lost)]
            for (c, j), blob in _initialise(cameras, frame_blobs, normalized[f], free, lost).items():
                assignment[f, c, j] = blob
        # This frame's joints in 3D, for the next prediction.
        pixels = np.full((count_c, len(JOINTS), 2), np.nan)
        for c in range(count_c):
            named = assignment[f, c] >= 0
            if named.any():
                pixels[c, named] = normalized[f][c][assignment[f, c, named]]
        points = triangulate_normalized(cameras, pixels)
        seen = np.all(np.isfinite(points), axis=1)
        if seen.any():
            errors = normalized_errors(cameras, pixels, points)
            worst = np.nanmax(np.where(np.isfinite(errors), errors, -1.0), axis=0)
            seen &= worst <= 3 * AGREEMENT_PX
        step = np.where(seen[:, None] & (age < 10**6)[:, None], (points - last) / (age + 1)[:, None], velocity)
        velocity = np.where(seen[:, None], np.nan_to_num(step), velocity)
        last = np.where(seen[:, None], points, last)
        age = np.where(seen, 0, age + 1)
    return TrackedLabels(assignment, flags)
