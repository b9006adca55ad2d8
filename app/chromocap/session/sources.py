"""Live camera sources for `chromocap capture`: devices, streams, files played live, and the simulated camera.

Every source has `read()`, which blocks until the camera's next frame and
returns it ((H, W, 3) uint8 BGR), or None once the camera has stopped
delivering for good; and `close()`, which may be called from another thread
to end a `read()` early.
"""

from __future__ import annotations

import hashlib
import math
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import parse_qs

import cv2
import numpy as np

from chromocap.errors import UsageError, VideoError
from chromocap.session.video import VideoSource, write_video

SIM_PREFIX = "sim:"
SIM_OPTIONS = {"drop": "share of frames dropped (0..1)", "die": "seconds until the camera dies",
               "jitter": "milliseconds of timing jitter", "start": "seconds the camera starts late"}
SIM_FOOTAGE_VERSION = 1
"""Bump when the simulated cameras' rendering changes, so cached footage is rendered again."""


class TakeClock:
    """One monotonic clock for every camera of a take: seconds since `start()`."""

    def __init__(self) -> None:
        self.origin = time.monotonic()

    def start(self) -> None:
        self.origin = time.monotonic()

    def now(self) -> float:
        return time.monotonic() - self.origin


@dataclass(frozen=True)
class SimOptions:
    """The fault options of `sim:N?drop=P&die=S&jitter=MS&start=S` (SPEC section 6)."""

    camera: int
    drop: float = 0.0
    die_s: float | None = None
    jitter_ms: float = 0.0
    start_s: float = 0.0


@dataclass(frozen=True)
class SourceSpec:
    """A parsed SOURCE: kind is "device" (index or /dev path), "stream" (URL), "file" or "sim"."""

    text: str
    kind: str
    target: str | int
    sim: SimOptions | None = None


def parse_source(text: str, sim_cameras: int = 3) -> SourceSpec:
    """What a `--camera SOURCE` names; UsageError for a malformed simulated camera or an empty source."""
    text = text.strip()
    if not text:
        raise UsageError("--camera needs a source: a device index, /dev/videoN, a URL, a video file or sim:N")
    if text.startswith(SIM_PREFIX):
        return SourceSpec(text, "sim", text, _parse_sim(text, sim_cameras))
    if text.isdigit():
        return SourceSpec(text, "device", int(text))
    if text.startswith("/dev/"):
        return SourceSpec(text, "device", text)
    if "://" in text:
        return SourceSpec(text, "stream", text)
    return SourceSpec(text, "file", text)


def _parse_sim(text: str, sim_cameras: int) -> SimOptions:
    body, _, query = text[len(SIM_PREFIX):].partition("?")
    if not body.isdigit() or not 1 <= int(body) <= sim_cameras:
        raise UsageError(f"{text}: the simulated rig has cameras 1 to {sim_cameras} (sim:1 ... sim:{sim_cameras})")
    values: dict[str, float] = {}
    for key, items in parse_qs(query, keep_blank_values=True, strict_parsing=False).items():
        if key not in SIM_OPTIONS:
            known = ", ".join(f"{k} ({v})" for k, v in SIM_OPTIONS.items())
            raise UsageError(f"{text}: unknown option {key!r}; the options are {known}")
        try:
            values[key] = float(items[-1])
        except ValueError:
            raise UsageError(f"{text}: {key} must be a number, not {items[-1]!r}") from None
        if not math.isfinite(values[key]) or values[key] < 0:
            raise UsageError(f"{text}: {key} must be zero or more, not {items[-1]}")
    if values.get("drop", 0.0) >= 1.0:
        raise UsageError(f"{text}: drop is a share of frames below 1, not {values['drop']}")
    return SimOptions(int(body), values.get("drop", 0.0), values.get("die"), values.get("jitter", 0.0),
                      values.get("start", 0.0))


class _Waiter:
    """Sleeps that `close()` can cut short."""

    def __init__(self) -> None:
        self._closed = threading.Event()

    @property
    def closed(self) -> bool:
        return self._closed.is_set()

    def sleep_until(self, clock: TakeClock, due_s: float) -> bool:
        """Wait until `due_s` on the take clock; False if closed meanwhile."""
        return not self._closed.wait(max(0.0, due_s - clock.now()))

    def close(self) -> None:
        self._closed.set()


class DeviceCamera(_Waiter):
    """A camera device or network stream read through OpenCV; resolution and rate are requested, not forced."""

    def __init__(self, spec: SourceSpec, fps: float | None, size: tuple[int, int] | None) -> None:
        super().__init__()
        self.spec = spec
        self._capture = cv2.VideoCapture(spec.target)
        if not self._capture.isOpened():
            self._capture.release()
            what = "camera device" if spec.kind == "device" else "stream"
            # The source goes into the message, not as a path: a path would fold rtsp:// into rtsp:/.
            raise VideoError(f"{spec.text}: cannot open this {what} (not connected, in use, or no such address)")
        if spec.kind == "device":
            self._capture.set(cv2.CAP_PROP_FOURCC, cv2.VideoWriter_fourcc(*"MJPG"))
            if size is not None:
                self._capture.set(cv2.CAP_PROP_FRAME_WIDTH, size[0])
                self._capture.set(cv2.CAP_PROP_FRAME_HEIGHT, size[1])
            if fps is not None:
                self._capture.set(cv2.CAP_PROP_FPS, fps)
        self._lock = threading.Lock()

    def read(self) -> np.ndarray | None:
        if self.closed:
            return None
        with self._lock:
            ok, frame = self._capture.read()
        return frame if ok and not self.closed else None

    def close(self) -> None:
        super().close()
        with self._lock:
            self._capture.release()


class FileCamera(_Waiter):
    """A video file played as if it were a live camera, at its own frame rate (or `fps` if it has none);
    it stops delivering at the end of the file."""

    def __init__(self, spec: SourceSpec, fps: float | None, clock: TakeClock) -> None:
        super().__init__()
        path = Path(spec.target)
        self._video = VideoSource(path)
        self._rate = self._video.fps or fps or 30.0
        self._clock = clock
        self._index = 0

    def read(self) -> np.ndarray | None:
        frame = self._video.read(self._index)
        if frame is None or not self.sleep_until(self._clock, self._index / self._rate):
            return None
        self._index += 1
        return frame


def cache_folder() -> Path:
    """Where Chromocap keeps what it can make again (the simulated cameras' footage)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "chromocap"


def sim_footage(camera: int, progress: Callable[[int, int], None] | None = None) -> Path:
    """An MJPG AVI of demo camera `camera` (1-based) filming the demo motion as a seamless loop at 30 fps.

    Rendered on first use (about 7 s per camera) and kept in `cache_folder()`.
    """
    from chromocap.core.csm import read_csm
    from chromocap.core.synth import Renderer, actor_from_markers, drop_reference_pose, render_frames
    from chromocap.paths import demo_motion_path
    from chromocap.session.demo import DemoSpec, demo_cameras, prepare_motion, style_for_markers

    motion_file = demo_motion_path()
    digest = hashlib.sha1(motion_file.read_bytes()).hexdigest()[:12]
    path = cache_folder() / "sim" / f"v{SIM_FOOTAGE_VERSION}-{digest}" / f"cam{camera}.avi"
    if path.exists():
        return path
    motion = drop_reference_pose(read_csm(motion_file))
    loop = 2 * (len(motion.frames) - 1)  # forwards and back: the last frame leads into the first
    actor = actor_from_markers(prepare_motion(motion, loop))
    renderer = Renderer(demo_cameras()[camera - 1], style_for_markers(DemoSpec().markers, None))
    rng = np.random.default_rng(camera)

    def frames():
        for f, shot in enumerate(render_frames(renderer, actor, range(loop), rng)):
            if progress is not None:
                progress(f, loop)
            yield shot.image

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_video(path, frames(), SIM_RATE)
    except OSError as exc:
        raise VideoError(f"cannot keep the simulated camera's footage here ({exc.strerror})", path.parent) from None
    if progress is not None:
        progress(loop, loop)
    return path


SIM_RATE = 30.0
"""Frame rate of the simulated cameras' footage (that of the demo motion)."""


class SimulatedCamera(_Waiter):
    """Camera N of the demo rig filming the demo motion live, with the faults of its options.

    Its shutter opens on the take's frame grid (every 1/fps s from the clock's
    start), so a frame at time t shows the motion at t; `jitter` delays each
    delivery by up to that much, `drop` skips frames, `die` ends delivery and
    `start` holds the first frame back. A frame the reader comes too late for
    is dropped, as a real camera's driver would.
    """

    def __init__(self, spec: SourceSpec, fps: float, clock: TakeClock,
                 progress: Callable[[int, int], None] | None = None) -> None:
        super().__init__()
        assert spec.sim is not None
        self.options = spec.sim
        self._video = VideoSource(sim_footage(self.options.camera, progress))
        self._fps = fps
        self._clock = clock
        self._rng = np.random.default_rng(1000 + self.options.camera)
        self._tick = math.ceil(self.options.start_s * fps - 1e-9)

    def read(self) -> np.ndarray | None:
        options = self.options
        while not self.closed:
            tick = self._tick
            self._tick += 1
            due = tick / self._fps
            if options.die_s is not None and due >= options.start_s + options.die_s:
                self.sleep_until(self._clock, due)
                return None
            late = self._clock.now() - due > 1.0 / self._fps
            if late or self._rng.random() < options.drop:
                continue
            shown = int(round(due * SIM_RATE)) % self._video.frame_count
            frame = self._video.read(shown)
            delay = self._rng.uniform(0.0, options.jitter_ms / 1000.0) if options.jitter_ms else 0.0
            if frame is None or not self.sleep_until(self._clock, due + delay):
                return None
            return frame
        return None


def open_source(spec: SourceSpec, fps: float | None, size: tuple[int, int] | None, clock: TakeClock,
                progress: Callable[[int, int], None] | None = None):
    """Open a parsed source; a ChromocapError naming it when it cannot be opened."""
    if spec.kind == "sim":
        return SimulatedCamera(spec, fps or SIM_RATE, clock, progress)
    if spec.kind == "file":
        if not Path(spec.target).is_file():
            raise VideoError("no such video file, camera device or sim:N source", spec.text)
        return FileCamera(spec, fps, clock)
    return DeviceCamera(spec, fps, size)
