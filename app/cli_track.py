"""``vservo track METHOD --frames PATH --init SPEC``: the trackers on the student's own images.

:func:`add_parser` adds the subcommand to ``vservo``'s subparsers and :func:`run` runs it
(app/cli.py calls both). This module imports only argparse at load: numpy, OpenCV and the
trackers are imported when the command runs (or when its ``--help`` lists the ``--set`` keys).

Exit status: 0 when the run ends, whether the target was held to the last frame or lost
(``--json``'s ``lost`` and ``stop_reason`` say which; the CSV ends at the lost frame's NaN
row); 2 for bad input (one line on stderr, no traceback); 130 on Ctrl-C.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

__all__ = ["EXIT_USAGE", "add_parser", "run"]

EXIT_USAGE = 2
METHOD_NAMES = ("edge", "ssd", "dots")  # app.tracking.sequence.METHODS (imported lazily)

DESCRIPTION = """\
Track a feature through your own images and write one CSV row per frame (dots: per dot and
frame): the tutorial's trackers (Section VI) on a directory of images, a numbered sequence or
a video.

methods and --init:
  edge  --init x1,y1,x2,y2      a segment on the edge in the first frame (VI-A: oriented
                                windows along it, Prewitt mask, sub-pixel peak, robust fit)
        CSV: frame,x1,y1,x2,y2,rho,theta_deg,sites   the tracked segment's ends (in the order
             given), its line x cos(theta) + y sin(theta) = rho (theta in (-180, 180], the
             normal pointing from the dark side to the bright), the sites its fit used
  ssd   --init x,y,w,h          the window's top-left corner and size in the first frame
                                (VI-B: SSD search or Gauss-Newton, eqs 61-64)
        CSV: frame,cx,cy,a11,a12,a21,a22,residual    the window centre, the 2x2 linear part
             of the warp from template to image (identity for a translation), the residual
             (RMS of window - template over the template's std; lost above max_residual)
  dots  --init "x1,y1;x2,y2;..."  approximate centroids in the first frame (quote the ;)
                                (VI-D: threshold and moments in a window around each dot)
        CSV: frame,i,x,y,area

--frames PATH:
  a directory     its image files (.png .pgm .jpg .tif ...), sorted by name, digits as
                  numbers (img2 before img10)
  a pattern       printf style, e.g. seq/image.%04d.pgm: the files it names in number order;
                  the first file is frame 0 whether the numbers start at 0000 or 0001
  a glob          e.g. "seq/*.png" (quoted), sorted as a directory is
  a video file    read with OpenCV's FFmpeg reader (.mp4, .avi, .mkv, ...)
  Grey or colour (colour is converted to grey with OpenCV's BGR2GRAY weights, in float).

conventions:
  x right, y down, (0,0) the centre of the top-left pixel, so a window x,y,w,h has its centre
  at (x + (w-1)/2, y + (h-1)/2). Frames are numbered from 0 in the order read. Frame 0's row
  is the tracker's own fit of --init on the first frame. Angles in degrees.

output:
  without --out the CSV goes to stdout; --out FILE.csv writes it there. --json prints one
  JSON object instead: frames (in the source), read, tracked, lost, lost_frame, stop_reason,
  source, settings, init, update_ms, columns and rows (NaN as null).
  --draw DIR writes DIR/frame-00000.png ...: each frame with the tracker's windows and the
  trail so far (created if missing; its parent must exist).

lost target:
  the run stops at the frame where the target is lost: that frame's row is NaN (dots: NaN for
  the lost dots), stop_reason says which frame and why ("lost at frame 12: ..."), and the
  frames after it are not tracked. The exit status is still 0. Bad input (no frames, --init
  outside the first frame or finding nothing there, an unknown method or --set key, a bad
  value) is one line on stderr and exit status 2.
"""

EXAMPLES = """\
examples:
  vservo track ssd --frames seq/image.%04d.pgm --init 40,30,32,32 --set normalise=zncc \\
      --out track.csv --draw overlays
  vservo track edge --frames clip.mp4 --init 100,80,100,160 --json
  vservo track dots --frames shots/ --init "120,80;200,82;198,160;118,158"
"""


class _Usage(Exception):
    """Bad input: one line on stderr, exit status 2."""


class _HelpWithSettings(argparse.Action):
    """``-h/--help``: the help, with every method's ``--set`` keys read from its settings
    dataclass (imported only now, so that ``vservo`` starts fast)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help=None):  # fmt: skip
        super().__init__(option_strings, dest, nargs=0, default=default, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        parser.epilog = _settings_epilog() + "\n" + EXAMPLES
        parser.print_help()
        parser.exit()


def _settings_epilog() -> str:
    from app.tracking.sequence import METHODS, settings_help

    lines = ["--set KEY=VALUE (repeatable), by method:"]
    for name, m in METHODS.items():
        try:
            rows = settings_help(m.settings_class())
        except ImportError:
            rows = ["(this method's module is not installed)"]
        lines.append(f"  {name}:")
        lines.extend(f"    {row}" for row in rows)
    return "\n".join(lines) + "\n"


def add_parser(sub) -> argparse.ArgumentParser:
    """Add ``track`` to ``vservo``'s subparsers ``sub``; the parser."""
    track = sub.add_parser(
        "track",
        help="track a feature through your own images or video (edge, ssd, dots)",
        description=DESCRIPTION,
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        add_help=False,
    )
    track.add_argument("-h", "--help", action=_HelpWithSettings,
                       help="show this help (with each method's --set keys) and exit")  # fmt: skip
    track.add_argument("method", metavar="METHOD", nargs="?", help="edge, ssd or dots")
    track.add_argument(
        "--frames", metavar="PATH", help="a directory of images, a printf pattern or a video file"
    )
    track.add_argument(
        "--init", metavar="SPEC", help="where the target is in the first frame (see above)"
    )
    track.add_argument(
        "--set",
        dest="settings",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a tracker setting (repeatable; the keys are listed below)",
    )
    track.add_argument("--out", metavar="FILE.csv", help="write the CSV here (default: stdout)")
    track.add_argument("--json", action="store_true", help="print one JSON object (see output)")
    track.add_argument("--draw", metavar="DIR", help="write each frame with its tracks as a PNG")
    track.add_argument("--max-frames", type=int, metavar="N", help="track at most N frames")
    return track


def run(args) -> int:
    """Run ``vservo track`` with parsed ``args``; the exit status."""
    try:
        return _run(args)
    except _Usage as err:
        print(f"vservo: {err}", file=sys.stderr)
        return EXIT_USAGE
    except ValueError as err:  # the trackers' and frame sources' bad input
        print(f"vservo: {' '.join(str(err).split())}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 130


def _run(args) -> int:
    name = getattr(args, "method", None)
    if not name:
        raise _Usage(f"track needs a METHOD: {', '.join(METHOD_NAMES)} (vservo track --help)")
    if name not in METHOD_NAMES:
        from app.tracking.sequence import method

        method(name)  # the one-line ValueError naming the methods
    if not args.frames:
        raise _Usage("track needs --frames PATH (a directory, a printf pattern or a video)")
    if not args.init:
        raise _Usage(f"track {name} needs --init SPEC: {_init_form(name)}")
    if args.max_frames is not None and args.max_frames < 1:
        raise _Usage(f"--max-frames {args.max_frames}: expected 1 or more")
    out = _writable_csv(args.out)
    draw = _draw_dir(args.draw)

    from app.tracking.frames import is_camera, open_frames
    from app.tracking.sequence import (
        csv_text,
        method,
        parse_settings,
        run_json,
        track,
        write_csv,
    )

    m = method(name)
    try:
        settings_class = m.settings_class()
    except ImportError as err:
        raise _Usage(f"track {name}: this method is not available here ({err})") from None
    settings = parse_settings(settings_class, args.settings, what=name)
    init = m.parse_init(args.init)
    if is_camera(args.frames) and args.max_frames is None:
        raise _Usage(f"--frames {args.frames} is a camera: give --max-frames N")
    source = open_frames(args.frames, at_end="hold")
    on_frame = None
    try:
        if draw is not None:
            draw.mkdir(exist_ok=True)
        on_frame = _progress() if sys.stderr.isatty() and not args.json else None
        result = track(name, source, init, settings, draw=draw, max_frames=args.max_frames,
                       on_frame=on_frame)  # fmt: skip
    finally:
        source.close()
        if on_frame is not None:
            print("\r\033[K", end="", file=sys.stderr, flush=True)  # the progress line
    if out is not None:
        try:
            write_csv(result, out)
        except OSError as err:
            raise _Usage(f"--out {out}: {err.strerror or err}") from None
    if args.json:
        summary = run_json(result)
        summary["out"] = str(out) if out else None
        summary["draw"] = str(draw) if draw else None
        print(json.dumps(summary))
    else:
        if out is None:
            sys.stdout.write(csv_text(result))
        held = f"tracked {result.tracked} of {result.frames} frames"
        print(f"vservo: track {name}: {held}; {result.stop_reason}", file=sys.stderr)
    return 0


def _init_form(name: str) -> str:
    from app.tracking.sequence import method

    return method(name).init_form


def _writable_csv(value: str | None) -> Path | None:
    """The --out path if a CSV can be written there (checked before the run)."""
    if value is None:
        return None
    path = Path(value)
    if path.suffix.lower() != ".csv":
        raise _Usage(f"--out {value}: the rows are written as .csv")
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise _Usage(f"--out {value}: is a directory")
    if not parent.is_dir():
        raise _Usage(f"--out {value}: the directory {parent} does not exist")
    if not os.access(parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise _Usage(f"--out {value}: not writable")
    return path


def _draw_dir(value: str | None) -> Path | None:
    """The --draw directory (made by the run if missing; its parent must exist)."""
    if value is None:
        return None
    path = Path(value)
    if path.exists() and not path.is_dir():
        raise _Usage(f"--draw {value}: is a file, not a directory")
    parent = path.parent if str(path.parent) else Path(".")
    if not path.exists() and not parent.is_dir():
        raise _Usage(f"--draw {value}: the directory {parent} does not exist")
    if not os.access(path if path.exists() else parent, os.W_OK):
        raise _Usage(f"--draw {value}: not writable")
    return path


def _progress():
    """``on_frame(k, count)`` keeping one line on the terminal up to date."""

    def on_frame(k: int, count: int) -> None:
        if k % 10 == 0:
            print(f"\r  track: frame {k + 1} of {count}", end="", file=sys.stderr, flush=True)

    return on_frame
