"""Steadying by the path, gap filling, smoothing and bone-length checks."""

from __future__ import annotations

import numpy as np

from chromocap.core.cleanup import (
    FILLED,
    MEASURED,
    RAY_HOLD_MM,
    SMOOTHED,
    CleanupSettings,
    bone_jumps,
    clean,
    fill_gaps,
    hold_to_rays,
    smooth,
    steady,
)
from chromocap.core.skeleton import JOINT_INDEX


def swinging(frames=120, fps=30.0):
    t = np.arange(frames) / fps
    joints = np.zeros((frames, 12, 3))
    joints[:, :, 0] = 300 * np.sin(2 * np.pi * 0.8 * t)[:, None] + np.arange(12) * 10
    joints[:, :, 1] = np.arange(12) * 40
    joints[:, :, 2] = 1000 + 150 * np.cos(2 * np.pi * 0.5 * t)[:, None]
    return joints


def test_short_gaps_are_filled_smoothly_and_long_ones_left():
    truth = swinging()
    holed = truth.copy()
    holed[30:38, 2] = np.nan  # 8 frames
    holed[60:80, 5] = np.nan  # 20 frames: too long
    holed[:4, 7] = np.nan  # at the start: nothing to hold it
    filled, mask = fill_gaps(holed, 10)
    assert mask[30:38, 2].all() and mask.sum() == 8
    assert np.abs(filled[30:38, 2] - truth[30:38, 2]).max() < 15.0
    assert np.isnan(filled[60:80, 5]).all() and np.isnan(filled[:4, 7]).all()


def test_a_filled_point_is_held_to_the_ray_of_the_one_camera_that_saw_its_ball():
    """A wrist seen by one camera for 8 frames: the spline misses it by tens of millimetres, the camera's
    ray through it only along the ray; a ray farther off than `RAY_HOLD_MM` is another ball's and is left."""
    truth = swinging()
    truth[:, 2, 0] += 80 * np.sin(np.arange(len(truth)) / 3.0)  # a quick swing across the ray, unfollowed
    holed = truth.copy()
    holed[30:38, 2] = np.nan
    filled, mask = fill_gaps(holed, 10)
    camera = np.array([0.0, -3000.0, 1200.0])
    origins = np.full(truth.shape, np.nan)
    directions = np.full(truth.shape, np.nan)
    origins[30:38, 2] = camera
    rays = truth[30:38, 2] - camera
    directions[30:38, 2] = rays / np.linalg.norm(rays, axis=1, keepdims=True)
    directions[36:38, 2] = np.roll(directions[36:38, 2], 1, axis=-1)  # two frames' rays point elsewhere
    held = hold_to_rays(filled, mask, origins, directions)
    spline_off = np.linalg.norm(filled[30:36, 2] - truth[30:36, 2], axis=-1)
    held_off = np.linalg.norm(held[30:36, 2] - truth[30:36, 2], axis=-1)
    assert spline_off.max() > 30 and (held_off < 0.6 * spline_off).all()
    off_rays = held[30:38, 2] - origins[30:38, 2]
    across = np.linalg.norm(np.cross(off_rays, directions[30:38, 2]), axis=-1)
    assert (across[:6] < 1e-6).all()  # on their rays
    assert np.array_equal(held[36:38, 2], filled[36:38, 2]) and RAY_HOLD_MM < 1000
    assert np.array_equal(held[~mask], filled[~mask], equal_nan=True)  # measured points never move


def test_smoothing_removes_noise_without_delay(rng):
    truth = swinging()
    noisy = truth + rng.normal(0, 4, truth.shape)
    noisy[50:53, 3] = np.nan
    out, mask = smooth(noisy, 6.0, 30.0)
    err_before = np.sqrt(np.nanmean((noisy - truth) ** 2))
    err_after = np.sqrt(np.nanmean((out - truth) ** 2))
    assert err_after < 0.7 * err_before
    assert not mask[50:53, 3].any() and np.isnan(out[50:53, 3]).all()
    # Zero phase: no lag between the smoothed and the true swing.
    a = out[5:-5, 0, 0] - out[5:-5, 0, 0].mean()
    b = truth[5:-5, 0, 0] - truth[5:-5, 0, 0].mean()
    assert np.argmax(np.correlate(a, b, "full")) == len(a) - 1


def test_a_swap_shows_as_a_bone_length_jump():
    joints = swinging()
    joints[:, JOINT_INDEX["LELB"]] = joints[:, JOINT_INDEX["LSHO"]] + [0, 0, -300]
    joints[:, JOINT_INDEX["LWRI"]] = joints[:, JOINT_INDEX["LELB"]] + [0, 0, -250]
    joints[40, [JOINT_INDEX["LELB"], JOINT_INDEX["LKNE"]]] = joints[40, [JOINT_INDEX["LKNE"], JOINT_INDEX["LELB"]]]
    suspect = bone_jumps(joints)
    assert suspect[40, JOINT_INDEX["LELB"]] and not suspect[39].any()


def test_status_records_what_was_done():
    joints = swinging()
    joints[20:25, 0] = np.nan
    result = clean(joints, 30.0, CleanupSettings(max_gap=10, smooth_hz=5.0))
    assert result.status[22, 0] == FILLED | SMOOTHED
    assert result.status[50, 0] == MEASURED | SMOOTHED
    plain = clean(joints, 30.0, CleanupSettings(max_gap=0, smooth_hz=0.0))
    assert plain.status[22, 0] == 0 and plain.status[50, 0] == MEASURED
    assert np.array_equal(plain.joints, joints, equal_nan=True)


def test_pchip_matches_scipy(rng):
    from scipy.interpolate import PchipInterpolator

    from chromocap.core.cleanup import pchip

    x = np.sort(rng.choice(200, 40, replace=False)).astype(float)
    y = np.cumsum(rng.normal(0, 5, (40, 3)), axis=0)
    y[10:14, 1] = y[9, 1]  # a flat stretch must stay flat
    at = np.linspace(x[0], x[-1], 500)
    assert np.allclose(pchip(x, y, at), PchipInterpolator(x, y, axis=0)(at), atol=1e-9)


def loose_and_tight(rng, truth, loose_mm=25.0, tight_mm=1.0):
    """Noisy points of `truth` and their information: joints 0-5 pinned down to `tight_mm` every way, joints
    6-11 (two cameras nearly in line) to `loose_mm` along one direction and `tight_mm` across it."""
    along = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    information = np.tile(np.eye(3) / tight_mm**2, truth.shape[:2] + (1, 1))
    information[:, 6:] += np.outer(along, along) * (1 / loose_mm**2 - 1 / tight_mm**2)
    noise = rng.normal(0, tight_mm, truth.shape)
    noise[:, 6:] += rng.normal(0, np.sqrt(loose_mm**2 - tight_mm**2), truth.shape[:1] + (6, 1)) * along
    return truth + noise, information, along


def test_points_their_views_leave_loose_follow_their_path_and_well_seen_ones_stay(rng):
    truth = swinging()
    seen, information, along = loose_and_tight(rng, truth)
    seen[50:53, 3] = np.nan
    steadied = steady(seen, information, 30.0)
    off_before = np.abs(np.einsum("fjk,k->fj", seen - truth, along))[:, 6:]
    off_after = np.abs(np.einsum("fjk,k->fj", steadied - truth, along))[:, 6:]
    assert np.sqrt((off_after**2).mean()) < 0.6 * np.sqrt((off_before**2).mean())  # 25 mm -> under 15
    moved = np.linalg.norm(steadied[:, :6] - seen[:, :6], axis=-1)
    assert np.nanmax(moved) < 2.5 and np.sqrt(np.nanmean(moved**2)) < 1.0  # well seen: as measured, within noise
    assert np.isnan(steadied[50:53, 3]).all() and np.isfinite(np.delete(steadied, [50, 51, 52], axis=0)).all()


def test_another_balls_point_stays_a_stray_of_its_own(rng):
    """A point 400 mm off, its views agreeing on it (another ball's), between loosely seen ones: its neighbours
    stay steadier than they were measured, and the path farther off is as without it."""
    truth = swinging()
    seen, information, _ = loose_and_tight(rng, truth)
    clean_run = steady(seen, information, 30.0)
    seen[60, 8] += [400.0, 0.0, 0.0]
    with_stray = steady(seen, information, 30.0)
    near = [55, 56, 57, 58, 59, 61, 62, 63, 64, 65]
    off_seen = np.linalg.norm(seen[near, 8] - truth[near, 8], axis=-1)
    off_steadied = np.linalg.norm(with_stray[near, 8] - truth[near, 8], axis=-1)
    assert np.sqrt(np.mean(off_steadied**2)) < 0.8 * np.sqrt(np.mean(off_seen**2))
    far = np.r_[:50, 71:len(truth)]
    assert np.abs(with_stray[far, 8] - clean_run[far, 8]).max() < 1.0
    assert np.array_equal(with_stray[:, :8], clean_run[:, :8])


def test_steadying_can_be_left_out():
    joints = swinging()
    information = np.tile(np.eye(3) / 30.0**2, joints.shape[:2] + (1, 1))
    joints[::7, 4, 0] += 40.0
    raw = clean(joints, 30.0, CleanupSettings(steady=False), information=information)
    assert np.array_equal(raw.joints, joints)
    steadied = clean(joints, 30.0, CleanupSettings(), information=information)
    assert np.abs(steadied.joints[7:-7:7, 4, 0] - joints[7:-7:7, 4, 0]).min() > 10.0  # the ends have one side
    assert np.array_equal(steadied.status, raw.status)


def test_a_foot_striking_the_floor_keeps_its_turn(rng):
    """An ankle coming down at 3 m/s and off along the floor, two cameras nearly in line leaving it loose (25 mm)
    the way the strike turns it: the steadied path still turns where the true one does."""
    frames = np.arange(60)
    truth = swinging(60)
    truth[:, 6] = np.stack([np.maximum(frames - 30, 0) * 100.0, np.zeros(60),
                            300.0 + np.maximum(30 - frames, 0) * 100.0], axis=-1)
    turn = np.array([1.0, 0.0, 1.0]) / np.sqrt(2)
    seen, information, _ = loose_and_tight(rng, truth)
    information[:, 6] = np.eye(3) + np.outer(turn, turn) * (1 / 25.0**2 - 1)
    seen[:, 6] = truth[:, 6] + rng.normal(0, 1.0, (60, 3)) + rng.normal(0, 25.0, (60, 1)) * turn
    steadied = steady(seen, information, 30.0)
    apex = np.linalg.norm(steadied[28:33, 6] - truth[28:33, 6], axis=-1)
    raw = np.linalg.norm(seen[:, 6] - truth[:, 6], axis=-1)
    assert apex.max() < 25.0, apex
    assert np.sqrt(np.mean(np.linalg.norm(steadied[:, 6] - truth[:, 6], axis=-1) ** 2)) < 0.7 * np.sqrt(np.mean(raw**2))
