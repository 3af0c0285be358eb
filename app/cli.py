"""The ``vservo`` command: ``serve | lessons | run | check | bench | track``; ``run`` also writes
a video (``--video``) and a PNG of the plots (``--plots``) for slides; ``track`` runs the
trackers of Section VI on the student's own images (:mod:`app.cli_track`).

Bad input (an unknown lesson or parameter, a value out of range, an unwritable output) is one
clear line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import time
from pathlib import Path

from app import __version__, cli_track

MAX_FRAMES = 3000  # app.course.video.MAX_FRAMES (the CLI imports the course lazily)
EXIT_FAILED = 1  # a check failed
EXIT_USAGE = 2  # bad input


class UsageError(Exception):
    """Bad input from the user: printed as one line, exit status 2."""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="vservo",
        description="An interactive course in visual servo control. With no command: serve.",
    )
    parser.add_argument("--version", action="version", version=f"vservo {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    serve = sub.add_parser("serve", help="start the browser course (the default)")
    serve.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    serve.add_argument("--port", type=int, default=8080, help="port (default 8080; 0 = any free)")
    serve.add_argument("--lesson", help="open this lesson first")
    serve.add_argument(
        "--set",
        dest="settings",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="with --lesson: a value every new tab opens that lesson with (repeatable)",
    )
    serve.add_argument(
        "--video",
        metavar="PATH",
        help="lessons 6a-6d may track this instead of the rendered scene (their parameter "
        "images = 'your video'): a video file, an image folder, a printf pattern such as "
        "seq/img.%%04d.png, or a camera number such as 0; checked before the server starts. "
        "With --lesson of one of them, new tabs open it on the video",
    )
    serve.add_argument("--no-browser", action="store_true", help="do not open a browser")

    sub.add_parser("lessons", help="list the lessons: id, section, title")

    run = sub.add_parser("run", help="run a lesson headless and print its metrics")
    run.add_argument("lesson", metavar="ID")
    run.add_argument(
        "--set",
        dest="settings",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="set a parameter (repeatable); `vservo run ID --help-params` lists them",
    )
    run.add_argument("--out", metavar="FILE", help="write the trace (.npz or .csv)")
    run.add_argument(
        "--video",
        metavar="FILE.mp4",
        help="write the run as a video: the images with their captions, the plots beside them",
    )
    run.add_argument(
        "--fps",
        type=float,
        metavar="N",
        help="with --video: frames a second (default: real time at one frame per sample; "
        "a sweep: 4)",
    )
    run.add_argument(
        "--every",
        type=int,
        metavar="N",
        help=f"with --video: one frame every N samples (default 1; longer runs than "
        f"{MAX_FRAMES} samples: as many as keep the video under {MAX_FRAMES} frames)",
    )
    run.add_argument("--plots", metavar="FILE.png", help="write the plots of the end as a PNG")
    run.add_argument("--json", action="store_true", help="print one JSON object")
    run.add_argument("--help-params", action="store_true", help="list the lesson's parameters")

    check = sub.add_parser("check", help="run the lessons' checks (all, or the given ids)")
    check.add_argument("lessons", nargs="*", metavar="ID")

    bench = sub.add_parser(
        "bench", help="time the servo loop's iterations and the trackers' updates (VI)"
    )
    bench.add_argument("--json", action="store_true", help="print one JSON object")
    bench.add_argument("--quick", action="store_true", help="fewer repetitions (noisier)")
    bench.add_argument(
        "--course",
        action="store_true",
        help="instead: the image-plane frame rate and server CPU with one chromium tab",
    )
    bench.add_argument(
        "--runner",
        action="store_true",
        help="instead: simulated seconds per wall second of the lesson runner at x1 and x4",
    )
    bench.add_argument(
        "--batch",
        action="store_true",
        help="instead: run-steps per second of the batch engine (N = 1, 10, 100, 1000 ideal "
        "IBVS runs) against the single loop, and a 50 x 50 stability map",
    )
    cli_track.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    command = args.command or "serve"
    try:
        if command == "serve":
            return _serve(args)
        if command == "lessons":
            return _lessons()
        if command == "run":
            return _run(args)
        if command == "check":
            return _check(args.lessons)
        if command == "bench":
            return _bench(args)
        if command == "track":
            return cli_track.run(args)
    except UsageError as err:
        print(f"vservo: {err}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # `vservo check | head -1`: the reader has gone, stop quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # no second error when Python flushes at exit
        return 0
    raise AssertionError(command)


def _serve(args) -> int:
    """Serve the course until Ctrl-C (SIGINT) or SIGTERM; the URL is printed first."""
    import signal
    import threading
    import webbrowser

    host = getattr(args, "host", "127.0.0.1")
    port = getattr(args, "port", 8080)
    lesson_id = getattr(args, "lesson", None)
    if not 0 <= port <= 65535:
        raise UsageError(f"--port {port}: expected 0 to 65535 (0 = any free port)")
    values, lesson = None, None
    if lesson_id:
        lesson = _lesson(lesson_id)  # an unknown id is a usage error, before anything starts
        if getattr(args, "settings", None):
            values = _parse_settings(lesson, args.settings)
    elif getattr(args, "settings", None):
        raise UsageError("--set needs --lesson: the values are a lesson's parameters")
    settings = getattr(args, "settings", None) or []
    values = _serve_video(getattr(args, "video", None), lesson, values, settings)
    from app.ui.server import Course

    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    try:
        course = Course(host, port, lesson_id, values=values)
    except OSError as err:
        raise UsageError(f"cannot serve on {host}:{port}: {err}") from None
    print(f"vservo: the course is at {course.url}  (Ctrl-C stops it)", flush=True)
    if not getattr(args, "no_browser", False):
        webbrowser.open(course.url)
    while not stop.wait(0.5):
        pass
    course.stop()
    print("vservo: stopped", flush=True)
    return 0


def _serve_video(video: str | None, lesson, values: dict | None, settings: list[str]):
    """``serve --video``: the path opened (and closed) now, so a bad one is one line and exit
    2 before the server starts, then set for every loop with ``images = video``
    (:mod:`app.course.frame_feed`); with ``--lesson`` of a lesson that has ``images`` and no
    ``--set images=...``, the tab's preset (``values``, returned) takes the video."""
    from app.course.frame_feed import Images, set_video

    has_images = lesson is not None and any(p.name == "images" for p in lesson.params)
    if video is None:
        set_video(None)
        if values and has_images and values.get("images") == Images.VIDEO:
            raise UsageError("--set images=video needs --video PATH (the images to track)")
        return values
    try:
        described = set_video(video)
    except ValueError as err:
        message = str(err).removeprefix("frames: ")
        raise UsageError(f"--video {video}: {message}") from None
    chosen = any(item.partition("=")[0].strip() == "images" for item in settings)
    if has_images and not chosen:
        values = lesson.resolve({**(values or {}), "images": Images.VIDEO})
    print(f"vservo: --video: {described} (lessons 6a-6d: images = your video)", flush=True)
    return values


def _lesson(lesson_id: str):
    from app.course.lesson import UnknownLesson, get_lesson

    try:
        return get_lesson(lesson_id)
    except UnknownLesson as err:
        raise UsageError(str(err)) from None


def _lessons() -> int:
    from app.course.lesson import all_lessons

    rows = [(lesson.id, lesson.section, lesson.title) for lesson in all_lessons().values()]
    widths = [max(len(r[i]) for r in rows + [("id", "section", "title")]) for i in range(3)]
    for row in [("id", "section", "title"), *rows]:
        print("  ".join(cell.ljust(width) for cell, width in zip(row, widths, strict=True)))
    return 0


def _parse_settings(lesson, settings: list[str]) -> dict:
    from app.course.lesson import ParamError

    texts = {}
    for item in settings:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"--set takes KEY=VALUE, got {item!r}")
        texts[key.strip()] = value
    try:
        return lesson.resolve(texts=texts)
    except ParamError as err:
        raise UsageError(str(err)) from None


def _check_out(out: str | None) -> Path | None:
    return _writable("--out", out, (".npz", ".csv"), "a trace is written as .npz or .csv")


def _writable(option: str, value: str | None, suffixes: tuple[str, ...], said: str) -> Path | None:
    """The path ``value`` of ``option`` if a file can be written there (checked before the
    run, so a long run does not end in an error); :class:`UsageError` says why not."""
    if value is None:
        return None
    path = Path(value)
    if path.suffix not in suffixes:
        raise UsageError(f"{option} {value}: {said}")
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise UsageError(f"{option} {value}: is a directory")
    if not parent.is_dir():
        raise UsageError(f"{option} {value}: the directory {parent} does not exist")
    if not os.access(parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise UsageError(f"{option} {value}: not writable")
    return path


def _param_table(lesson) -> str:
    """One row per parameter, the columns as wide as their longest cell."""
    rows = [
        (p.name, str(p.default), p.describe_range(), "live" if p.live else "resets", p.help)
        for p in lesson.params
    ]
    widths = [max(len(row[i]) for row in rows) for i in range(4)]
    return "\n".join(
        "  "
        + "  ".join(cell.ljust(w) for cell, w in zip(row[:4], widths, strict=True))
        + f"  {row[4]}"
        for row in rows
    )


def _run(args) -> int:
    from app.course.lesson import ParamError

    lesson = _lesson(args.lesson)
    if args.help_params:
        print(f"{lesson.id} parameters (name, default, range, effect in the browser, help):")
        print(_param_table(lesson))
        return 0
    params = _parse_settings(lesson, args.settings)
    out = _check_out(args.out)
    video_path, plots_path = _check_slides(args)
    try:
        loop = lesson.start(params)
    except ParamError as err:
        raise UsageError(str(err)) from None
    video = _start_video(args, lesson, params, loop, video_path)
    drive = _run_with_progress if hasattr(loop, "progress") else (lambda loop: loop.run())
    try:
        with video.watching(loop) if video else contextlib.nullcontext():
            drive(loop)
    finally:  # Ctrl-C: the frames so far are a playable video
        summary = _finish_video(video, loop)
    trace = loop.trace()  # every lesson's record is one Trace (.npz or .csv)
    metrics = loop.metrics()
    if out is not None:
        try:
            trace.save(out)
        except OSError as err:
            raise UsageError(f"--out {out}: {err.strerror or err}") from None
        except ValueError as err:  # a suffix this lesson's record cannot be written as
            raise UsageError(f"--out {out}: {err}") from None
    if plots_path is not None:
        _write_plots(lesson, params, loop, plots_path)
    if args.json:
        print(
            json.dumps(
                {
                    "lesson": lesson.id,
                    "params": params,
                    "metrics": _jsonable(metrics),
                    "out": str(out) if out else None,
                    "video": _video_json(summary),
                    "plots": str(plots_path) if plots_path else None,
                }
            )
        )
    else:
        print(f"{lesson.id}: {lesson.title}")
        for key, value in metrics.items():
            print(f"  {key:<26} {_fmt(value)}")
        if out is not None:
            print(f"  {'trace':<26} {out}")
        if summary is not None:
            print(f"  {'video':<26} {summary.describe()}")
        if plots_path is not None:
            print(f"  {'plots':<26} {plots_path}")
    return 0


def _check_slides(args) -> tuple[Path | None, Path | None]:
    """The --video and --plots paths, and --fps / --every checked, before anything runs."""
    if args.video is None:
        for option, value in (("--fps", args.fps), ("--every", args.every)):
            if value is not None:
                raise UsageError(f"{option} goes with --video FILE.mp4")
    if args.fps is not None and not (math.isfinite(args.fps) and 0.1 <= args.fps <= 120):
        raise UsageError(f"--fps {args.fps:g}: expected 0.1 to 120 frames a second")
    if args.every is not None and args.every < 1:
        raise UsageError(f"--every {args.every}: expected 1 or more samples a frame")
    video = _writable("--video", args.video, (".mp4",), "a video is written as .mp4")
    plots = _writable("--plots", args.plots, (".png",), "the plots are written as .png")
    return video, plots


def _start_video(args, lesson, params, loop, path: Path | None):
    """The recording of the run (its first frame drawn), or None without --video."""
    if path is None:
        return None
    from app.course.video import RunVideo, frame_stride, run_title
    from app.imaging.video_file import VideoError

    if not getattr(loop, "animated", True):
        also = " (--plots FILE.png saves its plots)" if loop.view().plots else ""
        raise UsageError(
            f"--video: {lesson.id} is a scene without time: it changes only when its "
            f"parameters do, so a run has nothing to record{also}"
        )
    every = args.every or frame_stride(lesson, params, loop)
    on_frame = _frame_counter() if sys.stderr.isatty() else None
    try:
        return RunVideo(loop, path, run_title(lesson, params), args.fps, every, on_frame)
    except VideoError as err:
        raise UsageError(f"--video {path}: {err}") from None


def _finish_video(video, loop):
    """The end frame written and the file completed; what was written (None: no video)."""
    if video is None:
        return None
    from app.imaging.video_file import VideoError

    try:
        return video.finish(loop)
    except VideoError as err:
        raise UsageError(f"--video {video.slides.path}: {err}") from None
    finally:
        if video.on_frame is not None:
            print("\r\033[K", end="", file=sys.stderr, flush=True)  # the counter's line


def _frame_counter():
    """``on_frame(frames)`` that keeps one line on the terminal up to date (a frame costs
    tens of milliseconds: a long run's video takes a while)."""

    def on_frame(frames: int) -> None:
        if frames % 10 == 0:
            print(f"\r  video: {frames} frames", end="", file=sys.stderr, flush=True)

    return on_frame


def _write_plots(lesson, params, loop, path: Path) -> None:
    from app.course.video import plots_frame, run_title, status_line
    from app.imaging.slide import save_png

    view = loop.view()
    if not view.plots:
        raise UsageError(f"--plots: {lesson.id} shows no plots")
    image = plots_frame(view, run_title(lesson, params), status_line(loop, view))
    try:
        save_png(path, image)
    except OSError as err:
        raise UsageError(f"--plots {path}: {err.strerror or err}") from None


def _video_json(summary) -> dict | None:
    if summary is None:
        return None
    return {
        "path": str(summary.path),
        "frames": summary.frames,
        "width": summary.size_px[0],
        "height": summary.size_px[1],
        "fps": summary.fps,
        "codec": summary.codec,
        "taken": summary.taken,
    }


def _run_with_progress(loop):
    """Run a loop that reports ``progress`` (done, total), drawing a bar on stderr."""
    width = 30
    shown = None
    tty = sys.stderr.isatty()
    running = True
    while running:  # one more pass after the last step: it shows the final count
        running = loop.step()
        done, total = loop.progress
        if (done, total) != shown and total:
            shown = (done, total)
            bar = "#" * (width * done // total)
            line = f"  sweep [{bar:<{width}}] {done}/{total}"
            print(
                f"\r{line}" if tty else line, end="" if tty else "\n", file=sys.stderr, flush=True
            )
    if tty and shown:
        print(file=sys.stderr)
    return loop


def _jsonable(metrics: dict) -> dict:
    return {
        k: (None if isinstance(v, float) and not math.isfinite(v) else v)
        for k, v in metrics.items()
    }


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def _check(ids: list[str]) -> int:
    from app.course.lesson import all_lessons

    lessons = [_lesson(i) for i in ids] if ids else list(all_lessons().values())
    failed = total = 0
    for lesson in lessons:
        for check in lesson.checks:
            total += 1
            t0 = time.perf_counter()
            broken: tuple = ()
            try:
                result = check.run()
                ok, detail, broken = result.ok, result.detail, result.failed
            except Exception as err:  # a crashing check is a failed check, with its reason
                ok, detail = False, f"raised {type(err).__name__}: {err}"
            failed += not ok
            elapsed = time.perf_counter() - t0
            print(
                f"{'PASS' if ok else 'FAIL'}  {lesson.id}/{check.name}  ({elapsed:.2f} s)  "
                f"{detail}",
                flush=True,
            )
            for claim in broken:  # what broke, by name: the figure and the bound it missed
                print(f"      not met: {claim.describe()}", flush=True)
    print(f"{total - failed} passed, {failed} failed")
    return EXIT_FAILED if failed else 0


def _bench(args) -> int:
    from benchmarks.ibvs_steps import machine, run_all

    info = machine()
    if args.course:
        return _bench_course(args, info)
    if args.runner:
        return _bench_runner(args, info)
    if args.batch:
        return _bench_batch(args, info)
    from benchmarks import edge_window, ssd_window

    results = run_all(quick=args.quick)
    edges = edge_window.run(quick=args.quick)  # VI-A: one edge window
    ssd = ssd_window.run(quick=args.quick)  # VI-B: one SSD update, beside OpenCV's LK
    if args.json:
        print(json.dumps({**results, **edges, **ssd, "machine": info}))
        return 0
    print("vservo bench: median per-iteration cost [us]")
    print("  " + ", ".join(f"{k} {v}" for k, v in info.items()))
    for key, value in results.items():
        print(f"  {key:<24} {value:10.1f}")
    print(
        "  reference (same kind of machine): ViSP C++ 4 pts ~7-9 us, 100 pts ~90 us; "
        "Corke's MVT 4 pts ~250 us"
    )
    edge_window.print_table(edges)
    ssd_window.print_table(ssd)
    return 0


def _bench_batch(args, info: dict) -> int:
    from benchmarks.batch_runs import print_table, run

    results = run(quick=args.quick)
    if args.json:
        print(json.dumps({**results, "machine": info}))
    else:
        print_table(results)
    return 0


def _bench_runner(args, info: dict) -> int:
    from benchmarks.runner_speed import print_table, run

    results = run(window_s=2.0, best_of=1) if args.quick else run()
    if args.json:
        print(json.dumps({**results, "machine": info}))
    else:
        print_table(results)
    return 0


def _bench_course(args, info: dict) -> int:
    from benchmarks.course_fps import Skipped, print_table, run

    try:
        results = run(quick=args.quick)
    except Skipped as why:
        raise UsageError(f"bench --course: {why}") from None
    if args.json:
        print(json.dumps({**results, "machine": info}))
    else:
        print_table(results, info)
    return 0
