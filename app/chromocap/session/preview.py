"""One session frame analysed on its own, for the review application.

While the operator scrubs, each request decodes the frame of every camera,
finds and labels its blobs (with the detection settings being tried) and
triangulates what two or more cameras see; a processed take, where there is
one, supplies each camera's labels as the history to label from.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import cv2
import numpy as np

from chromocap.core.blobs import Blobs, CameraGates, detect_blobs_in_frames
from chromocap.core.camera import Camera
from chromocap.core.colour import DetectionSettings, coloured_pixels
from chromocap.core.labelling import label_blobs
from chromocap.core.skeleton import JOINTS
from chromocap.core.triangulation import triangulate_normalized
from chromocap.session.processing import ProcessResult
from chromocap.session.session import Session
from chromocap.session.video import SessionVideos


@dataclass(frozen=True)
class PreviewRequest:
    """What the review application wants to see. Replies carry `request_id` back."""

    request_id: int
    frame: int
    offsets: tuple[int, ...]
    detection: DetectionSettings
    segmentation: bool = False


@dataclass(frozen=True)
class CameraPreview:
    """One camera at one session frame.

    image : (H, W, 3) uint8 BGR, or None where the video has no frame there.
    video_frame : the video frame shown (session frame + offset).
    blobs : every blob found.
    labels : (12,) blob index of each joint, -1 where unlabelled.
    segmentation : (H, W) uint8 colour classes when asked for, else None.
    bgra : the image as (H, W, 4) uint8 BGRA (alpha 255), the layout the window draws fastest
        (converted off the window's thread).
    """

    image: np.ndarray | None
    video_frame: int
    blobs: Blobs
    labels: np.ndarray
    segmentation: np.ndarray | None
    bgra: np.ndarray | None = None


@dataclass(frozen=True)
class FramePreview:
    """All cameras at one session frame, and the joints in 3D.

    joints : (12, 3) millimetres, NaN where fewer than two cameras see a joint;
        from the processed take when there is one, else from this frame alone.
    """

    request_id: int
    frame: int
    cameras: tuple[CameraPreview, ...]
    joints: np.ndarray


def bgra_of(bgr: np.ndarray) -> np.ndarray:
    """(H, W, 4) uint8 BGRA (alpha 255) of an (H, W, 3) uint8 BGR image: the layout the window draws
    fastest (a Qt RGB32 image as it lies in memory)."""
    return cv2.cvtColor(np.ascontiguousarray(bgr), cv2.COLOR_BGR2BGRA)


def _detect_each(images: list[np.ndarray | None], detection: DetectionSettings,
                 processed: Sequence[DetectionSettings] = ()) -> tuple[list[Blobs], list[DetectionSettings]]:
    """The blobs of each image (empty where None), images of one size and gates detected together, and the
    gates each image was detected with: a camera that shows its balls dim has them lowered, as processing
    does, to the gates it was `processed` with (one per image), or else judged on the image itself
    (`blobs.CameraGates`)."""
    found = [Blobs.empty() for _ in images]
    gates = list(processed) if processed else [detection for _ in images]
    keys = [None if image is None else (image.shape, gates[c]) for c, image in enumerate(images)]
    for key in {key for key in keys if key is not None}:
        settings = key[1]
        same = [c for c, other in enumerate(keys) if other == key]
        for c, blobs in zip(same, detect_blobs_in_frames([images[c] for c in same], settings), strict=True):
            found[c] = blobs
    if not processed:
        for c, image in enumerate(images):
            judged = CameraGates(detection)
            if image is not None and judged.judge([image], [found[c]]):
                gates[c] = judged.gates
                found[c] = detect_blobs_in_frames([image], gates[c])[0]
    return found, gates


class Previewer:
    """Analyses single frames of a session (not thread-safe: use from one thread)."""

    def __init__(self, session: Session, cameras: list[Camera]) -> None:
        self.session = session
        self.cameras = cameras
        self._videos = SessionVideos([session.video_path(i) for i in range(len(session.cameras))],
                                     session.offsets, session.fps)
        self._colour_joints = session.colour_joints()
        self._last_known = np.full((len(cameras), len(JOINTS), 2), np.nan)
        self.result: ProcessResult | None = None

    @property
    def frame_counts(self) -> list[int]:
        """Frames in each camera's video."""
        return [source.frame_count for source in self._videos.sources]

    def analyse(self, request: PreviewRequest) -> FramePreview:
        """Decode, detect, label and triangulate session frame `request.frame`."""
        self._videos.offsets = list(request.offsets)
        images = self._videos.frame(request.frame)
        # A processed take's gates where it was processed with the settings asked for (else the user is trying others).
        processed = self.result.gates if self.result is not None and request.detection == self.session.detection else ()
        found, gates = _detect_each(images, request.detection, processed)
        views = []
        pixels = np.full((len(self.cameras), len(JOINTS), 2), np.nan)
        for c, (image, blobs, gate) in enumerate(zip(images, found, gates, strict=True)):
            video_frame = request.frame + request.offsets[c]
            if image is None:
                views.append(CameraPreview(None, video_frame, Blobs.empty(), np.full(len(JOINTS), -1), None))
                continue
            labels = self._processed_labels(c, request.frame, blobs)
            if labels is None:
                labels = label_blobs(blobs, self._colour_joints, self._history(c, request.frame))
            else:
                # Show the ball centres the take was triangulated from (fitted to the ball's known outline).
                named = labels >= 0
                centres = blobs.centres.copy()
                centres[labels[named]] = self.result.cameras[c].points[request.frame][named]
                blobs = replace(blobs, centres=centres)
            labelled = labels >= 0
            pixels[c, labelled] = blobs.centres[labels[labelled]]
            self._last_known[c, labelled] = pixels[c, labelled]
            segmentation = coloured_pixels(image, gate).label_image() if request.segmentation else None
            views.append(CameraPreview(image, video_frame, blobs, labels, segmentation,
                                       bgra_of(image)))
        if self.result is not None and 0 <= request.frame < len(self.result.track.frames):
            joints = self.result.track.joints[request.frame]
        else:  # a quick look: the linear solution (processing refines it through the lens model)
            normalized = np.stack([cam.undistort_points(pixels[c]) for c, cam in enumerate(self.cameras)])
            joints = triangulate_normalized(self.cameras, normalized)
        return FramePreview(request.request_id, request.frame, tuple(views), joints)

    def _processed_labels(self, camera: int, frame: int, blobs: Blobs) -> np.ndarray | None:
        """The processed take's labels for these blobs, or None when there is no take.

        A joint is given the nearest blob to where processing found it, within a
        pixel or a third more than the ball's radius: processing fits the ball's
        known outline, which may move its centre from this blob's own fit by a
        third of its radius, and a partly hidden ball's by its radius more
        (`processing._fit_hidden_balls`). Blobs that moved, with other detection
        settings, get none.
        """
        if self.result is None or not 0 <= frame < len(self.result.track.frames):
            return None
        known = self.result.cameras[camera].points[frame]
        labels = np.full(len(JOINTS), -1)
        if not len(blobs):
            return labels
        dist = np.linalg.norm(blobs.centres[None, :, :] - known[:, None, :], axis=-1)  # (12, B)
        nearest = np.argmin(np.where(np.isfinite(dist), dist, np.inf), axis=1)
        reach = np.maximum(1.0, blobs.radii[nearest] * 4 / 3)
        close = np.take_along_axis(dist, nearest[:, None], axis=1)[:, 0] < reach
        labels[close] = nearest[close]
        return labels

    def _history(self, camera: int, frame: int) -> np.ndarray:
        """Where each joint was last seen in this camera: at this frame of the
        processed take if there is one, else in the last frame previewed."""
        if self.result is not None and 0 <= frame < len(self.result.track.frames):
            known = self.result.cameras[camera].points[frame]
            return np.where(np.isfinite(known), known, self._last_known[camera])
        return self._last_known[camera]

    def close(self) -> None:
        self._videos.close()
