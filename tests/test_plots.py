"""Live charts (app/ui/plots.py): made only from data that gives them a range."""

from __future__ import annotations

import contextlib

import numpy as np

from app.course.view import Plot
from app.ui.plots import LivePlots


class FakeChart:
    def __init__(self, data):
        self.data = data
        self.visible = True  # retired charts are hidden at once, removed a little later
        self.removed = False

    def remove(self) -> None:
        self.removed = True


class FakeGui:
    def __init__(self):
        self.made: list[FakeChart] = []

    def add_uplot(self, data, **_):
        self.made.append(FakeChart(data))
        return self.made[-1]


def _plot(n: int) -> Plot:
    return Plot("e", np.arange(n) * 0.04, (("e", np.linspace(100.0, 1.0, n)),), log_y=True)


def test_a_chart_waits_for_two_points_and_is_made_again_after_a_reset() -> None:
    """uPlot keeps the undefined x range of a chart made from 0 or 1 points through every
    later update of a visible chart (seen in the browser: an empty chart all run long)."""
    gui = FakeGui()
    plots = LivePlots(gui, contextlib.nullcontext())
    plots.update([_plot(0)])
    plots.update([_plot(1)])
    assert gui.made == []
    plots.update([_plot(2)])
    plots.update([_plot(30)])
    assert len(gui.made) == 1 and len(gui.made[0].data[0]) == 30
    plots.update([_plot(0)])  # Reset: the run starts again
    assert not gui.made[0].visible and not plots.charts
    plots.update([_plot(3)])
    assert len(gui.made) == 2 and len(gui.made[1].data[0]) == 3


def test_a_plot_of_zeros_says_so_and_gets_a_range() -> None:
    """All zero so far (a joint that has not moved): the title says it, the axis has a span."""
    gui = FakeGui()
    plots = LivePlots(gui, contextlib.nullcontext())
    x = np.arange(5) * 0.04
    plots.update([Plot("speed", x, (("v", np.zeros(5)),))])
    ((key, _),) = plots.charts.values()
    assert key[3] == "speed (all zero so far)" and key[1] == (-1.0, 1.0)
    plots.update([Plot("speed", x, (("v", np.array([0, 0, 0.5, 1, 2.0])),))])
    ((key, _),) = plots.charts.values()
    assert key[3] == "speed" and key[1] is None and not gui.made[0].visible  # made again


def test_a_series_that_starts_unmeasured_gets_the_range_of_its_values() -> None:
    """uPlot's automatic range starts at a series' first value: a NaN there blanks the chart."""
    from app.ui.plots import ranged_if_gap_first

    gap_first = Plot("error", np.arange(4.0), [("e", np.array([np.nan, 1.0, 3.0, 2.0]))])
    ranged = ranged_if_gap_first(gap_first)
    assert ranged.y_range is not None and ranged.y_range[0] < 1.0 and ranged.y_range[1] > 3.0
    measured = Plot("error", np.arange(3.0), [("e", np.array([1.0, np.nan, 2.0]))])
    assert ranged_if_gap_first(measured) is measured  # a gap later does not blank it


def test_a_log_plot_whose_run_ended_early_says_why_its_line_drops() -> None:
    from app.ui.plots import drop_said

    ended = Plot("e", np.arange(3.0), [("e", np.array([100.0, 10.0, np.nan]))],
                 log_y=True, ghost_series=[("e", np.array([100.0, 30.0, 9.0]))])  # fmt: skip
    assert "drops where its run ended" in drop_said(ended).name
    whole = Plot("e", np.arange(3.0), [("e", np.array([100.0, 10.0, 1.0]))], log_y=True)
    assert drop_said(whole) is whole
