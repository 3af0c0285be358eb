"""A tracker run over a frame source: ``vservo track METHOD``, as a library.

:func:`track` starts a tracker on frame 0 with its initial spec, updates it on every frame in
order (frame 0 included: its row is the tracker's own fit of the spec on the first frame) and
returns a :class:`TrackRun`: one row per frame (``dots``: one per dot and frame), written by
:func:`write_csv` and summarised by :func:`run_json`. ``--draw DIR`` is ``draw=DIR``: one PNG
per frame, the tracker's windows and the trail so far drawn on the frame as read.

Methods and their CSV columns (image coordinates: x right, y down, (0, 0) the centre of the
top-left pixel; frames numbered from 0 in the order read):

- ``edge``: init ``x1,y1,x2,y2`` (a segment on the edge in frame 0); ``frame,x1,y1,x2,y2,rho,
  theta_deg,sites``: the tracked segment's ends, its line ``x cos(theta) + y sin(theta) = rho``
  and the number of sites its fit used.
- ``ssd``: init ``x,y,w,h`` (the window's top-left corner and size in frame 0; its centre is
  ``(x + (w-1)/2, y + (h-1)/2)``); ``frame,cx,cy,a11,a12,a21,a22,residual``: the window centre
  and the 2x2 linear part of the warp from template to image (identity for a translation).
- ``dots``: init ``x1,y1;x2,y2;...`` (approximate centroids in frame 0); ``frame,i,x,y,area``.

A target lost in frame 0 is bad input (the init found nothing there: ``ValueError``). A target
lost later ends the run: that frame's row is NaN (``dots``: NaN for the lost dots) and the
run's ``stop_reason`` says which frame and why; the frames after it are not tracked. Bad input
(an init outside the first frame, an unknown ``--set`` key, a bad value) is a ``ValueError``
with one line.
"""

from __future__ import annotations

import dataclasses
import difflib
import enum
import inspect
import io
import math
import re
import textwrap
import time
import types
import typing
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from app.imaging import palette
from app.tracking.frames import FrameSource

__all__ = [
    "METHODS",
    "Method",
    "TrackRun",
    "method",
    "parse_settings",
    "run_json",
    "settings_help",
    "settings_values",
    "track",
    "write_csv",
]

END_OF_FRAMES = "end of the frames"


# --- settings: ``--set KEY=VALUE`` from a settings dataclass's fields ----------------------------


def _field_types(cls) -> dict[str, object]:
    """Each field's type: its annotation, or (one that cannot be resolved) its default's."""
    try:
        hints = typing.get_type_hints(cls)
    except (NameError, TypeError):
        hints = {}
    out = {}
    for f in dataclasses.fields(cls):
        kind = hints.get(f.name, f.type)
        if isinstance(kind, str) and f.default is not dataclasses.MISSING:
            kind = type(f.default)
        out[f.name] = kind
    return out


def _unwrap_optional(kind) -> tuple[object, bool]:
    """``(T, True)`` for ``T | None``, else ``(kind, False)``."""
    if isinstance(kind, types.UnionType) or typing.get_origin(kind) is typing.Union:
        args = [a for a in typing.get_args(kind) if a is not type(None)]
        if len(args) == 1:
            return args[0], True
    return kind, False


def _convert(key: str, text: str, kind) -> object:
    """``text`` as a value of the field type ``kind`` (bool, int, float, str, an Enum such
    as a Choice by its values, or one of those or None)."""
    kind, optional = _unwrap_optional(kind)
    value = text.strip()
    if optional and value.lower() in ("none", ""):
        return None
    if isinstance(kind, type) and issubclass(kind, enum.Enum):
        for member in kind:
            if value == member.value or value.lower() == str(member.value).lower():
                return member
        choices = " | ".join(str(m.value) for m in kind)
        raise ValueError(f"--set {key}={text}: expected one of {choices}")
    if kind is bool:
        truth = {"true": True, "yes": True, "on": True, "1": True,
                 "false": False, "no": False, "off": False, "0": False}  # fmt: skip
        if value.lower() not in truth:
            raise ValueError(f"--set {key}={text}: expected true or false")
        return truth[value.lower()]
    if kind is int:
        try:
            return int(value)
        except ValueError:
            raise ValueError(f"--set {key}={text}: expected an int") from None
    if kind is float:
        try:
            number = float(value)
        except ValueError:
            raise ValueError(f"--set {key}={text}: expected a number") from None
        if math.isnan(number):
            raise ValueError(f"--set {key}={text}: expected a number")
        return number
    if kind is str:
        return value
    raise ValueError(f"--set {key}: a {kind} cannot be set from the command line")


def parse_settings(cls, items: Sequence[str], what: str = "") -> object:
    """An instance of the frozen settings dataclass ``cls`` from ``KEY=VALUE`` strings: every
    field is a key, its value converted to the field's type (Choice enums by their values);
    the dataclass's own checks (``__post_init__``) apply. One-line ``ValueError`` for an
    unknown key (naming the valid ones), a bad value or a repeated key."""
    kinds = _field_types(cls)
    values: dict[str, object] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--set takes KEY=VALUE, got {item!r}")
        if key not in kinds:
            near = difflib.get_close_matches(key, list(kinds), n=1)
            hint = f" (did you mean {near[0]}?)" if near else ""
            raise ValueError(
                f"--set {key}: no such key{' for ' + what if what else ''}{hint}; "
                f"the keys are {', '.join(kinds)}"
            )
        if key in values:
            raise ValueError(f"--set {key} is given twice")
        values[key] = _convert(key, text, kinds[key])
    try:
        return cls(**values)
    except (TypeError, ValueError) as err:
        raise ValueError(f"--set: {_one_line(err)}") from None


def settings_values(settings) -> dict[str, object]:
    """The settings as plain JSON values (enums by their values)."""
    out = {}
    for f in dataclasses.fields(settings):
        v = getattr(settings, f.name)
        out[f.name] = v.value if isinstance(v, enum.Enum) else v
    return out


def _field_comments(cls) -> dict[str, str]:
    """The comment after each field in the class's source (``window_px: int = 48  # ...``)."""
    try:
        source = inspect.getsource(cls)
    except (OSError, TypeError):
        return {}
    found = {}
    for m in re.finditer(r"^\s+(\w+)\s*:[^#\n]*#\s*(.+)$", source, re.M):
        found.setdefault(m.group(1), m.group(2).strip())
    return found


def settings_help(cls, width: int = 92) -> list[str]:
    """Lines for ``--help``, one entry per ``--set`` key: ``key=default``, then its type (or
    its choices) and the field's comment, wrapped to ``width``."""
    kinds = _field_types(cls)
    comments = _field_comments(cls)
    entries = []
    for f in dataclasses.fields(cls):
        kind, optional = _unwrap_optional(kinds[f.name])
        if isinstance(kind, type) and issubclass(kind, enum.Enum):
            kind_text = "one of " + " | ".join(str(m.value) for m in kind)
        else:
            kind_text = getattr(kind, "__name__", str(kind))
        if optional:
            kind_text += " or none"
        default = f.default if f.default is not dataclasses.MISSING else None
        if f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        default = default.value if isinstance(default, enum.Enum) else default
        default = str(default).lower() if isinstance(default, bool) else default
        comment = comments.get(f.name, "")
        entries.append((f"{f.name}={default}", kind_text + (f": {comment}" if comment else "")))
    if not entries:
        return []
    w0 = min(max(len(a) for a, _ in entries), 28)
    lines = []
    for head, text in entries:
        wrapped = textwrap.wrap(text, max(width - w0 - 2, 30)) or [""]
        if len(head) > w0:
            lines.append(head)
            lines.extend(" " * (w0 + 2) + w for w in wrapped)
            continue
        lines.append(f"{head:<{w0}}  {wrapped[0]}")
        lines.extend(" " * (w0 + 2) + w for w in wrapped[1:])
    return lines


def _one_line(err: BaseException) -> str:
    return " ".join(str(err).split()) or type(err).__name__


# --- init specs ---------------------------------------------------------------------------------


def _numbers(text: str, n: int | None, option: str, form: str) -> list[float]:
    parts = [p for p in re.split(r"[,\s]+", text.strip()) if p]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"{option} {text}: expected {form}") from None
    if (n is not None and len(values) != n) or not all(math.isfinite(v) for v in values):
        raise ValueError(f"{option} {text}: expected {form}")
    return values


def _inside(points: np.ndarray, size: tuple[int, int]) -> bool:
    h, w = size
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    return bool(np.all((p[:, 0] >= 0) & (p[:, 0] <= w - 1) & (p[:, 1] >= 0) & (p[:, 1] <= h - 1)))


# --- the methods --------------------------------------------------------------------------------

NAN = float("nan")

# colours (the palette's): what is tracked orange (its trail too, thin), sites found green,
# outliers and lost windows red, search windows light blue
_CURRENT = palette.CURRENT
_FOUND = palette.MEASURED_POINT
_OUTLIER = palette.ERROR
_TRAIL = palette.CURRENT
_WINDOW = palette.HIGHLIGHT
_INK = palette.INK
_PAPER = palette.PAPER


class Method(ABC):
    """One way of tracking: its init spec, settings, CSV columns, and drawing."""

    name: str
    init_form: str
    columns: tuple[str, ...]
    summary: str

    @abstractmethod
    def settings_class(self):
        """The settings dataclass whose fields are the method's ``--set`` keys."""

    @abstractmethod
    def parse_init(self, text: str) -> np.ndarray:
        """The ``--init`` text as numbers; ``ValueError`` naming the form it expects."""

    @abstractmethod
    def check_init(self, init: np.ndarray, size: tuple[int, int]) -> None:
        """``ValueError`` if ``init`` does not lie in a first frame of ``size`` (h, w)."""

    @abstractmethod
    def start(self, image: np.ndarray, init: np.ndarray, settings):
        """The tracker, started on the first frame."""

    def update(self, tracker, image: np.ndarray):
        return tracker.update(image)

    @abstractmethod
    def rows(self, k: int, result) -> list[tuple]:
        """Frame ``k``'s CSV rows (NaN where the target is lost)."""

    @abstractmethod
    def trail_points(self, result) -> np.ndarray:
        """The points (M,2) the trail follows (one per target), NaN where lost."""

    @abstractmethod
    def draw(self, canvas, spec, result) -> None:
        """The result drawn on the frame's overlay."""

    def status(self, settings, result) -> str:
        """A few words for the overlay's label (what was found)."""
        return ""


class EdgeMethod(Method):
    name = "edge"
    init_form = "x1,y1,x2,y2 (a segment on the edge in the first frame)"
    columns = ("frame", "x1", "y1", "x2", "y2", "rho", "theta_deg", "sites")
    summary = "an edge segment, by oriented windows along it and a robust line fit (VI-A)"

    def settings_class(self):
        from app.tracking.edges import EdgeSettings

        return EdgeSettings

    def parse_init(self, text: str) -> np.ndarray:
        values = _numbers(text, 4, "--init", "x1,y1,x2,y2 (4 numbers)")
        ends = np.array(values).reshape(2, 2)
        if np.hypot(*(ends[1] - ends[0])) < 2.0:
            raise ValueError(f"--init {text}: the segment's ends are less than 2 px apart")
        return ends

    def check_init(self, init: np.ndarray, size: tuple[int, int]) -> None:
        if not _inside(init, size):
            h, w = size
            raise ValueError(f"--init: the segment's ends are not both inside the {w}x{h} frame")

    def start(self, image, init, settings):
        from app.tracking.edges import EdgeSegmentTracker

        return EdgeSegmentTracker(image, (tuple(init[0]), tuple(init[1])), settings)

    def rows(self, k, result) -> list[tuple]:
        sites = int(result.sites)
        if not result.ok:
            return [(k, NAN, NAN, NAN, NAN, NAN, NAN, sites)]
        (x1, y1), (x2, y2) = np.asarray(result.ends, dtype=float)
        theta_deg = math.degrees(float(result.theta_rad))
        return [(k, x1, y1, x2, y2, float(result.rho), theta_deg, sites)]

    def trail_points(self, result) -> np.ndarray:
        if not result.ok:
            return np.full((1, 2), NAN)
        return np.asarray(result.ends, dtype=float).mean(axis=0, keepdims=True)

    def draw(self, canvas, spec, result) -> None:
        """Each site's window (green: an inlier of the fit; red: found but rejected, or not
        found), its edge point, and the tracked segment (orange)."""
        for site in result.windows:
            canvas.quad(site.corners, _FOUND if site.inlier else _OUTLIER)
        points = np.asarray(result.site_points, dtype=float).reshape(-1, 2)
        inliers = np.asarray(result.inliers, dtype=bool).reshape(-1)
        for point, inlier in zip(points, inliers, strict=False):
            canvas.cross(point, _FOUND if inlier else _OUTLIER, size_px=7)
        if result.ok:
            p, q = np.asarray(result.ends, dtype=float)
            canvas.segment(p, q, _CURRENT, 2)

    def status(self, settings, result) -> str:
        if not result.ok:
            return ""
        return f"theta {math.degrees(result.theta_rad):.2f} deg, {result.sites} sites"


def rect_corners(centre, linear, shape) -> np.ndarray:
    """The corners (4,2) [px] of a window of ``shape = (h, w)`` centred at ``centre`` with
    linear part ``linear`` (eq 60's mapping ``c + A x`` at ``x = (+-(w-1)/2, +-(h-1)/2)``),
    drawn half a pixel out so that the outline encloses the window's pixels."""
    h, w = shape[:2]
    hu, hv = w / 2.0, h / 2.0
    x = np.array([[-hu, -hv], [hu, -hv], [hu, hv], [-hu, hv]])
    return np.asarray(centre, dtype=float) + x @ np.asarray(linear, dtype=float).T


class SsdMethod(Method):
    name = "ssd"
    init_form = "x,y,w,h (the window's top-left corner and size in the first frame)"
    columns = ("frame", "cx", "cy", "a11", "a12", "a21", "a22", "residual")
    summary = "a window of grey levels, by SSD search or Gauss-Newton (VI-B)"

    def settings_class(self):
        from app.tracking.ssd import SsdSettings

        return SsdSettings

    def parse_init(self, text: str) -> np.ndarray:
        x, y, w, h = _numbers(text, 4, "--init", "x,y,w,h (4 numbers)")
        if w != int(w) or h != int(h) or w < 3 or h < 3:
            raise ValueError(f"--init {text}: w and h must be whole numbers of at least 3 px")
        return np.array([x, y, w, h])

    def check_init(self, init, size) -> None:
        x, y, w, h = init
        H, W = size
        if x < 0 or y < 0 or x + w - 1 > W - 1 or y + h - 1 > H - 1:
            raise ValueError(
                f"--init {x:g},{y:g},{w:g},{h:g}: the window is not inside the {W}x{H} frame"
            )

    def start(self, image, init, settings):
        from app.tracking.ssd import SsdTracker

        x, y, w, h = init
        return SsdTracker(image, (float(x), float(y), int(w), int(h)), settings)

    def rows(self, k, result) -> list[tuple]:
        residual = float(result.residual)
        if not result.ok:
            return [(k, NAN, NAN, NAN, NAN, NAN, NAN, residual)]
        cx, cy = np.asarray(result.centre, dtype=float).reshape(2)
        a = np.asarray(result.linear, dtype=float).reshape(2, 2)
        return [(k, cx, cy, a[0, 0], a[0, 1], a[1, 0], a[1, 1], residual)]

    def trail_points(self, result) -> np.ndarray:
        if not result.ok:
            return np.full((1, 2), NAN)
        return np.asarray(result.centre, dtype=float).reshape(1, 2)

    def draw(self, canvas, spec, result) -> None:
        if not result.ok:
            return
        corners = rect_corners(result.centre, result.linear, (int(spec[3]), int(spec[2])))
        canvas.quad(corners, _CURRENT, 2)
        canvas.cross(result.centre, _CURRENT)

    def status(self, settings, result) -> str:
        words = f"{settings.model.value}, {settings.search.value}"
        if settings.normalise.value != "none":
            words += f", {settings.normalise.value}"
        if settings.robust.value != "none":
            words += f", {settings.robust.value} ({100 * result.rejected:.0f} % rejected)"
        return f"{words}; residual {float(result.residual):.3f}"


class DotsMethod(Method):
    name = "dots"
    init_form = "x1,y1;x2,y2;... (approximate centroids in the first frame)"
    columns = ("frame", "i", "x", "y", "area")
    summary = "dots, by threshold and moments in a window around each (VI-D)"

    def settings_class(self):
        from app.tracking.blobs import DotSettings

        return DotSettings

    def parse_init(self, text: str) -> np.ndarray:
        form = "x1,y1;x2,y2;... (pairs of numbers)"
        values = _numbers(text.replace(";", " "), None, "--init", form)
        if not values or len(values) % 2:
            raise ValueError(f"--init {text}: expected {form}")
        return np.array(values).reshape(-1, 2)

    def check_init(self, init, size) -> None:
        h, w = size
        for i, (x, y) in enumerate(init):
            if not _inside([(x, y)], size):
                raise ValueError(f"--init: dot {i} ({x:g}, {y:g}) is outside the {w}x{h} frame")

    def start(self, image, init, settings):
        from app.tracking.blobs import DotTracker

        return DotTracker(image, init, settings)

    def rows(self, k, result) -> list[tuple]:
        centres = np.asarray(result.centres, dtype=float).reshape(-1, 2)
        areas = np.asarray(result.areas, dtype=float).reshape(-1)
        return [(k, i, centres[i, 0], centres[i, 1], areas[i]) for i in range(len(centres))]

    def trail_points(self, result) -> np.ndarray:
        return np.asarray(result.centres, dtype=float).reshape(-1, 2)

    def draw(self, canvas, spec, result) -> None:
        lost = set(result.lost)
        for i, win in enumerate(np.asarray(result.windows, dtype=float).reshape(-1, 4)):
            x, y, w, h = win
            if w > 0 and h > 0:
                corners = rect_corners((x + (w - 1) / 2, y + (h - 1) / 2), np.eye(2), (h, w))
                canvas.quad(corners, _OUTLIER if i in lost else _WINDOW)
        for e in result.ellipses:
            if e is not None:
                canvas.path(e.boundary(48), _FOUND, 1, closed=True)
        for c in np.asarray(result.centres, dtype=float).reshape(-1, 2):
            canvas.cross(c, _CURRENT)

    def status(self, settings, result) -> str:
        n = len(result.centres)
        return f"{n - len(result.lost)} of {n} dots"


METHODS: dict[str, Method] = {m.name: m for m in (EdgeMethod(), SsdMethod(), DotsMethod())}


def method(name: str) -> Method:
    """The method called ``name``; one-line ``ValueError`` naming the methods otherwise."""
    if name not in METHODS:
        near = difflib.get_close_matches(name, list(METHODS), n=1)
        hint = f" (did you mean {near[0]}?)" if near else ""
        raise ValueError(f"no tracking method {name!r}{hint}: the methods are {', '.join(METHODS)}")
    return METHODS[name]


# --- the run ------------------------------------------------------------------------------------


@dataclass
class TrackRun:
    """What a run over a frame source gave: ``rows`` (one per frame; ``dots``: per dot and
    frame) in ``columns``; ``frames`` in the source, ``read`` (frames the tracker saw),
    ``tracked`` (frames it tracked), ``lost_frame`` (None if it held to the end) and
    ``stop_reason``; ``update_s`` the wall time of each update [s]."""

    method: str
    columns: tuple[str, ...]
    source: str
    settings: dict
    init: list
    frames: int
    rows: list[tuple] = field(default_factory=list)
    read: int = 0
    tracked: int = 0
    lost_frame: int | None = None
    stop_reason: str = END_OF_FRAMES
    update_s: list[float] = field(default_factory=list)
    drawn: list[Path] = field(default_factory=list)

    @property
    def lost(self) -> bool:
        return self.lost_frame is not None


def track(
    name: str,
    source: FrameSource,
    init: str | np.ndarray,
    settings=None,
    draw: str | Path | None = None,
    max_frames: int | None = None,
    on_frame: Callable[[int, int], None] | None = None,
) -> TrackRun:
    """Run method ``name`` over ``source`` (frames 0 .. count - 1; a camera: ``max_frames``)
    from ``init`` (its spec's text, or the parsed array), with ``settings`` (the method's
    settings dataclass; None: its defaults). ``draw``: a directory that gets one PNG per
    frame (``frame-00000.png``, ...). ``on_frame(k, count)`` after each frame (a progress
    display). One-line ``ValueError`` for a bad init or settings."""
    m = method(name)
    if settings is None:
        settings = m.settings_class()()
    spec = m.parse_init(init) if isinstance(init, str) else np.asarray(init, dtype=float)
    m.check_init(spec, source.size)
    count = source.count if source.count is not None else (max_frames or 0)
    if max_frames is not None:
        count = min(count, max_frames)
    run = TrackRun(m.name, m.columns, source.describe(), settings_values(settings),
                   spec.tolist(), count)  # fmt: skip
    draw_dir = Path(draw) if draw is not None else None
    first = source.frame(0)
    try:
        tracker = m.start(first, spec, settings)
    except ValueError as err:
        raise ValueError(_one_line(err)) from None
    trail: list[np.ndarray] = []
    seen = getattr(source, "grabbed", None)  # a camera: track each new frame once
    for k in range(count):
        if k > 0 and seen is not None:
            seen = source.wait_for_new(seen)
        image = first if k == 0 else source.frame(k)
        t0 = time.perf_counter()
        result = m.update(tracker, image)
        run.update_s.append(time.perf_counter() - t0)
        if k == 0 and not result.ok:  # the init found nothing: bad input, not a lost target
            raise ValueError(f"{m.name}: in the first frame, {_one_line(result.reason)}")
        run.read = k + 1
        run.rows.extend(m.rows(k, result))
        trail.append(m.trail_points(result))
        if draw_dir is not None:
            run.drawn.append(_draw(m, source, k, spec, settings, result, trail, draw_dir))
        if on_frame is not None:
            on_frame(k, count)
        if not result.ok:
            run.lost_frame = k
            why = _one_line(result.reason or "the target was lost")
            run.stop_reason = f"lost at frame {k}: {why}"
            break
        run.tracked = k + 1
    return run


def _draw(m: Method, source, k, spec, settings, result, trail, folder: Path) -> Path:
    from app.imaging.track_overlay import Canvas

    canvas = Canvas(source.raw(k))
    points = np.stack(trail)  # (frames, targets, 2)
    for j in range(points.shape[1]):
        canvas.path(points[:, j], _TRAIL, 1)
    m.draw(canvas, spec, result)
    status = m.status(settings, result) if result.ok else "LOST"
    lines = [f"{m.name}  frame {k}  {status}".rstrip()]
    if not result.ok:
        lines.append(_one_line(result.reason)[:70])
    canvas.text(lines, _INK if result.ok else _OUTLIER, _PAPER)
    return canvas.save(folder / f"frame-{k:05d}.png")


# --- output -------------------------------------------------------------------------------------


def _cell(v) -> str:
    if isinstance(v, bool | np.bool_):
        return str(int(v))
    if isinstance(v, int | np.integer):
        return str(int(v))
    v = float(v)
    if math.isnan(v):
        return "nan"
    return f"{v:.4f}" if abs(v) >= 1e-3 or v == 0 else f"{v:.6g}"


def csv_text(run: TrackRun) -> str:
    """The run's rows as CSV text: a header line, then one line per row (NaN as ``nan``)."""
    out = io.StringIO()
    out.write(",".join(run.columns) + "\n")
    for row in run.rows:
        out.write(",".join(_cell(v) for v in row) + "\n")
    return out.getvalue()


def write_csv(run: TrackRun, path: str | Path) -> Path:
    """Write :func:`csv_text` to ``path``; OSError if it cannot."""
    path = Path(path)
    path.write_text(csv_text(run))
    return path


def _json_number(v):
    if isinstance(v, bool | np.bool_):
        return bool(v)
    if isinstance(v, int | np.integer):
        return int(v)
    v = float(v)
    return None if not math.isfinite(v) else round(v, 6)


def run_json(run: TrackRun, rows: bool = True) -> dict:
    """The run as a JSON-able object: ``method, source, frames, read, tracked, lost,
    lost_frame, stop_reason, settings, init, update_ms`` (mean and max) and, with ``rows``,
    ``columns`` and ``rows`` (NaN as null)."""
    times = np.asarray(run.update_s) * 1e3
    out = {
        "method": run.method,
        "source": run.source,
        "frames": run.frames,
        "read": run.read,
        "tracked": run.tracked,
        "lost": run.lost,
        "lost_frame": run.lost_frame,
        "stop_reason": run.stop_reason,
        "settings": run.settings,
        "init": run.init,
        "update_ms": {
            "mean": round(float(times.mean()), 4) if times.size else None,
            "max": round(float(times.max()), 4) if times.size else None,
        },
    }
    if rows:
        out["columns"] = list(run.columns)
        out["rows"] = [[_json_number(v) for v in row] for row in run.rows]
    return out
