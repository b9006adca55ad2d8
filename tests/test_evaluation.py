"""The scorer the accuracy tests and benchmarks rely on."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from tests.evaluation import score

WRIST, HIP = 2, 6


def one_view(named: int, visible_wrist: float, visible_hip: float, wrist: int = WRIST) -> float:
    """Label accuracy of one camera's one view, named `named`, 1.5 px from the wrist's true centre and 0.6 px
    from the hip's (the two of one colour), the wrist and hip seen to the given shares."""
    pixels = np.full((1, 1, 12, 2), np.nan)
    pixels[0, 0, :] = np.arange(12)[:, None] * 100.0  # the other balls far away
    pixels[0, 0, wrist] = [300.0, 200.0]
    pixels[0, 0, HIP] = [302.1, 200.0]
    visible = np.ones((1, 1, 12))
    visible[0, 0, wrist], visible[0, 0, HIP] = visible_wrist, visible_hip
    truth = SimpleNamespace(pixels=pixels, visible=visible, balls=np.zeros((1, 12, 3)))
    points = np.full((1, 12, 2), np.nan)
    points[0, named] = [301.5, 200.0]
    result = SimpleNamespace(track=SimpleNamespace(joints=np.zeros((1, 12, 3))), measured=np.ones((1, 12), bool),
                             cameras=[SimpleNamespace(points=points)])
    colours = np.arange(12)
    colours[HIP] = colours[wrist]
    return score(result, truth, colours).label_accuracy


def test_a_view_is_right_on_the_nearest_ball_of_its_colour_or_in_front_of_a_hidden_twin():
    assert one_view(HIP, 1.0, 1.0) == 1.0  # the nearer ball
    assert one_view(WRIST, 1.0, 1.0) == 0.0
    # The hip hidden behind the wrist makes no blob of its own: the blob is the wrist's.
    assert one_view(WRIST, 1.0, 0.1) == 1.0
    assert one_view(HIP, 1.0, 0.1) == 0.0
    assert one_view(WRIST, 0.1, 1.0) == 0.0


def test_where_neither_ball_of_a_colour_is_seen_a_view_is_right_on_the_nearer():
    """Both mostly hidden, no seen ball stands in front: the view is the nearer ball's, whichever joint the colour's
    first is (`np.argmin` over none seen gives joint 0, which once won whenever it was the twin)."""
    assert one_view(HIP, 0.4, 0.4) == 1.0
    assert one_view(HIP, 0.4, 0.4, wrist=0) == 1.0
    assert one_view(0, 0.4, 0.4, wrist=0) == 0.0
