"""Live uPlot charts of a view's :class:`~app.course.view.Plot` s, made the first time each appears.

A plot keeps its chart while its name, series labels and scales stay the same; otherwise the
chart is made again. Log-scale plots show e(t) = e(0) exp(-K t) as a straight line of slope -K.
A plot's ``ghost_series`` (a previous run's, :mod:`app.ui.ghost`) follow its series, each in
the colour of the series at the same place faded toward white, thinner and dashed, labelled
"(previous run)".
"""

from __future__ import annotations

import dataclasses

import numpy as np

from app.course.view import Plot
from app.ui.retire import retire

__all__ = ["LivePlots"]

# A chart made from fewer points has an undefined x range, and uPlot (viser 1.x's client) keeps
# it undefined through every later update of a visible chart: the line is never drawn.
MIN_POINTS = 2
COLORS = ("#d62728", "#2ca02c", "#1f77b4", "#ff9896", "#98df8a", "#aec7e8", "#9467bd", "#8c564b")
GHOST_LABEL = " (previous run)"
GHOST_FADE = 0.55  # share of white in a ghost series' colour
GHOST_DASH = (6.0, 4.0)  # [px] dash, gap


def flat_as_said(plot: Plot) -> Plot:
    """A plot whose data is one value so far (all zero, say) gets a range around it and a
    title that says so: uPlot would label its axis 0, 0, 0."""
    if plot.log_y or plot.y_range is not None or not plot.series:
        return plot
    every = (*plot.series, *plot.ghost_series)
    values = np.concatenate([np.asarray(v, dtype=float).ravel() for _, v, *_ in every])
    values = values[np.isfinite(values)]
    if not values.size or np.ptp(values) > 0:
        return plot
    level = float(values[0])
    half = max(1.0, abs(level) * 0.1)
    said = "all zero so far" if level == 0 else f"constant so far, {level:g}"
    return dataclasses.replace(plot, name=f"{plot.name} ({said})", y_range=(level - half,
                               level + half))  # fmt: skip


def ranged_if_gap_first(plot: Plot) -> Plot:
    """A linear plot with no range of its own whose series starts with NaN (a value not
    measured) gets the range of its finite values: uPlot (viser 1.x's client) starts an
    automatic range at a series' first value, NaN counts as one, and the chart draws nothing."""
    if plot.log_y or plot.y_range is not None or not plot.series:
        return plot
    every = [np.asarray(v, dtype=float).ravel() for _, v, *_ in (*plot.series,
             *plot.ghost_series)]  # fmt: skip
    if not any(v.size and np.isnan(v[0]) for v in every):
        return plot
    values = np.concatenate(every)
    values = values[np.isfinite(values)]
    if not values.size:
        return plot
    low, high = float(values.min()), float(values.max())
    margin = 0.05 * (high - low) or max(1.0, abs(low) * 0.1)
    return dataclasses.replace(plot, y_range=(low - margin, high + margin))


def drop_said(plot: Plot) -> Plot:
    """A log plot with a series that ends before the others (a run shorter than its ghost)
    says so in its title: uPlot draws such an end as a line dropping to the axis (NaN, 0 and
    negative values alike; viser sends Float64Arrays, which hold no null gap), which reads like
    an error falling to zero."""
    if not plot.log_y:
        return plot
    every = (*plot.series, *plot.ghost_series)
    if not any(np.size(v) and np.isnan(np.asarray(v, dtype=float)[-1]) for _, v, *_ in every):
        return plot
    return dataclasses.replace(plot, name=f"{plot.name} · a line drops where its run ended")


def _rgb(i: int, color: tuple) -> tuple[int, int, int]:
    """The colour of series ``i``: its own (``color`` is ``()`` or ``(rgb,)``) or the i-th."""
    if color:
        return tuple(int(c) for c in color[0])
    hex_color = COLORS[i % len(COLORS)]
    return tuple(int(hex_color[k : k + 2], 16) for k in (1, 3, 5))


def _hex(rgb) -> str:
    return "#" + bytes(int(c) for c in rgb).hex()


def ghost_color(i: int, color: tuple) -> str:
    """The stroke of ghost series ``i``: series i's colour, faded toward white."""
    rgb = np.asarray(_rgb(i, color), dtype=float)
    return _hex(np.round(rgb + GHOST_FADE * (255.0 - rgb)).astype(int))


def _options(plot: Plot) -> dict:
    scales = {"x": {"time": False}}
    if plot.log_y:
        scales["y"] = {"distr": 3}
    if plot.y_range is not None:
        scales["y"] = {"auto": False, "range": [float(v) for v in plot.y_range]}
    series = [{"label": plot.x_label}]
    for i, (label, _, *color) in enumerate(plot.series):
        series.append({"label": label, "stroke": _hex(_rgb(i, color)), "width": 2})
    for i, (label, _, *color) in enumerate(plot.ghost_series):
        series.append(
            {"label": label + GHOST_LABEL, "stroke": ghost_color(i, color), "width": 1.5,
             "dash": GHOST_DASH}
        )  # fmt: skip
    # Room above the plot area: the top y tick label ("1,000") is drawn half above it.
    return {"series": tuple(series), "scales": scales, "padding": (12, 12, 0, 0)}


class LivePlots:
    """The charts inside ``container`` (a tab) of ``gui``."""

    def __init__(self, gui, container):
        self.gui = gui
        self.container = container
        self.charts: dict[str, tuple[tuple, object]] = {}  # name -> (what it was made from, chart)

    def update(self, plots: list[Plot]) -> None:
        names = set()
        for order, shown in enumerate(plots):
            if len(shown.x) < MIN_POINTS:
                continue  # no chart yet, or the run was reset: made again when data comes
            plot = drop_said(ranged_if_gap_first(flat_as_said(shown)))
            names.add(shown.name)
            every = (*plot.series, *plot.ghost_series)
            labels = (
                tuple((label, *color) for label, _, *color in plot.series),
                tuple((label, *color) for label, _, *color in plot.ghost_series),
            )
            data = (plot.x, *(np.asarray(values, dtype=float) for _, values, *_ in every))
            key = (labels, plot.y_range, plot.log_y, plot.name)
            known = self.charts.get(shown.name)
            if known is not None and known[0] == key:
                known[1].data = data
                continue
            if known is not None:
                retire([known[1]])
            with self.container:
                chart = self.gui.add_uplot(
                    data, title=plot.name, aspect=2.0, order=order, **_options(plot)
                )  # in the view's order, also when one is made again
            self.charts[shown.name] = (key, chart)
        for name in [n for n in self.charts if n not in names]:
            retire([self.charts.pop(name)[1]])

    def remove(self) -> None:
        retire(chart for _, chart in self.charts.values())
        self.charts.clear()
