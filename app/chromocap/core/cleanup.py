"""Clean trajectories: uncertain points steadied by their path, short gaps filled, optional zero-phase
smoothing, bone-length checks.

Every value keeps a status so a user can always tell a measured joint from a
filled or smoothed one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chromocap.core.medians import nan_median
from chromocap.core.skeleton import BONES, JOINT_INDEX

MEASURED = 1
FILLED = 2
SMOOTHED = 4

BONE_JUMP = 0.15
"""A segment whose length differs from its median over the take by more than this share is suspect."""


@dataclass(frozen=True)
class CleanupSettings:
    """max_gap : longest run of missing frames to fill (0 = no filling).
    smooth_hz : low-pass cut-off in Hz (0 = no smoothing).
    steady : whether points their views pin down poorly are steadied by their path (`steady`)."""

    max_gap: int = 10
    smooth_hz: float = 0.0
    steady: bool = True


@dataclass(frozen=True)
class CleanTrack:
    """joints : (F, 12, 3) millimetres after cleaning, NaN where still missing.
    status : (F, 12) uint8 bits MEASURED, FILLED, SMOOTHED (0 = missing).
    suspect : (F, 12) bool, a segment touching the joint changed length abruptly."""

    joints: np.ndarray
    status: np.ndarray
    suspect: np.ndarray


def pchip(x: np.ndarray, y: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Piecewise cubic Hermite interpolation that keeps the data's shape (Fritsch-Carlson).

    x : (N,) increasing; y : (N, D); at : (M,) within x's range. Returns (M, D).
    No overshoot between samples, so a filled gap never swings past its ends.
    """
    h = np.diff(x).astype(float)[:, None]
    delta = np.diff(y, axis=0) / h
    slope = np.zeros_like(y, dtype=float)
    if len(x) > 2:
        w1 = 2 * h[1:] + h[:-1]
        w2 = h[1:] + 2 * h[:-1]
        same_sign = delta[:-1] * delta[1:] > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            harmonic = (w1 + w2) / (w1 / delta[:-1] + w2 / delta[1:])
        slope[1:-1] = np.where(same_sign, harmonic, 0.0)
        ends = ((0, (delta[0], delta[1], h[0], h[1])), (-1, (delta[-1], delta[-2], h[-1], h[-2])))
        for end, (d0, d1, h0, h1) in ends:
            s = ((2 * h0 + h1) * d0 - h0 * d1) / (h0 + h1)
            s = np.where(np.sign(s) != np.sign(d0), 0.0, s)
            s = np.where((np.sign(d0) != np.sign(d1)) & (np.abs(s) > 3 * np.abs(d0)), 3 * d0, s)
            slope[end] = s
    else:
        slope[:] = delta[0]
    k = np.clip(np.searchsorted(x, at, side="right") - 1, 0, len(x) - 2)
    t = ((at - x[k]) / h[k, 0])[:, None]
    hk = h[k]
    h00 = (1 + 2 * t) * (1 - t) ** 2
    h10 = t * (1 - t) ** 2
    h01 = t * t * (3 - 2 * t)
    h11 = t * t * (t - 1)
    return h00 * y[k] + h10 * hk * slope[k] + h01 * y[k + 1] + h11 * hk * slope[k + 1]


def fill_gaps(joints: np.ndarray, max_gap: int) -> tuple[np.ndarray, np.ndarray]:
    """Fill runs of at most `max_gap` missing frames with a shape-preserving (PCHIP) spline.

    joints : (F, J, 3). Returns the filled copy and a (F, J) mask of filled values.
    Gaps at the start or end of the take are left missing (nothing to hold them).
    """
    out = joints.copy()
    filled = np.zeros(joints.shape[:2], bool)
    if max_gap <= 0:
        return out, filled
    frames = np.arange(len(joints))
    for j in range(joints.shape[1]):
        known = np.all(np.isfinite(joints[:, j]), axis=1)
        if known.sum() < 2:
            continue
        missing = ~known
        # Label each run of missing frames and keep the short, bounded ones.
        starts = np.flatnonzero(missing & ~np.r_[False, missing[:-1]])
        ends = np.flatnonzero(missing & ~np.r_[missing[1:], False]) + 1
        gaps = [(s, e) for s, e in zip(starts, ends, strict=True) if s > 0 and e < len(joints) and e - s <= max_gap]
        if not gaps:
            continue
        for s, e in gaps:
            out[s:e, j] = pchip(frames[known], joints[known, j], frames[s:e])
            filled[s:e, j] = True
    return out, filled


RAY_HOLD_MM = 120.0
"""A filled point is moved onto the ray of the one camera that still sees its ball when that ray passes
this close; farther, the ray is another ball's."""


def hold_to_rays(joints: np.ndarray, filled: np.ndarray, origins: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Filled points moved onto the ray of the one camera that still saw their ball, where it passes within
    `RAY_HOLD_MM`: the ray fixes two of the point's three coordinates, the spline only the depth along it.

    joints : (F, J, 3) millimetres after `fill_gaps`; filled : (F, J) bool, the filled values;
    origins, directions : (F, J, 3) each lone view's camera centre and unit ray (world frame), NaN where
    no one camera alone saw the ball. Returns the adjusted copy of `joints`.
    """
    out = joints.copy()
    along = np.einsum("fjk,fjk->fj", joints - origins, directions)
    foot = origins + along[..., None] * directions
    with np.errstate(invalid="ignore"):
        near = filled & (along > 0) & (np.linalg.norm(joints - foot, axis=-1) <= RAY_HOLD_MM)
    out[near] = foot[near]
    return out


ACCELERATION_NOISE = 5.0e6
"""How freely a joint's path may bend: the spectral density of the white noise its acceleration is taken to be,
mm^2/s^3 (at 30 frames/s, a path's second difference from frame to frame then spreads 11 mm: 10 m/s^2). On the
random rigs 1-320 and the pairing sweep's 70 takes, 2e7, 1e7, 5e6 and 2e6 took the median take's RMS from 2.89
to 2.76, 2.71, 2.64 and 2.57 mm (pairings 2.35 to 2.21, 2.15, 2.09, 2.03), but at 2e6 fifteen takes came out
worse, by up to 0.32 mm (at 5e6, two, by 0.07 at most)."""

PATH_BEND = 2.0
"""A second difference of the path beyond this many of its spreads (a foot striking the floor, a hand stopped
short) counts for less in each further round of `steady`, so that the path may turn where its points say so:
without it, an ankle striking the floor at 3 m/s, loosely seen, had its turn cut short by 53 mm
(`test_a_foot_striking_the_floor_keeps_its_turn`)."""

STEADY_OUTLIER = 3.0
"""A point its path leaves by more than this many of its own spreads (another ball's views, say) counts for less
in each further round of `steady` (iteratively reweighted), so that it does not pull its neighbours after it."""

STEADY_ROUNDS = 4
"""Solves in `steady` at most, each but the first with the points and the path's turns reweighted by the one
before: with one, 42 of the 390 takes above came out worse than unsteadied, by up to 1.6 mm (foot strikes cut
short); with four, two, by 0.07 mm at most."""

LEAN_SETTLED = 0.01
"""A joint whose points' and path's weights changed no more than this in a round of `steady` is not solved
again."""

STEADY_CHUNK = 4000
"""Joint-frames `steady` solves together: a short take's joints all at once (the work vectorised over them), a
long one's one at a time (10,000 frames of all twelve at once held 276 MB at the peak; one joint, 23 MB)."""

RIDGE = 1e-6
"""Information every point keeps about where it was triangulated, 1/mm^2 (a spread of a metre)."""


def solve_block_tridiagonal(diagonal: np.ndarray, below: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """x of a symmetric positive definite block-tridiagonal system, by block cyclic reduction: log2(N) steps,
    each vectorised over the blocks (no loop over them, and no scipy.linalg, a fifth of a second to import).

    diagonal : (..., N, m, m) the diagonal blocks; below : (..., N - 1, m, m) the blocks under them, A[i + 1, i];
    rhs : (..., N, m). Leading axes are independent systems. Returns (..., N, m).
    """
    count = diagonal.shape[-3]
    size = diagonal.shape[-1]
    padded = (1 << int(np.ceil(np.log2(count + 1)))) - 1  # 2^k - 1 blocks: every level halves evenly
    if padded > count:  # decoupled identity blocks, solved by zero
        extra = padded - count
        lead = diagonal.shape[:-3]
        diagonal = np.concatenate([diagonal, np.broadcast_to(np.eye(size), lead + (extra, size, size))], axis=-3)
        below = np.concatenate([below, np.zeros(lead + (extra, size, size))], axis=-3)
        rhs = np.concatenate([rhs, np.zeros(lead + (extra, size))], axis=-2)
    return _cyclic_reduction(diagonal, below, rhs)[..., :count, :]


def _cyclic_reduction(diagonal: np.ndarray, below: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """`solve_block_tridiagonal` of 2^k - 1 blocks: the even blocks eliminated, the odd ones solved alike."""
    if diagonal.shape[-3] == 1:
        return np.linalg.solve(diagonal, rhs[..., None])[..., 0]
    inverse = np.linalg.inv(diagonal[..., 0::2, :, :])  # the even blocks', h + 1 of them
    left, right = below[..., 0::2, :, :], below[..., 1::2, :, :]  # A[2t + 1, 2t] and A[2t + 2, 2t + 1]
    right_t = np.swapaxes(right, -1, -2)  # A[2t + 1, 2t + 2]
    left_inverse = left @ inverse[..., :-1, :, :]
    right_inverse = right_t @ inverse[..., 1:, :, :]
    reduced = (diagonal[..., 1::2, :, :] - left_inverse @ np.swapaxes(left, -1, -2) - right_inverse @ right)
    reduced_rhs = (rhs[..., 1::2, :] - (left_inverse @ rhs[..., 0:-1:2, :, None])[..., 0]
                   - (right_inverse @ rhs[..., 2::2, :, None])[..., 0])
    # The odd blocks 2t + 1 and 2t + 3 meet through the even one between them.
    reduced_below = -(left[..., 1:, :, :] @ inverse[..., 1:-1, :, :] @ right[..., :-1, :, :])
    odd = _cyclic_reduction(reduced, reduced_below, reduced_rhs)
    lead = odd.shape[:-2]
    after = np.concatenate([odd, np.zeros(lead + (1, odd.shape[-1]))], axis=-2)  # x[2t + 1], none after the last
    before = np.concatenate([np.zeros(lead + (1, odd.shape[-1])), odd], axis=-2)  # x[2t - 1], none before the first
    zero = np.zeros(lead + (1,) + below.shape[-2:])
    from_before = np.concatenate([zero, right], axis=-3)  # A[2t, 2t - 1]
    from_after = np.concatenate([np.swapaxes(left, -1, -2), zero], axis=-3)  # A[2t, 2t + 1]
    even = (inverse @ (rhs[..., 0::2, :] - (from_before @ before[..., None])[..., 0]
                       - (from_after @ after[..., None])[..., 0])[..., None])[..., 0]
    out = np.empty(rhs.shape)
    out[..., 0::2, :] = even
    out[..., 1::2, :] = odd
    return out


def _path_blocks(inside: np.ndarray, pairs: int) -> tuple[np.ndarray, np.ndarray]:
    """The (J, pairs, 6, 6) diagonal blocks and (J, pairs - 1, 6, 6) blocks below them of the path's sum of squared
    second differences, `inside` (J, F - 2) weighing the one from each frame f over f, f + 1, f + 2 (the same on
    every axis); frames 2s and 2s + 1 make block s."""
    count, triples = inside.shape
    with_itself, with_next, with_second = (np.zeros((count, 2 * pairs)) for _ in range(3))
    for shift, weight in ((0, 1.0), (1, 4.0), (2, 1.0)):
        with_itself[:, shift:shift + triples] += weight * inside
    for shift in (0, 1):
        with_next[:, shift:shift + triples] -= 2.0 * inside
    with_second[:, :triples] += inside
    eye = np.eye(3)
    first, second = slice(0, None, 2), slice(1, None, 2)
    diagonal = np.zeros((count, pairs, 6, 6))
    diagonal[..., :3, :3] = with_itself[:, first, None, None] * eye
    diagonal[..., 3:, 3:] = with_itself[:, second, None, None] * eye
    diagonal[..., :3, 3:] = diagonal[..., 3:, :3] = with_next[:, first, None, None] * eye
    below = np.zeros((count, pairs - 1, 6, 6))  # frames 2s + 2 and 2s + 3 with 2s and 2s + 1
    below[..., :3, :3] = with_second[:, first][:, :-1, None, None] * eye
    below[..., :3, 3:] = with_next[:, second][:, :-1, None, None] * eye
    below[..., 3:, 3:] = with_second[:, second][:, :-1, None, None] * eye
    return diagonal, below


def steady(joints: np.ndarray, information: np.ndarray, fps: float, noise: float = ACCELERATION_NOISE,
           outlier: float = STEADY_OUTLIER) -> np.ndarray:
    """Each measured joint where its own triangulation and its path agree best.

    joints : (F, J, 3) millimetres, NaN where not measured; information : (F, J, 3, 3) the inverse covariance
    of each point (`triangulation.point_information`). Minimises, joint by joint, the points' misfit to their
    triangulations weighted by their information, plus their paths' second differences over three measured
    frames in a row, each spreading as a path whose acceleration is white noise of density `noise` (mm^2/s^3)
    would. A point seen whole by three cameras barely moves; one two cameras nearly in line see, or whose balls
    are partly hidden, follows its neighbours along the directions its views leave loose (as aniposelib's
    triangulation with a smoothness term does). Points the path leaves by more than `outlier` spreads, and turns
    of the path beyond `PATH_BEND` of them, count for less in each further round (`STEADY_ROUNDS`).
    Returns (F, J, 3), NaN where `joints` is.
    """
    frames, count = joints.shape[:2]
    measured = np.isfinite(joints).all(axis=-1)
    if frames < 3 or not measured.any():
        return joints.copy()
    out = np.full(joints.shape, np.nan)
    group = max(1, STEADY_CHUNK // frames)  # joints solved together: all of a short take's, one of a long one's
    for start in range(0, count, group):
        part = slice(start, start + group)
        out[:, part] = _steady_joints(joints[:, part], information[:, part], measured[:, part],
                                      2.0 / 3.0 * noise / fps**3, outlier)
    return out


def _steady_joints(joints: np.ndarray, information: np.ndarray, measured: np.ndarray, spread2: float,
                   outlier: float) -> np.ndarray:
    """`steady` of a few joints (F, J, 3), their information (F, J, 3, 3) and measured frames (F, J), the path's
    second differences spreading `spread2` (mm^2)."""
    frames, count = joints.shape[:2]
    measured = measured.T  # (J, F)
    pairs = -(-frames // 2)  # frames 2s and 2s + 1 make block s: the path's reach of two frames, tridiagonal
    seen = np.zeros((count, 2 * pairs, 3))
    seen[:, :frames] = np.where(measured[..., None], joints.transpose(1, 0, 2), 0.0)
    trust = np.tile(np.eye(3), (count, 2 * pairs, 1, 1))  # unknowns nothing else touches
    trust[:, :frames][measured] = information.transpose(1, 0, 2, 3)[measured]
    trust += RIDGE * np.eye(3)  # solvable where a point's views leave it wholly loose along some line
    # The path's second differences x[f] - 2 x[f + 1] + x[f + 2] where all three frames are measured.
    inside = (measured[:, :-2] & measured[:, 1:-1] & measured[:, 2:]) / spread2
    bend = np.ones(inside.shape)
    lean = np.ones((count, 2 * pairs))
    solved = seen.copy()
    again = np.ones(count, bool)  # the joints whose weights changed: the others' solution stands
    first, second = slice(0, None, 2), slice(1, None, 2)
    for _ in range(STEADY_ROUNDS):
        weighted = trust[again] * lean[again][..., None, None]
        diagonal, below = _path_blocks(inside[again] * bend[again], pairs)
        diagonal[..., :3, :3] += weighted[:, first]
        diagonal[..., 3:, 3:] += weighted[:, second]
        rhs = (weighted @ seen[again][..., None])[..., 0].reshape(-1, pairs, 6)
        del weighted
        solved[again] = solve_block_tridiagonal(diagonal, below, rhs).reshape(-1, 2 * pairs, 3)
        del diagonal, below
        off = solved - seen
        distance2 = np.einsum("jfa,jfab,jfb->jf", off, trust, off)
        leaning = np.where(distance2 > outlier**2, outlier**2 / np.maximum(distance2, 1e-12), 1.0)
        turn2 = ((solved[:, :frames - 2] - 2 * solved[:, 1:frames - 1] + solved[:, 2:frames]) ** 2).sum(axis=-1)
        bending = np.where(turn2 > PATH_BEND**2 * spread2, PATH_BEND**2 * spread2 / np.maximum(turn2, 1e-12), 1.0)
        again = ((np.abs(leaning - lean) > LEAN_SETTLED).any(axis=1)
                 | (np.abs(bending - bend) > LEAN_SETTLED).any(axis=1))
        lean, bend = leaning, bending
        if not again.any():
            break
    return np.where(measured.T[..., None], solved[:, :frames].transpose(1, 0, 2), np.nan)


def smooth(joints: np.ndarray, cutoff_hz: float, fps: float, order: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Zero-phase Butterworth low-pass on each unbroken stretch of every joint.

    Stretches too short for the filter stay as they are. Returns the smoothed
    copy and a (F, J) mask of smoothed values.
    """
    out = joints.copy()
    done = np.zeros(joints.shape[:2], bool)
    if cutoff_hz <= 0 or cutoff_hz >= fps / 2:
        return out, done
    from scipy.signal import butter, filtfilt

    b, a = butter(order, cutoff_hz / (fps / 2))
    pad = 3 * max(len(a), len(b))
    for j in range(joints.shape[1]):
        known = np.all(np.isfinite(joints[:, j]), axis=1)
        edges = np.flatnonzero(np.diff(np.r_[0, known.astype(int), 0]))
        for s, e in zip(edges[::2], edges[1::2], strict=True):
            if e - s > pad:
                out[s:e, j] = filtfilt(b, a, joints[s:e, j], axis=0)
                done[s:e, j] = True
    return out, done


def bone_jumps(joints: np.ndarray, tolerance: float = BONE_JUMP) -> np.ndarray:
    """(F, 12) bool: joints on a segment whose length is off its median by more than `tolerance`.

    A sudden change of a segment's length is the mark of a swapped or wrong label.
    """
    suspect = np.zeros(joints.shape[:2], bool)
    for a, b in BONES:
        ia, ib = JOINT_INDEX[a], JOINT_INDEX[b]
        length = np.linalg.norm(joints[:, ia] - joints[:, ib], axis=-1)
        if np.isfinite(length).sum() < 3:
            continue
        typical = nan_median(length)
        with np.errstate(invalid="ignore"):
            off = np.abs(length - typical) > tolerance * typical
        suspect[off, ia] = True
        suspect[off, ib] = True
    return suspect


def clean(joints: np.ndarray, fps: float, settings: CleanupSettings,
          lone_rays: tuple[np.ndarray, np.ndarray] | None = None,
          information: np.ndarray | None = None) -> CleanTrack:
    """Steady, fill, smooth and check a triangulated take (see the functions above); `lone_rays`, the
    (origins, directions) of `hold_to_rays`, hold the filled points to the views that saw them; `information`
    (F, J, 3, 3), how well the views pin down each point, lets `steady` work (where `settings.steady`)."""
    measured = np.all(np.isfinite(joints), axis=-1)
    if settings.steady and information is not None:
        joints = steady(joints, information, fps)
    suspect = bone_jumps(joints)
    filled_joints, filled = fill_gaps(joints, settings.max_gap)
    if lone_rays is not None:
        filled_joints = hold_to_rays(filled_joints, filled, *lone_rays)
    smoothed_joints, smoothed = smooth(filled_joints, settings.smooth_hz, fps)
    status = measured * MEASURED + filled * FILLED + smoothed * SMOOTHED
    return CleanTrack(smoothed_joints, status.astype(np.uint8), suspect)


def status_name(status: int) -> str:
    """'measured', 'filled', 'measured+smoothed', 'filled+smoothed' or 'missing'."""
    if not status:
        return "missing"
    base = "measured" if status & MEASURED else "filled"
    return f"{base}+smoothed" if status & SMOOTHED else base
