"""A live plot drawn into an image with OpenCV, as the browser's uPlot chart shows it.

``plot`` is anything with the fields of :class:`app.course.view.Plot` (``name``, ``x``,
``series`` of ``(label, values)`` or ``(label, values, rgb)``, ``x_label``, ``log_y``,
``y_range``): its title on top, the axes with ticks and their values, one line per series in
the browser's colour (:data:`SERIES_COLORS` when the series names none), the x label, and a
legend of the series names. A log plot has decade ticks and leaves out values <= 0, as uPlot
does; a plot whose data is one value says so in its title, as the browser does. A plot's
``ghost_series`` (an earlier run's, on the same x) are drawn as the browser draws them: in
their series' colour faded toward white, thinner, dashed, named "(previous run)". Images are
RGB; y grows upwards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from app.imaging import palette
from app.imaging.unicode_text import draw_text, ellipsize, text_width, wrap

__all__ = ["SERIES_COLORS", "Axes", "draw_plot", "plot_image", "series_colors"]

# The strokes the browser gives series that name no colour, in order (app/ui/plots.py).
SERIES_COLORS = (
    "#d62728", "#2ca02c", "#1f77b4", "#ff9896", "#98df8a", "#aec7e8", "#9467bd", "#8c564b",
)  # fmt: skip
# How the browser draws a previous run's series (app/ui/plots.py).
GHOST_LABEL = " (previous run)"
GHOST_FADE = 0.55  # share of white in a ghost series' colour
GHOST_DASH = (6.0, 4.0)  # [px] dash, gap
TITLE_PX = 15  # [px] font sizes
TICK_PX = 12
LABEL_PX = 13
LEGEND_ROW_PX = LABEL_PX + 8  # [px] a legend row, descenders included
SHIFT = 4  # fractional bits of the lines' sub-pixel coordinates
GRID = (228, 228, 228)
FRAME = palette.DARK_GREY
Color = tuple[int, int, int]


def _rgb(hex_color: str) -> Color:
    value = hex_color.lstrip("#")
    return (int(value[0:2], 16), int(value[2:4], 16), int(value[4:6], 16))


def series_colors(series) -> list[Color]:
    """Each of ``series``' RGB colour: its own, else the browser's default for its place."""
    return [
        tuple(int(c) for c in color[0]) if color else _rgb(SERIES_COLORS[i % len(SERIES_COLORS)])
        for i, (_, _, *color) in enumerate(series)
    ]


def _ghost_colors(ghosts) -> list[Color]:
    return [
        tuple(int(round(c + GHOST_FADE * (255 - c))) for c in rgb) for rgb in series_colors(ghosts)
    ]


@dataclass(frozen=True)
class Axes:
    """Where a plot's data lands: the axes box [px] (inclusive) and the data limits."""

    left: int
    top: int
    right: int
    bottom: int
    x_limits: tuple[float, float]
    y_limits: tuple[float, float]  # data values (a log plot: positive)
    log_y: bool

    def _y_scaled(self, y: np.ndarray) -> tuple[np.ndarray, float, float]:
        lo, hi = self.y_limits
        if self.log_y:
            with np.errstate(divide="ignore", invalid="ignore"):
                return np.log10(np.where(y > 0, y, np.nan)), math.log10(lo), math.log10(hi)
        return y, lo, hi

    def to_px(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Column and row [px] (float) of data points; NaN where a log plot has y <= 0."""
        x = np.asarray(x, dtype=float)
        ys, lo, hi = self._y_scaled(np.asarray(y, dtype=float))
        x0, x1 = self.x_limits
        col = self.left + (x - x0) / (x1 - x0) * (self.right - self.left)
        row = self.bottom - (ys - lo) / (hi - lo) * (self.bottom - self.top)  # y up
        return col, row


def plot_image(plot, size_px: tuple[int, int]) -> np.ndarray:
    """``plot`` drawn on a white (h, w, 3) RGB image; ``size_px`` is (w, h)."""
    w, h = size_px
    image = np.full((h, w, 3), 255, np.uint8)
    draw_plot(image, plot)
    return image


def draw_plot(image: np.ndarray, plot) -> Axes:
    """``plot`` drawn over all of ``image`` (RGB, in place); where its axes went."""
    h, w = image.shape[:2]
    x = np.asarray(plot.x, dtype=float)
    ghosts = tuple(getattr(plot, "ghost_series", ()))
    values = [np.asarray(v, dtype=float).reshape(-1) for _, v, *_ in plot.series]
    ghost_values = [np.asarray(v, dtype=float).reshape(-1) for _, v, *_ in ghosts]
    colors = series_colors(plot.series)
    ghost_colors = _ghost_colors(ghosts)
    y_limits, said = _y_limits(values + ghost_values, plot.log_y, plot.y_range)
    title = f"{plot.name} ({said})" if said else plot.name

    title_lines = wrap(title, w - 16, TITLE_PX, max_lines=2)
    top = 8 + len(title_lines) * (TITLE_PX + 5) + 8
    for i, line in enumerate(title_lines):
        draw_text(image, line, (8, 8 + TITLE_PX + i * (TITLE_PX + 5)), palette.INK, TITLE_PX)
    entries = [(label, c, False) for (label, *_), c in zip(plot.series, colors, strict=True)]
    entries += [  # (name, colour, dashed) of each line, the ghosts after the series
        (label + GHOST_LABEL, c, True) for (label, *_), c in zip(ghosts, ghost_colors, strict=True)
    ]
    legend_rows = _legend_rows([name for name, *_ in entries], w - 16)
    legend_h = len(legend_rows) * LEGEND_ROW_PX
    bottom = h - 4 - legend_h - (TICK_PX + 10) - (LABEL_PX + 10)
    y_ticks = _log_ticks(*y_limits) if plot.log_y else _ticks(*y_limits)
    y_texts = [_tick_text(v, y_ticks, plot.log_y) for v in y_ticks]
    left = 10 + max((text_width(t, TICK_PX) for t in y_texts), default=0) + 6
    axes = Axes(left, top, w - 14, max(bottom, top + 10), _x_limits(x), y_limits, plot.log_y)

    x_ticks = _ticks(*axes.x_limits)
    cols, _ = axes.to_px(x_ticks, np.ones_like(x_ticks))
    tick_base = axes.bottom + TICK_PX + 6
    for value, col in zip(x_ticks, cols, strict=True):
        c = int(round(col))
        cv2.line(image, (c, axes.top), (c, axes.bottom), GRID, 1)
        _centred(image, _tick_text(value, x_ticks, False), c, tick_base, TICK_PX)
    _, rows = axes.to_px(np.full(len(y_ticks), axes.x_limits[0]), y_ticks)
    for text, row in zip(y_texts, rows, strict=True):
        r = int(round(row))
        cv2.line(image, (axes.left, r), (axes.right, r), GRID, 1)
        origin = (axes.left - 6 - text_width(text, TICK_PX), r + TICK_PX // 2 - 1)
        draw_text(image, text, origin, palette.DARK_GREY, TICK_PX)
    middle = (axes.left + axes.right) // 2
    label_base = axes.bottom + TICK_PX + 10 + LABEL_PX + 6
    _centred(image, ellipsize(plot.x_label, w - 16, LABEL_PX), middle, label_base, LABEL_PX)

    finite = [v[np.isfinite(v) & ((v > 0) if plot.log_y else True)] for v in values + ghost_values]
    if len(x) == 0 or not any(f.size for f in finite):
        middle_row = (axes.top + axes.bottom) // 2
        _centred(image, "no data yet", middle, middle_row, LABEL_PX, palette.MID_GREY)
    for ghost_values_i, color in zip(ghost_values, ghost_colors, strict=True):  # under
        _draw_line(image, axes, x, ghost_values_i[: len(x)], color, dashed=True)
    for series_values, color in zip(values, colors, strict=True):
        _draw_line(image, axes, x, series_values[: len(x)], color)
    cv2.rectangle(image, (axes.left, axes.top), (axes.right, axes.bottom), FRAME, 1)
    _draw_legend(image, legend_rows, entries, label_base + 4)
    return axes


def _centred(
    image, text: str, centre_px: int, base_px: int, size_px: int, color=palette.DARK_GREY
) -> None:
    """``text`` centred on column ``centre_px``, its baseline on row ``base_px``."""
    draw_text(image, text, (centre_px - text_width(text, size_px) // 2, base_px), color, size_px)


def _draw_line(
    image: np.ndarray, axes: Axes, x: np.ndarray, y: np.ndarray, color, dashed: bool = False
) -> None:
    """One series as a polyline clipped to the axes box, broken where a value is missing;
    ``dashed``: thin and dashed (a previous run's)."""
    n = min(len(x), len(y))
    col, row = axes.to_px(x[:n], y[:n])
    ok = np.isfinite(col) & np.isfinite(row)
    box = image[axes.top : axes.bottom + 1, axes.left : axes.right + 1]  # drawing is clipped
    reach = 4 * max(image.shape[:2])  # far outside the box: clamped, still outside
    points = np.stack([col - axes.left, row - axes.top], axis=1).clip(-reach, reach)
    runs = np.split(np.arange(n), np.flatnonzero(np.diff(ok.astype(int)) != 0) + 1)
    lines = [_envelope(points[idx]) for idx in runs if idx.size and ok[idx[0]]]
    if dashed:
        lines = [dash for line in lines for dash in _dashes(line, *GHOST_DASH)]
    fixed = [np.round(p * (1 << SHIFT)).astype(np.int32) for p in lines]
    if any(len(p) > 1 for p in fixed):
        thickness = 1 if dashed else 2
        drawn = [p for p in fixed if len(p) > 1]
        cv2.polylines(box, drawn, False, color, thickness, cv2.LINE_AA, SHIFT)
    for p in (p for p in fixed if len(p) == 1):  # a lone point: a dot, as uPlot shows it
        cv2.circle(box, tuple(int(v) for v in p[0]), 3 << SHIFT, color, -1, cv2.LINE_AA, SHIFT)


def _dashes(points: np.ndarray, dash_px: float, gap_px: float) -> list[np.ndarray]:
    """The pieces of the polyline ``points`` (N,2) [px] that a dash pattern draws."""
    if len(points) < 2:
        return [points]
    along = np.r_[0.0, np.cumsum(np.hypot(*np.diff(points, axis=0).T))]  # [px] arc length
    period = dash_px + gap_px
    pieces = []
    for start in np.arange(0.0, along[-1], period):
        end = min(start + dash_px, along[-1])
        at = np.r_[start, along[(along > start) & (along < end)], end]
        pieces.append(np.stack([np.interp(at, along, points[:, i]) for i in (0, 1)], axis=1))
    return pieces


def _envelope(points: np.ndarray) -> np.ndarray:
    """A run of (col, row) points; where it has more than two points per pixel column, per
    column its lowest and highest point, in the order the run passes them: nearly the same
    pixels, drawn in a fraction of the time."""
    column = np.floor(points[:, 0])
    starts = np.r_[0, np.flatnonzero(np.diff(column)) + 1]
    if len(points) <= 2 * len(starts):
        return points
    ends = np.r_[starts[1:], len(points)] - 1
    col = points[starts, 0]
    low = np.minimum.reduceat(points[:, 1], starts)
    high = np.maximum.reduceat(points[:, 1], starts)
    falling = points[ends, 1] >= points[starts, 1]  # rows grow: the line goes down
    first, second = np.where(falling, low, high), np.where(falling, high, low)
    return np.stack([np.stack([col, first], 1), np.stack([col, second], 1)], 1).reshape(-1, 2)


def _legend_rows(labels: list[str], width_px: int) -> list[list[int]]:
    """Series indices per legend row, each entry a swatch and its name."""
    rows: list[list[int]] = []
    used = width_px + 1
    for i, label in enumerate(labels):
        entry = 22 + min(text_width(label, LABEL_PX), width_px - 22) + 14
        if used + entry > width_px:
            rows.append([])
            used = 0
        rows[-1].append(i)
        used += entry
    return rows


def _draw_legend(image, rows, entries, top_px: int) -> None:
    """Each entry (name, colour, dashed) as a short line in its colour and its name."""
    w = image.shape[1]
    for r, row in enumerate(rows):
        base = top_px + r * LEGEND_ROW_PX + LABEL_PX + 2
        x = 8
        for i in row:
            name, color, dashed = entries[i]
            if dashed:
                for a in (x, x + 10):
                    cv2.line(image, (a, base - 4), (a + 6, base - 4), color, 2, cv2.LINE_AA)
            else:
                cv2.line(image, (x, base - 4), (x + 16, base - 4), color, 3, cv2.LINE_AA)
            label = ellipsize(name, w - x - 30, LABEL_PX)
            x = draw_text(image, label, (x + 22, base), palette.INK, LABEL_PX) + 14


def _x_limits(x: np.ndarray) -> tuple[float, float]:
    finite = x[np.isfinite(x)]
    if not finite.size:
        return (0.0, 1.0)
    lo, hi = float(finite.min()), float(finite.max())
    return (lo, hi) if hi > lo else (lo - 0.5, hi + 0.5)


def _y_limits(values, log_y: bool, y_range) -> tuple[tuple[float, float], str]:
    """The y limits, and what the title says of flat data ("" if nothing)."""
    if y_range is not None and y_range[1] > y_range[0] and (y_range[0] > 0 or not log_y):
        return (float(y_range[0]), float(y_range[1])), ""
    data = np.concatenate(values) if values else np.zeros(0)
    data = data[np.isfinite(data)]
    if log_y:
        data = data[data > 0]
        if not data.size:
            return (0.1, 10.0), ""
        lo, hi = math.floor(math.log10(data.min())), math.ceil(math.log10(data.max()))
        return (10.0**lo, 10.0 ** max(hi, lo + 1)), ""
    if not data.size:
        return (-1.0, 1.0), ""
    lo, hi = float(data.min()), float(data.max())
    if hi == lo:  # as the browser: a range around the one value, and the title says so
        half = max(1.0, abs(lo) * 0.1)
        said = "all zero so far" if lo == 0 else f"constant so far, {lo:g}"
        return (lo - half, lo + half), said
    pad = 0.05 * (hi - lo)
    return (lo - pad, hi + pad), ""


def _ticks(lo: float, hi: float, count: int = 5) -> np.ndarray:
    """Round values (1, 2 or 5 times a power of ten apart) inside [lo, hi]."""
    if not hi > lo:
        return np.array([lo])
    raw = (hi - lo) / count
    power = 10.0 ** math.floor(math.log10(raw))
    step = next(m * power for m in (1, 2, 5, 10) if m * power >= raw)
    first = math.ceil(lo / step - 1e-9)
    ticks = np.arange(first, math.floor(hi / step + 1e-9) + 1) * step
    return np.where(np.abs(ticks) < step * 1e-9, 0.0, ticks)


def _log_ticks(lo: float, hi: float) -> np.ndarray:
    """The powers of ten in [lo, hi] (every other one if there are many)."""
    exponents = np.arange(math.ceil(math.log10(lo) - 1e-9), math.floor(math.log10(hi) + 1e-9) + 1)
    stride = max(1, math.ceil(len(exponents) / 7))
    return 10.0 ** exponents[::stride]


def _tick_text(value: float, ticks: np.ndarray, log_y: bool) -> str:
    """A tick's value as uPlot writes it: grouped thousands, as many decimals as the step."""
    if log_y:
        exponent = round(math.log10(value))
        return f"{value:,.{max(0, -exponent)}f}" if -4 <= exponent <= 5 else f"1e{exponent}"
    step = float(np.min(np.diff(ticks))) if len(ticks) > 1 else abs(value) or 1.0
    if abs(value) >= 1e7 or (step < 1e-4 and value != 0):
        return f"{value:.3g}"
    decimals = max(0, -math.floor(math.log10(step) + 1e-9))
    return f"{value:,.{decimals}f}"
