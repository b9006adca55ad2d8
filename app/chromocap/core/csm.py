"""3ds Max Character Studio marker files (CSM): reading, writing, and the thirty
markers derived from the twelve joints (SPEC section 3, thesis Table 3-9)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

import numpy as np

from chromocap.core.choices import DERIVATIONS
from chromocap.core.numbers import format_rows
from chromocap.core.skeleton import JOINT_INDEX
from chromocap.errors import FormatError

DROPOUT = "DROPOUT"
"""The token Character Studio writes for a marker missing in a frame."""

CSM_MARKERS: tuple[str, ...] = (
    "LFHD", "LBHD", "RBHD", "RFHD", "CLAV", "STRN", "LFWT", "LBWT", "RBWT",
    "RFWT", "C7", "T10", "LKNE", "LANK", "LMT5", "LTOE", "RKNE", "RANK", "RMT5",
    "RTOE", "LSHO", "LELB", "LWRA", "LWRB", "LFIN", "RSHO", "RELB", "RWRA",
    "RWRB", "RFIN",
)
"""The thirty markers Chromocap writes, in the thesis' `$Order`."""

# Marker -> (base point, forward, left, up) where the offsets are multiples of
# the shoulder width W. The base "M" is the shoulder midpoint, other bases are
# joints. In the paper derivation forward/left/up are the world X/Y/Z axes.
_OFFSETS: dict[str, tuple[str, float, float, float]] = {
    "LFHD": ("M", 1 / 5, 1 / 5, 1 / 1.2), "LBHD": ("M", -1 / 5, 1 / 5, 1 / 1.2),
    "RBHD": ("M", -1 / 5, -1 / 5, 1 / 1.2), "RFHD": ("M", 1 / 5, -1 / 5, 1 / 1.2),
    "CLAV": ("M", 1 / 5, 0, 0), "STRN": ("M", 1 / 5, 0, -1 / 5),
    "LFWT": ("LHIP", 1 / 5, -1 / 5, 0), "LBWT": ("LHIP", -1 / 5, -1 / 5, 1 / 5),
    "RBWT": ("RHIP", -1 / 5, 1 / 5, 0), "RFWT": ("RHIP", 1 / 5, 1 / 5, 1 / 5),
    "C7": ("M", -1 / 5, 0, 0), "T10": ("M", -1 / 5, 0, -1 / 5),
    "LKNE": ("LKNE", 0, 0, 0), "LANK": ("LANK", 0, 0, 0),
    "LMT5": ("LANK", 1 / 5, 0, -1 / 5), "LTOE": ("LANK", 1 / 2, -1 / 5, -1 / 5),
    "RKNE": ("RKNE", 0, 0, 0), "RANK": ("RANK", 0, 0, 0),
    "RMT5": ("RANK", 1 / 5, 0, -1 / 5), "RTOE": ("RANK", 1 / 2, 1 / 5, -1 / 5),
    "LSHO": ("LSHO", 0, 0, 0), "LELB": ("LELB", 0, 0, 0),
    "LWRA": ("LWRI", 1 / 5, 0, 0), "LWRB": ("LWRI", -1 / 5, 0, 0),
    "RSHO": ("RSHO", 0, 0, 0), "RELB": ("RELB", 0, 0, 0),
    "RWRA": ("RWRI", 1 / 5, 0, 0), "RWRB": ("RWRI", -1 / 5, 0, 0),
}
# Fingers extend the forearm by a fifth: C + (C - B)/5, independent of axes.
_FINGERS: dict[str, tuple[str, str]] = {"LFIN": ("LWRI", "LELB"), "RFIN": ("RWRI", "RELB")}

MM_PER_UNIT: dict[str, float] = {"mm": 1.0, "cm": 10.0, "m": 1000.0}
"""Millimetres in each length unit marker files are written in (C3D POINT:UNITS, TRC Units, BVH)."""


@dataclass(frozen=True)
class MarkerMotion:
    """Marker trajectories, as read from or written to a CSM file.

    markers : marker names in file order.
    frames : (F,) int frame numbers.
    points : (F, M, 3) float64 millimetres, NaN where a marker dropped out.
    rate : frames per second.
    residuals : (F, M) how far off each point may be (Chromocap: reprojection error, pixels), or None.
    """

    markers: tuple[str, ...]
    frames: np.ndarray
    points: np.ndarray
    rate: float
    residuals: np.ndarray | None = None

    def marker(self, name: str) -> np.ndarray:
        """(F, 3) trajectory of the marker called `name`."""
        try:
            return self.points[:, self.markers.index(name)]
        except ValueError:
            raise KeyError(f"no marker {name!r} in this motion") from None


def _body_axes(joints: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forward, left and up unit vectors (F, 3) of the actor from the joints.

    Left runs from the right to the left shoulder; up is the hip-to-shoulder
    direction made perpendicular to it; forward = left x up.
    """
    left_sho, right_sho = joints[:, JOINT_INDEX["LSHO"]], joints[:, JOINT_INDEX["RSHO"]]
    hips = (joints[:, JOINT_INDEX["LHIP"]] + joints[:, JOINT_INDEX["RHIP"]]) / 2
    left = left_sho - right_sho
    left /= np.linalg.norm(left, axis=-1, keepdims=True)
    trunk = (left_sho + right_sho) / 2 - hips
    up = trunk - np.sum(trunk * left, -1, keepdims=True) * left
    up /= np.linalg.norm(up, axis=-1, keepdims=True)
    forward = np.cross(left, up)
    return forward, left, up


def derive_markers(joints: np.ndarray, derivation: str = "body") -> np.ndarray:
    """The thirty CSM markers from the twelve joints.

    Parameters
    ----------
    joints : (F, 12, 3) millimetres in `skeleton.JOINTS` order, NaN where missing.
    derivation : "paper" offsets along the world axes exactly as the thesis
        (right only while the actor faces +X); "body" offsets along the actor's
        own forward/left/up axes, equal to "paper" for an upright actor facing +X.

    Returns
    -------
    (F, 30, 3) millimetres in `CSM_MARKERS` order; NaN where an input is missing.
    """
    if derivation not in DERIVATIONS:
        raise ValueError(f"derivation must be one of {DERIVATIONS}, not {derivation!r}")
    joints = np.asarray(joints, float)
    frames = joints.shape[0]
    left_sho, right_sho = joints[:, JOINT_INDEX["LSHO"]], joints[:, JOINT_INDEX["RSHO"]]
    width = np.linalg.norm(left_sho - right_sho, axis=-1)
    mid = (left_sho + right_sho) / 2
    if derivation == "paper":
        signed = np.where(left_sho[:, 1] >= right_sho[:, 1], width, -width)
        axes = np.broadcast_to(np.eye(3), (frames, 3, 3))
        scale = signed
    else:
        with np.errstate(invalid="ignore", divide="ignore"):
            axes = np.stack(_body_axes(joints), axis=1)
        scale = width
    out = np.empty((frames, len(CSM_MARKERS), 3))
    for m, name in enumerate(CSM_MARKERS):
        if name in _FINGERS:
            wrist, elbow = _FINGERS[name]
            c, b = joints[:, JOINT_INDEX[wrist]], joints[:, JOINT_INDEX[elbow]]
            out[:, m] = c + (c - b) / 5
            continue
        base_name, f, lft, u = _OFFSETS[name]
        base = mid if base_name == "M" else joints[:, JOINT_INDEX[base_name]]
        coeff = np.array([f, lft, u])
        if not coeff.any():
            out[:, m] = base
            continue
        offset = np.einsum("k,fkd->fd", coeff, axes) * scale[:, None]
        out[:, m] = base + offset
    return out


JOINT_MARKERS: dict[str, tuple[tuple[str, ...], ...]] = {
    **{joint: ((joint,),) for joint in ("LSHO", "LELB", "RSHO", "RELB", "LKNE", "LANK", "RKNE", "RANK")},
    "LWRI": (("LWRI",), ("LWRA", "LWRB")), "RWRI": (("RWRI",), ("RWRA", "RWRB")),
    "LHIP": (("LHIP",), ("LFWT", "LBWT")), "RHIP": (("RHIP",), ("RFWT", "RBWT")),
}
"""Where each of the twelve joints is in a marker set: the first of these groups of markers present, averaged
(a joint's own name, then the Vicon / Character Studio markers around it)."""


def joints_from_markers(motion: MarkerMotion) -> np.ndarray:
    """(F, 12, 3) millimetres of the twelve joints in `skeleton.JOINTS` order from a marker recording
    (see `JOINT_MARKERS`); ValueError naming the joints no marker group gives."""
    from chromocap.core.skeleton import JOINTS

    columns, missing = [], []
    for joint in JOINTS:
        group = next((g for g in JOINT_MARKERS[joint] if all(n in motion.markers for n in g)), None)
        if group is None:
            missing.append(f"{joint} ({' or '.join('+'.join(g) for g in JOINT_MARKERS[joint])})")
            continue
        columns.append(np.mean([motion.marker(n) for n in group], axis=0))
    if missing:
        raise ValueError(f"no markers for the joints {', '.join(missing)}")
    return np.stack(columns, axis=1)


def format_csm(
    markers: tuple[str, ...], points: np.ndarray, rate: float, first_frame: int = 1,
    filename: str = "capture.csm", actor: str = "Chromocap", comments: str = "",
    stamp: datetime | None = None,
) -> str:
    """CSM text for marker trajectories, one frame per line, CRLF line ends.

    points : (F, M, 3) millimetres, NaN written as DROPOUT (the whole marker).
    """
    stamp = stamp or datetime.now()
    lines = [
        f"$Filename {filename}",
        f"$Date {stamp:%Y-%m-%d}",
        f"$Time {stamp:%p %I:%M:%S}",
        f"$Actor {actor}",
        "$Comments",
        comments or "Motion capture data from Chromocap",
        "",
        f"$FirstFrame {first_frame}",
        f"$LastFrame {first_frame + len(points) - 1}",
        f"$Rate {rate:.3f}",
        "",
        "$Order",
        " ".join(markers) + " ",
        "",
        "$Points",
    ]
    rows = format_rows(np.asarray(points, float).reshape(len(points), -1), 3, " ", DROPOUT, group=3,
                       group_separator="  ")
    lines.extend(f"{first_frame + i}  {row}" for i, row in enumerate(rows))
    return "\r\n".join(lines) + "\r\n"


_NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def parse_csm(text: str, source: str | Path = "<csm>") -> MarkerMotion:
    """Parse CSM text: header fields, `$Order` names, `$Points` rows.

    Reading stops after the `$LastFrame` row, so stale data and NUL padding
    after it are ignored. DROPOUT tokens become NaN markers.
    """
    text = text.replace("\x00", "")
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    header: dict[str, str] = {}
    markers: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i].strip()
        i += 1
        if not line.startswith("$"):
            continue
        key, _, value = line.partition(" ")
        key = key[1:].lower()
        if key == "order":
            # Names may follow on the same line or wrap over the next lines.
            markers = value.split()
            while i < len(lines) and lines[i].strip() and not lines[i].lstrip().startswith("$"):
                markers.extend(lines[i].split())
                i += 1
        elif key == "points":
            break
        else:
            header[key] = value.strip()
    if not markers:
        raise FormatError("no $Order line with marker names", source)
    try:
        rate = float(header.get("rate", "30"))
        last_frame = int(header["lastframe"]) if "lastframe" in header else None
    except ValueError as exc:
        raise FormatError(f"bad header value ({exc})", source) from None
    expected = 3 * len(markers)
    frames, rows = [], []
    values: list[float] = []
    for line in lines[i:]:
        tokens = line.split()
        if not tokens:
            continue
        if not values and len(rows) == len(frames):
            if not _NUMBER.match(tokens[0]) or "." in tokens[0]:
                continue  # a line fragment without a frame number (stale data)
            frames.append(int(tokens[0]))
            tokens = tokens[1:]
        for token in tokens:
            if token.upper() == DROPOUT:
                values.extend([math.nan] * 3)
            elif _NUMBER.match(token):
                values.append(float(token))
            else:
                raise FormatError(f"frame {frames[-1]}: unexpected token {token!r}", source)
        if len(values) > expected:
            raise FormatError(f"frame {frames[-1]} has {len(values)} values, {expected} expected", source)
        if len(values) == expected:
            rows.append(values)
            values = []
            if last_frame is not None and frames[-1] >= last_frame:
                break
    if len(frames) > len(rows):
        if not rows or last_frame is None or frames[-1] <= last_frame:
            raise FormatError(f"frame {frames[-1]} is cut short ({len(values)} of {expected} values)", source)
        frames.pop()
    if not rows:
        raise FormatError("no frames after $Points", source)
    points = np.array(rows, float).reshape(len(rows), len(markers), 3)
    return MarkerMotion(tuple(markers), np.array(frames, int), points, rate)


def read_csm(path: str | Path) -> MarkerMotion:
    """Read a CSM file (see `parse_csm`)."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("latin-1")
    except OSError as exc:
        raise FormatError(f"cannot read ({exc.strerror})", path) from None
    return parse_csm(text, path)
