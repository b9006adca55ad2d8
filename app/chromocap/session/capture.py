"""Recording a take from live cameras into a new session folder (`chromocap capture`, SPEC section 6).

Each camera has a reader thread, which stamps every frame on the take's one
monotonic clock as it arrives and hands it to a bounded queue, and a writer
thread, which appends it to `<camera>.avi` (MJPG) and a row to
`<camera>.timestamps.csv`. A camera that stops delivering closes its own
files and the others go on. At the end the session folder gets a
session.toml whose offsets come from the timestamps.
"""

from __future__ import annotations

import contextlib
import queue
import shutil
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from chromocap.core.blobs import Blobs, detect_blobs
from chromocap.core.colour import DetectionSettings
from chromocap.errors import ChromocapError, OutputError, UsageError
from chromocap.session.calibration import load_calibration, save_calibration
from chromocap.session.files import write_text_atomic
from chromocap.session.session import SESSION_FILE, CameraEntry, Session, default_markers
from chromocap.session.sources import SIM_RATE, SourceSpec, TakeClock, open_source, parse_source, sim_footage
from chromocap.session.video import TIMESTAMPS_SUFFIX, frame_slots, mjpg_writer

MIN_FREE_BYTES = 200 * 1024 * 1024
"""Stop recording when the disk has less than this left, so every file can still be closed properly."""

QUEUE_SECONDS = 1.0
"""Frames a camera may have waiting for its writer, in seconds of footage; more are dropped and counted."""

VIDEO_QUALITY = 90
PREVIEW_INTERVAL_S = 0.1


def parse_size(text: str | None, what: str = "--size") -> tuple[int, int] | None:
    """(width, height) from "WIDTHxHEIGHT" (None for no text); UsageError naming `what` otherwise."""
    if text is None or not text.strip():
        return None
    width, _, height = text.lower().partition("x")
    width, height = width.strip(), height.strip()
    if not (width.isdigit() and height.isdigit()) or int(width) == 0 or int(height) == 0:
        raise UsageError(f"{what} must be WIDTHxHEIGHT in pixels, like 1280x720, not {text!r}")
    return int(width), int(height)


def free_bytes(folder: Path) -> int:
    """Bytes free on the disk holding `folder`."""
    return shutil.disk_usage(folder).free


@dataclass(frozen=True)
class CameraStatus:
    """What the operator sees of one camera while recording.

    fps : frames per second delivered over the last second or so.
    dropped : frames missed, from gaps in the timestamps and from a full queue.
    stopped_s : when it stopped delivering (take seconds), None while it delivers.
    """

    name: str
    source: str
    written: int
    dropped: int
    fps: float
    stopped_s: float | None
    problem: str = ""


@dataclass(frozen=True)
class CaptureRequest:
    """What the operator asked to record: a new session folder, one SOURCE per camera, and what to request."""

    folder: Path
    sources: tuple[str, ...]
    fps: float | None = None
    size: tuple[int, int] | None = None
    calibration: Path | None = None


@dataclass(frozen=True)
class CapturePreview:
    """The latest frame of a camera with its blobs, for the live panes (None before the first frame)."""

    frame: np.ndarray | None
    blobs: Blobs | None


@dataclass(frozen=True)
class CaptureReport:
    """How a take went: the session written, each camera's status at the end, and why it stopped."""

    session: Session
    cameras: tuple[CameraStatus, ...]
    stop_reason: str
    offsets: tuple[int, ...]
    lines: tuple[str, ...]


class _Camera:
    """One camera's reader and writer threads and counters."""

    def __init__(self, name: str, spec: SourceSpec, source, folder: Path, fps: float, clock: TakeClock,
                 on_failure: Callable[[str], None]) -> None:
        self.name, self.spec, self.source, self.folder, self.fps, self.clock = name, spec, source, folder, fps, clock
        self.queue: queue.Queue = queue.Queue(maxsize=max(2, int(QUEUE_SECONDS * fps)))
        self.on_failure = on_failure
        self.times: list[float] = []
        self.queue_drops = 0
        self.written = 0
        self.stopped_s: float | None = None
        self.until_s: float | None = None  # take time from which frames are no longer kept (a take of set length)
        self.problem = ""
        self.latest: np.ndarray | None = None
        self.lock = threading.Lock()
        self.reader = threading.Thread(target=self._read, name=f"capture-read-{name}", daemon=True)
        self.writer = threading.Thread(target=self._write, name=f"capture-write-{name}", daemon=True)

    @property
    def video_path(self) -> Path:
        return self.folder / f"{self.name}.avi"

    @property
    def timestamps_path(self) -> Path:
        return self.folder / f"{self.name}{TIMESTAMPS_SUFFIX}"

    def start(self) -> None:
        self.reader.start()
        self.writer.start()

    def _read(self) -> None:
        try:
            while True:
                frame = self.source.read()
                stamp = self.clock.now()
                if frame is None:
                    break
                with self.lock:
                    self.latest = frame
                if self.until_s is not None and stamp >= self.until_s:
                    continue  # past the take's length: a busy machine may stop the take a frame or two late
                try:
                    self.queue.put_nowait((frame, stamp))
                except queue.Full:
                    with self.lock:
                        self.queue_drops += 1
        except Exception as exc:  # noqa: BLE001 (a camera's failure is reported and the others go on)
            self.problem = f"{type(exc).__name__}: {exc}"
        finally:
            with self.lock:
                self.stopped_s = self.clock.now()
            self.queue.put(None)

    def _write(self) -> None:
        writer = None
        times = None
        try:
            while (item := self.queue.get()) is not None:
                frame, stamp = item
                if writer is None:
                    height, width = frame.shape[:2]
                    writer = mjpg_writer(self.video_path, self.fps, (width, height), VIDEO_QUALITY)
                    times = open(self.timestamps_path, "w", encoding="utf-8", newline="\n")  # noqa: SIM115
                    times.write("frame,time_s\n")
                if frame.shape[:2] != (height, width):
                    continue  # a camera that changes its size mid-take: those frames cannot go in this video
                writer.write(frame)
                times.write(f"{self.written},{stamp:.6f}\n")
                self.times.append(stamp)
                self.written += 1
                if self.written % 30 == 0:
                    times.flush()
        except (OSError, ChromocapError) as exc:
            self.problem = str(exc) if isinstance(exc, ChromocapError) else f"{self.name}: cannot write ({exc})"
            self.on_failure(self.problem)
            self.source.close()
            while self.queue.get() is not None:  # let the reader finish
                pass
        finally:
            if writer is not None:
                writer.release()
            if times is not None:
                with contextlib.suppress(OSError):  # a full disk: the rows written so far stay
                    times.close()

    def status(self) -> CameraStatus:
        with self.lock:
            times = self.times[-int(self.fps) - 1:]
            stopped = self.stopped_s
            problem = self.problem
            queue_drops = self.queue_drops
        fps = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 2 and times[-1] > times[0] else 0.0
        return CameraStatus(self.name, self.spec.text, self.written, gap_drops(self.times, self.fps) + queue_drops,
                            fps, stopped, problem)


def gap_drops(times: Sequence[float], fps: float) -> int:
    """Frames missing from a camera's timestamps: every gap longer than 1.5 periods counts its missed periods."""
    if len(times) < 2:
        return 0
    gaps = np.diff(np.asarray(times)) * fps
    return int(np.sum(np.where(gaps > 1.5, np.round(gaps) - 1, 0)))


def offsets_from_timestamps(times: Sequence[np.ndarray], fps: float) -> tuple[int, ...]:
    """The session offset of each camera from its frames' times (take seconds, one array per camera):
    camera frames nearest in time share a session frame (session frame 0 is the first camera's first
    frame period). Each camera's start is read from all its frames (the median of each frame's time less
    its period's, see `frame_slots`), so that a first frame delivered late, by a reader still busy as the
    take starts, does not put the whole camera a frame off."""
    starts = []
    for camera_times in times:
        camera_times = np.asarray(camera_times, float)
        starts.append(float(np.median(camera_times - frame_slots(camera_times, fps) / fps)))
    return tuple(int(round((starts[0] - start) * fps)) for start in starts)


def _prepare_simulated(specs: Sequence[SourceSpec], progress: Callable[[int, int], None] | None) -> None:
    """Render the simulated cameras' footage now if it is not cached yet, with one progress for all."""
    cameras = sorted({s.sim.camera for s in specs if s.sim is not None})
    for i, camera in enumerate(cameras):
        def part(done: int, total: int, i: int = i) -> None:
            if progress is not None:
                progress(i * total + done, len(cameras) * total)

        sim_footage(camera, part)


class Recorder:
    """A take being recorded: `start()`, then `status()` and `previews()` as often as wanted,
    `stop(reason)` from any thread, and `finish()` to close everything and write the session.

    folder must not hold a session yet. sources are SOURCE strings (SPEC section 6).
    """

    def __init__(self, folder: str | Path, sources: Sequence[str], fps: float | None = None,
                 size: tuple[int, int] | None = None, calibration: str | Path | None = None,
                 progress: Callable[[int, int], None] | None = None, name: str = "capture") -> None:
        self.folder = Path(folder)
        self.name = name
        if not sources:
            raise UsageError("give at least one --camera SOURCE")
        specs = [parse_source(s) for s in sources]
        if (self.folder / SESSION_FILE).exists():
            raise OutputError("a session is already here; capture into a new folder", self.folder / SESSION_FILE)
        self.fps = float(fps or SIM_RATE)
        if self.fps <= 0:
            raise UsageError(f"--fps must be above 0, not {fps}")
        self.names = [f"cam{i + 1}" for i in range(len(specs))]
        self.calibration = self._calibration_for(specs, calibration)
        self.clock = TakeClock()
        self._stop_reason = ""
        self._stop_at: float | None = None
        self._finish_lock = threading.Lock()
        self._report: CaptureReport | None = None
        self._stopped = threading.Event()
        # Real sources first: a camera that cannot be opened is named before the simulated ones render.
        slots: list = [None] * len(specs)
        try:
            for i, spec in enumerate(specs):
                if spec.kind != "sim":
                    slots[i] = open_source(spec, fps, size, self.clock)
            _prepare_simulated(specs, progress)
            for i, spec in enumerate(specs):
                if spec.kind == "sim":
                    slots[i] = open_source(spec, fps, size, self.clock)
            try:
                self.folder.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise OutputError(f"cannot create the folder ({exc.strerror})", self.folder) from None
        except BaseException:
            for source in slots:
                if source is not None:
                    source.close()
            raise
        opened = slots
        self.detection = DetectionSettings(min_area=12) if all(s.kind == "sim" for s in specs) else DetectionSettings()
        self.cameras = [_Camera(n, spec, source, self.folder, self.fps, self.clock, self._on_failure)
                        for n, spec, source in zip(self.names, specs, opened, strict=True)]
        self._monitor = threading.Thread(target=self._watch_disk, name="capture-disk", daemon=True)
        self._preview_lock = threading.Lock()
        self._previews = [CapturePreview(None, None) for _ in self.cameras]
        self._previewer = threading.Thread(target=self._make_previews, name="capture-preview", daemon=True)

    def _calibration_for(self, specs: list[SourceSpec], calibration: str | Path | None):
        """The cameras to write as calibration.toml (None: none known yet), checked before anything records."""
        if calibration is not None:
            cameras = load_calibration(calibration)
            by_name = {c.name: c for c in cameras}
            if all(n in by_name for n in self.names):
                return [by_name[n] for n in self.names]
            if len(cameras) == len(self.names):
                return [replace(c, name=n) for c, n in zip(cameras, self.names, strict=True)]
            raise UsageError(f"{calibration}: it describes {len(cameras)} cameras "
                             f"({', '.join(by_name)}) but {len(self.names)} are being recorded")
        if all(s.kind == "sim" for s in specs):
            from chromocap.session.demo import demo_cameras

            rig = demo_cameras()
            return [replace(rig[s.sim.camera - 1], name=n) for s, n in zip(specs, self.names, strict=True)]
        return None

    def start(self) -> None:
        """Start the clock and every camera."""
        self.clock.start()
        for camera in self.cameras:
            camera.start()
        self._monitor.start()
        self._previewer.start()

    def _on_failure(self, problem: str) -> None:
        self.stop(f"a file could not be written ({problem})")

    def stop(self, reason: str = "stopped") -> None:
        """End the take (safe from any thread; the first reason given is kept)."""
        if not self._stopped.is_set():
            self._stop_reason = reason
            self._stop_at = self.clock.now()
            self._stopped.set()
            for camera in self.cameras:
                camera.source.close()

    @property
    def stopped(self) -> bool:
        return self._stopped.is_set()

    @property
    def delivering(self) -> bool:
        """Whether any camera still delivers frames."""
        return any(c.reader.is_alive() for c in self.cameras)

    def wait(self, seconds: float | None, poll: Callable[[list[CameraStatus]], None] | None = None,
             interval_s: float = 0.5) -> None:
        """Record until `seconds` of take time, a stop, or every camera stopping; `poll` sees the status."""
        for camera in self.cameras:
            camera.until_s = seconds
        while not self._stopped.is_set():
            if seconds is not None and self.clock.now() >= seconds:
                self.stop(f"{seconds:g} s recorded")
                break
            if not self.delivering:
                self.stop("every camera has stopped delivering")
                break
            if poll is not None:
                poll(self.status())
            self._stopped.wait(interval_s if seconds is None else max(0.0, min(interval_s,
                                                                              seconds - self.clock.now())))

    def status(self) -> list[CameraStatus]:
        return [c.status() for c in self.cameras]

    def previews(self) -> list[CapturePreview]:
        """The latest frame of each camera with its blobs (found about ten times a second)."""
        with self._preview_lock:
            return list(self._previews)

    def _make_previews(self) -> None:
        while not self._stopped.wait(PREVIEW_INTERVAL_S):
            made = []
            for camera in self.cameras:
                with camera.lock:
                    frame = camera.latest
                made.append(CapturePreview(frame, detect_blobs(frame, self.detection) if frame is not None else None))
            with self._preview_lock:
                self._previews = made

    def _watch_disk(self) -> None:
        while not self._stopped.wait(0.5):
            try:
                left = free_bytes(self.folder)
            except OSError:
                continue
            if left < MIN_FREE_BYTES:
                self.stop(f"the disk is nearly full ({left // (1024 * 1024)} MB left); every file was closed")

    def finish(self) -> CaptureReport:
        """Stop if still running, close every file, and write session.toml (and calibration.toml).
        Safe to call again (from any thread): the take is written once."""
        with self._finish_lock:
            if self._report is None:
                self._report = self._finish()
            return self._report

    def _finish(self) -> CaptureReport:
        self.stop(self._stop_reason or "stopped")
        for camera in self.cameras:
            camera.reader.join()
            camera.writer.join()
        self._monitor.join()
        self._previewer.join()
        statuses = tuple(c.status() for c in self.cameras)
        recorded = [c for c in self.cameras if c.written > 0]
        if not recorded:
            raise OutputError("no camera delivered a frame; nothing was recorded", self.folder)
        offsets = offsets_from_timestamps([np.asarray(c.times) for c in recorded], self.fps)
        entries = tuple(CameraEntry(c.name, c.video_path.name, o) for c, o in zip(recorded, offsets, strict=True))
        session = Session(self.folder, self.name, self.fps, "calibration.toml", entries, default_markers(),
                          self.detection)
        if self.calibration is not None:
            kept = {c.name for c in recorded}
            save_calibration(self.folder / "calibration.toml", [c for c in self.calibration if c.name in kept])
        session.save()
        lines = self._report_lines(statuses, recorded, offsets)
        write_text_atomic(self.folder / "capture.txt", "\n".join(lines) + "\n")
        return CaptureReport(session, statuses, self._stop_reason, offsets, tuple(lines))

    def _report_lines(self, statuses: Sequence[CameraStatus], recorded: list[_Camera],
                      offsets: Sequence[int]) -> list[str]:
        offset_of = {c.name: o for c, o in zip(recorded, offsets, strict=True)}
        lines = [f"take stopped: {self._stop_reason}"]
        for status in statuses:
            line = f"{status.name} ({status.source}): {status.written} frames written, {status.dropped} dropped"
            if status.name in offset_of:
                line += f", offset {offset_of[status.name]}"
            if self.died(status):
                line += f"; STOPPED delivering at {status.stopped_s:.1f} s"
            if status.problem:
                line += f"; {status.problem}"
            if status.written == 0:
                line += "; delivered nothing, left out of the session"
            lines.append(line)
        if self.calibration is None:
            lines.append("no calibration given: film the calibration footage and run chromocap calibrate, "
                         "or capture with --calibration FILE")
        lines.append(f"wrote the session {self.folder / SESSION_FILE}")
        return lines

    def died(self, status: CameraStatus) -> bool:
        """Whether a camera stopped delivering on its own, before the take was stopped."""
        return status.stopped_s is not None and (self._stop_at is None or status.stopped_s < self._stop_at - 0.1)
