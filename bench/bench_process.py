"""Benchmark: session frames per second of `chromocap process`, against plain decoding.

Makes (or reuses) a 300-frame, three-camera 640x480 MJPG demo session, then
times, each as a fresh process from start to exit (best of several runs):

- `chromocap process SESSION` (detection, labelling, triangulation, outputs);
- decoding the same three videos alone (with the decoder processing uses), one
  thread per video, with nothing done to the frames.

Prints the figures; asserts nothing about time.

    python bench/bench_process.py [--session DIR] [--frames 300] [--runs 3]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DECODE_ONLY = r"""
import sys, threading
from pathlib import Path
from chromocap.session.video import open_capture  # the same decoder processing uses
def decode(path):
    capture = open_capture(Path(path))
    while capture.read()[0]:
        pass
threads = [threading.Thread(target=decode, args=(p,)) for p in sys.argv[1:]]
for t in threads: t.start()
for t in threads: t.join()
"""


def best_wall_time(command: list[str], runs: int) -> float:
    best = float("inf")
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--session", type=Path, help="session folder to use (made there if missing)")
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()

    from chromocap.session.demo import DemoSpec, write_demo_session
    from chromocap.session.session import load_session

    folder = args.session or Path(tempfile.gettempdir()) / f"chromocap-bench-{args.frames}"
    if not (folder / "session.toml").exists():
        print(f"rendering a {args.frames}-frame demo session into {folder} ...", flush=True)
        write_demo_session(folder, DemoSpec(frames=args.frames, offsets=(0, 0, 0)))
    session = load_session(folder)
    videos = [str(session.video_path(i)) for i in range(len(session.cameras))]
    frames = args.frames

    with tempfile.TemporaryDirectory() as out:
        process = best_wall_time([sys.executable, "-m", "chromocap", "process", str(folder), "--out", out], args.runs)
    decode = best_wall_time([sys.executable, "-c", DECODE_ONLY, *videos], args.runs)

    print(f"session: {folder} ({frames} frames x {len(videos)} cameras, 640x480 MJPG)")
    print(f"chromocap process : {process:6.2f} s wall  {frames / process:7.1f} session frames/s")
    print(f"decoding alone    : {decode:6.2f} s wall  {frames / decode:7.1f} session frames/s")
    print(f"process / decode  : {process / decode:6.2f} x")


if __name__ == "__main__":
    main()
