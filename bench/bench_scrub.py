"""Benchmark: how fast scrubbing updates all three panes with overlays.

Opens the real main window (offscreen unless a display is set) on a demo
session, then moves the timeline frame by frame as fast as replies come back:
each step is a request to the frame worker (decode three frames, detect,
label, triangulate) and a repaint of the three panes with blobs, labels and
the reprojected skeleton, plus the skeleton views. Also times random jumps,
and how long the event loop goes unserved while the whole session is processed.
Also plays at 1x for four seconds: frames shown per second, and whether the
timeline kept to the wall clock. Prints frames per second; asserts nothing about time.

    python bench/bench_scrub.py [--session DIR] [--steps 120]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--session", type=Path)
    parser.add_argument("--steps", type=int, default=120)
    args = parser.parse_args()
    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

    import numpy as np
    from PySide6.QtCore import QSettings
    from PySide6.QtWidgets import QApplication

    from chromocap.gui.main_window import MainWindow
    from chromocap.session.demo import DemoSpec, write_demo_session

    folder = args.session or Path(tempfile.gettempdir()) / "chromocap-bench-scrub"
    if not (folder / "session.toml").exists():
        print(f"rendering a demo session into {folder} ...", flush=True)
        write_demo_session(folder, DemoSpec(frames=150))
    app = QApplication(sys.argv[:1])
    with tempfile.TemporaryDirectory() as scratch:
        window = MainWindow(QSettings(str(Path(scratch) / "s.ini"), QSettings.Format.IniFormat))
        window.resize(1500, 950)
        window.show()
        shown: list[int] = []
        window.frame_shown.connect(lambda preview: shown.append(preview.frame))
        window.open_session(folder)

        def show(frame: int) -> None:
            shown.clear()
            window.model.set_frame(frame)
            while frame not in shown:
                app.processEvents()

        show(1)
        count = min(args.steps, window.model.frame_count - 2)
        start = time.perf_counter()
        for frame in range(2, 2 + count):
            show(frame)
        step_fps = count / (time.perf_counter() - start)
        jumps = np.random.default_rng(0).integers(0, window.model.frame_count, count)
        start = time.perf_counter()
        for frame in jumps:
            if int(frame) != window.model.frame:
                show(int(frame))
        jump_fps = count / (time.perf_counter() - start)
        # Playing at 1x: frames shown per second, and how far the timeline got against the wall clock.
        window.model.set_frame(0)
        seen: set[int] = set()
        window.frame_shown.connect(lambda preview: seen.add(preview.frame))
        start = time.perf_counter()
        window.timeline.toggle_play()
        while window.timeline.playing and time.perf_counter() - start < 4.0:
            app.processEvents()
        played = time.perf_counter() - start
        reached = window.model.frame
        if window.timeline.playing:
            window.timeline.toggle_play()
        play_fps = len(seen) / played
        gaps = event_loop_gaps_while_processing(app, window)
        window.shutdown()
    print(f"session: {folder} ({len(window.panes)} cameras, overlays on)")
    print(f"scrubbing frame by frame : {step_fps:6.1f} frames/s (all panes updated)")
    print(f"random jumps             : {jump_fps:6.1f} frames/s")
    print(f"playing at 1x            : {play_fps:6.1f} frames/s shown; the timeline reached frame {reached} "
          f"in {played:.2f} s (real time: {played * 30:.0f})")
    print(f"while processing         : event loop gaps median {np.median(gaps) * 1000:.0f} ms, "
          f"max {max(gaps) * 1000:.0f} ms (a 10 ms timer)")


def event_loop_gaps_while_processing(app, window) -> list[float]:
    """Seconds between ticks of a 10 ms timer while the window processes its session."""
    from PySide6.QtCore import QTimer

    gaps: list[float] = []
    last = [time.perf_counter()]

    def beat() -> None:
        now = time.perf_counter()
        gaps.append(now - last[0])
        last[0] = now

    done: list[object] = []
    window.processing_done.connect(done.append)
    timer = QTimer()
    timer.timeout.connect(beat)
    timer.start(10)
    window.process_action.trigger()
    while not done:
        app.processEvents()
        time.sleep(0.001)
    timer.stop()
    return gaps[1:]


if __name__ == "__main__":
    main()
