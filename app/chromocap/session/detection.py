"""The camera workers: each camera's video decoded and its blobs found, in parallel.

Each camera has its own worker (a process by default, so that the cameras
decode on every core); the main process gathers the blobs they hand on as
they come. Kept apart from the rest of processing, and light to import, so
that the command line can set the videos decoding before it loads the rest
of the pipeline (concurrent.futures and multiprocessing too load only where
a pool needs them: with the modules they bring, a twentieth of a second).
"""

from __future__ import annotations

import contextlib
import ctypes
import gc
import os
import queue
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from types import TracebackType
from typing import TYPE_CHECKING, Any, TypeVar

import cv2
import numpy as np

from chromocap.core.blobs import BLOB_FIELDS, Blobs, CameraGates, Outlines, detect_blobs_in_frames, join_blob_arrays
from chromocap.core.camera import Camera
from chromocap.core.colour import bright_bytes
from chromocap.errors import ChromocapError, SessionError, VideoError
from chromocap.session.forked import ForkedWorkers, SharedFlag, shared_integers
from chromocap.session.session import Session
from chromocap.session.video import open_recording

if TYPE_CHECKING:
    from concurrent.futures import Executor

ProgressCallback = Callable[[int, int], None]
"""Called with (frames done, frames in all) as camera frames are analysed."""


class Cancelled(ChromocapError):
    """Processing was stopped on request."""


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
    warnings = list(session.marker_warnings())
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


DETECTION_BATCH = 32
"""Frames of a camera detected together (numpy's cost per call shared) and handed on as one message."""

Deliver = Callable[[int, list[int] | None, list[Any]], None]
"""Called by a camera worker with (camera, session frames, their Blobs) for each batch, and once at the
end with (camera, None, [the problems met reading its video, the DetectionSettings it ended with])."""


FINAL_BATCH = 8
"""Frames per batch over a camera's last `DETECTION_BATCH` frames: the labelling can start on a take's
last frames only once every camera has handed them on, and finishing waits for it; in small batches
it has most of them done by then (on the bench take, the labelling left once the last camera was done
went from 14-36 ms to 7-12 ms)."""

CAMERA_LEAD = DETECTION_BATCH
"""Session frames a camera's worker may run ahead of the camera furthest behind before it waits.
One batch: with two, the cameras finished up to 100 ms apart on the bench take, a core idle meanwhile
(0-30 ms apart with one)."""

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


def _detect_camera(session: Session, index: int, deliver: Deliver, stop: Any, pacer: _Pacer) -> None:
    """Find the blobs of one camera at every session frame it has, in order, handing them
    on a batch at a time (see `Deliver`), kept abreast of the other cameras by `pacer`.

    A camera that shows its balls dim has its gates lowered as soon as its first batches hold blobs
    enough to tell (`blobs.CameraGates`; that batch is detected again), and its problems say so."""
    entry = session.cameras[index]
    batch_frames: list[int] = []
    batch_images: list[np.ndarray] = []
    batch_bright: list[np.ndarray] = []
    gates = CameraGates(session.detection)

    def hand_on() -> None:
        if batch_frames:
            found = detect_blobs_in_frames(batch_images, gates.gates, batch_bright)
            if gates.judge(batch_images, found):
                found = detect_blobs_in_frames(batch_images, gates.gates)
            deliver(index, list(batch_frames), found)
            pacer.reached(index, batch_frames[-1] + 1, stop)
            batch_frames.clear()
            batch_images.clear()
            batch_bright.clear()

    try:
        with open_recording(session.video_path(index), session.fps) as video:
            # Each batch is detected before the next frame is read: a ring of one batch's frames will do.
            for video_index, frame in video.frames(max(0, entry.offset), reuse=DETECTION_BATCH):
                if stop.is_set():
                    raise Cancelled("processing cancelled")
                f = video_index - entry.offset
                if batch_images and frame.shape != batch_images[0].shape:
                    hand_on()
                batch_frames.append(f)
                batch_images.append(frame)
                # The brightness gate reads the whole frame: now, while the decoder's writing is still in cache.
                batch_bright.append(bright_bytes(frame, gates.gates.min_value))
                left = video.frame_count - 1 - video_index
                if len(batch_frames) >= (DETECTION_BATCH if left >= DETECTION_BATCH else FINAL_BATCH):
                    hand_on()
            hand_on()
            problems = video.problems() + ([gates.note(entry.name)] if gates.lowered else [])
    finally:
        pacer.finished(index)
    deliver(index, None, [problems, gates.gates])


class Detections:
    """What the camera workers have handed on so far, of a take checked as `opened`.

    blobs : per camera, per session frame, the Blobs found (None until handed on, or where the
    camera has no image); problems : per camera, what reading its video met that `opened` did not
    already warn of (None until the camera is done); gates : per camera, the detection settings
    its blobs were found with (the session's, or lower for a dim camera: `_detect_camera`);
    frames_in : camera frames handed on so far, of `total`.
    """

    def __init__(self, opened: OpenedSession) -> None:
        self.frame_count = frame_count = opened.session_frames
        self.total = sum(max(0, min(n - c.offset, frame_count) - max(0, -c.offset))
                         for n, c in zip(opened.frame_counts, opened.session.cameras, strict=True))
        cameras = len(opened.cameras)
        self._known = set(opened.warnings)
        self.blobs: list[list[Blobs | None]] = [[None] * frame_count for _ in range(cameras)]
        self.complete = [0] * cameras  # each camera's session frames before this are all in
        self.problems: list[list[str] | None] = [None] * cameras
        self.gates = [opened.session.detection] * cameras
        self.frames_in = 0

    def take(self, index: int, frames: list[int] | None, payload: list[Any]) -> None:
        """Keep what camera `index`'s worker handed on (see `Deliver`)."""
        if frames is None:
            problems, self.gates[index] = payload
            self.problems[index] = [p for p in problems if p not in self._known]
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


_worker_queue: Any = None
_worker_halt: Any = None
_worker_pacer: Any = None


_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters
_WORKER_HEAP_BYTES = 256 * 2**20


def _glibc(*calls: tuple[Any, ...]) -> None:
    """Make these calls into the C library, each (function name, its arguments...); where there is
    no glibc (or not that function), nothing."""
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL("libc.so.6")
        for name, *args in calls:
            getattr(libc, name)(*args)


def _keep_freed_memory() -> None:
    """Let this process reuse the memory it frees rather than hand it back to the system (glibc).

    Detecting a batch makes and frees arrays of a few hundred kilobytes over and
    over; by default glibc maps each afresh and returns it when freed, and the
    kernel's page faults then cost a fifth as much as the detection. A worker
    lives for one take, so keeping its heap is harmless. Elsewhere this does nothing.
    """
    _glibc(("mallopt", _M_MMAP_THRESHOLD, _WORKER_HEAP_BYTES // 4), ("mallopt", _M_TRIM_THRESHOLD, _WORKER_HEAP_BYTES))


_GLIBC_DEFAULT_THRESHOLD = 128 * 1024


def _return_freed_memory() -> None:
    """Undo `_keep_freed_memory` once this worker's camera is done, and hand back what its heap holds
    free: the spare calls that may follow (`SpareWorkers`) make and free arrays of many megabytes
    once each, whose memory should go back to the system rather than stay with an idle worker."""
    _glibc(("mallopt", _M_MMAP_THRESHOLD, _GLIBC_DEFAULT_THRESHOLD),
           ("mallopt", _M_TRIM_THRESHOLD, _GLIBC_DEFAULT_THRESHOLD), ("malloc_trim", 0))


_PR_SET_PDEATHSIG = 1  # Linux's prctl option


def _leave_with_parent() -> None:
    """Have the system end this process when the one that started it ends (Linux; elsewhere nothing).

    The command line leaves at once once its files are written, and the camera workers, idle by
    then, would otherwise wait on their task queue for ever.
    """
    _glibc(("prctl", _PR_SET_PDEATHSIG, signal.SIGKILL))


def _init_worker(queue: Any, halt: Any, positions: Any, fresh: bool) -> None:
    """Runs once in each worker process: keep the queue to the main process (a multiprocessing queue,
    or a forked worker's `WorkerLine`), the stop flag and the cameras' shared positions; `fresh` when
    the process was started afresh, not forked."""
    global _worker_queue, _worker_halt, _worker_pacer
    _worker_queue, _worker_halt, _worker_pacer = queue, halt, _Pacer(positions)
    gc.enable()  # the command line forks its workers before it turns the collector back on
    _keep_freed_memory()
    _leave_with_parent()
    if fresh:  # a forked worker has its parent's setting (see `CameraWorkers`)
        cv2.setNumThreads(1)
    # Everything put is read unless processing stops early; then exiting must not wait on it.
    queue.cancel_join_thread()


def _pack(found: list[Blobs]) -> tuple[np.ndarray, list[np.ndarray]]:
    """A batch's Blobs as their counts and ten arrays: one pickle of a few arrays costs
    a tenth of pickling sixteen small objects of ten arrays each."""
    outlines = Outlines.join([b.outlines if b.outlines is not None else Outlines.empty(len(b)) for b in found])
    return np.array([len(b) for b in found]), [*join_blob_arrays(found), outlines.counts, outlines.points,
                                               outlines.weights]


def _unpack(packed: tuple[np.ndarray, list[np.ndarray]]) -> list[Blobs]:
    counts, arrays = packed
    cuts = np.concatenate([[0], np.cumsum(counts)]).tolist()
    per_blob, outlines = arrays[:len(BLOB_FIELDS)], Outlines(*arrays[len(BLOB_FIELDS):])
    return [Blobs(*(a[start:stop] for a in per_blob), lines)
            for start, stop, lines in zip(cuts[:-1], cuts[1:], outlines.pieces(cuts), strict=True)]


def _deliver_from_worker(index: int, frames: list[int] | None, payload: list[Any]) -> None:
    _worker_queue.put((index, frames, payload if frames is None else _pack(payload)))


def _receive_from_worker(index: int, frames: list[int] | None, payload: Any) -> tuple[int, list[int] | None, list[Any]]:
    return index, frames, payload if frames is None else _unpack(payload)


Result = TypeVar("Result")


def _then_return_memory(call: Callable[..., Result], *args: Any, **kwargs: Any) -> Result:
    """call(*args, **kwargs) in a worker, whose heap then hands back what it holds free (the worker
    idles until its next call, and a camera's batches or a long take's points are many megabytes)."""
    try:
        return call(*args, **kwargs)
    finally:
        _return_freed_memory()


def _camera_in_worker(session: Session, index: int) -> None:
    _then_return_memory(_detect_camera, session, index, _deliver_from_worker, _worker_halt, _worker_pacer)
    # What the main process asks of a spare worker next (`SpareWorkers`), loaded now, while it labels the
    # last frames, rather than inside its first call, on which it then waits.
    import chromocap.core.silhouette
    import chromocap.core.triangulation
    import chromocap.session.outputs  # noqa: F401


class SpareWorkers:
    """The camera workers' processes once their videos are decoded, idle while the main process
    finishes the take alone: `beside` runs a call in one of them meanwhile."""

    def __init__(self, executor: Executor | ForkedWorkers | None) -> None:
        self._executor = executor

    @property
    def there(self) -> bool:
        """Whether there are workers to run calls beside this process (else `beside` calls wait to be asked)."""
        return self._executor is not None

    def beside(self, call: Callable[..., Result], *args: Any, **kwargs: Any) -> Callable[[], Result]:
        """Start call(*args, **kwargs) in a spare worker process; the function returned waits for its
        result and gives it (or raises its error). Where no worker can take it, the call is made here
        when its result is asked for."""
        if self._executor is not None:
            from concurrent.futures import BrokenExecutor

            try:
                future = self._executor.submit(_then_return_memory, call, *args, **kwargs)
            except (RuntimeError, BrokenExecutor):  # shut down, or a worker died
                pass
            else:
                def result() -> Result:
                    try:
                        return future.result()
                    except BrokenExecutor:
                        return call(*args, **kwargs)
                return result
        return lambda: call(*args, **kwargs)


SPARE_WORKERS_UP_TO = 3000
"""Session frames up to which the camera workers stay on to share the finishing (`SpareWorkers`).
Each call hands a worker copies of half the take's arrays, and three workers stay alive meanwhile:
on the bench's 300 frames that costs a few megabytes, on 10,000 frames it held 180 MB more at the
finishing's peak (287 MB with the workers gone, proportional set size) for the same few percent of
the time."""


class CameraWorkers:
    """`_detect_camera` running for every camera of a session, started at once (decoding begins
    as soon as this is made, so that checking the session with `open_session` can go on meanwhile);
    `gather` then collects what they hand on.

    Each camera has its own worker: a process by default, a thread with
    `use_processes=False`. `start_method` picks how processes start: by
    default "fork" where it is safe (no other thread running: the workers
    are then forked straight from this process, see `forked`) and "spawn"
    elsewhere, as in a GUI (a multiprocessing pool). Use as a context
    manager: leaving it stops the workers still going and waits for them.
    """

    def __init__(self, session: Session, use_processes: bool = True, start_method: str | None = None) -> None:
        count = len(session.cameras)
        self._spared = True
        self._in_processes = use_processes
        self._executor: Executor | ForkedWorkers
        if not use_processes:
            from concurrent.futures import ThreadPoolExecutor

            self._messages: Any = queue.Queue()
            self._halt: Any = threading.Event()
            self._executor = ThreadPoolExecutor(count, thread_name_prefix="camera")
            pacer = _Pacer([0] * count)
            self._futures = [self._executor.submit(_detect_camera, session, i, lambda *m: self._messages.put(m),
                                                   self._halt, pacer)
                             for i in range(count)]
            self._receive: Callable[..., tuple[int, list[int] | None, list[Any]]] = lambda *m: m
            return
        if start_method is None:
            # Forking is fastest, but unsafe once the parent runs other threads.
            can_fork = hasattr(os, "fork") and threading.active_count() == 1
            start_method = "fork" if can_fork else "spawn"
        # One OpenCV thread in each worker: the cameras already share the cores between them, and
        # OpenCV's own threads would split each frame's gate over them and spin waiting for each
        # other (a quarter more processor time for detection, and no sooner done). A forked worker
        # must not change it itself (OpenCV's threads did not come with it, and it would wait for
        # them forever): it is set here while the workers fork.
        threads = cv2.getNumThreads()
        cv2.setNumThreads(1)
        try:
            if start_method == "fork":
                self._halt = SharedFlag()
                positions = shared_integers(count)  # read and written without a lock: a stale value only waits longer
                self._executor = ForkedWorkers(count, _init_worker, (self._halt, positions, False))
                self._messages = self._executor.messages
            else:
                self._executor = self._started_afresh(count, start_method)
            self._futures = [self._executor.submit(_camera_in_worker, session, i) for i in range(count)]
        finally:
            cv2.setNumThreads(threads)
        self._receive = _receive_from_worker

    def _started_afresh(self, count: int, start_method: str) -> Executor:
        """A pool of `count` processes started by `start_method` (other than forking), as in a GUI."""
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        context = multiprocessing.get_context(start_method)
        self._messages = context.Queue()
        self._halt = context.Event()
        positions = context.RawArray("q", count)
        return ProcessPoolExecutor(count, mp_context=context, initializer=_init_worker,
                                   initargs=(self._messages, self._halt, positions, True))

    def gather(self, opened: OpenedSession, progress: ProgressCallback | None, stop: threading.Event,
               on_ready: Callable[[Detections], None]) -> Detections:
        """Collect the workers' blobs of the session, checked as `opened`, until every camera is done,
        calling `on_ready` whenever more session frames are complete and `progress(done, total)`
        about twenty times a second. Raises Cancelled when `stop` is set, or a worker's own error."""
        detections, messages = Detections(opened), self._messages
        try:
            while not detections.finished:
                try:
                    detections.take(*self._receive(*messages.get(timeout=0.05)))
                    while True:  # take all that waits, so that the tracker gets whole runs of frames
                        detections.take(*self._receive(*messages.get_nowait()))
                except queue.Empty:
                    pass
                for future in self._futures:
                    if future.done():
                        future.result()  # raises a worker's error here
                if stop.is_set():
                    raise Cancelled("processing cancelled")
                on_ready(detections)
                if progress is not None:
                    progress(detections.frames_in, detections.total)
        except BaseException:
            self.halt()
            raise
        if detections.frame_count > SPARE_WORKERS_UP_TO:
            self._executor.shutdown(wait=True)  # their memory back before the finishing's peak
            self._spared = False
        return detections

    @property
    def spare(self) -> SpareWorkers:
        """The workers, for calls beside the main process once `gather` is done (worker threads
        would only share its interpreter, and a take longer than `SPARE_WORKERS_UP_TO` has let its
        workers go: then calls are made in the main process)."""
        shared = self._in_processes and self._spared
        return SpareWorkers(self._executor if shared else None)

    def halt(self) -> None:
        """Ask the workers to stop where they are."""
        self._halt.set()
        for future in self._futures:
            future.cancel()

    def __enter__(self) -> CameraWorkers:
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 trace: TracebackType | None) -> None:
        if kind is not None:
            self.halt()
        # Stopped workers are waited for; finished ones leave on their own (a worker process takes
        # ten milliseconds to exit, which the rest of processing need not wait for).
        self._executor.shutdown(wait=kind is not None)
