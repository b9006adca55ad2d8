"""Six colour classes of the thesis (SPEC 1.1), exact and fast.

A pixel is coloured when it passes two gates, chroma ``max - min >= min_chroma``
and brightness ``max >= min_value``, and then falls into the first of the six
hue sectors (red, yellow, green, cyan, blue, magenta) whose inequalities it
satisfies. Most pixels of a black-suit capture are dark, so the brightness gate
is applied to the whole frame with OpenCV and the exact rules only to the few
pixels that pass it.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass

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


def classify_values(bgr: np.ndarray, min_chroma: int, min_value: int) -> np.ndarray:
    """Colour class of each pixel value by the thesis inequalities.

    Parameters
    ----------
    bgr : (..., 3) uint8 pixel values, channels in B, G, R order.

    Returns
    -------
    (...) uint8 class ids, 0 for pixels that fail a gate or match no rule.
    """
    v = bgr.astype(np.int16)
    b, g, r = v[..., 0], v[..., 1], v[..., 2]
    top = np.maximum(np.maximum(r, g), b)
    chroma = top - np.minimum(np.minimum(r, g), b)
    gated = (chroma >= min_chroma) & (top >= min_value)
    rg, gb, br = r - g, g - b, b - r
    abs_rg, abs_gb, abs_br = np.abs(rg), np.abs(gb), np.abs(br)
    rules = np.stack(
        [
            (rg >= abs_gb) & (-br >= abs_gb),  # red: R-G >= |G-B|, R-B >= |G-B|
            (-br >= abs_rg) & (gb >= abs_rg),  # yellow: R-B >= |R-G|, G-B >= |R-G|
            (-rg >= abs_br) & (gb >= abs_br),  # green: G-R >= |R-B|, G-B >= |R-B|
            (br >= abs_gb) & (-rg >= abs_gb),  # cyan: B-R >= |B-G|, G-R >= |B-G|
            (br >= abs_rg) & (-gb >= abs_rg),  # blue: B-R >= |R-G|, B-G >= |R-G|
            (-gb >= abs_br) & (rg >= abs_br),  # magenta: B-G >= |B-R|, R-G >= |B-R|
        ]
    )
    first = np.argmax(rules, axis=0)
    matched = np.take_along_axis(rules, first[None], axis=0)[0]
    return np.where(gated & matched, first + 1, NO_COLOUR).astype(np.uint8)


_scratch = threading.local()


def _gate_image(shape: tuple[int, int]) -> np.ndarray:
    """A (H, 3W) uint8 array for the brightness gate, the same one each frame (per thread): a fresh
    frame-sized array every frame costs the kernel more in page faults than the gate itself."""
    image = getattr(_scratch, "gate", None)
    if image is None or image.shape != shape:
        image = _scratch.gate = np.empty(shape, np.uint8)
    return image


def _bright_points(frame: np.ndarray, min_value: int) -> tuple[np.ndarray, np.ndarray]:
    """x and y (K,) int32 of the pixels where any channel reaches `min_value`, in raster order."""
    height, width = frame.shape[:2]
    # Gate the channel bytes as one (H, 3W) image: a pixel passes when any of its three bytes does.
    _, bright = cv2.threshold(np.ascontiguousarray(frame).reshape(height, width * 3), min_value - 1, 255,
                              cv2.THRESH_BINARY, dst=_gate_image((height, width * 3)))
    found = cv2.findNonZero(bright)
    if found is None:
        return np.empty(0, np.int32), np.empty(0, np.int32)
    found = found.reshape(-1)  # x y x y ...: (K, 1, 2) in OpenCV 4, (K, 2) in OpenCV 5
    xs, ys = found[0::2] // 3, found[1::2]
    first = np.ones(len(xs), bool)  # the first bright byte of each pixel (they come in raster order)
    first[1:] = (xs[1:] != xs[:-1]) | (ys[1:] != ys[:-1])
    return xs[first], ys[first]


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


def classify_frames(frames: Sequence[np.ndarray], settings: DetectionSettings) -> PixelsOfFrames:
    """Find and classify the coloured pixels of several (H, W, 3) uint8 BGR frames of one size at once.

    The exact rules run once over the bright pixels of all frames, so a batch
    costs little more than one frame. Keeps only the pixels whose class is not 0.
    """
    height, width = frames[0].shape[:2] if frames else (0, 0)
    bright = [_bright_points(frame, settings.min_value) for frame in frames]
    if not frames:
        empty = np.empty(0, np.int32)
        return PixelsOfFrames(empty, empty, np.empty(0, np.uint8), np.empty(0, np.int64), 0, (height, width))
    # np.take on the flat pixels: far cheaper than frame[y, x].
    values = np.concatenate([np.take(frame.reshape(-1, 3), ys * frame.shape[1] + xs, axis=0)
                             for frame, (xs, ys) in zip(frames, bright, strict=True)])
    classes = classify_values(values, settings.min_chroma, settings.min_value)
    keep = classes != NO_COLOUR
    xs = np.concatenate([xs for xs, _ in bright])
    ys = np.concatenate([ys for _, ys in bright])
    frame_ids = np.repeat(np.arange(len(frames)), [len(xs) for xs, _ in bright])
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
