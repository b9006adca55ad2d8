"""calibration.toml in aniposelib's layout: one `[cam_N]` table per camera.

Each table has `name`, `size = [width, height]`, `matrix` (3x3), `distortions`
(k1 k2 p1 p2 k3), `rotation` (Rodrigues) and `translation` (millimetres), a
world point X mapping to camera coordinates ``R @ X + t``. Camera order is the
order the tables are written in, so `cam_10` follows `cam_9`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from chromocap.core.camera import Camera
from chromocap.errors import CalibrationError
from chromocap.session.files import dumps_toml, read_toml, write_text_atomic


def _array(table: dict[str, Any], key: str, shape: tuple[int, ...], where: str, path: Path) -> np.ndarray:
    if key not in table:
        raise CalibrationError(f"[{where}] has no {key!r}", path)
    try:
        value = np.asarray(table[key], dtype=float)
    except (TypeError, ValueError):
        raise CalibrationError(f"[{where}] {key} is not a list of numbers", path) from None
    if key == "distortions" and value.ndim == 1 and value.size <= 5:
        padded = np.zeros(5)
        padded[: value.size] = value
        value = padded
    if value.shape != shape:
        raise CalibrationError(f"[{where}] {key} has shape {value.shape}, expected {shape}", path)
    if not np.all(np.isfinite(value)):
        raise CalibrationError(f"[{where}] {key} holds a non-finite number", path)
    return value


def cameras_from_toml(data: dict[str, Any], path: Path) -> list[Camera]:
    """Cameras from parsed calibration.toml data (tables in file order)."""
    cameras = []
    for key, table in data.items():
        if key == "metadata" or not isinstance(table, dict):
            continue
        name = str(table.get("name", key))
        size = _array(table, "size", (2,), key, path)
        if np.any(size <= 0) or np.any(size != np.round(size)):
            raise CalibrationError(f"[{key}] size must be two positive whole numbers", path)
        cameras.append(
            Camera(
                name, (int(size[0]), int(size[1])),
                _array(table, "matrix", (3, 3), key, path),
                _array(table, "distortions", (5,), key, path),
                _array(table, "rotation", (3,), key, path),
                _array(table, "translation", (3,), key, path),
            )
        )
    if not cameras:
        raise CalibrationError("no camera tables ([cam_0], [cam_1], ...)", path)
    names = [c.name for c in cameras]
    if len(set(names)) != len(names):
        raise CalibrationError("two cameras share a name", path)
    return cameras


def load_calibration(path: str | Path) -> list[Camera]:
    """Read calibration.toml; CalibrationError names the file and the problem."""
    path = Path(path)
    return cameras_from_toml(read_toml(path, CalibrationError), path)


def calibration_toml(cameras: Sequence[Camera], error: float | None = None,
                     metadata: dict[str, Any] | None = None) -> str:
    """calibration.toml text for `cameras` (aniposelib's layout); `metadata` adds to its [metadata] table
    (aniposelib reads `adjusted` and `error` there and ignores the rest)."""
    data: dict[str, Any] = {}
    for i, cam in enumerate(cameras):
        data[f"cam_{i}"] = {
            "name": cam.name,
            "size": [int(cam.size[0]), int(cam.size[1])],
            "matrix": cam.matrix.tolist(),
            "distortions": cam.distortion.tolist(),
            "rotation": cam.rotation.tolist(),
            "translation": cam.translation.tolist(),
        }
    data["metadata"] = {"adjusted": metadata is not None, "error": 0.0 if error is None else float(error),
                        **(metadata or {})}
    return dumps_toml(data)


def save_calibration(path: str | Path, cameras: Sequence[Camera], error: float | None = None) -> None:
    """Write calibration.toml atomically."""
    write_text_atomic(path, calibration_toml(cameras, error))
