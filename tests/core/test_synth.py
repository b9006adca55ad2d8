"""The synthetic actor and renderer that the accuracy tests rely on."""

from __future__ import annotations

import numpy as np

from chromocap.core.camera import ring_layout
from chromocap.core.csm import read_csm
from chromocap.core.skeleton import JOINTS
from chromocap.core.synth import (
    Renderer,
    actor_from_markers,
    chain_takes,
    drop_reference_pose,
    ping_pong,
    place_in_volume,
    tip_over,
)
from chromocap.paths import demo_motion_path


def motion():
    return place_in_volume(drop_reference_pose(read_csm(demo_motion_path())))


def test_motion_is_centred_and_faces_x():
    m = motion()
    left = m.marker("LSHO") - m.marker("RSHO")
    assert np.mean(left[:, 1]) > 5 * abs(np.mean(left[:, 0]))  # left shoulder towards +Y: facing +X
    pelvis = np.mean([m.marker(n) for n in ("LFWT", "LBWT", "RFWT", "RBWT")], axis=0)
    assert np.all(np.abs(pelvis[:, :2].mean(0)) < 50)
    assert np.abs(pelvis[:, :2]).max() < 600  # the jog stays on the spot


def test_reference_pose_is_dropped_and_ping_pong_is_continuous():
    raw = read_csm(demo_motion_path())
    m = drop_reference_pose(raw)
    assert len(m.frames) == len(raw.frames) - 1
    long = ping_pong(m, 3 * len(m.frames))
    def fastest(points):
        return np.linalg.norm(np.diff(points, axis=0), axis=-1).max()

    assert fastest(long.points) <= fastest(m.points) + 1e-9  # no jump where it turns back
    assert fastest(m.points) < 0.5 * fastest(raw.points)  # the reference pose's jump is gone


def test_chained_takes_never_repeat_and_blend_without_jumps():
    from pathlib import Path

    folder = Path(__file__).parents[1] / "data" / "csm"
    takes = [read_csm(folder / f"{name}.csm") for name in ("jog", "skip", "hoponeleg", "sit2stand")]
    chain = chain_takes(takes, 400, blend_frames=12, facings_deg=(0, 90, -60, 180))
    assert chain.points.shape[:2] == (400, len(chain.markers)) and "LSHO" in chain.markers
    pelvis = np.nanmean(chain.points, axis=1)
    # No frame is the pose of a frame more than a second away (a looped take would be).
    flat = chain.points.reshape(400, -1)
    distance = np.sqrt(np.nanmean((flat[:, None] - flat[None]) ** 2, axis=-1))
    far = np.abs(np.arange(400)[:, None] - np.arange(400)[None]) > 30
    assert distance[far].min() > 10.0  # millimetres RMS over the markers; a loop would give 0
    # The blend between takes moves the body no faster than the takes' own motion allows.
    step = np.linalg.norm(np.diff(pelvis, axis=0), axis=-1)
    own = max(np.nanmax(np.linalg.norm(np.diff(np.nanmean(place_in_volume(drop_reference_pose(t)).points, 1),
                                                       axis=0), axis=-1)) for t in takes)
    assert np.nanmax(step) < max(own, 60.0)


def test_the_blend_between_chained_takes_keeps_the_bodys_segments():
    """Random rig 275's sprint went into a hop-on-one-leg with the left arm swung the other way: moved in straight
    lines, its forearm shrank from 255 to 98 mm in the blend, a body no actor has, which the tracker was asked to
    name (98.5 % right). Markers that ride one segment now keep its length through the blend."""
    from chromocap.core.csm import joints_from_markers
    from chromocap.core.skeleton import segment_lengths
    from tests.random_takes import random_take

    spec, words = random_take(275)
    assert words.startswith("sprint+hoponeleg")
    forearm = segment_lengths(joints_from_markers(spec.motion)[:90])[:, 3]  # LELB-LWRI, mm
    assert np.abs(np.diff(forearm)).max() < 6.0  # a straight blend shrank it by 35 mm a frame
    assert forearm.min() > 0.95 * min(forearm[0], forearm[-1])


def test_tip_over_lays_the_actor_on_the_floor():
    m = tip_over(motion(), start=10, duration=20)
    head = np.mean([m.marker(n) for n in ("LFHD", "RFHD", "LBHD", "RBHD")], axis=0)
    assert head[0, 2] > 1400 and head[-1, 2] < 400
    assert np.nanmin(m.points[..., 2]) >= 29.0


def test_render_hides_balls_behind_the_body_and_reports_it():
    actor = actor_from_markers(motion())
    cams = ring_layout(560, aim_height_mm=950)
    rng = np.random.default_rng(0)
    shots = [Renderer(c).render(actor, 5, rng) for c in cams]
    for shot, cam in zip(shots, cams, strict=True):
        assert shot.image.shape == (480, 640, 3) and shot.image.dtype == np.uint8
        assert np.allclose(shot.ball_centres, cam.project(actor.balls[5]))
    visible = np.stack([s.visible_fraction for s in shots])
    assert visible.max() <= 1.0 and (visible > 0.9).any()
    # Three cameras around the actor: some ball is hidden from one camera but seen by another.
    assert ((visible < 0.1) & (visible.max(axis=0) > 0.9)).any()
    # The balls are the brightest coloured things where they are visible.
    shot = shots[0]
    j = int(np.argmax(visible[0]))
    x, y = np.round(shot.ball_centres[j]).astype(int)
    pixel = shot.image[y, x].astype(int)
    assert pixel.max() > 60 and pixel.max() - pixel.min() > 40
    assert len(JOINTS) == actor.balls.shape[1]


def test_camera_noise_is_independent_gaussian_and_a_seed_gives_the_same_footage():
    """The sensor noise the renderer adds: its standard deviation, no pattern from pixel to pixel, channel
    to channel or frame to frame, and the same frames again from the same seed."""
    actor = actor_from_markers(motion())
    renderer = Renderer(ring_layout(560, aim_height_mm=950)[0])
    sigma = renderer.style.noise_sigma

    def noise_of(frames, seed):
        rng = np.random.default_rng(seed)
        clean = renderer.render_clean(actor, 5).image
        return [renderer.with_noise(renderer.render_clean(actor, 5), rng).image.astype(float) - np.round(clean)
                for _ in range(frames)]

    first, second = noise_of(2, seed=3)
    dark = (np.abs(first) < 6 * sigma) & (np.abs(second) < 6 * sigma)  # leaves out the specks
    assert abs(first[dark].std() - sigma) < 0.1 * sigma and abs(first[dark].mean()) < 0.05
    assert abs(np.corrcoef(first[:, :-1, 0][dark[:, :-1, 0]], first[:, 1:, 0][dark[:, :-1, 0]])[0, 1]) < 0.05
    assert abs(np.corrcoef(first[..., 0][dark[..., 0]], first[..., 2][dark[..., 0]])[0, 1]) < 0.05
    assert abs(np.corrcoef(first[dark], second[dark])[0, 1]) < 0.05
    again, _ = noise_of(2, seed=3)
    assert np.array_equal(first, again)
    assert not np.array_equal(first, noise_of(1, seed=4)[0])
