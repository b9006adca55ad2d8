"""A synthetic demo session: three cameras filming a real motion, with ground truth."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from chromocap.core.board import BoardSpec
from chromocap.core.camera import PRESET_RIGS, Camera, ring_layout
from chromocap.core.colour import DetectionSettings
from chromocap.core.csm import MarkerMotion, read_csm
from chromocap.core.skeleton import COLOUR_BGR, JOINTS
from chromocap.core.synth import (
    BALL_RADIUS_MM,
    Actor,
    BoardRenderer,
    Renderer,
    RenderStyle,
    actor_from_markers,
    ball_prop,
    board_poses,
    check_actor_markers,
    drop_reference_pose,
    ping_pong,
    place_in_volume,
    render_frames,
    wand_path,
)
from chromocap.errors import FormatError, OutputError, UsageError
from chromocap.paths import demo_motion_path
from chromocap.session.calibration import save_calibration
from chromocap.session.files import write_text_atomic
from chromocap.session.outputs import JointTrack, joints_csv_text
from chromocap.session.session import SESSION_FILE, CameraEntry, Session, default_markers
from chromocap.session.video import write_video

TRUTH_FOLDER = "truth"
DEMO_DISTORTION = (-0.12, 0.02, 0.001, -0.001, 0.0)


def demo_cameras() -> list[Camera]:
    """The demo rig: the "wide" preset (the thesis ring of three cameras 120 degrees
    apart, 3 m out, 1.2 m high, with a wider lens that sees the whole body, aimed
    slightly down), with barrel distortion like a webcam's."""
    rig = PRESET_RIGS["wide"]
    return ring_layout(rig.focal_px, count=rig.count, radius_mm=rig.radius_mm, height_mm=rig.height_mm,
                       aim_height_mm=rig.aim_height_mm, distortion=np.array(DEMO_DISTORTION))


@dataclass(frozen=True)
class DemoSpec:
    """What to film. `offsets[c]` is the video frame of camera c at session frame 0."""

    frames: int = 120
    motion: MarkerMotion | None = None
    cameras: Sequence[Camera] | None = None
    offsets: Sequence[int] = (0, 7, -3)
    markers: dict[str, str] = field(default_factory=default_markers)
    style: RenderStyle | None = None
    seed: int = 1
    facing_deg: float = 0.0
    # The wide demo lens shows a ball as about 70 px at 3 m, not the thesis' 300:
    # keep the noise threshold at a sixth of that rather than the default 30.
    detection: DetectionSettings = DetectionSettings(min_area=12)
    name: str = "demo"
    video_quality: int = 85
    motion_path: Path | None = None  # where `motion` was read from, for error messages
    travel_mm: np.ndarray | None = None
    """(frames, 3) added to the centred take: the path the actor jogs or walks across the volume."""


@dataclass(frozen=True)
class GroundTruth:
    """What the demo's renderer knows.

    balls : (F, 12, 3) ball centres, millimetres.
    pixels : (C, F, 12, 2) projected ball centres, raw pixels.
    visible : (C, F, 12) share of each ball's disk that is unhidden and in the image.
    offsets : (C,) the true camera offsets.
    """

    balls: np.ndarray
    pixels: np.ndarray
    visible: np.ndarray
    offsets: np.ndarray

    @classmethod
    def load(cls, session_folder: str | Path) -> GroundTruth:
        data = np.load(Path(session_folder) / TRUTH_FOLDER / "truth.npz")
        return cls(data["balls"], data["pixels"], data["visible"], data["offsets"])


def prepare_motion(motion: MarkerMotion, frames: int, facing_deg: float = 0.0) -> MarkerMotion:
    """A take ready to film: reference pose dropped, centred, facing, `frames` long."""
    return ping_pong(place_in_volume(drop_reference_pose(motion), facing_deg), frames)


def style_for_markers(markers: dict[str, str], style: RenderStyle | None) -> RenderStyle:
    base = style or RenderStyle()
    colours = tuple(tuple(float(v) for v in COLOUR_BGR[markers[j]]) for j in JOINTS)
    return RenderStyle(**{**base.__dict__, "ball_colours": colours})


def check_demo_target(folder: Path, spec: DemoSpec, force: bool = False) -> None:
    """Raise a ChromocapError when `spec` cannot be rendered into `folder`.

    The take must be long enough that every camera has a frame (a camera
    that starts k frames late needs more than k frames), and a session
    already in `folder` is kept unless `force`.
    """
    offsets = list(spec.offsets)
    needed = max(1, 1 - min(offsets, default=0))
    if spec.frames < needed:
        late = min(offsets)
        why = f" (a camera starts {-late} frames late)" if late < 0 else ""
        raise UsageError(f"--frames must be at least {needed}{why}, not {spec.frames}")
    if not force and (folder / SESSION_FILE).exists():
        raise OutputError("a session is already here; choose another folder or use --force to overwrite it",
                          folder / SESSION_FILE)


def write_demo_session(
    folder: str | Path, spec: DemoSpec | None = None, progress: Callable[[int, int], None] | None = None,
) -> Session:
    """Render a demo session into `folder` (created if needed) and return it.

    Writes session.toml, calibration.toml, one MJPG AVI per camera and
    truth/ (truth.npz and truth/joints.csv with the true ball centres).
    """
    spec = spec or DemoSpec()
    folder = Path(folder)
    check_demo_target(folder, spec, force=True)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the folder ({exc.strerror})", folder) from None
    motion = spec.motion if spec.motion is not None else read_csm(demo_motion_path())
    try:
        check_actor_markers(motion)
    except ValueError as exc:
        raise FormatError(str(exc), spec.motion_path or demo_motion_path()) from None
    motion = prepare_motion(motion, spec.frames, spec.facing_deg)
    if spec.travel_mm is not None:
        motion = MarkerMotion(motion.markers, motion.frames, motion.points + np.asarray(spec.travel_mm)[:, None],
                              motion.rate)
    actor: Actor = actor_from_markers(motion)
    cameras = list(spec.cameras) if spec.cameras is not None else demo_cameras()
    offsets = list(spec.offsets)[: len(cameras)] + [0] * max(0, len(cameras) - len(spec.offsets))
    style = style_for_markers(spec.markers, spec.style)
    rng = np.random.default_rng(spec.seed)
    count = spec.frames
    pixels = np.full((len(cameras), count, len(JOINTS), 2), np.nan)
    visible = np.zeros((len(cameras), count, len(JOINTS)))
    entries = []
    total = sum(max(count + o, 0) for o in offsets)
    done = [0]
    for c, (cam, offset) in enumerate(zip(cameras, offsets, strict=True)):
        renderer = Renderer(cam, style)
        # Video frame v shows session frame v - offset; before the take starts
        # the actor holds the first pose.
        video_frames = count + offset

        def frames(c: int = c, offset: int = offset, renderer: Renderer = renderer, n: int = video_frames):
            shown = [int(np.clip(v - offset, 0, count - 1)) for v in range(max(n, 0))]
            for v, shot in enumerate(render_frames(renderer, actor, shown, rng)):
                f = v - offset
                if 0 <= f < count:
                    pixels[c, f] = shot.ball_centres
                    visible[c, f] = shot.visible_fraction
                done[0] += 1
                if progress is not None:
                    progress(done[0], total)
                yield shot.image

        video_name = f"{cam.name}.avi"
        write_video(folder / video_name, frames(), 30.0, spec.video_quality)
        entries.append(CameraEntry(cam.name, video_name, offset))
    save_calibration(folder / "calibration.toml", cameras)
    session = Session(folder, spec.name, 30.0, "calibration.toml", tuple(entries), dict(spec.markers), spec.detection)
    session.save()
    truth_dir = folder / TRUTH_FOLDER
    truth_dir.mkdir(exist_ok=True)
    np.savez_compressed(truth_dir / "truth.npz", balls=actor.balls, pixels=pixels, visible=visible,
                        offsets=np.array(offsets))
    write_text_atomic(truth_dir / "joints.csv", joints_csv_text(JointTrack(np.arange(count), actor.balls, 30.0)))
    return session



@dataclass(frozen=True)
class CalibrationFootageSpec:
    """What to film for `chromocap calibrate`: a board near each camera, a wand, an L-frame."""

    board: BoardSpec = BoardSpec(squares=(7, 5), square_mm=60.0, marker_mm=45.0)
    board_frames: int = 60
    wand_frames: int = 450
    wand_mm: float = 500.0
    wand_colours: tuple[str, str] = ("red", "blue")
    # The L-frame lies at the world origin along the world axes, so a calibration made from this
    # footage has the world the take was filmed in.
    floor_balls: tuple[tuple[float, float, float], ...] = ((0.0, 0.0, 25.0), (600.0, 0.0, 25.0),
                                                            (0.0, 400.0, 25.0))
    floor_colours: tuple[str, str, str] = ("red", "green", "blue")
    floor_frames: int = 15
    seed: int = 5
    style: RenderStyle | None = None


def write_calibration_footage(session: Session, cameras: Sequence[Camera], spec: CalibrationFootageSpec,
                              progress: Callable[[int, int], None] | None = None) -> None:
    """Film calibration footage with `cameras` (the truth) into SESSION/calibration/, and write the
    `[calibration.*]` tables that describe it into session.toml.

    Wand and floor videos start at the session's camera offsets, as the
    session's own videos do (video frame v shows calibration frame v - offset).
    """
    folder = session.folder / "calibration"
    folder.mkdir(exist_ok=True)
    rng = np.random.default_rng(spec.seed)
    base = spec.style or RenderStyle()
    width, height = spec.board.squares[0] * spec.board.square_mm, spec.board.squares[1] * spec.board.square_mm
    wand = ball_prop(wand_path(spec.wand_frames, spec.wand_mm))
    floor = ball_prop(np.repeat(np.array(spec.floor_balls)[None], spec.floor_frames, axis=0))
    total = len(cameras) * (spec.board_frames + spec.wand_frames + spec.floor_frames)
    done = [0]

    def tick() -> None:
        done[0] += 1
        if progress is not None:
            progress(done[0], total)

    for cam, entry in zip(cameras, session.cameras, strict=True):
        printed = BoardRenderer(cam, spec.board.image(2.0), 2.0, base)

        def board_frames(printed: BoardRenderer = printed, cam: Camera = cam):
            for rotation, origin in board_poses(cam, width, height, spec.board_frames, rng):
                tick()
                yield printed.render(rotation, origin, rng)

        write_video(folder / f"{cam.name}.board.avi", board_frames(), 30.0)
        for kind, prop, colours in (("wand", wand, spec.wand_colours), ("floor", floor, spec.floor_colours)):
            style = RenderStyle(**{**base.__dict__, "ball_colours": tuple(
                tuple(float(v) for v in COLOUR_BGR[c]) for c in colours)})
            renderer = Renderer(cam, style)

            def prop_frames(renderer: Renderer = renderer, prop: Actor = prop, offset: int = entry.offset):
                shown = [int(np.clip(v - offset, 0, prop.frame_count - 1)) for v in range(prop.frame_count + offset)]
                for shot in render_frames(renderer, prop, shown, rng):
                    tick()
                    yield shot.image

            write_video(folder / f"{cam.name}.{kind}.avi", prop_frames(), 30.0)
    tables = {
        "board": {"type": spec.board.type, "squares": list(spec.board.squares), "square_mm": spec.board.square_mm,
                  "marker_mm": spec.board.marker_mm, "dictionary": spec.board.dictionary},
        "wand": {"colours": list(spec.wand_colours), "length_mm": spec.wand_mm},
        "floor": dict(zip(("origin", "x_axis", "y_axis"), spec.floor_colours, strict=True)),
        "balls": {"diameter_mm": 2 * BALL_RADIUS_MM},
    }
    replace(session, rig_calibration=tables).save()
