"""The frame previewer in a process of its own, analysing ahead.

Decoding, detecting and labelling three frames is interpreter work that, in
the window's process, takes its turns with drawing them. In a child process it
runs beside the window on the other core, and while the window draws one
frame the child already analyses the next (the frame after the one last asked
for, with the same offsets and settings), so stepping or playing forward gets
its answer at once.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import tempfile
import threading
from dataclasses import replace
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np

from chromocap.core.camera import Camera
from chromocap.errors import ChromocapError
from chromocap.session.preview import CameraPreview, FramePreview, Previewer, PreviewRequest, bgra_of
from chromocap.session.processing import ProcessResult
from chromocap.session.session import Session

_START_SECONDS = 60.0
"""How long the child may take to start (a spawned interpreter imports the whole core)."""


class PreviewError(ChromocapError):
    """The preview process failed in a way that is not the footage's fault."""


def _for_preview(result: ProcessResult | None) -> ProcessResult | None:
    """The processed take without what the previewer never reads (outline moments), to send it cheaply."""
    if result is None:
        return None
    cameras = tuple(replace(t, moments=None, centroids=None) for t in result.cameras)
    return replace(result, cameras=cameras)


def with_bgra_view(view: CameraPreview) -> CameraPreview:
    """A camera's preview with its image's BGRA copy, ready to show."""
    return replace(view, bgra=bgra_of(view.image))


def _key(request: PreviewRequest) -> tuple:
    """What a preview depends on, beyond the session and take: all of a request but its id."""
    return request.frame, request.offsets, request.detection, request.segmentation


def _shows_anything(previewer: Previewer, request: PreviewRequest) -> bool:
    """Whether any camera has an image at the request's session frame."""
    return any(0 <= request.frame + offset < count
               for offset, count in zip(request.offsets, previewer.frame_counts, strict=True))


def _hand_over(preview: FramePreview, frames: list[np.ndarray]) -> tuple[FramePreview, list[int]]:
    """The preview to send, its images written into the shared frames (`frames`, one (H, W, 3)
    array per camera) rather than sent: a pipe and pickling cost more than the analysis saves.
    Returns it without images and BGRA copies, and the cameras whose image is in `frames`."""
    shared = []
    views = []
    for c, view in enumerate(preview.cameras):
        if view.image is not None and view.image.shape == frames[c].shape:
            frames[c][...] = view.image
            shared.append(c)
            view = replace(view, image=None)
        views.append(replace(view, bgra=None))
    return replace(preview, cameras=tuple(views)), shared


def _serve(connection: Connection) -> None:
    """The child's loop: open sessions, take results, answer requests, analyse one frame ahead."""
    previewer: Previewer | None = None
    frames: list[np.ndarray] = []
    ahead: FramePreview | None = None
    ahead_key: tuple | None = None
    next_request: PreviewRequest | None = None  # the frame to analyse ahead while nothing is asked
    while True:
        if next_request is not None and previewer is not None and not connection.poll():
            following, next_request = next_request, None
            if _shows_anything(previewer, following):
                try:
                    ahead, ahead_key = previewer.analyse(following), _key(following)
                except Exception:  # noqa: BLE001 (a frame ahead that fails is not kept; asked for, it says why)
                    ahead, ahead_key = None, None
            continue
        try:
            kind, payload = connection.recv()
        except (EOFError, OSError):
            return
        if kind == "close":
            return
        try:
            if kind == "open":
                if previewer is not None:
                    previewer.close()
                previewer, ahead, ahead_key, next_request = None, None, None, None
                session, cameras, frame_files = payload
                frames = [np.memmap(path, np.uint8, "r+", shape=shape) for path, shape in frame_files]
                previewer = Previewer(session, cameras)
                connection.send(("ok", previewer.frame_counts))
            elif kind == "result":
                if previewer is not None:
                    previewer.result = payload
                ahead, ahead_key = None, None
            elif kind == "analyse":
                request: PreviewRequest = payload
                if previewer is None:
                    raise PreviewError("no session is open")
                if ahead is not None and ahead_key == _key(request):
                    preview = replace(ahead, request_id=request.request_id)
                else:
                    preview = previewer.analyse(request)
                ahead, ahead_key = None, None
                next_request = replace(request, frame=request.frame + 1)
                connection.send(("ok", _hand_over(preview, frames)))
        except ChromocapError as exc:
            connection.send(("error", str(exc)))
        except Exception as exc:  # noqa: BLE001 (the process boundary: the window must hear of any failure)
            connection.send(("crash", f"{type(exc).__name__}: {exc}"))


class PreviewProcess:
    """A `Previewer` in a child process; use from one thread at a time.

    `open(session, cameras)` switches sessions, `set_result` hands it a
    processed take, `analyse(request)` answers as `Previewer.analyse` does
    (raising the ChromocapError the child met). Started on first use with
    the "spawn" method, safe in a program running threads.
    """

    def __init__(self) -> None:
        self._process: Any = None
        self._connection: Connection | None = None
        self._lock = threading.Lock()
        self._result_sent: ProcessResult | None = None
        self._frames_folder: tempfile.TemporaryDirectory | None = None
        self._frames: list[np.ndarray] = []

    def _start(self) -> Connection:
        if self._connection is None or self._process is None or not self._process.is_alive():
            context = multiprocessing.get_context("spawn")
            ours, theirs = context.Pipe()
            self._process = context.Process(target=_serve, args=(theirs,), name="chromocap-preview", daemon=True)
            self._process.start()
            theirs.close()
            self._connection = ours
        return self._connection

    def _ask(self, message: tuple, timeout: float = _START_SECONDS) -> Any:
        connection = self._start()
        try:
            connection.send(message)
            if not connection.poll(timeout):
                raise PreviewError(f"the preview process did not answer within {timeout:.0f} s")
            kind, payload = connection.recv()
        except (EOFError, OSError, BrokenPipeError):
            self._connection = None
            raise PreviewError("the preview process stopped; the next frame asked for starts it again") from None
        if kind == "error":
            raise ChromocapError(payload)
        if kind == "crash":
            raise PreviewError(f"the preview process failed: {payload}")
        return payload

    def open(self, session: Session, cameras: list[Camera]) -> list[int]:
        """Switch to `session`; returns each camera's video frame count. Raises ChromocapError
        (naming the video) when a video cannot be opened."""
        with self._lock:
            self._result_sent = None
            self._remove_frames()
            # Where the child leaves each camera's image (in memory where the system has a RAM folder).
            ram = Path("/dev/shm")
            self._frames_folder = tempfile.TemporaryDirectory(prefix="chromocap-preview-",
                                                              dir=ram if ram.is_dir() else None)
            files = []
            for c, cam in enumerate(cameras):
                path = Path(self._frames_folder.name) / f"camera{c}.frame"
                shape = (cam.size[1], cam.size[0], 3)
                self._frames.append(np.memmap(path, np.uint8, "w+", shape=shape))
                files.append((str(path), shape))
            return self._ask(("open", (session, cameras, files)))

    def set_result(self, result: ProcessResult | None) -> None:
        """Label from this processed take from the next request on (sent only when it changed)."""
        with self._lock:
            if result is self._result_sent:
                return
            self._start().send(("result", _for_preview(result)))
            self._result_sent = result

    def analyse(self, request: PreviewRequest) -> FramePreview:
        """Decode, detect, label and triangulate one session frame (see `Previewer.analyse`)."""
        with self._lock:
            preview, shared = self._ask(("analyse", request))
            views = list(preview.cameras)
            for c in shared:
                # Read out before the child can write the next frame there: straight into the BGRA copy
                # the window shows, the BGR image being that copy's first three channels.
                bgra = bgra_of(self._frames[c])
                views[c] = replace(views[c], image=bgra[:, :, :3], bgra=bgra)
        return replace(preview, cameras=tuple(
            view if view.bgra is not None or view.image is None else with_bgra_view(view) for view in views))

    def close(self) -> None:
        """Stop the child process."""
        with self._lock:
            if self._connection is not None:
                with contextlib.suppress(OSError):  # already gone
                    self._connection.send(("close", None))
                self._connection.close()
                self._connection = None
            if self._process is not None:
                self._process.join(5)
                if self._process.is_alive():
                    self._process.terminate()
                self._process = None
            self._remove_frames()

    def _remove_frames(self) -> None:
        self._frames = []
        if self._frames_folder is not None:
            self._frames_folder.cleanup()
            self._frames_folder = None
