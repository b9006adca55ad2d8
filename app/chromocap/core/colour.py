"""Six colour classes of the thesis (SPEC 1.1), exact and fast.

A pixel is coloured when it passes two gates, chroma ``max - min >= min_chroma``
and brightness ``max >= min_value``, and then falls into the first of the six
hue sectors (red, yellow, green, cyan, blue, magenta) whose inequalities it
satisfies. Most pixels of a black-suit capture are dark, so the brightness gate
is applied to the whole frame with OpenCV and the exact rules only to the few
pixels that pass it.
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Sequence
from dataclasses import dataclass, replace

import cv2
import numpy as np

NO_COLOUR = 0


@dataclass(frozen=True)
class DetectionSettings:
    """Gates and noise threshold of detection (SPEC 4 `[detection]`).

    `min_area` is in pixels at 640x480 and scales with the image area.
    """

    min_chroma: int = 40
    min_value: int = 50
    min_area: float = 30.0

    def min_area_for(self, width: int, height: int) -> float:
        """Noise threshold in pixels for an image of `width` x `height`."""
        return self.min_area * (width * height) / (640.0 * 480.0)


DIM_REFERENCE = 3.0
"""The brightest byte of a well exposed camera's balls (the upper quartile over its blobs), as the gates expect
them, in multiples of the brightness gate: 150 for the default `min_value` of 50. A camera facing the light shows
them at about 210, one that sees their shaded side at 60 to 90, and there the default gates leave a third of
each ball's disk or less, a small or partly hidden ball nothing."""
DIM_SHARE = 0.6
"""A camera whose balls show under this share of the brightness `DIM_REFERENCE` gives has its gates lowered in
proportion ..."""
MIN_GATE_SCALE = 0.45
"""... but to no less than this share of the session's own (under it lie the suit's sheen and the video's noise)."""
DIM_MIN_BLOBS = 10
"""Blobs a camera's exposure is judged from (fewer, as before the actor comes in, tell nothing)."""


def expected_ball_brightness(settings: DetectionSettings) -> float:
    """The brightest byte of a camera's balls that the gates of `settings` are made for (`DIM_REFERENCE`)."""
    return DIM_REFERENCE * settings.min_value


def gates_for_exposure(settings: DetectionSettings, peaks: np.ndarray) -> DetectionSettings:
    """The colour gates for a camera whose blobs' brightest bytes are `peaks` (N,): `settings` itself where its
    balls show bright enough (`DIM_SHARE` of `expected_ball_brightness`) or there are too few blobs to tell
    (`DIM_MIN_BLOBS`); else its brightness and chroma gates scaled by the balls' upper quartile over the
    brightness expected (to no less than `MIN_GATE_SCALE` of them)."""
    if len(peaks) < DIM_MIN_BLOBS:
        return settings
    scale = float(np.percentile(peaks, 75)) / expected_ball_brightness(settings)
    if scale >= DIM_SHARE:
        return settings
    scale = max(scale, MIN_GATE_SCALE)
    return replace(settings, min_value=max(1, round(settings.min_value * scale)),
                   min_chroma=max(1, round(settings.min_chroma * scale)))


@dataclass(frozen=True)
class ColourPixels:
    """The coloured pixels of one frame, in raster order.

    xs, ys : (K,) int32 pixel columns and rows.
    classes : (K,) uint8 colour class, 1..6 in the order of `skeleton.COLOURS`.
    shape : (height, width) of the frame.
    """

    xs: np.ndarray
    ys: np.ndarray
    classes: np.ndarray
    shape: tuple[int, int]

    def label_image(self) -> np.ndarray:
        """(H, W) uint8 label image: class id per pixel, 0 where no colour."""
        labels = np.zeros(self.shape, np.uint8)
        labels[self.ys, self.xs] = self.classes
        return labels


_DIFFERENCES = 511  # R-G and G-B each run from -255 to 255


@functools.lru_cache(maxsize=4)
def _class_table(min_chroma: int) -> np.ndarray:
    """(511 * 511,) uint8 colour class by the thesis inequalities and the chroma gate of every pair of
    channel differences, R-G and G-B, at index (R-G + 255) * 511 + (G-B + 255): the rules and the gate
    depend on nothing else (max - min of three channels is the largest of their pairwise differences)."""
    differences = np.arange(-255, 256, dtype=np.int16)
    rg, gb = np.repeat(differences, _DIFFERENCES), np.tile(differences, _DIFFERENCES)
    br = -(rg + gb)
    abs_rg, abs_gb, abs_br = np.abs(rg), np.abs(gb), np.abs(br)
    rules = [
        (rg >= abs_gb) & (-br >= abs_gb),  # red: R-G >= |G-B|, R-B >= |G-B|
        (-br >= abs_rg) & (gb >= abs_rg),  # yellow: R-B >= |R-G|, G-B >= |R-G|
        (-rg >= abs_br) & (gb >= abs_br),  # green: G-R >= |R-B|, G-B >= |R-B|
        (br >= abs_gb) & (-rg >= abs_gb),  # cyan: B-R >= |B-G|, G-R >= |B-G|
        (br >= abs_rg) & (-gb >= abs_rg),  # blue: B-R >= |R-G|, B-G >= |R-G|
        (-gb >= abs_br) & (rg >= abs_br),  # magenta: B-G >= |B-R|, R-G >= |B-R|
    ]
    table = np.zeros(len(rg), np.uint8)
    for number in reversed(range(len(rules))):  # the first rule that holds wins a tie
        table[rules[number]] = number + 1
    table[np.maximum(np.maximum(abs_rg, abs_gb), abs_br) < min_chroma] = NO_COLOUR
    return table


def _classes_of_bright(bgr: np.ndarray, min_chroma: int) -> np.ndarray:
    """`classify_values` of pixel values known to pass the brightness gate."""
    b, g, r = (bgr[..., k].astype(np.int32) for k in range(3))
    # (R-G + 255) * 511 + (G-B + 255), the table's index, in place.
    index = r * _DIFFERENCES
    index -= g * (_DIFFERENCES - 1)
    index -= b
    index += 255 * _DIFFERENCES + 255
    return _class_table(min_chroma).take(index)


def classify_values(bgr: np.ndarray, min_chroma: int, min_value: int) -> np.ndarray:
    """Colour class of each pixel value by the thesis inequalities.

    Parameters
    ----------
    bgr : (..., 3) uint8 pixel values, channels in B, G, R order.

    Returns
    -------
    (...) uint8 class ids, 0 for pixels that fail a gate or match no rule.
    """
    classes = _classes_of_bright(bgr, min_chroma)
    classes[bgr.max(axis=-1) < min_value] = NO_COLOUR
    return classes


_scratch = threading.local()


def _gate_image(shape: tuple[int, int]) -> np.ndarray:
    """A (H, 3W) uint8 array for the brightness gate, the same one each frame (per thread): a fresh
    frame-sized array every frame costs the kernel more in page faults than the gate itself."""
    image = getattr(_scratch, "gate", None)
    if image is None or image.shape != shape:
        image = _scratch.gate = np.empty(shape, np.uint8)
    return image


_NO_BYTES = np.empty((0, 2), np.int32)


def bright_bytes(frame: np.ndarray, min_value: int) -> np.ndarray:
    """(K, 2) int32 column and row, in an (H, W, 3) uint8 frame seen as an (H, 3W) image of channel
    bytes, of every byte that reaches `min_value`, in raster order: the brightness gate of
    `classify_frames`, which may be given it for each frame found beforehand."""
    height, width = frame.shape[:2]
    # Gate the channel bytes as one (H, 3W) image: a pixel passes when any of its three bytes does.
    _, bright = cv2.threshold(np.ascontiguousarray(frame).reshape(height, width * 3), min_value - 1, 255,
                              cv2.THRESH_BINARY, dst=_gate_image((height, width * 3)))
    found = cv2.findNonZero(bright)
    return _NO_BYTES if found is None else found.reshape(-1, 2)  # (K, 1, 2) in OpenCV 4, (K, 2) in OpenCV 5


@dataclass(frozen=True)
class PixelsOfFrames:
    """The coloured pixels of several frames of one size, in one list.

    xs, ys : (K,) int32 pixel columns and rows; classes : (K,) uint8 as in ColourPixels;
    frames : (K,) index of each pixel's frame, increasing, pixels in raster order within each.
    count : the number of frames; shape : (height, width) of every frame.
    """

    xs: np.ndarray
    ys: np.ndarray
    classes: np.ndarray
    frames: np.ndarray
    count: int
    shape: tuple[int, int]

    def split(self) -> list[ColourPixels]:
        """One ColourPixels per frame."""
        cuts = np.searchsorted(self.frames, np.arange(self.count + 1)).tolist()
        return [ColourPixels(self.xs[a:b], self.ys[a:b], self.classes[a:b], self.shape)
                for a, b in zip(cuts[:-1], cuts[1:], strict=True)]


def classify_frames(frames: Sequence[np.ndarray], settings: DetectionSettings,
                    bright: Sequence[np.ndarray] | None = None) -> PixelsOfFrames:
    """Find and classify the coloured pixels of several (H, W, 3) uint8 BGR frames of one size at once.

    The exact rules run once over the bright pixels of all frames, so a batch
    costs little more than one frame. Keeps only the pixels whose class is not 0.
    `bright`: each frame's `bright_bytes` at `settings.min_value`, where already
    found (best as each frame arrives, while it is still in the processor's cache).
    """
    height, width = frames[0].shape[:2] if frames else (0, 0)
    if not frames:
        empty = np.empty(0, np.int32)
        return PixelsOfFrames(empty, empty, np.empty(0, np.uint8), np.empty(0, np.int64), 0, (height, width))
    # The gate frame by frame, and what follows once over all the frames' bright bytes: a handful of
    # operations on a few thousand numbers cost as much per call as on a few hundred.
    found = bright if bright is not None else [bright_bytes(frame, settings.min_value) for frame in frames]
    counts = [len(f) for f in found]
    joined = np.concatenate(found)
    frame_ids = np.repeat(np.arange(len(frames)), counts)
    xs, ys = joined[:, 0] // 3, joined[:, 1]
    # A pixel's bright bytes come one after another: keep the first of each.
    pixel = ys.astype(np.int64) * width + xs
    first = np.ones(len(pixel), bool)
    first[1:] = (pixel[1:] != pixel[:-1]) | (frame_ids[1:] != frame_ids[:-1])
    xs, ys, frame_ids, pixel = xs[first], ys[first], frame_ids[first], pixel[first]
    cuts = np.searchsorted(frame_ids, np.arange(len(frames) + 1)).tolist()
    # np.take on the flat pixels: far cheaper than frame[y, x].
    values = np.concatenate([np.take(frame.reshape(-1, 3), pixel[a:b], axis=0)
                             for frame, a, b in zip(frames, cuts[:-1], cuts[1:], strict=True)])
    classes = _classes_of_bright(values, settings.min_chroma)  # every pixel here passed the brightness gate
    keep = classes != NO_COLOUR
    return PixelsOfFrames(xs[keep], ys[keep], classes[keep], frame_ids[keep], len(frames), (height, width))


def coloured_pixels_of_frames(frames: Sequence[np.ndarray], settings: DetectionSettings) -> list[ColourPixels]:
    """`classify_frames`, one ColourPixels per frame."""
    return classify_frames(frames, settings).split()


def coloured_pixels(frame: np.ndarray, settings: DetectionSettings) -> ColourPixels:
    """Find and classify the coloured pixels of one (H, W, 3) uint8 BGR frame (see `coloured_pixels_of_frames`)."""
    return coloured_pixels_of_frames([frame], settings)[0]


def classify(frame: np.ndarray, settings: DetectionSettings | None = None) -> np.ndarray:
    """(H, W) uint8 label image of a BGR frame: class 1..6 per pixel, 0 for none."""
    return coloured_pixels(frame, settings or DetectionSettings()).label_image()
