"""Benchmark: the thesis rule against tracking on every hard-motion take of the tests.

Renders each take of `tests/session/test_hard_motions.py` (under the system's temporary folder, made once)
and processes it with both labellings, printing one line each (RMS, share triangulated, detections labelled
right, longest swap, recall): the figures of the README's table. The tests assert tracking's; of the thesis
rule's, only that it fails lying down.

    python bench/bench_hard_motions.py [--takes NAME ...]
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the takes and their scoring live with the tests


def main() -> None:
    from tests.session.test_hard_motions import MOTIONS, evaluate

    from chromocap.session.demo import write_demo_session
    from chromocap.session.session import load_session

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--takes", nargs="+", default=sorted(MOTIONS), choices=sorted(MOTIONS), metavar="NAME")
    args = parser.parse_args()
    for name in args.takes:
        folder = Path(tempfile.gettempdir()) / ("chromocap-bench-hard-" + re.sub(r"[^a-z0-9]+", "-", name.lower()))
        if not (folder / "session.toml").exists():
            write_demo_session(folder, MOTIONS[name]())
        session = load_session(folder)
        for labelling, label in (("tracking", "tracking"), ("paper", "thesis rule")):
            print(f"{name} ({label}): {evaluate(session, labelling).summary()}", flush=True)


if __name__ == "__main__":
    main()
