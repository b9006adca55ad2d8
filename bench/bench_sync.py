"""Benchmark: `chromocap sync` on sessions with random start offsets.

Renders sessions of varied rigs, motions (random runs of the real CSM takes) and colour assignments, each camera
starting up to 150 frames apart, forgets the offsets, and runs the sync
estimate: prints how many came out exact, how many wrong answers were flagged
unsure, and the time for a 300-frame session. Asserts nothing about time.

    python bench/bench_sync.py [--cases 20] [--folder DIR]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

CSM_FOLDER = Path(__file__).parents[1] / "tests" / "data" / "csm"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=20)
    parser.add_argument("--folder", type=Path)
    parser.add_argument("--frames", type=int, default=360,
                        help="take length; keep it well above the spread of the offsets (up to 300 here)")
    args = parser.parse_args()

    from chromocap.core.camera import Camera, ring_layout
    from chromocap.core.csm import read_csm
    from chromocap.core.skeleton import COLOURS, JOINTS
    from chromocap.core.synth import chain_takes
    from chromocap.session.demo import DemoSpec, demo_cameras, write_demo_session
    from chromocap.session.session import load_session
    from chromocap.session.sync import estimate_offsets

    root = args.folder or Path(tempfile.mkdtemp(prefix="chromocap-bench-sync-"))
    takes = {path.stem: read_csm(path) for path in sorted(CSM_FOLDER.glob("*.csm")) if path.stem != "meshpose"}
    colour_pairs = [c for c in COLOURS for _ in range(2)]

    def tilted() -> list[Camera]:
        return [Camera.looking_at(f"cam{i + 1}", [3300 * np.cos(np.deg2rad(a)), 3300 * np.sin(np.deg2rad(a)), h],
                                  [0, 0, 950], f, (640, 480), np.array([-0.2, 0.05, 0, 0, 0]))
                for i, (a, h, f) in enumerate(((10, 1900, 600), (135, 1300, 650), (245, 2300, 560)))]

    rigs = {"demo ring": demo_cameras, "tilted": tilted,
            "four cameras": lambda: ring_layout(520, count=4, radius_mm=2800, height_mm=1400, aim_height_mm=900)}
    rng = np.random.default_rng(7)
    exact = flagged = wrong = 0
    timings = []
    for case in range(args.cases):
        rig_name = list(rigs)[case % len(rigs)]
        cameras = rigs[rig_name]()
        # A real take never loops: a random run of different moves, each facing its own way.
        order = rng.permutation(list(takes))
        motion_name = ">".join(order[:3]) + ("…" if len(order) > 3 else "")
        motion = chain_takes([takes[t] for t in order], args.frames, facings_deg=rng.uniform(-180, 180, len(order)))
        offsets = [0, *rng.integers(-150, 151, len(cameras) - 1).tolist()]
        frames = 300 if case == 0 else args.frames
        markers = dict(zip(JOINTS, rng.permutation(colour_pairs).tolist(), strict=True))
        spec = DemoSpec(frames=frames, cameras=cameras, offsets=offsets, motion=motion,
                        markers=markers if case % 2 else DemoSpec().markers, seed=100 + case)
        folder = root / f"case{case}"
        write_demo_session(folder, spec)
        session = load_session(folder)
        session = session.with_offsets([0] * len(cameras))
        start = time.perf_counter()
        found, estimate = estimate_offsets(session)
        took = time.perf_counter() - start
        if case == 0:
            timings.append(took)
        truth = [o - offsets[0] for o in offsets]
        right = list(found) == truth
        exact += right
        if not right:
            if estimate.sure.all():
                wrong += 1
            else:
                flagged += 1
        print(f"case {case:2d} {rig_name:12s} {motion_name:28s} {frames} frames: true {truth} found {list(found)} "
              f"{'exact' if right else ('flagged unsure' if not estimate.sure.all() else 'WRONG')} ({took:.1f} s)",
              flush=True)
    print(f"\n{exact} of {args.cases} exact, {flagged} wrong but flagged unsure, {wrong} wrong and sure")
    print(f"time for a 300-frame session: {timings[0]:.1f} s (processing each camera's balls included)")


if __name__ == "__main__":
    main()
