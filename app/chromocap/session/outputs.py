"""Processing outputs (SPEC 4): joints.csv, detections.csv, capture.csm."""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from chromocap.core.corrections import CORRECTED
from chromocap.core.csm import CSM_MARKERS, derive_markers, format_csm
from chromocap.core.numbers import format_rows
from chromocap.core.skeleton import JOINTS
from chromocap.core.split import SPLIT
from chromocap.core.tracking import AMBIGUOUS, MERGED
from chromocap.errors import FormatError

JOINTS_CSV = "joints.csv"
DETECTIONS_CSV = "detections.csv"
CAPTURE_CSM = "capture.csm"
QUALITY_CSV = "quality.csv"


@dataclass(frozen=True)
class JointTrack:
    """3D joints over session frames.

    frames : (F,) int session frame numbers.
    joints : (F, 12, 3) millimetres in `skeleton.JOINTS` order, NaN where missing.
    fps : frames per second (time = frame / fps).
    """

    frames: np.ndarray
    joints: np.ndarray
    fps: float


def _cell(value: float) -> str:
    return "" if not math.isfinite(value) else f"{value:.3f}"


def joints_csv_text(track: JointTrack) -> str:
    """joints.csv: frame,time,LSHO_x,...,RANK_z; empty cells where missing."""
    header = ",".join(["frame", "time"] + [f"{j}_{a}" for j in JOINTS for a in "xyz"])
    rows = format_rows(np.asarray(track.joints, float).reshape(len(track.frames), -1), 3, ",")
    lines = [header] + [f"{int(frame)},{frame / track.fps:.6f},{row}"
                        for frame, row in zip(np.asarray(track.frames).tolist(), rows, strict=True)]
    return "\n".join(lines) + "\n"


def read_joints_csv(path: str | Path, fps: float | None = None) -> JointTrack:
    """Read joints.csv (SPEC 4); the frame rate comes from `fps` or the time column.

    Raises FormatError naming the file on a missing column or a bad number.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FormatError("file not found", path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError(f"cannot read ({exc})", path) from None
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise FormatError("empty file", path)
    header = [h.strip() for h in rows[0]]
    try:
        frame_col = header.index("frame")
        cols = [header.index(f"{j}_{a}") for j in JOINTS for a in "xyz"]
    except ValueError as exc:
        raise FormatError(f"missing column ({exc})", path) from None
    time_col = header.index("time") if "time" in header else None
    frames, times, values = [], [], []
    for line, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        try:
            frames.append(int(float(row[frame_col])))
            if time_col is not None:
                times.append(float(row[time_col]))
            values.append([float(row[c]) if row[c].strip() else math.nan for c in cols])
        except (ValueError, IndexError):
            raise FormatError(f"line {line}: not a number where one is expected", path) from None
    if not frames:
        raise FormatError("no frames", path)
    if fps is None:
        fps = 30.0
        if len(times) >= 2 and frames[-1] != frames[0] and times[-1] != times[0]:
            fps = (frames[-1] - frames[0]) / (times[-1] - times[0])
    return JointTrack(np.array(frames), np.array(values).reshape(-1, len(JOINTS), 3), float(fps))


def detections_csv_text(
    camera_names: list[str] | tuple[str, ...], points: np.ndarray, areas: np.ndarray,
) -> str:
    """detections.csv: camera,frame,joint,x,y,area, one row per labelled detection.

    points : (C, F, 12, 2) raw pixels, NaN where a joint is unlabelled.
    areas : (C, F, 12) blob areas in pixels.
    """
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["camera", "frame", "joint", "x", "y", "area"])
    cam_idx, frame_idx, joint_idx = np.nonzero(np.isfinite(points[..., 0]))
    # Rows by frame, then camera, then joint: the order a reader scans a take in.
    order = np.lexsort((joint_idx, cam_idx, frame_idx))
    cam_idx, frame_idx, joint_idx = cam_idx[order], frame_idx[order], joint_idx[order]
    xy = format_rows(points[cam_idx, frame_idx, joint_idx], 3, ",")
    counts = areas[cam_idx, frame_idx, joint_idx].tolist()
    names = [_csv_cell(name) for name in camera_names]
    lines = ["camera,frame,joint,x,y,area"] + [
        f"{names[c]},{f},{JOINTS[j]},{position},{count}"
        for c, f, j, position, count in zip(cam_idx.tolist(), frame_idx.tolist(), joint_idx.tolist(), xy, counts,
                                            strict=True)
    ]
    return "\n".join(lines) + "\n"


def _csv_cell(text: str) -> str:
    """`text` as one CSV cell (quoted where it holds a comma, quote or line break)."""
    if not text:
        return ""
    out = io.StringIO()
    csv.writer(out, lineterminator="").writerow([text])
    return out.getvalue()


def csm_text(track: JointTrack, derivation: str = "body", name: str = CAPTURE_CSM) -> str:
    """capture.csm text: the thirty markers of SPEC 3, one frame per line."""
    markers = derive_markers(track.joints, derivation)
    first = int(track.frames[0]) + 1 if len(track.frames) else 1
    return format_csm(CSM_MARKERS, markers, track.fps, first_frame=first, filename=name,
                      comments=f"Chromocap capture, {derivation} marker derivation")


VIEW_NOTES = {"merged": MERGED, "ambiguous": AMBIGUOUS, "split": SPLIT, "corrected": CORRECTED}
"""quality.csv's notes on a view ("merged in cam2") and the flag bit each stands for."""


def _values_in(values: np.ndarray) -> list[int]:
    """The distinct values, ascending, of an array of small non-negative integers: np.unique
    without its sort, or its loading numpy.ma on first use (a spare camera worker's 30 ms)."""
    return np.flatnonzero(np.bincount(values.ravel())).tolist()


def quality_csv_text(
    camera_names: list[str] | tuple[str, ...], views: np.ndarray, errors: np.ndarray, status: np.ndarray,
    suspect: np.ndarray, flags: np.ndarray,
) -> str:
    """quality.csv: frame,joint,cameras,views,reprojection_px,status,bone_check,notes.

    views : (F, 12, C) bool; errors : (F, 12) px; status : (F, 12) cleanup bits;
    suspect : (F, 12) bool; flags : (C, F, 12) tracking flags.
    """
    from chromocap.core.cleanup import status_name

    frames, joints, count_c = views.shape
    # The cameras used, as a bit mask per joint-frame: each distinct set is named once.
    masks = (views.astype(np.int64) << np.arange(count_c)).sum(axis=-1)
    used = {int(m): [camera_names[c] for c in range(count_c) if m >> c & 1] for m in _values_in(masks)}
    used_text = {m: _csv_cell("+".join(names)) for m, names in used.items()}
    statuses = {int(v): status_name(int(v)) for v in _values_in(status)}
    error_text = format_rows(np.where(masks > 0, errors, np.nan).reshape(-1, 1), 3, ",")
    notes = [""] * (frames * joints)
    for c, f, j in zip(*np.nonzero(flags & sum(VIEW_NOTES.values())), strict=True):
        said = [f"{word} in {camera_names[c]}" for word, bit in VIEW_NOTES.items() if flags[c, f, j] & bit]
        k = f * joints + j
        notes[k] = "; ".join(filter(None, [notes[k], *said]))
    lines = ["frame,joint,cameras,views,reprojection_px,status,bone_check,notes"]
    for k, (mask, state, jump) in enumerate(zip(masks.ravel().tolist(), status.ravel().tolist(),
                                                 suspect.ravel().tolist(), strict=True)):
        f, j = divmod(k, joints)
        lines.append(f"{f},{JOINTS[j]},{used_text[mask]},{len(used[mask])},{error_text[k]},{statuses[state]},"
                     f"{'jump' if jump else 'ok'},{_csv_cell(notes[k]) if notes[k] else ''}")
    return "\n".join(lines) + "\n"
