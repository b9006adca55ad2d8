"""Headless processing of a session: videos in, labelled 2D points and 3D joints out.

Each camera's video is decoded and its blobs found in its own worker
process; the joints are then named across all cameras and frames, and the
labelled points triangulated in one vectorised pass.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import queue
import threading
import time
from collections.abc import Callable
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from chromocap.core.blobs import OUTLINE_MOMENTS, Blobs, detect_blobs_in_frames
from chromocap.core.camera import Camera, Rig
from chromocap.core.cleanup import FILLED, MEASURED, CleanupSettings, clean
from chromocap.core.corrections import CORRECTED, apply_corrections
from chromocap.core.labelling import SpareBlobs, label_blobs, label_by_other_views, label_lone_balls
from chromocap.core.plausibility import check_plausibility
from chromocap.core.relabel import camera_swaps, doubtful_joints, take_lengths
from chromocap.core.silhouette import refit_centres
from chromocap.core.skeleton import JOINTS
from chromocap.core.tracking import LABELLINGS, LabelTracker, swapped_runs
from chromocap.core.triangulation import Triangulation, triangulate
from chromocap.errors import ChromocapError, SessionError, VideoError
from chromocap.session.outputs import JointTrack
from chromocap.session.session import Session
from chromocap.session.video import open_recording

DEFAULT_CLEANUP = CleanupSettings()

ProgressCallback = Callable[[int, int], None]
"""Called with (frames done, frames in all) as camera frames are analysed."""


class Cancelled(ChromocapError):
    """Processing was stopped on request."""


@dataclass(frozen=True)
class CameraTrack:
    """Labelled detections of one camera over the session.

    points : (F, 12, 2) blob centres, raw pixels, NaN where a joint is unlabelled.
    areas : (F, 12) blob areas in pixels (0 where unlabelled).
    radii : (F, 12) fitted ball radius in pixels, 0 where unlabelled.
    flags : (F, 12) uint8 `core.tracking` flags (merged blobs, ambiguous views).
    has_image : (F,) whether the video has a frame at each session frame.
    spare : the blobs no joint was given in this camera's own pass.
    centroids : (F, 12, 2) the named blobs' pixel centroids, NaN where unlabelled.
    moments : (F, 12, 10) the named blobs' outline moments (`blobs.OUTLINE_MOMENTS`), NaN where none.
    (Both None for a take read back from its outputs.)
    """

    points: np.ndarray
    areas: np.ndarray
    radii: np.ndarray
    has_image: np.ndarray
    spare: SpareBlobs
    flags: np.ndarray
    centroids: np.ndarray | None = None
    moments: np.ndarray | None = None


@dataclass(frozen=True)
class ProcessResult:
    """Everything processing found.

    track : the 3D joints, after gap filling and smoothing if asked for.
    errors : (F, 12) RMS reprojection error in pixels, NaN where not triangulated.
    views : (F, 12, C) cameras used per joint-frame.
    cameras : the C per-camera tracks, in session camera order.
    status : (F, 12) `core.cleanup` bits: measured, filled, smoothed (0 = missing).
    suspect : (F, 12) a segment touching the joint changed length abruptly.
    """

    track: JointTrack
    errors: np.ndarray
    views: np.ndarray
    cameras: tuple[CameraTrack, ...]
    status: np.ndarray
    suspect: np.ndarray
    warnings: tuple[str, ...] = ()

    @property
    def measured(self) -> np.ndarray:
        """(F, 12) bool: the joint was triangulated (not filled in)."""
        return (self.status & MEASURED) > 0

    @property
    def filled(self) -> np.ndarray:
        """(F, 12) bool: the joint was filled in across a gap."""
        return (self.status & FILLED) > 0

    def summary(self) -> str:
        """One line on what was found, the same in the command line and the window."""
        frames, joints = self.status.shape
        return (f"{frames} frames, {int(self.measured.sum())} of {frames * joints} joint-frames triangulated, "
                f"{int(self.filled.sum())} filled")


@dataclass(frozen=True)
class OpenedSession:
    """A session whose calibration and videos have been checked."""

    session: Session
    cameras: list[Camera]
    frame_counts: list[int]
    warnings: tuple[str, ...] = ()

    @property
    def session_frames(self) -> int:
        """Number of session frames: up to the last frame any camera has."""
        return max(0, max(n - c.offset for n, c in zip(self.frame_counts, self.session.cameras, strict=True)))


def open_session(session: Session) -> OpenedSession:
    """Check that the calibration names every camera and each video opens with its size.

    Raises a ChromocapError naming the file and the problem. A recording cut
    short (its header promising more frames than decode) is not an error:
    its decodable frames are used and `warnings` says so.
    """
    cameras = session.load_cameras()
    counts = []
    warnings = []
    for i, (entry, cam) in enumerate(zip(session.cameras, cameras, strict=True)):
        with open_recording(session.video_path(i), session.fps) as video:
            if video.size != cam.size:
                raise VideoError(
                    f"frames are {video.width}x{video.height} but calibration camera {entry.name!r} "
                    f"is {cam.size[0]}x{cam.size[1]}", video.path,
                )
            counts.append(video.frame_count)
            warnings.extend(video.problems())
    opened = OpenedSession(session, cameras, counts, tuple(warnings))
    if opened.session_frames == 0:
        raise SessionError("no session frame has an image from any camera (check the offsets)", session.path)
    return opened


DETECTION_BATCH = 16
"""Frames of a camera detected together (numpy's cost per call shared) and handed on as one message."""

Deliver = Callable[[int, list[int] | None, list[Any]], None]
"""Called by a camera worker with (camera, session frames, their Blobs) for each batch,
and once at the end with (camera, None, the problems met reading its video)."""


CAMERA_LEAD = 2 * DETECTION_BATCH
"""Session frames a camera's worker may run ahead of the camera furthest behind before it waits."""

_PACE_POLL_SECONDS = 0.003
_FINISHED = 2**62


class _Pacer:
    """Keeps the camera workers abreast: a worker more than `CAMERA_LEAD` frames ahead of the
    slowest camera still going waits for it.

    There are more cameras than cores, and the system does not share the cores
    fairly among the workers: one camera would finish early while another,
    left with a shared core, ran on alone at the end. Waiting hands the core
    over. `positions` holds each camera's next session frame (a shared array
    between processes, a list between threads).
    """

    def __init__(self, positions: Any) -> None:
        self.positions = positions

    def reached(self, index: int, frame: int, stop: Any) -> None:
        """Camera `index` has handed on the session frames before `frame`: wait while it is too far ahead."""
        self.positions[index] = frame
        while frame - min(self.positions) > CAMERA_LEAD and not stop.is_set():
            time.sleep(_PACE_POLL_SECONDS)

    def finished(self, index: int) -> None:
        """Camera `index` has stopped (done or failed): no camera waits for it."""
        self.positions[index] = _FINISHED


def _detect_camera(
    opened: OpenedSession, index: int, frame_count: int, deliver: Deliver, stop: Any, pacer: _Pacer,
) -> None:
    """Find the blobs of one camera at every session frame it has, in order, handing them
    on a batch at a time (see `Deliver`), kept abreast of the other cameras by `pacer`."""
    session = opened.session
    entry = session.cameras[index]
    batch_frames: list[int] = []
    batch_images: list[np.ndarray] = []

    def hand_on() -> None:
        if batch_frames:
            deliver(index, list(batch_frames), detect_blobs_in_frames(batch_images, session.detection))
            pacer.reached(index, batch_frames[-1] + 1, stop)
            batch_frames.clear()
            batch_images.clear()

    try:
        with open_recording(session.video_path(index), session.fps) as video:
            # Each batch is detected before the next frame is read: a ring of one batch's frames will do.
            for video_index, frame in video.frames(max(0, entry.offset), reuse=DETECTION_BATCH):
                if stop.is_set():
                    raise Cancelled("processing cancelled")
                f = video_index - entry.offset
                if f >= frame_count:
                    break
                if batch_images and frame.shape != batch_images[0].shape:
                    hand_on()
                batch_frames.append(f)
                batch_images.append(frame)
                if len(batch_frames) == DETECTION_BATCH:
                    hand_on()
            hand_on()
            problems = [p for p in video.problems() if p not in opened.warnings]
    finally:
        pacer.finished(index)
    deliver(index, None, problems)


class _Detections:
    """What the camera workers have handed on so far."""

    def __init__(self, cameras: int, frame_count: int) -> None:
        self.frame_count = frame_count
        self.blobs: list[list[Blobs | None]] = [[None] * frame_count for _ in range(cameras)]
        self.complete = [0] * cameras  # each camera's session frames before this are all in
        self.problems: list[list[str] | None] = [None] * cameras
        self.frames_in = 0

    def take(self, index: int, frames: list[int] | None, payload: list[Any]) -> None:
        if frames is None:
            self.problems[index] = payload
            self.complete[index] = self.frame_count
            return
        for f, found in zip(frames, payload, strict=True):
            self.blobs[index][f] = found
        self.complete[index] = frames[-1] + 1
        self.frames_in += len(frames)

    @property
    def ready(self) -> int:
        """Session frames before this have every camera's blobs (or none where a camera has no image)."""
        return min(self.complete)

    @property
    def finished(self) -> bool:
        return all(p is not None for p in self.problems)


def label_paper(blobs: list[Blobs | None], colour_joints: dict[int, tuple[int, ...]]) -> np.ndarray:
    """The thesis' labelling in one camera: the higher of two blobs is the upper joint,
    a lone blob the nearest last-seen joint. Returns (F, 12) blob indices, -1 where none."""
    assignment = np.full((len(blobs), len(JOINTS)), -1)
    last_known = np.full((len(JOINTS), 2), np.nan)
    for f, found in enumerate(blobs):
        if found is None:
            continue
        assignment[f] = label_blobs(found, colour_joints, last_known)
        named = assignment[f] >= 0
        last_known[named] = found.centres[assignment[f, named]]
    return assignment


_BLOB_FIELDS = ("centres", "centroids", "areas", "colours", "bboxes", "radii", "moments")


def _concatenated(found: list[Blobs]) -> list[np.ndarray]:
    """The Blobs' seven arrays (`_BLOB_FIELDS`), each joined over the list; NaN moments where none were kept."""
    full = [b if b.moments is not None else replace(b, moments=np.full((len(b), len(OUTLINE_MOMENTS)), np.nan))
            for b in found]
    return [np.concatenate([getattr(b, name) for b in full]) for name in _BLOB_FIELDS]


def _camera_track(blobs: list[Blobs | None], assignment: np.ndarray, flags: np.ndarray) -> CameraTrack:
    """Points, areas, radii, centroids and outline moments of the named blobs, and the blobs left unnamed.

    blobs : one camera's Blobs per session frame (None where it has no image);
    assignment : (F, 12) blob index per joint, -1 where none.
    """
    has_image = np.array([b is not None for b in blobs], bool)
    found = [b for b in blobs if b is not None]
    counts = np.array([len(b) if b is not None else 0 for b in blobs])
    first = np.concatenate([[0], np.cumsum(counts)])  # each frame's first blob in the take's list
    # The take's blobs in one list, with one blank blob at the end for the joints not named.
    blank = Blobs(np.full((1, 2), np.nan), np.full((1, 2), np.nan), np.zeros(1, np.int64), np.zeros(1, np.uint8),
                  np.zeros((1, 4), np.int32), np.zeros(1), np.full((1, len(OUTLINE_MOMENTS)), np.nan))
    centres, centroids, areas, colours, _, radii, moments = _concatenated([*found, blank])
    named = assignment >= 0
    which = np.where(named, first[:-1, None] + assignment, first[-1])  # (F, 12) into the list
    used = np.zeros(first[-1], bool)
    used[which[named]] = True
    spare = np.nonzero(~used)[0]
    leftover = SpareBlobs(np.searchsorted(first, spare, side="right") - 1, colours[spare], centres[spare],
                          areas[spare], radii[spare])
    return CameraTrack(centres[which], areas[which], radii[which], has_image, leftover, flags, centroids[which],
                       moments[which])


OTHER_BALL_PX = 12.0
"""A left-out view whose blob lies farther than this (and than its ball's diameter) from the point's image
shows another ball: a partly hidden ball's centre errs by its radius at most."""


def _views_of_other_balls(cameras: list[Camera], solved: Triangulation, pixels: np.ndarray, radii: np.ndarray,
                          ) -> np.ndarray:
    """(C, N) bool: the named views that triangulation left out of a solved point and that lie too far
    from its image to be that ball (`OTHER_BALL_PX`). pixels : (C, N, 2) raw; radii : (C, N) pixels."""
    left_out = np.isfinite(pixels[..., 0]) & ~solved.views.T & np.isfinite(solved.points).all(axis=1)
    if not left_out.any():
        return left_out
    with np.errstate(invalid="ignore"):
        error = np.linalg.norm(Rig.of(cameras).project(solved.points) - pixels, axis=-1)
        return left_out & (error > np.maximum(OTHER_BALL_PX, 2 * radii))


_UNNAMED = (np.nan, 0, 0.0, np.nan, np.nan)
"""What an unnamed view holds in each of `_mend_names`' arrays (as in `CameraTrack`)."""


def _mend_names(
    cameras: list[Camera], per_view: tuple[np.ndarray, ...], first: Triangulation, fresh: np.ndarray,
    colour_joints: dict[int, tuple[int, ...]], corrected: np.ndarray,
) -> Triangulation:
    """Mend, over the whole take, the names the tracker got wrong frame by frame, and triangulate again
    where they changed: runs followed under swapped names (in every camera, then in one), views of other
    balls the triangulation left out, and two-view points the actor's own segment lengths deny.

    per_view : the labelled views' pixels (C, F, 12, 2) first, then their areas, radii, centroids and
    outline moments, each (C, F, 12, ...), changed in place. first : the pixels' triangulation.
    corrected : (C, F, 12) bool, views the user named by hand: never changed here.
    """
    pixels = per_view[0]
    count_c, frame_count = pixels.shape[:2]
    flat_pixels = pixels.reshape(count_c, -1, 2)

    def joints_of(solved: Triangulation) -> np.ndarray:
        return solved.points.reshape(frame_count, len(JOINTS), 3)

    # A run followed under swapped names shows in wandering segment lengths: swap it back.
    runs = [(j, k, start, stop, slice(None)) for j, k, start, stop in swapped_runs(joints_of(first), fresh,
                                                                                    colour_joints)
            if not corrected[:, start:stop][..., [j, k]].any()]
    if runs:
        _swap_names(per_view, runs)
        first = triangulate(cameras, flat_pixels)
    # A run one camera named swapped shows in segments far from the actor's own lengths: swap it there.
    one_camera = [(j, k, start, stop, c) for j, k, start, stop, c in
                  camera_swaps(cameras, pixels, joints_of(first), fresh, colour_joints)
                  if not corrected[c, start:stop][:, [j, k]].any()]
    if one_camera:
        _swap_names(per_view, one_camera)
        first = triangulate(cameras, flat_pixels)
    # The triangulation left out these views: named wrongly, they must not show under that name either.
    wrong = _views_of_other_balls(cameras, first, flat_pixels, per_view[2].reshape(count_c, -1))
    # Two views of two balls that met by chance: the actor's own segment lengths deny the point.
    met_by_chance = doubtful_joints(joints_of(first), first.views.sum(axis=1).reshape(frame_count, len(JOINTS)),
                                    take_lengths(joints_of(first)))
    wrong |= met_by_chance.reshape(1, -1) & np.isfinite(flat_pixels[..., 0])
    wrong &= ~corrected.reshape(count_c, -1)
    for array, blank in zip(per_view, _UNNAMED, strict=True):
        array.reshape(count_c, frame_count * len(JOINTS), -1)[wrong] = blank
    return triangulate(cameras, flat_pixels) if met_by_chance.any() else first


def _swap_names(per_view: tuple[np.ndarray, ...], runs: list[tuple[int, int, int, int, int | slice]]) -> None:
    """Give joints j and k each other's views in frames start..stop of the camera(s) given, in every array."""
    for j, k, start, stop, cameras in runs:
        for array in per_view:
            array[cameras, start:stop, [j, k]] = array[cameras, start:stop, [k, j]]


KNOWN_OUTLINE_PASSES = 1
"""Rounds of fitting each ball's known outline around its triangulated point, then triangulating again
(a second round moved the takes' RMS by 0.01 mm at most)."""

BALL_SIZE_TOLERANCE = 0.25
"""The balls' size measured from the footage may differ from [calibration.balls] by this share before it is said."""


def _ball_sizes_mm(cameras: list[Camera], points: np.ndarray, areas: np.ndarray, radii: np.ndarray,
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each view's ball radius in millimetres as its blob shows it (fitted pixel radius x depth / focal
    length), NaN where a view has no blob or its point lies behind the camera (wrong there); with the
    depths (C, N) and focal lengths (C, 1) used.

    points : (N, 3) triangulated; areas, radii : (C, N) blob areas and fitted pixel radii.
    """
    depth = np.stack([cam.to_camera(points)[:, 2] for cam in cameras])
    focal = np.array([cam.matrix[0, 0] for cam in cameras])[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where((areas > 0) & (depth > 0), radii * depth / focal, np.nan), depth, focal


def _ball_radius(opened: OpenedSession, points: np.ndarray, areas: np.ndarray, radii: np.ndarray,
                 ) -> tuple[float, str | None]:
    """The balls' radius in millimetres: `[calibration.balls]`'s, or the footage's with a warning
    where they disagree by more than `BALL_SIZE_TOLERANCE` (another set of balls, a wrong setting).

    points : (N, 3) first triangulation; areas, radii : (C, N) blob areas and fitted pixel radii.
    """
    configured = opened.session.ball_diameter_mm / 2
    sizes, _, _ = _ball_sizes_mm(opened.cameras, points, areas, radii)
    if np.isfinite(sizes).sum() < 50:
        return configured, None
    measured = float(np.nanmedian(sizes))
    if abs(measured / configured - 1) <= BALL_SIZE_TOLERANCE:
        return configured, None
    return measured, (f"the balls look {2 * measured:.0f} mm across in the footage but [calibration.balls] "
                      f"diameter_mm is {2 * configured:g}: ball centres are fitted for the size the footage shows")


def visible_share(cameras: list[Camera], points: np.ndarray, areas: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """How much of each detected ball's disk the blob shows, from the ball's true size.

    The ball's radius in millimetres is estimated from the data itself (the
    median of fitted pixel radius x depth / focal length); each view's
    expected disk then follows from its depth. A partly hidden ball shows a
    smaller share, and its centre is less certain.

    points : (N, 3) first triangulation; areas, radii : (C, N) per view.
    Returns (C, N) share, NaN where a view has no detection or no depth.
    """
    sizes, depth, focal = _ball_sizes_mm(cameras, points, areas, radii)
    with np.errstate(invalid="ignore", divide="ignore"):
        if not np.isfinite(sizes).any():
            return np.full(areas.shape, np.nan)
        radius_mm = np.nanmedian(sizes)
        expected = np.pi * (focal * radius_mm / depth) ** 2
        return np.where((areas > 0) & (depth > 0), areas / expected, np.nan)


_worker_queue: Any = None
_worker_halt: Any = None
_worker_pacer: Any = None


_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters
_WORKER_HEAP_BYTES = 256 * 2**20


def _keep_freed_memory() -> None:
    """Let this process reuse the memory it frees rather than hand it back to the system (glibc).

    Detecting a batch makes and frees arrays of a few hundred kilobytes over and
    over; by default glibc maps each afresh and returns it when freed, and the
    kernel's page faults then cost a fifth as much as the detection. A worker
    lives for one take, so keeping its heap is harmless. Elsewhere this does nothing.
    """
    try:
        libc = ctypes.CDLL("libc.so.6")
        libc.mallopt(_M_MMAP_THRESHOLD, _WORKER_HEAP_BYTES // 4)
        libc.mallopt(_M_TRIM_THRESHOLD, _WORKER_HEAP_BYTES)
    except (OSError, AttributeError):
        pass


def _init_worker(queue: Any, halt: Any, positions: Any) -> None:
    """Runs once in each worker process: keep the queue to the main process, the stop flag
    and the cameras' shared positions."""
    global _worker_queue, _worker_halt, _worker_pacer
    _worker_queue, _worker_halt, _worker_pacer = queue, halt, _Pacer(positions)
    _keep_freed_memory()
    # Everything put is read unless processing stops early; then exiting must not wait on it.
    queue.cancel_join_thread()


def _pack(found: list[Blobs]) -> tuple[np.ndarray, list[np.ndarray]]:
    """A batch's Blobs as their counts and seven arrays: one pickle of a few arrays costs
    a tenth of pickling sixteen small objects of seven arrays each."""
    return np.array([len(b) for b in found]), _concatenated(found)


def _unpack(packed: tuple[np.ndarray, list[np.ndarray]]) -> list[Blobs]:
    counts, arrays = packed
    cuts = np.concatenate([[0], np.cumsum(counts)]).tolist()
    return [Blobs(*(a[start:stop] for a in arrays)) for start, stop in zip(cuts[:-1], cuts[1:], strict=True)]


def _deliver_from_worker(index: int, frames: list[int] | None, payload: list[Any]) -> None:
    _worker_queue.put((index, frames, payload if frames is None else _pack(payload)))


def _receive_from_worker(index: int, frames: list[int] | None, payload: Any) -> tuple[int, list[int] | None, list[Any]]:
    return index, frames, payload if frames is None else _unpack(payload)


def _camera_in_worker(opened: OpenedSession, index: int, frame_count: int) -> None:
    _detect_camera(opened, index, frame_count, _deliver_from_worker, _worker_halt, _worker_pacer)


def _analyse_all_cameras(
    opened: OpenedSession, frame_count: int, total: int, progress: ProgressCallback | None,
    stop: threading.Event, use_processes: bool, start_method: str | None,
    on_ready: Callable[[_Detections], None],
) -> _Detections:
    """Run `_detect_camera` for every camera in parallel; this thread gathers what they hand on,
    calls `on_ready` whenever more session frames are complete, and reports progress."""
    count = len(opened.session.cameras)
    detections = _Detections(count, frame_count)
    executor: Executor
    if use_processes:
        if start_method is None:
            # Forking is fastest, but unsafe once the parent runs other threads.
            can_fork = "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1
            start_method = "fork" if can_fork else "spawn"
        context = multiprocessing.get_context(start_method)
        messages: Any = context.Queue()
        halt: Any = context.Event()
        positions = context.RawArray("q", count)  # read and written without a lock: a stale value only waits longer
        executor = ProcessPoolExecutor(count, mp_context=context, initializer=_init_worker,
                                       initargs=(messages, halt, positions))
        with executor:
            futures = [executor.submit(_camera_in_worker, opened, i, frame_count) for i in range(count)]
            _gather(futures, messages, halt, detections, total, progress, stop, on_ready, _receive_from_worker)
        return detections
    messages = queue.Queue()
    executor = ThreadPoolExecutor(count, thread_name_prefix="camera")
    with executor:
        pacer = _Pacer([0] * count)
        futures = [executor.submit(_detect_camera, opened, i, frame_count, lambda *m: messages.put(m), stop, pacer)
                   for i in range(count)]
        _gather(futures, messages, stop, detections, total, progress, stop, on_ready, lambda *m: m)
    return detections


def _gather(
    futures: list[Future], messages: Any, halt: Any, detections: _Detections, total: int,
    progress: ProgressCallback | None, stop: threading.Event, on_ready: Callable[[_Detections], None],
    receive: Callable[..., tuple[int, list[int] | None, list[Any]]],
) -> None:
    try:
        while not detections.finished:
            try:
                detections.take(*receive(*messages.get(timeout=0.05)))
                while True:  # take all that waits, so that the tracker gets whole runs of frames
                    detections.take(*receive(*messages.get_nowait()))
            except queue.Empty:
                pass
            for future in futures:
                if future.done():
                    future.result()  # raises a worker's error here
            if stop.is_set():
                halt.set()
                raise Cancelled("processing cancelled")
            on_ready(detections)
            if progress is not None:
                progress(detections.frames_in, total)
    except BaseException:
        halt.set()
        for future in futures:
            future.cancel()
        raise


def process_session(
    opened: OpenedSession, progress: ProgressCallback | None = None, stop: threading.Event | None = None,
    use_processes: bool = True, start_method: str | None = None, labelling: str = "tracking",
    cleanup: CleanupSettings = DEFAULT_CLEANUP,
) -> ProcessResult:
    """Detect, label and triangulate every session frame.

    Each camera is analysed in its own worker (a process by default, a thread
    with `use_processes=False`; `start_method` picks how processes start, by
    default "fork" where it is safe and "spawn" elsewhere, as in a GUI).
    `labelling` is "tracking" (joints followed in 3D across views and time,
    see `core.tracking`) or "paper" (the thesis rule, camera by camera).
    `cleanup` says how long a gap to fill and whether to smooth. `progress(done, total)` is called from the
    calling thread about twenty times a second; setting `stop` cancels
    (raises Cancelled).
    """
    session = opened.session
    frame_count = opened.session_frames
    stop = stop or threading.Event()
    totals = [
        max(0, min(n - c.offset, frame_count) - max(0, -c.offset))
        for n, c in zip(opened.frame_counts, session.cameras, strict=True)
    ]
    total = sum(totals)
    if labelling not in LABELLINGS:
        raise ValueError(f"labelling must be one of {LABELLINGS}")
    colour_joints = session.colour_joints()
    count_c = len(session.cameras)
    tracker = LabelTracker(opened.cameras, colour_joints, frame_count) if labelling != "paper" else None

    def track_ready(detections: _Detections) -> None:
        # Label the frames every camera has delivered while the videos go on decoding.
        if tracker is not None and detections.ready > tracker.frames_added:
            tracker.add([[detections.blobs[c][f] for c in range(count_c)]
                         for f in range(tracker.frames_added, detections.ready)])

    analysed = _analyse_all_cameras(opened, frame_count, total, progress, stop, use_processes, start_method,
                                    track_ready)
    detected = analysed.blobs
    warnings = list(opened.warnings) + [line for problems in analysed.problems for line in problems or ()]
    if progress is not None:
        progress(total, total)
    if tracker is None:
        assignment = np.stack([label_paper(blobs, colour_joints) for blobs in detected], axis=1)
        flags = np.zeros(assignment.shape, np.uint8)
    else:
        track_ready(analysed)
        tracked = tracker.result()
        assignment, flags = tracked.assignment, tracked.flags
    apply_corrections(assignment, flags, session.corrections, [c.name for c in session.cameras])
    tracks = [_camera_track(detected[c], assignment[:, c], flags[:, c]) for c in range(count_c)]
    pixels = np.stack([t.points for t in tracks])  # (C, F, 12, 2)
    blob_areas = np.stack([t.areas for t in tracks])
    blob_radii = np.stack([t.radii for t in tracks])
    centroids = np.stack([t.centroids for t in tracks])
    moments = np.stack([t.moments for t in tracks])
    if labelling != "paper":
        own = pixels.copy()
        label_by_other_views(opened.cameras, pixels, blob_areas, blob_radii, [t.spare for t in tracks], colour_joints)
        # A blob named from the other views kept no outline moments here: it keeps its free fit.
        moments[~(pixels == own).all(axis=-1)] = np.nan
    flat_pixels = pixels.reshape(count_c, -1, 2)
    first = triangulate(opened.cameras, flat_pixels)
    if labelling != "paper":
        # What the user corrected by hand stays as they left it.
        corrected = (np.stack([t.flags for t in tracks]) & CORRECTED) > 0  # (C, F, 12)
        first = _mend_names(opened.cameras, (pixels, blob_areas, blob_radii, centroids, moments), first,
                            tracked.fresh, colour_joints, corrected)
        # Balls only one camera sees, named by elimination: they add no 3D, but they are those joints.
        lone = pixels.copy()
        label_lone_balls(opened.cameras, pixels, blob_areas, blob_radii, [t.spare for t in tracks], colour_joints,
                         first.points.reshape(frame_count, len(JOINTS), 3), corrected)
        moments[~(pixels == lone).all(axis=-1)] = np.nan
    radius_mm, note = _ball_radius(opened, first.points, blob_areas.reshape(count_c, -1),
                                   blob_radii.reshape(count_c, -1))
    if note:
        warnings.append(note)
    free_centres = flat_pixels.copy()
    for done in range(1, KNOWN_OUTLINE_PASSES + 1):
        flat_pixels[...] = refit_centres(opened.cameras, first.points, free_centres, centroids.reshape(count_c, -1, 2),
                                         moments.reshape(count_c, -1, len(OUTLINE_MOMENTS)), radius_mm)
        if done < KNOWN_OUTLINE_PASSES:  # the last round's depths serve the weights below as they are
            first = triangulate(opened.cameras, flat_pixels)
    tracks = tuple(
        CameraTrack(pixels[c], blob_areas[c], blob_radii[c], t.has_image, t.spare, t.flags, centroids[c], moments[c])
        for c, t in enumerate(tracks)
    )
    share = visible_share(opened.cameras, first.points, blob_areas.reshape(len(tracks), -1),
                          blob_radii.reshape(len(tracks), -1))
    result = triangulate(opened.cameras, flat_pixels, weights=np.clip(share, 0.05, 1.0) ** 2)
    cleaned = clean(result.points.reshape(frame_count, len(JOINTS), 3), session.fps, cleanup)
    track = JointTrack(np.arange(frame_count), cleaned.joints, session.fps)
    errors = result.errors.reshape(frame_count, len(JOINTS))
    report = check_plausibility(opened.cameras, [c.name for c in session.cameras], pixels,
                                result.points.reshape(frame_count, len(JOINTS), 3), errors,
                                (cleaned.status & MEASURED) > 0,
                                result.views.reshape(frame_count, len(JOINTS), len(tracks)))
    return ProcessResult(
        track,
        errors,
        result.views.reshape(frame_count, len(JOINTS), len(tracks)),
        tracks,
        cleaned.status,
        cleaned.suspect,
        tuple(warnings) + report.warnings,
    )
