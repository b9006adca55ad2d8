"""Two touching balls of one colour, one blob: split into two balls where each ball is."""

from __future__ import annotations

import numpy as np
import pytest

from chromocap.core.blobs import blob_outline, detect_blobs
from chromocap.core.camera import Camera
from chromocap.core.colour import DetectionSettings
from chromocap.core.silhouette import silhouette_shapes
from chromocap.core.split import split_blob
from chromocap.core.synth import BALL_RADIUS_MM, Renderer, RenderStyle, ball_prop

CAMERA = Camera.looking_at("cam", [0, -2600, 1500], [0, 0, 1000], 700.0, (640, 480),
                           np.array([-0.12, 0.03, 0.001, -0.001, 0.0]))
TOP_LIGHT = RenderStyle(light_direction=(0.0, -1.0, 0.4), ambient=0.15)  # hard, from above
FRONT_LIGHT = RenderStyle(light_direction=(0.2, -0.6, 1.0), ambient=0.1)


def _two_balls(first: np.ndarray, second: np.ndarray, style: RenderStyle, seed: int = 3,
               ) -> tuple[np.ndarray, np.ndarray]:
    """A frame of two red balls (ball colours repeat every six: balls 0 and 6), the others out of sight, under
    camera noise drawn from `seed`; with the two balls' true image centres (2, 2)."""
    balls = np.full((1, 7, 3), np.nan)
    balls[0, 1:6] = [0.0, 50000.0, 0.0]  # far behind the scene, out of the image
    balls[0, 0], balls[0, 6] = first, second
    shot = Renderer(CAMERA, style).render(ball_prop(balls), 0, np.random.default_rng(seed))
    return shot.image, shot.ball_centres[[0, 6]]


def _split_error(style: RenderStyle, apart: float, behind: float, seed: int) -> float | None:
    """Pixels by which the farther-off of two touching balls' centres, split from their one blob, misses its
    ball; None where the blob was not split."""
    first = np.array([-apart / 2, 0.0, 1000.0])
    second = np.array([apart / 2, behind, 1010.0])
    image, truth = _two_balls(first, second, style, seed)
    settings = DetectionSettings()
    found = detect_blobs(image, settings)
    assert len(found) == 1  # one merged blob
    assert np.linalg.norm(found.centres[0] - truth, axis=1).min() > 3.0  # its own centre far from either ball
    outline = blob_outline(image, found.bboxes[0], int(found.colours[0]), settings)
    # Where the other cameras put the balls: a centimetre off.
    expected = np.stack([first + [6.0, -8.0, 5.0], second + [-7.0, 5.0, -6.0]])
    shapes, centres, _ = silhouette_shapes([CAMERA], expected, BALL_RADIUS_MM)
    split = split_blob(outline.points, outline.weights, shapes[0], centres[0])
    if split is None:
        return None
    assert np.all(split.shares > 0.15)
    # The outline centres are fitted; each ball's centre lies its own shift away from its outline's.
    shifts_now = silhouette_shapes([CAMERA], np.stack([first, second]), BALL_RADIUS_MM)[2][0]
    return float(np.linalg.norm(split.centres + shifts_now - truth, axis=1).max())


@pytest.mark.parametrize("style", [RenderStyle(), TOP_LIGHT, FRONT_LIGHT],
                         ids=["soft light", "top light", "front light"])
@pytest.mark.parametrize("apart, behind", [(44.0, 0.0), (36.0, 120.0), (50.0, -60.0)],
                         ids=["side by side", "one in front", "touching"])
def test_two_touching_balls_are_placed_where_they_are(style, apart, behind):
    """Over ten draws of camera noise. Under a hard light the dark side's outline is a terminator, not a
    silhouette: a little less sure; from the front with little ambient light the split fails on some draws
    (the blob is then left whole: 2-5 of 30 draws, seeds 0-29)."""
    errors = [_split_error(style, apart, behind, seed) for seed in range(10)]
    split = [e for e in errors if e is not None]
    if style == FRONT_LIGHT:
        assert len(split) >= 6 and np.median(split) < 0.5 and max(split) < 1.2, errors
    else:
        assert len(split) == len(errors) and max(split) < (0.5 if style == RenderStyle() else 1.0), errors


def test_one_ball_is_not_split_into_two():
    image, truth = _two_balls(np.array([0.0, 0.0, 1000.0]), np.array([0.0, 400.0, 1000.0]), RenderStyle())
    settings = DetectionSettings()
    found = detect_blobs(image, settings)
    big = int(np.argmax(found.areas))
    outline = blob_outline(image, found.bboxes[big], int(found.colours[big]), settings)
    # Both expected where one ball is (the other is hidden behind it): there is only one outline.
    expected = np.array([[0.0, 0.0, 1000.0], [30.0, 0.0, 1000.0]])
    shapes, centres, _ = silhouette_shapes([CAMERA], expected, BALL_RADIUS_MM)
    assert split_blob(outline.points, outline.weights, shapes[0], centres[0]) is None
    del truth
