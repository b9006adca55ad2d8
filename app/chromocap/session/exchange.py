"""`chromocap export INPUT OUTPUT`: motion files in and out, chosen by their extensions (SPEC section 4).

In: joints.csv, CSM, C3D, TRC. Out: joints.csv, CSM, C3D, TRC, BVH. A take is
carried as a MarkerMotion (frames numbered from 1 as the files count them);
joints.csv holds session frames from 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from chromocap.core.bvh import UNITS_PER_MM, format_bvh, solve_bvh
from chromocap.core.c3d import c3d_bytes, read_c3d
from chromocap.core.csm import (
    CSM_MARKERS,
    DERIVATIONS,
    MarkerMotion,
    derive_markers,
    format_csm,
    joints_from_markers,
    read_csm,
)
from chromocap.core.skeleton import JOINTS
from chromocap.core.trc import format_trc, read_trc
from chromocap.errors import FormatError, OutputError, UsageError
from chromocap.session.files import atomic_write, write_text_atomic
from chromocap.session.outputs import JointTrack, csm_text, joints_csv_text, read_joints_csv

READ_SUFFIXES = (".csv", ".csm", ".c3d", ".trc")
WRITE_SUFFIXES = (".csv", ".csm", ".c3d", ".trc", ".bvh")
MARKER_SETS = ("joints", "csm")


@dataclass(frozen=True)
class ExportOptions:
    """How to write a take.

    markers : for C3D and TRC from joints: the twelve "joints", or the thirty "csm" markers.
    derivation : how the CSM markers are placed ("body" or "paper", SPEC section 3).
    y_up : TRC only: turn the points into OpenSim's Y-up frame.
    bvh_unit : BVH length unit ("m" for Blender at scale 1, "cm", "mm").
    fps : frame rate of a joints.csv without a usable time column.
    """

    markers: str = "joints"
    derivation: str = "body"
    y_up: bool = False
    bvh_unit: str = "m"
    fps: float | None = None

    def check(self) -> None:
        if self.markers not in MARKER_SETS:
            raise UsageError(f"--markers must be one of {', '.join(MARKER_SETS)}, not {self.markers!r}")
        if self.derivation not in DERIVATIONS:
            raise UsageError(f"--csm-derivation must be one of {', '.join(DERIVATIONS)}")
        if self.bvh_unit not in UNITS_PER_MM:
            raise UsageError(f"--bvh-unit must be one of {', '.join(UNITS_PER_MM)}, not {self.bvh_unit!r}")
        if self.fps is not None and self.fps <= 0:
            raise UsageError(f"--fps must be above 0, not {self.fps:g}")


def motion_from_track(track: JointTrack, residuals: np.ndarray | None = None) -> MarkerMotion:
    """The twelve joints of a processed take as markers (frames from 1); residuals (F, 12) px or None."""
    return MarkerMotion(JOINTS, np.asarray(track.frames) + 1, track.joints, track.fps, residuals)


def read_motion(path: str | Path, fps: float | None = None) -> MarkerMotion:
    """Read joints.csv, CSM, C3D or TRC by extension; FormatError naming the file and the line or field."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in READ_SUFFIXES:
        raise UsageError(f"{path}: cannot read {suffix or 'a file without extension'}; "
                         f"use one of {', '.join(READ_SUFFIXES)}")
    if not path.is_file():
        raise FormatError("file not found", path)
    if suffix == ".csv":
        track = read_joints_csv(path, fps)
        return motion_from_track(track, _residuals_beside(path, track))
    motion = {".csm": read_csm, ".c3d": read_c3d, ".trc": read_trc}[suffix](path)
    if fps is not None:
        motion = MarkerMotion(motion.markers, motion.frames, motion.points, fps, motion.residuals)
    return motion


def _residuals_beside(joints_csv: Path, track: JointTrack) -> np.ndarray | None:
    """The reprojection errors from a quality.csv next to joints.csv, if one is there and fits."""
    import csv

    quality = joints_csv.with_name("quality.csv")
    if not quality.is_file():
        return None
    row_of = {int(f): i for i, f in enumerate(track.frames)}
    residuals = np.full((len(track.frames), len(JOINTS)), np.nan)
    try:
        with open(quality, newline="", encoding="utf-8") as handle:
            for row in csv.DictReader(handle):
                if row.get("reprojection_px") and int(row["frame"]) in row_of and row["joint"] in JOINTS:
                    residuals[row_of[int(row["frame"])], JOINTS.index(row["joint"])] = float(row["reprojection_px"])
    except (OSError, ValueError, KeyError):
        return None  # a quality.csv that does not fit adds nothing; the points themselves are fine
    return residuals


def _joints(motion: MarkerMotion, source: Path | None) -> np.ndarray:
    try:
        return joints_from_markers(motion)
    except ValueError as exc:
        raise FormatError(f"cannot find the twelve joints: {exc}", source) from None


def write_motion(motion: MarkerMotion, output: str | Path, options: ExportOptions = ExportOptions(),
                 source: Path | None = None) -> str:
    """Write `motion` to `output` in the format of its extension, atomically; returns what was written.

    A motion of the twelve joints becomes the thirty CSM markers in CSM (and in C3D or TRC with
    `options.markers == "csm"`); any marker set becomes joints for joints.csv and BVH.
    """
    options.check()
    output = Path(output)
    suffix = output.suffix.lower()
    if suffix not in WRITE_SUFFIXES:
        raise OutputError(f"unknown export format {suffix or '(no extension)'!r}; use one of "
                          f"{', '.join(WRITE_SUFFIXES)}", output)
    if not output.parent.is_dir():
        raise OutputError("the folder does not exist (create it first)", output.parent)
    is_joints = motion.markers == JOINTS
    if suffix == ".bvh":
        try:
            take = solve_bvh(_joints(motion, source), motion.rate, options.bvh_unit)
        except ValueError as exc:
            raise FormatError(str(exc), source) from None
        write_text_atomic(output, format_bvh(take))
        return f"{len(motion.frames)} frames, a {len(take.joints)}-joint skeleton in {options.bvh_unit}"
    if suffix == ".csv":
        track = JointTrack(motion.frames - 1, _joints(motion, source), motion.rate)
        write_text_atomic(output, joints_csv_text(track))
        return f"{len(motion.frames)} frames of the twelve joints"
    if is_joints and suffix == ".csm":  # as processing writes capture.csm
        track = JointTrack(motion.frames - 1, motion.points, motion.rate)
        write_text_atomic(output, csm_text(track, options.derivation, output.name))
        return f"{len(motion.frames)} frames, {len(CSM_MARKERS)} markers"
    if is_joints and options.markers == "csm":
        motion = MarkerMotion(CSM_MARKERS, motion.frames, derive_markers(motion.points, options.derivation),
                              motion.rate)
    if suffix == ".csm":
        first = int(motion.frames[0]) if len(motion.frames) else 1
        write_text_atomic(output, format_csm(motion.markers, motion.points, motion.rate, first_frame=first,
                                             filename=output.name))
    elif suffix == ".c3d":
        with atomic_write(output, "wb") as handle:
            handle.write(c3d_bytes(motion))
    else:
        write_text_atomic(output, format_trc(motion, output.name, options.y_up))
    extra = " (Y up)" if suffix == ".trc" and options.y_up else ""
    return f"{len(motion.frames)} frames, {len(motion.markers)} markers{extra}"


def export_file(source: str | Path, output: str | Path, options: ExportOptions = ExportOptions()) -> str:
    """`chromocap export SOURCE OUTPUT`: convert between formats; returns the line to print."""
    options.check()
    source, output = Path(source), Path(output)
    if output.resolve() == source.resolve():
        raise UsageError(f"{output}: the output would overwrite the input")
    motion = read_motion(source, options.fps)
    return f"wrote {output} ({write_motion(motion, output, options, source)})"
