"""A synthetic demo session: three cameras filming a real motion, with ground truth."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from chromocap.core.camera import PRESET_RIGS, Camera, ring_layout
from chromocap.core.colour import DetectionSettings
from chromocap.core.csm import MarkerMotion, read_csm
from chromocap.core.skeleton import COLOUR_BGR, JOINTS
from chromocap.core.synth import (
    Actor,
    Renderer,
    RenderStyle,
    actor_from_markers,
    check_actor_markers,
    drop_reference_pose,
    ping_pong,
    place_in_volume,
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


def _style_for(markers: dict[str, str], style: RenderStyle | None) -> RenderStyle:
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
    actor: Actor = actor_from_markers(motion)
    cameras = list(spec.cameras) if spec.cameras is not None else demo_cameras()
    offsets = list(spec.offsets)[: len(cameras)] + [0] * max(0, len(cameras) - len(spec.offsets))
    style = _style_for(spec.markers, spec.style)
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
            for v in range(max(n, 0)):
                f = v - offset
                shot = renderer.render(actor, int(np.clip(f, 0, count - 1)), rng)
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

