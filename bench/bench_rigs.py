"""Benchmark: accuracy and identity on takes drawn at random, rig and all (`tests/random_takes.py`).

Each seed's take is rendered once (under the system's temporary folder) and
processed; one line per take says what was drawn, how it scored and what the
warnings were about, and the last line sums up.

Asserts nothing: the hard cases found here go into tests/session/test_hard_motions.py.

    python bench/bench_rigs.py [--seeds 1 2 3 4] [--frames 90]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # tests.evaluation scores the takes, tests.random_takes draws them


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4])
    parser.add_argument("--frames", type=int, default=90)
    args = parser.parse_args()

    from tests.evaluation import score
    from tests.random_takes import random_take

    from chromocap.core.skeleton import COLOURS, JOINTS
    from chromocap.session.demo import GroundTruth, write_demo_session
    from chromocap.session.processing import open_session, process_session
    from chromocap.session.session import load_session

    scores = []
    for seed in args.seeds:
        spec, words = random_take(seed, args.frames)
        folder = Path(tempfile.gettempdir()) / f"chromocap-bench-rigs-{seed}-{args.frames}"
        if not (folder / "session.toml").exists():
            write_demo_session(folder, spec)
        session = load_session(folder)
        opened = open_session(session)
        result = process_session(opened)
        colours = np.array([COLOURS.index(session.markers[j]) + 1 for j in JOINTS])
        found = score(result, GroundTruth.load(folder), colours, cameras=opened.cameras)
        scores.append(found)
        doubts = sorted({w.split(":")[0] for w in result.warnings})
        print(f"seed {seed:>4} ({words}): {found.summary()}{'; warned: ' + ', '.join(doubts) if doubts else ''}",
              flush=True)
    rms = np.array([s.rms_mm for s in scores])
    print(f"{sum(s.label_accuracy >= 0.995 for s in scores)} of {len(scores)} takes have at least 99.5 % of "
          f"detections labelled right; RMS median {np.median(rms):.2f} mm, worst {rms.max():.2f} mm; recall median "
          f"{100 * np.median([s.recall for s in scores]):.1f} %, lowest {100 * min(s.recall for s in scores):.1f} %")


if __name__ == "__main__":
    main()
