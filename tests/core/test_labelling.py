"""Joint names from blobs: the thesis rule, history, and any colour assignment."""

from __future__ import annotations

import numpy as np

from chromocap.core.blobs import Blobs
from chromocap.core.labelling import label_blobs
from chromocap.core.skeleton import JOINT_INDEX, JOINTS


def blobs_at(points, colours, areas=None) -> Blobs:
    points = np.asarray(points, float).reshape(-1, 2)
    n = len(points)
    areas = np.full(n, 50) if areas is None else np.asarray(areas)
    return Blobs(points, points, areas, np.asarray(colours, np.uint8), np.zeros((n, 4), np.int32), np.full(n, 4.0))


UNKNOWN = np.full((12, 2), np.nan)
J = JOINT_INDEX


def test_higher_blob_is_the_upper_body_joint():
    colours = {1: (J["LSHO"], J["LHIP"])}
    labels = label_blobs(blobs_at([[300, 250], [310, 120]], [1, 1]), colours, UNKNOWN)
    assert labels[J["LSHO"]] == 1 and labels[J["LHIP"]] == 0


def test_rule_follows_the_marker_pairing_not_the_joint_order():
    # A pairing the thesis never used: wrist with knee. The wrist hangs higher than the knee.
    colours = {4: (J["RKNE"], J["RWRI"])}
    labels = label_blobs(blobs_at([[300, 380], [310, 260]], [4, 4]), colours, UNKNOWN)
    assert labels[J["RWRI"]] == 1 and labels[J["RKNE"]] == 0


def test_single_blob_goes_to_the_nearest_last_known_joint():
    colours = {2: (J["LELB"], J["LKNE"])}
    history = UNKNOWN.copy()
    history[J["LELB"]] = [200, 150]
    history[J["LKNE"]] = [210, 330]
    labels = label_blobs(blobs_at([[205, 320]], [2]), colours, history)
    assert labels[J["LKNE"]] == 0 and labels[J["LELB"]] == -1


def test_single_blob_without_history_stays_unlabelled():
    colours = {2: (J["LELB"], J["LKNE"])}
    labels = label_blobs(blobs_at([[205, 320]], [2]), colours, UNKNOWN)
    assert np.all(labels == -1)


def test_extra_small_blobs_of_a_colour_are_ignored():
    colours = {3: (J["LWRI"], J["LANK"])}
    blobs = blobs_at([[100, 100], [120, 300], [50, 50]], [3, 3, 3], areas=[60, 55, 12])
    labels = label_blobs(blobs, colours, UNKNOWN)
    assert labels[J["LWRI"]] == 0 and labels[J["LANK"]] == 1


def test_same_height_joints_need_history():
    colours = {5: (J["LSHO"], J["RSHO"])}
    blobs = blobs_at([[100, 100], [200, 100]], [5, 5])
    assert np.all(label_blobs(blobs, colours, UNKNOWN) == -1)
    history = UNKNOWN.copy()
    history[J["LSHO"]] = [195, 102]
    history[J["RSHO"]] = [104, 99]
    labels = label_blobs(blobs, colours, history)
    assert labels[J["LSHO"]] == 1 and labels[J["RSHO"]] == 0


def test_every_joint_has_a_height_rank():
    from chromocap.core.skeleton import upright_rank

    ranks = {j: upright_rank(j) for j in JOINTS}
    assert ranks["LSHO"] > ranks["LELB"] > ranks["LHIP"] > ranks["LWRI"] > ranks["LKNE"] > ranks["LANK"]


def test_a_ball_only_one_camera_sees_is_named_by_elimination():
    from chromocap.core.camera import Rig, ring_layout
    from chromocap.core.labelling import SpareBlobs, label_lone_balls
    from chromocap.core.skeleton import JOINT_INDEX

    cams = ring_layout(560, aim_height_mm=950)
    elbow, hip = JOINT_INDEX["RELB"], JOINT_INDEX["LHIP"]
    balls = np.zeros((1, 12, 3))
    balls[0, elbow] = [0.0, -250.0, 1170.0]
    balls[0, hip] = [0.0, 125.0, 950.0]
    seen = Rig.of(cams).project(balls[0])  # (3, 12, 2)
    points = np.full((3, 1, 12, 2), np.nan)
    points[:2, 0, hip] = seen[:2, hip]  # the hip named in cameras 1 and 2; camera 3 sees only the elbow
    areas = np.zeros((3, 1, 12))
    radii = np.zeros((3, 1, 12))
    solved = np.full((1, 12, 3), np.nan)
    solved[0, hip] = balls[0, hip]

    def spare(centres):
        n = len(centres)
        return SpareBlobs(np.zeros(n, int), np.full(n, 5, np.uint8), np.array(centres, float).reshape(-1, 2),
                          np.full(n, 60), np.full(n, 4.5))

    spares = [spare([]), spare([]), spare([seen[2, elbow]])]
    assert label_lone_balls(cams, points, areas, radii, spares, {5: (elbow, hip)}, solved) == 1
    assert np.allclose(points[2, 0, elbow], seen[2, elbow]) and np.isnan(points[2, 0, hip]).all()
    # Where the other cameras put the hip on the blob itself, the blob may be either: it is left alone.
    points[2, 0, elbow] = np.nan
    spares = [spare([]), spare([]), spare([seen[2, hip]])]
    assert label_lone_balls(cams, points, areas, radii, spares, {5: (elbow, hip)}, solved) == 0


def test_a_speck_whose_ray_misses_where_the_joint_could_be_is_not_named_by_elimination():
    """A camera that alone sees the elbow's colour, and in it one small blob: the elbow's ball is named the elbow;
    a speck of that colour across the image, whose ray passes nowhere within reach of the shoulder and the wrist
    placed in 3D, is not (it was, a dim camera's specks named as a hidden hip 170-440 px from its ball)."""
    from chromocap.core.camera import Rig, ring_layout
    from chromocap.core.labelling import SpareBlobs, label_lone_balls
    from chromocap.core.skeleton import BONE_LENGTHS_MM, JOINT_INDEX

    cams = ring_layout(560, aim_height_mm=950)
    shoulder, elbow, wrist, hip = (JOINT_INDEX[j] for j in ("RSHO", "RELB", "RWRI", "LHIP"))
    balls = np.full((1, 12, 3), np.nan)
    balls[0, shoulder] = [0.0, -250.0, 1460.0]
    balls[0, elbow] = [0.0, -250.0, 1170.0]
    balls[0, wrist] = [0.0, -250.0, 910.0]
    balls[0, hip] = [0.0, 125.0, 950.0]
    seen = Rig.of(cams).project(balls[0])  # (3, 12, 2)
    solved = balls.copy()
    solved[0, elbow] = np.nan  # the elbow's ball seen by the third camera alone

    def named(centre: np.ndarray, lengths: np.ndarray | None) -> bool:
        points = np.full((3, 1, 12, 2), np.nan)
        points[:2, 0, hip] = seen[:2, hip]
        spares = [SpareBlobs(np.zeros(0, int), np.zeros(0, np.uint8), np.empty((0, 2)), np.zeros(0), np.zeros(0))] * 2
        spares.append(SpareBlobs(np.zeros(1, int), np.full(1, 5, np.uint8), centre[None], np.full(1, 14),
                                 np.full(1, 2.1)))
        return label_lone_balls(cams, points, np.zeros((3, 1, 12)), np.zeros((3, 1, 12)), spares, {5: (elbow, hip)},
                                solved, lengths=lengths) == 1 and np.allclose(points[2, 0, elbow], centre)

    speck = np.array([30.0, 450.0])
    assert named(seen[2, elbow], BONE_LENGTHS_MM)
    assert not named(speck, BONE_LENGTHS_MM)
    assert named(speck, None)  # unchecked, as before


def test_a_blob_named_from_the_other_views_is_not_named_again_by_elimination():
    """A hip hidden behind the elbow of its colour in one camera: the elbow's blob, named from the other
    views, is not the hip's too (it was, 37 views of a seated take, each 2-6 px off the hidden hip)."""
    from chromocap.core.camera import Rig, ring_layout
    from chromocap.core.labelling import SpareBlobs, label_lone_balls
    from chromocap.core.skeleton import JOINT_INDEX

    cams = ring_layout(560, aim_height_mm=950)
    elbow, hip = JOINT_INDEX["LELB"], JOINT_INDEX["LHIP"]
    seen = Rig.of(cams).project(np.array([[0.0, 250.0, 1170.0]]))[:, 0]  # the elbow, in each camera
    points = np.full((3, 1, 12, 2), np.nan)
    points[:, 0, elbow] = seen  # named in every camera, in the third from the other views
    spares = [SpareBlobs(np.zeros(0, int), np.zeros(0, np.uint8), np.empty((0, 2)), np.zeros(0), np.zeros(0))] * 2
    spares.append(SpareBlobs(np.zeros(1, int), np.full(1, 4, np.uint8), seen[2][None], np.full(1, 60), np.full(1, 4.5)))
    solved = np.full((1, 12, 3), np.nan)
    assert label_lone_balls(cams, points, np.zeros((3, 1, 12)), np.zeros((3, 1, 12)), spares, {4: (elbow, hip)},
                            solved) == 0
    assert np.isnan(points[:, 0, hip]).all()


def test_a_blob_named_since_the_spares_were_listed_is_not_named_again_from_the_other_views():
    """After the mending, a blob one camera was left with may have been named by elimination since: it is no
    second joint's too, however well it agrees with that joint's other views; nor is a view the user cleared."""
    from chromocap.core.camera import Rig, ring_layout
    from chromocap.core.labelling import SpareBlobs, label_by_other_views
    from chromocap.core.skeleton import JOINT_INDEX

    cams = ring_layout(560, aim_height_mm=950)
    elbow, hip = JOINT_INDEX["RELB"], JOINT_INDEX["LHIP"]
    seen = Rig.of(cams).project(np.array([[0.0, -250.0, 1170.0]]))[:, 0]  # the elbow, in each camera
    empty = SpareBlobs(np.zeros(0, int), np.zeros(0, np.uint8), np.empty((0, 2)), np.zeros(0), np.zeros(0))
    spares = [empty, empty, SpareBlobs(np.zeros(1, int), np.full(1, 5, np.uint8), seen[2][None], np.full(1, 60),
                                       np.full(1, 4.5))]

    def named(points, fixed=None):
        return label_by_other_views(cams, points, np.zeros((3, 1, 12)), np.zeros((3, 1, 12)), spares,
                                    {5: (elbow, hip)}, fixed=fixed)

    points = np.full((3, 1, 12, 2), np.nan)
    points[:2, 0, elbow] = seen[:2]
    cleared = np.zeros((3, 1, 12), bool)
    cleared[2, 0, elbow] = True
    assert named(points.copy(), cleared) == 0
    points[2, 0, hip] = seen[2]  # named the hip by elimination since
    assert named(points) == 0 and np.isnan(points[2, 0, elbow]).all()
    points[2, 0, hip] = np.nan
    assert named(points) == 1 and np.allclose(points[2, 0, elbow], seen[2])


def test_two_balls_of_a_colour_each_seen_by_one_camera_are_named_by_their_rays():
    """Found in the pairing sweep on a standing pose: a hip seen only by one camera, the wrist of its colour only by
    another, neither ever triangulated, were named in neither (recall 89.7 %). A ball whose ray passes nowhere near
    where a joint could be, by that joint's known neighbours, is the other joint; and the other camera's ball, whose
    ray does not meet it, is then the first."""
    from chromocap.core.camera import Rig, ring_layout
    from chromocap.core.labelling import SpareBlobs, label_lone_pairs
    from chromocap.core.skeleton import BONE_LENGTHS_MM, JOINT_INDEX
    from tests.core.test_tracking import standing_pose

    cams = ring_layout(560, aim_height_mm=950)
    hip, wrist = JOINT_INDEX["LHIP"], JOINT_INDEX["RWRI"]
    pose = standing_pose()
    seen = Rig.of(cams).project(pose)  # (3, 12, 2)
    solved = pose[None].copy()
    solved[0, [hip, wrist]] = np.nan

    def spare(centres):
        n = len(centres)
        return SpareBlobs(np.zeros(n, int), np.full(n, 2, np.uint8), np.array(centres, float).reshape(-1, 2),
                          np.full(n, 60), np.full(n, 4.5))

    def named(spares):
        points = np.full((3, 1, 12, 2), np.nan)
        count = label_lone_pairs(cams, points, np.zeros((3, 1, 12)), np.zeros((3, 1, 12)), spares, {2: (hip, wrist)},
                                 solved, BONE_LENGTHS_MM)
        return count, points

    # The first camera's ball comes no nearer than 67 % off a wrist's segment: the hip; then the third's, the wrist.
    count, points = named([spare([seen[0, hip]]), spare([]), spare([seen[2, wrist]])])
    assert count == 2
    assert np.allclose(points[0, 0, hip], seen[0, hip]) and np.allclose(points[2, 0, wrist], seen[2, wrist])
    # Seen from the second camera instead, the hip's ball could be the wrist as well: neither is named.
    assert named([spare([]), spare([seen[1, hip]]), spare([seen[2, wrist]])])[0] == 0


def _two_balls_seen(balls_mm: dict[int, list[float]]):
    """The three ring cameras and their views (3, 12, 2) of balls at `balls_mm` (joint: position, mm; the rest at
    the origin)."""
    from chromocap.core.camera import Rig, ring_layout

    cams = ring_layout(560, aim_height_mm=950)
    balls = np.zeros((12, 3))
    for joint, at in balls_mm.items():
        balls[joint] = at
    return cams, Rig.of(cams).project(balls)


def test_a_blob_the_twin_holds_where_the_joints_other_views_point_is_traded():
    """Found in a held-out pairing sweep on a walk and fall (98.98 % right): in one camera the elbow's ball lay a
    few pixels from the hip of its colour, and the hip was followed onto it there for eight frames; elimination
    then named the elbow on the hip's ball. The elbow's two other views point at the blob the hip held, and the
    hip's other view fits the ball left over better: the two trade."""
    from chromocap.core.labelling import SpareBlobs, trade_with_twins

    elbow, hip = J["RELB"], J["RHIP"]
    # The hip where its view in camera 1 and the elbow's in camera 3 make a point missing them by 1.5 px.
    cams, seen = _two_balls_seen({elbow: [0.0, -250.0, 1070.0], hip: [-167.3, -378.4, 1087.8]})
    points = np.full((3, 1, 12, 2), np.nan)
    points[:2, 0, elbow] = seen[:2, elbow]  # the elbow named in cameras 1 and 2
    points[0, 0, hip] = seen[0, hip]  # the hip in camera 1 alone ...
    points[2, 0, hip] = seen[2, elbow] + [0.8, 0.0]  # ... and in camera 3 on the elbow's ball (its centre 0.8 px off)
    areas, radii, centroids = np.full((3, 1, 12), 60.0), np.full((3, 1, 12), 4.5), points.copy()
    spares = [SpareBlobs(np.zeros(0, int), np.zeros(0, np.uint8), np.empty((0, 2)), np.zeros(0), np.zeros(0))] * 2
    spares.append(SpareBlobs(np.zeros(1, int), np.full(1, 5, np.uint8), seen[2, hip][None], np.full(1, 70.0),
                             np.full(1, 5.0)))
    per_view = (points, areas, radii, centroids)
    assert np.linalg.norm(seen[2, hip] - seen[2, elbow]) > 5  # two blobs, a few pixels apart
    cleared = np.zeros((3, 1, 12), bool)
    cleared[2, 0, hip] = True
    assert trade_with_twins(cams, per_view, spares, {5: (elbow, hip)}, cleared) == 0  # the user's name stays
    assert trade_with_twins(cams, per_view, spares, {5: (elbow, hip)}) == 1
    assert np.allclose(points[2, 0, elbow], seen[2, elbow] + [0.8, 0.0])
    assert np.allclose(points[2, 0, hip], seen[2, hip])
    assert np.allclose(centroids[2, 0, elbow], points[2, 0, elbow]) and np.isnan(centroids[2, 0, hip]).all()
    assert radii[2, 0, hip] == 5.0 and areas[2, 0, elbow] == 60.0
    assert trade_with_twins(cams, per_view, spares, {5: (elbow, hip)}) == 0  # once is enough
    # The two named the other way round in camera 3, 16 px apart: they trade there too.
    for array in per_view:
        array[2, 0, [elbow, hip]] = array[2, 0, [hip, elbow]]
    assert trade_with_twins(cams, per_view, spares, {5: (elbow, hip)}) == 1
    assert np.allclose(points[2, 0, hip], seen[2, hip]) and np.allclose(centroids[2, 0, elbow], points[2, 0, elbow])
    # Not where the hip's views as they stand make no point: then its other camera's view is the wrong one.
    points[2, 0, [elbow, hip]] = points[2, 0, [hip, elbow]]
    points[2, 0, elbow] = np.nan
    points[0, 0, hip] = seen[0, elbow] + [0.0, -40.0]
    assert trade_with_twins(cams, (points, areas, radii), spares, {5: (elbow, hip)}) == 0


def test_a_joint_one_camera_alone_sees_trades_the_twins_ball_for_the_colours_other_blob():
    """Found on a skip of the pairing sweep (98.8 % right): a hip only the first camera saw was followed there onto
    the sliver of the wrist of its colour, whose two other views point at it; the hip's own ball, taken from the
    wrist by the mending (not a spare blob), lay unnamed beside it. With nothing to judge the hip's view by, it
    takes the colour's one other blob; not where that blob is a piece of the wrist's ball beside the one the hip
    held, nor where there are two."""
    from chromocap.core.labelling import SpareBlobs, trade_with_twins

    wrist, hip = J["LWRI"], J["RHIP"]
    cams, seen = _two_balls_seen({wrist: [0.0, -250.0, 1070.0], hip: [-150.0, -300.0, 950.0]})

    def take(spare_centres):
        points = np.full((3, 1, 12, 2), np.nan)
        points[1:, 0, wrist] = seen[1:, wrist]  # the wrist named by cameras 2 and 3
        points[0, 0, hip] = seen[0, wrist]  # the hip, seen by camera 1 alone, named on the wrist's ball
        spares = [SpareBlobs(np.zeros(len(spare_centres), int), np.full(len(spare_centres), 2, np.uint8),
                             np.array(spare_centres).reshape(-1, 2), np.full(len(spare_centres), 70.0),
                             np.full(len(spare_centres), 5.0))]
        spares += [SpareBlobs(np.zeros(0, int), np.zeros(0, np.uint8), np.empty((0, 2)), np.zeros(0), np.zeros(0))] * 2
        return (points, np.full((3, 1, 12), 60.0), np.full((3, 1, 12), 5.0)), spares

    assert np.linalg.norm(seen[0, hip] - seen[0, wrist]) > 20
    per_view, spares = take([seen[0, hip]])
    assert trade_with_twins(cams, per_view, spares, {2: (wrist, hip)}) == 1
    assert np.allclose(per_view[0][0, 0, wrist], seen[0, wrist]) and np.allclose(per_view[0][0, 0, hip], seen[0, hip])
    per_view, taken = take([seen[0, hip]])  # the hip's ball taken from the wrist by the mending, not a spare
    none_spare = take([])[1]
    assert trade_with_twins(cams, per_view, none_spare, {2: (wrist, hip)}) == 0
    assert trade_with_twins(cams, per_view, none_spare, {2: (wrist, hip)}, taken=taken) == 1
    assert np.allclose(per_view[0][0, 0, hip], seen[0, hip]) and per_view[2][0, 0, hip] == 5.0
    per_view, spares = take([seen[0, wrist] + [6.0, 0.0]])  # the wrist's ball in two pieces
    assert trade_with_twins(cams, per_view, spares, {2: (wrist, hip)}) == 0
    per_view, spares = take([seen[0, hip], seen[0, hip] + [0.0, 40.0]])  # which of the two is the hip's?
    assert trade_with_twins(cams, per_view, spares, {2: (wrist, hip)}) == 0


def test_a_twins_ball_in_front_of_a_joints_is_given_to_the_twin():
    """A seated actor's wrist 500 mm in front of the knee of its colour as one camera sees it: that camera's blob is
    the wrist's ball, the knee's own hidden behind it, yet it was named as the knee. The knee's other two views put
    its ball 4 px off the blob's centre, the wrist's other view and the blob make a point: the wrist takes the blob
    and the knee is left unnamed there. Not where the wrist's ball would lie behind the knee's, nor where the user
    named the knee, nor where no other camera names the wrist, nor where the wrist's point leaves its forearm
    longer than the actor's."""
    from chromocap.core.camera import ring_layout
    from chromocap.core.labelling import give_to_front_twins

    cams = ring_layout(560, aim_height_mm=950)
    wrist, knee = J["RWRI"], J["LKNE"]
    front = 1  # the camera that sees the wrist in front of the knee

    def take(wrist_from_knee_mm: float) -> tuple[np.ndarray, ...]:
        balls = np.zeros((12, 3))
        balls[knee] = [0.0, 0.0, 500.0]
        towards = cams[front].position - balls[knee]
        towards /= np.linalg.norm(towards)
        aside = np.cross(towards, [0.0, 0.0, 1.0])
        balls[wrist] = balls[knee] + wrist_from_knee_mm * towards + 20.0 * aside
        seen = np.stack([cam.project(balls) for cam in cams])  # (3, 12, 2)
        points = np.full((3, 1, 12, 2), np.nan)
        points[:, 0, knee] = seen[:, knee]
        points[front, 0, knee] = seen[front, wrist]  # the wrist's blob, named as the knee
        points[2, 0, wrist] = seen[2, wrist]  # the one other camera that names the wrist
        miss = np.linalg.norm(seen[front, knee] - seen[front, wrist])
        return points, np.full((3, 1, 12), 60), np.full((3, 1, 12), 5.0), points.copy(), miss, balls

    points, areas, radii, centroids, miss, balls = take(500.0)
    assert 3.0 < miss < 6.0  # the knee's ball behind the wrist's, within a ball's radius of its centre
    per_view = (points, areas, radii, centroids)
    named_by_hand = np.zeros((3, 1, 12), bool)
    named_by_hand[front, 0, knee] = True
    poses = np.full((1, 12, 3), np.nan)  # no neighbour placed: the lengths tell nothing
    assert give_to_front_twins(cams, per_view, {3: (wrist, knee)}, poses, named_by_hand) == 0
    blob = points[front, 0, knee].copy()
    assert give_to_front_twins(cams, per_view, {3: (wrist, knee)}, poses) == 1
    assert np.allclose(points[front, 0, wrist], blob) and np.allclose(centroids[front, 0, wrist], blob)
    assert np.isnan(points[front, 0, knee]).all() and areas[front, 0, knee] == 0 and radii[front, 0, knee] == 0
    assert give_to_front_twins(cams, per_view, {3: (wrist, knee)}, poses) == 0  # once is enough

    points, areas, radii, centroids, miss, _ = take(-500.0)  # the wrist behind the knee: the blob is the knee's
    assert 2.0 < miss < 6.0
    assert give_to_front_twins(cams, (points, areas, radii, centroids), {3: (wrist, knee)}, poses) == 0

    points, areas, radii, centroids, *_ = take(500.0)
    points[2, 0, wrist] = np.nan  # the wrist named nowhere else: nothing tells where it is
    assert give_to_front_twins(cams, (points, areas, radii, centroids), {3: (wrist, knee)}, poses) == 0

    points, areas, radii, centroids, *_ = take(500.0)
    elbow_placed = poses.copy()
    elbow_placed[0, J["RELB"]] = balls[wrist] + [0.0, 0.0, 255.0]  # a forearm of a typical adult's 260 mm
    assert give_to_front_twins(cams, (points, areas, radii, centroids), {3: (wrist, knee)}, elbow_placed) == 1
    points, areas, radii, centroids, *_ = take(500.0)
    elbow_placed[0, J["RELB"]] = balls[wrist] + [0.0, 0.0, 600.0]  # no forearm is that long
    assert give_to_front_twins(cams, (points, areas, radii, centroids), {3: (wrist, knee)}, elbow_placed) == 0


def test_a_colours_other_ball_unnamed_everywhere_is_named_as_the_joint_that_does_not_leap():
    """A seated actor's elbow 300 mm from the hip of its colour. From frame 3 the tracker follows the elbow's name
    onto the hip's ball in every camera and names the hip nowhere; the elbow's own ball is a spare blob in all
    three. The spares make a point: named as the hip, both joints would leap 300 mm where the run begins; named as
    the elbow (the elbow's views then the hip's), neither does. Where the names were right and only the hip's ball
    left unnamed, the spares are the hip's. Not where the spares lie beside the named joint's ball, nor where the
    user named the views."""
    from chromocap.core.camera import ring_layout
    from chromocap.core.labelling import SpareBlobs, name_twins_from_spares

    cams = ring_layout(560, aim_height_mm=950)
    elbow, hip = J["RELB"], J["RHIP"]
    frames = 10
    balls = np.full((frames, 12, 3), np.nan)
    balls[:, elbow] = [[5.0 * f, 0.0, 700.0] for f in range(frames)]

    def take(followed: int, apart_mm: float = 300.0, since: int = 3) -> tuple:
        """Frames `since` on: `followed` named on the ball of `elbow` or `hip` in every camera, the other ball
        spare."""
        near = balls.copy()
        near[:, hip] = near[:, elbow] + [0.0, apart_mm, 0.0]
        image = np.stack([np.stack([cam.project(near[f]) for f in range(frames)]) for cam in cams])  # (3, F, 12, 2)
        points = np.full((3, frames, 12, 2), np.nan)
        points[:, :since, [elbow, hip]] = image[:, :since, [elbow, hip]]
        points[:, since:, elbow] = image[:, since:, followed]
        left = hip if followed == elbow else elbow
        n = frames - since
        spares = [SpareBlobs(np.arange(since, frames), np.full(n, 5, np.uint8), image[c, since:, left],
                             np.full(n, 70.0), np.full(n, 5.0)) for c in range(3)]
        poses = near.copy()
        poses[since:, elbow] = near[since:, followed]
        poses[since:, hip] = np.nan
        per_view = (points, np.where(np.isfinite(points[..., 0]), 60, 0), np.full((3, frames, 12), 5.0),
                    points.copy())
        return per_view, spares, poses, image

    per_view, spares, poses, image = take(followed=hip)
    named_by_hand = np.zeros((3, frames, 12), bool)
    named_by_hand[1, 3:, elbow] = True
    assert name_twins_from_spares(cams, per_view, spares, {5: (elbow, hip)}, poses, named_by_hand) == 0
    per_view, spares, poses, image = take(followed=hip)
    assert name_twins_from_spares(cams, per_view, spares, {5: (elbow, hip)}, poses) == 3 * 7
    points, areas, radii, centroids = per_view
    assert np.allclose(points[:, 3:, elbow], image[:, 3:, elbow]) and np.allclose(points[:, 3:, hip], image[:, 3:, hip])
    assert np.isnan(centroids[:, 3:, elbow]).all() and areas[0, 3, hip] == 60 and areas[0, 3, elbow] == 70.0

    per_view, spares, poses, image = take(followed=elbow)  # named right, the hip's ball left unnamed
    assert name_twins_from_spares(cams, per_view, spares, {5: (elbow, hip)}, poses) == 3 * 7
    assert np.allclose(per_view[0][:, 3:, elbow], image[:, 3:, elbow])
    assert np.allclose(per_view[0][:, 3:, hip], image[:, 3:, hip])

    per_view, spares, poses, _ = take(followed=elbow, apart_mm=60.0)  # beside the elbow's: not another ball
    assert name_twins_from_spares(cams, per_view, spares, {5: (elbow, hip)}, poses) == 0
    per_view, spares, poses, _ = take(followed=hip)
    spares = spares[:1] + [SpareBlobs(*(np.zeros((0, *a.shape[1:]), a.dtype) for a in (
        spares[1].frames, spares[1].colours, spares[1].centres, spares[1].areas, spares[1].radii)))] * 2
    assert name_twins_from_spares(cams, per_view, spares, {5: (elbow, hip)}, poses) == 0  # one camera: no point

    # Named so from the first frame to the last, nothing beside to leap from: a typical adult's forearm, thigh and
    # hips tell (the elbow's ball 560 mm from the wrist's as the hip's).
    per_view, spares, poses, image = take(followed=hip, since=0)
    assert name_twins_from_spares(cams, per_view, spares, {5: (elbow, hip)}, poses) == 0
    per_view, spares, poses, image = take(followed=hip, since=0)
    poses[:, J["RWRI"]] = balls[:, elbow] + [0.0, -260.0, 0.0]
    poses[:, J["RKNE"]] = balls[:, hip] + [430.0, 0.0, 0.0]
    poses[:, J["LHIP"]] = balls[:, hip] + [0.0, 0.0, -250.0]
    assert name_twins_from_spares(cams, per_view, spares, {5: (elbow, hip)}, poses) == 3 * frames
    assert np.allclose(per_view[0][:, :, elbow], image[:, :, elbow])
    assert np.allclose(per_view[0][:, :, hip], image[:, :, hip])


def test_a_joint_named_on_two_balls_is_parted_where_one_view_pairs_with_a_spare():
    """A seated actor's elbow 250 mm from the hip of its colour. From frame 3 camera 0 sees both balls and camera 1
    one of them, and the tracker names the hip in both cameras, on two balls: a point several pixels from either
    view. Camera 1's view and camera 0's spare blob make a point within a hair: one ball. Where camera 1 sees the
    elbow, that ball is the elbow's (named as the hip it would leap 250 mm from frame 2 to 3), the hip keeping its
    view in camera 0; where camera 1 sees the hip, the spare is the hip's and the hip's view in camera 0 the
    elbow's. Not where the two views are of one ball, nor where the user named them."""
    from chromocap.core.camera import ring_layout
    from chromocap.core.labelling import SpareBlobs, part_mixed_pairs
    from chromocap.core.triangulation import triangulate

    cams = ring_layout(560, aim_height_mm=950)
    elbow, hip = J["RELB"], J["RHIP"]
    frames, since = 10, 3
    balls = np.full((frames, 12, 3), np.nan)
    balls[:, elbow] = [[5.0 * f, 0.0, 700.0] for f in range(frames)]
    balls[:, hip] = balls[:, elbow] + [0.0, 250.0, -100.0]
    image = np.stack([np.stack([cam.project(balls[f]) for f in range(frames)]) for cam in cams])  # (3, F, 12, 2)

    def take(seen_by_1: int) -> tuple:
        """Both joints named right in cameras 0 and 1 before `since`; from then on the hip named on camera 0's ball
        of the joint camera 1 does not see and on camera 1's `seen_by_1`, camera 0's ball of `seen_by_1` spare."""
        other = hip if seen_by_1 == elbow else elbow
        points = np.full((3, frames, 12, 2), np.nan)
        points[:2, :since, [elbow, hip]] = image[:2, :since, [elbow, hip]]
        points[0, since:, hip] = image[0, since:, other]
        points[1, since:, hip] = image[1, since:, seen_by_1]
        n = frames - since
        spares = [SpareBlobs(np.arange(since, frames), np.full(n, 5, np.uint8), image[0, since:, seen_by_1],
                             np.full(n, 70.0), np.full(n, 5.0))]
        spares += [SpareBlobs(*(np.zeros((0, *a.shape[1:]), a.dtype) for a in (
            spares[0].frames, spares[0].colours, spares[0].centres, spares[0].areas, spares[0].radii)))] * 2
        poses = balls.copy()
        poses[since:, elbow] = np.nan
        poses[:, hip] = triangulate(cams, points[:, :, hip], outlier_px=np.inf).points
        per_view = (points, np.where(np.isfinite(points[..., 0]), 60, 0), np.full((3, frames, 12), 5.0),
                    points.copy())
        return per_view, spares, poses

    per_view, spares, poses = take(seen_by_1=elbow)
    named_by_hand = np.zeros((3, frames, 12), bool)
    named_by_hand[1, since:, hip] = True
    assert part_mixed_pairs(cams, per_view, spares, {5: (elbow, hip)}, poses, named_by_hand) == []
    assert part_mixed_pairs(cams, per_view, spares, {5: (elbow, hip)}, poses) == [(hip, elbow, since, frames)]
    points, areas, radii, centroids = per_view
    assert np.allclose(points[:2, since:, elbow], image[:2, since:, elbow])  # camera 1's view and camera 0's spare
    assert np.allclose(points[0, since:, hip], image[0, since:, hip]) and np.isnan(points[1, since:, hip]).all()
    assert areas[0, since, elbow] == 70.0 and areas[1, since, elbow] == 60 and areas[1, since, hip] == 0
    assert np.isnan(centroids[0, since:, elbow]).all()

    per_view, spares, poses = take(seen_by_1=hip)
    assert part_mixed_pairs(cams, per_view, spares, {5: (elbow, hip)}, poses) == [(hip, elbow, since, frames)]
    points = per_view[0]
    assert np.allclose(points[:2, since:, hip], image[:2, since:, hip])  # the spare is the hip's
    assert np.allclose(points[0, since:, elbow], image[0, since:, elbow]) and np.isnan(points[1, since:, elbow]).all()

    per_view, spares, poses = take(seen_by_1=elbow)
    per_view[0][0, since:, hip] = image[0, since:, elbow]  # both views on the elbow's ball: one ball, nothing to part
    assert part_mixed_pairs(cams, per_view, spares, {5: (elbow, hip)}, poses) == []
