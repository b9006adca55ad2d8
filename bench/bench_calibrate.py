"""Benchmark: wall time of each `chromocap calibrate` step on a three-camera rig.

Renders the demo rig's calibration footage (a board before each camera, 60
frames; a wand waved for 15 s at 30 fps; an L-frame for half a second), then
times `chromocap calibrate SESSION --step S` for each step, from command
start to exit. Prints the figures; asserts nothing about time.

    python bench/bench_calibrate.py [--session DIR]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--session", type=Path)
    args = parser.parse_args()
    folder = args.session or Path(tempfile.gettempdir()) / "chromocap-bench-calibrate"
    if not (folder / "calibration" / "cam1.wand.avi").exists():
        print(f"rendering a demo session with calibration footage into {folder} ...", flush=True)
        subprocess.run([sys.executable, "-m", "chromocap", "demo", str(folder), "--frames", "30", "--force",
                        "--calibration-footage"], check=True, capture_output=True)
    for step in ("intrinsics", "extrinsics", "floor"):
        start = time.perf_counter()
        result = subprocess.run([sys.executable, "-m", "chromocap", "calibrate", str(folder), "--step", step],
                                capture_output=True, text=True)
        took = time.perf_counter() - start
        if result.returncode != 0:
            print(result.stderr)
            raise SystemExit(1)
        print(f"--step {step:10s}: {took:5.1f} s wall")
        for line in result.stdout.splitlines()[:-1]:
            print(f"    {line}")


if __name__ == "__main__":
    main()
