"""`chromocap calibrate`: the rig from the footage in SESSION/calibration/ (SPEC 5).

Steps, each alone or all whose footage exists, in this order:
intrinsics (a board near each camera), extrinsics (a two-ball wand seen by all
cameras at once), floor (an L-frame of three balls lying still on the floor).
The result replaces calibration.toml (the previous file kept as .bak), with
`[metadata]` saying how and when it was made, and a report (text and picture)
is written beside the footage.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from chromocap.core.blobs import Blobs, CameraGates, detect_blobs
from chromocap.core.board import COVERAGE_GRID, BoardError, BoardSpec, Lens, calibrate_lens, find_corners
from chromocap.core.camera import Camera
from chromocap.core.floor import FloorError, floor_frame, move_world
from chromocap.core.skeleton import COLOURS, colour_name
from chromocap.core.triangulation import triangulate
from chromocap.core.wand import WandError, WandFit, calibrate_wand
from chromocap.errors import CalibrationError, ChromocapError, VideoError
from chromocap.session.calibration import calibration_toml
from chromocap.session.files import backup_and_write, write_text_atomic
from chromocap.session.session import Session
from chromocap.session.video import IMAGE_SUFFIXES, VideoSource

CALIBRATION_FOLDER = "calibration"
STEPS = ("intrinsics", "extrinsics", "floor")
FOOTAGE_KINDS = {"intrinsics": "board", "extrinsics": "wand", "floor": "floor"}
"""Step -> the footage it reads: calibration/<camera>.<kind>.avi (or an image folder)."""
VIDEO_SUFFIXES = (".avi", ".mp4", ".mov", ".mkv", ".m4v", ".webm")
BOARD_FRAME_STEP = 1
"""Every board frame is looked at (near-duplicates of a kept view are dropped afterwards)."""
DOMINANT_AREA = 3.0
"""Two blobs of a wand colour in one frame: the larger is the ball only when it is this many times larger."""

RESIDUAL_ENLARGEMENT = 20.0
"""Wand residuals are drawn this many times longer in the report picture, to be seen at all."""

Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class RigSettings:
    """The `[calibration.*]` tables of session.toml, with SPEC 5's defaults."""

    board: BoardSpec = BoardSpec()
    wand_colours: tuple[int, int] = (COLOURS.index("red") + 1, COLOURS.index("blue") + 1)
    wand_mm: float = 500.0
    floor_colours: tuple[int, int, int] = (COLOURS.index("red") + 1, COLOURS.index("green") + 1,
                                           COLOURS.index("blue") + 1)
    ball_mm: float = 50.0

    @classmethod
    def from_session(cls, session: Session) -> RigSettings:
        """Read the session's `[calibration.*]` tables; CalibrationError naming session.toml on a bad value."""
        tables = session.rig_calibration
        try:
            board = tables.get("board", {})
            spec = BoardSpec(
                type=str(board.get("type", "charuco")), squares=tuple(int(v) for v in board.get("squares", (7, 5))),
                square_mm=float(board.get("square_mm", 120.0)), marker_mm=float(board.get("marker_mm", 90.0)),
                dictionary=str(board.get("dictionary", "DICT_4X4_50")))
            wand = tables.get("wand", {})
            wand_colours = tuple(COLOURS.index(colour_name(c)) + 1 for c in wand.get("colours", ("red", "blue")))
            floor = tables.get("floor", {})
            floor_colours = tuple(COLOURS.index(colour_name(floor.get(k, d))) + 1
                                  for k, d in (("origin", "red"), ("x_axis", "green"), ("y_axis", "blue")))
            settings = cls(spec, wand_colours, float(wand.get("length_mm", 500.0)), floor_colours,
                           session.ball_diameter_mm)
        except (TypeError, ValueError) as exc:
            raise CalibrationError(f"[calibration]: {exc}", session.path) from None
        if len(settings.wand_colours) != 2 or len(set(settings.wand_colours)) != 2:
            raise CalibrationError("[calibration.wand] colours must be two different colours", session.path)
        if len(set(settings.floor_colours)) != 3:
            raise CalibrationError("[calibration.floor] needs three different colours", session.path)
        if settings.wand_mm <= 0 or settings.ball_mm <= 0:
            raise CalibrationError("[calibration] lengths must be positive", session.path)
        return settings


def footage(session: Session, camera: str, step: str) -> Path | None:
    """The footage of one camera for one step: calibration/<camera>.<kind>.<video or image folder>."""
    kind = FOOTAGE_KINDS[step]
    folder = session.folder / CALIBRATION_FOLDER
    if not folder.is_dir():
        return None
    stem = f"{camera}.{kind}"
    for path in sorted(folder.iterdir()):
        if path.name == stem and path.is_dir() and any(p.suffix.lower() in IMAGE_SUFFIXES for p in path.iterdir()):
            return path
        if path.is_file() and path.stem == stem and path.suffix.lower() in VIDEO_SUFFIXES:
            return path
    return None


@dataclass
class CalibrationReport:
    """What each step measured, for the terminal, the report file and `[metadata]`."""

    lines: list[str] = field(default_factory=list)
    metadata: dict[str, Any] = field(default_factory=dict)
    lenses: dict[str, Lens] = field(default_factory=dict)
    wand: WandFit | None = None
    wand_pixels: np.ndarray | None = None

    def say(self, line: str) -> None:
        self.lines.append(line)


def _frames(path: Path, step: int = 1, offset: int = 0):
    """(video frame index, BGR frame) of a recording, every `step`-th from `offset` on."""
    with VideoSource(path) as video:
        for index, frame in video.frames(max(0, offset)):
            if (index - offset) % step == 0:
                yield index, frame


def _intrinsics(session: Session, cameras: list[Camera], settings: RigSettings, report: CalibrationReport,
                progress: Progress | None) -> list[Camera]:
    out = []
    for c, cam in enumerate(cameras):
        path = footage(session, cam.name, "intrinsics")
        if path is None:
            out.append(cam)
            continue
        views = []
        with VideoSource(path) as video:
            size, total = video.size, video.frame_count
        if size != cam.size:
            raise VideoError(f"frames are {size[0]}x{size[1]} but camera {cam.name!r} is {cam.size[0]}x{cam.size[1]}",
                             path)
        for index, frame in _frames(path, BOARD_FRAME_STEP):
            view = find_corners(frame, settings.board, index)
            if view is not None:
                views.append(view)
            if progress is not None:
                progress(c * total + index, len(cameras) * total)
        if not views:
            raise BoardError(f"{path}: the board ({settings.board.type}, {settings.board.squares[0]}x"
                             f"{settings.board.squares[1]} squares) is never found in camera {cam.name}'s footage")
        try:
            lens = calibrate_lens(views, settings.board, size)
        except BoardError as exc:
            raise BoardError(f"{path}: camera {cam.name}: {exc}") from None
        report.lenses[cam.name] = lens
        terms = "k1 k2 p1 p2 k3" if lens.with_k3 else "k1 k2 p1 p2"
        report.say(f"intrinsics {cam.name}: {len(lens.views)} of {len(views)} board views used, RMS "
                   f"{lens.rms_px:.2f} px, fx {lens.matrix[0, 0]:.1f} fy {lens.matrix[1, 1]:.1f} px, principal point "
                   f"({lens.matrix[0, 2]:.1f}, {lens.matrix[1, 2]:.1f}), {terms}, image covered {lens.coverage:.0%}")
        out.append(replace(cam, matrix=lens.matrix, distortion=lens.distortion))
    return out


def _ball_centres(blobs: Blobs, colours: Sequence[int]) -> np.ndarray:
    """(len(colours), 2) the centre of the one ball of each colour, NaN where there is none or no clear one."""
    out = np.full((len(colours), 2), np.nan)
    for k, colour in enumerate(colours):
        mine = np.nonzero(blobs.colours == colour)[0]
        if len(mine) == 1:
            out[k] = blobs.centres[mine[0]]
        elif len(mine) > 1:
            areas = np.sort(blobs.areas[mine])[::-1]
            if areas[0] >= DOMINANT_AREA * areas[1]:
                out[k] = blobs.centres[mine[np.argmax(blobs.areas[mine])]]
    return out


def _observe(session: Session, cameras: list[Camera], step: str, colours: Sequence[int],
             progress: Progress | None, report: CalibrationReport) -> tuple[np.ndarray, list[Path]]:
    """(C, F, len(colours), 2) ball centres in every camera's footage of `step`, in session frames, and the
    footage's paths; `report` says where a camera's gates were lowered."""
    paths = []
    for cam in cameras:
        path = footage(session, cam.name, step)
        if path is None:
            raise VideoError(f"no {step} footage for camera {cam.name} (calibration/{cam.name}."
                             f"{FOOTAGE_KINDS[step]}.avi or an image folder)",
                             session.folder / CALIBRATION_FOLDER)
        paths.append(path)
    offsets = session.offsets
    counts = []
    for path, cam in zip(paths, cameras, strict=True):
        with VideoSource(path) as video:
            if video.size != cam.size:
                raise VideoError(f"frames are {video.width}x{video.height} but camera {cam.name!r} is "
                                 f"{cam.size[0]}x{cam.size[1]}", path)
            counts.append(video.frame_count)
    frames = max(n - o for n, o in zip(counts, offsets, strict=True))
    pixels = np.full((len(cameras), frames, len(colours), 2), np.nan)
    done, total = 0, sum(counts)
    for c, path in enumerate(paths):
        # A camera that shows the balls dim has its gates lowered (`blobs.CameraGates`): its frames are
        # held until its first blobs tell, then detected again.
        gates, held = CameraGates(session.detection), []
        for index, frame in _frames(path, 1, max(0, offsets[c])):
            f = index - offsets[c]
            if 0 <= f < frames:
                found = detect_blobs(frame, gates.gates)
                pixels[c, f] = _ball_centres(found, colours)
                if not gates.judged:
                    held.append((f, frame))
                    if gates.judge([frame], [found]):
                        for g, image in held:
                            pixels[c, g] = _ball_centres(detect_blobs(image, gates.gates), colours)
                        report.say(f"{step}: {gates.note(cameras[c].name)}")
                    if gates.judged:
                        held.clear()
            done += 1
            if progress is not None:
                progress(done, total)
    return pixels, paths


def _colour_list(colours: Sequence[int]) -> str:
    return " and ".join(COLOURS[k - 1] for k in colours)


def _extrinsics(session: Session, cameras: list[Camera], settings: RigSettings, report: CalibrationReport,
                progress: Progress | None) -> list[Camera]:
    pixels, paths = _observe(session, cameras, "extrinsics", settings.wand_colours, progress, report)
    both = np.all(np.isfinite(pixels), axis=(2, 3))  # (C, F)
    for c, cam in enumerate(cameras):
        if both[c].sum() < 10:
            raise WandError(f"{paths[c]}: camera {cam.name} sees both wand balls ({_colour_list(settings.wand_colours)}"
                            f") in only {int(both[c].sum())} frames: check [calibration.wand] colours and the "
                            "[detection] gates")
    try:
        fit = calibrate_wand(cameras, pixels, settings.wand_mm, refine_lenses=True)
    except WandError as exc:
        raise WandError(f"{session.folder / CALIBRATION_FOLDER}: {exc}") from None
    report.wand = fit
    report.wand_pixels = pixels
    for c, cam in enumerate(fit.cameras):
        report.say(f"extrinsics {cam.name}: {int(fit.views[c])} wand-ball views, "
                   f"reprojection RMS {fit.rms_px[c]:.2f} px")
    report.say(f"wand length over {int(np.isfinite(fit.lengths).sum())} frames: {fit.length_mean_mm:.1f} mm "
               f"(should be {settings.wand_mm:g}), spread {fit.length_spread_mm:.2f} mm")
    return list(fit.cameras)


def _floor(session: Session, cameras: list[Camera], settings: RigSettings, report: CalibrationReport,
           progress: Progress | None) -> list[Camera]:
    pixels, paths = _observe(session, cameras, "floor", settings.floor_colours, progress, report)
    centres = np.full((3, 3), np.nan)
    for k in range(3):
        points = triangulate(cameras, pixels[:, :, k]).points
        if np.isfinite(points[:, 0]).sum() < 3:
            seen_by = [cameras[c].name for c in range(len(cameras)) if np.isfinite(pixels[c, :, k, 0]).any()]
            raise FloorError(f"{session.folder / CALIBRATION_FOLDER}: the {COLOURS[settings.floor_colours[k] - 1]} "
                             f"L-frame ball is seen by {', '.join(seen_by) or 'no camera'}; two cameras must see it")
        centres[k] = np.nanmedian(points, axis=0)
    try:
        rotation, origin = floor_frame(centres[0], centres[1], centres[2], settings.ball_mm, cameras)
    except FloorError as exc:
        raise FloorError(f"{session.folder / CALIBRATION_FOLDER}: {exc}") from None
    placed = move_world(cameras, rotation, origin)
    heights = [float(cam.position[2]) for cam in placed]
    report.say(f"floor: L-frame arms {np.linalg.norm(centres[1] - centres[0]):.0f} mm (x) and "
               f"{np.linalg.norm(centres[2] - centres[0]):.0f} mm (y); camera heights "
               + ", ".join(f"{cam.name} {h:.0f} mm" for cam, h in zip(placed, heights, strict=True)))
    return placed


def _keep_world(previous: list[Camera] | None, cameras: list[Camera]) -> list[Camera]:
    """Without a floor step: the world of the previous calibration (camera 1 where it was), else camera 1's."""
    if previous is None:
        return cameras
    before, now = previous[0], cameras[0]
    # Camera 1 must map the new world as it mapped the old: R_b p + t_b = R_a q + t_a for q in the fit's frame.
    rotation = before.rotation_matrix.T @ now.rotation_matrix
    origin = now.rotation_matrix.T @ (before.translation - now.translation)
    return move_world(cameras, rotation, origin)


def calibrate_session(session: Session, steps: Sequence[str] | None = None,
                      progress: Progress | None = None) -> tuple[list[Camera], CalibrationReport]:
    """Run the calibration steps on the session's footage; returns the cameras and what was measured.

    `steps` None runs every step whose footage exists (intrinsics only for the
    cameras that have board footage). Raises a ChromocapError naming the camera
    and the video when footage is missing or too poor.
    """
    try:
        return _calibrate(session, steps, progress)
    except (BoardError, WandError, FloorError) as exc:
        raise CalibrationError(str(exc)) from None


def _calibrate(session: Session, steps: Sequence[str] | None,
               progress: Progress | None) -> tuple[list[Camera], CalibrationReport]:
    settings = RigSettings.from_session(session)
    previous = None
    if session.calibration_path.exists():
        previous = session.load_cameras()
    report = CalibrationReport()
    names = [c.name for c in session.cameras]
    if steps is None:
        steps = [s for s in STEPS if any(footage(session, n, s) is not None for n in names)]
        if not steps:
            raise VideoError("no calibration footage here (<camera>.board.avi, <camera>.wand.avi, "
                             "<camera>.floor.avi)", session.folder / CALIBRATION_FOLDER)
    for step in steps:
        if step not in STEPS:
            raise ChromocapError(f"unknown calibration step {step!r} (steps: {', '.join(STEPS)})")
    if "intrinsics" in steps and not any(footage(session, n, "intrinsics") is not None for n in names):
        raise VideoError("no board footage for any camera (<camera>.board.avi or an image folder)",
                         session.folder / CALIBRATION_FOLDER)
    if previous is not None:
        cameras = previous
    else:
        if "intrinsics" not in steps:
            raise CalibrationError("no calibration.toml to take the lenses from: run the intrinsics step "
                                   "(board footage) first", session.calibration_path)
        sizes = []
        for name in names:
            path = footage(session, name, "intrinsics")
            if path is None:
                raise VideoError(f"no board footage for camera {name} and no calibration.toml for its lens",
                                 session.folder / CALIBRATION_FOLDER)
            with VideoSource(path) as video:
                sizes.append(video.size)
        cameras = [Camera(name, size, np.array([[size[0], 0, (size[0] - 1) / 2], [0, size[0], (size[1] - 1) / 2],
                                                [0, 0, 1.0]])) for name, size in zip(names, sizes, strict=True)]
    if "intrinsics" in steps:
        cameras = _intrinsics(session, cameras, settings, report, progress)
    if "extrinsics" in steps:
        cameras = _extrinsics(session, cameras, settings, report, progress)
        if "floor" not in steps:
            cameras = _keep_world(previous, cameras)
    if "floor" in steps:
        cameras = _floor(session, cameras, settings, report, progress)
    report.metadata = {
        "made_by": "chromocap calibrate", "steps": list(steps), "when": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "rms_px": {name: float(report.wand.rms_px[c]) for c, name in enumerate(names)} if report.wand else {},
        "wand_length_mm": [report.wand.length_mean_mm, report.wand.length_spread_mm] if report.wand else [],
    }
    return cameras, report


def write_calibration(session: Session, cameras: list[Camera], report: CalibrationReport) -> Path | None:
    """Write calibration.toml (previous file kept as .bak) and the report; returns the backup path."""
    rms = report.metadata.get("rms_px", {})
    error = float(np.mean(list(rms.values()))) if rms else None
    text = calibration_toml(cameras, error, report.metadata)
    backup = backup_and_write(session.calibration_path, lambda p: write_text_atomic(p, text))
    folder = session.folder / CALIBRATION_FOLDER
    folder.mkdir(exist_ok=True)
    steps = ", ".join(report.metadata.get("steps", ["refine"]))
    head = f"chromocap calibrate, {report.metadata.get('when', '')}, steps: {steps}"
    write_text_atomic(folder / "report.txt", "\n".join([head, *report.lines]) + "\n")
    if not report.lenses and report.wand is None:
        return backup  # a floor step alone: the picture of the lenses and the wand stays as it was
    picture = report_picture(cameras, report)
    ok, png = cv2.imencode(".png", picture)
    if ok:
        with open(folder / ".report.png.tmp", "wb") as handle:
            handle.write(png.tobytes())
        (folder / ".report.png.tmp").replace(folder / "report.png")
    return backup


def report_picture(cameras: Sequence[Camera], report: CalibrationReport) -> np.ndarray:
    """One panel per camera: the board views' coverage of its image (cells shaded by how many views
    fell there) and, on top, the wand balls' reprojection residuals drawn 20x enlarged."""
    panel_w, panel_h = 320, 240
    out = np.full((panel_h + 24, panel_w * len(cameras), 3), 24, np.uint8)
    for c, cam in enumerate(cameras):
        x0 = c * panel_w
        panel = out[24:, x0: x0 + panel_w]
        scale = np.array([panel_w / cam.size[0], panel_h / cam.size[1]])
        lens = report.lenses.get(cam.name)
        if lens is not None:
            counts = np.zeros(COVERAGE_GRID[::-1])
            for view in lens.views:
                cells = np.floor(view.pixels / np.array(cam.size) * np.array(COVERAGE_GRID)).astype(int)
                cells = np.clip(cells, 0, np.array(COVERAGE_GRID) - 1)
                for gx, gy in {tuple(v) for v in cells}:
                    counts[gy, gx] += 1
            cell_w, cell_h = panel_w / COVERAGE_GRID[0], panel_h / COVERAGE_GRID[1]
            for gy in range(COVERAGE_GRID[1]):
                for gx in range(COVERAGE_GRID[0]):
                    level = int(40 + 140 * min(counts[gy, gx] / 5.0, 1.0)) if counts[gy, gx] else 30
                    cv2.rectangle(panel, (int(gx * cell_w) + 1, int(gy * cell_h) + 1),
                                  (int((gx + 1) * cell_w) - 1, int((gy + 1) * cell_h) - 1), (level, level // 2, 0), -1)
        if report.wand is not None and report.wand_pixels is not None:
            # Where the fit puts each wand ball, and the way to where the camera saw it, 20x enlarged.
            # The wand's balls are in the frame the wand fit was made in (camera 1's).
            fitted = report.wand.cameras[c].project(report.wand.balls.reshape(-1, 3)).reshape(-1, 2)
            seen = report.wand_pixels[c].reshape(-1, 2)
            ok = np.all(np.isfinite(fitted) & np.isfinite(seen), axis=1)
            for a, b in list(zip(fitted[ok], seen[ok], strict=True))[:: max(1, int(ok.sum()) // 600)]:
                start = a * scale
                end = (a + RESIDUAL_ENLARGEMENT * (b - a)) * scale
                cv2.line(panel, tuple(int(v) for v in start), tuple(int(v) for v in end), (60, 200, 255), 1)
        text = cam.name
        if report.wand is not None:
            text += f"  wand RMS {report.wand.rms_px[c]:.2f} px"
        if lens is not None:
            text += f"  board RMS {lens.rms_px:.2f} px"
        cv2.putText(out, text, (x0 + 6, 17), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (230, 230, 230), 1, cv2.LINE_AA)
    return out



def refine_session(session: Session, progress: Progress | None = None) -> tuple[list[Camera], list[str], dict]:
    """`chromocap calibrate refine`: the session's cameras refined from its own take.

    The balls are named camera by camera with the thesis' rule (which needs no
    calibration, but an upright actor), then `core.refine.refine_rig` adjusts
    the poses. Returns (cameras, lines to print, metadata). Raises a
    ChromocapError when the take cannot refine the rig.
    """
    from chromocap.core.refine import RefineError, refine_rig
    from chromocap.session.processing import open_session, process_session

    opened = open_session(session)
    result = process_session(opened, progress=progress, labelling="paper")
    pixels = np.stack([track.points for track in result.cameras])
    try:
        refined = refine_rig(opened.cameras, pixels)
    except RefineError as exc:
        raise CalibrationError(f"cannot refine from this take: {exc}", session.path) from None
    lines = [f"refine {cam.name}: reprojection RMS {before:.2f} px -> {after:.2f} px"
             for cam, before, after in zip(refined.cameras, refined.rms_before_px, refined.rms_after_px,
                                           strict=True)]
    lines.append(f"refined from {refined.points} joint-frames; segment lengths "
                 + " ".join(f"{v:.0f}" for v in refined.segments_mm) + " mm")
    metadata = {"made_by": "chromocap calibrate refine", "when": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                "rms_px": {cam.name: float(v) for cam, v in zip(refined.cameras, refined.rms_after_px, strict=True)}}
    return list(refined.cameras), lines, metadata


KINDS = {kind: step for step, kind in FOOTAGE_KINDS.items()}
"""Footage kind -> the step it is for."""


@dataclass(frozen=True)
class FootageFrame:
    """One frame of calibration footage with what the steps find in it.

    image : (H, W, 3) uint8 BGR; points : (N, 2) raw pixels (board corners, or the
    balls of the wand / L-frame, NaN for a ball not found); names : (N,) what each point is;
    frame_count : frames in the footage.
    """

    image: np.ndarray
    points: np.ndarray
    names: tuple[str, ...]
    frame_count: int


def footage_frame(session: Session, camera: str, kind: str, frame: int) -> FootageFrame | None:
    """Frame `frame` of a camera's calibration footage (`kind` board, wand or floor) with its
    detections, or None when that footage does not exist. Raises VideoError for unreadable footage."""
    path = footage(session, camera, KINDS[kind])
    if path is None:
        return None
    settings = RigSettings.from_session(session)
    with VideoSource(path) as video:
        count = video.frame_count
        image = video.read(min(max(frame, 0), count - 1))
    if image is None:
        raise VideoError(f"frame {frame} cannot be decoded", path)
    if kind == "board":
        view = find_corners(image, settings.board)
        points = view.pixels if view is not None else np.empty((0, 2))
        names = tuple(str(i) for i in view.ids) if view is not None else ()
    else:
        colours = settings.wand_colours if kind == "wand" else settings.floor_colours
        points = _ball_centres(detect_blobs(image, session.detection), colours)
        names = tuple(COLOURS[c - 1] for c in colours)
    return FootageFrame(image, points, names, count)
