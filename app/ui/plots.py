"""Live uPlot charts of a view's :class:`~app.course.view.Plot` s, made the first time each appears.

A plot keeps its chart while its name, series labels and scales stay the same; otherwise the
chart is made again. Log-scale plots show e(t) = e(0) exp(-K t) as a straight line of slope -K.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from app.course.view import Plot

__all__ = ["LivePlots"]

# A chart made from fewer points has an undefined x range, and uPlot (viser 1.x's client) keeps
# it undefined through every later update of a visible chart: the line is never drawn.
MIN_POINTS = 2
COLORS = ("#d62728", "#2ca02c", "#1f77b4", "#ff9896", "#98df8a", "#aec7e8", "#9467bd", "#8c564b")


def flat_as_said(plot: Plot) -> Plot:
    """A plot whose data is one value so far (all zero, say) gets a range around it and a
    title that says so: uPlot would label its axis 0, 0, 0."""
    if plot.log_y or plot.y_range is not None or not plot.series:
        return plot
    values = np.concatenate([np.asarray(v, dtype=float).ravel() for _, v, *_ in plot.series])
    values = values[np.isfinite(values)]
    if not values.size or np.ptp(values) > 0:
        return plot
    level = float(values[0])
    half = max(1.0, abs(level) * 0.1)
    said = "all zero so far" if level == 0 else f"constant so far, {level:g}"
    return dataclasses.replace(plot, name=f"{plot.name} ({said})", y_range=(level - half,
                               level + half))  # fmt: skip


def _options(plot: Plot) -> dict:
    scales = {"x": {"time": False}}
    if plot.log_y:
        scales["y"] = {"distr": 3}
    if plot.y_range is not None:
        scales["y"] = {"auto": False, "range": [float(v) for v in plot.y_range]}
    series = [{"label": plot.x_label}]
    for i, (label, _, *color) in enumerate(plot.series):
        stroke = "#" + bytes(int(c) for c in color[0]).hex() if color else COLORS[i % len(COLORS)]
        series.append({"label": label, "stroke": stroke, "width": 2})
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
            plot = flat_as_said(shown)
            names.add(shown.name)
            labels = tuple((label, *color) for label, _, *color in plot.series)
            data = (plot.x, *(values for _, values, *_ in plot.series))
            key = (labels, plot.y_range, plot.log_y, plot.name)
            known = self.charts.get(shown.name)
            if known is not None and known[0] == key:
                known[1].data = data
                continue
            if known is not None:
                known[1].remove()
            with self.container:
                chart = self.gui.add_uplot(
                    data, title=plot.name, aspect=2.0, order=order, **_options(plot)
                )  # in the view's order, also when one is made again
            self.charts[shown.name] = (key, chart)
        for name in [n for n in self.charts if n not in names]:
            self.charts.pop(name)[1].remove()

    def remove(self) -> None:
        for _, chart in self.charts.values():
            chart.remove()
        self.charts.clear()
