"""A processed take on disk: the output folder written as one set, and read back.

Besides the outputs of SPEC 4 (joints.csv, detections.csv, capture.csm) and
quality.csv, the folder holds `process.toml`: the offsets, detection settings
and corrections the take was processed with, so that reopening a session
shows its take without processing again, and only while it still matches.
"""

from __future__ import annotations

import csv
import math
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from chromocap import __version__
from chromocap.core.cleanup import FILLED, MEASURED, SMOOTHED
from chromocap.core.colour import DetectionSettings
from chromocap.core.labelling import SpareBlobs
from chromocap.core.skeleton import JOINT_INDEX, JOINTS
from chromocap.errors import FormatError
from chromocap.session.detection import SpareWorkers
from chromocap.session.files import dumps_toml, read_toml, write_file_set
from chromocap.session.outputs import (
    CAPTURE_CSM,
    DETECTIONS_CSV,
    JOINTS_CSV,
    QUALITY_CSV,
    VIEW_NOTES,
    csm_text,
    detections_csv_text,
    joints_csv_text,
    quality_csv_text,
    read_joints_csv,
)
from chromocap.session.processing import CameraTrack, ProcessResult
from chromocap.session.session import Session

MANIFEST = "process.toml"
_STATUS_BITS = {"measured": MEASURED, "filled": FILLED, "smoothed": SMOOTHED}


def _processed_with(session: Session) -> dict[str, Any]:
    """What a take depends on besides the videos: offsets, detection settings, corrections."""
    return {
        "offsets": [int(o) for o in session.offsets],
        "detection": [int(session.detection.min_chroma), int(session.detection.min_value),
                      float(session.detection.min_area)],
        "corrections": [c.describe() for c in session.corrections],
        "markers": [session.markers[j] for j in JOINTS],
    }


def write_outputs(result: ProcessResult, session: Session, out_dir: Path, derivation: str = "body",
                  spare: SpareWorkers | None = None) -> list[Path]:
    """Write joints.csv, detections.csv, capture.csm, quality.csv and process.toml into `out_dir`.

    The files are written as one set (`files.write_file_set`): a failure
    leaves the previous outputs as they were. Returns the paths written.
    With `spare` camera workers, three of them write out detections.csv's, quality.csv's and
    capture.csm's text meanwhile.
    """
    names = [c.name for c in session.cameras]
    points = np.stack([t.points for t in result.cameras])
    areas = np.stack([t.areas for t in result.cameras])
    spare = spare or SpareWorkers(None)
    detections = spare.beside(detections_csv_text, names, points, areas)
    quality = spare.beside(quality_csv_text, names, result.views, result.errors, result.status, result.suspect,
                           np.stack([t.flags for t in result.cameras]))
    csm = spare.beside(csm_text, result.track, derivation)
    manifest = {
        "process": {
            "chromocap": __version__,
            "when": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "summary": result.summary(),
            "csm_derivation": derivation,
            **_processed_with(session),
            "warnings": list(result.warnings),
            # Each camera's gates as its blobs were found: lower than the session's for a dim camera.
            "camera_gates": [[int(g.min_chroma), int(g.min_value)] for g in result.gates],
        },
    }
    joints_text = joints_csv_text(result.track)
    files = {
        JOINTS_CSV: joints_text,
        DETECTIONS_CSV: detections(),
        CAPTURE_CSM: csm(),
        QUALITY_CSV: quality(),
        MANIFEST: dumps_toml(manifest),
    }
    return write_file_set(out_dir, files)


def _rows(path: Path) -> list[dict[str, str]]:
    try:
        with open(path, encoding="utf-8", newline="") as handle:
            return list(csv.DictReader(handle))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise FormatError(f"cannot read ({exc})", path) from None


def load_outputs(session: Session, frame_counts: list[int], out_dir: Path | None = None) -> ProcessResult | None:
    """The take processed earlier into `out_dir` (default SESSION/out), or None.

    None when there is no complete take there, or when it was processed with
    other offsets, detection settings, markers or corrections than `session`
    has now (it would show stale labels). `frame_counts` are the videos'
    frame counts, which say where each camera had an image. Raises
    FormatError naming the file when an output is unreadable.
    """
    out_dir = out_dir or session.folder / "out"
    names = [JOINTS_CSV, DETECTIONS_CSV, QUALITY_CSV, MANIFEST]
    if not all((out_dir / n).is_file() for n in names):
        return None
    manifest = read_toml(out_dir / MANIFEST, FormatError).get("process", {})
    wanted = _processed_with(session)
    if any(manifest.get(key) != value for key, value in wanted.items()):
        return None
    track = read_joints_csv(out_dir / JOINTS_CSV, session.fps)
    frames, count_c = len(track.frames), len(session.cameras)
    camera_index = {c.name: i for i, c in enumerate(session.cameras)}
    points = np.full((count_c, frames, len(JOINTS), 2), np.nan)
    areas = np.zeros((count_c, frames, len(JOINTS)), np.int64)
    try:
        for row in _rows(out_dir / DETECTIONS_CSV):
            c, f, j = camera_index[row["camera"]], int(row["frame"]), JOINT_INDEX[row["joint"]]
            points[c, f, j] = float(row["x"]), float(row["y"])
            areas[c, f, j] = int(row["area"])
        errors = np.full((frames, len(JOINTS)), np.nan)
        views = np.zeros((frames, len(JOINTS), count_c), bool)
        status = np.zeros((frames, len(JOINTS)), np.uint8)
        suspect = np.zeros((frames, len(JOINTS)), bool)
        flags = np.zeros((count_c, frames, len(JOINTS)), np.uint8)
        for row in _rows(out_dir / QUALITY_CSV):
            f, j = int(row["frame"]), JOINT_INDEX[row["joint"]]
            for name in filter(None, row["cameras"].split("+")):
                views[f, j, camera_index[name]] = True
            errors[f, j] = float(row["reprojection_px"]) if row["reprojection_px"] else math.nan
            status[f, j] = sum(_STATUS_BITS[part] for part in row["status"].split("+") if part != "missing")
            suspect[f, j] = row["bone_check"] == "jump"
            for note in filter(None, row["notes"].split("; ")):
                kind, _, camera = note.partition(" in ")
                flags[camera_index[camera], f, j] |= VIEW_NOTES[kind]
    except (KeyError, ValueError, IndexError) as exc:
        raise FormatError(f"does not match this session ({exc}); process the session again", out_dir) from None
    offsets = session.offsets
    empty = SpareBlobs.collect([], [], [], [], [])
    cameras = tuple(
        CameraTrack(points[c], areas[c], np.zeros((frames, len(JOINTS))),
                    (np.arange(frames) + offsets[c] >= 0) & (np.arange(frames) + offsets[c] < frame_counts[c]),
                    empty, flags[c])
        for c in range(count_c)
    )
    return ProcessResult(track, errors, views, cameras, status, suspect, tuple(manifest.get("warnings", ())),
                         _camera_gates(manifest.get("camera_gates"), session))


def _camera_gates(saved: Any, session: Session) -> tuple[DetectionSettings, ...]:
    """Each camera's detection settings from a manifest's [[min_chroma, min_value], ...] (the session's own
    where missing or malformed: a take processed before cameras had their own)."""
    try:
        if len(saved) == len(session.cameras):
            return tuple(replace(session.detection, min_chroma=int(chroma), min_value=int(value))
                         for chroma, value in saved)
    except (TypeError, ValueError):
        pass
    return tuple(session.detection for _ in session.cameras)
