"""Triangulation from every camera that sees a point, with outlier views dropped."""

from __future__ import annotations

import numpy as np

from chromocap.core.camera import Camera, Rig, ring_layout
from chromocap.core.triangulation import VIEW_SIGMA_PX, point_information, triangulate

LENS = np.array([-0.18, 0.04, 0.001, -0.001, 0.0])


def scene(rng, count=2000, cams=3):
    cameras = ring_layout(560, count=cams, aim_height_mm=950, distortion=LENS)
    points = rng.uniform([-700, -700, 50], [700, 700, 1900], (count, 3))
    pixels = np.stack([c.project(points) for c in cameras])
    return cameras, points, pixels


def test_exact_pixels_give_exact_points(rng):
    cameras, points, pixels = scene(rng)
    result = triangulate(cameras, pixels)
    assert np.allclose(result.points, points, atol=1e-3)
    assert np.all(result.views)
    assert np.nanmax(result.errors) < 1e-4


def test_two_views_suffice_and_one_does_not(rng):
    cameras, points, pixels = scene(rng, 300)
    pixels[0, :100] = np.nan
    pixels[:2, 200:] = np.nan
    result = triangulate(cameras, pixels)
    assert np.allclose(result.points[:200], points[:200], atol=1e-3)
    assert result.views[:100].tolist() == [[False, True, True]] * 100
    assert np.all(np.isnan(result.points[200:])) and np.all(np.isnan(result.errors[200:]))
    assert not result.views[200:].any()


def test_noise_gives_millimetre_accuracy(rng):
    cameras, points, pixels = scene(rng)
    result = triangulate(cameras, pixels + rng.normal(0, 0.3, pixels.shape))
    rms = np.sqrt(np.mean(np.sum((result.points - points) ** 2, -1)))
    assert rms < 2.5
    assert 0.1 < np.median(result.errors) < 0.4


def test_a_wrong_view_is_dropped(rng):
    cameras, points, pixels = scene(rng, 200, cams=4)
    noisy = pixels + rng.normal(0, 0.3, pixels.shape)
    noisy[2, :100] += 25.0  # a mislabelled or merged blob in one camera
    result = triangulate(cameras, noisy)
    err = np.linalg.norm(result.points - points, axis=-1)
    assert not result.views[:100, 2].any()
    assert result.views[100:].all()
    assert np.sqrt(np.mean(err**2)) < 3.0
    assert np.nanmax(result.errors) < 2.0


def test_a_hopeless_first_guess_does_not_stop_the_others():
    """Found by bench_sync: one two-view point whose first guess lay 11 m away made the whole batch's
    solve singular (LinAlgError), and processing stopped."""
    from chromocap.core.camera import Camera, Rig
    from chromocap.core.triangulation import _refine

    cameras = [Camera.looking_at(f"cam{i + 1}", [3300 * np.cos(np.deg2rad(a)), 3300 * np.sin(np.deg2rad(a)), h],
                                 [0, 0, 950], f, (640, 480), np.array([-0.2, 0.05, 0, 0, 0]))
               for i, (a, h, f) in enumerate(((10, 1900, 600), (135, 1300, 650), (245, 2300, 560)))]
    pixels = np.array([[[297.1743622243621, 402.8313974880457]], [[np.nan, np.nan]],
                       [[278.1821622265913, 315.4487805131045]]])
    start = np.array([[8385.987875759707, 7667.714196990135, 581.9901129075988]])
    refined = _refine(Rig.of(cameras), pixels, np.array([[1.0], [0.0], [1.0]]), start)
    assert refined.shape == (1, 3) and np.isfinite(refined).all()


def test_a_wrong_view_whose_miss_the_point_spreads_over_every_view_is_dropped(rng, monkeypatch):
    """Three views, one another ball's 6-9 px off: the point, pulled between them, may miss every view by less
    than `OUTLIER_PX`, by 2 px or more between them; left out, the wrong view leaves the others fitting their
    point far better than any other left out. Views all right, under noise, are never left out so."""
    from chromocap.core import triangulation
    from chromocap.core.triangulation import OUTLIER_PX, SPREAD_RMS_PX, _view_errors

    cameras, points, pixels = scene(rng, 2000)
    noisy = pixels + rng.normal(0, 0.3, pixels.shape)
    angle = rng.uniform(0, 2 * np.pi, 1000)
    noisy[1, :1000] += rng.uniform(6, 9, 1000)[:, None] * np.stack([np.cos(angle), np.sin(angle)], -1)
    with monkeypatch.context() as patched:
        patched.setattr(triangulation, "SPREAD_RMS_PX", np.inf)
        kept = triangulate(cameras, noisy, outlier_px=np.inf)  # every view kept
    assert kept.views.all()
    miss = _view_errors(Rig.of(cameras), noisy, kept.points)
    spread = (miss.max(axis=0) < OUTLIER_PX) & (kept.errors > SPREAD_RMS_PX)
    assert spread[:1000].sum() >= 50 and not spread[1000:].any()
    result = triangulate(cameras, noisy)
    dropped = ~result.views[:1000][spread[:1000]]  # (n, 3)
    # The rest: no other left out is far worse. Rarely (2.7 % over three draws) a right view fits worse.
    assert dropped[:, 1].mean() > 0.6 and dropped[:, [0, 2]].any(axis=1).mean() < 0.05
    assert result.views[1000:].all()
    err = np.linalg.norm(result.points - points, axis=-1)[:1000][spread[:1000]]
    before = np.linalg.norm(kept.points - points, axis=-1)[:1000][spread[:1000]]
    assert np.median(err) < 0.3 * np.median(before)


def test_point_information_is_the_inverse_spread_of_the_triangulation(rng):
    """Noisy views triangulated again and again: their points spread as the information says, most along the
    line two cameras nearly in line both look along; a view trusted a quarter as much counts a quarter."""
    cameras = [Camera.looking_at(f"c{i}", position, [0, 0, 1000], 800.0, (640, 480))
               for i, position in enumerate([[3000, 0, 1200], [2800, 900, 1200]])]  # 18 degrees apart
    point = np.array([[100.0, -50.0, 1000.0]])
    exact = np.stack([c.project(point) for c in cameras])  # (2, 1, 2)
    pixels = exact + rng.normal(0, VIEW_SIGMA_PX, (2, 600, 2))
    solved = triangulate(cameras, pixels).points
    information = point_information(cameras, np.repeat(point, 600, axis=0), np.ones((600, 2), bool),
                                    np.ones((2, 600)))
    assert np.allclose(information, information[0])
    spread = np.cov((solved - point).T)
    predicted = np.linalg.inv(information[0])
    assert np.allclose(spread, predicted, rtol=0.2, atol=0.1 * predicted.max())
    loosest = np.linalg.eigh(predicted)[1][:, -1]
    assert abs(loosest @ [1.0, 0.0, 0.0]) > 0.9  # along the depth both cameras share
    quarter = point_information(cameras, point, np.ones((1, 2), bool), np.array([[0.25], [0.25]]))
    assert np.allclose(quarter[0], information[0] / 4)
    one_view = point_information(cameras, point, np.array([[True, False]]), np.ones((2, 1)))
    assert np.linalg.matrix_rank(one_view[0], tol=1e-9 * np.abs(information).max()) == 2  # a ray: nothing along it
