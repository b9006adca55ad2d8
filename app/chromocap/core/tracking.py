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

import functools
import math
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from itertools import accumulate, permutations, product

import numpy as np

from chromocap.core.blobs import Blobs
from chromocap.core.camera import Camera, Rig
from chromocap.core.medians import nan_median
from chromocap.core.skeleton import (
    BONE_INDEX,
    BONE_LENGTHS_MM,
    BONES,
    JOINTS,
    REACH_MM,
    joint_colours,
    joint_distances,
    segment_lengths,
    upright_height_mm,
    upright_rank,
)
from chromocap.core.triangulation import normalized_errors, triangulate_normalized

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
DISAGREEMENT_PX = 3 * AGREEMENT_PX
"""A followed joint whose views miss their point by more than this is dropped for the frame:
the labels are wrong somewhere, and a wrong point would mislead the next prediction."""
CONTRADICTION_REACH_MM = 150.0
"""A joint's views that agree once one is left out must meet within this of its prediction to overrule it."""
MAX_VIEW_AGE = 6
"""Frames a joint may go unnamed in one camera and still be followed there in the image alone
(while no two cameras see it, there is nothing to follow in 3D)."""
MAX_EXTRAPOLATION_FRAMES = 3
"""Velocity is carried at most this many frames ahead; a joint unseen longer has likely changed course."""
LONE_VIEW_WEIGHT = 0.5
"""When naming afresh, a blob that no other view confirms counts this much of a confirmed view:
it makes a hypothesis that names it a little better, never better than one more agreeing view."""
LYING_MAX_COS = 0.5
"""A spine (the hips' middle to the shoulders') more than 60 degrees from vertical lies: heights then say
little of which joint of a colour is which, and the upright reading gives way to the skeleton ..."""
LYING_MARGIN = 0.1
"""... where that fits by this much better (`MIRROR_MARGIN` standing): more than the skeleton's doubt between
a lying actor's wrist and the hip beside it (0.02 apart), less than between a lying elbow and the knee of its
colour (0.47)."""
LOW_POSE_MM = 650.0
"""Where the trunk is unknown, an actor whose every known joint is lower than this lies (or is on all fours) ..."""
LOW_POSE_JOINTS = 4
"""... counting at least this many joints."""
MIRROR_MARGIN = 0.3
"""The skeleton overrules the upright reading of a colour's joints only when its misfit is this much lower
(a real pose's misfit varies by about 0.1 with the actor's proportions)."""
UPRIGHT_SURE_GAP_MM = 500.0
"""Standing heights this far apart (a shoulder over a hip) make the upright reading of a pair sure enough to
need the whole `MIRROR_MARGIN` to overrule; closer pairs need less."""
TRADE_MARGIN = MIRROR_MARGIN
"""A followed joint trades balls with its colour's twin, named afresh, only where the skeleton fits this much
better so: as much as it takes to overrule an upright reading."""
MAX_NAMINGS = 6
"""Namings of one colour the views bear out equally that are offered to the skeleton."""
_WHOLE_SEARCH = 256
"""Combinations of the open colours' namings tried all together; beyond, one colour at a time."""
MERGE_MARGIN_PX = 3.0
"""Two predictions within a blob's radius plus this of its centre mean the two balls merged into it."""
VOLUME_RADIUS_SHARE = 0.9
"""The capture space reaches this share of the way from the centre to the nearest camera."""
FLOOR_MARGIN_MM = 150.0
"""A ball may seem this far below the floor (calibration error) and still be in the capture space."""
HEADROOM_MM = 1500.0
"""The capture space ends this far above the highest camera (jumps, raised arms)."""
SWAP_GAIN = 0.5
"""A run is swapped back when swapping makes its segments at least this much steadier ..."""
SWAP_MIN_GAIN = 0.05
"""... and by at least this much in summed relative spread (so that steady runs are left alone). Over 336
pairing-sweep takes, runs named right that swapping would make half as steady gain at most 0.026 (one, 0.14,
the swap of another colour sharing its segments, taken first, settles); a gentle walk's elbow and hip named
the other way round gained 0.09."""
SWAP_BOTH_SEEN = 0.5
"""... and only when both joints are triangulated in at least this share of the run's frames: swapping a
followed joint onto one that is hidden leaves fewer segments to measure, which only looks steadier."""
SWAP_BOTH_MIN_FRAMES = 6
"""... or else judged on the frames that see both, where there are at least this many (a jogger's wrist
followed as the hip beside it, the hip ball hidden from two cameras for most of the run: 7 of 29 frames)."""


@dataclass(frozen=True)
class TrackedLabels:
    """Which blob is which joint, per frame and camera.

    assignment : (F, C, 12) blob index in that camera frame's Blobs, -1 where none.
    flags : (F, C, 12) uint8, MERGED and AMBIGUOUS bits.
    fresh : (F, 12) bool, the joint was named afresh in that frame (not followed).
    """

    assignment: np.ndarray
    flags: np.ndarray
    fresh: np.ndarray


def _match_predictions(
    blobs: Blobs, candidates: np.ndarray, joints: list[int], predicted: np.ndarray, gate: float,
) -> tuple[dict[int, int], int]:
    """Give one camera's blobs of one colour to the predicted joints.

    candidates : indices into `blobs`; predicted : (12, 2) pixels per joint.
    Returns joint -> blob for confident matches, and a flag for the rest.
    """
    return _match_distances(_distances(predicted[joints], blobs.centres[candidates]), candidates.tolist(), joints,
                            blobs.radii[candidates].tolist(), gate)


def _distances(points: np.ndarray, centres: np.ndarray) -> list[list[float]]:
    """(J, 2) and (B, 2) pixels -> J rows of B distances, as plain floats for scalar work."""
    offsets = points[:, None, :] - centres[None, :, :]
    return np.sqrt((offsets * offsets).sum(axis=-1)).tolist()


def _match_distances(
    dist: list[list[float]], candidates: list[int], joints: list[int], radii: list[float], gate: float,
) -> tuple[dict[int, int], int]:
    """`_match_predictions` from the distances (J rows of B) between the joints' predictions and
    the candidate blobs, whose radii are `radii`."""
    count_b = len(candidates)
    if len(joints) == 2 and count_b >= 2:
        # The usual frame: each joint's nearest blob inside the gate, and not the other's. That is the cheapest
        # choice (no other can cost less) and the first found among equals, without trying every one.
        first, second = dist
        a = min(range(count_b), key=first.__getitem__)
        b = min(range(count_b), key=second.__getitem__)
        if a != b and first[a] < gate and second[b] < gate:
            if first[b] + second[a] - (first[a] + second[b]) < AMBIGUITY_PX:
                return {}, AMBIGUOUS
            return {joints[0]: candidates[a], joints[1]: candidates[b]}, 0
    best_cost, best = _cheapest_choice(dist, gate)
    if best is None:
        return {}, 0
    matched = {joints[j]: candidates[k] for j, k in enumerate(best) if k < count_b and dist[j][k] <= gate}
    if len(joints) == 2 and len(matched) == 2:
        swap_cost = dist[0][best[1]] + dist[1][best[0]]
        if swap_cost - best_cost < AMBIGUITY_PX:
            return {}, AMBIGUOUS
    if len(joints) == 2 and len(matched) <= 1:
        # Both predictions on one blob much bigger than a ball: two balls merged.
        near = [[d <= r + MERGE_MARGIN_PX for d, r in zip(row, radii, strict=True)] for row in dist]
        both = [a and b for a, b in zip(near[0], near[1], strict=True)]
        others_near = any(row[k] for row in near for k in range(count_b) if not both[k])
        if any(both) and (count_b == 1 or not others_near):
            return {}, MERGED
    return matched, 0


def _cheapest_choice(dist: list[list[float]], gate: float) -> tuple[float, tuple[int, ...] | None]:
    """The cheapest way to give J joints B blobs, each blob to one joint at most.

    dist : J rows of B distances in pixels. A joint left without a blob (option
    B), or given one beyond the gate, costs the gate. Returns the cost and the
    option of each joint (the first found among equals), or None when J is 0.
    """
    count_b = len(dist[0]) if dist else 0
    costs = [[d if d <= gate else gate for d in row] + [gate] for row in dist]
    if len(costs) == 1:
        row = costs[0]
        k = min(range(count_b + 1), key=row.__getitem__)
        return row[k], (k,)
    best_cost, best = np.inf, None
    if len(costs) == 2:  # the usual case, a colour's two joints: plain loops
        first, second = costs
        for a in range(count_b + 1):
            for b in range(count_b + 1):
                if a == b and a < count_b:
                    continue
                cost = first[a] + second[b]
                if cost < best_cost:
                    best_cost, best = cost, (a, b)
        return best_cost, best
    for choice in product(range(count_b + 1), repeat=len(costs)):
        taken = [k for k in choice if k < count_b]
        if len(taken) != len(set(taken)):
            continue
        cost = sum(costs[j][k] for j, k in enumerate(choice))
        if cost < best_cost:
            best_cost, best = cost, choice
    return best_cost, best


def _unnamed_by_colour(blobs: Blobs, named: np.ndarray) -> dict[int, list[int]]:
    """Colour class -> indices, in order, of the blobs of one camera frame that no joint has;
    named : (12,) the blob each joint has there (-1 for none)."""
    taken = np.zeros(len(blobs), bool)
    taken[named[named >= 0]] = True
    free: dict[int, list[int]] = {}
    for index, colour in zip(np.flatnonzero(~taken).tolist(), blobs.colours[~taken].tolist(), strict=True):
        free.setdefault(colour, []).append(index)
    return free


def _largest_first_by_colour(blobs: Blobs) -> dict[int, list[int]]:
    """Colour class -> indices of that colour's blobs, largest first (equal areas in index order)."""
    order = np.lexsort((-blobs.areas, blobs.colours))
    colours = blobs.colours[order].tolist()
    out: dict[int, list[int]] = {}
    for colour, index in zip(colours, order.tolist(), strict=True):
        out.setdefault(colour, []).append(index)
    return out


def _uprightness(
    hypotheses: list[tuple], joints: list[int], frame_blobs: Sequence[Blobs | None], points: np.ndarray,
    solved: np.ndarray,
) -> np.ndarray:
    """How well each hypothesis fits an upright actor: the only way to tell an
    assignment from its mirror image (the colour's two joints swapped everywhere).

    +2 when both joints are triangulated and the higher-ranked one is higher in
    3D; +1 for each camera showing both where it is higher in the image; when
    only one is triangulated, +1 when its height above the floor is nearer that
    joint's standing height than the other's (a lone ball at hip height is a
    wrist, not an ankle, while the actor stands).
    """
    out = np.zeros(len(hypotheses))
    if len(joints) != 2:
        return out
    ranks = [upright_rank(JOINTS[j]) for j in joints]
    if ranks[0] == ranks[1]:
        return out
    upper, lower = (0, 1) if ranks[0] > ranks[1] else (1, 0)
    heights = [upright_height_mm(JOINTS[j]) for j in joints]
    for h, hypothesis in enumerate(hypotheses):
        if solved[h].all():
            out[h] += 2.0 if points[h, upper, 2] > points[h, lower, 2] else -2.0
        elif solved[h].any():
            slot = int(np.argmax(solved[h]))
            z = points[h, slot, 2]
            out[h] += 1.0 if abs(z - heights[slot]) < abs(z - heights[1 - slot]) else -1.0
        for c, option in enumerate(hypothesis):
            if option[upper] >= 0 and option[lower] >= 0:
                above = frame_blobs[c].centres[option[upper], 1] < frame_blobs[c].centres[option[lower], 1]
                out[h] += 1.0 if above else -1.0
    return out


def lying_verdict(points: np.ndarray) -> bool | None:
    """Whether the actor in `points` (12, 3) millimetres, NaN where unknown, lies: the spine from whichever of
    the shoulders and hips are known (`LYING_MAX_COS`), else every known joint near the floor (`LOW_POSE_MM`,
    at least `LOW_POSE_JOINTS` of them); None where neither tells."""
    # Twelve points, every frame: plain floats cost a fifth of numpy's calls.
    rows = {j: point for j, point in enumerate(points.tolist()) if all(map(math.isfinite, point))}
    shoulders, hips = [rows[j] for j in TRUNK[:2] if j in rows], [rows[j] for j in TRUNK[2:] if j in rows]
    if shoulders and hips:
        spine = [sum(s[i] for s in shoulders) / len(shoulders) - sum(h[i] for h in hips) / len(hips) for i in range(3)]
        length = math.sqrt(sum(x * x for x in spine))
        if length > 0:
            return abs(spine[2]) < LYING_MAX_COS * length
    if len(rows) >= LOW_POSE_JOINTS and max(point[2] for point in rows.values()) < LOW_POSE_MM:
        return True
    return None


def _in_volume(cameras: Sequence[Camera] | Rig, points: np.ndarray) -> np.ndarray:
    """(N,) bool: points inside the capture space, the floor to above the cameras and
    within the ring of cameras (NaN points count as outside)."""
    centres = Rig.of(cameras).positions
    middle = centres[:, :2].mean(axis=0)
    radius = np.linalg.norm(centres[:, :2] - middle, axis=1).min()
    with np.errstate(invalid="ignore"):
        inside = np.linalg.norm(points[:, :2] - middle, axis=1) < VOLUME_RADIUS_SHARE * radius
        height = (points[:, 2] > -FLOOR_MARGIN_MM) & (points[:, 2] < centres[:, 2].max() + HEADROOM_MM)
    return inside & height


@dataclass(frozen=True)
class _Naming:
    """One way of naming a colour's joints: (camera, joint) -> blob, and the 3D points it gives."""

    labels: dict[tuple[int, int], int]
    points: dict[int, np.ndarray]


CONTINUITY_MEMORY = 30
"""Frames a joint's last known point still says where it may be now (a lying actor's limbs move little) ..."""
CONTINUITY_STEP_MM = 50.0
"""... each frame taking it about this far (a random walk's step) ..."""
CONTINUITY_GAIN = 1.0
"""... and a lying actor's fresh naming whose points sit this much likelier (in log likelihood) where their
joints were last known than the upright reading's is read first instead."""


def _continuity_cost(naming: _Naming, last: np.ndarray, age: np.ndarray) -> float:
    """Minus the log likelihood, up to a constant, of a naming's points (mm) under a random walk from each joint's
    last known point `last` (12, 3) `age` (12,) frames ago (`CONTINUITY_MEMORY`, `CONTINUITY_STEP_MM`); a joint
    not known lately costs what one known at the memory's end would at a typical distance."""
    cost = 0.0
    for j, point in naming.points.items():
        steps = float(min(age[j], CONTINUITY_MEMORY)) + 1
        if age[j] <= CONTINUITY_MEMORY and np.isfinite(last[j]).all():
            distance_sq = float(np.sum((point - last[j]) ** 2))
        else:
            distance_sq = 3 * CONTINUITY_STEP_MM**2 * steps
        cost += distance_sq / (2 * CONTINUITY_STEP_MM**2 * steps) + 1.5 * np.log(steps)
    return cost


def _nearest_first(options: list[_Naming], last: np.ndarray, age: np.ndarray) -> list[_Naming]:
    """`options` with the naming likeliest from where the joints were last known first, where it is so by
    `CONTINUITY_GAIN` over the first (the upright reading, which says nothing of a lying actor)."""
    costs = [_continuity_cost(option, last, age) for option in options]
    best = int(np.argmin(costs))
    if costs[0] - costs[best] < CONTINUITY_GAIN:
        return options
    return [options[best]] + [option for i, option in enumerate(options) if i != best]


def _initialise(
    cameras: Sequence[Camera] | Rig, frame_blobs: Sequence[Blobs | None], frame_normalized: Sequence[np.ndarray | None],
    free: list[list[int]], joints: list[int],
) -> list[_Naming]:
    """Name a colour's joints that have no prediction, from all views together.

    free : per camera, indices of this colour's blobs not yet given to a joint.
    Returns the best naming first (the upright rule breaking ties) and the
    others the views bear out as fully (its mirror image, the two joints
    swapped in every camera; two views of two balls meeting by chance), up to
    `MAX_NAMINGS` in all, for the skeleton to choose among; empty when the
    views agree on nothing.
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
        return []
    count_c = len(cameras)
    pixels = np.full((count_c, len(hypotheses) * len(joints), 2), np.nan)
    for h, hypothesis in enumerate(hypotheses):
        for c, option in enumerate(hypothesis):
            for slot, b in enumerate(option):
                if b >= 0:
                    pixels[c, h * len(joints) + slot] = frame_normalized[c][b]
    points = triangulate_normalized(cameras, pixels)
    worst = worst_errors(cameras, pixels, points).reshape(len(hypotheses), len(joints))
    views = np.isfinite(pixels[..., 0]).sum(0).reshape(len(hypotheses), len(joints))
    # Two views of two different balls can meet by chance; such a meeting point
    # usually lies outside the space the cameras look into.
    solved = (views >= 2) & _in_volume(cameras, points).reshape(len(hypotheses), len(joints))
    agree = np.all((views < 2) | (solved & (worst <= AGREEMENT_PX)), axis=1)
    if not agree.any():
        return []
    # Views that agree on a point count fully; a blob no other view confirms, a little.
    used = np.where(solved, views, 0).sum(1) + LONE_VIEW_WEIGHT * (views == 1).sum(1)
    err = np.where(solved, worst, 0).sum(1)
    upright = _uprightness(hypotheses, joints, frame_blobs, points.reshape(len(hypotheses), len(joints), 3), solved)
    # Lexicographic: more agreeing views first, then uprightness, then the smaller error.
    score = np.where(agree & (solved.any(axis=1)), used * 1e6 + upright * 1e3 - err, -np.inf)
    best = int(np.argmax(score))
    if not np.isfinite(score[best]):
        return []
    points = points.reshape(len(hypotheses), len(joints), 3)

    def naming(h: int) -> _Naming:
        labels = {(c, joints[slot]): b for c, option in enumerate(hypotheses[h])
                  for slot, b in enumerate(option) if b >= 0 and solved[h, slot]}
        return _Naming(labels, {joints[s]: points[h, s] for s in range(len(joints)) if solved[h, s]})

    # Other namings the views bear out as fully (the mirror image, or two views of two balls that meet
    # by chance, as they do where only two cameras see a colour): the skeleton chooses among them.
    rivals = [h for h in np.argsort(-score, kind="stable").tolist()
              if h != best and np.isfinite(score[h]) and used[h] == used[best]]
    return [naming(best)] + [naming(h) for h in rivals[: MAX_NAMINGS - 1]]


_UNKNOWN_SEGMENT = 0.2
"""Misfit charged for a segment with an unknown end, so that hiding joints is no way to fit."""


REACH_SLACK = 1.25
"""Two joints farther apart than this many times their typical reach (`skeleton.REACH_MM`) cannot both be named
so (a tall actor's segments, the balls on the skin, the triangulation's error) ..."""
REACH_WEIGHT = 5.0
"""... and cost this much misfit per unit of log ratio beyond it: a lying actor's wrist named at the ankle of its
colour, 1.39 m from the known shoulder on the other side (a wrist reaches 0.89 m from it), costs 1.1; nothing
else tells the two apart where neither's neighbours are known."""
_REACH_PAIRS = np.array([(a, b) for a in range(len(JOINTS)) for b in range(a + 1, len(JOINTS))
                         if not any({a, b} == set(ends) for ends in BONE_INDEX.tolist())])
_REACH_LIMITS = REACH_SLACK * REACH_MM[_REACH_PAIRS[:, 0], _REACH_PAIRS[:, 1]]


def skeleton_misfit(points: np.ndarray) -> float:
    """How far a pose's segment lengths are from a human's: summed squared log ratios, and the joints out of
    each other's reach (`REACH_SLACK`, `REACH_WEIGHT`).

    points : (12, 3) millimetres, NaN where unknown. A real pose costs about
    0.1-0.5 over the twelve segments; a swapped pair of joints (say shoulder
    and hip) adds a whole unit or more.
    """
    length = segment_lengths(points)
    known = np.isfinite(length) & (length > 1.0)
    ratio = np.log(np.where(known, length, 1.0) / BONE_LENGTHS_MM)
    with np.errstate(invalid="ignore", divide="ignore"):  # two joints at one point: -inf, within reach
        beyond = np.log(joint_distances(points, _REACH_PAIRS) / _REACH_LIMITS)
    out_of_reach = np.sum(beyond[beyond > 0])  # NaN (an unknown joint) is not > 0
    return float(np.sum(np.where(known, ratio**2, _UNKNOWN_SEGMENT)) + REACH_WEIGHT * out_of_reach)


SEGMENT_TOLERANCE = np.log(1.8)
"""A fresh naming whose segment to a known joint is this far (in log ratio) from a human's is refused."""


def _fits_skeleton(pose: np.ndarray, joint: int) -> bool:
    """Whether `joint` in `pose` (12, 3) makes plausible segments with the joints known beside it.

    Rays of two different balls can meet by chance, above all near the floor
    where horizontal cameras' epipolar lines run together; such a point rarely
    sits at a limb's length from its neighbours.
    """
    touching = np.nonzero((BONE_INDEX[:, 0] == joint) | (BONE_INDEX[:, 1] == joint))[0]
    for s in touching:
        a, b = BONE_INDEX[s]
        length = np.linalg.norm(pose[a] - pose[b])
        if np.isfinite(length) and abs(np.log(max(length, 1.0) / BONE_LENGTHS_MM[s])) > SEGMENT_TOLERANCE:
            return False
    return True


def upright_margin(joints: Sequence[int]) -> float:
    """How much better the skeleton must fit to overrule the upright reading of a colour's joints:
    `MIRROR_MARGIN`, less for a pair whose standing heights lie close (a wrist hangs 100 mm below the
    hip, and swings above it at every running stride, so height says little of which is which)."""
    if len(joints) != 2:
        return MIRROR_MARGIN
    gap = abs(upright_height_mm(JOINTS[joints[0]]) - upright_height_mm(JOINTS[joints[1]]))
    return MIRROR_MARGIN * min(1.0, gap / UPRIGHT_SURE_GAP_MM)


ORDERED_KINDS = (("SHO", "HIP"), ("SHO", "WRI"), ("SHO", "KNE"), ("SHO", "ANK"), ("ELB", "KNE"), ("ELB", "ANK"),
                 ("HIP", "ANK"), ("WRI", "ANK"), ("KNE", "ANK"))
"""Kinds of joint, on either side, the first above the second in every pose but lying: standing, seated or
crouching (their standing heights 400 mm apart or more; not a hip and a knee, which a seated actor holds level,
nor an elbow and a wrist, which a raised forearm turns) ..."""
ORDER_SLACK_MM = 100.0
"""... give or take this much (a forearm on a knee) ..."""
ORDER_WEIGHT = 0.15
"""... and each pair of them out of order costs this much misfit, where the actor does not lie: a seated
actor's first frame, each colour's lone ball read by standing heights (a seated shoulder at a standing hip's
height), comes out with its elbow under its knee."""
_ORDER_PAIRS = np.array([(a, b) for a in range(len(JOINTS)) for b in range(len(JOINTS))
                         if (JOINTS[a][1:], JOINTS[b][1:]) in ORDERED_KINDS])


def order_misfit(points: np.ndarray) -> float:
    """`ORDER_WEIGHT` for each pair of known joints in a pose (12, 3) mm, z up, out of their standing order
    (`ORDERED_KINDS`, `ORDER_SLACK_MM`)."""
    with np.errstate(invalid="ignore"):
        out_of_order = points[_ORDER_PAIRS[:, 0], 2] < points[_ORDER_PAIRS[:, 1], 2] - ORDER_SLACK_MM
    return ORDER_WEIGHT * float(out_of_order.sum())


def _choose_namings(found: list[list[_Naming]], points: np.ndarray, margins: Sequence[float],
                    upright: bool = False) -> list[_Naming]:
    """Pick, for every colour being named afresh, the naming whose skeleton looks most human;
    `points` holds the joints already known this frame. Each colour's first naming (the upright
    reading) stands unless another fits the skeleton clearly better: by that colour's margin
    (`upright_margin`), by the largest of them where several colours change. Where the actor is
    `upright` (not lying), joints out of their standing order cost too (`order_misfit`)."""
    def misfit_of(pose: np.ndarray) -> float:
        return skeleton_misfit(pose) + (order_misfit(pose) if upright else 0.0)

    choices = [options[0] for options in found]
    open_ = [i for i, options in enumerate(found) if len(options) > 1]
    if not open_:
        return choices

    def pose(picks: list[_Naming]) -> np.ndarray:
        out = points.copy()
        for pick in picks:
            for j, xyz in pick.points.items():
                out[j] = xyz
        return out

    def with_options(combo: tuple[int, ...]) -> list[_Naming]:
        picks = list(choices)
        for i, k in zip(open_, combo, strict=True):
            picks[i] = found[i][k]
        return picks

    if np.prod([len(found[i]) for i in open_]) <= _WHOLE_SEARCH:
        combos = list(product(*(range(len(found[i])) for i in open_)))
        cost = [misfit_of(pose(with_options(combo)))
                + max((margins[i] for i, k in zip(open_, combo, strict=True) if k), default=0.0)
                for combo in combos]
        # Keep the upright reading unless the skeleton clearly prefers another.
        return with_options(combos[int(np.argmin(cost))])
    # Too many colours at once (a take's first frame): one colour at a time, the others held.
    current = misfit_of(pose(choices))
    for _ in range(2):
        for i in open_:
            for option in found[i]:
                trial = [*choices[:i], option, *choices[i + 1:]]
                misfit = misfit_of(pose(trial))
                if misfit < current - (margins[i] if option is not found[i][0] else 0.0):
                    choices, current = trial, misfit
    return choices


def _first_points(found: list[list[_Naming]]) -> np.ndarray:
    """(12, 3) the points of each colour's first naming (the upright reading), NaN elsewhere."""
    out = np.full((len(JOINTS), 3), np.nan)
    for options in found:
        for j, xyz in options[0].points.items():
            out[j] = xyz
    return out


def _frame_points(
    cameras: Sequence[Camera] | Rig, assignment: np.ndarray, normalized: Sequence[np.ndarray | None],
) -> np.ndarray:
    """(12, 3) joints triangulated from one frame's labels; NaN where fewer than
    two views, or where the views disagree."""
    pixels = _view_pixels(assignment, normalized)
    points = triangulate_normalized(cameras, pixels)
    if np.isfinite(points).any():
        points[worst_errors(cameras, pixels, points) > DISAGREEMENT_PX] = np.nan
    return points


def worst_errors(cameras: Sequence[Camera] | Rig, normalized: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,) the largest distance in pixels of any view (C, N, 2) from its point (N, 3); -1 where none."""
    errors = normalized_errors(cameras, normalized, points)
    return np.where(np.isfinite(errors), errors, -1.0).max(axis=0)


_NO_POINTS = np.empty((0, 2))
_NO_POINT = np.full((1, 2), np.nan)


def _view_pixels(assignment: np.ndarray, normalized: Sequence[np.ndarray | None]) -> np.ndarray:
    """(C, 12, 2) the named blobs' normalised coordinates of one frame (or whatever (B, 2) points of
    each camera's blobs are given), NaN where a camera names none."""
    parts = [_NO_POINTS if points is None else points for points in normalized]
    starts = list(accumulate((len(points) for points in parts), initial=0))  # a few numbers: cheaper than numpy's
    # Every camera's points in one table, a NaN row last for the joints a camera does not name.
    index = np.where(assignment >= 0, assignment + np.array(starts[:-1])[:, None], starts[-1])
    return np.concatenate([*parts, _NO_POINT])[index]


def _drop_contradicted_views(
    cameras: Sequence[Camera] | Rig, frame_blobs: Sequence[Blobs | None], assignment: np.ndarray,
    normalized: Sequence[np.ndarray | None], predicted: np.ndarray, joint_colours: np.ndarray,
) -> None:
    """Unname, in place, the one view of a joint that its other views contradict.

    A followed joint is given the blob nearest its prediction in each camera; where it is hidden there,
    that may be the other ball of its colour, not yet found again (it has no prediction to claim its
    blob). Left named, the blob would keep that ball from ever being found: freed, it is named afresh.
    Of a joint's three or more views that disagree, the one left out is the view without which the rest
    agree on a point near the prediction (two views of different balls can agree by chance, but far off),
    and only where its blob and an unnamed blob of its colour in another camera agree on a ball there: a
    wrong prediction also makes the others agree without a right view, and must not overrule it.

    assignment : (C, 12) this frame's blob per camera and joint, changed in place; predicted : (12, 3) mm;
    joint_colours : (12,) each joint's colour id (0 for none).
    """
    count_c = len(assignment)
    several = ((assignment >= 0).sum(axis=0) >= 3) & np.isfinite(predicted).all(axis=1)
    if not several.any():
        return
    # Only a ball some camera left unnamed can be the one a wrong view shows: most frames have none.
    unnamed = set()
    for c, found in enumerate(frame_blobs):
        if found is not None and len(found) > (assignment[c] >= 0).sum():
            unnamed.update(_unnamed_by_colour(found, assignment[c]))
    if not unnamed:
        return
    several &= np.isin(joint_colours, list(unnamed))
    if not several.any():
        return
    pixels = _view_pixels(assignment, normalized)
    worst = worst_errors(cameras, pixels, triangulate_normalized(cameras, pixels))
    suspects = np.nonzero(several & (worst > AGREEMENT_PX))[0]
    if not len(suspects):
        return
    # Each camera left out in turn: (C cameras, C trials, S joints, 2).
    trials = np.repeat(pixels[:, None, suspects], count_c, axis=1)
    trials[np.arange(count_c), np.arange(count_c)] = np.nan
    flat = trials.reshape(count_c, -1, 2)
    points = triangulate_normalized(cameras, flat)
    without = worst_errors(cameras, flat, points).reshape(count_c, len(suspects))
    solved = np.isfinite(points).all(axis=1).reshape(count_c, len(suspects))
    agree = solved & (without <= AGREEMENT_PX) & (assignment[:, suspects] >= 0)  # (C left out, S)
    with np.errstate(invalid="ignore"):
        off = np.linalg.norm(points.reshape(count_c, len(suspects), 3) - predicted[suspects], axis=-1)
    off = np.where(agree, off, np.inf)
    order = np.sort(off, axis=0)
    nearest = np.argmin(off, axis=0)
    clear = (order[0] <= CONTRADICTION_REACH_MM) & (order[1] > 2 * order[0])
    for s in np.nonzero(clear)[0]:
        c, joint = int(nearest[s]), int(suspects[s])
        if _another_ball_there(cameras, frame_blobs, normalized, assignment, c, int(assignment[c, joint])):
            assignment[c, joint] = -1


def _another_ball_there(
    cameras: Sequence[Camera] | Rig, frame_blobs: Sequence[Blobs | None], normalized: Sequence[np.ndarray | None],
    assignment: np.ndarray, camera: int, blob: int,
) -> bool:
    """Whether `blob` of `camera` and a blob of its colour that no joint has in another camera agree on a
    point in the capture space: a ball of that colour no joint was given is there."""
    colour = frame_blobs[camera].colours[blob]
    pixels = []
    for c, found in enumerate(frame_blobs):
        if c == camera or found is None:
            continue
        for other in np.nonzero(found.colours == colour)[0]:
            if other in assignment[c]:
                continue
            pair = np.full((len(cameras), 2), np.nan)
            pair[camera], pair[c] = normalized[camera][blob], normalized[c][other]
            pixels.append(pair)
    if not pixels:
        return False
    views = np.stack(pixels, axis=1)  # (C, pairs, 2)
    points = triangulate_normalized(cameras, views)
    worst = worst_errors(cameras, views, points)
    return bool(((worst <= AGREEMENT_PX) & np.isfinite(points).all(axis=1) & _in_volume(cameras, points)).any())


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
    tracker = LabelTracker(cameras, colour_joints, len(blobs))
    tracker.add(blobs)
    return tracker.result()


class LabelTracker:
    """`track_labels` fed a few frames at a time, as the videos decode.

    Frames must come in order, each with every camera's Blobs (None where a
    camera has no image); `result()` gives the labels of the frames added so far.
    """

    def __init__(self, cameras: Sequence[Camera], colour_joints: Mapping[int, Sequence[int]], frames: int) -> None:
        self.cameras = list(cameras)
        self.rig = Rig.of(cameras)
        count_c = len(cameras)
        self.frames_added = 0
        self._assignment = np.full((frames, count_c, len(JOINTS)), -1)
        self._flags = np.zeros((frames, count_c, len(JOINTS)), np.uint8)
        self._fresh = np.zeros((frames, len(JOINTS)), bool)
        self._last = np.full((len(JOINTS), 3), np.nan)
        self._velocity = np.zeros((len(JOINTS), 3))
        self._age = np.full(len(JOINTS), 10**6)
        self._gates = [GATE_FRACTION * cam.size[0] for cam in cameras]
        self._last_view = np.full((count_c, len(JOINTS), 2), np.nan)  # where each camera last named each joint
        self._view_velocity = np.zeros((count_c, len(JOINTS), 2))
        self._view_age = np.full((count_c, len(JOINTS)), 10**6)
        self._colours = {int(k): list(v) for k, v in colour_joints.items()}
        self._joint_colours = joint_colours(self._colours)
        self._lying: bool | None = None  # as `lying_verdict` said last (None: never told)
        self._twin = np.full(len(JOINTS), -1)  # the other joint of each joint's colour, where two wear it
        for joints in self._colours.values():
            if len(joints) == 2:
                self._twin[list(joints)] = joints[::-1]

    def add(self, blobs: Sequence[Sequence[Blobs | None]]) -> None:
        """Label the next frames: per frame, per camera, the Blobs found."""
        if self.frames_added + len(blobs) > len(self._assignment):
            raise ValueError(f"more than the {len(self._assignment)} frames this tracker was made for")
        for frame_blobs, frame_normalized in zip(blobs, _undistort_all(self.cameras, blobs), strict=True):
            self._step(self.frames_added, frame_blobs, frame_normalized)
            self.frames_added += 1

    def result(self) -> TrackedLabels:
        """The labels of the frames added so far."""
        done = self.frames_added
        return TrackedLabels(self._assignment[:done], self._flags[:done], self._fresh[:done])

    def _step(self, f: int, frame_blobs: Sequence[Blobs | None], normalized: Sequence[np.ndarray | None]) -> None:
        cameras, count_c, colours = self.rig, len(self.cameras), self._colours
        assignment, flags, fresh, gates = self._assignment, self._flags, self._fresh, self._gates
        age, last, velocity = self._age, self._last, self._velocity
        # Constant velocity, but not carried on blindly through a long gap.
        reach = np.minimum(age + 1, MAX_EXTRAPOLATION_FRAMES)[:, None]
        predicted3d = np.where((age <= MAX_PREDICTION_AGE)[:, None], last + velocity * reach, np.nan)
        has_prediction = np.all(np.isfinite(predicted3d), axis=1)
        projected = cameras.project(predicted3d) if has_prediction.any() else None  # (C, 12, 2)
        in_views = np.isfinite(projected).all(axis=2).tolist() if projected is not None else None
        for c in range(count_c):
            b = frame_blobs[c]
            if b is None or not len(b) or projected is None:
                continue
            predicted = projected[c]
            in_view = in_views[c]
            dist = _distances(predicted, b.centres)  # (12, B)
            radii = b.radii.tolist()
            by_colour = _largest_first_by_colour(b)
            for colour, joints in colours.items():
                candidates = by_colour.get(colour)
                wanted = [j for j in joints if in_view[j]]
                if not candidates or not wanted:
                    continue
                candidates = candidates[: len(joints) + 1]
                matched, flag = _match_distances([[dist[j][k] for k in candidates] for j in wanted], candidates,
                                                 wanted, [radii[k] for k in candidates], gates[c])
                for j, blob in matched.items():
                    assignment[f, c, j] = blob
                if flag:
                    flags[f, c, wanted] |= flag
        _drop_contradicted_views(cameras, frame_blobs, assignment[f], normalized, predicted3d, self._joint_colours)
        named_views = (assignment[f] >= 0).sum(axis=0).tolist()
        predicted_joints = has_prediction.tolist()
        found: list[list[_Naming]] = []
        margins: list[float] = []
        # Lying or not, as the latest frames that tell it said.
        verdict = lying_verdict(np.where((age <= MAX_PREDICTION_AGE)[:, None], last, np.nan))
        self._lying = self._lying if verdict is None else verdict
        upright = not self._lying
        for colour, joints in colours.items():
            # Joints with no prediction, or whose prediction no two cameras bore out.
            lost = [j for j in joints if not predicted_joints[j] or named_views[j] < 2]
            if not lost:
                continue
            free: list[list[int]] = [[] for _ in range(count_c)]
            for c in range(count_c):
                assignment[f, c, lost] = -1  # a lone match is retried with the others
            for c in range(count_c):
                b = frame_blobs[c]
                if b is not None:
                    unnamed = _unnamed_by_colour(b, assignment[f, c]).get(colour, [])
                    free[c] = sorted(unnamed, key=lambda i: -b.areas[i])[: len(lost)]
            options = _initialise(cameras, frame_blobs, normalized, free, lost)
            if options and not upright:
                options = _nearest_first(options, last, age)
            if options:
                found.append(options)
                margins.append(upright_margin(joints) if upright else min(upright_margin(joints), LYING_MARGIN))
        if found:
            known = _frame_points(cameras, assignment[f], normalized)
            # The order of heights only where the actor does not lie: as seen lately, or, never seen yet (a take's
            # first frame), as the namings offered first tell (a spine is upright, or lies, however it is named).
            told = self._lying
            if told is None:
                told = lying_verdict(np.where(np.isfinite(known), known, _first_points(found)))
            chosen = _choose_namings(found, known, margins, upright=told is False)
            pose = known.copy()
            for naming in chosen:
                for j, xyz in naming.points.items():
                    pose[j] = xyz
            for naming in chosen:
                fitting = {j for j in naming.points if _fits_skeleton(pose, j)}
                traded = {j for j in naming.points if self._trade_with_twin(f, j, naming, pose, j in fitting)}
                named = fitting - traded
                for (c, j), blob in naming.labels.items():
                    if j in named:
                        assignment[f, c, j] = blob
                        fresh[f, j] = True
        _follow_in_views(frame_blobs, assignment[f], flags[f], colours, fresh[f],
                         self._last_view, self._view_velocity, self._view_age, gates)
        # This frame's joints in 3D, for the next prediction.
        points = _frame_points(cameras, assignment[f], normalized)
        seen = np.all(np.isfinite(points), axis=1)
        step = np.where(seen[:, None] & (age < 10**6)[:, None], (points - last) / (age + 1)[:, None], velocity)
        self._velocity = np.where(seen[:, None] & ~np.isnan(step), step, np.where(seen[:, None], 0.0, velocity))
        self._last = np.where(seen[:, None], points, last)
        self._age = np.where(seen, 0, age + 1)

    def _trade_with_twin(self, f: int, joint: int, naming: _Naming, pose: np.ndarray, fits: bool) -> bool:
        """Whether `joint`, named afresh by `naming` (`pose` holding its point and the frame's others), was
        given its colour's other joint's ball instead, and that one this ball: where the other is followed,
        the two may have traded balls (a sprinter's wrist followed onto the hip it swung past, the hip then
        found where the wrist is). They are named the other way round where both then fit the skeleton, and
        fit it by `TRADE_MARGIN` better than as they are (`joint` unknown where it `fits` not)."""
        twin = int(self._twin[joint])
        if twin < 0 or twin in naming.points or not np.isfinite(pose[twin]).all():
            return False
        kept = pose.copy()
        if not fits:
            kept[joint] = np.nan
        traded = pose.copy()
        traded[twin], traded[joint] = pose[joint], pose[twin]
        if not (_fits_skeleton(traded, joint) and _fits_skeleton(traded, twin)
                and skeleton_misfit(traded) + TRADE_MARGIN < skeleton_misfit(kept)):
            return False
        assignment, fresh = self._assignment[f], self._fresh[f]
        followed = assignment[:, twin].copy()
        assignment[:, twin] = -1
        for (c, j), blob in naming.labels.items():
            if j == joint:
                assignment[c, twin] = blob
        assignment[:, joint] = followed
        fresh[[joint, twin]] = True
        return True


def _follow_in_views(
    frame_blobs: Sequence[Blobs | None], assignment: np.ndarray, flags: np.ndarray,
    colours: Mapping[int, list[int]], named_afresh: np.ndarray, last_view: np.ndarray,
    view_velocity: np.ndarray, view_age: np.ndarray, gates: list[float],
) -> None:
    """Name, in each camera, the joints still unnamed there this frame by where that camera saw them
    last (a ball only one camera sees, near it or at the edge of the volume, has no 3D to follow);
    then update every camera's record of where it named each joint. Changes the arrays in place.

    assignment, flags : (C, 12) this frame's. named_afresh : (12,) joints just named from all views.
    last_view, view_velocity : (C, 12, 2) pixels; view_age : (C, 12) frames since last named there.
    """
    reach = np.minimum(view_age + 1, MAX_EXTRAPOLATION_FRAMES)[..., None]
    predicted_all = np.where((view_age <= MAX_VIEW_AGE)[..., None], last_view + view_velocity * reach, np.nan)
    open_all = (assignment < 0) & ~named_afresh & (flags == 0) & np.isfinite(predicted_all).all(axis=-1)
    for c in np.nonzero(open_all.any(axis=1))[0].tolist():
        b = frame_blobs[c]
        if b is None or not len(b):
            continue
        predicted = predicted_all[c]
        open_ = open_all[c].tolist()
        # The blobs no joint has here (naming one colour's joints leaves the others' blobs free).
        free = _unnamed_by_colour(b, assignment[c])
        for colour, joints in colours.items():
            if colour not in free:
                continue
            wanted = [j for j in joints if open_[j]]
            if not wanted:
                continue
            candidates = np.array(free[colour], int)
            # A joint of this colour named elsewhere in the image still competes for its blob.
            rivals = [j for j in joints if j not in wanted and assignment[c, j] >= 0]
            for j in rivals:
                predicted[j] = b.centres[assignment[c, j]]
            matched, _ = _match_predictions(b, np.concatenate([candidates, assignment[c, rivals]]).astype(int),
                                            wanted + rivals, predicted, gates[c])
            for j, blob in matched.items():
                if j in wanted:
                    assignment[c, j] = blob
    named = assignment >= 0
    seen = _view_pixels(assignment, [None if b is None else b.centres for b in frame_blobs])
    recent = (view_age <= MAX_VIEW_AGE)[..., None]
    moved = np.where(recent, (seen - last_view) / (view_age + 1)[..., None], 0.0)
    view_velocity[...] = np.where(named[..., None], moved, view_velocity)
    last_view[...] = np.where(named[..., None], seen, last_view)
    view_age[named] = 0
    view_age[~named] += 1


def _segments_touching(joints: tuple[int, int]) -> np.ndarray:
    """(S,) indices into `BONE_INDEX` of the rigid segments with an end at either of `joints`."""
    return np.nonzero(np.isin(BONE_INDEX, joints).any(axis=1))[0]


def _segment_lengths(points: np.ndarray, joints: tuple[int, int]) -> np.ndarray:
    """(S, F) lengths over frames (F, 12, 3) of the S rigid segments touching `joints`."""
    return segment_lengths(points, _segments_touching(joints)).T


def segment_rigidity(points: np.ndarray, joints: tuple[int, int]) -> float:
    """How much the rigid segments touching `joints` change length over frames (n, 12, 3): their summed
    relative spread (`_rigidity`); 0 for steady segments."""
    return _rigidity(_segment_lengths(points, joints))


def both_seen(points: np.ndarray, joints: tuple[int, int]) -> bool:
    """Whether both `joints` are triangulated in `SWAP_BOTH_SEEN` of frames (n, 12, 3)."""
    return bool(_seen_together(points, joints).mean() >= SWAP_BOTH_SEEN)


def _seen_together(points: np.ndarray, joints: tuple[int, int]) -> np.ndarray:
    """(n,) bool: the frames of `points` (n, 12, 3) in which both `joints` are triangulated."""
    return np.isfinite(points[:, list(joints)]).all(axis=(1, 2))


SPREAD_CAP = 0.3
"""A segment counts at most this relative spread in `_rigidity`: one that wanders wildly, a neighbour placed on
some other ball, would else outweigh all the others (a sprinter's elbow and hip named right, 0.03-0.05 each,
swapped in one camera for a hip whose other end was 425 mm off: 1.53 as named for that segment alone)."""


def _rigidity(lengths: np.ndarray) -> float:
    """Summed relative spread (`_relative_spreads`, each at most `SPREAD_CAP`) of segment lengths (S, F) over
    frames, NaN where unmeasured; a segment measured in fewer than 3 frames counts nothing."""
    return float(np.minimum(np.nan_to_num(_relative_spreads(lengths, 3)), SPREAD_CAP).sum())


def _relative_spreads(lengths: np.ndarray, min_frames: int) -> np.ndarray:
    """(S,) each segment's standard deviation over its median length, from lengths (S, F) over frames (NaN
    where unmeasured); NaN for a segment measured in fewer than `min_frames` frames."""
    finite = np.isfinite(lengths)
    count = finite.sum(axis=1)
    share = 1.0 / np.maximum(count, 1)
    mean = np.where(finite, lengths, 0.0).sum(axis=1) * share
    spread = np.sqrt((np.where(finite, lengths - mean[:, None], 0.0) ** 2).sum(axis=1) * share)
    median = nan_median(lengths, axis=1)
    return np.where(count >= min_frames, spread / np.maximum(np.nan_to_num(median), 1.0), np.nan)


def fresh_runs(fresh: np.ndarray, colour_joints: Mapping[int, Sequence[int]]) -> list[tuple[int, int, int, int]]:
    """(joint, other joint, first frame, stop frame) of each run of frames from one fresh naming of a
    colour's two joints to the next (the take's first frame starts one too); fresh : (F, 12) from
    `TrackedLabels`. Colours worn by other than two joints have none."""
    out = []
    for joints in colour_joints.values():
        if len(joints) != 2:
            continue
        j, k = joints
        starts = sorted({0, *np.nonzero(fresh[:, j] | fresh[:, k])[0].tolist()})
        out += [(j, k, start, stop) for start, stop in zip(starts, [*starts[1:], len(fresh)], strict=True)]
    return out


def renamings(points: np.ndarray, fresh: np.ndarray, colour_joints: Mapping[int, Sequence[int]]) -> np.ndarray:
    """(F, 12) bool: `fresh` without the frames where only one of a colour's two joints was named afresh while
    the other, triangulated in that frame and the one before, was followed. The followed ball keeps its name,
    so the fresh one, the colour's other ball, keeps its own too, named right or wrong as before: the colour's
    `fresh_runs` join there. points : (F, 12, 3) the tracker's triangulated joints, before any mending."""
    known = np.isfinite(points).all(axis=-1)
    out = fresh.copy()
    for joints in colour_joints.values():
        if len(joints) != 2:
            continue
        j, k = joints
        lone = fresh[1:, j] != fresh[1:, k]
        followed = np.where(fresh[1:, j], k, j)
        frames = np.arange(1, len(fresh))
        kept = lone & known[frames - 1, followed] & known[frames, followed]
        out[frames[kept], j] = out[frames[kept], k] = False
    return out


CARRY_FRAMES = 3
"""A ball is followed across a fresh naming from its last point in this many frames before it to its first in
this many after ..."""
CARRY_MM = 60.0
"""... where it lands within this of where its last two points before carry it (constant velocity) ..."""
CARRY_CLEAR_MM = 150.0
"""... and the colour's other ball is at least this far from both ends, so that the two cannot be mixed up ..."""
CARRY_MIXED_SHARE = 0.25
"""... and at most this share of the two joints' points in the runs on either side miss their views by more than
`HANDOVER_ERROR_PX`: where more do, the cameras named the two balls differently (a seated actor's wrist on the
knee of its colour, one camera naming each), and no swap of both names mends it."""
CARRY_HELD_FRAMES = 8
"""The later naming stands only where it held for a run of this many frames: not a tangle of balls passing,
named afresh frame by frame."""


def _ends(known: np.ndarray, n: int, m: int, before: range, after: range) -> tuple[int | None, int | None]:
    """The last frame of `before` where joint n is known and the first of `after` where m is (None where none);
    known : (F, 12) bool."""
    return (next((f for f in reversed(before) if known[f, n]), None),
            next((f for f in after if known[f, m]), None))


def _carried(points: np.ndarray, known: np.ndarray, n: int, m: int, joints: tuple[int, int], before: range,
             after: range) -> bool:
    """Whether the ball named n in its last frame of `before` is the one named m in its first of `after`, n and m
    being of a colour's two `joints` (points : (F, 12, 3), known : (F, 12) where they are finite; see `CARRY_MM`,
    `CARRY_CLEAR_MM`)."""
    f0, f1 = _ends(known, n, m, before, after)
    if f0 is None or f1 is None:
        return False
    velocity = points[f0, n] - points[f0 - 1, n] if f0 - 1 in before and known[f0 - 1, n] else 0.0
    if np.linalg.norm(points[f1, m] - (points[f0, n] + velocity * (f1 - f0))) > CARRY_MM:
        return False
    return all(not known[f, other] or np.linalg.norm(points[f, other] - points[f0, n]) >= CARRY_CLEAR_MM
               for f, other in ((f0, joints[joints[0] == n]), (f1, joints[joints[0] == m])))


def carried_lone_frames(
    points: np.ndarray, colour_joints: Mapping[int, Sequence[int]],
) -> list[tuple[int, int, int, int]]:
    """Single frames where a colour's joint is placed with no point of its own in the frame before or after, on the
    ball its twin goes on with in the next frame (or came from in the frame before), the twin unplaced there: a
    ball cannot change joints from one frame to the next, so the two were named the other way round in that frame
    (a sprinter's wrist named as the hip of its colour for one frame where the tracker named the colour afresh,
    453 mm from the hip). The twin's point beside it, carried one frame by its velocity where the frame beyond
    places it too, must land within `CARRY_MM`.

    points : (F, 12, 3) triangulated joints. Returns (joint, twin, frame, frame + 1) for each frame to swap.
    """
    frame_count = len(points)
    known = np.isfinite(points[..., 0])
    out = []
    for joints in colour_joints.values():
        if len(joints) != 2:
            continue
        for j, k in (joints, joints[::-1]):
            alone = known[:, j] & ~known[:, k]
            alone[1:] &= ~known[:-1, j]
            alone[:-1] &= ~known[1:, j]
            for f in np.flatnonzero(alone).tolist():
                for side in (1, -1):
                    beside, beyond = f + side, f + 2 * side
                    if not 0 <= beside < frame_count or not known[beside, k]:
                        continue
                    step = (points[beside, k] - points[beyond, k]
                            if 0 <= beyond < frame_count and known[beyond, k] else np.zeros(3))
                    if np.linalg.norm(points[f, j] - (points[beside, k] + step)) <= CARRY_MM:
                        out.append((j, k, f, f + 1))
                        break
    return out


CARRY_LEAP_MM = 300.0
"""A name that leaps this far across a fresh naming, its colour's other joint unseen on either side, was on the
other ball before it or after it: a colour has two (see `_leaps`)."""


def _leaps(points: np.ndarray, known: np.ndarray, n: int, m: int, before: range, after: range) -> bool:
    """Whether the name n leaps from its last point in `before` to its first in `after` (`CARRY_LEAP_MM`), its
    twin m unseen in both (points : (F, 12, 3), known : (F, 12) where they are finite)."""
    if known[list(before), m].any() or known[list(after), m].any():
        return False
    f0, f1 = _ends(known, n, n, before, after)
    if f0 is None or f1 is None or np.linalg.norm(points[f1, n] - points[f0, n]) <= CARRY_LEAP_MM:
        return False
    # Two views of two balls can meet by chance far from either: only a name leaping to where it fits the
    # skeleton, from a ball that fits it as the twin, tells.
    as_twin = points[f0].copy()
    as_twin[[n, m]] = as_twin[[m, n]]
    return _fits_skeleton(points[f1], n) and _fits_skeleton(as_twin, m)


def _followed_since(points: np.ndarray, n: int, start: int, stop: int) -> int:
    """The first frame, not before `start`, of the stretch up to `stop` over which the ball named n at its last
    point before `stop` was followed under that name: back to a leap (`CARRY_MM` from where its later points
    carry it back) or a gap of more than `CARRY_FRAMES` frames. points : (F, 12, 3)."""
    known = np.isfinite(points[start:stop, n, 0])
    seen = np.nonzero(known)[0] + start
    if not len(seen):
        return stop
    first, velocity = int(seen[-1]), np.zeros(3)
    for f in seen[::-1][1:].tolist():
        back = first - f
        if back > CARRY_FRAMES + 1 or np.linalg.norm(points[f, n] - (points[first, n] - velocity * back)) > CARRY_MM:
            break
        velocity = (points[first, n] - points[f, n]) / back
        first = f
    return first


def carried_over_runs(
    points: np.ndarray, errors: np.ndarray, fresh: np.ndarray, colour_joints: Mapping[int, Sequence[int]],
) -> tuple[list[tuple[int, int, int, int]], np.ndarray]:
    """Runs named the other way round from the runs after them, where one ball goes on from one to the next under
    the other name (`_carried`), or a name leaps from one ball to the other, its twin unseen (`_leaps`): a ball
    cannot change joints, so one of the two is named wrongly. Runs that balls go on across, under the same
    names or the other, make a chain; in a chain with a change of names, the last run's naming stands (the
    tracker named it afresh with more seen: a seated actor's elbow followed as the ankle of its colour until
    the ankle came into view, then the ankle found), back to where the ball carried across was taken up
    (`_followed_since`, the longer of two balls carried: a name may pass from one ball to the other within a
    run, as a hip's did onto the elbow swinging past it). The runs on either side of a change become one (with
    the runs of fewer than `CARRY_FRAMES` after it), judged whole by the mending after.

    points : (F, 12, 3) triangulated joints; errors : (F, 12) their RMS reprojection errors, pixels (see
    `CARRY_MIXED_SHARE`); fresh : (F, 12) from `TrackedLabels`.
    Returns (joint, twin, first frame, stop frame) of each run to swap, and `fresh` with each such chain joined.
    """
    fresh = fresh.copy()
    with np.errstate(invalid="ignore"):
        mixed = errors > HANDOVER_ERROR_PX
    known = np.isfinite(errors)
    located = np.isfinite(points[..., 0])
    out = []
    for joints in colour_joints.values():
        if len(joints) != 2:
            continue
        j, k = joints
        runs = [(start, stop) for _, _, start, stop in fresh_runs(fresh, {0: joints})]
        share_mixed = [mixed[start:stop, [j, k]].sum() / max(known[start:stop, [j, k]].sum(), 1)
                       for start, stop in runs]
        # Per boundary: (True where the names change across it, False where they go on, None where no ball
        # tells; the names the balls carried across had before it).
        changes: list[tuple[bool | None, list[int]]] = []
        for i, ((start, stop), (_, end)) in enumerate(zip(runs, runs[1:], strict=False)):
            before, after = range(max(start, stop - CARRY_FRAMES), stop), range(stop, min(end, stop + CARRY_FRAMES))
            across = [(n, m) for n, m in ((j, k), (k, j), (j, j), (k, k))
                      if _carried(points, located, n, m, (j, k), before, after)]
            leaps = [n for n, m in ((j, k), (k, j)) if _leaps(points, located, n, m, before, after)]
            if not across and leaps:
                across = [(leaps[0], k if leaps[0] == j else j)]
            if not across:
                changes.append((None, []))
            elif across[0][0] != across[0][1]:
                changes.append((True if max(share_mixed[i], share_mixed[i + 1]) <= CARRY_MIXED_SHARE else None,
                                [n for n, m in across if n != m]))
            else:
                changes.append((False, [n for n, m in across if n == m]))
        swapped = False  # run i+1 named the other way round from the last run of its chain
        held = 0  # the longest run of the chain from run i+1 on
        for i in range(len(runs) - 2, -1, -1):
            change, carried = changes[i]
            after = runs[i + 1][1] - runs[i + 1][0]
            held = after if i + 1 == len(changes) or changes[i + 1][0] is None else max(held, after)
            start, stop = runs[i]
            # Where the ball was taken up: wanted where the names change here or the run is swapped.
            since = (min(_followed_since(points, n, start, stop) for n in carried)
                     if carried and (change or swapped) else start)
            if change and (held < CARRY_HELD_FRAMES or stop - since < CARRY_FRAMES):
                change = None  # a tangle's naming, or a ball only just taken up: the handovers' to judge
                changes[i] = (None, carried)  # nor is a run before it held up to this one
            if change is None:
                swapped = False
                continue
            swapped ^= change
            if not swapped:
                since = start
            if since < stop and swapped:
                out.append((j, k, since, stop))
            if change:
                # Joined up to the first run after the change long enough to have been judged on its own.
                joined = i
                while (joined + 1 < len(changes) and changes[joined + 1][0] is False
                       and runs[joined + 1][1] - runs[joined + 1][0] < CARRY_FRAMES):
                    joined += 1
                fresh[[stop for _, stop in runs[i:joined + 1]], j] = False
                fresh[[stop for _, stop in runs[i:joined + 1]], k] = False
            if since > start:  # the run is named afresh where the ball was taken up, as it was before that
                fresh[since, [j, k]] = True
                swapped = False
    return out, fresh


SANDWICH_FRAMES = 8
"""A run this short between two runs its colour's joints were swapped in, in one camera, is swapped there too:
too short to show it was named wrongly, it most likely went on with the names before and after it."""


def sandwiched_runs(
    swapped: np.ndarray, fresh: np.ndarray, colour_joints: Mapping[int, Sequence[int]],
) -> list[tuple[int, int, int, int, int]]:
    """(joint, other joint, first frame, stop frame, camera) of each run (`fresh_runs`) of at most
    `SANDWICH_FRAMES` left as named in a camera between two frames swapped there.
    swapped : (C, F, 12) bool, the views the mending named the other way round from the tracker."""
    count_c, frame_count = swapped.shape[:2]
    return [(j, k, start, stop, c) for j, k, start, stop in fresh_runs(fresh, colour_joints)
            if start > 0 and stop < frame_count and stop - start <= SANDWICH_FRAMES
            for c in range(count_c) if swapped[c, start - 1, j] and swapped[c, stop, j]
            and not swapped[c, start:stop, j].any()]


LEAD_FRAMES = 30
"""A colour's first run, short (`SANDWICH_FRAMES`) before a run swapped in a camera, or of at most this many frames
once every view is named, is swapped there where a ball named in its last frames goes on ..."""
LEAD_CARRY_PX = 30.0
"""... within this many pixels per frame under its twin's name ..."""
LEAD_GAP_FRAMES = 3
"""... from a frame at most this many before the run after it (a view may miss the ball for a frame or two)."""
LEAD_LONE_SHARE = 0.5
"""Once every view is named, a first run is swapped so only in a camera whose views of the colour in it were mostly
(this share or more) their joint's only view: names no other camera bore out. Where other cameras named the joints
alike, the first run stands (over random rigs 1-160, three takes so mended came out worse, by up to 0.6 %)."""


def leading_runs(
    pixels: np.ndarray, swapped: np.ndarray | None, fresh: np.ndarray, colour_joints: Mapping[int, Sequence[int]],
) -> list[tuple[int, int, int, int, int]]:
    """(joint, other joint, 0, stop frame, camera) of each colour's first run (`fresh_runs`) whose ball goes on in a
    camera across the boundary under its twin's name (`LEAD_CARRY_PX`): a ball cannot change joints, and the run
    after was named with more seen, or mended.

    With `swapped` (C, F, 12), as in `sandwiched_runs`: first runs of at most `SANDWICH_FRAMES`, left as named in
    a camera where the run after was swapped. The take's first frames, too few to show it, were named as the run
    after them was before it was mended. With None, once every view is named: first runs of at most `LEAD_FRAMES`
    in a camera whose names in them no other camera bore out (`LEAD_LONE_SHARE`). The tracker, starting on an
    actor lying, may name the one ball of a colour a camera sees as the other joint until a second camera sees the
    pair (random rig 47: a shoulder's ball named as the knee for 12 frames, the knee 1082 mm off in the one frame
    two cameras named it so), and the views naming the twin there are named only last.
    pixels : (C, F, 12, 2) the views as mended so far."""
    count_c, frame_count = pixels.shape[:2]
    longest = SANDWICH_FRAMES if swapped is not None else LEAD_FRAMES
    out = []
    for j, k, start, stop in fresh_runs(fresh, colour_joints):
        if start > 0 or not 0 < stop < min(frame_count, longest + 1):
            continue
        for c in range(count_c):
            if swapped is not None:
                due = bool(swapped[c, stop, j] and not swapped[c, :stop, j].any())
            else:
                due = _lone_share(pixels, c, (j, k), stop) >= LEAD_LONE_SHARE
            if due and _goes_on_as_twin(pixels[c], j, k, stop):
                out.append((j, k, 0, stop, c))
    return out


def _lone_share(pixels: np.ndarray, camera: int, joints: tuple[int, int], stop: int) -> float:
    """The share of `camera`'s views (C, F, 12, 2) of `joints` before frame `stop` that are their joint's only view."""
    seen = np.isfinite(pixels[:, :stop][:, :, list(joints), 0])  # (C, n, 2)
    own = seen[camera]
    return float((own & (seen.sum(axis=0) == 1)).sum() / max(own.sum(), 1))


def _goes_on_as_twin(pixels: np.ndarray, j: int, k: int, stop: int) -> bool:
    """Whether, in one camera's views (F, 12, 2), the ball named j or k last before frame `stop` (within
    `LEAD_GAP_FRAMES`) is named the other at `stop`, nearer than either name goes on on its own ball."""
    named = np.nonzero(np.isfinite(pixels[:stop, [j, k], 0]).any(axis=1))[0]
    if not len(named) or stop - named[-1] > LEAD_GAP_FRAMES:
        return False
    last = int(named[-1])

    def gap(a: int, b: int) -> float:
        distance = float(np.linalg.norm(pixels[last, a] - pixels[stop, b]))
        return distance if np.isfinite(distance) else np.inf

    crossed, kept = min(gap(j, k), gap(k, j)), min(gap(j, j), gap(k, k))
    return crossed <= LEAD_CARRY_PX * (stop - last) and crossed < kept


HANDOVER_FRAMES = 30
"""A joint's ball followed as its twin's for at most this many frames, between two handovers ..."""
HANDOVER_MIN_FRAMES = 4
"""... and at least this many (two balls crossing can be named either way frame by frame: a tangle the other
checks sort out, which a shorter run mended whole would break, as it did a sprint's wrist and hip) ..."""
HANDOVER_ERROR_PX = 2.0
"""... the twin's views agreeing on its point within this throughout (RMS; where one camera alone names the
other ball, as a seated actor's did for 15 frames, the point its views make misses them, and the swap is that
camera's, not every camera's) ..."""
HANDOVER_MM = 150.0
"""... where the twin's track takes up within this distance where the joint's left off, and gives back so ..."""
HANDOVER_GAP_FRAMES = 1
"""... or, as the two pass, a frame after the joint's last sure point (this much further per frame between,
where its views named both balls at once; a sprinter's elbow past the hip), or with the joint's own track
taken up a frame before the twin's ends (there on the twin's ball)."""
HANDOVER_RETURN_FRAMES = 3
"""Where the twin's track ends with the joint not yet back, the joint may take up its ball again this many frames
later (within `HANDOVER_MM` a frame of where the twin left it), the twin seen apart meanwhile on its own ball: a
sprinter's elbow followed as the hip of its colour behind it, the hip found again two frames before the elbow."""


def run_and_swapped(points: np.ndarray, j: int, k: int, start: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
    """Frames start..stop of `points` (F, 12, 3), and a copy of them with joints j and k exchanged."""
    run = points[start:stop]
    swapped = run.copy()
    swapped[:, [j, k]] = swapped[:, [k, j]]
    return run, swapped


def _handover_end(points: np.ndarray, known: np.ndarray, sure: np.ndarray, j: int, k: int, start: int) -> int | None:
    """Where the twin k's track, taken up at `start`, gives the ball back to joint j (the first frame j has it again,
    see `handed_over_runs`), or None where it does not."""
    frame_count = len(points)
    stop = start
    while stop < frame_count and known[stop, k] and not sure[stop, j]:
        stop += 1
    if stop >= frame_count:
        return None
    if known[stop, k] and stop + 1 < frame_count and not known[stop + 1, k] and sure[stop + 1, j]:
        # j taken up a frame early, on the ball k still holds there: that frame is handed back too.
        near = np.linalg.norm(points[stop + 1, j] - points[stop, k]) <= HANDOVER_MM
        return stop + 1 if near else None
    if not sure[stop, j]:
        if known[stop, k]:
            return None
        # The twin lost, its own ball found again apart, the joint back a few frames on near where it let go.
        back = next((f for f in range(stop + 1, min(stop + 1 + HANDOVER_RETURN_FRAMES, frame_count)) if sure[f, j]),
                    None)
        if back is None or known[stop:back, j].any():
            return None
        again = np.flatnonzero(known[stop:back, k])
        if len(again) and np.linalg.norm(points[stop + again[0], k] - points[stop - 1, k]) <= HANDOVER_MM:
            return None  # the twin goes on with the ball: it held its own
        near = np.linalg.norm(points[back, j] - points[stop - 1, k]) <= HANDOVER_MM * (back - stop + 1)
        return stop if near else None
    return stop if np.linalg.norm(points[stop, j] - points[stop - 1, k]) <= HANDOVER_MM else None


def _held_for_good(points: np.ndarray, known: np.ndarray, j: int, k: int, start: int) -> int | None:
    """Where the twin k's track, taken up at `start` from joint j, which is never sure again, ends (the frame
    after its last point), when its segments fit j's (`lone_swap_gain`, against the actor's own lengths over
    the rest of the take); else None. A jogger's elbow past the hip in the take's last frames, followed as
    the hip to the end."""
    held = start + int(np.argmin(np.append(known[start:, k], False)))
    if held - start < HANDOVER_MIN_FRAMES:
        return None
    run, swapped = run_and_swapped(points, j, k, start, held)
    gain = lone_swap_gain(run, swapped, (j, k), functools.partial(lengths_outside, points, start, held))
    return held if gain is not None else None


def handed_over_runs(
    points: np.ndarray, errors: np.ndarray, colour_joints: Mapping[int, Sequence[int]],
) -> list[tuple[int, int, int, int]]:
    """Runs of frames start..stop where a colour's joint was lost as its twin took up its ball, and found again
    as the twin let go: one ball followed under the other's name as the two pass (a hopper's elbow swinging
    past the hip of its colour, the hip followed onto it). The joint's track ends at start - 1 within
    `HANDOVER_MM` of where the twin's begins at start, and the twin's ends at stop - 1 within that of where the
    joint's begins again at stop; the joint is unknown in between, the twin known throughout (a point of the
    joint whose views disagree counts as unknown; see `HANDOVER_GAP_FRAMES` for the frames the two may share).
    Where the joint is never seen again, the twin's track is handed back where its segments fit the joint's
    (`_held_for_good`).

    points : (F, 12, 3) triangulated joints, millimetres; errors : (F, 12) their RMS reprojection errors,
    pixels. Returns (joint, twin, start, stop) of each run to swap.
    """
    known = np.isfinite(points).all(axis=-1)
    with np.errstate(invalid="ignore"):
        sure = known & (errors <= HANDOVER_ERROR_PX)
    out = []
    for joints in colour_joints.values():
        if len(joints) != 2:
            continue
        for j, k in (joints, joints[::-1]):
            # The twin's tracks that begin as the joint's ends: frames where k appears and j is not sure.
            for start in (np.nonzero(known[1:, k] & ~known[:-1, k] & ~sure[1:, j])[0] + 1).tolist():
                last = next((e for e in range(start - 1, max(start - 2 - HANDOVER_GAP_FRAMES, -1), -1) if sure[e, j]),
                            None)  # the joint's last sure point
                if last is None or known[last + 1:start, k].any():
                    continue
                if np.linalg.norm(points[start, k] - points[last, j]) > HANDOVER_MM * (start - last):
                    continue
                stop = _handover_end(points, known, sure, j, k, start)
                if stop is None and not sure[start:, j].any():
                    stop = _held_for_good(points, known, j, k, start)
                if stop is None or stop - start > HANDOVER_FRAMES:
                    continue
                if stop - start < HANDOVER_MIN_FRAMES or np.nanmax(errors[start:stop, k]) > HANDOVER_ERROR_PX:
                    continue  # too short to tell from a tangle, or views of two balls, not one followed
                out.append((j, k, start, stop))
    return out


UPRIGHT_SPAN_MM = 1200.0
"""A frame whose triangulated balls span this much height or more shows the actor upright (standing, walking,
running): seated, kneeling or lying, an adult spans less."""
INVERTED_GAP_MM = 300.0
"""An arm joint and a leg joint sharing a colour whose standing heights differ by this much or more (a
shoulder and a hip or below, an elbow and a knee or an ankle, a wrist and a knee or an ankle; not an elbow
or a wrist and a hip) keep that order in height whenever the actor is upright ..."""
INVERTED_SHARE = 0.9
"""... so a run named the other way round in this share of its upright frames ..."""
INVERTED_MIN_FRAMES = 8
"""... of at least this many (both joints triangulated) is named the wrong way round."""
_ARM = ("SHO", "ELB", "WRI")


def _ordered_pairs(colour_joints: Mapping[int, Sequence[int]]) -> list[tuple[int, int]]:
    """(higher, lower) of each colour's arm joint and leg joint whose standing heights differ by
    `INVERTED_GAP_MM` or more."""
    out = []
    for joints in colour_joints.values():
        if len(joints) != 2:
            continue
        j, k = joints
        if (JOINTS[j][1:] in _ARM) == (JOINTS[k][1:] in _ARM):
            continue  # a raised arm or leg turns its own joints' order round
        if abs(upright_height_mm(JOINTS[j]) - upright_height_mm(JOINTS[k])) >= INVERTED_GAP_MM:
            out.append((j, k) if upright_height_mm(JOINTS[j]) > upright_height_mm(JOINTS[k]) else (k, j))
    return out


class _Heights:
    """What the joints' heights say of a take's namings while the actor is upright (`inverted_runs`).

    A frame counts as upright where its balls span `UPRIGHT_SPAN_MM`, unless every one of two or more of the
    colours' ordered pairs (`_ordered_pairs`) seen there stands the other way up: an actor upside down, unless
    over those frames the body fits a typical adult's proportions better with every such pair turned round
    (a seated actor named upside down from the first frame, every pair at once, then standing).
    """

    def __init__(self, points: np.ndarray, colour_joints: Mapping[int, Sequence[int]]) -> None:
        self.pairs = _ordered_pairs(colour_joints)
        high, low = np.array(self.pairs, int).reshape(-1, 2).T
        with np.errstate(invalid="ignore"):
            heights = points[..., 2]
            known = np.isfinite(heights)
            span = np.where(known, heights, -np.inf).max(axis=1) - np.where(known, heights, np.inf).min(axis=1)
            tall = span >= UPRIGHT_SPAN_MM
            self._seen = np.isfinite(heights[:, high]) & np.isfinite(heights[:, low])  # (F, P)
            self._inverted = self._seen & (heights[:, high] < heights[:, low])
        upside_down = (self._inverted.sum(axis=1) == self._seen.sum(axis=1)) & (self._seen.sum(axis=1) >= 2)
        upside_down &= tall
        if upside_down.any():
            # Or every pair named upside down: then the body fits a human's proportions better turned round.
            turned = points[upside_down].copy()
            turned[:, np.concatenate([high, low])] = turned[:, np.concatenate([low, high])]
            as_named, as_turned = _body_misfit(points[upside_down]), _body_misfit(turned)
            if as_named is not None and as_turned is not None and as_turned < as_named:
                upside_down[:] = False
        self._upright = tall & ~upside_down

    def inverted_share(self, j: int, k: int, start: int, stop: int) -> float | None:
        """The share of frames start..stop, upright with both joints seen, in which joints j and k stand the
        other way up; None where they are no ordered pair or fewer than `INVERTED_MIN_FRAMES` such frames."""
        pair = (j, k) if (j, k) in self.pairs else (k, j)
        if pair not in self.pairs:
            return None
        p = self.pairs.index(pair)
        frames = self._upright[start:stop] & self._seen[start:stop, p]
        if frames.sum() < INVERTED_MIN_FRAMES:
            return None
        return float(self._inverted[start:stop, p][frames].mean())

    def vouch_for(self, j: int, k: int, start: int, stop: int) -> bool:
        """Whether joints j and k stand the way up their names say in all but `1 - INVERTED_SHARE` of frames
        start..stop (as `inverted_share` counts them): the heights vouch for their names there."""
        share = self.inverted_share(j, k, start, stop)
        return share is not None and share <= 1 - INVERTED_SHARE


def _body_misfit(points: np.ndarray) -> float | None:
    """Mean squared log ratio of each segment's median length over frames (n, 12, 3) to a typical adult's,
    over the segments measured; None where none is."""
    lengths = nan_median(segment_lengths(points), axis=0)
    measured = np.isfinite(lengths)
    return float(np.mean(np.log(lengths[measured] / BONE_LENGTHS_MM[measured]) ** 2)) if measured.any() else None


def inverted_runs(
    points: np.ndarray, fresh: np.ndarray, colour_joints: Mapping[int, Sequence[int]],
) -> list[tuple[int, int, int, int]]:
    """Runs of frames where a colour's arm and leg joint were followed under each other's names, shown by
    their heights while the actor is upright (`_Heights`): a seated actor's elbow and ankle can be named
    either way round (the tracker names a lone ball by its height as if standing, and a seated wrist is at
    a standing knee's height), and followed so until the actor stands, the elbow then on the floor.

    points : (F, 12, 3) triangulated joints, millimetres, z up; fresh : (F, 12) from `TrackedLabels`.
    Returns (joint, other joint, first frame, stop frame) of each run (`fresh_runs`) to swap.
    """
    heights = _Heights(points, colour_joints)
    return [run for run in fresh_runs(fresh, colour_joints)
            if (share := heights.inverted_share(*run)) is not None and share >= INVERTED_SHARE]


PROPORTION_SHARE = 0.5
"""A take named with several colours the other way round at once fits a typical adult's proportions, swapped,
with at most this share of its misfit as named (`_mean_misfit`: every segment of every frame). Over the pairing
sweeps' 504 takes, as the mending starts: 0.26-0.50 where taken (every run it then swaps named wrongly wherever
both its joints are triangulated; a seated actor named from the first frame with the elbow for the hip of its
colour and the wrist for the other hip: 0.42), and the wrong sets at 0.50-0.74 are all mended by the finders
after it. Named right, as processing leaves them: 0.80 at the least, but for a pose held with the arms raised
that fits, upside down, better (0.23): its heights vouch for its names."""
PROPORTION_MIN_FRAMES = 8
"""... judged only on a take of at least this many frames."""


def _mean_misfit(points: np.ndarray, lengths: np.ndarray = BONE_LENGTHS_MM) -> float:
    """Mean squared log ratio of every measured segment of poses (..., 12, 3) to `lengths` (S,); inf where none."""
    length = segment_lengths(points)
    known = np.isfinite(length) & (length > 1.0) & np.isfinite(lengths)
    misses = np.log(length[known] / np.broadcast_to(lengths, length.shape)[known])
    return float(np.mean(misses**2)) if len(misses) else np.inf


def _proportioned_swaps(points: np.ndarray, pairs: list[tuple[int, int]]) -> tuple[int, ...]:
    """(P,) 1 for each of `pairs` (joint, other joint) to swap over the whole take `points` (F, 12, 3): the set
    of swaps whose segments come closest to a typical adult's (`_mean_misfit`), where that is `PROPORTION_SHARE`
    of the misfit as named or less; all 0 otherwise."""
    # A segment's squared log ratios depend only on whether each end's colour is swapped: summed, and counted,
    # over the take for each of the four, every set of swaps then costs twelve look-ups.
    colour_of = np.full(len(JOINTS), -1)
    twin = np.arange(len(JOINTS))
    for p, (j, k) in enumerate(pairs):
        colour_of[[j, k]] = p
        twin[[j, k]] = k, j
    sums = np.zeros((len(BONE_INDEX), 2, 2))
    counts = np.zeros((len(BONE_INDEX), 2, 2))
    for s, (a, b) in enumerate(BONE_INDEX.tolist()):
        for swap_a, swap_b in product((0, 1), repeat=2):
            length = np.linalg.norm(points[:, twin[a] if swap_a else a] - points[:, twin[b] if swap_b else b], axis=-1)
            known = np.isfinite(length) & (length > 1.0)
            sums[s, swap_a, swap_b] = np.sum(np.log(length[known] / BONE_LENGTHS_MM[s]) ** 2)
            counts[s, swap_a, swap_b] = known.sum()
    segments = np.arange(len(BONE_INDEX))

    def misfit(swaps: tuple[int, ...]) -> float:
        swapped = np.append(np.array(swaps, int), 0)[colour_of]  # (12,) 1 where the joint's colour is swapped
        ends_a, ends_b = swapped[BONE_INDEX[:, 0]], swapped[BONE_INDEX[:, 1]]
        count = counts[segments, ends_a, ends_b].sum()
        return float(sums[segments, ends_a, ends_b].sum() / count) if count else np.inf

    none = (0,) * len(pairs)
    best = min(product((0, 1), repeat=len(pairs)), key=misfit)
    return best if misfit(best) <= PROPORTION_SHARE * misfit(none) else none


def misproportioned_colours(
    points: np.ndarray, fresh: np.ndarray, colour_joints: Mapping[int, Sequence[int]],
) -> list[tuple[int, int, int, int]]:
    """Runs of frames where several colours' two joints were followed under each other's names at once: a seated
    actor named from the first frame with an elbow for the hip of its colour and a wrist for the other hip. Each
    such colour alone leaves the body as far from a human's as before (its segments run to joints themselves
    named wrongly), so the finders of one colour at a time miss it. Here every set of the colours swapped over
    the whole take is tried (`_proportioned_swaps`); of a set taken, the colours' runs (`fresh_runs`) are then
    named back one at a time (`_swaps_one_at_a_time`) where that fits the actor's own lengths (the take's, so
    swapped) better: a run the tracker named right keeps its names. A colour the heights vouch for (`_Heights`:
    an arm and a leg joint in their order while the actor is upright) keeps its names throughout.

    points : (F, 12, 3) triangulated joints, millimetres, z up; fresh : (F, 12) from `TrackedLabels`.
    Returns (joint, other joint, first frame, stop frame) of each run to swap.
    """
    frame_count = len(points)
    if frame_count < PROPORTION_MIN_FRAMES:
        return []
    heights = _Heights(points, colour_joints)
    pairs = [(int(j), int(k)) for j, k in (joints for joints in colour_joints.values() if len(joints) == 2)
             if not heights.vouch_for(j, k, 0, frame_count)]
    if not pairs:
        return []
    chosen = [pair for pair, swap in zip(pairs, _proportioned_swaps(points, pairs), strict=True) if swap]
    if not chosen:
        return []
    swapped = points.copy()
    for j, k in chosen:
        swapped[:, [j, k]] = swapped[:, [k, j]]
    lengths = nan_median(segment_lengths(swapped), axis=0)

    def named_back_gain(current: np.ndarray, j: int, k: int, start: int, stop: int) -> float | None:
        run, named_back = run_and_swapped(current, j, k, start, stop)
        gain = _mean_misfit(run, lengths) - _mean_misfit(named_back, lengths)
        return gain if gain > 0 else None

    # One run named back can make another's names fit (two colours named right again from a fresh naming on).
    runs = [run for run in fresh_runs(fresh, colour_joints) if run[:2] in chosen]
    named_back = Counter(_swaps_one_at_a_time(swapped, runs, named_back_gain))
    return [run for run in runs if named_back[run] % 2 == 0]


BEGINNING_FRAMES = 150
"""The first frames of a take (five seconds at 30 frames/s) whose stretches from the first frame
`misproportioned_beginnings` judges: where the tracker started with nothing to follow ..."""
BEGINNING_MIN_FRAMES = 15
"""... each stretch at least this long (half a second): over random rigs 1-320, stretches of 9-11 frames found
swaps by chance in the first runs of seven takes named right (a take 100 -> 99.35 %, another's recall 98.2 ->
94.6 %)."""


def misproportioned_beginnings(
    points: np.ndarray, fresh: np.ndarray, colour_joints: Mapping[int, Sequence[int]],
) -> list[tuple[int, int, int, int]]:
    """Runs from a take's beginning where several colours' two joints were named the other way round at once until
    the tracker named them right again: an actor lying from the first frame, each colour an arm and a leg joint,
    named upside down (random rig 299). `misproportioned_colours` turns round the colours named so throughout;
    a colour named right again midway there fits as well either way over the whole take, and alone, in the frames
    before, it fits no better swapped, its segments running to another such colour's wrong joint (a wrist at the
    ankle's ball 1.3 m off, the elbow at the hip's). Here the take's stretches from its first frame to each fresh
    naming within `BEGINNING_FRAMES` (and `BEGINNING_MIN_FRAMES` on) are judged as whole takes are
    (`_proportioned_swaps`); the longest that swaps a colour decides, and its runs within that stretch are swapped
    where each then fits the actor's own lengths over the rest of the take better (`lengths_outside`). A colour
    the heights vouch for (`_Heights`) keeps its names.

    points : (F, 12, 3) triangulated joints, millimetres, z up; fresh : (F, 12) from `TrackedLabels`.
    Returns (joint, other joint, first frame, stop frame) of each run to swap.
    """
    frame_count = len(points)
    pairs = [(int(j), int(k)) for j, k in (joints for joints in colour_joints.values() if len(joints) == 2)]
    runs = fresh_runs(fresh, colour_joints)
    last = min(BEGINNING_FRAMES, frame_count - 1)
    ends = sorted({stop for *_, stop in runs if BEGINNING_MIN_FRAMES <= stop <= last})
    reach: dict[tuple[int, int], int] = {}  # each colour's longest stretch from the first frame that swaps it
    for end in ends:
        for pair, swap in zip(pairs, _proportioned_swaps(points[:end], pairs), strict=True):
            if swap:
                reach[pair] = end
    heights = _Heights(points, colour_joints)
    chosen = [run for run in runs if run[:2] in reach and run[3] <= reach[run[:2]] and not heights.vouch_for(*run)]
    swapped = points.copy()
    for j, k, start, stop in chosen:
        swapped[start:stop, [j, k]] = swapped[start:stop, [k, j]]

    def fits_better(run: Run) -> bool:
        j, k, start, stop = run
        own = lengths_outside(swapped, start, stop)
        named_back = run_and_swapped(swapped, j, k, start, stop)[1]
        return _mean_misfit(swapped[start:stop], own) < _mean_misfit(named_back, own)

    return [run for run in chosen if fits_better(run)]


def swapped_runs(
    points: np.ndarray, fresh: np.ndarray, colour_joints: Mapping[int, Sequence[int]], min_frames: int = 3,
) -> list[tuple[int, int, int, int]]:
    """Runs of frames where a colour's two joints were followed under each other's names.

    A one-frame naming can be fooled where two joints of a colour stand where
    the other could (a jogger's wrist beside the hip); over the run that
    follows, the swap shows: the segments' lengths wander instead of staying
    put. Runs start where a joint of the colour was named afresh. One colour's
    swap also unsettles the segments it shares with others, so the swaps are
    taken one at a time, the steadiest gain first, each judged on the joints
    as the swaps before it left them.

    points : (F, 12, 3) triangulated joints; fresh : (F, 12) from `TrackedLabels`.
    Returns (joint, other joint, first frame, stop frame) for each run that
    fits a body far better swapped, in the order they were found.
    """
    heights = _Heights(points, colour_joints)  # which names are which changes nothing of what is upright
    # A run the heights vouch for, upright, keeps its names however steady the swap would look.
    runs = [run for run in fresh_runs(fresh, colour_joints) if run[3] - run[2] >= min_frames
            and not heights.vouch_for(*run)]
    return _swaps_one_at_a_time(points, runs, _swap_gain)


Run = tuple[int, int, int, int]
"""(joint, other joint, first frame, stop frame)."""


NATURAL_SPREAD: dict[str, float] = {
    "SHOSHO": 0.10, "HIPHIP": 0.04, "SHOELB": 0.05, "ELBWRI": 0.04, "SHOHIP": 0.07, "HIPKNE": 0.15, "KNEANK": 0.04,
}
"""How much each kind of segment (its two joints' kinds) may change length over a take named right, as relative
spread (standard deviation over median): the balls ride on skin, and a hip ball slides over the pelvis as the
thigh bends, while an elbow's and a wrist's keep the forearm's length. Over the pairing sweeps' takes of the
seven real recordings kept with the tests, the largest, rounded up: a seated actor's thigh 0.136, a jogger's
shoulders 0.090, a trunk side 0.062, an upper arm 0.042, a shin 0.023 (the recordings hold the forearms and the
pelvis exactly); and never under 0.04, the scatter the triangulation alone gives a segment of a pose held still
with its balls half hidden by the body (a forearm 0.034: at 0.02, four such takes were named wrongly)."""
_NATURAL_SPREADS = np.array([NATURAL_SPREAD[a[1:] + b[1:]] for a, b in BONES])
STEADY_MIN_FRAMES = 8
"""A segment is judged by its steadiness over a run only where measured in at least this many frames."""
STEADY_VOTE = 0.5
"""A run is swapped where, summed over its segments, the log of how much steadier each comes named the other way
round (each spread taken as at least its `NATURAL_SPREAD`, so that only a segment wandering more than it may
counts) reaches this ..."""
STEADY_WORST = 0.2
"""... and no segment comes out less steady by more than this (log ratio). Over the pairing sweeps' takes (seeds
1-12 of every motion, all 64 sit-to-stands, after the other rules), runs named wrongly reach 0.63-1.74 (a seated
actor's elbow followed as the hip beside it, its forearm wandering 30 mm); runs named right at most 0.47, and
then with a segment 0.44 less steady swapped; two named right reach 0.69 and 1.03 with a segment 0.31 and 0.38
less steady, a neighbour itself named wrongly."""


def steadier_runs(
    points: np.ndarray, fresh: np.ndarray, colour_joints: Mapping[int, Sequence[int]],
) -> list[tuple[int, int, int, int]]:
    """Runs of frames where a colour's two joints were followed under each other's names, shown by a segment a
    body keeps rigid that wanders as named and holds still swapped, none of the others much the worse.

    `swapped_runs` sums the segments' spreads, and a thigh whose hip ball slides as the actor sits wanders as
    much either way round, drowning a forearm that wanders 30 mm as named; here each segment counts only by
    how much more than its `NATURAL_SPREAD` it wanders (`STEADY_VOTE`, `STEADY_WORST`). The swaps are taken
    one at a time, the largest gain first, each judged on the joints as the ones before left them.

    points : (F, 12, 3) triangulated joints, millimetres; fresh : (F, 12) from `TrackedLabels`.
    Returns (joint, other joint, first frame, stop frame) of each run to swap, in the order found.
    """
    runs = [run for run in fresh_runs(fresh, colour_joints) if run[3] - run[2] >= STEADY_MIN_FRAMES]
    return _swaps_one_at_a_time(points, runs, _steadier_gain)


@functools.cache
def _telling_segments(j: int, k: int) -> np.ndarray:
    """(S,) indices into `BONE_INDEX` of the segments whose lengths swapping joints j and k changes: those with
    one end at j or k, but not from a joint beside both (its segments to j and to k only trade lengths)."""
    others = {joint: {int(a + b - joint) for a, b in BONE_INDEX if joint in (a, b)} for joint in (j, k)}
    shared = others[j] & others[k]
    return np.array([s for s, (a, b) in enumerate(BONE_INDEX.tolist())
                     if (a in (j, k)) != (b in (j, k)) and (b if a in (j, k) else a) not in shared], int)


def _steadier_gain(points: np.ndarray, j: int, k: int, start: int, stop: int) -> float | None:
    """The summed log ratio of how much steadier swapping joints j and k over frames start..stop of `points`
    (F, 12, 3) makes their segments, each spread taken as at least its `NATURAL_SPREAD`, where it is enough to
    swap (`STEADY_VOTE`, `STEADY_WORST`); else None."""
    segments = _telling_segments(j, k)
    if not len(segments):
        return None
    run, swapped = run_and_swapped(points, j, k, start, stop)
    named, other = (_relative_spreads(segment_lengths(x, segments).T, STEADY_MIN_FRAMES) for x in (run, swapped))
    measured = np.isfinite(named) & np.isfinite(other)
    if not measured.any():
        return None
    natural = _NATURAL_SPREADS[segments[measured]]
    votes = np.log(np.maximum(named[measured], natural) / np.maximum(other[measured], natural))
    return float(votes.sum()) if votes.sum() >= STEADY_VOTE and votes.min() >= -STEADY_WORST else None


def _swaps_one_at_a_time(points: np.ndarray, runs: list[Run], gain: Callable[..., object | None]) -> list[Run]:
    """The runs to swap, taken one at a time: the largest `gain(points, j, k, start, stop)` first (None where
    not due; gains compare as numbers or tuples of them), each judged on a copy of `points` (F, 12, 3) with
    the swaps before it made. A run swapped is judged again after the later swaps, and swapped back once where
    they leave it due again: a run swapped while a neighbour was named wrongly, judged against it, goes back
    once the neighbour is mended (a seated wrist and the hip of its colour, the other hip named as the elbow
    beside it). In the order taken, a run swapped back listed twice."""
    points = points.copy()
    out: list[Run] = []
    times = Counter[Run]()
    while True:
        gains = [(value, run) for run in runs if times[run] < 2 and (value := gain(points, *run)) is not None
                 and not _swap_out_of_reach(points, *run)]
        if not gains:
            return out
        _, run = max(gains)
        j, k, start, stop = run
        points[start:stop, [j, k]] = points[start:stop, [k, j]]
        out.append(run)
        times[run] += 1


OUT_OF_REACH_SHARE = 0.2
"""A run is not swapped where that puts its joints out of another joint's reach (`REACH_SLACK`) in this share
more of its frames than as named: no body could take such poses, however steady or human they look otherwise."""


OVERLONG_SEGMENT = 1.8
"""A segment this many times a typical adult's (`skeleton.BONE_LENGTHS_MM`) is no body's either: over the truth of
the random rigs' takes the longest reach 1.44 times (an upper arm, to the shoulder's ball on the acromion)."""
_SEGMENT_LIMITS = OVERLONG_SEGMENT * BONE_LENGTHS_MM


def out_of_reach(points: np.ndarray, joints: Sequence[int]) -> np.ndarray:
    """(n,) bool: frames of poses (n, 12, 3) mm where one of `joints` lies beyond another joint's reach
    (`REACH_SLACK` times `skeleton.REACH_MM`)."""
    pairs = np.isin(_REACH_PAIRS, joints).any(axis=1)
    with np.errstate(invalid="ignore"):
        return (joint_distances(points, _REACH_PAIRS[pairs]) > _REACH_LIMITS[pairs]).any(axis=1)


def _overlong_share(points: np.ndarray, joints: Sequence[int]) -> float:
    """The largest share, over the segments of `joints` that poses (n, 12, 3) mm measure in two frames or more, of
    those frames where the segment is `OVERLONG_SEGMENT` times too long (0 where none): each segment judged on the
    frames that measure it, as a run's other joints may be seen in a few of its frames only (a shoulder's ball
    named as the knee of its colour, a shin of 1275 mm in both frames of 13 that saw the ankle: random rig 296)."""
    segments = np.isin(BONE_INDEX, joints).any(axis=1)
    lengths = joint_distances(points, BONE_INDEX[segments])  # (n, S)
    measured = np.isfinite(lengths).sum(axis=0)
    with np.errstate(invalid="ignore"):
        overlong = (lengths > _SEGMENT_LIMITS[segments]).sum(axis=0)
    shares = overlong[measured >= 2] / measured[measured >= 2]
    return float(shares.max()) if len(shares) else 0.0


def _swap_out_of_reach(points: np.ndarray, j: int, k: int, start: int, stop: int) -> bool:
    """Whether swapping joints j and k over frames start..stop of `points` (F, 12, 3) puts them out of reach
    in `OUT_OF_REACH_SHARE` more of the run's frames than as named."""
    run, swapped = run_and_swapped(points, j, k, start, stop)
    return bool(out_of_reach(swapped, (j, k)).mean() - out_of_reach(run, (j, k)).mean() >= OUT_OF_REACH_SHARE)


def _swap_gain(points: np.ndarray, j: int, k: int, start: int, stop: int) -> float | None:
    """How much steadier (summed relative spread) swapping joints j and k over frames start..stop makes
    their segments, where it is enough to swap (`SWAP_GAIN`, `SWAP_MIN_GAIN`, `SWAP_BOTH_SEEN`,
    `SWAP_BOTH_MIN_FRAMES`) and makes no segment far too long in more of the frames that measure it
    (`_overlong_share`, by `OUT_OF_REACH_SHARE`); else None."""
    run, swapped = run_and_swapped(points, j, k, start, stop)
    if _overlong_share(swapped, (j, k)) - _overlong_share(run, (j, k)) >= OUT_OF_REACH_SHARE:
        return None  # steadier or not, no body has such a segment
    if not both_seen(run, (j, k)):
        lone = lone_swap_gain(run, swapped, (j, k), lambda: lengths_outside(points, start, stop))
        if lone is not None:
            return lone
        # Over the frames that see both, the segments measured are the same either way round.
        both = _seen_together(run, (j, k))
        if both.sum() < SWAP_BOTH_MIN_FRAMES:
            return None
        run, swapped = run[both], swapped[both]
    keep, swap = segment_rigidity(run, (j, k)), segment_rigidity(swapped, (j, k))
    return keep - swap if swap < SWAP_GAIN * keep and keep - swap > SWAP_MIN_GAIN else None


LONE_SEEN = 0.8
"""A run's joint is followed alone when it is triangulated in this share of the run's frames and its colour's
other joint in at most the rest: then its segments' lengths, not their steadiness, tell which joint it is."""
LONE_SWAP_GAIN = 0.04
"""... and it is named as the other joint where that brings its segments' median lengths this much nearer a
human's (mean squared log ratio per segment measured) ... Over the pairing sweep's takes, runs named right
gain at most 0.013 named the other way; runs named wrongly gain 0.059-0.087 (a seated actor's wrist in the
lap followed as the hip beside it)."""
LONE_SWAP_FIT = 0.12
"""... and to within this of a human's. A real segment misses a typical adult's by about 0.01-0.04, but an
actor of other proportions more: the sit-to-stand actor's shoulder named right misses by 0.08-0.10 (a long
upper arm), and at 0.05 a shoulder followed as the hip of its colour for a whole take (0.32 named the hip)
was kept. No run named right over the pairing sweeps gains 0.04, whatever this bound."""
LONE_OWN_FIT = 0.01
"""Where the seen ball has no segment measured under its name, it is named as the other joint where that
brings its segments to within this of the actor's own lengths, measured over the rest of the take (a seated
actor's shoulder ball followed as the hip of its colour, no hip neighbour seen: 0.0000 named as the
shoulder, against at least 0.37 for every such run over the pairing sweeps named right)."""


LONE_OWN_MISS = 0.14
"""Where the other joint has no segment measured, the seen ball is named as it where two or more segments are
measured under the ball's name and even the nearest misses the actor's own length by this (|log ratio|,
about 15 %): the skeleton refuses the name (a seated actor's wrist followed as the hip beside it for 51
frames: 0.17, its other segments further off; every run over the pairing sweeps named right: at most 0.10)."""


LONE_OWN_MIN_FRAMES = 5
"""Where a human's proportions cannot tell (an actor of other build), a run of at least this many frames (at 8, a
falling actor's wrist followed as the ankle of its colour for 6 frames, and an elbow two cameras named as the hip
of its colour for 7, kept those names; the pairing sweeps' takes are named the same at 5) ..."""
LONE_OWN_GAIN = 0.08
"""... is named the other way round where that brings the seen ball's segments this much nearer the actor's own
lengths (measured over the rest of the take), and to within `LONE_OWN_FIT` of them. Over the pairing sweeps,
no such run named right gains more than 0.036; runs named wrongly gain up to 0.36 (a seated actor's shoulder
followed as the hip of its colour for 44 frames: 0.097)."""
LONE_OWN_RATIO = 5.0
"""... or, gaining less, where it brings them this many times nearer (mean squared log ratio) ..."""
LONE_OWN_MIN_GAIN = 0.005
"""... and by at least this. A seated actor's elbow followed as the hip beside it, the hip hidden, fits the
actor's own lengths to 0.00003 named as the elbow against 0.037 as the hip (the shoulder as far from either
ball, so only the thigh tells); over the pairing sweeps, the runs named right that fit their own lengths less
well the other way come no nearer than 1.6 times (a seated elbow, named right, 0.027 against 0.017), or, 5.9
times nearer, to within 0.12 only (a seated elbow named right, 0.71 as the hip of its colour)."""


def lengths_outside(points: np.ndarray, start: int, stop: int) -> np.ndarray:
    """(12,) each segment's median length over frames (F, 12, 3) before `start` and from `stop` on, NaN where
    never measured there."""
    return nan_median(np.concatenate([segment_lengths(points[:start]), segment_lengths(points[stop:])]), axis=0)


def lone_swap_gain(
    run: np.ndarray, swapped: np.ndarray, joints: tuple[int, int], own_lengths: Callable[[], np.ndarray],
) -> float | None:
    """For frames (n, 12, 3) where one of `joints` is seen and the other hardly ever (`LONE_SEEN`), how much
    nearer a human's the seen ball's segments come named as the other joint (`swapped`: the same frames with
    the two joints' points exchanged); None where not enough. own_lengths() : (12,) the actor's segment
    lengths over the rest of the take (NaN where never measured), which judge a ball with no segment
    measured under one of the two names (`LONE_OWN_FIT`, `LONE_OWN_MISS`); asked for only then."""
    known = np.isfinite(run[:, list(joints)]).all(axis=2)  # (n, 2)
    either = np.flatnonzero(known.any(axis=1))
    if not len(either):
        return None
    # Judged from the first frame that sees either to the last: a run's frames after its ball was last seen
    # (left, its name unused, until the colour is named afresh) tell nothing of which joint that ball was.
    seen_span = slice(either[0], either[-1] + 1)
    run, swapped, seen = run[seen_span], swapped[seen_span], known[seen_span].mean(axis=0)
    if not (seen.max() >= LONE_SEEN and seen.min() <= 1 - LONE_SEEN):
        return None
    keep, swap = _length_misfit(run, joints), _length_misfit(swapped, joints)
    if keep is None:
        own = _length_misfit(swapped, joints, own_lengths())
        return LONE_OWN_FIT - own if own is not None and own <= LONE_OWN_FIT else None
    if swap is None:
        misses = _segment_misses(run, joints, own_lengths())
        nearest = float(misses.min()) if len(misses) >= 2 else 0.0
        return nearest - LONE_OWN_MISS if nearest >= LONE_OWN_MISS else None
    if keep - swap >= LONE_SWAP_GAIN and swap <= LONE_SWAP_FIT:
        return None if _own_lengths_deny(run, swapped, joints, own_lengths()) else keep - swap
    if len(run) < LONE_OWN_MIN_FRAMES:
        return None
    lengths = own_lengths()
    keep_own, swap_own = _length_misfit(run, joints, lengths), _length_misfit(swapped, joints, lengths)
    if keep_own is None or swap_own is None:
        return None
    gain = keep_own - swap_own
    nearer = gain >= LONE_OWN_GAIN or (keep_own >= LONE_OWN_RATIO * swap_own and gain >= LONE_OWN_MIN_GAIN)
    return gain if swap_own <= LONE_OWN_FIT and nearer else None


LONE_OWN_DENY = 0.04
"""A run a human's proportions would have named as the other joint keeps its name where the actor's own lengths
(the rest of the take) fit it this much better as named ..."""
LONE_OWN_DENY_RATIO = 3.0
"""... and this many times better: an actor whose trunk side is short beside a typical adult's (a seated actor's hip
ball 352 mm from the shoulder, a human's 500) has hips a human's proportions would take for elbows, which the
actor's own forearm, 242 mm elsewhere in the take, denies: 0.015 as named against 0.067 swapped."""


def _own_lengths_deny(run: np.ndarray, swapped: np.ndarray, joints: tuple[int, int], lengths: np.ndarray) -> bool:
    """Whether the actor's own segment `lengths` (12,) fit frames `run` as named clearly better than `swapped`
    (`LONE_OWN_DENY`, `LONE_OWN_DENY_RATIO`)."""
    keep, swap = _length_misfit(run, joints, lengths), _length_misfit(swapped, joints, lengths)
    return keep is not None and swap is not None and swap - keep >= LONE_OWN_DENY and swap >= LONE_OWN_DENY_RATIO * keep


def _segment_misses(run: np.ndarray, joints: tuple[int, int], lengths: np.ndarray = BONE_LENGTHS_MM) -> np.ndarray:
    """(M,) |log ratio| of the median length to its length in `lengths` (12,) (a human's by default; NaN: none
    to judge by) of each of the M segments touching `joints` measured in at least half of frames `run`
    (n, 12, 3)."""
    touching = _segments_touching(joints)
    touching = touching[np.isfinite(lengths[touching])]
    lengths_run = segment_lengths(run, touching)  # (n, S)
    measured = np.isfinite(lengths_run).mean(axis=0) >= 0.5
    if not measured.any():
        return np.empty(0)
    return np.abs(np.log(nan_median(lengths_run[:, measured], axis=0) / lengths[touching[measured]]))


def _length_misfit(run: np.ndarray, joints: tuple[int, int], lengths: np.ndarray = BONE_LENGTHS_MM) -> float | None:
    """The mean square of `_segment_misses` (the segments touching `joints` in frames `run` against `lengths`);
    None where none is measured."""
    misses = _segment_misses(run, joints, lengths)
    return float(np.mean(misses**2)) if len(misses) else None


TRUNK = tuple(JOINTS.index(name) for name in ("LSHO", "RSHO", "LHIP", "RHIP"))
"""The trunk's four joints, whose shape is a human's in every pose, upright or not."""
TWIST_MIN_COS = 0.5
"""A human's shoulder line (left to right) and hip line stay within 60 degrees of parallel however the trunk
twists (at most 38 over the real takes kept with the tests) ..."""
TILT_MAX_COS = 0.5
"""... and each stays within 30 degrees of square to the spine (the hips' middle to the shoulders'), however
the trunk bends sideways (at most 13 over those takes)."""
TWISTED_SHARE = 0.2
"""A run whose trunk is a human's in at most this share of its frames (all four trunk joints triangulated) ..."""
UNTWISTED_SHARE = 0.8
"""... and in at least this share with the run's two joints swapped ..."""
TWIST_MIN_FRAMES = 5
"""... over at least this many frames ..."""
UNTWISTED_LENGTH_FIT = 0.25
"""... is swapped, unless that takes the swapped joints' segments this far from a human's (`_length_misfit`):
a trunk can come out square by chance with a shoulder swapped for a hip where the other hip is also named
wrongly, but the shoulder's segments then miss a human's by 0.45 (runs named wrongly, swapped back: at most
0.11 over the pairing sweeps)."""


def _unit(vectors: np.ndarray) -> np.ndarray:
    """Vectors (..., 3) scaled to length 1 (NaN where unknown or zero)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return vectors / np.linalg.norm(vectors, axis=-1, keepdims=True)


def human_trunk(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Whether each frame's trunk has a human's shape: shoulder and hip lines near parallel
    (`TWIST_MIN_COS`) and each near square to the spine (`TILT_MAX_COS`), whatever the pose.

    points : (F, 12, 3) joints, NaN where unknown. Returns (F,) bool human, (F,) bool all four trunk
    joints known (a frame with one unknown is not human).
    """
    left_shoulder, right_shoulder, left_hip, right_hip = (points[:, j] for j in TRUNK)
    shoulders, hips = _unit(right_shoulder - left_shoulder), _unit(right_hip - left_hip)
    spine = _unit(left_shoulder + right_shoulder - left_hip - right_hip)
    with np.errstate(invalid="ignore"):
        human = ((np.sum(shoulders * hips, axis=-1) >= TWIST_MIN_COS)
                 & (np.abs(np.sum(hips * spine, axis=-1)) <= TILT_MAX_COS)
                 & (np.abs(np.sum(shoulders * spine, axis=-1)) <= TILT_MAX_COS))
    return human, np.isfinite(points[:, list(TRUNK)]).all(axis=(1, 2))


def twisted_runs(
    points: np.ndarray, fresh: np.ndarray, colour_joints: Mapping[int, Sequence[int]],
) -> list[tuple[int, int, int, int]]:
    """Runs of frames where a colour's two joints, one of them on the trunk, were followed under each other's
    names, shown by a trunk no human could have (`human_trunk`) that swapping them makes a human's: a seated
    actor's wrist in the lap followed as the hip beside it twists the hip line to the forearm's. Unlike
    heights, this holds lying, falling or upside down; unlike segment lengths, whatever the actor's build.

    A colour worn on a left and a right joint of one kind is left alone: the trunk tells that one of two
    such colours is swapped, not which. The swaps are taken one at a time, the largest gain first (the
    swapped segments' fit to a human's breaking ties), each judged on the joints as the ones before left them.

    points : (F, 12, 3) triangulated joints, millimetres; fresh : (F, 12) from `TrackedLabels`.
    Returns (joint, other joint, first frame, stop frame) of each run to swap, in the order found.
    """
    runs = [(j, k, start, stop) for j, k, start, stop in fresh_runs(fresh, colour_joints)
            if (j in TRUNK or k in TRUNK) and JOINTS[j][1:] != JOINTS[k][1:] and stop - start >= TWIST_MIN_FRAMES]
    return _swaps_one_at_a_time(points, runs, _untwist_gain)


def _untwist_gain(points: np.ndarray, j: int, k: int, start: int, stop: int) -> tuple[float, float] | None:
    """(gain in share of human trunks, minus the swapped segments' length misfit) of swapping joints j and k
    over frames start..stop of `points` (F, 12, 3), where the swap is due (`TWISTED_SHARE`,
    `UNTWISTED_SHARE`, `TWIST_MIN_FRAMES`, `UNTWISTED_LENGTH_FIT`); else None."""
    run, swapped = run_and_swapped(points, j, k, start, stop)
    human, known = human_trunk(run)
    human_swapped, known_swapped = human_trunk(swapped)
    both = known & known_swapped
    if both.sum() < TWIST_MIN_FRAMES:
        return None
    keep, swap = human[both].mean(), human_swapped[both].mean()
    if keep > TWISTED_SHARE or swap < UNTWISTED_SHARE:
        return None
    misfit = _length_misfit(swapped, (j, k))
    if misfit is None or misfit > UNTWISTED_LENGTH_FIT:
        return None
    return float(swap - keep), -misfit
