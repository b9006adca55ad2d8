"""The `chromocap` command: sub-commands over the same core functions the GUI uses."""

from __future__ import annotations

import argparse
import gc
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from chromocap import __version__
from chromocap.core.choices import DERIVATIONS, LABELLINGS
from chromocap.errors import ChromocapError, UsageError

if TYPE_CHECKING:
    from chromocap.core.cleanup import CleanupSettings


def _warn(lines: Sequence[str]) -> None:
    for line in lines:
        print(f"warning: {line}", file=sys.stderr)


def check_cleanup(cleanup: CleanupSettings, fps: float) -> None:
    """Raise UsageError when the gap filling or smoothing asked for cannot work at `fps`."""
    if cleanup.max_gap < 0:
        raise UsageError(f"--fill-gaps must be 0 (off) or a positive number of frames, not {cleanup.max_gap}")
    if cleanup.smooth_hz < 0 or cleanup.smooth_hz >= fps / 2:
        raise UsageError(f"--smooth-hz must be 0 (off) or between 0 and half the frame rate "
                         f"({fps / 2:g} Hz at {fps:g} fps), not {cleanup.smooth_hz:g}")


def _cmd_process(args: argparse.Namespace) -> int:
    from chromocap.core.cleanup import CleanupSettings
    from chromocap.session.detection import CameraWorkers, open_session
    from chromocap.session.files import check_writable
    from chromocap.session.session import load_session

    session = load_session(args.session)
    cleanup = CleanupSettings(max_gap=args.fill_gaps, smooth_hz=args.smooth_hz, steady=not args.no_steady)
    check_cleanup(cleanup, session.fps)
    out_dir = Path(args.out) if args.out else session.folder / "out"
    check_writable(out_dir)
    # What has loaded so far lives as long as the process: kept out of the collector's sight, it is
    # never sifted again, here or in the camera workers (sifting it there would copy it into each).
    gc.freeze()
    # The videos start decoding here, while the session is checked and the rest of the pipeline loads.
    with CameraWorkers(session) as workers:
        gc.enable()  # see `run`
        _configure_logging(args.verbose)  # not before: the workers need no logging, nor to wait for it to load
        opened = open_session(session)
        _warn(opened.warnings)
        from chromocap.progress import ProgressBar
        from chromocap.session.processing import process_session
        from chromocap.session.results import write_outputs

        bar = ProgressBar(f"processing {session.name}")
        result = process_session(opened, progress=bar, labelling=args.labelling, cleanup=cleanup, workers=workers)
        bar.finish()
        written = write_outputs(result, session, out_dir, args.csm_derivation, workers.spare)
    _warn(w for w in result.warnings if w not in opened.warnings)
    print(f"{result.summary()}; wrote {', '.join(str(p) for p in written)}")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from chromocap.session.exchange import ExportOptions, export_file

    options = ExportOptions(markers=args.markers, derivation=args.csm_derivation, y_up=args.y_up,
                            bvh_unit=args.bvh_unit, fps=args.fps)
    print(export_file(args.input, args.output, options))
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from chromocap.core.csm import read_csm
    from chromocap.progress import ProgressBar
    from chromocap.session.demo import DemoSpec, check_demo_target, write_demo_session

    spec = DemoSpec(frames=args.frames, seed=args.seed, motion_path=Path(args.motion) if args.motion else None)
    check_demo_target(Path(args.dir), spec, force=args.force)
    if args.motion:
        spec = DemoSpec(frames=args.frames, motion=read_csm(args.motion), seed=args.seed, motion_path=spec.motion_path)
    bar = ProgressBar("rendering demo")
    session = write_demo_session(args.dir, spec, bar)
    bar.finish()
    print(f"wrote demo session {session.path} ({args.frames} frames, {len(session.cameras)} cameras)")
    if args.calibration_footage:
        from chromocap.session.demo import CalibrationFootageSpec, demo_cameras, write_calibration_footage

        bar = ProgressBar("rendering calibration footage")
        write_calibration_footage(session, demo_cameras(), CalibrationFootageSpec(), bar)
        bar.finish()
        print(f"wrote calibration footage (board, wand, L-frame) into {session.folder / 'calibration'}; "
              f"try: chromocap calibrate {session.folder}")
    return 0


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from chromocap.progress import ProgressBar
    from chromocap.session.calibrate import CalibrationReport, calibrate_session, refine_session, write_calibration
    from chromocap.session.session import load_session

    words = args.session
    refine = words[0] == "refine"
    if len(words) != (2 if refine else 1):
        raise UsageError("use: chromocap calibrate SESSION [--step STEP] or chromocap calibrate refine SESSION")
    session = load_session(words[-1])
    bar = ProgressBar(f"{'refining' if refine else 'calibrating'} {session.name}")
    if refine:
        if args.step:
            raise UsageError("calibrate refine takes no --step")
        cameras, lines, metadata = refine_session(session, progress=bar)
        report = CalibrationReport(lines=lines, metadata=metadata)
    else:
        cameras, report = calibrate_session(session, args.step, progress=bar)
    bar.finish()
    for line in report.lines:
        print(line)
    backup = write_calibration(session, cameras, report)
    kept = f" (previous file kept as {backup.name})" if backup else ""
    print(f"wrote {session.calibration_path}{kept} and the report in {session.folder / 'calibration'}")
    return 0


def _cmd_sync(args: argparse.Namespace) -> int:
    from chromocap.progress import ProgressBar
    from chromocap.session.session import load_session
    from chromocap.session.sync import estimate_lines, estimate_offsets, unsure_cameras

    session = load_session(args.session)
    bar = ProgressBar(f"syncing {session.name}")
    offsets, estimate = estimate_offsets(session, progress=bar)
    bar.finish()
    for line in estimate_lines(session, offsets, estimate):
        print(line)
    unsure = unsure_cameras(session, estimate)
    if unsure and not args.force:
        print(f"warning: sync: not sure of {', '.join(unsure)}; session.toml left as it was (use --force to write "
              "these offsets anyway, or set them by hand with Sync here)", file=sys.stderr)
        return 1
    backup = session.with_offsets(offsets).save(backup=True)
    kept = f" (previous file kept as {backup.name})" if backup else ""
    print(f"wrote the offsets into {session.path}{kept}")
    return 0


def _cmd_capture(args: argparse.Namespace) -> int:
    from chromocap.progress import ProgressBar
    from chromocap.session.capture import Recorder, parse_size

    if args.seconds is not None and args.seconds <= 0:
        raise UsageError(f"--seconds must be above 0, not {args.seconds:g}")
    preparing = ProgressBar("preparing the simulated cameras (first use only)")
    recorder = Recorder(args.session, args.camera, args.fps, parse_size(args.size), args.calibration,
                        progress=preparing)
    preparing.finish()
    told: set[str] = set()
    shown = [-1.0]

    def show(statuses) -> None:
        for status in statuses:
            if recorder.died(status) and status.name not in told:
                told.add(status.name)
                print(f"warning: {status.name} ({status.source}) stopped delivering at {status.stopped_s:.1f} s; "
                      "the other cameras go on" + (f" ({status.problem})" if status.problem else ""),
                      file=sys.stderr)
        line = "  ".join(f"{s.name} {'stopped' if s.stopped_s is not None else f'{s.fps:4.1f} fps'} "
                         f"{s.written} frames {s.dropped} dropped" for s in statuses)
        now = recorder.clock.now()
        if sys.stderr.isatty():
            print(f"\r{now:5.1f} s  {line}", end="", file=sys.stderr, flush=True)
        elif now >= shown[0] + 1.0:  # a log: one line a second
            shown[0] = now
            print(f"{now:5.1f} s  {line}", file=sys.stderr, flush=True)

    recorder.start()
    how = f"for {args.seconds:g} s" if args.seconds else "until Ctrl+C"
    print(f"recording {len(args.camera)} cameras into {recorder.folder} {how}", file=sys.stderr)
    try:
        recorder.wait(args.seconds, show)
    except KeyboardInterrupt:
        recorder.stop("stopped by Ctrl+C")
    report = recorder.finish()
    if sys.stderr.isatty():
        print(file=sys.stderr)
    for line in report.lines:
        print(line)
    return 0


def _cmd_gui(args: argparse.Namespace) -> int:
    from chromocap.gui.app import run_gui

    return run_gui(args.session)


def build_parser() -> argparse.ArgumentParser:
    from chromocap.core.cleanup import CleanupSettings

    parser = argparse.ArgumentParser(
        prog="chromocap", description="Low-cost optical motion capture from coloured balls and ordinary cameras.",
    )
    parser.add_argument("--version", action="version", version=f"chromocap {__version__}")
    parser.add_argument("--verbose", action="store_true", help="log details to the terminal")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("gui", help="open the review application (on the demo session without SESSION)")
    p.add_argument("session", nargs="?", help="session folder (or its session.toml)")
    p.set_defaults(run=_cmd_gui)

    p = sub.add_parser("process", help="detect, label and triangulate a session (headless)")
    p.add_argument("session", help="session folder (or its session.toml)")
    p.add_argument("--out", help="output folder (default SESSION/out)")
    p.add_argument("--csm-derivation", choices=DERIVATIONS, default="body",
                   help="CSM marker offsets along the actor's own axes (body) "
                   "or along the world axes as in the thesis (paper)")
    p.add_argument("--labelling", choices=LABELLINGS, default="tracking",
                   help="name joints by following them in 3D across views and time (tracking), "
                   "or camera by camera with the thesis rule (paper: upright poses only)")
    p.add_argument("--fill-gaps", type=int, default=CleanupSettings.max_gap, metavar="FRAMES",
                   help="fill gaps up to this many frames with a shape-preserving spline (0 = off; default 10)")
    p.add_argument("--smooth-hz", type=float, default=CleanupSettings.smooth_hz, metavar="HZ",
                   help="zero-phase low-pass cut-off in Hz (0 = off, the default)")
    p.add_argument("--no-steady", action="store_true",
                   help="keep every frame's own triangulation: points their views pin down poorly (two cameras "
                   "nearly in line, partly hidden balls) are otherwise steadied by their path")
    p.set_defaults(run=_cmd_process)

    p = sub.add_parser("export", help="convert a take between joints.csv, CSM, C3D and TRC, or write it as BVH")
    p.add_argument("input", help="joints.csv, .csm, .c3d or .trc")
    p.add_argument("output", help="output file; the format follows the extension (.csv .csm .c3d .trc .bvh)")
    p.add_argument("--fps", type=float, help="frame rate (default: from the file)")
    p.add_argument("--csm-derivation", choices=DERIVATIONS, default="body",
                   help="how the thirty CSM markers are placed around the joints (SPEC section 3)")
    p.add_argument("--markers", choices=("joints", "csm"), default="joints",
                   help="C3D and TRC from joints: the twelve joints, or the thirty CSM markers")
    p.add_argument("--y-up", action="store_true", help="TRC: Y up, as OpenSim expects (default: Chromocap's Z up)")
    p.add_argument("--bvh-unit", choices=("m", "cm", "mm"), default="m",
                   help="BVH length unit (m: right-sized in Blender; cm for MotionBuilder and Maya)")
    p.set_defaults(run=_cmd_export)

    p = sub.add_parser("sync", help="estimate the camera offsets from the footage and write them into session.toml")
    p.add_argument("session", help="session folder (or its session.toml)")
    p.add_argument("--force", action="store_true", help="write the offsets even where the estimate is unsure")
    p.set_defaults(run=_cmd_sync)

    p = sub.add_parser("calibrate", help="calibrate the rig from the footage in SESSION/calibration/ "
                       "(a board per camera, a two-ball wand, an L-frame on the floor)")
    p.add_argument("session", nargs="+", metavar="SESSION",
                   help="session folder; or 'refine SESSION' to refine the cameras from the session's own take")
    p.add_argument("--step", action="append", choices=("intrinsics", "extrinsics", "floor"),
                   help="run only this step (repeatable); default: every step whose footage exists")
    p.set_defaults(run=_cmd_calibrate)

    p = sub.add_parser("capture", help="record a take from live cameras into a new session folder")
    p.add_argument("session", help="new session folder")
    p.add_argument("--camera", action="append", required=True, metavar="SOURCE",
                   help="a device index (0), a device path (/dev/video2), a stream URL, a video file played live, "
                   "or sim:N[?drop=P&die=S&jitter=MS&start=S], camera N of the simulated demo rig; once per camera")
    p.add_argument("--seconds", type=float, help="stop after this many seconds (default: at Ctrl+C)")
    p.add_argument("--fps", type=float, help="frame rate to request and of the session (default 30)")
    p.add_argument("--size", help="frame size to request from devices, WIDTHxHEIGHT")
    p.add_argument("--calibration", help="calibration.toml of this rig, copied into the session "
                   "(default for sim: cameras: the demo rig's)")
    p.set_defaults(run=_cmd_capture)

    p = sub.add_parser("demo", help="write a synthetic demo session with ground truth")
    p.add_argument("dir", help="folder to write the session into")
    p.add_argument("--frames", type=int, default=120, help="session frames (default 120)")
    p.add_argument("--motion", help="CSM take to film (default: the bundled jog)")
    p.add_argument("--seed", type=int, default=1, help="noise seed")
    p.add_argument("--force", action="store_true", help="overwrite a session already in DIR")
    p.add_argument("--calibration-footage", action="store_true",
                   help="also film calibration footage of the demo rig for chromocap calibrate")
    p.set_defaults(run=_cmd_demo)
    return parser


def _configure_logging(verbose: bool) -> None:
    """Log to the terminal: details with `verbose`, else warnings only."""
    import logging

    logging.basicConfig(level=logging.INFO if verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")


def main(argv: Sequence[str] | None = None, quick_exit: bool = False) -> int:
    """Run the command line; returns the exit code.

    With `quick_exit` (the `chromocap` command itself), a command other than
    the window ends the process as soon as it is done: it has written and
    closed its files by then, and Python's own teardown of numpy, OpenCV and
    the take's arrays would only add a tenth of a second to every run.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command != "process":  # process does both once its workers have started
        _configure_logging(args.verbose)
        gc.enable()  # see `run`
    if args.command is None:
        args = parser.parse_args(["gui"])
    try:
        code = args.run(args)
    except ChromocapError as exc:
        print(f"chromocap: error: {exc}", file=sys.stderr)
        code = 2
    except KeyboardInterrupt:
        print("chromocap: interrupted; existing files were left as they were", file=sys.stderr)
        code = 130
    if quick_exit and args.command != "gui":
        if "logging" in sys.modules:
            sys.modules["logging"].shutdown()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


def run() -> None:
    """Entry point of the `chromocap` command."""
    # Starting loads a few hundred modules, whose objects live as long as the process: the garbage
    # collector would sift them again and again meanwhile, a twentieth of the time before the videos
    # start decoding. It resumes once they do (or at once, for any command but process).
    gc.disable()
    raise SystemExit(main(quick_exit=True))
