"""The previous run as a ghost (app/ui/ghost.py): which run it is, and what it adds to a view."""

from __future__ import annotations

import contextlib
from types import SimpleNamespace

import numpy as np

from app.course.view import CameraView, ImagePanel, ImageTrail, Plot, Polyline, View
from app.ui.ghost import (
    GHOST_PREFIX,
    IMAGE_GREY,
    RunGhost,
    faded,
    merged_x,
    plot_with_ghost,
)
from app.ui.plots import GHOST_DASH, GHOST_LABEL, LivePlots, ghost_color

T = 0.04  # [s] sample period of the fake runs


def _view(tag: float, k: int) -> View:
    """A run's view after ``k`` samples; ``tag`` tells the runs apart in every item."""
    t = np.arange(k) * T
    trail = np.column_stack([np.arange(k) + tag, np.full(k, tag)])
    return View(
        lines=[
            Polyline(
                "camera path",
                np.column_stack([t, t, np.full(k, tag)]),
                (255, 140, 40),
                0.004,
                trail=True,
            ),
            Polyline("a rod", np.array([[0, 0, 0], [0, 0, tag]]), (20, 20, 20)),
        ],  # fmt: skip
        plots=[Plot("error", t, (("e", tag * np.ones(k)),))],
        images=[
            ImagePanel(
                "camera image",
                np.zeros((4, 4, 3), np.uint8),
                trails=(ImageTrail(trail, (200, 120, 40)),),
            )
        ],  # fmt: skip
    )


def _snap(revision: int, k: int, tag: float, lesson: str = "5d", animated: bool = True, **params):
    return SimpleNamespace(
        lesson_id=lesson,
        revision=revision,
        k=k,
        params={"gain": 0.5, **params},
        animated=animated,
        view=_view(tag, k),
        stop_reason=None,
    )


def _ghost_tag(ghost: RunGhost) -> float | None:
    if ghost.ghost is None:
        return None
    (line,) = ghost.ghost.lines
    return float(line.points_world[0, 2])


def test_a_new_run_with_other_parameters_keeps_the_one_it_replaces() -> None:
    ghost = RunGhost()
    ghost.take(_snap(1, 0, tag=1))
    ghost.take(_snap(1, 50, tag=1))
    assert ghost.ghost is None  # one run so far: nothing to compare with
    ghost.take(_snap(2, 0, tag=2, gain=1.0))  # gain doubled: a new run
    assert _ghost_tag(ghost) == 1
    assert set(ghost.ghost.plots) == {"error"} and len(ghost.ghost.plots["error"].x) == 50
    assert [t.points_px[0, 1] for t in ghost.ghost.image_trails["camera image"]] == [1.0]
    ghost.take(_snap(2, 30, tag=2, gain=1.0))
    ghost.take(_snap(3, 0, tag=3, gain=2.0))  # the next new run drops the first one
    assert _ghost_tag(ghost) == 2


def test_a_plain_reset_keeps_the_ghost_of_the_last_run_that_differed() -> None:
    ghost = RunGhost()
    ghost.take(_snap(1, 40, tag=1))
    ghost.take(_snap(2, 0, tag=2, gain=1.0))
    ghost.take(_snap(2, 40, tag=2, gain=1.0))
    ghost.take(_snap(3, 0, tag=3, gain=1.0))  # Reset, nothing changed: a repeat of run 2
    ghost.take(_snap(3, 40, tag=3, gain=1.0))
    assert _ghost_tag(ghost) == 1
    ghost.take(_snap(4, 0, tag=4, gain=1.0))  # Play again after the end: the same
    assert _ghost_tag(ghost) == 1


def test_without_a_ghost_even_a_repeat_becomes_one() -> None:
    """A step's set-up restarts with the settings of the run before: that run is still the one
    to compare with once the student changes a live value and plays."""
    ghost = RunGhost()
    ghost.take(_snap(1, 40, tag=1))
    ghost.take(_snap(2, 0, tag=2))
    assert _ghost_tag(ghost) == 1


def test_a_run_without_samples_never_becomes_the_ghost() -> None:
    ghost = RunGhost()
    ghost.take(_snap(1, 40, tag=1))
    ghost.take(_snap(2, 0, tag=2, gain=1.0))
    ghost.take(_snap(3, 0, tag=3, gain=2.0))  # run 2 never took a sample
    assert _ghost_tag(ghost) == 1


def test_a_run_ran_with_the_values_of_its_first_sample() -> None:
    """A live value set before Play belongs to the run; one set after its end, to the next."""
    ghost = RunGhost()
    ghost.take(_snap(1, 40, tag=1))
    ghost.take(_snap(2, 0, tag=2))  # set-up: the defaults again (run 1 becomes the ghost)
    ghost.take(_snap(2, 0, tag=2, gain=1.0))  # a live change before Play
    ghost.take(_snap(2, 40, tag=2, gain=1.0))
    ghost.take(_snap(2, 40, tag=2, gain=2.0))  # changed after the end: for the next run
    ghost.take(_snap(3, 0, tag=3, gain=2.0))
    assert _ghost_tag(ghost) == 2  # run 2 ran with gain 1, not 2
    ghost.take(_snap(3, 40, tag=3, gain=2.0))
    ghost.take(_snap(4, 0, tag=4, gain=2.0))  # a repeat of run 3: the ghost stays
    assert _ghost_tag(ghost) == 2


def test_a_lesson_switch_or_a_scene_without_time_has_no_ghost() -> None:
    ghost = RunGhost()
    ghost.take(_snap(1, 40, tag=1))
    ghost.take(_snap(2, 0, tag=2, gain=1.0))
    assert ghost.ghost is not None
    ghost.take(_snap(1, 0, tag=5, lesson="5f"))
    assert ghost.ghost is None
    ghost.take(_snap(1, 40, tag=5, lesson="5f"))
    ghost.take(_snap(2, 0, tag=6, lesson="5f", animated=False, gain=1.0))
    assert ghost.ghost is None


def test_the_ghost_is_drawn_faded_thinner_and_named_previous_run() -> None:
    ghost = RunGhost()
    ghost.take(_snap(1, 40, tag=1))
    calls = []

    def ghosted(trails):
        calls.append(trails)
        return np.full((4, 4, 3), 7, np.uint8)

    snap = _snap(2, 3, tag=2, gain=1.0)
    panel = snap.view.images[0]
    snap.view.images[0] = ImagePanel(panel.name, panel.image_rgb, trails=panel.trails,
                                     ghosted=ghosted)  # fmt: skip
    snap.view.cameras = [CameraView("camera", np.eye(4), 0.5, 4 / 3, image_rgb=panel.image_rgb)]
    shown = ghost.show(snap)
    names = [line.name for line in shown.lines]
    assert names == [GHOST_PREFIX + "camera path", "camera path", "a rod"]  # geometry: no ghost
    line = shown.lines[0]
    assert line.color == faded((255, 140, 40), 0.6) == (255, 209, 169)
    assert line.thickness == 0.002 and not line.trail
    (trails,) = calls  # the ghost's image trails, faded toward grey, under the new marks
    assert trails[0].color == faded((200, 120, 40), 0.45, IMAGE_GREY)
    assert trails[0].points_px[0, 1] == 1.0 and len(trails[0].points_px) == 40
    assert shown.images[0].image_rgb[0, 0, 0] == 7
    assert shown.cameras[0].image_rgb is shown.images[0].image_rgb  # the frustum shows it too
    (plot,) = shown.plots
    assert len(plot.x) == 40  # the previous run's whole time span
    assert np.isnan(plot.series[0][1][3:]).all() and (plot.series[0][1][:3] == 2).all()
    assert (plot.ghost_series[0][1] == 1).all()
    assert len(snap.view.lines) == 2 and not snap.view.plots[0].ghost_series  # left as it was
    ghost.enabled = False
    assert ghost.show(snap) is snap.view


def test_a_log_plot_shows_the_ghost_up_to_now_while_the_run_goes_on() -> None:
    """uPlot draws the end of a series on a log scale as a drop to zero: fine where a run
    ended, wrong at 'now'."""
    ghost = RunGhost()
    ghost.take(_snap(1, 40, tag=1))
    snap = _snap(2, 10, tag=2, gain=1.0)
    snap.view.plots.append(Plot("log", np.arange(10) * T, (("e", np.ones(10)),), log_y=True))
    linear, log = ghost.show(snap).plots
    assert len(linear.x) == 40 and len(log.x) == 10  # the linear plot shows the ghost's future
    ghost.ghost.plots["log"] = Plot("log", np.arange(40) * T, (("e", np.ones(40)),), log_y=True)
    assert len(ghost.show(snap).plots[1].x) == 10
    snap.stop_reason = "converged"  # the run has ended: both runs whole
    assert len(ghost.show(snap).plots[1].x) == 40


def test_merged_x_is_the_union_and_places_each_run() -> None:
    a = np.arange(5) * 0.04
    b = np.arange(3) * 0.1  # another period: 0, 0.1, 0.2
    x, ia, ib = merged_x(a, b)
    assert np.allclose(x, [0, 0.04, 0.08, 0.1, 0.12, 0.16, 0.2])
    assert np.allclose(x[ia], a) and np.allclose(x[ib], b)
    y, _, _ = merged_x(np.arange(4) * 0.04, np.cumsum(np.full(4, 0.04)) - 0.04)  # rounding apart
    assert len(y) == 4
    plot = Plot("p", a, (("s", a * 10, (1, 2, 3)),))
    ghost = Plot("p", b, (("s", b * 100, (1, 2, 3)),))
    merged = plot_with_ghost(plot, ghost)
    label, values, color = merged.series[0]
    assert label == "s" and color == (1, 2, 3)
    assert np.allclose(values[ia], a * 10) and np.isnan(values[ib[1:]]).all()
    assert np.allclose(merged.ghost_series[0][1][ib], b * 100)


class _Chart:
    def __init__(self, data, options):
        self.data, self.options = data, options

    def remove(self) -> None:
        pass


class _Gui:
    def __init__(self):
        self.made: list[_Chart] = []

    def add_uplot(self, data, **options):
        self.made.append(_Chart(data, options))
        return self.made[-1]


def test_a_plot_draws_the_ghost_series_faded_dashed_and_labelled() -> None:
    gui = _Gui()
    plots = LivePlots(gui, contextlib.nullcontext())
    x = np.arange(4) * T
    plot = Plot("error", x, (("e", x + 1.0), ("f", x + 2.0, (10, 20, 30))),
                ghost_series=(("e", x * 0), ("f", x * 0 + 5, (10, 20, 30))))  # fmt: skip
    plots.update([plot])
    (chart,) = gui.made
    series = chart.options["series"]
    assert [s["label"] for s in series] == ["t [s]", "e", "f", "e" + GHOST_LABEL, "f" + GHOST_LABEL]
    assert series[3]["stroke"] == ghost_color(0, ()) and series[3]["dash"] == GHOST_DASH
    assert series[4]["stroke"] == "#91959a"  # (10, 20, 30) + 0.55 (245, 235, 225)
    assert series[2]["stroke"] == "#0a141e" and "dash" not in series[2]
    assert len(chart.data) == 5 and (chart.data[4] == 5).all()
    plots.update([Plot("error", x, plot.series)])  # the ghost is gone: the chart is made again
    assert len(gui.made) == 2 and len(gui.made[1].data) == 3


def test_every_lesson_marks_its_traced_paths_as_trails() -> None:
    """A path the run traces (named '... path' or '... trail') is what a ghost keeps in 3D."""
    from app.course.lesson import all_lessons

    unmarked = []
    for lesson in all_lessons().values():
        loop = lesson.start(lesson.defaults())
        for _ in range(3):
            if not loop.stopped:
                loop.step()
        for line in loop.view().lines:
            traced = "path" in line.name or "trail" in line.name
            if traced and not line.trail:
                unmarked.append(f"{lesson.id}: {line.name}")
    assert not unmarked, unmarked
