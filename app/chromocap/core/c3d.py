"""C3D files (the biomechanics standard) through ezc3d: points in millimetres with residuals, no analogs.

Readers expect a residual of -1 for a missing point and a residual of 0 or
more for a measured one; Chromocap writes the reprojection error in pixels
there (0 where not known). The first frame number is kept: C3D counts from 1.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from chromocap.core.csm import MarkerMotion
from chromocap.errors import FormatError

UNIT_SCALE = {"mm": 1.0, "cm": 10.0, "m": 1000.0}


def c3d_bytes(motion: MarkerMotion) -> bytes:
    """The bytes of a C3D file holding `motion` (frames numbered as in `motion.frames`, from 1)."""
    import ezc3d

    count, markers = motion.points.shape[:2]
    c3d = ezc3d.c3d()
    point = c3d["parameters"]["POINT"]
    point["RATE"]["value"] = [float(motion.rate)]
    point["LABELS"]["value"] = tuple(motion.markers)
    point["DESCRIPTIONS"]["value"] = tuple("" for _ in motion.markers)
    point["UNITS"]["value"] = ["mm"]
    data = np.ones((4, markers, count))
    data[:3] = motion.points.transpose(2, 1, 0)
    missing = ~np.isfinite(motion.points).all(axis=-1).T  # (M, F)
    data[:3, missing] = np.nan
    residuals = np.zeros((1, markers, count))
    if motion.residuals is not None:
        residuals[0] = np.nan_to_num(motion.residuals.T, nan=0.0)
    residuals[0, missing] = -1.0
    c3d["data"]["points"] = data
    c3d["data"]["meta_points"] = {"residuals": residuals}
    c3d["header"]["points"]["first_frame"] = max(int(motion.frames[0]) - 1, 0) if count else 0
    handle, name = tempfile.mkstemp(suffix=".c3d")
    os.close(handle)
    try:
        c3d.write(name)
        return Path(name).read_bytes()
    finally:
        os.unlink(name)


def _missing_bytes(path: Path) -> int:
    """How many bytes shorter the file is than its header's frame count promises (0 when complete).

    The C3D header (intel byte order) gives the points per frame, analog samples per frame, first and last
    frame, the scale (negative: floats) and the first block of the data.
    """
    header = path.read_bytes()[:512]
    if len(header) < 512:
        raise FormatError(f"cut short inside its 512-byte header ({len(header)} bytes; or not a C3D file)", path)
    if header[1] != 0x50:
        raise FormatError("not a C3D file (its second byte is not the C3D key 0x50)", path)
    points, analogs, first, last = np.frombuffer(header[2:10], "<u2")
    scale = float(np.frombuffer(header[12:16], "<f4")[0])
    data_block = int(np.frombuffer(header[16:18], "<u2")[0])
    word = 4 if scale < 0 else 2
    frames = max(int(last) - int(first) + 1, 0)
    expected = (data_block - 1) * 512 + frames * (4 * int(points) + int(analogs)) * word
    return max(expected - path.stat().st_size, 0)


def read_c3d(path: str | Path) -> MarkerMotion:
    """Read the points of a C3D file into millimetres; FormatError naming the file if it cannot be read."""
    import ezc3d

    path = Path(path)
    if not path.is_file():
        raise FormatError("file not found", path)
    short = _missing_bytes(path)
    if short:
        raise FormatError(f"cut short: {short} bytes of the frames its header promises are missing", path)
    try:
        c3d = ezc3d.c3d(str(path))
    except Exception as exc:  # noqa: BLE001 (ezc3d raises plain RuntimeError/IndexError on a damaged file)
        raise FormatError(f"not a readable C3D file ({exc or type(exc).__name__}: cut short or damaged?)",
                          path) from None
    point = c3d["parameters"]["POINT"]
    labels = tuple(str(v).strip() for v in point["LABELS"]["value"])
    data = np.asarray(c3d["data"]["points"], float)
    count = data.shape[2]
    expected = c3d["header"]["points"]["last_frame"] - c3d["header"]["points"]["first_frame"] + 1
    if count == 0 or count < expected:
        raise FormatError(f"holds {count} of the {expected} frames its header promises (cut short?)", path)
    units = str(point["UNITS"]["value"][0]).strip().lower() if point["UNITS"]["value"] else "mm"
    scale = UNIT_SCALE.get(units)
    if scale is None:
        raise FormatError(f"POINT:UNITS is {units!r}; mm, cm or m expected", path)
    points = data[:3].transpose(2, 1, 0)[:, : len(labels)] * scale
    residuals = np.asarray(c3d["data"]["meta_points"]["residuals"], float)[0].T[:, : len(labels)]
    points[residuals < 0] = np.nan
    residuals = np.where(residuals < 0, np.nan, residuals)
    rate = float(point["RATE"]["value"][0]) if len(point["RATE"]["value"]) else float(
        c3d["header"]["points"]["frame_rate"])
    rate = round(rate, 3)  # stored as a 32-bit float: 30 comes back as 29.99999
    first = int(c3d["header"]["points"]["first_frame"]) + 1
    return MarkerMotion(labels, first + np.arange(count), points, rate, residuals)
