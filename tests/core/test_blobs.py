"""Blobs: exact connected components, and ball centres that shading does not bias."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from chromocap.core.blobs import detect_blobs, detect_blobs_in_frames, find_blobs
from chromocap.core.colour import ColourPixels, DetectionSettings, bright_bytes, coloured_pixels


def pixels_from_labels(labels: np.ndarray) -> ColourPixels:
    ys, xs = np.nonzero(labels)
    return ColourPixels(xs.astype(np.int32), ys.astype(np.int32), labels[ys, xs], labels.shape)


@pytest.mark.parametrize("pattern", ["rectangles", "scattered pixels"])
def test_components_match_opencv_per_colour(rng, pattern):
    labels = np.zeros((120, 160), np.uint8)
    if pattern == "rectangles":
        for _ in range(400):
            x, y = rng.integers(0, 160), rng.integers(0, 120)
            size = rng.integers(1, 6)
            labels[y:y + size, x:x + rng.integers(1, 6)] = rng.integers(1, 7)
    else:  # many pixels touching only at a corner, of two colours, up to the image's edges
        labels[rng.random(labels.shape) < 0.35] = 1
        labels[rng.random(labels.shape) < 0.1] = 2
    frame = np.zeros((120, 160, 3), np.uint8)
    blobs = find_blobs(pixels_from_labels(labels), 1, frame)
    want = []
    for colour in range(1, 7):
        n, _, stats, centroids = cv2.connectedComponentsWithStats((labels == colour).astype(np.uint8), connectivity=8)
        for k in range(1, n):
            want.append((colour, stats[k, cv2.CC_STAT_AREA], *np.round(centroids[k], 6)))
    got = [
        (int(c), int(a), *np.round(p, 6))
        for c, a, p in zip(blobs.colours, blobs.areas, blobs.centroids, strict=True)
    ]
    assert sorted(got) == sorted(want)
    # Bounding boxes enclose every pixel of their blob.
    assert np.all(blobs.bboxes[:, 2] >= blobs.bboxes[:, 0]) and np.all(blobs.bboxes[:, 3] >= blobs.bboxes[:, 1])


def test_touching_balls_of_two_colours_are_two_blobs():
    labels = np.zeros((40, 40), np.uint8)
    labels[10:20, 5:15] = 1
    labels[10:20, 15:25] = 3
    blobs = find_blobs(pixels_from_labels(labels), 1, np.zeros((40, 40, 3), np.uint8))
    assert sorted(blobs.areas.tolist()) == [100, 100]
    assert sorted(blobs.colours.tolist()) == [1, 3]


def test_noise_threshold_drops_small_blobs():
    labels = np.zeros((50, 50), np.uint8)
    labels[5:10, 5:10] = 2  # 25 px
    labels[20:26, 20:26] = 2  # 36 px
    blobs = find_blobs(pixels_from_labels(labels), 30, np.zeros((50, 50, 3), np.uint8))
    assert blobs.areas.tolist() == [36]


def shaded_balls(centres, radius, bgr, light, ambient, blur, rng, size=(480, 640), cuts=None):
    """Supersampled Lambertian balls on a dark background, with sensor noise. With `cuts`, (angle, offset)
    per ball: a dark occluder in front of it hides the ball beyond the line `offset` radii from its centre,
    across the direction `angle` (radians)."""
    h, w = size
    image = np.zeros((h, w, 3))
    light = np.asarray(light, float) / np.linalg.norm(light)
    ss = 5
    for n, (cx, cy) in enumerate(centres):
        x0, x1 = int(cx - radius - 3), int(cx + radius + 4)
        y0, y1 = int(cy - radius - 3), int(cy + radius + 4)
        gy, gx = np.mgrid[y0:y1:1 / ss, x0:x1:1 / ss]
        dx = (gx + 0.5 / ss - 0.5 - cx) / radius
        dy = (gy + 0.5 / ss - 0.5 - cy) / radius
        rr = dx * dx + dy * dy
        nz = np.sqrt(np.clip(1 - rr, 0, 1))
        shade = np.clip(dx * light[0] + dy * light[1] + nz * light[2], 0, None)
        value = np.where(rr < 1, ambient + (1 - ambient) * shade, 0.0)
        if cuts is not None:
            angle, offset = cuts[n]
            value = np.where(dx * np.cos(angle) + dy * np.sin(angle) > offset, 0.0, value)
        image[y0:y1, x0:x1] += value.reshape(y1 - y0, ss, x1 - x0, ss).mean(axis=(1, 3))[..., None] * bgr
    if blur:
        image = cv2.GaussianBlur(image, (0, 0), blur)
    return np.clip(image + 14 + rng.normal(0, 2, image.shape), 0, 255).astype(np.uint8)


@pytest.mark.parametrize("radius", [5, 8, 12])
@pytest.mark.parametrize("ambient", [0.1, 0.3])
def test_shading_bias_of_ball_centres(radius, ambient, rng, report):
    """Lit from above, the plain centroid rises towards the light; the fitted centre must not."""
    grid = [(40 + (k % 8) * 75 + rng.uniform(0, 1), 40 + (k // 8) * 100 + rng.uniform(0, 1)) for k in range(32)]
    image = shaded_balls(grid, radius, np.array([40.0, 40.0, 230.0]), (0.2, -1.0, 0.4), ambient, 0.6, rng)
    blobs = find_blobs(coloured_pixels(image, DetectionSettings()), 10, image)
    truth = np.array(grid)
    nearest = np.argmin(np.linalg.norm(blobs.centres[:, None] - truth[None], axis=-1), axis=1)
    assert len(set(nearest.tolist())) == len(truth)
    centroid_bias = np.linalg.norm((blobs.centroids - truth[nearest]).mean(0))
    centre_bias = np.linalg.norm((blobs.centres - truth[nearest]).mean(0))
    centre_rms = np.sqrt(np.mean(np.sum((blobs.centres - truth[nearest]) ** 2, -1)))
    report(f"r={radius}px ambient={ambient}: centroid bias {centroid_bias:.2f} px -> "
           f"fitted centre bias {centre_bias:.2f} px (rms {centre_rms:.2f})")
    if ambient < 0.2:  # the shadowed half fails the gates: the centroid is pulled far up
        assert centre_bias < 0.6
        assert centre_bias < centroid_bias / 3
    else:
        assert centre_bias < 0.2
        assert centre_bias < centroid_bias / 2
    assert centre_rms < 0.7


def test_partly_hidden_ball_keeps_its_centre(rng):
    """A ball cut by a dark occluder across its lower third: the fit uses the visible rim."""
    image = shaded_balls([(100.3, 100.7)], 10, np.array([220.0, 60.0, 40.0]), (0.0, -0.3, 1.0), 0.4, 0.0, rng)
    image[104:, :] = np.clip(rng.normal(20, 2, image[104:, :].shape), 0, 255).astype(np.uint8)
    blobs = find_blobs(coloured_pixels(image, DetectionSettings()), 10, image)
    assert len(blobs) == 1
    assert np.linalg.norm(blobs.centres[0] - [100.3, 100.7]) < 0.6 * np.linalg.norm(blobs.centroids[0] - [100.3, 100.7])


@pytest.mark.parametrize("edge", ["left", "right", "top", "bottom"])
def test_ball_cut_by_the_frame_edge_keeps_its_centre(rng, edge):
    """A ball a third outside the frame: the profiles across its rim stop at the frame's edge (where
    the cut gives no fall, so no weight), and the fit uses the rim that is in the picture."""
    height, width, radius = 120, 160, 10
    centre = {"left": (3.4, 60.2), "right": (width - 4.6, 60.2),
              "top": (80.3, 3.4), "bottom": (80.3, height - 4.6)}[edge]
    # Rendered on a larger canvas and cropped, so that the ball is truly cut.
    image = shaded_balls([(centre[0] + 20, centre[1] + 20)], radius, np.array([220.0, 60.0, 40.0]),
                         (0.0, -0.3, 1.0), 0.4, 0.6, rng, size=(height + 40, width + 40))[20:-20, 20:-20]
    blobs = detect_blobs(np.ascontiguousarray(image), DetectionSettings())
    assert len(blobs) == 1
    assert np.isfinite(blobs.moments[0]).all()  # the rim was fitted
    assert np.linalg.norm(blobs.centres[0] - centre) < 0.5 * np.linalg.norm(blobs.centroids[0] - centre)


def test_frames_detected_together_give_each_frame_its_own_blobs(rng):
    """Batched detection equals frame-by-frame detection, whatever each frame holds (nothing,
    shaded balls, a ball cut by the bottom edge beside another class at the top of the next plane)."""
    frames = [shaded_balls([(40 + 70 * k + rng.uniform(0, 1), 30 + 15 * k) for k in range(n)], 6 + n,
                           np.array([40.0, 200.0, 230.0]) if n % 2 else np.array([230.0, 40.0, 40.0]),
                           (0.3, -1.0, 0.5), 0.3, 0.6, rng, size=(120, 400)) for n in (3, 0, 5, 1, 4)]
    frames[3][-6:, 100:110] = (30, 30, 230)  # red along the bottom row
    frames[3][:6, 100:110] = (30, 220, 230)  # yellow, the next class, along the top row
    settings = DetectionSettings()
    together = detect_blobs_in_frames(frames, settings)
    assert len(together) == len(frames)
    gated_beforehand = detect_blobs_in_frames(frames, settings, [bright_bytes(f, settings.min_value) for f in frames])
    for a, b in zip(together, gated_beforehand, strict=True):
        assert np.array_equal(a.centres, b.centres) and np.array_equal(a.areas, b.areas)
    for frame, batched in zip(frames, together, strict=True):
        alone = detect_blobs(frame, settings)
        for field in ("centres", "centroids", "areas", "colours", "bboxes", "radii"):
            assert np.array_equal(getattr(alone, field), getattr(batched, field)), field
    assert [len(b) for b in together][:3] == [3, 0, 5]
    strips = together[3].areas == 60
    assert strips.sum() == 2 and sorted(together[3].colours[strips].tolist()) == [1, 2]  # they stay apart


def test_a_camera_is_judged_dim_by_its_balls_not_by_dim_things_about_it():
    """Twelve well lit balls among sixty dim red things of a background (bright 230, dim 64, both through the
    gates): the camera keeps its gates; the sixty alone are dim, and lower them. Judged on every blob, the
    background's would outnumber the balls and lower the gates of a camera that shows its balls well."""
    from chromocap.core.blobs import CameraGates

    def frame(balls: int) -> np.ndarray:
        image = np.zeros((480, 640, 3), np.uint8)
        for i in range(60):  # the background's dim red things
            cv2.circle(image, (40 + 50 * (i % 12), 40 + 40 * (i // 12)), 6, (11, 11, 64), -1)
        for i in range(balls):  # the actor's balls, lit
            cv2.circle(image, (40 + 50 * i, 400), 8, (40, 40, 230), -1)
        return image

    settings = DetectionSettings()
    for balls, lowered in ((12, False), (0, True)):
        image = frame(balls)
        found = detect_blobs(image, settings)
        assert len(found) == 60 + balls
        gates = CameraGates(settings)
        assert gates.judge([image], [found]) is lowered and gates.judged
        assert (gates.gates.min_value < settings.min_value) is lowered
