"""Creating a session folder from recordings, a calibration and a marker set."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from chromocap.core.camera import Camera, fit_paper_focal_length, ring_layout
from chromocap.errors import CalibrationError, SessionError
from chromocap.session.calibration import load_calibration, save_calibration
from chromocap.session.demo import DEMO_DISTORTION, DEMO_FOCAL_PX
from chromocap.session.session import CameraEntry, Session, default_markers, load_session
from chromocap.session.video import VideoSource


@dataclass(frozen=True)
class CalibrationChoice:
    """Where the cameras come from: a calibration.toml file, or a preset ring of cameras
    ("thesis": the thesis' 808 px lens; "wide": the demo's 560 px lens aimed slightly down)."""

    kind: str
    path: Path | None = None


def _preset(kind: str, count: int, size: tuple[int, int]) -> list[Camera]:
    if kind == "thesis":
        return ring_layout(fit_paper_focal_length() * size[0] / 640.0, count=count, size=size)
    if kind == "wide":
        return ring_layout(DEMO_FOCAL_PX * size[0] / 640.0, count=count, size=size, aim_height_mm=950.0,
                           distortion=np.array(DEMO_DISTORTION))
    raise ValueError(f"unknown camera preset {kind!r}")


def create_session(
    folder: Path, name: str, fps: float, recordings: list[Path], cameras: CalibrationChoice,
    markers_from: Path | None = None,
) -> Session:
    """Write session.toml (and calibration.toml for a preset) into `folder`.

    Recordings are stored relative to the folder where they lie inside it.
    Raises a ChromocapError naming the file and the problem.
    """
    if len(recordings) < 2:
        raise SessionError("choose at least two recordings, one per camera", folder)
    sizes = []
    for path in recordings:
        with VideoSource(path) as video:
            sizes.append(video.size)
    folder.mkdir(parents=True, exist_ok=True)
    if cameras.kind == "file":
        if cameras.path is None:
            raise CalibrationError("choose a calibration file", folder)
        calibrated = load_calibration(cameras.path)
        if len(calibrated) < len(recordings):
            raise CalibrationError(
                f"has {len(calibrated)} cameras for {len(recordings)} recordings", cameras.path)
        calibrated = calibrated[: len(recordings)]
        target = folder / "calibration.toml"
        if cameras.path.resolve() != target.resolve():
            save_calibration(target, calibrated)
    else:
        if len(set(sizes)) != 1:
            raise SessionError("a preset rig needs recordings of one size", folder)
        calibrated = _preset(cameras.kind, len(recordings), sizes[0])
        save_calibration(folder / "calibration.toml", calibrated)
    for path, size, cam in zip(recordings, sizes, calibrated, strict=True):
        if size != cam.size:
            raise SessionError(f"{path.name} is {size[0]}x{size[1]} but camera {cam.name!r} is "
                               f"{cam.size[0]}x{cam.size[1]}", folder)
    markers = load_session(markers_from).markers if markers_from is not None else default_markers()

    def relative(path: Path) -> str:
        try:
            return Path(os.path.relpath(path.resolve(), folder.resolve())).as_posix()
        except ValueError:  # another drive on Windows
            return str(path.resolve())

    entries = tuple(CameraEntry(cam.name, relative(path), 0) for path, cam in zip(recordings, calibrated, strict=True))
    session = Session(folder, name, float(fps), "calibration.toml", entries, markers)
    session.save()
    return session
