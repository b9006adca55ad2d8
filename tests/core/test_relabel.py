"""One camera's swapped names, found afterwards from the actor's own segment lengths."""

from __future__ import annotations

import numpy as np

from chromocap.core.camera import Camera, Rig, ring_layout
from chromocap.core.csm import joints_from_markers, read_csm
from chromocap.core.labelling import SpareBlobs
from chromocap.core.relabel import (
    SUSPECT,
    camera_swaps,
    compared_misfits,
    crossed_view_runs,
    disagreeing_runs,
    lone_pair_runs,
    lone_view_runs,
    odd_camera_runs,
    passed_stretches,
    repaired_pairings,
    run_misfit,
    steadier_camera_swaps,
    take_lengths,
    twin_explained_runs,
    twin_paired_views,
)
from chromocap.core.skeleton import JOINT_INDEX
from chromocap.core.triangulation import triangulate
from tests.conftest import csm_sample
from tests.core.test_tracking import standing_pose, swinging_walk

WRIST, HIP = JOINT_INDEX["RWRI"], JOINT_INDEX["LHIP"]


def sitting_still(frames: int) -> np.ndarray:
    """(F, 12, 3) an actor not moving but for a millimetre of jitter, the right wrist in front of the left hip."""
    pose = standing_pose()
    pose[WRIST] = pose[HIP] + [260.0, 60.0, 40.0]
    rng = np.random.default_rng(5)
    return pose[None] + rng.normal(0, 1.0, (frames, 12, 3))


def labelled_views(cams, points: np.ndarray) -> np.ndarray:
    """(C, F, 12, 2) every ball's image in every camera."""
    frames = len(points)
    return Rig.of(cams).project(points.reshape(-1, 3)).reshape(len(cams), frames, 12, 2)


def finder_on_views(finder, cams, pair: dict, frames: int, fresh_at: tuple[int, ...] = (0,)):
    """A function of views (C, F, 12, 2) giving finder(cams, views, points, fresh, pair), with the views' points
    triangulated and the tracker's runs starting at frames `fresh_at`."""
    fresh = np.zeros((frames, 12), bool)
    fresh[list(fresh_at)] = True

    def runs(views: np.ndarray) -> list:
        points = triangulate(cams, views.reshape(len(cams), -1, 2)).points.reshape(frames, 12, 3)
        return finder(cams, views, points, fresh, pair)

    return runs


def test_a_run_one_camera_named_swapped_is_found_even_when_the_actor_sits_still():
    cams = ring_layout(560, aim_height_mm=950)
    truth = sitting_still(40)
    pixels = labelled_views(cams, truth)
    pixels[2, :, [WRIST, HIP]] = np.nan  # only two cameras see the pair: their wrong pairing agrees too
    pixels[1, :15, [WRIST, HIP]] = pixels[1, :15, [HIP, WRIST]]
    fresh = np.zeros((40, 12), bool)
    fresh[0, :] = True
    fresh[15, WRIST] = True
    points = triangulate(cams, pixels.reshape(3, -1, 2)).points.reshape(40, 12, 3)
    lengths = take_lengths(points)
    assert run_misfit(points[:15], (WRIST, HIP), lengths) > SUSPECT  # sitting still, yet far off its own lengths
    assert run_misfit(points[15:], (WRIST, HIP), lengths) < 0.1
    assert camera_swaps(cams, pixels, points, fresh, {6: (WRIST, HIP)}) == [(WRIST, HIP, 0, 15, 1)]


def test_a_take_named_right_is_left_alone():
    cams = ring_layout(560, aim_height_mm=950)
    truth = sitting_still(30)
    pixels = labelled_views(cams, truth)
    pixels[2, :, [WRIST, HIP]] = np.nan
    fresh = np.zeros((30, 12), bool)
    fresh[0, :] = fresh[10, WRIST] = True
    points = triangulate(cams, pixels.reshape(3, -1, 2)).points.reshape(30, 12, 3)
    assert camera_swaps(cams, pixels, points, fresh, {6: (WRIST, HIP)}) == []


def test_a_whole_take_one_camera_named_swapped_is_found_by_its_wandering_segments():
    """Found in a sweep of random pairings on a walk and fall: only two cameras saw an elbow and the hip of its
    colour, and one of them gave each the other's blob from the third frame to the end (92.9 % right, RMS
    70 mm). Both pairings agree in the images, and the take-long lengths are the wrong run's own; but as the
    actor walks, the wrong pairing's segments stretch and shrink."""
    elbow, hip = JOINT_INDEX["RELB"], JOINT_INDEX["RHIP"]
    cams = ring_layout(560, aim_height_mm=950)
    walk = swinging_walk(40)
    pixels = labelled_views(cams, walk)
    pixels[2, :, [elbow, hip]] = np.nan
    fresh = np.zeros((40, 12), bool)
    fresh[0, :] = True
    pair = {5: (elbow, hip)}

    def swaps(views: np.ndarray) -> list:
        points = triangulate(cams, views.reshape(3, -1, 2)).points.reshape(40, 12, 3)
        return steadier_camera_swaps(cams, views, points, fresh, pair)

    swapped = pixels.copy()
    swapped[1, :, [elbow, hip]] = pixels[1, :, [hip, elbow]]
    assert swaps(swapped) == [(elbow, hip, 0, 40, 1)]
    assert swaps(pixels) == []
    # Seen by three cameras, one of them wavering: its segments wander, but no camera's names are swapped.
    wavering = labelled_views(cams, walk)
    wavering[1, :, [elbow, hip], 0] += 10.0 * np.sin(np.arange(40) / 3)[None]
    assert swaps(wavering) == []


def test_a_third_cameras_view_of_one_ball_under_the_others_name_does_not_hide_the_camera_to_swap():
    """Found on a sit-to-stand of the pairing sweep (97.7 % right): two cameras alone saw a seated actor's elbow and
    the hip of its colour, one of them named the two the other way round, and a third camera, seeing the hip's ball
    alone, named it as the elbow in the first frames. Solved with that view, the right camera's swap looked no
    steadier (0.20 against 0.17 as named); with the view that misses the others left out, it does (0.05 against
    0.11), and the two-view points are the balls' own."""
    elbow, hip = JOINT_INDEX["RELB"], JOINT_INDEX["RHIP"]
    cams = ring_layout(560, aim_height_mm=950)
    seen = labelled_views(cams, joints_from_markers(read_csm(csm_sample("sit2stand.csm")))[:45])
    views = seen.copy()
    views[1, :, [elbow, hip]] = seen[1, :, [hip, elbow]]
    views[2, :, [elbow, hip]] = np.nan
    views[2, :15, elbow] = seen[2, :15, hip]
    runs = finder_on_views(steadier_camera_swaps, cams, {5: (elbow, hip)}, 45)
    assert runs(views) == [(elbow, hip, 0, 45, 1)]
    right = seen.copy()
    right[2, :, [elbow, hip]] = np.nan
    right[2, :15, elbow] = seen[2, :15, hip]
    assert runs(right) == []


def test_where_the_take_long_lengths_are_the_wrong_names_own_the_steady_segments_tell_which_camera_to_swap():
    """Found on a sit-to-stand of the pairing sweep (98.6 % right): two cameras alone saw a seated actor's elbow and
    the hip of its colour for 52 frames, one of them naming the two the other way round. Their views disagree;
    exchanged in either camera they agree. The take-long lengths, mostly measured on the two-view points the wrong
    names made, favoured exchanging in the camera that was right (0.73 against 0.93); exchanged in the camera that
    was wrong, the segments hold seven times steadier. The two stretches that told widen to one run, swapped once."""
    elbow, hip = JOINT_INDEX["RELB"], JOINT_INDEX["RHIP"]
    take = joints_from_markers(read_csm(csm_sample("sit2stand.csm")))[:90]
    pair = {5: (elbow, hip)}
    for cams in (ring_layout(560, aim_height_mm=950), ring_layout(400, aim_height_mm=900)):
        seen = labelled_views(cams, take)
        seen[2, :52, [elbow, hip]] = np.nan
        runs = finder_on_views(disagreeing_runs, cams, pair, 90, fresh_at=(0, 52))
        assert runs(seen) == []
        swapped = seen.copy()
        swapped[1, :52, [elbow, hip]] = seen[1, :52, [hip, elbow]]
        assert runs(swapped) == [(elbow, hip, 0, 52, 1)]


def test_an_unseen_segment_costs_its_share():
    points = standing_pose()[None].repeat(4, axis=0)
    lengths = take_lengths(points)
    hidden = points.copy()
    hidden[:, WRIST] = np.nan
    assert run_misfit(points, (WRIST,), lengths) < 1e-9
    assert run_misfit(hidden, (WRIST,), lengths) > 0.1


def test_segments_unmeasured_both_ways_do_not_blur_a_comparison():
    """Found on a drawn rig: a skipping actor's elbow, followed by one camera onto the hip ball of its colour
    that no second camera saw. The hip's three segments, never measured, cost 0.45 either way round, and the
    exchange, leaving only that, missed the share of the misfit as named it must leave (98.5 % right)."""
    elbow, hip = JOINT_INDEX["RELB"], JOINT_INDEX["RHIP"]
    right = swinging_walk(20)
    right[:, hip] = np.nan
    lengths = take_lengths(swinging_walk(20))
    wrong = right.copy()
    wrong[:, elbow] += [0.0, 20.0, -50.0]  # two rays of two balls met by chance
    named, exchanged = run_misfit(wrong, (elbow, hip), lengths), run_misfit(right, (elbow, hip), lengths)
    assert exchanged > 0.5 * named  # as it was judged
    named, exchanged = compared_misfits(wrong, right, (elbow, hip), lengths)
    assert named.shape == exchanged.shape == (20,)
    assert exchanged.mean() < 0.1 * named.mean()


def test_a_two_view_point_that_fits_no_segment_is_doubted_but_not_its_neighbours():
    from chromocap.core.relabel import doubtful_joints

    walk = np.repeat(standing_pose()[None], 20, axis=0)
    lengths = take_lengths(walk)
    seen = walk.copy()
    seen[5, HIP] += [0.0, 180.0, 120.0]  # two rays of other balls met 200 mm off the hip
    views = np.full((20, 12), 3)
    views[:, HIP] = 2
    doubted = doubtful_joints(seen, views, lengths)
    assert np.argwhere(doubted).tolist() == [[5, HIP]]
    views[:, HIP] = 3  # with three views the triangulation itself leaves a wrong one out
    assert not doubtful_joints(seen, views, lengths).any()


def test_of_an_elbow_and_wrist_alone_the_one_off_its_path_is_doubted():
    """The shoulder unseen, the elbow's one measured segment is the wrist's, which has no other: neither
    fits elsewhere. The elbow given a knee's ball (seen by two cameras, 160 mm off) leaves its path for the
    run's last two frames while the wrist goes on along its own: the elbow is doubted, the wrist is not."""
    from chromocap.core.relabel import doubtful_joints

    elbow, shoulder = JOINT_INDEX["LELB"], JOINT_INDEX["LSHO"]
    walk = np.repeat(standing_pose()[None], 12, axis=0) + (np.arange(12) * 15.0)[:, None, None]
    lengths = take_lengths(walk)
    seen = walk.copy()
    seen[:, shoulder] = np.nan
    seen[10:, elbow] += [0.0, -60.0, -150.0]
    views = np.full((12, 12), 2)
    assert np.argwhere(doubtful_joints(seen, views, lengths)).tolist() == [[10, elbow], [11, elbow]]


def test_a_lone_two_view_point_that_fits_no_segment_is_doubted_though_no_path_tells():
    """A hip unseen for frames either side, placed once by two views of another ball 300 mm away: nothing but
    its segments vouches for it, and they deny it; placed right, it stays."""
    from chromocap.core.relabel import doubtful_joints

    walk = np.repeat(standing_pose()[None], 20, axis=0)
    lengths = take_lengths(walk)
    seen = walk.copy()
    seen[:, HIP] = np.nan
    seen[10, HIP] = walk[10, HIP] + [0.0, 250.0, 170.0]
    views = np.full((20, 12), 3)
    views[:, HIP] = 2
    assert np.argwhere(doubtful_joints(seen, views, lengths)).tolist() == [[10, HIP]]
    seen[10, HIP] = walk[10, HIP]
    assert not doubtful_joints(seen, views, lengths).any()


def test_a_point_moving_smoothly_is_not_doubted_whatever_its_segments_say():
    """Markers slide on the skin: a knee may drift from its take-long lengths while it moves, and stays."""
    from chromocap.core.relabel import doubtful_joints

    walk = np.repeat(standing_pose()[None], 30, axis=0)
    lengths = take_lengths(walk)
    drift = np.clip(30 * (1 - np.abs(np.arange(30) - 15) / 8), 0, None)  # up to 240 mm and back, smoothly
    seen = walk.copy()
    seen[:, HIP, 1] += 8 * drift
    views = np.full((30, 12), 2)
    assert not doubtful_joints(seen, views, take_lengths(seen)).any()
    assert not doubtful_joints(seen, views, lengths)[15, HIP]  # far off the standing lengths, yet on its path


def test_a_one_frame_spike_seen_twice_is_doubted_even_where_its_segments_fit():
    """A hip mirrored across the line from its shoulder to its knee keeps both segments' lengths."""
    from chromocap.core.relabel import doubtful_joints

    walk = np.repeat(standing_pose()[None], 10, axis=0)
    seen = walk.copy()
    seen[4, HIP, 1] += 300.0
    views = np.full((10, 12), 2)
    assert np.argwhere(doubtful_joints(seen, views, take_lengths(walk))).tolist() == [[4, HIP]]


def test_a_spike_is_judged_across_a_gap_and_by_how_far_the_joint_may_stray():
    """A hip given the ball of the wrist swinging past it, 200 mm off its path, with the frame after it
    unknown: judged against the frames either side of the gap, it is a spike (it was not: no frame after it);
    a wrist may stray as far, and a hip half as far (the real takes' hips 58 mm, wrists 126 mm)."""
    from chromocap.core.relabel import spikes

    wrist = JOINT_INDEX["LWRI"]
    walk = np.repeat(standing_pose()[None], 10, axis=0) + (np.arange(10) * 40.0)[:, None, None]
    seen = walk.copy()
    seen[4, [HIP, wrist], 1] += 200.0
    seen[5, [HIP, wrist]] = np.nan
    assert np.argwhere(spikes(seen)).tolist() == [[4, HIP]]
    seen[4, HIP, 1] -= 100.0  # 100 mm off: a hip may stray that far over three frames
    assert not spikes(seen).any()
    assert not spikes(walk).any()


def test_where_a_run_of_wrong_points_ends_the_first_right_one_is_no_spike():
    from chromocap.core.relabel import spikes

    walk = np.repeat(standing_pose()[None], 10, axis=0) + (np.arange(10) * 10.0)[:, None, None]
    seen = walk.copy()
    seen[:3, HIP, 1] += 190.0  # the take's first three frames named the hip wrongly
    assert not spikes(seen)[3:].any()


def test_a_take_of_fewer_than_three_frames_has_no_spikes():
    from chromocap.core.relabel import spikes

    for frames in (0, 1, 2):
        assert spikes(np.zeros((frames, 12, 3))).shape == (frames, 12)


def test_a_short_run_that_breaks_off_its_joints_path_is_found():
    """The sit-to-stand take's hip, given for four frames the rays of the wrist beside it in one camera:
    a run that starts after a gap and ends 150 mm from where the hip's own run goes on."""
    from chromocap.core.relabel import broken_runs

    rise = np.repeat(standing_pose()[None], 40, axis=0) + (np.arange(40) * 5.0)[:, None, None]
    seen = rise.copy()
    seen[:7, HIP] = np.nan  # unseen, then named wrongly for four frames
    seen[7:11, HIP] += [0.0, 120.0, 100.0]
    views = np.full((40, 12), 2)
    assert np.argwhere(broken_runs(seen, views)).tolist() == [[f, HIP] for f in range(7, 11)]
    three = views.copy()
    three[8, HIP] = 3  # a third camera bore out one of its points: the run stands
    assert not broken_runs(seen, three).any()
    assert not broken_runs(rise, views).any()
    long_wrong = rise.copy()
    long_wrong[:20, HIP] += [0.0, 120.0, 100.0]  # as long as what follows: no telling which is right
    assert not broken_runs(long_wrong, views).any()


def test_a_foot_that_strikes_the_ground_or_starts_off_breaks_no_run():
    """An ankle swung at 250 mm a frame stops dead on the ground, then sets off again at once:
    its speed changes from one step to the next, but no step outruns both of its neighbours."""
    from chromocap.core.relabel import broken_runs

    ankle = JOINT_INDEX["LANK"]
    speed = np.array([250.0] * 6 + [0.0] * 10 + [250.0] * 6)
    track = np.repeat(standing_pose()[None], len(speed) + 1, axis=0)
    track[1:, ankle, 0] += np.cumsum(speed)
    assert not broken_runs(track, np.full(track.shape[:2], 2)).any()


def test_a_wrong_run_from_the_first_frame_is_found_where_it_breaks_off_a_longer_one():
    """A seated knee named on the ball of the shoulder that shares its colour for the take's first 24 frames,
    then found where it is: the knee would have jumped 930 mm in a frame."""
    from chromocap.core.relabel import broken_runs

    knee, shoulder = JOINT_INDEX["LKNE"], JOINT_INDEX["RSHO"]
    rise = np.repeat(standing_pose()[None], 90, axis=0) + (np.arange(90) * 3.0)[:, None, None]
    seen = rise.copy()
    seen[:24, knee] = rise[:24, shoulder]
    views = np.full((90, 12), 2)
    assert np.argwhere(broken_runs(seen, views)).tolist() == [[f, knee] for f in range(24)]


def test_a_broken_run_no_longer_than_its_neighbour_is_found_by_its_segments():
    """A hip given another ball's rays for 15 frames, beside 18 of its own before it is lost again: no run twice
    the other's length, but only the wrong one misses the actor's segment lengths."""
    from chromocap.core.relabel import broken_runs

    walk = np.repeat(standing_pose()[None], 40, axis=0) + (np.arange(40) * 3.0)[:, None, None]
    seen = walk.copy()
    seen[:15, HIP] += [0.0, 250.0, 0.0]  # the pelvis twice as wide
    seen[15:18, HIP] = np.nan
    seen[36:, HIP] = np.nan
    views = np.full((40, 12), 2)
    assert not broken_runs(seen, views).any()
    assert np.argwhere(broken_runs(seen, views, take_lengths(seen))).tolist() == [[f, HIP] for f in range(15)]
    assert not broken_runs(walk, views, take_lengths(walk)).any()


def test_a_run_one_camera_followed_onto_the_twins_balls_shows_in_views_that_disagree():
    """Found on a jog rendered with other camera noise: the wrist held above the hip of its colour passed over
    it in one camera's image, whose following took each onto the other's ball for 14 frames while the one other
    camera that saw them kept them (98.8 % right). Two views of two balls make no point; exchanged in the
    camera that followed wrongly, they agree, and the actor's own lengths tell which of the two did."""
    wrist, hip = JOINT_INDEX["LWRI"], JOINT_INDEX["LHIP"]
    cams = ring_layout(560, aim_height_mm=950)
    take = sitting_still(60)
    take[:, wrist] = take[:, hip] + [60.0, 40.0, 150.0]  # held above the hip
    take[8:10, wrist] = take[8:10, hip] + [0.0, 0.0, 12.0]  # too near the hip to tell them apart
    pixels = labelled_views(cams, take)
    pixels[1, :, [wrist, hip]] = np.nan  # camera 1 sees neither
    pair = {6: (wrist, hip)}

    def runs(views: np.ndarray) -> list:
        points = triangulate(cams, views.reshape(3, -1, 2)).points.reshape(60, 12, 3)
        fresh = np.zeros((60, 12), bool)
        fresh[0] = True
        return disagreeing_runs(cams, views, points, fresh, pair)

    assert runs(pixels) == []
    swapped = pixels.copy()
    swapped[0, 8:30, [wrist, hip]] = pixels[0, 8:30, [hip, wrist]]
    # From where the two balls part to where camera 0's run ends, then back over the frames nothing can tell.
    assert runs(swapped) == [(wrist, hip, 8, 30, 0)]
    swapped = pixels.copy()
    swapped[2, 12:30, [wrist, hip]] = pixels[2, 12:30, [hip, wrist]]
    assert runs(swapped) == [(wrist, hip, 12, 30, 2)]
    # A blob one camera alone sees (the hip hidden from camera 2) is no disagreement.
    alone = pixels.copy()
    alone[2, :, hip] = np.nan
    alone[0, 12:30, [wrist, hip]] = pixels[0, 12:30, [hip, wrist]]
    assert runs(alone) == [(wrist, hip, 12, 30, 0)]
    # Where nothing tells after the camera's run (the other camera blind), it is left to the finders of whole runs.
    blind = pixels.copy()
    blind[2, 30:45, [wrist, hip]] = np.nan
    blind[0, 12:30, [wrist, hip]] = pixels[0, 12:30, [hip, wrist]]
    assert runs(blind) == []
    fresh_there = np.zeros((60, 12), bool)
    fresh_there[[0, 30], wrist] = True  # ... unless the tracker named the colour afresh where it ends
    points = triangulate(cams, blind.reshape(3, -1, 2)).points.reshape(60, 12, 3)
    assert disagreeing_runs(cams, blind, points, fresh_there, pair) == [(wrist, hip, 12, 30, 0)]
    # Where the actor's lengths cannot tell which of the two cameras followed wrongly, neither is swapped.
    untold = pixels.copy()
    untold[0, 12:30, [wrist, hip]] = pixels[0, 12:30, [hip, wrist]]
    untold[:, :, [JOINT_INDEX[j] for j in ("LSHO", "LELB", "LKNE", "RHIP")]] = np.nan
    assert runs(untold) == []


def test_one_camera_right_where_the_others_followed_onto_the_twins_balls_is_left_alone():
    """Found on left/right twins of one colour and on a sit-to-stand: the camera whose views disagree with the
    others' may be the one right. One camera seeing one of the balls names it the twin: that name is exchanged.
    Two cameras followed the balls onto each other and the third kept them: exchanging in the third agrees as
    well, but the lengths say the joints would then be each other, so nothing is exchanged there."""
    wrist, hip = JOINT_INDEX["LWRI"], JOINT_INDEX["LHIP"]
    cams = ring_layout(560, aim_height_mm=950)
    take = sitting_still(60)
    take[:, wrist] = take[:, hip] + [60.0, 40.0, 150.0]
    pixels = labelled_views(cams, take)
    runs = finder_on_views(disagreeing_runs, cams, {6: (wrist, hip)}, 60)
    misnamed = pixels.copy()
    misnamed[2, :, hip] = np.nan
    misnamed[2, 12:30, hip] = pixels[2, 12:30, wrist]  # the wrist named the hip, the hip unseen
    misnamed[2, 12:30, wrist] = np.nan
    assert runs(misnamed) == [(wrist, hip, 12, 30, 2)]
    outvoted = pixels.copy()
    outvoted[[0, 2], 12:30] = outvoted[[0, 2], 12:30][:, :, [hip if j == wrist else wrist if j == hip else j
                                                                for j in range(12)]]
    assert runs(outvoted) == []
    # A camera seeing the hip alone names it right until its following gives that view the wrist's name: what it
    # named before, where the wrist was too near the hip to tell, is no part of the run (found on a sit-to-stand).
    near = take.copy()
    near[20:40, wrist] = near[20:40, hip] + [0.0, 0.0, 12.0]
    renamed = labelled_views(cams, near)
    renamed[0, :, wrist] = np.nan
    renamed[0, 40:60, wrist] = renamed[0, 40:60, hip]
    renamed[0, 40:60, hip] = np.nan
    assert runs(renamed) == []  # nothing confirms camera 0's names where its run would begin


def test_a_stretch_every_camera_followed_onto_the_other_ball_is_found_midway_through_a_run():
    """Found in a sweep of random pairings on a hop: an elbow and the hip of its colour passed, and every camera
    followed each onto the other's ball for 20 frames (96.96 % right, RMS 17 mm); no fresh naming starts the
    stretch, and no one camera's exchange mends it."""
    elbow, hip = JOINT_INDEX["RELB"], JOINT_INDEX["RHIP"]
    points = swinging_walk(90)
    points[30:50, [elbow, hip]] = points[30:50, [hip, elbow]]
    assert passed_stretches(points, {4: (elbow, hip)}) == [(elbow, hip, 30, 50)]
    # The same take named right, and a stretch too short to tell, are left alone.
    assert passed_stretches(swinging_walk(90), {4: (elbow, hip)}) == []
    short = swinging_walk(90)
    short[30:32, [elbow, hip]] = short[30:32, [hip, elbow]]
    assert passed_stretches(short, {4: (elbow, hip)}) == []


def test_a_passed_stretch_takes_in_the_frames_beside_it_that_fit_better_exchanged():
    """Found on a random-rig fall (98.58 % right): a wrist and the knee of its colour followed onto each other's
    balls for 20 frames, the first ten with the wrist unknown and the knee's neighbours unseen. Three segments
    unmeasured there keep those frames under `SUSPECT`, yet exchanged they fit better: they go with the stretch."""
    wrist, knee = JOINT_INDEX["RWRI"], JOINT_INDEX["LKNE"]
    walk = swinging_walk(90)
    points = walk.copy()
    points[30:60, [wrist, knee]] = walk[30:60, [knee, wrist]]
    assert passed_stretches(points, {4: (wrist, knee)}) == [(wrist, knee, 30, 60)]
    points[26:30, knee], points[26:30, wrist] = walk[26:30, wrist], np.nan  # the wrist's ball named as the knee
    points[26:30, [JOINT_INDEX["LHIP"], JOINT_INDEX["LANK"]]] = np.nan
    assert passed_stretches(points, {4: (wrist, knee)}) == [(wrist, knee, 26, 60)]


def test_a_camera_that_followed_the_twins_ball_under_the_one_name_misses_the_others_point():
    """Found on two sit-to-stands of the pairing sweep (95.5 % and 88.3 % right): the tracker named one joint of a
    colour only, and one camera had followed the twin's ball under that name. The seated actor's knee, hidden
    from camera 1, was named there on the wrist's ball, and on the knee's in camera 0: two views of two balls
    that met within 4 pixels, a point the finders of swapped names judged. Against the point the other
    cameras' views make, the odd camera's view misses by tens of pixels; the lengths tell which it is."""
    wrist, knee = JOINT_INDEX["LWRI"], JOINT_INDEX["LKNE"]
    cams = ring_layout(560, aim_height_mm=950)
    take = joints_from_markers(read_csm(csm_sample("sit2stand.csm")))[5:65]  # seated, the hands on the thighs
    pixels = labelled_views(cams, take)
    runs = finder_on_views(odd_camera_runs, cams, {3: (wrist, knee)}, 60)
    knee_alone = pixels.copy()
    knee_alone[:, :, wrist] = np.nan  # the wrist named by no camera
    assert runs(knee_alone) == []
    odd = knee_alone.copy()
    odd[0, :, knee] = pixels[0, :, wrist]  # camera 0 follows the wrist's ball as the knee
    assert runs(odd) == [(wrist, knee, 0, 60, 0)]  # the others' point fits the knee: camera 0's view is the wrist
    outvoted = knee_alone.copy()
    outvoted[[1, 2], :, knee] = pixels[[1, 2], :, wrist]  # two cameras follow the wrist's ball as the knee
    # Camera 0 alone sees the knee, and the others' point fits a body as the wrist: theirs are the wrist's views.
    assert runs(outvoted) == [(wrist, knee, 0, 60, 1), (wrist, knee, 0, 60, 2)]
    # Where the twin is named in some camera, the views of both are there to disagree (`disagreeing_runs`).
    both = odd.copy()
    both[1, :, wrist] = pixels[1, :, wrist]
    assert runs(both) == []
    # A view a few pixels off (a ball half hidden) is no other ball.
    shifted = knee_alone.copy()
    shifted[0, :, knee] += [4.0, 3.0]
    assert runs(shifted) == []


LWRI, LKNE, LELB = JOINT_INDEX["LWRI"], JOINT_INDEX["LKNE"], JOINT_INDEX["LELB"]


def seated_views() -> tuple[list, np.ndarray]:
    """Ring cameras and their views (3, 60, 12, 2) of 60 seated frames of the real sit-to-stand, every joint named."""
    cams = ring_layout(560, aim_height_mm=950)
    return cams, labelled_views(cams, joints_from_markers(read_csm(csm_sample("sit2stand.csm")))[5:65])


def test_where_the_points_lengths_cannot_tell_the_odd_cameras_ray_does():
    """Found on a sit-to-stand of the pairing sweep (98.1 % right): two cameras named the wrist's ball as the hip of
    its colour, the hip's own ball seen by the third alone, and neither the hip's segments nor the wrist's were
    measured anywhere else (the elbow not placed). The odd camera's view is a ray: the knee on it, at the depth
    that fits best, keeps the lengths of the other leg's thigh and shin, the knee where the two cameras put it
    does not."""
    cams, seen = seated_views()
    pixels = seen.copy()
    pixels[:, :, LELB] = np.nan  # the wrist's one neighbour never placed
    pixels[:, :30, LKNE] = np.nan  # the knee seen nowhere before the run
    pixels[:, 30:, LWRI] = np.nan  # ... and in it, the wrist named by no camera
    followed = pixels.copy()
    followed[[1, 2], 30:, LKNE] = seen[[1, 2], 30:, LWRI]  # two cameras name the wrist's ball as the knee
    runs = finder_on_views(odd_camera_runs, cams, {3: (LWRI, LKNE)}, 60, fresh_at=(0, 30))
    assert runs(pixels) == []
    assert runs(followed) == [(LWRI, LKNE, 30, 60, 1), (LWRI, LKNE, 30, 60, 2)]
    # Nothing placed beside the knee either: nothing tells, nothing is renamed.
    bare = followed.copy()
    bare[:, :, [JOINT_INDEX["LHIP"], JOINT_INDEX["LANK"]]] = np.nan
    assert runs(bare) == []


def test_a_twin_named_by_one_camera_alone_is_judged_along_its_ray():
    """Found on a sit-to-stand of the pairing sweep (96.2 % right): two cameras named a seated actor's elbow's ball
    as the hip of its colour, the third the hip's ball as the elbow, and the point the two made fitted either joint.
    Here the wrist and knee of one colour: cameras 1 and 2 name the wrist's ball as the knee, camera 0 the knee's as
    the wrist. As named, the knee where the two cameras put it misses the other leg's thigh and shin; named the other
    way round, the knee on camera 0's ray keeps them: the two are swapped in every camera. Named right, nothing."""
    cams, seen = seated_views()
    right = seen.copy()
    right[:, :, LELB] = np.nan  # the wrist's one neighbour never placed
    right[:, :30, [LWRI, LKNE]] = np.nan  # the colour seen nowhere before the run
    right[[1, 2], 30:, LWRI] = np.nan  # in it, the knee's ball seen by cameras 1 and 2, the wrist's by camera 0
    right[0, 30:, LKNE] = np.nan
    swapped = right.copy()
    swapped[[1, 2], 30:, LKNE] = seen[[1, 2], 30:, LWRI]
    swapped[0, 30:, LWRI] = seen[0, 30:, LKNE]
    runs = finder_on_views(lone_view_runs, cams, {3: (LWRI, LKNE)}, 60, fresh_at=(0, 30))
    assert runs(right) == []
    assert runs(swapped) == [(LWRI, LKNE, 30, 60, slice(None))]



def test_a_run_all_cameras_named_swapped_is_not_swapped_in_one():
    """Found on a drawn rig: a falling actor's wrist and the knee of its colour, each followed onto the other's
    ball by all three cameras. Exchanged in one camera, that camera's views missed the others' and were left
    out: the wrist left unknown fits its segments better than at the knee (0.15 against 1.2), yet the same points
    exchanged in every camera fit better still, and that is for the finders of whole runs."""
    from chromocap.core.relabel import _better_everywhere

    wrist, knee = JOINT_INDEX["LWRI"], JOINT_INDEX["RKNE"]
    walk = swinging_walk(40)
    lengths = take_lengths(walk)
    named = walk.copy()
    named[20:, [wrist, knee]] = walk[20:, [knee, wrist]]
    in_one_camera = walk[20:].copy()
    in_one_camera[:, wrist] = np.nan
    assert run_misfit(in_one_camera, (wrist, knee), lengths) < 0.5 * run_misfit(named[20:], (wrist, knee), lengths)
    assert _better_everywhere(named, in_one_camera, (wrist, knee), 20, 40, lengths)
    # A run one camera alone named swapped: exchanged everywhere, both joints are wrong.
    one_camera_wrong = walk.copy()
    one_camera_wrong[20:, wrist] += [0.0, 60.0, -90.0]
    assert not _better_everywhere(one_camera_wrong, walk[20:], (wrist, knee), 20, 40, lengths)


def test_a_body_named_as_its_mirror_image_is_found_where_every_colour_is_on_twins():
    """Every colour on a joint and its twin on the other side: the body named with every left joint as its right
    twin fits every view and segment, but bends its knees backwards and its elbows forwards, in every recorded
    take, upright or lying; split by a stretch where nothing is seen, each part is judged on its own."""
    from chromocap.core.relabel import MIRROR_PAIRS, chirality, mirrored_body_runs
    from chromocap.core.synth import tip_over

    twins = {c: pair for c, pair in enumerate(MIRROR_PAIRS)}
    for name in ("jog.csm", "sit2stand.csm", "hoponeleg.csm", "skip.csm", "sprint.csm", "walk2falldown.csm"):
        for lying in (False, True):
            motion = read_csm(csm_sample(name))
            points = joints_from_markers(tip_over(motion, 0, 1, 90) if lying else motion)
            assert np.nanmedian(chirality(points)) > 60, name
            mirrored = points.copy()
            for j, k in MIRROR_PAIRS:
                mirrored[:, [j, k]] = points[:, [k, j]]
            assert not mirrored_body_runs(points, twins)
            whole = sorted((j, k, 0, len(points)) for j, k in MIRROR_PAIRS)
            assert sorted(mirrored_body_runs(mirrored, twins)) == whole
            # The thesis' colours (a joint and one on its own side): the mirror image would not fit the colours.
            assert not mirrored_body_runs(mirrored, {0: (JOINT_INDEX["LSHO"], JOINT_INDEX["LHIP"])} | {
                c + 1: pair for c, pair in enumerate(MIRROR_PAIRS[1:])})
    walk = joints_from_markers(read_csm(csm_sample("jog.csm")))
    parts = walk.copy()
    parts[40:45] = np.nan  # the actor out of every view: the tracker names the second part afresh
    for j, k in MIRROR_PAIRS:
        parts[45:, [j, k]] = walk[45:, [k, j]]
    assert sorted(mirrored_body_runs(parts, twins)) == sorted((j, k, 45, len(walk)) for j, k in MIRROR_PAIRS)


def _paired_views_found(cams, pixels: np.ndarray, pair: dict) -> list:
    """twin_paired_views on `pixels` (C, F, 12, 2), their points triangulated."""
    solved = triangulate(cams, pixels.reshape(len(cams), -1, 2))
    frames = pixels.shape[1]
    return twin_paired_views(cams, pixels, solved.points.reshape(frames, 12, 3), solved.errors.reshape(frames, 12),
                             solved.views.reshape(frames, 12, len(cams)), pair)


def test_a_view_of_the_twins_ball_under_a_two_view_joints_name_goes_to_the_twin():
    """Found on lying takes of the random rigs (99.0 % and 99.0 % right): a shoulder one camera alone saw, its twin
    the hip, and a second camera naming the hip's ball as the shoulder. The shoulder's two views make a point off
    them both, the hip keeps one view; that camera's view and the hip's make one point: it is the hip's."""
    shoulder, hip = JOINT_INDEX["LSHO"], JOINT_INDEX["LHIP"]
    cams, pixels = seated_views()
    pair = {1: (shoulder, hip)}
    assert _paired_views_found(cams, pixels, pair) == []  # every ball named right
    named = pixels.copy()
    named[2, 20:40, shoulder] = np.nan  # the shoulder seen by camera 1 alone there ...
    named[[0, 1], 20:40, hip] = np.nan  # ... the hip by camera 2 ...
    named[0, 20:40, shoulder] = pixels[0, 20:40, hip]  # ... and camera 0 names the hip's ball as the shoulder
    assert _paired_views_found(cams, named, pair) == [(shoulder, hip, 20, 40, 0)]
    # Two frames pair no more than any two balls may by chance.
    brief = pixels.copy()
    brief[:, 20:22] = named[:, 20:22]
    assert _paired_views_found(cams, brief, pair) == []
    # Where the hip's view is camera 1's, which named the two the other way round, and camera 0's is the shoulder's,
    # the ball their views share fits the shoulder: camera 1 is the one to swap.
    crossed = pixels.copy()
    crossed[2, 20:40, [shoulder, hip]] = np.nan
    crossed[0, 20:40, hip] = np.nan
    crossed[1, 20:40, shoulder], crossed[1, 20:40, hip] = pixels[1, 20:40, hip], pixels[1, 20:40, shoulder]
    assert _paired_views_found(cams, crossed, pair) == [(shoulder, hip, 20, 40, 1)]


def _crossed_runs_found(cams, pixels: np.ndarray, pair: dict) -> list:
    """crossed_view_runs on `pixels` (C, F, 12, 2), their points triangulated, every ball 5 px in radius."""
    solved = triangulate(cams, pixels.reshape(len(cams), -1, 2))
    frames = pixels.shape[1]
    return crossed_view_runs(pixels, np.full(pixels.shape[:3], 5.0), solved.errors.reshape(frames, 12),
                             solved.views.reshape(frames, 12, len(cams)), pair)


def test_balls_one_camera_alone_named_the_other_way_round_are_swapped_where_their_names_cross():
    """Found at the start of three random-rig takes (99.3 %, 99.0 % and 99.3 % right): a wrist and hip of one colour
    that camera 1 alone saw, named by elimination the other way round, until a second camera saw them; there, in
    camera 1's image, each name jumps onto the other ball, and the frames after are borne out by the others."""
    wrist, hip = JOINT_INDEX["LWRI"], JOINT_INDEX["LHIP"]
    cams, pixels = seated_views()
    pair = {2: (wrist, hip)}
    assert _crossed_runs_found(cams, pixels, pair) == []
    alone = pixels.copy()
    alone[[0, 2], :10, wrist] = alone[[0, 2], :10, hip] = np.nan  # camera 1 alone sees the two in the first frames
    assert _crossed_runs_found(cams, alone, pair) == []  # named right there: nothing crosses
    crossed = alone.copy()
    crossed[1, :10, wrist], crossed[1, :10, hip] = alone[1, :10, hip], alone[1, :10, wrist]
    assert _crossed_runs_found(cams, crossed, pair) == [(wrist, hip, 0, 10, 1)]
    # Longer than `CROSSED_FRAMES` unconfirmed, the run is more than a start named wrong: left alone.
    long = pixels.copy()
    long[[0, 2], :40, wrist] = long[[0, 2], :40, hip] = np.nan
    long[1, :40, wrist], long[1, :40, hip] = pixels[1, :40, hip], pixels[1, :40, wrist]
    assert _crossed_runs_found(cams, long, pair) == []


def test_both_balls_of_a_colour_one_camera_alone_sees_named_the_other_way_round_are_swapped_by_their_rays():
    """Found at the start of a random rig's lying take (98.75 % right): the shoulder and the knee of one colour,
    seen by camera 1 alone for the first frames and named by it the other way round. Nothing places either in 3D,
    but the other cameras place their neighbours: the shoulder's ray as named passes nowhere near the other
    shoulder, the elbow and the hip; named the other way round, each ball's ray passes where its joint's segments
    keep their lengths."""
    shoulder, knee = JOINT_INDEX["LSHO"], JOINT_INDEX["LKNE"]
    cams, pixels = seated_views()
    pair = {2: (shoulder, knee)}
    alone = pixels.copy()
    alone[[0, 2], :15, shoulder] = alone[[0, 2], :15, knee] = np.nan  # camera 1 alone sees the two at first
    runs = finder_on_views(lambda cams, views, points, fresh, pair: lone_pair_runs(cams, views, points, pair),
                           cams, pair, 60)
    assert runs(alone) == []
    swapped = alone.copy()
    swapped[1, :15, shoulder], swapped[1, :15, knee] = alone[1, :15, knee], alone[1, :15, shoulder]
    assert runs(swapped) == [(shoulder, knee, 0, 15, 1)]
    # With no neighbour of either placed while camera 1 alone sees them, nothing tells.
    bare = swapped.copy()
    bare[:, :15, [JOINT_INDEX[n] for n in ("RSHO", "LELB", "LHIP", "LANK")]] = np.nan
    assert runs(bare) == []


def test_one_wildly_wandering_segment_does_not_make_a_swap_look_steadier():
    """An elbow and a hip of one colour named right, their four steady segments spreading 1-5 %, beside a
    hip-to-hip segment that wanders wildly because the other hip sits on some other ball (153 %). Swapped in
    one camera, the four wander (5-35 %) while the hip-to-hip one happens to settle (10 %): the swap is not far
    steadier (with the whole spread of that one segment counted it was: a sprint's elbow, named right, was swapped)."""
    from chromocap.core.relabel import _far_steadier
    from chromocap.core.tracking import _rigidity

    rng = np.random.default_rng(5)
    frames = 80

    def wandering(spreads: list[float], median: float = 400.0) -> np.ndarray:
        return np.array([median * (1 + s * rng.standard_normal(frames)) for s in spreads]).clip(1.0)

    as_named = wandering([1.53, 0.03, 0.014, 0.047, 0.031])
    swapped = wandering([0.1, 0.175, 0.35, 0.075, 0.046])
    assert not _far_steadier(_rigidity(swapped), _rigidity(as_named))
    # A swap that steadies every segment still shows.
    wrong = wandering([0.3, 0.25, 0.4, 0.2, 0.1])
    assert _far_steadier(_rigidity(wandering([0.02, 0.03, 0.014, 0.047, 0.031])), _rigidity(wrong))


def test_a_wrong_pair_of_two_views_gives_way_to_the_third_cameras_blob_on_the_path():
    """Cameras 1 and 3 nearly in line see a wrist; at frames 9 and 10 the tracker paired camera 3's view with
    camera 2's view of the hip ball of its colour 80 mm behind the wrist along camera 3's ray, and left camera 1's
    blob of the wrist unnamed: the wrist's point jumped 80 mm off its path. Camera 1's blob takes camera 2's place."""
    cams = [Camera.looking_at(f"cam{i + 1}", position, [0, 0, 900], 700.0, (640, 480))
            for i, position in enumerate([[3000, 0, 1200], [-500, 3000, 1200], [2800, 900, 1200]])]
    frames = 20
    wrist = np.array([[100.0 + 20 * f, 0.0, 800.0] for f in range(frames)])
    along = wrist - cams[2].position
    hip = wrist + 80.0 * along / np.linalg.norm(along, axis=1, keepdims=True)  # hidden behind it in camera 3
    seen_wrist = np.stack([c.project(wrist) for c in cams])  # (C, F, 2)
    seen_hip = np.stack([c.project(hip) for c in cams])
    pixels = np.full((3, frames, 12, 2), np.nan)
    pixels[0, :, WRIST], pixels[2, :, WRIST] = seen_wrist[0], seen_wrist[2]
    pixels[0, 9:11, WRIST] = np.nan
    pixels[1, 9:11, WRIST] = seen_hip[1, 9:11]
    areas, radii = np.where(np.isfinite(pixels[..., 0]), 40.0, 0.0), np.where(np.isfinite(pixels[..., 0]), 3.5, 0.0)
    none = SpareBlobs(np.zeros(0, int), np.zeros(0, np.uint8), np.empty((0, 2)), np.zeros(0), np.zeros(0))
    spares = [SpareBlobs(np.array([9, 10]), np.full(2, 5, np.uint8), seen_wrist[0, 9:11], np.full(2, 40.0),
                         np.full(2, 3.5)), none, none]
    points = triangulate(cams, pixels.reshape(3, -1, 2)).points.reshape(frames, 12, 3)
    assert np.linalg.norm(points[9:11, WRIST] - wrist[9:11], axis=1).min() > 60  # the wrong pair's point
    colour_joints = {5: (WRIST, HIP)}
    repairs = repaired_pairings(cams, (pixels, areas, radii), spares, colour_joints, points)
    assert sorted((r.frame, r.joint, r.camera, r.dropped, r.held_by) for r in repairs) == [
        (9, WRIST, 0, 1, -1), (10, WRIST, 0, 1, -1)]
    assert np.allclose([r.centre for r in sorted(repairs, key=lambda r: r.frame)], seen_wrist[0, 9:11])
    # Named so by hand, the views stay as they are.
    fixed = np.zeros((3, frames, 12), bool)
    fixed[1, 9:11, WRIST] = True
    assert repaired_pairings(cams, (pixels, areas, radii), spares, colour_joints, points, fixed) == []
    # With the hip where it fits the wrist's path as well, nothing is exchanged.
    pixels[1, 9:11, WRIST] = seen_wrist[1, 9:11]
    points = triangulate(cams, pixels.reshape(3, -1, 2)).points.reshape(frames, 12, 3)
    assert repaired_pairings(cams, (pixels, areas, radii), spares, colour_joints, points) == []


def _unnamed(frames: np.ndarray, centres: np.ndarray, colour: int) -> SpareBlobs:
    """One camera's unnamed blobs of `colour` at `frames`, centred at `centres` (n, 2)."""
    return SpareBlobs(frames, np.full(len(frames), colour, np.uint8), centres, np.full(len(frames), 40.0),
                      np.full(len(frames), 3.5))


def test_a_camera_naming_the_twins_ball_gives_it_back_where_a_third_cameras_blob_pairs_with_the_joints_other_view():
    """Found on random rig 247 (lying; the hip 250-370 mm off for 33 frames, 97.4 % right): camera 1 named the
    shoulder's ball as the hip of its colour, whose own ball it could not see, the hip's other view camera 2's.
    Camera 0's view of the hip stayed unnamed: it pairs with camera 2's, and camera 1's view with the shoulder's two."""
    shoulder, hip = JOINT_INDEX["RSHO"], JOINT_INDEX["RHIP"]
    cams, pixels = seated_views()
    pair, colour = {3: (shoulder, hip)}, 3
    frames = np.arange(10, 40)
    fresh = np.zeros((60, 12), bool)
    fresh[[0, 10, 40]] = True  # the tracker's runs: 0-10, 10-40 and 40-60
    none = _unnamed(np.zeros(0, int), np.empty((0, 2)), colour)
    named = pixels.copy()
    named[1, frames, hip] = pixels[1, frames, shoulder]  # camera 1 names the shoulder's ball as the hip ...
    named[1, frames, shoulder] = np.nan
    named[0, frames, hip] = np.nan  # ... and camera 0's view of the hip is left unnamed
    spares = [_unnamed(frames, pixels[0, frames, hip], colour), none, none]
    assert twin_explained_runs(cams, named, spares, fresh, pair) == [(shoulder, hip, 10, 40, 1)]
    # Without camera 0's blob nothing tells the two pairings apart.
    assert twin_explained_runs(cams, named, [none] * 3, fresh, pair) == []
    # Named right, camera 1's view of the hip misses the shoulder's point, though camera 0's blob pairs with the hip.
    right = pixels.copy()
    right[0, frames, hip] = right[1, frames, shoulder] = np.nan
    assert twin_explained_runs(cams, right, spares, fresh, pair) == []
    # Two frames tell no more than two balls met by chance.
    brief = pixels.copy()
    brief[:, 10:12] = named[:, 10:12]
    assert twin_explained_runs(cams, brief, [_unnamed(frames[:2], pixels[0, 10:12, hip], colour), none, none],
                               fresh, pair) == []
