"""OpenSim marker files (TRC, "track row column"): writing and reading.

The layout OpenSim's TRCFileAdapter reads: a `PathFileType` line, the names
and values of DataRate, CameraRate, NumFrames, NumMarkers, Units,
OrigDataRate, OrigDataStartFrame, OrigNumFrames, then `Frame#`, `Time` and
the marker names (each over three columns), the X1 Y1 Z1 ... line, a blank
line, and one tab-separated row per frame with empty cells where a marker is
missing.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from chromocap.core.csm import MM_PER_UNIT, MarkerMotion
from chromocap.core.numbers import format_rows
from chromocap.errors import FormatError

HEADER_KEYS = ("DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units", "OrigDataRate",
               "OrigDataStartFrame", "OrigNumFrames")

Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
"""Chromocap's world (Z up) to OpenSim's (Y up, X forward): x' = x, y' = z, z' = -y."""


def format_trc(motion: MarkerMotion, filename: str = "capture.trc", y_up: bool = False) -> str:
    """TRC text for `motion` (millimetres). With `y_up`, points are turned into OpenSim's Y-up frame."""
    points = motion.points @ Z_UP_TO_Y_UP.T if y_up else motion.points
    count, markers = points.shape[:2]
    first = int(motion.frames[0]) if count else 1
    rate = f"{motion.rate:.6g}"
    lines = [
        f"PathFileType\t4\t(X/Y/Z)\t{filename}",
        "\t".join(HEADER_KEYS),
        "\t".join([rate, rate, str(count), str(markers), "mm", rate, str(first), str(count)]),
        "\t".join(["Frame#", "Time"] + [f"{name}\t\t" for name in motion.markers]).rstrip("\t"),
        "\t\t" + "\t".join(f"{axis}{m + 1}" for m in range(markers) for axis in "XYZ"),
        "",
    ]
    rows = format_rows(np.asarray(points, float).reshape(len(points), -1), 5, "\t")
    for frame, row in zip(np.asarray(motion.frames).tolist(), rows, strict=True):
        lines.append(f"{int(frame)}\t{(int(frame) - first) / motion.rate:.6f}\t{row}")
    return "\n".join(lines) + "\n"


def parse_trc(text: str, source: str | Path = "<trc>") -> MarkerMotion:
    """Read TRC text into millimetres (metres and centimetres are scaled); FormatError names the line.

    Points stay in the file's own axes.
    """
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    if len(lines) < 5 or not lines[0].startswith("PathFileType"):
        raise FormatError("line 1: not a TRC file (it must start with PathFileType)", source)
    keys = lines[1].split("\t")
    values = lines[2].split("\t")
    header = {k.strip(): v.strip() for k, v in zip(keys, values, strict=False)}
    for needed in ("DataRate", "NumMarkers", "Units"):
        if needed not in header:
            raise FormatError(f"line 2: no {needed} field", source)
    try:
        rate = float(header["DataRate"])
        count = int(header["NumMarkers"])
    except ValueError:
        raise FormatError("line 3: DataRate and NumMarkers must be numbers", source) from None
    scale = MM_PER_UNIT.get(header["Units"].lower())
    if scale is None:
        raise FormatError(f"line 3: unknown Units {header['Units']!r} (mm, cm or m)", source)
    names = [n.strip() for n in lines[3].split("\t")[2:] if n.strip()]
    if len(names) != count:
        raise FormatError(f"line 4: {len(names)} marker names but NumMarkers is {count}", source)
    frames, rows = [], []
    for number, line in enumerate(lines[5:], start=6):
        if not line.strip():
            continue
        cells = line.split("\t")
        while len(cells) > 2 + 3 * count and not cells[-1].strip():
            cells.pop()  # a trailing tab
        if len(cells) != 2 + 3 * count:
            raise FormatError(f"line {number}: {len(cells)} columns, {2 + 3 * count} expected "
                              f"(Frame#, Time and X Y Z of {count} markers)", source)
        try:
            frames.append(int(float(cells[0])))
            rows.append([float(c) if c.strip() else math.nan for c in cells[2:]])
        except ValueError:
            raise FormatError(f"line {number}: not a number where one is expected", source) from None
    if not rows:
        raise FormatError("no frames", source)
    points = np.array(rows).reshape(len(rows), count, 3) * scale
    return MarkerMotion(tuple(names), np.array(frames), points, rate)


def read_trc(path: str | Path) -> MarkerMotion:
    """Read a TRC file (see `parse_trc`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise FormatError(f"cannot read ({exc.strerror})", path) from None
    return parse_trc(text, path)
