"""Benchmark: session frames per second of `chromocap process`, against plain decoding.

Makes (or reuses) a 300-frame, three-camera 640x480 MJPG demo session, then
times, each as a fresh process from start to exit (best of several runs, the two
commands taken in turn so that a machine whose speed drifts slows both alike):

- `chromocap process SESSION` (detection, labelling, triangulation, outputs);
- decoding the same three videos alone (with the decoder processing uses), one
  thread per video, with nothing done to the frames.

Also reports the processor time of each command's whole process tree (the
camera workers are reaped here once their process ends: Linux), which wanders
far less with the machine than the wall time does.

With `--memory`, also makes 1,000- and 10,000-frame sessions by playing
the same videos over and over, and reports the peak memory (resident, the
main process and its camera workers together) of processing each.

Prints the figures; asserts nothing about time.

    python bench/bench_process.py [--session DIR] [--frames 300] [--runs 5] [--memory]
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import os
import resource
import shutil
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


# Timed as an installed copy runs: with its modules' bytecode cached (pip compiles it when it
# installs; an environment that forbids caching would compile every module at every start).
CHILD_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


_PR_SET_CHILD_SUBREAPER = 36  # Linux's prctl option


def adopt_orphans() -> None:
    """Have the processes a command leaves behind (its camera workers, which outlive it by a moment) become
    this process's children when it ends, so that their processor time is counted here (Linux only)."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6").prctl(_PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0)


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def timed(command: list[str]) -> tuple[float, float]:
    """(wall seconds, processor seconds of the command and every process it started) of one run."""
    cpu = _children_cpu()
    start = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=CHILD_ENV)
    wall = time.perf_counter() - start
    with contextlib.suppress(ChildProcessError):
        while True:  # the adopted workers, ended with the command
            os.waitpid(-1, 0)
    return wall, _children_cpu() - cpu


def paired_times(first: list[str], second: list[str], runs: int) -> list[list[tuple[float, float]]]:
    """(wall, processor) seconds of `runs` runs of each command, taken in turn (first, second, first, ...) so
    that a machine whose speed drifts slows both alike; each command runs once untimed beforehand."""
    timed(first)
    timed(second)
    times: list[list[tuple[float, float]]] = [[], []]
    for _ in range(runs):
        times[0].append(timed(first))
        times[1].append(timed(second))
    return times


def _median(values: list[float]) -> float:
    ordered = sorted(values)
    return ordered[len(ordered) // 2]


def tree_rss_bytes(pid: int) -> int:
    """Resident memory of a process and all its descendants, from /proc (Linux)."""
    children: dict[int, list[int]] = {}
    rss: dict[int, int] = {}
    page = os.sysconf("SC_PAGE_SIZE")
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
            fields = stat[stat.rindex(")") + 2:].split()
            children.setdefault(int(fields[1]), []).append(int(entry))
            rss[int(entry)] = int(Path(f"/proc/{entry}/statm").read_text().split()[1]) * page
        except (OSError, ValueError, IndexError):
            continue
    total, todo = 0, [pid]
    while todo:
        current = todo.pop()
        total += rss.get(current, 0)
        todo.extend(children.get(current, []))
    return total


def peak_memory(command: list[str]) -> tuple[float, int]:
    """(wall seconds, peak resident bytes of the process tree) of running `command`."""
    start = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=CHILD_ENV)
    peak = 0
    while process.poll() is None:
        peak = max(peak, tree_rss_bytes(process.pid))
        time.sleep(0.02)
    if process.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({process.returncode})")
    return time.perf_counter() - start, peak


def looped_session(source: Path, frames: int) -> Path:
    """A session of `frames` frames that plays the source session's videos over and over (made once)."""
    from chromocap.session.session import load_session
    from chromocap.session.video import VideoSource, write_video

    folder = Path(tempfile.gettempdir()) / f"chromocap-bench-loop-{frames}"
    if (folder / "session.toml").exists():
        return folder
    print(f"writing a {frames}-frame session into {folder} ...", flush=True)
    folder.mkdir(parents=True, exist_ok=True)
    session = load_session(source)
    for i in range(len(session.cameras)):
        with VideoSource(session.video_path(i)) as video:
            loop = [frame for _, frame in video.frames()]
        path = session.video_path(i)
        write_video(folder / path.name, (loop[f % len(loop)] for f in range(frames)), session.fps)
    for name in ("calibration.toml", "session.toml"):
        shutil.copy(source / name, folder / name)
    return folder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--session", type=Path, help="session folder to use (made there if missing)")
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--memory", action="store_true", help="also measure memory at 1,000 and 10,000 frames")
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

    adopt_orphans()
    with tempfile.TemporaryDirectory() as out:
        processed, decoded = paired_times(
            [sys.executable, "-m", "chromocap", "process", str(folder), "--out", out],
            [sys.executable, "-c", DECODE_ONLY, *videos], args.runs)
    processes, decodes = [wall for wall, _ in processed], [wall for wall, _ in decoded]
    process, decode = min(processes), min(decodes)
    paired = sorted(p / d for p, d in zip(processes, decodes, strict=True))
    cpu_process, cpu_decode = _median([c for _, c in processed]), _median([c for _, c in decoded])

    print(f"session: {folder} ({frames} frames x {len(videos)} cameras, 640x480 MJPG)")
    print(f"chromocap process : {process:6.2f} s wall  {frames / process:7.1f} session frames/s (best of {args.runs})")
    print(f"decoding alone    : {decode:6.2f} s wall  {frames / decode:7.1f} session frames/s (best of {args.runs})")
    print(f"process / decode  : {process / decode:6.2f} x  (best against best; run by run "
          f"{paired[0]:.2f}-{paired[-1]:.2f}, median {paired[len(paired) // 2]:.2f})")
    print(f"processor time    : {cpu_process:6.2f} s process, {cpu_decode:.2f} s decoding alone (medians), "
          f"{cpu_process / cpu_decode:.2f} x")
    if args.memory:
        for frames in (1000, 10000):
            long = looped_session(folder, frames)
            with tempfile.TemporaryDirectory() as out:
                wall, peak = peak_memory([sys.executable, "-m", "chromocap", "process", str(long), "--out", out])
            print(f"{frames:6d} frames      : {wall:6.2f} s wall  peak memory {peak / 2**20:7.1f} MB "
                  "(main process and camera workers)")


if __name__ == "__main__":
    main()
