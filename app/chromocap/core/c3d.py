"""C3D files (the biomechanics standard) through the `c3d` package: points in millimetres with residuals,
no analogs.

C3D keeps a point's residual in one byte, in steps of |POINT:SCALE|: Chromocap
writes the reprojection error in steps of `RESIDUAL_STEP_PX` pixels (so up to
255 steps, 5.1 px), 0 where it is not known, and -1 for a missing point, as
readers expect. The first frame number is kept (C3D counts from 1).
"""

from __future__ import annotations

import io
import warnings
from pathlib import Path

import numpy as np

from chromocap.core.csm import MM_PER_UNIT, MarkerMotion
from chromocap.errors import FormatError

RESIDUAL_STEP_PX = 0.02
"""Resolution of the residuals written (POINT:SCALE = -this: floats, with residuals in these steps)."""


def c3d_bytes(motion: MarkerMotion) -> bytes:
    """The bytes of a C3D file holding `motion` (frames numbered as in `motion.frames`, from 1)."""
    import c3d

    writer = c3d.Writer(point_rate=float(motion.rate), point_scale=-RESIDUAL_STEP_PX, point_units="mm")
    writer.set_point_labels(list(motion.markers))
    writer.set_start_frame(max(int(motion.frames[0]), 1) if len(motion.frames) else 1)
    count, markers = motion.points.shape[:2]
    seen = np.isfinite(motion.points).all(axis=-1)
    residuals = np.zeros((count, markers)) if motion.residuals is None else np.nan_to_num(motion.residuals, nan=0.0)
    # A residual beyond the byte's range is kept at its largest value rather than wrapping round.
    residuals = np.clip(residuals, 0.0, 255 * RESIDUAL_STEP_PX)
    analog = np.zeros((0, 0), np.float32)
    for f in range(count):
        rows = np.zeros((markers, 5), np.float32)
        rows[:, :3] = np.where(seen[f, :, None], motion.points[f], 0.0)
        rows[:, 3] = np.where(seen[f], residuals[f], -1.0)
        writer.add_frames((rows, analog))
    handle = io.BytesIO()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "no analog data found": none is meant to be there
        writer.write(handle)
    return handle.getvalue()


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
    import c3d

    path = Path(path)
    if not path.is_file():
        raise FormatError("file not found", path)
    short = _missing_bytes(path)
    if short:
        raise FormatError(f"cut short: {short} bytes of the frames its header promises are missing", path)
    try:
        with warnings.catch_warnings(), open(path, "rb") as handle:
            warnings.simplefilter("ignore")  # "no analog data found": none is expected
            reader = c3d.Reader(handle)
            labels = tuple(str(label).strip() for label in reader.point_labels)
            units_param = reader.get("POINT:UNITS")
            units = units_param.string_value.strip().lower() if units_param is not None else "mm"
            rate, first = float(reader.point_rate), int(reader.first_frame)
            frames = [points[:, :4].copy() for _, points, _ in reader.read_frames()]
    except Exception as exc:  # noqa: BLE001 (the reader raises assertions and struct errors on a damaged file)
        raise FormatError(f"not a readable C3D file ({exc or type(exc).__name__}; damaged?)", path) from None
    if not frames:
        raise FormatError("holds no frames", path)
    scale = MM_PER_UNIT.get(units)
    if scale is None:
        raise FormatError(f"POINT:UNITS is {units!r}; mm, cm or m expected", path)
    data = np.stack(frames)[:, : len(labels)]
    missing = data[..., 3] < 0
    points = data[..., :3] * scale
    points[missing] = np.nan
    residuals = np.where(missing, np.nan, data[..., 3])
    return MarkerMotion(labels, first + np.arange(len(data)), points, round(rate, 3), residuals)
