"""Colour classes must agree with the thesis inequalities on every pixel."""

from __future__ import annotations

import numpy as np

from chromocap.core.colour import DetectionSettings, classify, classify_values, coloured_pixels


def reference_class(b: int, g: int, r: int, min_chroma: int, min_value: int) -> int:
    """SPEC 1.1 written out literally, one pixel at a time."""
    if max(r, g, b) - min(r, g, b) < min_chroma or max(r, g, b) < min_value:
        return 0
    rules = [
        r - g >= abs(g - b) and r - b >= abs(g - b),  # red
        r - b >= abs(r - g) and g - b >= abs(r - g),  # yellow
        g - r >= abs(r - b) and g - b >= abs(r - b),  # green
        b - r >= abs(b - g) and g - r >= abs(b - g),  # cyan
        b - r >= abs(r - g) and b - g >= abs(r - g),  # blue
        b - g >= abs(b - r) and r - g >= abs(b - r),  # magenta
    ]
    for i, holds in enumerate(rules):
        if holds:
            return i + 1
    return 0


def reference_vectorised(bgr: np.ndarray, min_chroma: int, min_value: int) -> np.ndarray:
    """The same rules as nested selections over whole arrays (independent of the product code)."""
    b, g, r = (bgr[..., k].astype(np.int32) for k in range(3))
    top = np.max(bgr.astype(np.int32), axis=-1)
    low = np.min(bgr.astype(np.int32), axis=-1)
    out = np.zeros(bgr.shape[:-1], np.uint8)
    rules = [
        (r - g >= abs(g - b)) & (r - b >= abs(g - b)),
        (r - b >= abs(r - g)) & (g - b >= abs(r - g)),
        (g - r >= abs(r - b)) & (g - b >= abs(r - b)),
        (b - r >= abs(b - g)) & (g - r >= abs(b - g)),
        (b - r >= abs(r - g)) & (b - g >= abs(r - g)),
        (b - g >= abs(b - r)) & (r - g >= abs(b - r)),
    ]
    for i in reversed(range(6)):  # earlier rules win ties
        out[rules[i]] = i + 1
    out[(top - low < min_chroma) | (top < min_value)] = 0
    return out


def boundary_pixels() -> np.ndarray:
    """Pixels exactly on sector boundaries and gate edges, BGR uint8 (N, 3)."""
    values = np.arange(0, 256, 3)
    a, b = np.meshgrid(values, values, indexing="ij")
    a, b = a.ravel(), b.ravel()
    mid = (a + b) // 2
    rows = []
    # Two channels equal (hue 0/60/120/... boundaries) and arithmetic midpoints (30/90/... edges).
    for x, y, z in ((a, a, b), (a, b, a), (b, a, a), (a, mid, b), (mid, a, b), (a, b, mid)):
        rows.append(np.stack([x, y, z], -1))
    edges = []
    for chroma in (39, 40, 41):
        for value in (49, 50, 51, 255):
            low = max(value - chroma, 0)
            edges += [[low, low, value], [low, value, value], [value, low, low], [value, value, low]]
    rows.append(np.array(edges))
    return np.concatenate(rows).astype(np.uint8)


def test_matches_reference_on_a_million_random_pixels(rng):
    pixels = rng.integers(0, 256, (1000, 1000, 3), dtype=np.uint8)
    for min_chroma, min_value in ((40, 50), (0, 0), (15, 120)):
        got = classify_values(pixels, min_chroma, min_value)
        want = reference_vectorised(pixels, min_chroma, min_value)
        assert np.array_equal(got, want)
    flat = pixels.reshape(-1, 3)[:20000]
    got = classify_values(flat, 40, 50)
    literal = [reference_class(int(b), int(g), int(r), 40, 50) for b, g, r in flat]
    assert got.tolist() == literal


def test_matches_reference_on_every_pair_of_differences():
    # Classes are looked up by (R-G, G-B): take every pair that a colour can have, each at its
    # darkest and its brightest colour.
    rg, gb = (d.ravel() for d in np.meshgrid(np.arange(-255, 256), np.arange(-255, 256), indexing="ij"))
    low = np.minimum(0, np.minimum(gb, gb + rg))  # G and R relative to B
    high = np.maximum(0, np.maximum(gb, gb + rg))
    possible = high - low <= 255
    pixels = []
    for b in (-low[possible], 255 - high[possible]):
        g = b + gb[possible]
        pixels.append(np.stack([b, g, g + rg[possible]], -1))
    pixels = np.concatenate(pixels).astype(np.uint8)
    assert len(pixels) == 2 * possible.sum() > 190000
    for min_chroma, min_value in ((40, 50), (0, 0), (15, 120), (255, 0)):
        assert np.array_equal(classify_values(pixels, min_chroma, min_value),
                              reference_vectorised(pixels, min_chroma, min_value))


def test_matches_reference_on_every_boundary_case():
    pixels = boundary_pixels()
    got = classify_values(pixels, 40, 50)
    literal = np.array([reference_class(int(b), int(g), int(r), 40, 50) for b, g, r in pixels])
    assert np.array_equal(got, literal)
    pure = np.array([[0, 0, 200], [0, 200, 200], [0, 200, 0], [200, 200, 0], [200, 0, 0], [200, 0, 200]], np.uint8)
    assert classify_values(pure, 40, 50).tolist() == [1, 2, 3, 4, 5, 6]
    # Ties go to the first class in the order red, yellow, green, cyan, blue, magenta:
    # hue 330 (red/magenta), 30 (red/yellow), 90 (yellow/green), 270 (blue/magenta).
    ties = np.array([[100, 0, 200], [0, 100, 200], [0, 200, 100], [200, 0, 100]], np.uint8)
    assert classify_values(ties, 40, 50).tolist() == [1, 1, 2, 5]


def test_fast_frame_path_equals_exact_rules_on_every_pixel(rng):
    settings = DetectionSettings(min_chroma=40, min_value=50)
    frame = rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)
    frame[rng.random((480, 640)) < 0.7] //= 6  # mostly dark, like a black-suit capture
    assert np.array_equal(classify(frame, settings), classify_values(frame, 40, 50))
    pixels = coloured_pixels(frame, settings)
    order = pixels.ys.astype(np.int64) * 640 + pixels.xs
    assert np.all(np.diff(order) > 0), "pixels come in raster order"


def test_dark_frame_has_no_colour():
    frame = np.full((48, 64, 3), 30, np.uint8)
    pixels = coloured_pixels(frame, DetectionSettings())
    assert len(pixels.xs) == 0
    assert not classify(frame).any()


def test_min_area_scales_with_image_area():
    settings = DetectionSettings(min_area=30)
    assert settings.min_area_for(640, 480) == 30
    assert settings.min_area_for(1280, 960) == 120
    assert settings.min_area_for(320, 240) == 7.5


def test_a_camera_showing_its_balls_dim_gets_gates_lowered_in_proportion():
    """Balls at about 210 or 120 of 255 keep the default gates; at 75 both gates are halved; darker still,
    they go no lower than `MIN_GATE_SCALE` of them; a handful of blobs tells nothing. The brightness expected
    goes with the session's own brightness gate."""
    from chromocap.core.colour import DIM_MIN_BLOBS, MIN_GATE_SCALE, gates_for_exposure

    settings = DetectionSettings(min_chroma=40, min_value=50, min_area=12.0)
    assert gates_for_exposure(settings, np.full(40, 210)) is settings
    assert gates_for_exposure(settings, np.full(40, 120)) is settings
    halved = gates_for_exposure(settings, np.r_[np.full(30, 75), np.full(10, 40)])
    assert (halved.min_value, halved.min_chroma, halved.min_area) == (25, 20, 12.0)
    darkest = gates_for_exposure(settings, np.full(40, 20))
    assert (darkest.min_value, darkest.min_chroma) == (round(50 * MIN_GATE_SCALE), round(40 * MIN_GATE_SCALE))
    assert gates_for_exposure(settings, np.full(DIM_MIN_BLOBS - 1, 60)) is settings
    # A session whose gates were set for dim footage expects its balls dimmer: 75 is bright enough for 20.
    lowered = DetectionSettings(min_chroma=16, min_value=20, min_area=12.0)
    assert gates_for_exposure(lowered, np.full(40, 75)) is lowered
    assert gates_for_exposure(lowered, np.full(40, 30)).min_value == 10
