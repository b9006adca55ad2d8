"""Pieces of the tracker: merged and ambiguous views, the skeleton check, the capture volume."""

from __future__ import annotations

import numpy as np

from chromocap.core.blobs import Blobs
from chromocap.core.camera import ring_layout
from chromocap.core.csm import joints_from_markers, read_csm
from chromocap.core.skeleton import JOINT_INDEX, REACH_MM
from chromocap.core.tracking import (
    AMBIGUITY_PX,
    AMBIGUOUS,
    LONE_SEEN,
    MERGED,
    MIRROR_MARGIN,
    ORDER_WEIGHT,
    LabelTracker,
    _cheapest_choice,
    _choose_namings,
    _fits_skeleton,
    _in_volume,
    _initialise,
    _match_distances,
    _match_predictions,
    _Naming,
    _nearest_first,
    _proportioned_swaps,
    _swap_gain,
    _swaps_one_at_a_time,
    carried_lone_frames,
    fresh_runs,
    human_trunk,
    inverted_runs,
    leading_runs,
    lying_verdict,
    misproportioned_beginnings,
    misproportioned_colours,
    order_misfit,
    out_of_reach,
    renamings,
    run_and_swapped,
    sandwiched_runs,
    segment_rigidity,
    skeleton_misfit,
    steadier_runs,
    swapped_runs,
    twisted_runs,
    upright_margin,
)
from tests.conftest import csm_sample


def blobs_at(points, radii, areas):
    points = np.asarray(points, float)
    n = len(points)
    return Blobs(points, points, np.asarray(areas), np.ones(n, np.uint8), np.zeros((n, 4), np.int32),
                 np.asarray(radii, float))


def predictions(**where):
    out = np.full((12, 2), np.nan)
    for joint, xy in where.items():
        out[JOINT_INDEX[joint]] = xy
    return out


E, K = JOINT_INDEX["LELB"], JOINT_INDEX["LKNE"]


def test_clear_predictions_name_both_blobs():
    blobs = blobs_at([[100, 100], [120, 300]], [5, 5], [80, 80])
    matched, flag = _match_predictions(blobs, np.array([0, 1]), [E, K],
                                       predictions(LELB=[103, 98], LKNE=[118, 305]), 38.0)
    assert matched == {E: 0, K: 1} and flag == 0


def test_nearly_meeting_predictions_name_neither():
    blobs = blobs_at([[100, 100], [104, 100]], [4, 4], [50, 50])
    matched, flag = _match_predictions(blobs, np.array([0, 1]), [E, K],
                                       predictions(LELB=[102, 100], LKNE=[102.5, 100]), 38.0)
    assert matched == {} and flag == AMBIGUOUS


def test_two_balls_merged_into_one_blob_name_neither():
    blobs = blobs_at([[100, 100]], [9], [230])
    matched, flag = _match_predictions(blobs, np.array([0]), [E, K],
                                       predictions(LELB=[95, 100], LKNE=[105, 101]), 38.0)
    assert matched == {} and flag == MERGED


def test_the_usual_match_is_the_cheapest_choice():
    """Two joints each nearest a blob of their own take the quick way; it must agree with trying every choice."""
    rng = np.random.default_rng(7)
    gate = 38.0
    for _ in range(2000):
        count_b = int(rng.integers(2, 5))
        dist = rng.uniform(0, 60, (2, count_b)).round(int(rng.integers(0, 2))).tolist()  # rounded: ties too
        candidates = list(range(10, 10 + count_b))
        matched, flag = _match_distances(dist, candidates, [E, K], [6.0] * count_b, gate)
        cost, best = _cheapest_choice(dist, gate)
        expected = {joint: candidates[k] for joint, k, row in zip((E, K), best, dist, strict=True)
                    if k < count_b and row[k] <= gate}
        if len(expected) == 2 and dist[0][best[1]] + dist[1][best[0]] - cost < AMBIGUITY_PX:
            assert (matched, flag) == ({}, AMBIGUOUS)
        elif len(expected) == 2:
            assert (matched, flag) == (expected, 0)
        else:  # fewer than two within the gate: the merge rule may still flag it, as before
            assert matched == expected or flag != 0


def test_skeleton_misfit_tells_a_swap():
    pose = np.array([
        [0, 170, 1450], [0, 250, 1170], [0, 260, 910], [0, -170, 1450], [0, -250, 1170], [0, -260, 910],
        [0, 125, 950], [0, 125, 520], [0, 125, 100], [0, -125, 950], [0, -125, 520], [0, -125, 100],
    ], float)
    swapped = pose.copy()
    swapped[[E, K]] = swapped[[K, E]]
    assert skeleton_misfit(pose) < 0.5
    assert skeleton_misfit(swapped) > skeleton_misfit(pose) + 1.0


def test_capture_volume():
    cams = ring_layout(560)
    points = np.array([[0, 0, 1000], [0, 0, -500], [5000, 0, 1000], [np.nan, 0, 0]])
    assert _in_volume(cams, points).tolist() == [True, False, False, False]


def standing_pose() -> np.ndarray:
    return np.array([
        [0, 170, 1450], [0, 250, 1170], [0, 260, 910], [0, -170, 1450], [0, -250, 1170], [0, -260, 910],
        [0, 125, 950], [0, 125, 520], [0, 125, 100], [0, -125, 950], [0, -125, 520], [0, -125, 100],
    ], float)


def views_of(cams, points):
    """Per camera: blobs at the projections of `points` (N, 3), and their undistorted centres."""
    blobs, normalized = [], []
    for cam in cams:
        pixels = cam.project(points)
        blobs.append(blobs_at(pixels, np.full(len(points), 5.0), np.full(len(points), 80)))
        normalized.append(cam.undistort_points(pixels))
    return blobs, normalized


def test_initialise_names_a_colour_from_all_views_with_its_mirror():
    cams = ring_layout(560, aim_height_mm=950)
    pose = standing_pose()
    blobs, normalized = views_of(cams, pose[[E, K]])
    options = _initialise(cams, blobs, normalized, [[0, 1]] * 3, [E, K])
    assert len(options) == 2  # the naming and its mirror fit the views equally
    best, mirror = options
    assert all(best.labels[(c, E)] == 0 and best.labels[(c, K)] == 1 for c in range(3))
    assert np.allclose(best.points[E], pose[E], atol=1.0) and np.allclose(best.points[K], pose[K], atol=1.0)
    assert all(mirror.labels[(c, E)] == 1 for c in range(3))


def test_a_lone_ball_is_named_by_its_height_while_the_actor_stands():
    """Found on a jog across the thesis ring, whose long lens never shows the feet: with the ankle out of
    every view, the wrist was as likely to be named LANK as LWRI, and the name stuck for 30 frames."""
    cams = ring_layout(560, aim_height_mm=950)
    pose = standing_pose()
    wrist, ankle = JOINT_INDEX["LWRI"], JOINT_INDEX["LANK"]
    for joints in ([wrist, ankle], [ankle, wrist]):  # whichever order the colour lists them in
        blobs, normalized = views_of(cams, pose[[wrist]])
        best = _initialise(cams, blobs, normalized, [[0]] * 3, joints)[0]
        assert set(best.points) == {wrist} and np.allclose(best.points[wrist], pose[wrist], atol=1.0)
        blobs, normalized = views_of(cams, pose[[ankle]])
        best = _initialise(cams, blobs, normalized, [[0]] * 3, joints)[0]
        assert set(best.points) == {ankle}


def test_initialise_finds_nothing_where_the_views_disagree():
    cams = ring_layout(560, aim_height_mm=950)
    pose = standing_pose()
    blobs, normalized = views_of(cams[:1], pose[[E, K]])
    # The other camera sees two balls of this colour somewhere else entirely.
    other_blobs, other_normalized = views_of(cams[1:2], pose[[E, K]] + [600, -400, 300])
    options = _initialise(cams[:2], blobs + other_blobs, normalized + other_normalized, [[0, 1], [0, 1]], [E, K])
    assert options == []


def test_the_skeleton_overrules_the_upright_rule_for_an_actor_upside_down():
    cams = ring_layout(560, aim_height_mm=950)
    pose = standing_pose()
    pose[:, 2] = 1900 - pose[:, 2]  # a handstand: knees above elbows
    blobs, normalized = views_of(cams, pose[[E, K]])
    options = _initialise(cams, blobs, normalized, [[0, 1]] * 3, [E, K])
    upright_reading = options[0]
    assert np.allclose(upright_reading.points[E], pose[K], atol=1.0)  # the upright rule is fooled
    known = pose.copy()
    known[[E, K]] = np.nan
    (chosen,) = _choose_namings([options], known, [upright_margin([E, K])])
    assert np.allclose(chosen.points[E], pose[E], atol=1.0)


def test_choose_namings_keeps_the_upright_reading_when_the_skeleton_does_not_care():
    pose = standing_pose()
    from chromocap.core.tracking import _Naming

    naming = _Naming({(0, E): 0}, {E: pose[E], K: pose[K]})
    mirror = _Naming({(0, E): 1}, {E: pose[K], K: pose[E]})
    known = np.full((12, 3), np.nan)  # nothing else known: no segment to judge by
    (chosen,) = _choose_namings([[naming, mirror]], known, [upright_margin([E, K])])
    assert chosen is naming


def test_lying_is_told_by_the_spine_or_by_every_joint_near_the_floor():
    pose = standing_pose()
    assert lying_verdict(pose) is False
    turn = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], float)  # 90 degrees about the y axis: on the back
    lying = pose @ turn.T + [0, 0, 150]
    assert lying_verdict(lying) is True
    one_side = lying.copy()
    one_side[[JOINT_INDEX["LSHO"], JOINT_INDEX["RHIP"]]] = np.nan  # a shoulder and a hip are enough
    assert lying_verdict(one_side) is True
    limbs = lying.copy()
    limbs[[JOINT_INDEX[n] for n in ("LSHO", "RSHO")]] = np.nan  # no shoulder: the heights tell
    assert lying_verdict(limbs) is True
    standing_limbs = pose.copy()
    standing_limbs[[JOINT_INDEX[n] for n in ("LSHO", "RSHO")]] = np.nan
    assert lying_verdict(standing_limbs) is None  # a wrist at 910 mm: not lying, but no trunk to be sure of
    assert lying_verdict(np.full((12, 3), np.nan)) is None


def test_a_lying_actors_ball_is_named_first_as_the_joint_last_seen_near_it():
    """Lying, the upright reading of a lone ball (its height nearer an ankle's standing height than a wrist's)
    says nothing; the wrist seen 375 mm away five frames ago is likelier than the ankle seen 717 mm away 21
    frames ago, and its naming comes first. Where neither was seen lately the upright reading stays first."""
    wrist, ankle = JOINT_INDEX["LWRI"], JOINT_INDEX["LANK"]
    ball = np.array([116.0, 346.0, 416.0])
    as_ankle, as_wrist = _Naming({(1, ankle): 0}, {ankle: ball}), _Naming({(1, wrist): 0}, {wrist: ball})
    last = np.full((12, 3), np.nan)
    age = np.full(12, 10**6)
    last[wrist], age[wrist] = [66.3, 78.0, 158.6], 5
    last[ankle], age[ankle] = [67.6, -296.3, 100.9], 21
    assert _nearest_first([as_ankle, as_wrist], last, age)[0] is as_wrist
    assert _nearest_first([as_ankle, as_wrist], np.full((12, 3), np.nan), np.full(12, 10**6))[0] is as_ankle


def lying_pose() -> np.ndarray:
    """The standing pose turned onto its back, 150 mm above the floor."""
    turn = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], float)
    return standing_pose() @ turn.T + [0, 0, 150]


def test_reach_is_the_segments_stretched_in_line():
    wrist, shoulder, ankle = JOINT_INDEX["LWRI"], JOINT_INDEX["RSHO"], JOINT_INDEX["RANK"]
    assert REACH_MM[wrist, shoulder] == 340 + 290 + 260  # across the shoulders, down the arm
    assert REACH_MM[wrist, ankle] == REACH_MM[ankle, wrist] == 260 + 290 + 500 + 250 + 430 + 420
    assert (REACH_MM[JOINT_INDEX["LELB"], JOINT_INDEX["LKNE"]]
            == min(290 + 500 + 430, 290 + 340 + 500 + 250 + 430))


def test_a_lying_wrist_named_at_its_ankle_is_out_of_the_other_shoulders_reach():
    """Lying, with the left side unknown, a green ball at the left ankle fits the segments as well named the
    left wrist (no neighbour of either is known): only the reach from the right shoulder, 1.4 m, tells."""
    pose = lying_pose()
    wrist, ankle = JOINT_INDEX["LWRI"], JOINT_INDEX["LANK"]
    left = [JOINT_INDEX[n] for n in ("LSHO", "LELB", "LWRI", "LHIP", "LKNE", "LANK")]
    known = pose.copy()
    known[left] = np.nan
    as_ankle, as_wrist = known.copy(), known.copy()
    as_ankle[ankle] = pose[ankle]
    as_wrist[wrist] = pose[ankle]
    assert skeleton_misfit(as_wrist) > skeleton_misfit(as_ankle) + MIRROR_MARGIN
    assert out_of_reach(as_wrist[None], (wrist, ankle)).tolist() == [True]
    assert out_of_reach(as_ankle[None], (wrist, ankle)).tolist() == [False]
    assert skeleton_misfit(pose) < 0.5  # lying changes no reach


def test_a_swap_that_puts_joints_out_of_reach_is_not_taken():
    wrist, ankle = JOINT_INDEX["LWRI"], JOINT_INDEX["LANK"]
    take = np.repeat(lying_pose()[None], 20, axis=0)
    always = lambda points, j, k, start, stop: 1.0  # noqa: E731 - every finder's gain says swap
    assert _swaps_one_at_a_time(take, [(wrist, ankle, 0, 20)], always) == []
    wrong = take.copy()
    wrong[:, [wrist, ankle]] = wrong[:, [ankle, wrist]]
    assert _swaps_one_at_a_time(wrong, [(wrist, ankle, 0, 20)], always) == [(wrist, ankle, 0, 20)]


def test_a_swap_that_makes_a_segment_no_body_has_is_not_taken_however_steady():
    """Found on random rig 296 (lying; 97.4 % right): a shoulder and the knee of its colour named right for 13
    frames, the ankle seen in two of them; the shoulder's three segments wandering, named the other way round they
    came out steadier, one of them a shin of 1275 mm in those two frames. A swap that makes a segment 1.8 times a
    typical adult's in a fifth more of the frames that measure it is not taken, though those are two of thirteen."""
    shoulder, knee, ankle = JOINT_INDEX["RSHO"], JOINT_INDEX["RKNE"], JOINT_INDEX["RANK"]
    take = np.repeat(lying_pose()[None], 13, axis=0)
    take[:, shoulder] += np.random.default_rng(3).normal(0.0, 20.0, (13, 3))  # its segments wander ...
    take[np.r_[0:5, 7:13], ankle] = np.nan  # ... and the ankle is seen in two frames
    assert np.linalg.norm(take[5:7, shoulder] - take[5:7, ankle], axis=1).min() > 1.8 * 420
    run, swapped = run_and_swapped(take, shoulder, knee, 0, 13)
    keep, swap = segment_rigidity(run, (shoulder, knee)), segment_rigidity(swapped, (shoulder, knee))
    assert swap < 0.5 * keep and keep - swap > 0.1  # far steadier swapped ...
    assert _swap_gain(take, shoulder, knee, 0, 13) is None  # ... yet no body's


def seated_pose() -> np.ndarray:
    """Seated, forearms on the lap: the hips below the knees."""
    return np.array([
        [0, 170, 1000], [150, 250, 750], [320, 200, 600], [0, -170, 1000], [150, -250, 750], [320, -200, 600],
        [0, 125, 450], [430, 125, 500], [450, 125, 100], [0, -125, 450], [430, -125, 500], [450, -125, 100],
    ], float)


def test_joints_keep_their_standing_order_seated_too():
    assert order_misfit(standing_pose()) == 0 and order_misfit(seated_pose()) == 0
    swapped = seated_pose()
    swapped[[E, K]] = swapped[[K, E]]  # the elbow at knee height, the knee at the elbow's
    assert order_misfit(swapped) >= ORDER_WEIGHT


def test_an_elbow_under_its_knee_is_named_the_other_way_where_the_actor_does_not_lie():
    """A seated colour's two balls with no known neighbour fit the segments either way: the upright reading,
    first, named the lower one the elbow (a lap is at a standing knee's height); the order of heights tells."""
    pose = seated_pose()
    known = pose.copy()
    known[[JOINT_INDEX[n] for n in ("LSHO", "LELB", "LWRI", "LHIP", "LKNE", "LANK")]] = np.nan
    upright_reading = _Naming({}, {K: pose[E], E: pose[K]})
    right = _Naming({}, {E: pose[E], K: pose[K]})
    (chosen,) = _choose_namings([[upright_reading, right]], known, [0.1], upright=True)
    assert chosen is right
    (chosen,) = _choose_namings([[upright_reading, right]], known, [0.1], upright=False)
    assert chosen is upright_reading  # lying, the order says nothing


def test_fits_skeleton():
    pose = standing_pose()
    assert all(_fits_skeleton(pose, j) for j in range(12))
    far = pose.copy()
    far[K] = [900, 125, 80]  # a chance meeting of rays near the floor, a metre from the hip
    assert not _fits_skeleton(far, K) and _fits_skeleton(far, E)
    lonely = np.full((12, 3), np.nan)
    lonely[K] = far[K]
    assert _fits_skeleton(lonely, K)  # no neighbour known: nothing to refuse it by


def swinging_walk(frames: int, swing: float = 0.6) -> np.ndarray:
    """(F, 12, 3) arms and legs swinging in opposition, as in walking (up to `swing` radians either way)."""
    pose = standing_pose()
    out = np.repeat(pose[None], frames, axis=0)
    for f in range(frames):
        a = swing * np.sin(2 * np.pi * f / 30)
        for shoulder, elbow, wrist, hip, knee, ankle, sign in ((0, 1, 2, 6, 7, 8, 1), (3, 4, 5, 9, 10, 11, -1)):
            c, s = np.cos(sign * a), np.sin(sign * a)
            turn = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
            out[f, elbow] = out[f, shoulder] + turn @ (pose[elbow] - pose[shoulder])
            out[f, wrist] = out[f, elbow] + turn @ (pose[wrist] - pose[elbow])
            out[f, knee] = out[f, hip] + turn.T @ (pose[knee] - pose[hip])
            out[f, ankle] = out[f, knee] + turn.T @ (pose[ankle] - pose[knee])
        out[f, :, 0] += 40 * f
    return out


def test_swapped_runs_finds_a_run_followed_under_swapped_names():
    walk = swinging_walk(60)
    seen = walk.copy()
    seen[10:30, [E, K]] = seen[10:30, [K, E]]
    fresh = np.zeros((60, 12), bool)
    fresh[10, E] = fresh[30, K] = True
    assert swapped_runs(seen, fresh, {2: (E, K)}) == [(E, K, 10, 30)]
    assert swapped_runs(walk, fresh, {2: (E, K)}) == []


def test_a_gentle_walk_followed_with_an_elbow_and_hip_swapped_is_swapped_back(rng):
    """Found in a held-out pairing sweep (a walk, then a fall; 87.83 % right): an elbow and the hip of its colour,
    both about 400 mm from the shoulder, were named the other way round from the start. The arms swung little, so
    the swapped segments wandered only 0.09 more (summed relative spread) than the right ones."""
    elbow, hip = JOINT_INDEX["RELB"], JOINT_INDEX["RHIP"]
    walk = swinging_walk(60, swing=0.2) + rng.normal(0.0, 2.0, (60, 12, 3))
    misnamed = walk.copy()
    misnamed[:, [elbow, hip]] = misnamed[:, [hip, elbow]]
    fresh = np.zeros((60, 12), bool)
    fresh[0, [elbow, hip]] = True
    gain = segment_rigidity(misnamed, (elbow, hip)) - segment_rigidity(walk, (elbow, hip))
    assert 0.05 < gain < 0.1
    assert swapped_runs(misnamed, fresh, {2: (elbow, hip)}) == [(elbow, hip, 0, 60)]
    assert swapped_runs(walk, fresh, {2: (elbow, hip)}) == []


def test_a_run_is_not_swapped_just_because_the_other_joint_is_hidden():
    """Found on a jog across the thesis ring: near a camera the hip went unseen with its knee and its
    twin, while the same-coloured shoulder was followed; swapping shoulder onto hip left fewer segments
    to measure, which looked steadier, and named the shoulder LHIP for nine frames."""
    shoulder, hip = JOINT_INDEX["LSHO"], JOINT_INDEX["LHIP"]
    walk = swinging_walk(40)
    seen = walk.copy()
    seen[:, [hip, JOINT_INDEX["LKNE"], JOINT_INDEX["RHIP"]]] = np.nan  # out of every view but one
    seen[:, JOINT_INDEX["LELB"]] += np.random.default_rng(3).normal(0, 60, (40, 3))  # a shaky elbow
    fresh = np.zeros((40, 12), bool)
    fresh[0, shoulder] = True
    assert swapped_runs(seen, fresh, {1: (shoulder, hip)}) == []


def test_a_run_whose_twin_is_mostly_hidden_is_judged_on_the_frames_that_see_both():
    """Found in a held-out pairing sweep (a jog, 95.27 % right): a wrist, followed as the hip beside it from the
    first frames, the hip ball then named the wrist but hidden from two cameras for most of the run (both seen in
    7 of its 29 frames): too few to measure the segments over the whole run, too many for a lone ball. Over the
    frames that see both, the swap shows as plainly as over a whole run (0.55 against 0.09)."""
    wrist, hip = JOINT_INDEX["LWRI"], JOINT_INDEX["LHIP"]
    walk = swinging_walk(30)
    misnamed = walk.copy()
    misnamed[:, [wrist, hip]] = misnamed[:, [hip, wrist]]
    hidden = np.ones(30, bool)
    hidden[::4] = False  # both seen in 8 frames of 30
    misnamed[hidden, wrist] = np.nan
    right = walk.copy()
    right[hidden, hip] = np.nan
    fresh = np.zeros((30, 12), bool)
    fresh[0, [wrist, hip]] = True
    pair = {4: (wrist, hip)}
    assert swapped_runs(misnamed, fresh, pair) == [(wrist, hip, 0, 30)]
    assert swapped_runs(right, fresh, pair) == []
    # Both seen in 5 frames of 20: too few to judge by, too many for a lone ball.
    assert swapped_runs(misnamed[:20], fresh[:20], pair) == []


def test_a_seated_elbow_followed_as_the_hip_beside_it_shows_in_its_forearm(rng):
    """Found in the pairing sweep's sit-to-stands (95.47 % right): an elbow and the hip of its colour, side by side
    while the actor sits, named the other way round for 34 frames. The hip ball slides over the pelvis as the thigh
    bends, so the thigh wanders about as much either way round and the summed spreads tell little; the forearm,
    named from the hip ball, wanders 13 % as named and holds still swapped."""
    elbow, hip, knee = JOINT_INDEX["RELB"], JOINT_INDEX["RHIP"], JOINT_INDEX["RKNE"]
    right = swinging_walk(40, swing=0.3) + rng.normal(0.0, 2.0, (40, 12, 3))
    thigh = right[:, knee] - right[:, hip]
    slide = 70.0 * np.sin(2 * np.pi * np.arange(40) / 20)
    right[:, hip] += slide[:, None] * thigh / np.linalg.norm(thigh, axis=1, keepdims=True)
    misnamed = right.copy()
    misnamed[:, [elbow, hip]] = misnamed[:, [hip, elbow]]
    fresh = np.zeros((40, 12), bool)
    fresh[0, [elbow, hip]] = True
    pair = {2: (elbow, hip)}
    assert abs(segment_rigidity(misnamed, (elbow, hip)) - segment_rigidity(right, (elbow, hip))) < 0.05
    assert swapped_runs(misnamed, fresh, pair) == []
    assert steadier_runs(misnamed, fresh, pair) == [(elbow, hip, 0, 40)]
    assert steadier_runs(right, fresh, pair) == []


def test_a_run_that_a_segment_would_unsettle_swapped_keeps_its_names():
    """However much steadier one segment comes swapped, a run keeps its names where another would wander well
    beyond its natural spread so: something else is named wrongly there (the sweep's sit-to-stand whose elbow
    would have been swapped with the knee of its colour, the wrist beside it being named as a hip). Nor is a run
    swapped for a segment that wanders hardly more than it may."""
    elbow, hip, wrist, knee = (JOINT_INDEX[n] for n in ("RELB", "RHIP", "RWRI", "RKNE"))

    def take(reach_mm: float) -> np.ndarray:
        """Only these four known: the wrist, hip and knee still, the elbow ball swinging `reach_mm` past the knee,
        so that the forearm as named wanders and the thigh swapped, named from the elbow ball, wanders too."""
        out = np.full((40, 12, 3), np.nan)
        out[:, wrist] = 0.0
        out[:, hip] = (250.0, 0.0, 0.0)
        out[:, knee] = (250.0, -400.0, 0.0)
        swing = reach_mm * np.sin(2 * np.pi * np.arange(40) / 20)
        out[:, elbow] = out[:, knee] + np.stack([np.zeros(40), swing, np.full(40, 300.0)], axis=1)
        return out

    fresh = np.zeros((40, 12), bool)
    fresh[0, [elbow, hip]] = True
    pair = {2: (elbow, hip)}
    assert steadier_runs(take(300.0), fresh, pair) == [(elbow, hip, 0, 40)]  # the thigh within its natural spread
    assert steadier_runs(take(50.0), fresh, pair) == []  # the forearm as named 4.5 %, hardly beyond its 4 %
    assert steadier_runs(take(500.0), fresh, pair) == []  # the thigh 21 % swapped, beyond its 15 %


def test_a_run_swapped_while_its_neighbour_was_named_wrongly_is_swapped_back_once_it_is_mended():
    """Found in a held-out pairing sweep (a sit-to-stand, 94.37 % right): a seated wrist and the hip of its colour,
    swapped as the trunk asked, were swapped back for steadiness while the other hip was still named as the
    elbow beside it, and judged against that; once that hip was mended they were due again. Here run A is due
    while it and run B are named alike, B while B is as given: A is taken first, then B, then A once more."""
    take = np.zeros((4, 12, 3))
    take[:, [0, 2], 0] = 1.0  # joint 0 right of joint 1, joint 2 right of joint 3: both runs as given
    run_a, run_b = (0, 1, 0, 4), (2, 3, 0, 4)

    def gain(points: np.ndarray, j: int, k: int, start: int, stop: int) -> float | None:
        a_as_given, b_as_given = points[0, 0, 0] > points[0, 1, 0], points[0, 2, 0] > points[0, 3, 0]
        if (j, k) == (0, 1):
            return 1.0 if a_as_given == b_as_given else None
        return 0.5 if b_as_given else None

    assert _swaps_one_at_a_time(take, [run_a, run_b], gain) == [run_a, run_b, run_a]


def assert_named_again_when_misnamed(take: np.ndarray, seen: int, hidden: int) -> None:
    """Over a take (F, 12, 3) in which `hidden` is never seen, the run that names `seen`'s ball `hidden` (and
    leaves `seen` unknown) is swapped back, and the take named right is left alone."""
    unseen = take.copy()
    unseen[:, hidden] = np.nan
    misnamed = unseen.copy()
    misnamed[:, hidden], misnamed[:, seen] = unseen[:, seen], np.nan
    fresh = np.zeros(take.shape[:2], bool)
    fresh[0, hidden] = True
    pair = {4: (seen, hidden)}
    assert swapped_runs(misnamed, fresh, pair) == [(seen, hidden, 0, len(take))]
    assert swapped_runs(unseen, fresh, pair) == []


def test_a_lone_ball_named_as_the_hidden_joint_of_its_colour_is_named_again_by_its_segments():
    """Found in the pairing sweep on a sit-to-stand: the hip hidden while seated, the elbow of its colour beside
    it was named the hip; with one joint unseen the segments' steadiness tells nothing, their lengths do."""
    assert_named_again_when_misnamed(swinging_walk(40), JOINT_INDEX["RELB"], JOINT_INDEX["RHIP"])


def test_a_wrist_in_front_of_its_hidden_hip_named_as_the_hip_is_named_again():
    """A seated actor's wrist rests 200 mm in front of the hip of its colour, which no camera sees: named the
    hip, its segments miss a human's by 0.056 (mean squared log ratio), named the wrist by 0.0005."""
    wrist, hip = JOINT_INDEX["LWRI"], JOINT_INDEX["LHIP"]
    pose = standing_pose()
    pose[wrist] = pose[hip] + [200.0, 20.0, 80.0]
    assert_named_again_when_misnamed(np.repeat(pose[None], 30, axis=0), wrist, hip)


def test_a_lone_ball_with_no_segment_under_its_name_is_named_by_the_actors_own_lengths():
    """Found in the pairing sweep on a sit-to-stand: a seated actor's shoulder ball was named the hip of its
    colour for the first 17 frames, no neighbour of the hip seen. Named the hip it has no segment to judge it
    by; named the shoulder, its upper arm has the actor's own length (here 1.4 times a typical adult's), as
    measured over the rest of the take."""
    shoulder, hip = JOINT_INDEX["LSHO"], JOINT_INDEX["RHIP"]
    elbow = JOINT_INDEX["LELB"]
    take = swinging_walk(40)
    take[:, [elbow, JOINT_INDEX["LWRI"]]] += 0.4 * (take[:, [elbow]] - take[:, [shoulder]])  # a long upper arm
    take[:15, [JOINT_INDEX["LHIP"], JOINT_INDEX["RKNE"], JOINT_INDEX["RSHO"]]] = np.nan  # the hip's neighbours
    right = take.copy()
    right[:15, hip] = np.nan  # hidden while seated
    misnamed = right.copy()
    misnamed[:15, hip], misnamed[:15, shoulder] = right[:15, shoulder], np.nan
    fresh = np.zeros((40, 12), bool)
    fresh[0, hip] = fresh[15, shoulder] = True
    pair = {4: (shoulder, hip)}
    assert swapped_runs(misnamed, fresh, pair) == [(shoulder, hip, 0, 15)]
    assert swapped_runs(right, fresh, pair) == []
    # Where the ball is no shoulder either (its upper arm half again as long), nothing says which it is.
    stretched = misnamed.copy()
    stretched[:15, hip] = take[:15, elbow] + 1.5 * (take[:15, shoulder] - take[:15, elbow])
    assert swapped_runs(stretched, fresh, pair) == []


def test_a_lone_ball_last_seen_well_before_its_run_ends_is_judged_over_the_frames_it_was_seen():
    """Found on a random rig (seed 105): a lying actor's hip ball, named the shoulder of its colour from the
    take's first frame, was last seen 12 frames before the colour was named afresh, neither joint seen between.
    Over the whole run the ball is seen in under `LONE_SEEN` of the frames; over the frames from its first
    sighting to its last, always: named the hip, its segments have the actor's own lengths."""
    shoulder, hip = JOINT_INDEX["LSHO"], JOINT_INDEX["LHIP"]
    take = swinging_walk(40)
    take[:16, [JOINT_INDEX["LELB"], JOINT_INDEX["RSHO"]]] = np.nan  # the shoulder's neighbours unseen
    right = take.copy()
    right[:16, shoulder] = np.nan  # hidden
    right[11:16, hip] = np.nan  # and then the hip too, until both are named afresh at frame 16
    misnamed = right.copy()
    misnamed[:16, shoulder], misnamed[:16, hip] = right[:16, hip], np.nan
    fresh = np.zeros((40, 12), bool)
    fresh[0, shoulder] = fresh[16, hip] = fresh[16, shoulder] = True
    pair = {1: (shoulder, hip)}
    assert np.isfinite(misnamed[:16, shoulder, 0]).mean() < LONE_SEEN
    assert swapped_runs(misnamed, fresh, pair) == [(shoulder, hip, 0, 16)]
    assert swapped_runs(right, fresh, pair) == []


def wrist_followed_as_its_hip(offset_mm: list[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A walk whose first 20 frames hold the wrist `offset_mm` from the hip, the hip and the elbow unseen, the
    wrist's ball named the hip there: (named right, named wrongly, fresh)."""
    wrist, hip = JOINT_INDEX["LWRI"], JOINT_INDEX["LHIP"]
    take = swinging_walk(40)
    take[:20, wrist] = take[:20, hip] + offset_mm
    take[:20, JOINT_INDEX["LELB"]] = np.nan
    right = take.copy()
    right[:20, hip] = np.nan
    misnamed = right.copy()
    misnamed[:20, hip], misnamed[:20, wrist] = right[:20, wrist], np.nan
    fresh = np.zeros((40, 12), bool)
    fresh[0, hip] = fresh[20, wrist] = True
    return right, misnamed, fresh


def test_a_lone_ball_whose_segments_all_refuse_its_name_is_named_as_the_other_joint():
    """Found in the pairing sweep on a sit-to-stand: seated, a wrist was followed as the hip of its colour for
    51 frames, the hip and the elbow unseen. Named the wrist it has no segment to judge it by; named the hip,
    each of its three segments misses the actor's own length, as measured over the rest of the take."""
    wrist, hip = JOINT_INDEX["LWRI"], JOINT_INDEX["LHIP"]
    pair = {4: (wrist, hip)}
    right, misnamed, fresh = wrist_followed_as_its_hip([300.0, 300.0, 0.0])  # each segment 25-150 % off
    assert swapped_runs(misnamed, fresh, pair) == [(wrist, hip, 0, 20)]
    assert swapped_runs(right, fresh, pair) == []
    # One segment of the hip's that fits (the thigh, 7 % off) is enough to keep the name.
    _, misnamed, fresh = wrist_followed_as_its_hip([0.0, 250.0, 0.0])
    assert swapped_runs(misnamed, fresh, pair) == []


def test_a_run_named_upside_down_shows_once_the_actor_stands():
    """Found in a sweep of random pairings on a sit-to-stand: seated, an elbow and the ankle sharing its colour
    were named the other way round from the first frame and followed so for the whole take; standing, the elbow
    was then on the floor and the ankle at elbow height."""
    elbow, ankle = JOINT_INDEX["LELB"], JOINT_INDEX["LANK"]
    walk = swinging_walk(40)
    misnamed = walk.copy()
    misnamed[:, [elbow, ankle]] = walk[:, [ankle, elbow]]
    fresh = np.zeros((40, 12), bool)
    fresh[0, elbow] = True
    pairs = {3: (elbow, ankle), 1: (JOINT_INDEX["RSHO"], JOINT_INDEX["RHIP"])}
    assert inverted_runs(misnamed, fresh, pairs) == [(elbow, ankle, 0, 40)]
    assert inverted_runs(walk, fresh, pairs) == []
    # Upside down (every ordered pair turned round), or seated (too little height to tell), nothing is swapped.
    upside_down = walk.copy()
    upside_down[..., 2] = 1600.0 - walk[..., 2]
    assert inverted_runs(upside_down, fresh, pairs) == []
    # But every pair named upside down, the body a typical adult's only turned round, is named again.
    shoulder, hip = pairs[1]
    all_misnamed = misnamed.copy()
    all_misnamed[:, [shoulder, hip]] = walk[:, [hip, shoulder]]
    assert inverted_runs(all_misnamed, fresh, pairs) == [(elbow, ankle, 0, 40), (shoulder, hip, 0, 40)]
    seated = misnamed.copy()
    seated[..., 2] *= 0.8
    assert inverted_runs(seated, fresh, pairs) == []
    # Nor a raised arm's wrist above its shoulder: an arm's joints (or a leg's) may turn their order round.
    wrist, shoulder = JOINT_INDEX["LWRI"], JOINT_INDEX["LSHO"]
    raised = walk.copy()
    raised[:, wrist, 2] = walk[:, shoulder, 2] + 300.0
    assert inverted_runs(raised, fresh, {2: (shoulder, wrist)}) == []


def test_a_lone_ball_of_an_actor_unlike_a_typical_adult_is_named_again_by_its_segments():
    """Found in a sweep of random pairings on a sit-to-stand: a shoulder ball followed as the hip of its colour
    for the whole take, the hip never seen; this actor's upper arm is 1.6 times a typical adult's, so that named
    the shoulder its segments still miss a human's by 0.075, though named the hip they miss by 0.42."""
    shoulder, hip = JOINT_INDEX["LSHO"], JOINT_INDEX["RHIP"]
    take = swinging_walk(40)
    take[:, [JOINT_INDEX["LELB"], JOINT_INDEX["LWRI"]]] += 0.6 * (take[:, [JOINT_INDEX["LELB"]]] - take[:, [shoulder]])
    assert_named_again_when_misnamed(take, shoulder, hip)


def test_a_lone_ball_that_fits_the_actors_own_lengths_only_as_the_other_joint_is_named_so():
    """Found in the pairing sweep's sit-to-stands (93.1 % right): a seated actor's elbow ball followed as the hip
    beside it for 47 frames, the hip hidden. This actor's shoulder lies as far from the elbow as from the hip, so
    only the thigh tells: named the hip, the ball misses the actor's own lengths by 0.037 (mean squared log
    ratio), far short of `LONE_OWN_GAIN`; named the elbow, by next to nothing. A ball that fits only a little better the
    other way round, or to no more than a poor fit, keeps its name."""
    shoulder, elbow, wrist, hip, knee = (JOINT_INDEX[n] for n in ("RSHO", "RELB", "RWRI", "RHIP", "RKNE"))
    down, across = np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0])

    def take(forearm_mm: float, knee_mm: float = 398.0) -> tuple[np.ndarray, np.ndarray]:
        """(misnamed, right): the ball beside the hip named the hip, or the elbow, over frames 0-14, the hip
        hidden; over frames 15-29 all five known with the actor's own lengths (upper arm 403 mm, forearm 242,
        trunk side 410, thigh 523). Over the first frames the ball is 403 mm below the shoulder, `forearm_mm`
        from the wrist and `knee_mm` from the knee."""
        out = np.full((30, 12, 3), np.nan)
        out[:, shoulder] = (0.0, 0.0, 1400.0)
        out[15:, elbow] = out[15:, shoulder] + 403.0 * down
        out[15:, wrist] = out[15:, elbow] + 242.0 * across
        out[15:, hip] = out[15:, shoulder] + 410.0 * np.array([0.0, 0.3, -1.0]) / np.hypot(0.3, 1.0)
        out[15:, knee] = out[15:, hip] + 523.0 * down
        ball = out[0, shoulder] + 403.0 * down
        out[:15, wrist] = ball + forearm_mm * across
        out[:15, knee] = ball + knee_mm * np.array([0.0, 1.0, 0.0])
        right = out.copy()
        right[:15, elbow] = ball
        misnamed = out.copy()
        misnamed[:15, hip] = ball
        return misnamed, right

    fresh = np.zeros((30, 12), bool)
    fresh[[0, 15], elbow] = fresh[[0, 15], hip] = True
    pair = {4: (elbow, hip)}
    misnamed, right = take(244.0)
    assert swapped_runs(misnamed, fresh, pair) == [(elbow, hip, 0, 15)]
    assert swapped_runs(right, fresh, pair) == []
    # Named the elbow, its forearm 14 % long: a fit within LONE_OWN_FIT, but only 4.3 times nearer than as the hip.
    misnamed, _ = take(276.0)
    assert swapped_runs(misnamed, fresh, pair) == []
    # Its forearm 20 % long, the knee 349 mm away: 5 times nearer, but not within LONE_OWN_FIT of the actor.
    misnamed, _ = take(290.0, 349.0)
    assert swapped_runs(misnamed, fresh, pair) == []


def test_a_lone_ball_a_typical_adult_would_name_otherwise_keeps_the_name_the_actors_own_lengths_give_it():
    """Found in the pairing sweep's sit-to-stands (94.0 % right): a seated actor's hip ball, the elbow of its colour
    hidden, 352 mm from the shoulder (a typical adult's trunk side is 500) and 343 mm from the wrist. A typical
    adult's proportions would take it for the elbow (gain 0.066); the actor's own forearm, 242 mm over the rest of
    the take, says it is not one (0.015 named the hip against 0.067 named the elbow)."""
    shoulder, elbow, wrist, hip = (JOINT_INDEX[n] for n in ("RSHO", "RELB", "RWRI", "RHIP"))
    down, across = np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0])
    forward = np.array([0.0, 0.6, -0.8])

    def take(forearm_mm: float) -> np.ndarray:
        """The hip ball named right over frames 0-14, the elbow hidden, `forearm_mm` from the wrist; over 15-29,
        standing, the four joints at the actor's own lengths (upper arm 408, forearm 242, trunk side 400)."""
        out = np.full((30, 12, 3), np.nan)
        out[:, shoulder] = (0.0, 0.0, 1400.0)
        out[15:, elbow] = out[15:, shoulder] + 408.0 * down
        out[15:, wrist] = out[15:, elbow] + forearm_mm * across
        out[15:, hip] = out[15:, shoulder] + 400.0 * down + 30.0 * across
        out[:15, hip] = out[0, shoulder] + 352.0 * forward
        out[:15, wrist] = out[0, hip] + 343.0 * across
        return out

    fresh = np.zeros((30, 12), bool)
    fresh[[0, 15], elbow] = fresh[[0, 15], hip] = True
    pair = {0: (elbow, hip)}
    assert swapped_runs(take(242.0), fresh, pair) == []
    # An actor whose own forearm is as long as the ball's distance from the wrist: a typical adult's proportions tell.
    assert swapped_runs(take(343.0), fresh, pair) == [(elbow, hip, 0, 15)]


def test_a_run_the_heights_vouch_for_is_not_swapped_for_steadiness():
    """Found in a sweep of random pairings on a hop: a shoulder ball wobbling on its sleeve, and the ankle
    of its colour, whose knee went unseen, looked far steadier swapped, and the whole take was named with
    the ankle at shoulder height (80.7 % right, RMS 646 mm). Upright, the heights say which is which."""
    shoulder, ankle = JOINT_INDEX["LSHO"], JOINT_INDEX["RANK"]
    take = swinging_walk(40)
    take[:, shoulder] += np.random.default_rng(1).normal(0, 40, (40, 3))
    take[:, JOINT_INDEX["RKNE"]] = np.nan
    fresh = np.zeros((40, 12), bool)
    fresh[0, :] = True
    assert swapped_runs(take, fresh, {4: (shoulder, ankle)}) == []
    seated = take.copy()  # too little height to tell: the swap is far steadier, as before ...
    seated[..., 2] *= 0.8
    run, swapped = run_and_swapped(seated, shoulder, ankle, 0, 40)
    assert segment_rigidity(swapped, (shoulder, ankle)) < 0.5 * segment_rigidity(run, (shoulder, ankle))
    # ... but no body has a shoulder at its ankle, a metre from the other shoulder.
    assert swapped_runs(seated, fresh, {4: (shoulder, ankle)}) == []


def test_a_ball_only_one_camera_sees_keeps_its_name_there():
    """A wrist that the other cameras lose (the actor near one camera) is followed in that camera's image."""
    from chromocap.core.tracking import track_labels

    cams = ring_layout(560, aim_height_mm=950)
    pose = standing_pose()
    wrist = JOINT_INDEX["LWRI"]
    frames = []
    for f in range(12):
        moved = pose + [0.0, 0.0, 4.0 * f]  # rising slowly
        per_camera = []
        for c, cam in enumerate(cams):
            shown = [wrist] if (c == 0 or f < 4) else []  # after frame 3 only camera 0 sees it
            pixels = cam.project(moved[shown]) if shown else np.empty((0, 2))
            per_camera.append(blobs_at(pixels, np.full(len(shown), 5.0), np.full(len(shown), 80)))
        frames.append(per_camera)
    tracked = track_labels(cams, frames, {1: (wrist, JOINT_INDEX["LANK"])})
    assert (tracked.assignment[:4, :, wrist] == 0).all()
    assert (tracked.assignment[4:, 0, wrist] == 0).all()  # still named in camera 0 alone
    assert (tracked.assignment[:, :, JOINT_INDEX["LANK"]] == -1).all()


def test_a_tracker_fed_a_few_frames_at_a_time_labels_as_one_fed_all(rng):
    """Processing feeds the tracker frames as the videos decode; the labels must not depend on how."""
    from chromocap.core.tracking import LabelTracker, track_labels

    cams = ring_layout(560, aim_height_mm=950)
    pose = standing_pose()
    colour_joints = {1 + k: (k, k + 6) for k in range(6)}
    frames = []
    for f in range(40):
        moved = pose + [8.0 * f, 3.0 * f, 20 * np.sin(f / 5)]
        per_camera = []
        for cam in cams:
            shown = [j for j in range(12) if not (f % 9 == 0 and j == f % 12)]  # now and then one ball hidden
            pixels = cam.project(moved[shown]) + rng.normal(0, 0.3, (len(shown), 2))
            per_camera.append(Blobs(pixels, pixels, np.full(len(shown), 80), np.array([1 + j % 6 for j in shown],
                                    np.uint8), np.zeros((len(shown), 4), np.int32), np.full(len(shown), 5.0)))
        frames.append(per_camera if f != 17 else [per_camera[0], None, per_camera[2]])
    whole = track_labels(cams, frames, colour_joints)
    tracker = LabelTracker(cams, colour_joints, len(frames))
    for start, stop in ((0, 1), (1, 7), (7, 8), (8, 33), (33, 40)):
        tracker.add(frames[start:stop])
    parts = tracker.result()
    assert np.array_equal(whole.assignment, parts.assignment)
    assert np.array_equal(whole.flags, parts.flags) and np.array_equal(whole.fresh, parts.fresh)
    assert (whole.assignment >= 0).mean() > 0.9


def test_a_pair_whose_standing_heights_lie_close_needs_less_to_overrule_height():
    wrist, hip, shoulder = JOINT_INDEX["RWRI"], JOINT_INDEX["RHIP"], JOINT_INDEX["RSHO"]
    assert upright_margin([shoulder, hip]) == MIRROR_MARGIN  # a shoulder stands 500 mm over the hip
    assert upright_margin([E, K]) == MIRROR_MARGIN
    assert upright_margin([wrist, hip]) < 0.25 * MIRROR_MARGIN  # a hanging wrist is 100 mm below it


def test_a_wrist_followed_onto_the_hip_of_its_colour_trades_balls_with_it():
    """A sprinter's wrist swings past the hip of its colour and is followed onto the hip's ball; the hip, lost,
    is then found where the wrist is, which the skeleton refuses. Named the other way round, both fit: the
    two trade balls. Named rightly, nothing changes."""
    cams = ring_layout(560, aim_height_mm=950)
    pose = standing_pose()
    wrist, hip = JOINT_INDEX["LWRI"], JOINT_INDEX["LHIP"]
    pose[wrist] = [150.0, 300.0, 1000.0]  # swung forward, beside the hip
    colour_joints = {1 + k: (k, k + 6) for k in range(6)}  # as the test pose's joint order pairs them
    colour_joints = {c: j for c, j in colour_joints.items() if wrist not in j and hip not in j}
    colour_joints[6] = (wrist, hip)
    for followed_at, found_at, traded in ((hip, wrist, True), (wrist, hip, False)):
        tracker = LabelTracker(cams, colour_joints, 1)
        tracker._assignment[0, :, wrist] = followed_at  # blob index = the joint whose ball it is
        seen = pose.copy()
        seen[wrist], seen[hip] = pose[followed_at], pose[found_at]
        naming = _Naming({(c, hip): found_at for c in range(len(cams))}, {hip: pose[found_at]})
        assert tracker._trade_with_twin(0, hip, naming, seen, _fits_skeleton(seen, hip)) is traded
        assert (tracker._assignment[0, :, wrist] == (wrist if traded else followed_at)).all()
        assert (tracker._assignment[0, :, hip] == (hip if traded else -1)).all()


def lying_down(take: np.ndarray) -> np.ndarray:
    """A take (F, 12, 3) turned onto its back: a quarter turn about the x axis."""
    return take @ np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])


def wrist_in_front_named_as_the_other_hip() -> tuple[np.ndarray, np.ndarray]:
    """Ten frames of a standing pose with the right wrist held in front of the belly: (named right, the wrist's
    ball named the left hip of its colour and the hip's ball the wrist)."""
    wrist, hip = JOINT_INDEX["RWRI"], JOINT_INDEX["LHIP"]
    pose = standing_pose()
    pose[wrist] = [200.0, -150.0, 900.0]
    right = np.repeat(pose[None], 10, axis=0)
    misnamed = right.copy()
    misnamed[:, [wrist, hip]] = right[:, [hip, wrist]]
    return right, misnamed


def test_a_trunk_no_human_could_have_shows_a_run_named_swapped_in_any_pose():
    """Found in the pairing sweep on a sit-to-stand: seated, a wrist in the lap was followed as the other hip
    for 77 frames (74 % right), which twists the hip line towards the forearm's; segment lengths could not tell,
    this actor's thighs stretching 40 % as the hips bend. Standing or lying, swapped back the trunk is square."""
    wrist, hip = JOINT_INDEX["RWRI"], JOINT_INDEX["LHIP"]
    shoulder, other_hip = JOINT_INDEX["LSHO"], JOINT_INDEX["RHIP"]
    right, misnamed = wrist_in_front_named_as_the_other_hip()
    fresh = np.zeros(right.shape[:2], bool)
    fresh[0] = True
    colours = {1: (shoulder, other_hip), 2: (wrist, hip)}
    assert human_trunk(right)[0].all() and not human_trunk(misnamed)[0].any()
    for pose in (lambda take: take, lying_down):
        assert twisted_runs(pose(misnamed), fresh, colours) == [(wrist, hip, 0, 10)]
        assert twisted_runs(pose(right), fresh, colours) == []
    # Swapping the shoulder and the other hip squares that trunk too, by chance, but leaves their segments
    # missing a human's by 0.48: the trunk alone does not name them so.
    assert twisted_runs(misnamed, fresh, {1: (shoulder, other_hip)}) == []
    # Where both swaps square the trunk and fit a human's segments (the arm across the chest, the wrist at the
    # left shoulder), the one that fits them better is taken, and the other is then no longer due.
    across = right.copy()
    across[:, [JOINT_INDEX["RELB"], wrist]] = [[100.0, -100.0, 1100.0], [100.0, 150.0, 1150.0]]
    across_misnamed = across.copy()
    across_misnamed[:, [wrist, hip]] = across[:, [hip, wrist]]
    assert twisted_runs(across_misnamed, fresh, colours) == [(wrist, hip, 0, 10)]
    # A trunk sheared sideways (a shoulder and the hip below it raised 400 mm) is no human's either.
    sheared = right.copy()
    sheared[:, [shoulder, hip], 2] += 400.0
    assert not human_trunk(sheared)[0].any()
    # Nor does it say which of a left and a right joint sharing a colour is which.
    hips_swapped = right.copy()
    hips_swapped[:, [hip, other_hip]] = right[:, [other_hip, hip]]
    assert not human_trunk(hips_swapped)[0].any()
    assert twisted_runs(hips_swapped, fresh, {3: (hip, other_hip)}) == []


def test_runs_join_where_a_followed_ball_keeps_its_name():
    """A colour's runs join across a frame where one joint is named afresh while the other, triangulated there
    and in the frame before, is followed; not where both are named afresh or the followed one is unseen."""
    wrist, hip = JOINT_INDEX["RWRI"], JOINT_INDEX["LHIP"]
    take = swinging_walk(30)
    fresh = np.zeros((30, 12), bool)
    fresh[0, [wrist, hip]] = fresh[10, wrist] = fresh[20, [wrist, hip]] = True
    colours = {2: (wrist, hip)}
    assert fresh_runs(renamings(take, fresh, colours), colours) == [(wrist, hip, 0, 20), (wrist, hip, 20, 30)]
    hidden = take.copy()
    hidden[9, hip] = np.nan
    assert np.array_equal(renamings(hidden, fresh, colours), fresh)


def test_a_short_run_between_two_runs_swapped_in_a_camera_is_swapped_there_too():
    """Found in the pairing sweep on a sit-to-stand: a wrist and the hip of its colour were named swapped for the
    first 46 frames and, in one camera, from frame 51 on; the five frames between, too few to show it, kept the
    wrong names (RMS 8 mm)."""
    wrist, hip = JOINT_INDEX["LWRI"], JOINT_INDEX["LHIP"]
    fresh = np.zeros((80, 12), bool)
    fresh[[0, 46, 51, 74], wrist] = True
    swapped = np.zeros((3, 80, 12), bool)
    swapped[:, :46, [wrist, hip]] = True
    swapped[0, 51:74, [wrist, hip]] = True
    colours = {2: (wrist, hip)}
    assert sandwiched_runs(swapped, fresh, colours) == [(wrist, hip, 46, 51, 0)]
    fresh[49, hip] = True  # two runs between: each is short, neither is between two swapped ones
    assert sandwiched_runs(swapped, fresh, colours) == []
    fresh[49, hip] = False
    swapped[0, 51:74] = False  # swapped on one side only
    assert sandwiched_runs(swapped, fresh, colours) == []


def test_a_takes_short_first_run_before_a_swapped_run_is_swapped_where_its_ball_goes_on_as_the_twin():
    """Found in a held-out pairing sweep (a jog): a wrist and the hip beside it were named swapped from the first
    frame, named afresh (still swapped) at frame 3, and that run swapped back; the first three frames, too few
    to show it, kept the wrong names, the wrist's ball going on at frame 3 under its own name from the hip's."""
    wrist, hip = JOINT_INDEX["LWRI"], JOINT_INDEX["LHIP"]
    frames = np.arange(40)
    balls = {wrist: np.stack([300 + 2 * frames, 200 + 0 * frames], -1).astype(float),
             hip: np.stack([315 + 2 * frames, 210 + 0 * frames], -1).astype(float)}  # 18 px apart
    pixels = np.full((3, 40, 12, 2), np.nan)
    for joint, other in ((wrist, hip), (hip, wrist)):
        pixels[:, 3:, joint] = balls[joint][3:]
        pixels[:, :3, other] = balls[joint][:3]  # named the other way round before the mended run
    fresh = np.zeros((40, 12), bool)
    fresh[[0, 3], wrist] = True
    swapped = np.zeros((3, 40, 12), bool)
    swapped[:, 3:, [wrist, hip]] = True
    colours = {2: (wrist, hip)}
    assert leading_runs(pixels, swapped, fresh, colours) == [(wrist, hip, 0, 3, c) for c in range(3)]
    pixels[1, 1:3] = np.nan  # a camera that last named either two frames before: still the ball going on
    pixels[2, 2, [wrist, hip]] = pixels[2, 2, [hip, wrist]]  # a camera whose names go on on their own balls
    assert leading_runs(pixels, swapped, fresh, colours) == [(wrist, hip, 0, 3, 0), (wrist, hip, 0, 3, 1)]
    far = pixels.copy()
    far[0, 3:] += [-60.0, 90.0]  # the run after starts 107 px off in camera 0: no ball going on there
    assert leading_runs(far, swapped, fresh, colours) == [(wrist, hip, 0, 3, 1)]
    swapped[0, :3, [wrist, hip]] = True  # already swapped: nothing left to mend there
    assert leading_runs(pixels, swapped, fresh, colours) == [(wrist, hip, 0, 3, 1)]
    # A first run too long to be taken on trust, its ball going on as the twin all the same.
    long_first = np.full_like(pixels, np.nan)
    for joint, other in ((wrist, hip), (hip, wrist)):
        long_first[:, 12:, joint] = balls[joint][12:]
        long_first[:, :12, other] = balls[joint][:12]
    fresh = np.zeros((40, 12), bool)
    fresh[[0, 12], wrist] = True
    swapped = np.zeros((3, 40, 12), bool)
    swapped[:, 12:, [wrist, hip]] = True
    assert leading_runs(long_first, swapped, fresh, colours) == []


def test_once_every_view_is_named_a_first_run_whose_ball_goes_on_as_the_twin_takes_the_later_name():
    """Found on random rig 47 (a jog, lying from the first frame; 99.34 % right): the one camera that saw a
    shoulder's ball named it as the knee of its colour for 12 frames, and the knee was 1082 mm off in the frame a
    second camera named it so too. Once that camera's view of the shoulder was named, by elimination after the
    tracker had named the knee afresh on its own ball, the shoulder's ball went on from the first run under the
    shoulder's name: the first run was the shoulder's."""
    shoulder, knee = JOINT_INDEX["RSHO"], JOINT_INDEX["RKNE"]
    frames = np.arange(40)
    balls = {shoulder: np.stack([400 - frames, 350 + 0.5 * frames], -1),
             knee: np.stack([280 + frames, 340 + 0 * frames], -1)}  # 120 px apart
    pixels = np.full((3, 40, 12, 2), np.nan)
    pixels[2, :12, knee] = balls[shoulder][:12]  # camera 2 names the shoulder's ball as the knee ...
    pixels[2, 12:, knee], pixels[2, 12:, shoulder] = balls[knee][12:], balls[shoulder][12:]  # ... then both right
    pixels[1, 12:, knee] = balls[knee][12:] + 5.0
    fresh = np.zeros((40, 12), bool)
    fresh[[0, 12], knee] = True
    colours = {3: (shoulder, knee)}
    assert leading_runs(pixels, None, fresh, colours) == [(shoulder, knee, 0, 12, 2)]
    # With the mending's record, only a short first run before a swapped run counts.
    assert leading_runs(pixels, np.zeros((3, 40, 12), bool), fresh, colours) == []
    # Where another camera named the first run's ball as the knee too, the first run stands.
    borne_out = pixels.copy()
    borne_out[1, :12, knee] = balls[shoulder][:12] + 5.0
    assert leading_runs(borne_out, None, fresh, colours) == []
    # Longer than a second, the first run is taken to be named on its own.
    late = np.zeros((40, 12), bool)
    late[[0, 35], knee] = True
    shifted = np.full_like(pixels, np.nan)
    shifted[2, :35, knee] = balls[shoulder][:35]
    shifted[2, 35:, knee], shifted[2, 35:, shoulder] = balls[knee][35:], balls[shoulder][35:]
    assert leading_runs(shifted, None, late, colours) == []


def test_a_lone_ball_of_an_actor_no_typical_adult_fits_is_named_by_the_actors_own_lengths():
    """Found in the pairing sweep on a sit-to-stand: seated, a shoulder was followed as the other hip of its colour
    for 44 frames (92.9 % right), the hip unseen. This actor's short trunk and long upper arms fit a typical adult
    about as badly either way (0.14 named the hip, 0.10 named the shoulder), but the actor's own lengths, from the
    rest of the take, fit the shoulder exactly and the hip not at all."""
    shoulder, hip = JOINT_INDEX["RSHO"], JOINT_INDEX["LHIP"]
    take = swinging_walk(40)
    take[:, [JOINT_INDEX["LSHO"], shoulder], 2] -= 140.0  # a short trunk
    take[:, [1, 2, 4, 5], 2] -= 260.0  # long upper arms: elbows and wrists lower
    take[:20, [JOINT_INDEX["LSHO"], JOINT_INDEX["LKNE"]]] = np.nan  # only the hip line left to judge a hip by
    right = take.copy()
    right[:20, hip] = np.nan
    misnamed = right.copy()
    misnamed[:20, hip], misnamed[:20, shoulder] = right[:20, shoulder], np.nan
    fresh = np.zeros((40, 12), bool)
    fresh[[0, 20], hip] = True
    pair = {3: (shoulder, hip)}
    assert swapped_runs(misnamed, fresh, pair) == [(shoulder, hip, 0, 20)]
    assert swapped_runs(right, fresh, pair) == []
    fresh[[4, 8, 12, 16], hip] = True  # in runs too short to say (`LONE_OWN_MIN_FRAMES`)
    assert swapped_runs(misnamed, fresh, pair) == []


def test_a_ball_followed_under_its_twins_name_between_two_handovers_is_named_again():
    """Found in the pairing sweep on a hop: the elbow swung past the hip of its colour, and for six frames the hip
    was followed on the elbow's ball while the elbow was lost (99.29 % right); the elbow was then found again
    where the hip's track left off. Between the two handovers the ball is the elbow's."""
    from chromocap.core.tracking import handed_over_runs

    elbow, hip = JOINT_INDEX["LELB"], JOINT_INDEX["LHIP"]
    take = swinging_walk(40)
    take[:, hip] = np.nan  # hidden from all but one camera
    misnamed = take.copy()
    misnamed[20:26, hip], misnamed[20:26, elbow] = take[20:26, elbow], np.nan
    errors = np.where(np.isfinite(misnamed[..., 0]), 0.5, np.nan)
    colours = {1: (elbow, hip)}
    assert handed_over_runs(misnamed, errors, colours) == [(elbow, hip, 20, 26)]
    assert handed_over_runs(take, errors, colours) == []
    # Not where the followed ball's views disagree (one camera naming the other ball), nor in a 3-frame tangle.
    errors[22, hip] = 4.0
    assert handed_over_runs(misnamed, errors, colours) == []
    errors[22, hip] = 0.5
    short = take.copy()
    short[20:23, hip], short[20:23, elbow] = take[20:23, elbow], np.nan
    assert handed_over_runs(short, errors, colours) == []
    # Nor where the track taken up starts far from where the joint's left off.
    far = misnamed.copy()
    far[20:26, hip] += [0.0, 0.0, 200.0]
    assert handed_over_runs(far, errors, colours) == []


def test_a_ball_followed_under_its_twins_name_to_the_takes_end_is_named_by_its_segments():
    """Found in a held-out pairing sweep on a jog (98.39 % right): the elbow swung past the hip in the take's last
    twelve frames and was followed as the hip to the end, the elbow never seen again. No handover back tells
    whose ball it was; its segments do: an elbow's, not a hip's."""
    from chromocap.core.tracking import handed_over_runs

    elbow, hip = JOINT_INDEX["LELB"], JOINT_INDEX["LHIP"]
    take = swinging_walk(40)
    take[:, hip] = np.nan  # hidden from all but one camera
    misnamed = take.copy()
    misnamed[28:, hip], misnamed[28:, elbow] = take[28:, elbow], np.nan
    errors = np.where(np.isfinite(misnamed[..., 0]), 0.5, np.nan)
    colours = {1: (elbow, hip)}
    assert handed_over_runs(misnamed, errors, colours) == [(elbow, hip, 28, 40)]
    # Where the ball's segments fit a hip's, it is left to the hip.
    as_hip = misnamed.copy()
    as_hip[28:, hip] = take[28:, JOINT_INDEX["LKNE"]] + [0.0, 0.0, 430.0]
    as_hip[28, hip] = take[27, elbow] + [0.0, 0.0, -100.0]  # taken up where the elbow's track left off
    assert handed_over_runs(as_hip, errors, colours) == []


def test_a_handover_may_leave_a_frame_of_both_balls_and_give_back_a_frame_early():
    """Found in the pairing sweep on a sprint (98.66 % right): as the elbow swung past the hip, its views named
    both balls for two frames (a point missing them by 8 px), the hip was then followed on the elbow's ball for
    nine, and the elbow was found again a frame before the hip let go, there on the hip's ball."""
    from chromocap.core.tracking import handed_over_runs

    elbow, hip = JOINT_INDEX["LELB"], JOINT_INDEX["LHIP"]
    take = swinging_walk(40)
    hip_ball = take[:, hip].copy()
    take[:, hip] = np.nan  # hidden from all but one camera
    misnamed = take.copy()
    misnamed[22:31, hip] = take[22:31, elbow]
    misnamed[21:30, elbow] = np.nan
    misnamed[21, elbow] = take[21, elbow] + [60.0, 0.0, 0.0]
    misnamed[30, elbow] = hip_ball[30]
    errors = np.where(np.isfinite(misnamed[..., 0]), 0.5, np.nan)
    errors[21, elbow] = 8.5
    colours = {1: (elbow, hip)}
    assert handed_over_runs(misnamed, errors, colours) == [(elbow, hip, 22, 31)]
    # Not where the elbow's last sure point is two frames before the hip takes up its ball.
    errors[20, elbow] = 8.5
    assert handed_over_runs(misnamed, errors, colours) == []


def test_a_handover_back_may_come_a_few_frames_late_the_twin_found_apart_meanwhile():
    """Found on random rig 214 (a sprint, 98.89 % right): the elbow, lost behind the body, was followed as the hip of
    its colour for seven frames (the hip point 210-320 mm off); the hip's own ball was found again a frame after,
    far from there, and the elbow two frames later, near where the hip's track let go."""
    from chromocap.core.tracking import handed_over_runs

    elbow, hip = JOINT_INDEX["LELB"], JOINT_INDEX["LHIP"]
    take = swinging_walk(40)
    misnamed = take.copy()
    misnamed[18:29, [elbow, hip]] = np.nan
    misnamed[20:27, hip] = take[20:27, elbow]  # the elbow's ball under the hip's name
    misnamed[28, hip] = take[28, hip]  # the hip's own ball, found again
    errors = np.where(np.isfinite(misnamed[..., 0]), 0.5, np.nan)
    colours = {1: (elbow, hip)}
    misnamed[19, elbow] = take[19, elbow]  # the elbow's last sure point, the frame before the hip takes up its ball
    errors[19, elbow] = 0.5
    found = handed_over_runs(misnamed, errors, colours)
    assert found == [(elbow, hip, 20, 27)]
    # Not where the elbow comes back later than that, nor where the hip's track goes on with the ball it held.
    late = misnamed.copy()
    late[29:31, elbow] = np.nan
    assert handed_over_runs(late, np.where(np.isfinite(late[..., 0]), 0.5, np.nan), colours) == []
    held = misnamed.copy()
    held[28, hip] = take[27, elbow]
    assert handed_over_runs(held, errors, colours) == []


def test_a_ball_that_goes_on_under_its_twins_name_takes_the_later_name_back():
    """Found in the pairing sweep on a sit-to-stand (90.84 % right): the seated actor's elbow was followed as the
    ankle of its colour for 47 frames, the ankle hidden; as the ankle came into view the tracker named both
    afresh, right, and the elbow's ball went on under its own name. The run before is named as the later one,
    and the runs across the change and the short one after it become one."""
    from chromocap.core.tracking import carried_over_runs

    elbow, ankle = JOINT_INDEX["RELB"], JOINT_INDEX["RANK"]
    take = swinging_walk(40)
    misnamed = take.copy()
    misnamed[:20, ankle], misnamed[:20, elbow] = take[:20, elbow], np.nan
    fresh = np.zeros((40, 12), bool)
    fresh[0, [elbow, ankle]] = fresh[20, [elbow, ankle]] = fresh[21, [elbow, ankle]] = True
    fresh[30, [elbow, ankle]] = True  # the ball out of sight across this one: the run after stands alone
    misnamed[28:30, elbow] = np.nan
    colours = {4: (elbow, ankle)}
    errors = np.where(np.isfinite(misnamed[..., 0]), 0.5, np.nan)
    runs, joined = carried_over_runs(misnamed, errors, fresh, colours)
    assert runs == [(elbow, ankle, 0, 20)]
    assert fresh_runs(joined, colours) == [(elbow, ankle, 0, 30), (elbow, ankle, 30, 40)]
    # Named alike throughout, nothing changes.
    assert carried_over_runs(take, errors, fresh, colours)[0] == []
    # Not where the name leaps to a ball far from the one it was on, nor where the twin's ball is near.
    leap = misnamed.copy()
    leap[20:, elbow] += [0.0, 0.0, 200.0]
    assert carried_over_runs(leap, errors, fresh, colours)[0] == []
    near = misnamed.copy()
    near[20:, ankle] = near[20:, elbow] + [0.0, 100.0, 0.0]
    assert carried_over_runs(near, errors, fresh, colours)[0] == []
    # Nor where the cameras named the balls differently in the run before (its points miss their views).
    mixed = errors.copy()
    mixed[5:15, ankle] = 6.0
    assert carried_over_runs(misnamed, mixed, fresh, colours)[0] == []


def test_a_name_that_leaps_to_its_own_ball_was_on_its_twins_before():
    """Found in the pairing sweep on a sit-to-stand (90.37 % right): the seated actor's knee was named on the ball
    of the wrist sharing its colour for 49 frames, the wrist unseen, then afresh on its own ball 588 mm away. A
    colour has two balls: the one before was the wrist's. Not where the name leaps to two balls' rays meeting
    by chance, far from any joint's place."""
    from chromocap.core.tracking import carried_over_runs

    wrist, knee = JOINT_INDEX["RWRI"], JOINT_INDEX["LKNE"]
    take = swinging_walk(40)
    misnamed = take.copy()
    misnamed[:, wrist] = np.nan
    misnamed[:20, knee] = take[:20, wrist]
    fresh = np.zeros((40, 12), bool)
    fresh[0, [wrist, knee]] = fresh[20, [wrist, knee]] = True
    errors = np.where(np.isfinite(misnamed[..., 0]), 0.5, np.nan)
    colours = {5: (wrist, knee)}
    assert carried_over_runs(misnamed, errors, fresh, colours)[0] == [(wrist, knee, 0, 20)]
    chance = misnamed.copy()
    chance[20:, knee] = take[20:, knee] + [900.0, 0.0, 0.0]
    assert carried_over_runs(chance, errors, fresh, colours)[0] == []


def test_several_colours_named_the_other_way_round_from_a_seated_start_fit_a_human_swapped():
    """Found in the pairing sweep's sit-to-stands (67.7 % right, 219 mm RMS): seated from the first frame, an elbow
    named as the hip of its colour and a wrist as the other hip, followed so to the end. Each colour swapped alone
    still has segments to a joint named wrongly; the two swapped together make the real actor."""
    take = joints_from_markers(read_csm(csm_sample("sit2stand.csm")))[:90]
    j = JOINT_INDEX
    pairs = {1: (j["LSHO"], j["RKNE"]), 2: (j["LELB"], j["RHIP"]), 3: (j["LWRI"], j["LHIP"]),
             4: (j["RSHO"], j["LANK"]), 5: (j["RELB"], j["LKNE"]), 6: (j["RWRI"], j["RANK"])}
    misnamed = take.copy()
    for a, b in (pairs[2], pairs[3]):
        misnamed[:, [a, b]] = take[:, [b, a]]
    fresh = np.zeros((90, 12), bool)
    fresh[0] = True
    assert misproportioned_colours(misnamed, fresh, pairs) == [(*pairs[2], 0, 90), (*pairs[3], 0, 90)]
    assert misproportioned_colours(take, fresh, pairs) == []
    # Named afresh, and right, from frame 80: only the run before is swapped.
    late = misnamed.copy()
    late[80:] = take[80:]
    fresh[80] = True
    assert misproportioned_colours(late, fresh, pairs) == [(*pairs[2], 0, 80), (*pairs[3], 0, 80)]
    assert misproportioned_colours(misnamed[:7], fresh[:7], pairs) == []  # too short to judge
    assert misproportioned_colours(misnamed, fresh, {c: (joint,) for c, joint in enumerate(range(12))}) == []


def test_colours_named_the_other_way_round_from_the_start_until_named_afresh_are_swapped_there():
    """Found on random rig 299 (a hop into a sprint, lying from the first frame; 90.6 % right, RMS 105 mm): the body
    named upside down, four colours so to the end and two until named right again midway. Over the whole take those
    two fit either way; over the frames from the first to their fresh naming, swapped together, they make a human."""
    from chromocap.core.synth import tip_over

    take = joints_from_markers(tip_over(read_csm(csm_sample("jog.csm")), start=0, duration=1))[:90]  # lying
    j = JOINT_INDEX
    pairs = {1: (j["LSHO"], j["LANK"]), 2: (j["LELB"], j["RKNE"]), 3: (j["LWRI"], j["RHIP"]),
             4: (j["RSHO"], j["LKNE"]), 5: (j["RELB"], j["LHIP"]), 6: (j["RWRI"], j["RANK"])}
    misnamed = take.copy()
    for a, b in (pairs[5], pairs[6]):
        misnamed[:25, [a, b]] = take[:25, [b, a]]
    fresh = np.zeros((90, 12), bool)
    fresh[[0, 25]] = True
    assert misproportioned_colours(misnamed, fresh, pairs) == []  # mostly right over the whole take
    assert misproportioned_beginnings(misnamed, fresh, pairs) == [(*pairs[5], 0, 25), (*pairs[6], 0, 25)]
    assert misproportioned_beginnings(take, fresh, pairs) == []
    # Named wrongly only after the take's first five seconds, it is the whole-take rules' to judge.
    late = np.concatenate([take, take[::-1], take])[:200]
    late_misnamed = late.copy()
    for a, b in (pairs[5], pairs[6]):
        late_misnamed[155:180, [a, b]] = late[155:180, [b, a]]
    late_fresh = np.zeros((200, 12), bool)
    late_fresh[[0, 155, 180]] = True
    assert misproportioned_beginnings(late_misnamed, late_fresh, pairs) == []


def test_a_body_that_fits_a_human_only_upside_down_keeps_the_names_its_heights_vouch_for():
    """An actor whose arms are as long as a typical adult's legs, and legs as short as its arms, walking: named
    right, its proportions fit a human better with every colour of an arm and a leg joint turned round. The
    heights, upright, vouch for those names, so only the other colours could be swapped, and are not."""
    j = JOINT_INDEX
    pairs = {1: (j["LSHO"], j["LANK"]), 2: (j["RSHO"], j["RANK"]), 3: (j["LELB"], j["LKNE"]),
             4: (j["RELB"], j["RKNE"]), 5: (j["LWRI"], j["LHIP"]), 6: (j["RWRI"], j["RHIP"])}
    upside_down = swinging_walk(40)
    upside_down[..., 2] = 1600.0 - upside_down[..., 2]
    actor = upside_down.copy()
    for a, b in pairs.values():
        actor[:, [a, b]] = upside_down[:, [b, a]]
    fresh = np.zeros((40, 12), bool)
    fresh[0] = True
    assert _proportioned_swaps(actor, list(pairs.values())) == (1,) * 6
    assert misproportioned_colours(actor, fresh, pairs) == []


def test_a_joint_placed_for_one_frame_on_the_ball_its_twin_goes_on_with_is_named_as_the_twin():
    """Found on a random rig's sprint (RMS 5.6 -> 17.9 mm from one frame): where the tracker named the colour afresh,
    the wrist's ball was named the hip for one frame, the hip placed nowhere else near it and the wrist unplaced
    there; from the next frame the wrist goes on with that ball. A ball cannot change joints between two frames."""
    wrist, hip = JOINT_INDEX["RWRI"], JOINT_INDEX["LHIP"]
    pair = {1: (wrist, hip)}
    walk = swinging_walk(20)
    walk[5:15, hip] = np.nan  # the hip hidden around the frame
    named = walk.copy()
    named[10, hip], named[10, wrist] = walk[10, wrist], np.nan
    assert carried_lone_frames(named, pair) == [(hip, wrist, 10, 11)]
    assert carried_lone_frames(walk, pair) == []
    # Nowhere near where the wrist goes on (200 mm off): a ball of its own.
    apart = named.copy()
    apart[10, hip] = walk[10, wrist] + [0.0, 200.0, 0.0]
    assert carried_lone_frames(apart, pair) == []
    # The hip placed in the frame before too: not one frame alone.
    held = named.copy()
    held[9, hip] = walk[9, wrist]
    assert carried_lone_frames(held, pair) == []
