"""Joint identity on takes drawn at random (`tests.random_takes`: rig, lenses, colour pairs, motions) that
once failed, each with what it must still reach (issue 11). Apart from `test_hard_motions.py` so that the
two test processes share the suite's longest files evenly."""

from __future__ import annotations

import pytest

from chromocap.session.demo import write_demo_session
from tests.random_takes import random_take
from tests.session.test_hard_motions import evaluate

RANDOM_TAKES = {
    # Three uneven, tilted, distorted cameras, the actor jogging 2.6 m back and forth and falling. Lying, heights
    # no longer tell a colour's joints apart: elbows and knees lost and found again were named by the upright rule
    # against their segments (98.96 % right); the skeleton now overrules it by a smaller margin. As the right wrist
    # strikes the floor, cameras 1 and 3 nearly in line, camera 2's view of it was the hip's ball of its colour in
    # front of it, which either of theirs agrees with: two frames 72.8 and 60 mm off (RMS 6.12 mm); camera 1's blob
    # that makes the point on the path now takes that view's place (`relabel.repaired_pairings`: 4.98 mm).
    40: {"words": "jog falling across 2.6 m", "swap": 4, "recall": 0.94, "rms": 5.3},
    # A walk into a sit-to-stand, an elbow and the hip beside it of one colour; seated, two cameras alone see
    # both, and one followed each onto the other's ball. Either camera's pairing meets the other's within 2 px;
    # the whole run was swapped in both cameras, which only exchanged the wrong points (91.8 % right, RMS 57 mm):
    # the one camera's exchange, far steadier, is now judged first.
    31: {"words": "walk2falldown+sit2stand", "swap": 3, "recall": 0.97, "rms": 3.4},
    # A sprint ending in a fall, lying: a lone ball near where the wrist was five frames before was named the
    # ankle of its colour, last seen far off, its height nearer an ankle's standing height (89.7 % right, RMS
    # 155 mm; 97.4 % once the skeleton overruled the upright reading more easily); the likeliest naming from
    # where the joints were last known now comes first.
    80: {"words": "sprint falling", "swap": 2, "recall": 0.96, "rms": 3.8},
    # A walk into a fall, then lying and sitting up while travelling 2.2 m, one camera far off. Found lying with
    # its left side unknown, a green ball at the ankle was named as the wrist, which nothing near it denied, and
    # the whole side was named upside down from it (72.5 % right, RMS 273 mm): a wrist cannot be 1.4 m from the
    # other shoulder, and the reach between joints now tells. An elbow given a knee's ball by two cameras, its
    # shoulder unseen and its wrist an end joint, was then blamed on neither segment end (RMS 10.5 mm, worst
    # 167 mm); both are blamed now, and the elbow's path tells (RMS 4.6 mm as this take is drawn).
    10: {"words": "walk2falldown+sit2stand lying across 2.2 m", "swap": 3, "recall": 0.9, "rms": 4.0},
    # A skip, the right elbow and hip of one colour: one camera followed the elbow onto the hip's ball for 14
    # frames, the hip seen by no second camera. Its three segments, unmeasured either way, held the exchange in
    # that camera too near the misfit as named (98.47 % right, RMS 34.6 mm); they are now left out of both.
    100: {"words": "skip", "swap": 2, "recall": 0.96, "rms": 3.2},
    # A jog into a fall, the right wrist and left hip of one colour, the right shoulder and left knee of
    # another: the first frames named the wrist and hip each other's, and one camera the knee at the shoulder's
    # ball, all fitting the segments, and the wrong names came back late in the fall (98.13 % right, RMS
    # 22 mm); joints out of their standing order now cost misfit where the actor does not lie.
    158: {"words": "jog+walk2falldown", "swap": 3, "recall": 0.96, "rms": 3.3},
    # A sit-to-stand lying: one camera named the shoulder's ball as the hip of its colour, whose own ball it could
    # not see, and its view met the hip's other view by chance; the tracker followed the hip there for 33 frames
    # (250-370 mm off; 97.39 % right, RMS 48.8 mm). A third camera's view of the hip, left unnamed, pairs with that
    # other view, and the first camera's with the shoulder's: the run is the shoulder's there
    # (`relabel.twin_explained_runs`: 2.54 mm).
    247: {"words": "sit2stand lying", "swap": 2, "recall": 0.94, "rms": 3.0},
    # A sprint into a fall: the elbow, lost behind the body, was followed as the hip of its colour for seven frames
    # (210-320 mm off; 98.89 % right), the hip's own ball found again a frame after, far off, and the elbow two
    # frames later near where the hip's track let go (`tracking.HANDOVER_RETURN_FRAMES`: 99.90 %).
    214: {"words": "sprint falling", "swap": 2, "recall": 0.96, "rms": 4.2},
    # A hop chained into a sprint, lying from the first frame, each colour an arm and a leg joint: named upside
    # down, four colours to the end and two until named right again midway, a wrist at the ankle's ball 1.3 m off
    # for 45 frames (90.58 % right, RMS 105 mm). The stretches from the first frame to each fresh naming tell those
    # two (`tracking.misproportioned_beginnings`: 99.90 %).
    299: {"words": "hoponeleg+sprint lying", "swap": 2, "recall": 0.91, "rms": 3.1},
}
"""Takes drawn by `tests.random_takes` (by seed) that once failed, with what each must reach beyond 99.5 %
labelled right (the farther cameras' shorter lenses see balls of 8-10 px: their RMS is higher). The RMS bounds
hold the partly hidden balls' centres (`silhouette.fit_hidden_outlines`: without that fit, rig 40 took 7.8 mm) and
the points their views pin down loosely steadied by their paths (`cleanup.steady`): without it the six take 3.80,
3.21, 7.11, 3.52, 2.93 and 3.22 mm (rig 40 over its bound); with it 3.56, 2.97, 6.12, 3.40, 2.78 and 2.89 (and rig
40 4.98 with its pairings repaired; rig 158, chained, 3.10 since the blend between its two recordings keeps the
body's segments, `synth.chain_takes`)."""


@pytest.mark.parametrize("seed", sorted(RANDOM_TAKES))
def test_takes_on_random_rigs_keep_their_names(seed, tmp_path, report):
    spec, words = random_take(seed)
    wanted = RANDOM_TAKES[seed]
    assert words.startswith(wanted["words"])
    result = evaluate(write_demo_session(tmp_path, spec), "tracking")
    report(f"random rig {seed}, {words}: {result.summary()}")
    assert result.label_accuracy >= 0.995
    assert result.longest_swap <= wanted["swap"]
    assert result.recall >= wanted["recall"]
    assert result.rms_mm <= wanted["rms"]
