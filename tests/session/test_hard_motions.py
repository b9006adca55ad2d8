"""Joint identity beyond upright poses (issue 4): real motions, including a fall.

On renders of the real sit-to-stand and hop-on-one-leg takes, of a walk
tipped over until the actor lies on the floor, of a take lying from its first
frame, and of a jog across the whole thesis ring (near one camera, out of
another's view): >= 99.5 % of detections labelled right, no identity swap
longer than one frame (a few where two balls of a colour touch), >= 99 % of joint-frames
visible in >= 2 cameras triangulated, RMS <= 6 mm. The thesis rule
(`labelling="paper"`) is kept for comparison and fails lying down.
"""

from __future__ import annotations

import numpy as np
import pytest

from chromocap.core.camera import PRESET_RIGS, ring_layout
from chromocap.core.csm import read_csm
from chromocap.core.skeleton import COLOURS, JOINTS
from chromocap.core.synth import drop_reference_pose, place_in_volume, tip_over
from chromocap.paths import demo_motion_path
from chromocap.session.demo import DemoSpec, GroundTruth, write_demo_session
from chromocap.session.processing import open_session, process_session
from tests.conftest import csm_sample
from tests.evaluation import Score, score
from tests.random_takes import random_pairing
from tests.session.test_accuracy import MIXED_MARKERS


def fall_motion():
    walk = place_in_volume(drop_reference_pose(read_csm(csm_sample("walk2falldown.csm"))))
    return tip_over(walk, start=20, duration=25, axis_deg=90)


def across_the_volume(frames: int) -> DemoSpec:
    """A jog back and forth across the thesis ring, whose long lenses never show the feet: the actor comes
    within 1.2 m of camera 1 (leaving its frame at the top and bottom), passes out of another's view and back."""
    t = np.arange(frames) / 30.0
    path = np.stack([1800 * np.sin(2 * np.pi * t / 10.0), 600 * np.sin(2 * np.pi * t / 7.0), 0 * t], axis=-1)
    rig = PRESET_RIGS["thesis"]
    cameras = ring_layout(rig.focal_px, count=rig.count, radius_mm=rig.radius_mm, height_mm=rig.height_mm,
                          aim_height_mm=rig.aim_height_mm, distortion=np.array([-0.1, 0.02, 0, 0, 0]))
    return DemoSpec(frames=frames, motion=read_csm(csm_sample("jog.csm")), cameras=cameras, offsets=(0, 0, 0),
                    travel_mm=path, seed=5)


def lying_from_the_start() -> DemoSpec:
    walk = place_in_volume(drop_reference_pose(read_csm(csm_sample("walk2falldown.csm"))))
    return DemoSpec(frames=110, motion=tip_over(walk, start=0, duration=1, axis_deg=90), seed=8)


PAIRS_A = {"LSHO": "green", "RKNE": "green", "LELB": "cyan", "LHIP": "cyan", "LWRI": "magenta", "LANK": "magenta",
           "RSHO": "blue", "LKNE": "blue", "RELB": "red", "RANK": "red", "RWRI": "yellow", "RHIP": "yellow"}
"""A random pairing of arm and leg joints: a wrist and the hip beside it share a colour, and a shoulder a knee."""
PAIRS_B = {"LSHO": "green", "RHIP": "green", "LELB": "red", "RANK": "red", "LWRI": "blue", "LANK": "blue",
           "RSHO": "cyan", "RKNE": "cyan", "RELB": "yellow", "LHIP": "yellow", "RWRI": "magenta", "LKNE": "magenta"}
"""Another: an elbow and a hip share a colour, and a wrist and a knee."""
PAIRS_C = {"LSHO": "cyan", "LANK": "cyan", "LELB": "magenta", "RANK": "magenta", "LWRI": "red", "RKNE": "red",
           "RSHO": "green", "LKNE": "green", "RELB": "yellow", "RHIP": "yellow", "RWRI": "blue", "LHIP": "blue"}
"""A third: an elbow and the hip below it, a wrist and the other hip."""
PAIRS_D = {"LSHO": "yellow", "LKNE": "yellow", "LELB": "red", "LANK": "red", "LWRI": "blue", "LHIP": "blue",
           "RSHO": "green", "RANK": "green", "RELB": "magenta", "RKNE": "magenta", "RWRI": "cyan", "RHIP": "cyan"}
"""A fourth: each wrist and the hip beside it."""
PAIRS_E = {"LSHO": "cyan", "LHIP": "cyan", "LELB": "magenta", "RHIP": "magenta", "LWRI": "red", "RANK": "red",
           "RSHO": "yellow", "LKNE": "yellow", "RELB": "green", "LANK": "green", "RWRI": "blue", "RKNE": "blue"}
"""A fifth: a knee and the other shoulder."""
PAIRS_F = {"LSHO": "cyan", "RHIP": "cyan", "LELB": "green", "RANK": "green", "LWRI": "magenta", "LANK": "magenta",
           "RSHO": "blue", "RKNE": "blue", "RELB": "yellow", "LHIP": "yellow", "RWRI": "red", "LKNE": "red"}
"""A sixth: a shoulder and the other hip."""
PAIRS_G = {"LSHO": "green", "LKNE": "green", "LELB": "yellow", "RHIP": "yellow", "LWRI": "magenta", "LANK": "magenta",
           "RSHO": "red", "RANK": "red", "RELB": "cyan", "RKNE": "cyan", "RWRI": "blue", "LHIP": "blue"}
"""A seventh: a wrist and the other hip."""
PAIRS_H = {"LSHO": "red", "LHIP": "red", "LELB": "blue", "RKNE": "blue", "LWRI": "magenta", "LKNE": "magenta",
           "RSHO": "yellow", "RANK": "yellow", "RELB": "cyan", "RHIP": "cyan", "RWRI": "green", "LANK": "green"}
"""An eighth: an elbow and the hip below it, a shoulder and the hip below it."""
PAIRS_I = {"LSHO": "blue", "RANK": "blue", "LELB": "red", "LANK": "red", "LWRI": "magenta", "LKNE": "magenta",
           "RSHO": "yellow", "RHIP": "yellow", "RELB": "cyan", "RKNE": "cyan", "RWRI": "green", "LHIP": "green"}
"""A ninth: a shoulder and the other ankle."""
PAIRS_J = {"LSHO": "yellow", "RKNE": "yellow", "LELB": "blue", "LHIP": "blue", "LWRI": "green", "RHIP": "green",
           "RSHO": "red", "LKNE": "red", "RELB": "cyan", "LANK": "cyan", "RWRI": "magenta", "RANK": "magenta"}
"""A tenth: a wrist and the other hip, an elbow and the hip below it."""
PAIRS_K = {"LSHO": "magenta", "RKNE": "magenta", "LELB": "yellow", "LANK": "yellow", "LWRI": "blue", "LKNE": "blue",
           "RSHO": "red", "LHIP": "red", "RELB": "cyan", "RANK": "cyan", "RWRI": "green", "RHIP": "green"}
"""An eleventh: an elbow and the ankle below it, a wrist and the hip beside it."""
PAIRS_L = {"LSHO": "green", "LKNE": "green", "LELB": "red", "LANK": "red", "LWRI": "magenta", "LHIP": "magenta",
           "RSHO": "cyan", "RKNE": "cyan", "RELB": "blue", "RHIP": "blue", "RWRI": "yellow", "RANK": "yellow"}
"""A twelfth: a wrist and the hip beside it, an elbow and the other hip."""


def take(name: str, frames: int, markers: dict[str, str], seed: int, facing_deg: float) -> DemoSpec:
    return DemoSpec(frames=frames, motion=read_csm(csm_sample(name)), markers=markers, seed=seed,
                    facing_deg=facing_deg)


def sweep_take(motion: str, seed: int) -> DemoSpec:
    """Take `seed` of `motion` in the pairing sweeps (`bench/bench_pairings.py`)."""
    markers, facing = random_pairing(seed)
    return take(f"{motion}.csm", 90, markers, seed, facing)


MOTIONS = {
    "sit to stand": lambda: DemoSpec(frames=150, motion=read_csm(demo_motion_path("sit2stand")), seed=11),
    # Seated with the hands in the lap, each wrist beside the hip it shares a colour with, and only two
    # cameras seeing either: a wrong pairing of their blobs agrees as well as the right one.
    "sitting, hands in the lap": lambda: DemoSpec(frames=60, motion=read_csm(demo_motion_path("sit2stand")),
                                                  markers=MIXED_MARKERS, seed=21),
    "hop on one leg": lambda: DemoSpec(frames=64, motion=read_csm(csm_sample("hoponeleg.csm")), seed=12),
    "fall and lie": lambda: DemoSpec(frames=110, motion=fall_motion(), seed=13),
    "lying from the start": lying_from_the_start,
    # Found by a sweep of random pairings: the first frame named a lone ball by its height (a skip's raised
    # knee, a sprinter's wrist over the hip), and the skeleton, which knew better, was not heard.
    "sprint, a wrist paired with the hip beside it": lambda: take("sprint.csm", 60, PAIRS_A, 1, 147.0),
    "skip, a shoulder paired with a knee": lambda: take("skip.csm", 60, PAIRS_A, 1, 147.0),
    "standing pose, an elbow paired with a hip": lambda: take("meshpose.csm", 45, PAIRS_B, 2, 20.0),
    # A wrong wrist/hip naming made the elbow/hip pair look steadier swapped: swaps are now taken one at a time.
    "hop, an elbow paired with the hip below it": lambda: take("hoponeleg.csm", 60, PAIRS_C, 3, 172.0),
    "across the volume": lambda: across_the_volume(200),
    # Rising, a hip hidden from all but one camera was found again on the rays of the wrist beside it for four
    # frames, 150 mm from where its own path went on (RMS 9.6 mm): the run that breaks off is dropped.
    "sit to stand, a hip found on its wrist's rays": lambda: take("sit2stand.csm", 90, PAIRS_D, 4, 313.7886987075563),
    # Seated from the first frame, the knee was named on the ball of the shoulder it shares a colour with for 24
    # frames (96.96 % right): the run breaks off the knee's own with a 930 mm jump, and is dropped.
    "sit to stand, a knee on its shoulder's ball": lambda: take("sit2stand.csm", 90, PAIRS_E, 8, 157.63747432420757),
    # Seated from the first frame, a shoulder was followed as the hip of its colour for 17 frames (97.6 % right),
    # no neighbour of the hip seen to judge it by: named the shoulder, its upper arm is the actor's own length.
    "sit to stand, a shoulder followed as its hip": lambda: take("sit2stand.csm", 90, PAIRS_F, 9, 309.7417137058385),
    # Seated, a wrist resting on the thigh was followed as the other hip for the first 51 frames (95.2 % right,
    # RMS 17 mm), the hip and the elbow hidden: named the hip, each of its segments refuses the name.
    "sit to stand, a wrist followed as the other hip": lambda: take("sit2stand.csm", 90, PAIRS_G, 12,
                                                                    82.99484877236614),
    # Two cameras alone saw an elbow and the hip below it, and one gave each the other's blob from the third
    # frame to the end (92.9 % right, RMS 70 mm): both pairings agree, but the wrong one's segments wander.
    "walk and fall, one camera's elbow and hip swapped throughout": lambda: take("walk2falldown.csm", 90, PAIRS_H,
                                                                                  20, 35.62800329467145),
    # A shoulder and the ankle of its colour looked far steadier swapped, and the whole take was named with the
    # ankle at shoulder height (80.7 % right, RMS 646 mm): upright, the heights say which is which.
    "hop, a shoulder and the other ankle": lambda: take("hoponeleg.csm", 90, PAIRS_I, 24, 31.114965956750304),
    # Seated, a wrist in the lap was followed as the other hip for 77 frames, and the elbow as the hip below it
    # (74 % right, RMS 150 mm); this actor's thighs stretch 40 % as the hips bend, so the segment lengths could
    # not tell, but the hip line twisted to the forearm's: no human's trunk, swapped back a square one.
    "sit to stand, a wrist followed as the other hip, twisting the trunk": lambda: take(
        "sit2stand.csm", 90, PAIRS_J, 14, 274.4328321112296),
    # The elbow swung past the hip of its colour, which was followed on the elbow's ball for six frames while the
    # elbow was lost, with no fresh naming to start a run there (99.29 % right): two handovers bracket it.
    "hop, a hip followed on the elbow swinging past it": lambda: take("hoponeleg.csm", 90, PAIRS_J, 14,
                                                                      274.4328321112296),
    # Seated, the elbow was followed as the ankle of its colour for 47 frames, the ankle hidden, and this actor's
    # elbow sat a shin's length from the knee (90.8 % right, RMS 178 mm); as the ankle came into view the tracker
    # named both afresh, right, the elbow's ball going on under its own name: the later names stand.
    "sit to stand, an elbow followed as its ankle until the ankle shows": lambda: take(
        "sit2stand.csm", 90, PAIRS_K, 19, 112.19955041657539),
    # Jogging, the wrist held above the hip beside it was named the hip from the first frame (95.3 % right, RMS
    # 27 mm); the hip ball, named the wrist, was hidden from two cameras for most of the run, too often to judge
    # the run whole and too seldom for a lone ball: judged on the frames that see both, then its first frames.
    "jog, a wrist held above the hip beside it": lambda: take("jog.csm", 90, PAIRS_L, 57, 261.4821968700818),
    # The same jog under other camera noise (seeds 59 and 63 of 57-63): the wrist passed over the hip in one camera's
    # image, whose following took each onto the other's ball for the next 14 frames; the one other camera that
    # saw them kept them, and the whole run was swapped in every camera (98.8 % right, RMS 9.9 mm). The first
    # camera's views disagree with the other's as named and agree exchanged: swapped there alone.
    "jog, a wrist passing over the hip in one camera": lambda: take("jog.csm", 90, PAIRS_L, 59, 261.4821968700818),
    # Seated, the two cameras that see a wrist and the hip beside it both followed each onto the other's ball:
    # exchanged in one camera alone the segments come out far steadier than as named, but steadier still
    # exchanged in both, the whole run (a one-camera exchange, judged first, took it to 99.47 %).
    "sit to stand, a wrist and its hip followed swapped by both cameras that see them": lambda: sweep_take(
        "sit2stand", 71),
}


@pytest.fixture(scope="module", params=sorted(MOTIONS))
def hard_session(request, tmp_path_factory):
    spec = MOTIONS[request.param]()
    return request.param, write_demo_session(tmp_path_factory.mktemp("hard"), spec)


LONGEST_SWAP = {"sit to stand, a hip found on its wrist's rays": 2,
                "sit to stand, a wrist followed as the other hip, twisting the trunk": 5}
"""Takes allowed a longer swap than one frame. The hip on its wrist's rays: where a hip and the wrist of its
colour touch in one camera's image, the hip's view sits 4 px off its ball, nearer the wrist's centre, for two
frames (99.9 % right). The twisting trunk: rising, the second camera sees the hip and the elbow of its colour
6 px apart, each partly hidden, and names the hip on the one blob they make for five frames, its centre 4-6 px
off the hip's ball and nearer the elbow's (99.7 % right)."""


COMPLETENESS = {"sit to stand, a shoulder followed as its hip": 0.96}
"""Takes allowed fewer than 99 % of the joint-frames two cameras see triangulated. The shoulder followed as its
hip: named again as the shoulder, the seated hip it was taken for stays unknown where one camera alone sees it
(96.7 %, every label right). (Hands in the lap, 98.1 % before `relabel.odd_camera_runs`, is now 99.9 %; the knee
on its shoulder's ball, 97.2 % at first, now 100 %.)"""


def evaluate(session, labelling: str) -> Score:
    opened = open_session(session)
    result = process_session(opened, labelling=labelling)
    colours = np.array([COLOURS.index(session.markers[j]) + 1 for j in JOINTS])
    return score(result, GroundTruth.load(session.folder), colours, cameras=opened.cameras)


def test_tracking_keeps_identity_through_hard_motions(hard_session, report):
    name, session = hard_session
    result = evaluate(session, "tracking")
    report(f"{name}: {result.summary()}")
    assert result.label_accuracy >= 0.995
    assert result.longest_swap <= LONGEST_SWAP.get(name, 1)
    assert result.recall >= 0.95  # balls seen by one camera alone are followed in its image
    assert result.completeness >= COMPLETENESS.get(name, 0.99)
    assert result.rms_mm <= 6.0


@pytest.mark.parametrize("hard_session", ["fall and lie", "lying from the start"], indirect=True)
def test_thesis_rule_is_still_available_and_fails_lying_down(hard_session, report):
    """The thesis rule against tracking on every take: `python bench/bench_hard_motions.py`."""
    name, session = hard_session
    result = evaluate(session, "paper")
    report(f"{name} (thesis rule): {result.summary()}")
    assert result.label_accuracy < 0.9 and result.longest_swap > 10


SIDE_PAIRS = {"LSHO": "red", "RKNE": "red", "LELB": "yellow", "RANK": "yellow", "LWRI": "green", "LHIP": "green",
              "RSHO": "cyan", "LKNE": "cyan", "RELB": "blue", "LANK": "blue", "RWRI": "magenta", "RHIP": "magenta"}
"""Each wrist shares a colour with the hip beside it: seated, a camera sees the two balls touch as one blob."""


@pytest.fixture(scope="module")
def side_pairs_session(tmp_path_factory):
    spec = DemoSpec(frames=60, motion=read_csm(demo_motion_path("sit2stand")), markers=SIDE_PAIRS, seed=21)
    return write_demo_session(tmp_path_factory.mktemp("side-pairs"), spec)


def test_two_touching_balls_of_one_colour_are_split_and_both_named(side_pairs_session, report):
    """Where a wrist and the hip beside it make one blob in a camera, the blob is split into the two balls
    and each is named from its own part: both views are kept, near where the balls are."""
    from chromocap.core.split import SPLIT
    from chromocap.core.tracking import MERGED

    opened = open_session(side_pairs_session)
    result = process_session(opened)
    truth = GroundTruth.load(side_pairs_session.folder)
    colours = np.array([COLOURS.index(side_pairs_session.markers[j]) + 1 for j in JOINTS])
    scored = score(result, truth, colours, cameras=opened.cameras)
    report(f"sitting, wrists paired with the hips beside them: {scored.summary()}")
    flags = np.stack([t.flags for t in result.cameras])
    split = (flags & SPLIT) > 0
    assert split.sum() >= 2
    assert not (split & ((flags & MERGED) > 0)).any()
    points = np.stack([t.points for t in result.cameras])
    error = np.linalg.norm(points[split] - truth.pixels[split], axis=-1)
    assert error.max() < 1.5, error  # the blob's own centre lies several pixels from either ball
    assert scored.label_accuracy >= 0.995 and scored.recall >= 0.99 and scored.rms_mm <= 3.5
