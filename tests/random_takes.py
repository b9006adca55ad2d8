"""Whole takes drawn at random, rig and all, for the tests and `bench/bench_rigs.py`.

`random_take(seed)` draws three or four cameras at uneven angles, distances and
heights, tilted and rolled, each with its own focal length, principal point and
lens distortion (one whose distortion grows steadily past the image's corners,
as a real lens's does); unsynchronised starts; a light from anywhere above, with
more or less ambient light and noise; a colour assignment (arm and leg joints
paired at random, or the default); one or two of the real motions chained from a
random frame, at a random facing, sometimes tipped over onto the floor or lying
from the start, sometimes travelling across the volume.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from chromocap.core.camera import Camera
from chromocap.core.csm import MarkerMotion, read_csm
from chromocap.core.skeleton import COLOURS
from chromocap.core.synth import RenderStyle, chain_takes, tip_over
from chromocap.session.demo import DemoSpec
from chromocap.session.session import default_markers
from tests.conftest import csm_sample

MOTIONS = ("skip", "sprint", "jog", "hoponeleg", "walk2falldown", "sit2stand")


def _lens_distortion(rng: np.random.Generator, corner_radius: float) -> np.ndarray:
    """(k1, k2, p1, p2, k3) of a lens whose distortion grows steadily out to beyond the image's corners
    (`corner_radius`, normalised): a real lens, whose every pixel has one ray."""
    while True:
        k1, k2 = rng.uniform(-0.3, 0.02), rng.uniform(-0.02, 0.1)
        radius = np.linspace(0, 2 * corner_radius, 400)
        distorted = radius * (1 + k1 * radius**2 + k2 * radius**4)
        beyond = distorted > 1.1 * corner_radius
        if beyond.any() and (np.diff(distorted[: np.argmax(beyond) + 1]) > 0).all():
            return np.array([k1, k2, rng.uniform(-0.002, 0.002), rng.uniform(-0.002, 0.002), 0.0])


def random_rig(rng: np.random.Generator) -> list[Camera]:
    """Three or four 640x480 cameras around the volume, none alike."""
    count = 3 if rng.random() < 0.8 else 4
    gaps = rng.uniform(0.7, 1.3, count)
    angles = rng.uniform(0, 360) + np.cumsum(np.concatenate([[0], gaps[:-1]])) * 360 / gaps.sum()
    cameras = []
    for i, angle in enumerate(np.deg2rad(angles)):
        radius, height = rng.uniform(2600, 4200), rng.uniform(700, 2400)
        # Long enough a lens that the actor fills much of the frame, short enough that a standing one fits.
        focal = rng.uniform(0.75, 1.0) * 240 * np.hypot(radius, height - 950) / 1200
        distortion = _lens_distortion(rng, np.hypot(320, 240) / focal)
        aim = [rng.uniform(-200, 200), rng.uniform(-200, 200), rng.uniform(800, 1100)]
        camera = Camera.looking_at(f"cam{i + 1}", [radius * np.cos(angle), radius * np.sin(angle), height], aim,
                                   focal, (640, 480), distortion, roll_deg=rng.uniform(-4, 4))
        matrix = camera.matrix.copy()
        matrix[0, 2] += rng.uniform(-15, 15)
        matrix[1, 2] += rng.uniform(-15, 15)
        cameras.append(replace(camera, matrix=matrix))
    return cameras


def random_motion(rng: np.random.Generator, frames: int) -> tuple[MarkerMotion, str, np.ndarray | None]:
    """(motion ready to film, words saying what it is, its path across the volume or None)."""
    names = list(rng.choice(MOTIONS, size=1 if rng.random() < 0.6 else 2, replace=False))
    takes = []
    for name in names:
        take = read_csm(csm_sample(f"{name}.csm"))
        start = int(rng.integers(1, max(2, len(take.frames) // 2)))
        takes.append(MarkerMotion(take.markers, take.frames[start:], take.points[start:], take.rate))
    # One facing for every take chained: the frames blending two facings would pass the body through itself.
    motion = chain_takes(takes, frames, facings_deg=[rng.uniform(0, 360, len(takes))[0]] * len(takes))
    words = "+".join(names)
    draw = rng.random()
    if draw < 0.15:
        motion = tip_over(motion, start=0, duration=1, axis_deg=rng.uniform(0, 360))
        words += " lying"
    elif draw < 0.35:
        motion = tip_over(motion, start=int(rng.integers(10, frames - 30)), duration=int(rng.integers(10, 30)),
                          axis_deg=rng.uniform(0, 360))
        words += " falling"
    path = None
    if rng.random() < 0.3:
        t = np.arange(frames) / 30.0
        reach, period = rng.uniform(500, 1500), rng.uniform(4, 10)
        heading = rng.uniform(0, 2 * np.pi)
        along = reach * np.sin(2 * np.pi * t / period + rng.uniform(0, 2 * np.pi))
        path = np.stack([along * np.cos(heading), along * np.sin(heading), 0 * t], axis=-1)
        words += f" across {2 * reach / 1000:.1f} m"
    return motion, words, path


def random_take(seed: int, frames: int = 90) -> tuple[DemoSpec, str]:
    """(DemoSpec, words) of the take drawn by `seed`."""
    rng = np.random.default_rng(10_000 + seed)
    cameras = random_rig(rng)
    motion, words, path = random_motion(rng, frames)
    markers = random_pairing(seed)[0] if rng.random() < 0.7 else default_markers()
    offsets = tuple(int(v) for v in rng.integers(-12, 13, len(cameras)))
    light = (rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0.2, 1.0))
    style = RenderStyle(light_direction=light, ambient=rng.uniform(0.25, 0.45), noise_sigma=rng.uniform(1.5, 4.0),
                        blur_sigma=rng.uniform(0.5, 1.1))
    spec = DemoSpec(frames=frames, motion=motion, cameras=cameras, offsets=offsets, markers=markers, style=style,
                    seed=seed, travel_mm=path)
    return spec, f"{words}, {len(cameras)} cameras"


ARM = ("LSHO", "LELB", "LWRI", "RSHO", "RELB", "RWRI")
LEG = ("LHIP", "LKNE", "LANK", "RHIP", "RKNE", "RANK")


def random_pairing(seed: int) -> tuple[dict[str, str], float]:
    """A colour per arm joint and the leg joint drawn to share it, and a facing in degrees."""
    rng = np.random.default_rng(seed)
    legs = list(LEG)
    rng.shuffle(legs)
    colours = list(COLOURS)
    rng.shuffle(colours)
    markers = {}
    for colour, arm, leg in zip(colours, ARM, legs, strict=True):
        markers[arm] = markers[leg] = colour
    return markers, float(rng.uniform(0, 360))

