"""Ball centres from outlines of known size: unbiased whichever way the light falls."""

from __future__ import annotations

import numpy as np
import pytest

from chromocap.core.blobs import find_blobs
from chromocap.core.camera import Camera
from chromocap.core.colour import DetectionSettings, coloured_pixels
from chromocap.core.silhouette import fit_hidden_outlines, fit_known_outlines, refit_centres, silhouette_shapes
from tests.core.test_blobs import shaded_balls

LIGHTS = {  # light direction (x right, y down, z towards the camera), ambient share
    "from above": ((0.2, -1.0, 0.4), 0.3),
    "from above, dim fill": ((0.2, -1.0, 0.4), 0.1),
    "from the side, no fill": ((1.0, 0.0, 0.3), 0.0),
    "hard from above, no fill": ((0.0, -1.0, 0.2), 0.0),
    "from the front": ((0.25, 0.15, 1.0), 0.3),
}


def tangent_points(cam: Camera, centre: np.ndarray, radius: float, count: int = 360) -> np.ndarray:
    """(count, 2) raw pixels of the ball's true outline: where the camera's rays graze the sphere."""
    local = cam.to_camera(centre[None])[0]
    distance = np.linalg.norm(local)
    axis = local / distance
    ring_centre = local * (1 - radius**2 / distance**2)
    ring_radius = radius * np.sqrt(1 - radius**2 / distance**2)
    a = np.cross(axis, [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(axis, a)
    t = np.linspace(0, 2 * np.pi, count, endpoint=False)[:, None]
    ring = ring_centre + ring_radius * (np.cos(t) * a + np.sin(t) * b)
    world = (ring - cam.translation) @ cam.rotation_matrix  # R^T (x - t)
    return cam.project(world)


@pytest.mark.parametrize("distortion", [np.zeros(5), np.array([-0.3, 0.1, 0.001, -0.002, 0.0])])
def test_the_outline_of_a_ball_is_the_ellipse_predicted(distortion):
    """Near the image corner a ball's outline is an ellipse stretched away from the centre, bent by the
    lens, and not centred on the image of the ball's centre; all three are predicted."""
    cam = Camera.looking_at("c", [0, -3000, 1200], [0, 0, 1000], 600, (640, 480), distortion)
    balls = np.array([[0.0, 0.0, 1000.0], [1300.0, -200.0, 2000.0], [-900.0, -1800.0, 500.0]])
    shapes, centres, shifts = silhouette_shapes([cam], balls, 25.0)
    for n, ball in enumerate(balls):
        outline = tangent_points(cam, ball, 25.0)
        offset = outline - centres[0, n]
        level = np.einsum("ni,ij,nj->n", offset, shapes[0, n], offset)
        assert np.allclose(level, 1.0, atol=0.02)  # the lens is linearised across the ball
        assert np.allclose(centres[0, n] + shifts[0, n], cam.project(ball[None])[0])
    stretch = np.sqrt(np.linalg.eigvalsh(shapes[0, 1]))
    assert stretch[1] / stretch[0] > 1.05  # the off-centre ball's outline is not a circle


def bias_and_spread(centres, truth):
    error = centres - truth
    return float(np.linalg.norm(error.mean(axis=0))), float(np.sqrt((error**2).sum(axis=1).mean()))


@pytest.mark.parametrize("radius", [5, 8, 12])
@pytest.mark.parametrize("light", list(LIGHTS))
def test_known_outlines_do_not_slide_towards_the_light(light, radius, rng, report):
    direction, ambient = LIGHTS[light]
    grid = np.array([(40 + (k % 8) * 75 + rng.uniform(0, 1), 40 + (k // 8) * 100 + rng.uniform(0, 1))
                     for k in range(32)])
    image = shaded_balls(grid, radius, np.array([40.0, 40.0, 230.0]), direction, ambient, 0.6, rng)
    blobs = find_blobs(coloured_pixels(image, DetectionSettings()), 10, image)
    assert len(blobs) == len(grid)
    truth = grid[np.argmin(np.linalg.norm(blobs.centres[:, None] - grid[None], axis=-1), axis=1)]
    # The renderer draws each ball as a disk of `radius`: that is its known outline.
    shapes = np.repeat((np.eye(2) / radius**2)[None], len(blobs), axis=0)
    known = blobs.centroids + fit_known_outlines(blobs.moments, shapes, blobs.centres - blobs.centroids)
    free_bias, free_spread = bias_and_spread(blobs.centres, truth)
    bias, spread = bias_and_spread(known, truth)
    centroid_bias, _ = bias_and_spread(blobs.centroids, truth)
    report(f"{light}, r={radius}px: mean error centroid {centroid_bias:.2f}, free circle {free_bias:.3f} "
           f"(spread {free_spread:.3f}), known outline {bias:.3f} (spread {spread:.3f}) px")
    assert bias < (0.12 if radius == 5 else 0.1)
    assert spread < 0.2


def test_refit_keeps_the_free_fit_where_the_known_outline_does_not_fit(rng):
    """A view without moments (named from the other views) or whose blob is not one ball keeps its centre."""
    cam = Camera.looking_at("c", [0, -3000, 1200], [0, 0, 1000], 600)
    point = np.array([[0.0, 0.0, 1000.0], [100.0, 0.0, 1000.0]])
    free = cam.project(point)[None]
    centroids = free + 0.5
    moments = np.full((1, 2, 10), np.nan)
    refit = refit_centres([cam], point, free, centroids, moments, 25.0)
    assert np.array_equal(refit, free)


def fitted_centres(blobs, radius, prior):
    """Each blob's ball centre by `fit_hidden_outlines`, its outline known to be a disk of `radius`, held to
    `prior` (N, 2); NaN where the fit gave none."""
    lines = blobs.outlines
    shapes = np.repeat((np.eye(2) / radius**2)[None], len(blobs), axis=0)
    start = fit_known_outlines(blobs.moments, shapes, blobs.centres - blobs.centroids)
    start = np.where(np.isfinite(start), start, blobs.centres - blobs.centroids)
    fitted = fit_hidden_outlines(lines.points.astype(float), lines.weights / 255.0, lines.counts, shapes, start,
                                 prior - blobs.centroids)
    return blobs.centroids + fitted, blobs.centroids + start


def ball_grid(rng, count=32):
    return np.array([(40 + (k % 8) * 75 + rng.uniform(0, 1), 40 + (k // 8) * 100 + rng.uniform(0, 1))
                     for k in range(count)])


@pytest.mark.parametrize("radius", [5, 8, 12])
@pytest.mark.parametrize("light", list(LIGHTS))
def test_partly_hidden_balls_centres(light, radius, rng, report):
    """A ball a dark limb hides a third to two thirds of: its blob's edge along the limb is as sharp as its
    silhouette, and a circle of the ball's known size fitted to both slides off the centre by a good part of a
    radius. Fitted to the silhouette alone (points inside the outline cost little), it does not. With no fill
    light the ball's shadowed side shows no edge either, and what is left of some balls is a sliver, which the
    fit cannot place as well."""
    direction, ambient = LIGHTS[light]
    grid = ball_grid(rng)
    cuts = np.stack([rng.uniform(0, 2 * np.pi, len(grid)), rng.uniform(-0.3, 0.3, len(grid))], -1)
    image = shaded_balls(grid, radius, np.array([40.0, 40.0, 230.0]), direction, ambient, 0.6, rng, cuts=cuts)
    blobs = find_blobs(coloured_pixels(image, DetectionSettings()), 10, image)
    truth = grid[np.argmin(np.linalg.norm(blobs.centres[:, None] - grid[None], axis=-1), axis=1)]
    # The triangulated point's image, a pixel or so off (the other views' errors).
    prior = truth + rng.normal(0, 0.7, truth.shape)
    hidden, known = fitted_centres(blobs, radius, prior)
    assert len(set(truth[:, 0].tolist())) == len(blobs)  # one blob per ball
    found = np.isfinite(hidden).all(axis=1)
    hidden = np.where(found[:, None], hidden, known)  # where the fit gives none, processing keeps the centre so far
    free_error = np.sqrt(((blobs.centres - truth) ** 2).sum(axis=1).mean())
    known_error = np.sqrt(((known - truth) ** 2).sum(axis=1).mean())
    hidden_error = np.sqrt(((hidden - truth) ** 2).sum(axis=1).mean())
    report(f"{light}, r={radius}px, a third to two thirds hidden: RMS error free circle {free_error:.2f}, "
           f"known outline {known_error:.2f}, known outline of the silhouette alone {hidden_error:.2f} px "
           f"({len(blobs)} of {len(grid)} balls seen, {found.mean():.0%} fitted)")
    assert len(blobs) >= 0.65 * len(grid)  # the rest hidden but for their shadowed side
    assert found.mean() >= 0.8
    assert hidden_error <= known_error + 0.02 * radius
    assert hidden_error < (0.12 if ambient > 0 else 0.35) * radius


@pytest.mark.parametrize("radius", [5, 8, 12])
@pytest.mark.parametrize("light", list(LIGHTS))
def test_hidden_outline_fit_keeps_whole_balls_unbiased(light, radius, rng, report):
    """Whole balls: the fit of the silhouette alone is as unbiased as the known outline's, whichever way the
    light falls (a terminator lies inside the outline: it costs little either way)."""
    direction, ambient = LIGHTS[light]
    grid = ball_grid(rng)
    image = shaded_balls(grid, radius, np.array([40.0, 40.0, 230.0]), direction, ambient, 0.6, rng)
    blobs = find_blobs(coloured_pixels(image, DetectionSettings()), 10, image)
    truth = grid[np.argmin(np.linalg.norm(blobs.centres[:, None] - grid[None], axis=-1), axis=1)]
    hidden, _ = fitted_centres(blobs, radius, truth + rng.normal(0, 0.7, truth.shape))
    bias, spread = bias_and_spread(hidden, truth)
    report(f"{light}, r={radius}px, whole: silhouette-alone fit mean error {bias:.3f} (spread {spread:.3f}) px")
    assert np.isfinite(hidden).all()
    assert bias < 0.1
    assert spread < 0.25
