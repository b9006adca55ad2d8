"""Clean trajectories: short gaps filled, optional zero-phase smoothing, bone-length checks.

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
    smooth_hz : low-pass cut-off in Hz (0 = no smoothing)."""

    max_gap: int = 10
    smooth_hz: float = 0.0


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
          lone_rays: tuple[np.ndarray, np.ndarray] | None = None) -> CleanTrack:
    """Fill, smooth and check a triangulated take (see the functions above); `lone_rays`, the
    (origins, directions) of `hold_to_rays`, hold the filled points to the views that saw them."""
    measured = np.all(np.isfinite(joints), axis=-1)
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
