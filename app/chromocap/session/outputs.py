"""Processing outputs (SPEC 4): joints.csv, detections.csv, capture.csm."""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from chromocap.core.csm import CSM_MARKERS, derive_markers, format_csm
from chromocap.core.skeleton import JOINTS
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
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["frame", "time"] + [f"{j}_{a}" for j in JOINTS for a in "xyz"])
    for frame, joints in zip(track.frames, track.joints, strict=True):
        writer.writerow([int(frame), f"{frame / track.fps:.6f}"] + [_cell(v) for v in joints.ravel()])
    return out.getvalue()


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
    for c, f, j in zip(cam_idx[order], frame_idx[order], joint_idx[order], strict=True):
        x, y = points[c, f, j]
        writer.writerow([camera_names[c], int(f), JOINTS[j], f"{x:.3f}", f"{y:.3f}", int(areas[c, f, j])])
    return out.getvalue()


def csm_text(track: JointTrack, derivation: str = "body", name: str = CAPTURE_CSM) -> str:
    """capture.csm text: the thirty markers of SPEC 3, one frame per line."""
    markers = derive_markers(track.joints, derivation)
    first = int(track.frames[0]) + 1 if len(track.frames) else 1
    return format_csm(CSM_MARKERS, markers, track.fps, first_frame=first, filename=name,
                      comments=f"Chromocap capture, {derivation} marker derivation")


def quality_csv_text(
    camera_names: list[str] | tuple[str, ...], views: np.ndarray, errors: np.ndarray, status: np.ndarray,
    suspect: np.ndarray, flags: np.ndarray,
) -> str:
    """quality.csv: frame,joint,cameras,views,reprojection_px,status,bone_check,notes.

    views : (F, 12, C) bool; errors : (F, 12) px; status : (F, 12) cleanup bits;
    suspect : (F, 12) bool; flags : (C, F, 12) tracking flags.
    """
    from chromocap.core.cleanup import status_name
    from chromocap.core.corrections import CORRECTED
    from chromocap.core.tracking import AMBIGUOUS, MERGED

    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["frame", "joint", "cameras", "views", "reprojection_px", "status", "bone_check", "notes"])
    for f in range(status.shape[0]):
        for j, joint in enumerate(JOINTS):
            used = [camera_names[c] for c in np.nonzero(views[f, j])[0]]
            notes = []
            for c, name in enumerate(camera_names):
                if flags[c, f, j] & MERGED:
                    notes.append(f"merged in {name}")
                if flags[c, f, j] & AMBIGUOUS:
                    notes.append(f"ambiguous in {name}")
                if flags[c, f, j] & CORRECTED:
                    notes.append(f"corrected in {name}")
            writer.writerow([
                f, joint, "+".join(used), len(used), _cell(errors[f, j]) if used else "",
                status_name(int(status[f, j])), "jump" if suspect[f, j] else "ok", "; ".join(notes),
            ])
    return out.getvalue()
