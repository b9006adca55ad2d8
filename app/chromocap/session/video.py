"""Video files: opening with clear errors, sequential and random access."""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

import cv2
import numpy as np

from chromocap.errors import VideoError

# OpenCV's own warnings (a backend declining a file, FFmpeg's complaints about a
# corrupt one) would clutter the one clear line a user gets; errors are ours to report.
cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def _natural_key(path: Path) -> list[object]:
    """Sort frame_2.png before frame_10.png."""
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", path.name)]


def _riff_cut_short(path: Path) -> bool:
    """Whether an AVI file is shorter than its RIFF header says (a recording cut short).

    OpenCV's MJPEG reader cannot read such a file and prints its complaints;
    FFmpeg reads what is there.
    """
    try:
        with open(path, "rb") as handle:
            head = handle.read(8)
            size = handle.seek(0, os.SEEK_END)
    except OSError:
        return False
    return len(head) == 8 and head[:4] == b"RIFF" and size < int.from_bytes(head[4:8], "little") + 8


def open_capture(path: Path) -> cv2.VideoCapture:
    """An OpenCV capture for a video file.

    MJPG AVIs (the usual webcam recording) open with OpenCV's own MJPEG
    reader, which seeks to any frame at once; everything else, or an AVI it
    cannot read, goes through FFmpeg.
    """
    return _open_capture(path)[0]


def _open_capture(path: Path) -> tuple[cv2.VideoCapture, bool]:
    """`open_capture`, and whether the capture reads a whole AVI by its index (OpenCV's MJPEG reader
    on a file as long as its RIFF header says): then every frame the index lists is in the file."""
    if path.suffix.lower() == ".avi" and not _riff_cut_short(path):
        capture = cv2.VideoCapture(str(path), cv2.CAP_OPENCV_MJPEG)
        if capture.isOpened() and capture.get(cv2.CAP_PROP_FRAME_COUNT) > 0:
            return capture, True
        capture.release()
    return cv2.VideoCapture(str(path)), False


class VideoSource:
    """One camera's recording: a video file or a folder of numbered images.

    Frames are (H, W, 3) uint8 BGR, read in order or at any frame index.
    Raises VideoError naming the file when it is missing, cannot be decoded,
    or holds no frame.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._capture: cv2.VideoCapture | None = None
        self._images: list[Path] = []
        indexed = False
        if self.path.is_dir():
            self._images = sorted((p for p in self.path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES),
                                  key=_natural_key)
            if not self._images:
                raise VideoError("folder holds no images (png, jpg, bmp or tif)", self.path)
            frame = cv2.imread(str(self._images[0]), cv2.IMREAD_COLOR)
            if frame is None:
                raise VideoError("cannot read this image", self._images[0])
            self.frame_count = len(self._images)
            self.fps = 0.0
        else:
            if not self.path.is_file():
                raise VideoError("video not found", self.path)
            self._capture, indexed = _open_capture(self.path)
            if not self._capture.isOpened():
                raise VideoError("cannot open as a video (unknown or corrupt format)", self.path)
            ok, frame = self._capture.read()
            if not ok or frame is None:
                self._capture.release()
                raise VideoError("no decodable frame in this video", self.path)
            count = int(self._capture.get(cv2.CAP_PROP_FRAME_COUNT))
            if count <= 0:  # some containers do not say: count by grabbing
                count = 1
                while self._capture.grab():
                    count += 1
                self._capture.set(cv2.CAP_PROP_POS_FRAMES, 1)
            self.frame_count = count
            self.fps = float(self._capture.get(cv2.CAP_PROP_FPS) or 0.0)
        self.header_frame_count = self.frame_count
        self.height, self.width = frame.shape[:2]
        self._next_index = 1
        self.unreadable: list[int] = []
        """Frames inside the recording that failed to decode while reading in order."""
        # A whole indexed AVI holds every frame it lists (one that fails to decode is skipped when read).
        if self._capture is not None and self.frame_count > 1 and not indexed:
            self.frame_count = self._decodable_count()

    def _decodable_count(self) -> int:
        """Frames that really decode: the header's count, or fewer when the file was cut short.

        A truncated recording keeps the frame count its header promised; the
        last frame that decodes is found by bisection (seeks are cheap).
        """
        last = self.header_frame_count - 1
        if self.read(last) is not None:
            self._seek(1)
            return self.header_frame_count
        good, bad = 0, last
        while bad - good > 1:
            middle = (good + bad) // 2
            if self.read(middle) is not None:
                good = middle
            else:
                bad = middle
        self._seek(1)
        return good + 1

    @property
    def truncated(self) -> bool:
        """The header promises clearly more frames than decode.

        Containers that estimate their frame count from the duration (MP4 and
        the like through FFmpeg) may be a frame or two off; that is not a cut.
        """
        shortfall = self.header_frame_count - self.frame_count
        return shortfall > max(2, 0.01 * self.header_frame_count)

    def problems(self) -> list[str]:
        """What is wrong with this recording, one line each (empty when nothing is)."""
        out = []
        if self.truncated:
            out.append(f"{self.path}: the header says {self.header_frame_count} frames but only "
                       f"{self.frame_count} decode (the file was cut short?); the rest is missing")
        if self.unreadable:
            out.append(f"{self.path}: {len(self.unreadable)} frames could not be decoded "
                       f"(first at video frame {self.unreadable[0]}); those frames have no image")
        return out

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) in pixels."""
        return self.width, self.height

    def _seek(self, index: int) -> None:
        if index != self._next_index and self._capture is not None:
            self._capture.set(cv2.CAP_PROP_POS_FRAMES, index)
        self._next_index = index

    def _decode(self, index: int, into: np.ndarray | None = None) -> np.ndarray | None:
        if self._capture is None:
            frame = cv2.imread(str(self._images[index]), cv2.IMREAD_COLOR)
            ok = frame is not None and frame.shape[:2] == (self.height, self.width)
        else:
            ok, frame = self._capture.read(into) if into is not None else self._capture.read()
        self._next_index = index + 1 if ok else -1
        return frame if ok else None

    def read(self, index: int) -> np.ndarray | None:
        """Frame `index` (0-based), or None outside the recording or if it cannot be decoded."""
        if index < 0 or index >= self.frame_count:
            return None
        self._seek(index)
        return self._decode(index)

    def frames(self, start: int = 0, reuse: int = 0) -> Iterator[tuple[int, np.ndarray]]:
        """(index, frame) from `start` to the end, decoded sequentially.

        A frame that fails to decode inside the recording is skipped and
        noted in `unreadable`; reading goes on from the next one. With
        `reuse` > 0, frames are decoded into a ring of that many arrays: each
        frame stays valid only until `reuse` more have been read, and no fresh
        memory is touched per frame (which costs the kernel more than decoding
        into warm memory).
        """
        index = max(start, 0)
        self._seek(index)
        # One block, not `reuse` arrays: numpy asks the kernel for huge pages for a block this large, whose
        # first touch then costs a few hundred page faults instead of thousands (12 ms less per camera
        # worker for a 32-frame ring of 640x480 frames).
        ring = list(np.empty((reuse, self.height, self.width, 3), np.uint8)) if reuse else []
        read = 0
        while index < self.frame_count:
            frame = self._decode(index, ring[read % reuse] if ring else None)
            read += 1
            if frame is None:
                self.unreadable.append(index)
                index += 1
                self._seek(index)
                continue
            yield index, frame
            index += 1

    def close(self) -> None:
        if self._capture is not None:
            self._capture.release()

    def __enter__(self) -> VideoSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def mjpg_writer(path: Path, fps: float, size: tuple[int, int], quality: int, named: Path | None = None,
                ) -> cv2.VideoWriter:
    """An open MJPG AVI writer of (width, height) frames at JPEG `quality`; VideoError naming
    `named` (default `path`) when the file cannot be written."""
    # OpenCV's own MJPEG writer honours the quality setting; FFmpeg's ignores it.
    writer = cv2.VideoWriter(str(path), cv2.CAP_OPENCV_MJPEG, cv2.VideoWriter_fourcc(*"MJPG"), fps, size)
    if not writer.isOpened():
        raise VideoError("cannot write a video here", named or path)
    writer.set(cv2.VIDEOWRITER_PROP_QUALITY, quality)
    return writer


def write_video(path: str | Path, frames: Iterable[np.ndarray], fps: float, quality: int = 85) -> int:
    """Write BGR frames to an MJPG AVI under a temporary name, then rename it.

    `quality` is the JPEG quality (0-100) of every frame. Returns the number
    of frames written.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    writer = None
    count = 0
    try:
        for frame in frames:
            if writer is None:
                h, w = frame.shape[:2]
                writer = mjpg_writer(tmp, fps, (w, h), quality, named=path)
            writer.write(frame)
            count += 1
    finally:
        if writer is not None:
            writer.release()
    if count:
        tmp.replace(path)
    return count


TIMESTAMPS_SUFFIX = ".timestamps.csv"


def timestamps_path(video: str | Path) -> Path:
    """Where a live recording keeps its frame times: cam1.avi -> cam1.timestamps.csv."""
    video = Path(video)
    return video.with_name(video.stem + TIMESTAMPS_SUFFIX)


def read_timestamps(path: Path) -> np.ndarray:
    """(N,) seconds of each written frame from a `frame,time_s` CSV; VideoError naming the file if it is not one."""
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise VideoError(f"cannot read the frame times ({exc.strerror})", path) from None
    if not lines or lines[0].replace(" ", "") != "frame,time_s":
        raise VideoError("not a frame-times file: the first line must be 'frame,time_s'", path)
    try:
        rows = np.array([[float(v) for v in line.split(",")] for line in lines[1:] if line.strip()]).reshape(-1, 2)
    except ValueError:
        raise VideoError("a row of the frame times is not two numbers", path) from None
    if len(rows) and (np.any(rows[:, 0] != np.arange(len(rows))) or np.any(np.diff(rows[:, 1]) <= 0)):
        raise VideoError("the frames must be numbered 0, 1, 2, ... with increasing times", path)
    return rows[:, 1]


def frame_slots(times_s: np.ndarray, fps: float) -> np.ndarray:
    """(N,) int: the frame period each recorded frame falls in, counted from the first frame.

    A camera that dropped frames skips periods; a camera running a little
    slower than `fps` skips one now and then. Two frames never share a period.
    Periods follow the camera's own frame grid (where in a period its frames
    mostly fall), and where two frames fall in one period the earlier takes
    the period before when that one is free: a frame its reader got late
    keeps its own period instead of pushing every later frame one on.
    """
    cycles = np.asarray(times_s, float) * fps
    phase = np.angle(np.exp(2j * np.pi * cycles).mean()) / (2 * np.pi)  # the grid's place within a period
    slots = np.round(cycles - phase).astype(int)
    after = np.append(slots[1:], np.iinfo(np.int64).max)
    before = np.insert(slots[:-1], 0, np.iinfo(np.int64).min)
    slots = slots - ((slots >= after) & (slots - 1 > before))
    slots -= slots[0]
    steps = np.arange(len(slots))
    return np.maximum.accumulate(slots - steps) + steps


class TimedRecording:
    """A live recording read on its own clock: frame k is the k-th frame period since its first frame,
    and a period in which the camera delivered nothing (a dropped frame) has no image.

    Behaves as a VideoSource whose `frame_count` counts periods.
    """

    def __init__(self, video: VideoSource, slots: np.ndarray) -> None:
        self.video = video
        self.slots = slots[: video.frame_count]
        self.frame_count = int(self.slots[-1]) + 1
        self._by_slot = np.full(self.frame_count, -1)
        self._by_slot[self.slots] = np.arange(len(self.slots))
        self.path, self.width, self.height, self.fps = video.path, video.width, video.height, video.fps

    @property
    def size(self) -> tuple[int, int]:
        return self.video.size

    @property
    def dropped(self) -> int:
        """Frame periods with no frame."""
        return self.frame_count - len(self.slots)

    def problems(self) -> list[str]:
        return self.video.problems()

    def read(self, index: int) -> np.ndarray | None:
        if index < 0 or index >= self.frame_count or self._by_slot[index] < 0:
            return None
        return self.video.read(int(self._by_slot[index]))

    def frames(self, start: int = 0, reuse: int = 0) -> Iterator[tuple[int, np.ndarray]]:
        first = int(np.searchsorted(self.slots, max(start, 0)))
        for index, frame in self.video.frames(first, reuse):
            yield int(self.slots[index]), frame

    def close(self) -> None:
        self.video.close()

    def __enter__(self) -> TimedRecording:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_recording(path: str | Path, fps: float) -> VideoSource | TimedRecording:
    """One camera's recording as a session reads it: through its frame times when a live
    capture left them beside the video (`timestamps_path`), else frame by frame."""
    video = VideoSource(path)
    times = timestamps_path(video.path)
    if not times.exists() or video.path.is_dir():
        return video
    try:
        stamps = read_timestamps(times)
        if len(stamps) < video.frame_count:
            raise VideoError(f"holds {len(stamps)} frame times but the video has {video.frame_count} frames", times)
    except BaseException:
        video.close()
        raise
    return TimedRecording(video, frame_slots(stamps, fps))


class SessionVideos:
    """Every camera's video of a session, read at session frames through the offsets.

    Session frame f of camera c is frame ``f + offsets[c]`` of its recording (see
    `open_recording`); where that falls outside the video there is no image (None).
    """

    def __init__(self, paths: Sequence[str | Path], offsets: Sequence[int], fps: float) -> None:
        if len(paths) != len(offsets):
            raise ValueError("one offset per video")
        self.offsets = list(offsets)
        self.sources: list[VideoSource | TimedRecording] = []
        try:
            for path in paths:
                self.sources.append(open_recording(path, fps))
        except BaseException:
            self.close()
            raise

    @property
    def frame_count(self) -> int:
        """Session frames up to the last one any camera has an image for."""
        return max(0, max(s.frame_count - o for s, o in zip(self.sources, self.offsets, strict=True)))

    def frame(self, session_frame: int) -> list[np.ndarray | None]:
        """(H, W, 3) BGR image of each camera at `session_frame`, None where it has none."""
        return [s.read(session_frame + o) for s, o in zip(self.sources, self.offsets, strict=True)]

    def close(self) -> None:
        for source in self.sources:
            source.close()

    def __enter__(self) -> SessionVideos:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
