"""Benchmark: joint identity under random colour pairings, over the real motions.

For each of the CSM takes kept with the tests and each seed, pairs the six arm
joints with the six leg joints at random (one colour per pair, as SPEC 1.3
allows), turns the actor to a random facing, renders a 90-frame demo session
(made once, under the system's temporary folder) and processes it. Prints one
line per take (RMS, share triangulated, detections labelled right, longest
swap, recall) and how many takes reach 99.5 % labelled right.

Asserts nothing: the hard cases found here go into tests/session/test_hard_motions.py.

    python bench/bench_pairings.py [--seeds 1 2 3 4] [--motions skip sprint ...] [--frames 90]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # tests.evaluation scores the takes, tests.random_takes pairs the colours

MOTIONS = ("skip", "sprint", "meshpose", "jog", "hoponeleg", "walk2falldown", "sit2stand")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4])
    parser.add_argument("--motions", nargs="+", default=list(MOTIONS))
    parser.add_argument("--frames", type=int, default=90)
    args = parser.parse_args()

    from tests.conftest import csm_sample
    from tests.evaluation import score
    from tests.random_takes import random_pairing

    from chromocap.core.csm import read_csm
    from chromocap.core.skeleton import COLOURS, JOINTS
    from chromocap.session.demo import DemoSpec, GroundTruth, write_demo_session
    from chromocap.session.processing import open_session, process_session
    from chromocap.session.session import load_session

    right = 0
    takes = 0
    for motion in args.motions:
        for seed in args.seeds:
            markers, facing = random_pairing(seed)
            folder = Path(tempfile.gettempdir()) / f"chromocap-bench-pairings-{motion}-{seed}-{args.frames}"
            if not (folder / "session.toml").exists():
                write_demo_session(folder, DemoSpec(frames=args.frames, motion=read_csm(csm_sample(f"{motion}.csm")),
                                                    markers=markers, seed=seed, facing_deg=facing))
            session = load_session(folder)
            opened = open_session(session)
            result = process_session(opened)
            colours = np.array([COLOURS.index(session.markers[j]) + 1 for j in JOINTS])
            found = score(result, GroundTruth.load(folder), colours, cameras=opened.cameras)
            takes += 1
            right += found.label_accuracy >= 0.995
            doubts = sorted({w.split(":")[0] for w in result.warnings})
            print(f"{motion:>14} seed {seed}: {found.summary()}{'; warned: ' + ', '.join(doubts) if doubts else ''}",
                  flush=True)
    print(f"{right} of {takes} takes have at least 99.5 % of detections labelled right")


if __name__ == "__main__":
    main()
