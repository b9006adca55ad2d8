"""Creating a session folder from recordings, a calibration and a marker set."""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from pathlib import Path

from chromocap.core.camera import RingRig
from chromocap.errors import CalibrationError, SessionError
from chromocap.session.calibration import calibration_toml, load_calibration
from chromocap.session.files import backup_and_write, write_text_atomic
from chromocap.session.session import SESSION_FILE, CameraEntry, Session, default_markers, load_session
from chromocap.session.video import VideoSource


@dataclass(frozen=True)
class CalibrationChoice:
    """Where the cameras come from: a calibration.toml file (`path`), or a ring of
    cameras described by hand (`rig`, see `core.camera.PRESET_RIGS` for the presets)."""

    path: Path | None = None
    rig: RingRig | None = None


def recording_fps(path: Path) -> float | None:
    """The frame rate a video's header gives, or None (image folders, headers that do not say)."""
    with VideoSource(path) as video:
        return video.fps if video.fps > 0 else None


def holds_session(folder: Path) -> bool:
    """Whether `folder` already holds a session (whose files `create_session` would replace)."""
    return (folder / SESSION_FILE).exists()


def create_session(
    folder: Path, name: str, fps: float, recordings: list[Path], cameras: CalibrationChoice,
    markers_from: Path | None = None,
) -> Session:
    """Write session.toml and calibration.toml into `folder`.

    Recordings are stored relative to the folder where they lie inside it. A
    session.toml or calibration.toml already there is kept as `.bak`
    (numbered when taken). Raises a ChromocapError naming the file and the problem.
    """
    if len(recordings) < 2:
        raise SessionError("choose at least two recordings, one per camera", folder)
    sizes = []
    for path in recordings:
        with VideoSource(path) as video:
            sizes.append(video.size)
    if cameras.path is not None:
        calibrated = load_calibration(cameras.path)
        if len(calibrated) < len(recordings):
            raise CalibrationError(
                f"has {len(calibrated)} cameras for {len(recordings)} recordings", cameras.path)
        calibrated = calibrated[: len(recordings)]
    elif cameras.rig is not None:
        if len(set(sizes)) != 1:
            raise SessionError("a rig described by hand needs recordings of one size", folder)
        calibrated = replace(cameras.rig, count=len(recordings)).cameras(sizes[0])
    else:
        raise CalibrationError("choose a calibration file or describe the rig", folder)
    for path, size, cam in zip(recordings, sizes, calibrated, strict=True):
        if size != cam.size:
            raise SessionError(f"{path.name} is {size[0]}x{size[1]} but camera {cam.name!r} is "
                               f"{cam.size[0]}x{cam.size[1]}", folder)
    markers = load_session(markers_from).markers if markers_from is not None else default_markers()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SessionError(f"cannot create the folder ({exc.strerror})", folder) from None

    def relative(path: Path) -> str:
        try:
            return Path(os.path.relpath(path.resolve(), folder.resolve())).as_posix()
        except ValueError:  # another drive on Windows
            return str(path.resolve())

    target = folder / "calibration.toml"
    if cameras.path is None or cameras.path.resolve() != target.resolve():
        text = calibration_toml(calibrated)
        backup_and_write(target, lambda p: write_text_atomic(p, text))
    entries = tuple(CameraEntry(cam.name, relative(path), 0) for path, cam in zip(recordings, calibrated, strict=True))
    session = Session(folder, name, float(fps), "calibration.toml", entries, markers)
    session.save(backup=True)
    return session
