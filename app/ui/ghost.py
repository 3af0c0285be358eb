"""The previous run as a ghost: what it traced, kept when the next run starts and drawn faded
beside the new one, so that two runs can be compared in one picture.

Which run is the ghost (:meth:`RunGhost.take`, fed every snapshot of a tab):

- when a new run starts (Reset, Play after the end, a start parameter, a step's set-up: a new
  ``revision``), the run it replaces becomes the ghost if it took samples and it ran with
  other parameters than the new run, or if there is no ghost yet;
- a new run with the same parameters as the one it replaces (a plain Reset, Play again after
  the end) keeps the ghost there is: the ghost stays the last run that differed;
- the parameters a run ran with are those of its first snapshot with a sample (a live value
  set before Play belongs to the run; one set after its end belongs to the next);
- one ghost at a time; none for a scene without time, none across a lesson switch.

What the ghost shows (:meth:`RunGhost.dress`): the run's trails in 3D (``Polyline.trail``),
fainter and thinner, its plot lines as the plots' ``ghost_series`` on a common x (the plots
draw them faded and dashed, "(previous run)"; a log-scale plot shows the ghost only up to the
new run's latest sample while the new run goes on, since uPlot draws a series that ends early
on a log scale as a drop to zero, which marks well where a run ended but not where it is
now), and its image trails under the new run's marks
in every image panel that can draw them (``ImagePanel.ghosted``), faded toward grey so that
they read on the light target and the dark wall. No viser here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.course.view import ImagePanel, ImageTrail, Plot, Polyline, View

__all__ = ["GHOST_PREFIX", "GhostRun", "RunGhost", "faded", "merged_x", "plot_with_ghost"]

GHOST_PREFIX = "previous run · "  # the name of a ghost's item in the 3D scene
LINE_FADE = 0.6  # share of white in a ghost trail's colour in 3D
LINE_THINNING = 0.5  # a ghost trail's thickness, as a share of the trail's
IMAGE_FADE = 0.45  # share of grey in a ghost trail's colour in a camera image
IMAGE_GREY = (150, 150, 150)  # between the light target (215-235) and the dark wall (58-70)
WHITE = (255, 255, 255)


def faded(color, amount: float, toward=WHITE) -> tuple[int, int, int]:
    """``color`` (RGB 0-255) mixed with ``toward``: ``amount`` 0 keeps it, 1 gives ``toward``."""
    mixed = (1.0 - amount) * np.asarray(color, float) + amount * np.asarray(toward, float)
    return tuple(int(round(c)) for c in mixed)


@dataclass(frozen=True)
class GhostRun:
    """What a run leaves to compare with: its 3D trails, its plots by name, and its image
    trails by panel name (taken from the run's last view)."""

    lines: tuple[Polyline, ...]
    plots: dict[str, Plot]
    image_trails: dict[str, tuple[ImageTrail, ...]]

    @classmethod
    def of(cls, view: View) -> GhostRun:
        return cls(
            lines=tuple(line for line in view.lines if line.trail and len(line.points_world) > 1),
            plots={plot.name: plot for plot in view.plots if len(plot.x)},
            image_trails={panel.name: panel.trails for panel in view.images if panel.trails},
        )


class RunGhost:
    """The ghost of one tab: :meth:`show` a snapshot to get its view with the ghost in it
    (the rule is in the module docstring). ``enabled = False`` shows views as they are."""

    def __init__(self) -> None:
        self.enabled = True
        self.ghost: GhostRun | None = None
        self._lesson: str | None = None
        self._revision: int | None = None
        self._ran_with: dict[str, Any] | None = None  # the current run's parameters
        self._last: View | None = None  # the current run's latest view with a sample

    def clear(self) -> None:
        """Forget the ghost (the next run that differs makes a new one)."""
        self.ghost = None

    def show(self, snap) -> View:
        """Take ``snap`` (a :class:`~app.course.runner.Snapshot`) and return its view with
        the ghost in it."""
        self.take(snap)
        return self.dress(snap.view, going=snap.stop_reason is None and snap.k > 0)

    def take(self, snap) -> None:
        """Follow the runs of a tab through its snapshots (any object with ``lesson_id``,
        ``revision``, ``k``, ``params``, ``animated``, ``stop_reason`` and ``view``)."""
        if not snap.animated:  # a scene without time has no runs to compare
            self.ghost, self._lesson = None, None
            return
        if snap.lesson_id != self._lesson:
            self.ghost, self._lesson = None, snap.lesson_id
            self._revision, self._ran_with, self._last = snap.revision, None, None
        elif snap.revision != self._revision:  # a new run: the one it replaces may stay
            if self._last is not None and (
                self.ghost is None or not _same(self._ran_with, snap.params)
            ):
                self.ghost = GhostRun.of(self._last)
            self._revision, self._ran_with, self._last = snap.revision, None, None
        if snap.k > 0:
            if self._ran_with is None:
                self._ran_with = dict(snap.params)
            self._last = snap.view

    def dress(self, view: View, going: bool = False) -> View:
        """``view`` with the ghost's trails, plot lines and image trails added (a new View;
        ``view`` itself is left as it is); ``going``: the run has samples and goes on."""
        ghost = self.ghost
        if ghost is None or not self.enabled:
            return view
        lines = [
            dataclasses.replace(
                line,
                name=GHOST_PREFIX + line.name,
                color=faded(line.color, LINE_FADE),
                thickness=line.thickness * LINE_THINNING,
                trail=False,
            )
            for line in ghost.lines
        ]
        plots = [
            plot_with_ghost(
                plot,
                ghost.plots[plot.name],
                until=plot.x[-1] if going and plot.log_y and len(plot.x) else None,
            )
            if plot.name in ghost.plots
            else plot
            for plot in view.plots
        ]
        images, swapped = [], {}
        for panel in view.images:
            shown = _panel_with_ghost(panel, ghost.image_trails.get(panel.name, ()))
            if shown is not panel:
                swapped[id(panel.image_rgb)] = shown.image_rgb
            images.append(shown)
        cameras = [  # a frustum that carries a panel's image carries the ghosted one
            dataclasses.replace(c, image_rgb=swapped[id(c.image_rgb)])
            if c.image_rgb is not None and id(c.image_rgb) in swapped
            else c
            for c in view.cameras
        ]
        return dataclasses.replace(
            view, lines=[*lines, *view.lines], plots=plots, images=images, cameras=cameras
        )


def _same(a: dict | None, b: dict) -> bool:
    """Whether two runs' parameters are the same (values that do not compare: not)."""
    try:
        return a is not None and bool(a == dict(b))
    except (TypeError, ValueError):
        return False


def _panel_with_ghost(panel: ImagePanel, trails: tuple[ImageTrail, ...]) -> ImagePanel:
    if not trails or panel.ghosted is None:
        return panel
    shown = tuple(ImageTrail(t.points_px, faded(t.color, IMAGE_FADE, IMAGE_GREY)) for t in trails)
    return dataclasses.replace(panel, image_rgb=panel.ghosted(shown))


def merged_x(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The sorted union of two x arrays (values closer than 1e-9 of their scale are one), and
    where each value of ``a`` and of ``b`` sits in it."""
    both = np.concatenate([np.asarray(a, float), np.asarray(b, float)])
    order = np.argsort(both, kind="stable")
    ordered = both[order]
    tolerance = 1e-9 * max(1.0, float(np.max(np.abs(ordered), initial=0.0)))
    starts = np.concatenate([[True], np.diff(ordered) > tolerance])
    slot = np.empty(len(both), dtype=int)
    slot[order] = np.cumsum(starts) - 1
    return ordered[starts], slot[: len(a)], slot[len(a) :]


def _spread(values, where: np.ndarray, n: int) -> np.ndarray:
    out = np.full(n, np.nan)
    out[where] = np.asarray(values, dtype=float)
    return out


def plot_with_ghost(plot: Plot, ghost: Plot, until: float | None = None) -> Plot:
    """``plot`` on the union of its x and the ghost's (up to ``until`` if given), with the
    ghost's series as its ``ghost_series`` (each series NaN where its run has no sample)."""
    x, here, there = merged_x(plot.x, ghost.x)
    n = len(x)
    series = tuple((label, _spread(v, here, n), *rest) for label, v, *rest in plot.series)
    ghosts = tuple((label, _spread(v, there, n), *rest) for label, v, *rest in ghost.series)
    if until is not None:
        keep = x <= until + 1e-9 * max(1.0, abs(until))
        x = x[keep]
        series = tuple((label, v[keep], *rest) for label, v, *rest in series)
        ghosts = tuple((label, v[keep], *rest) for label, v, *rest in ghosts)
    return dataclasses.replace(plot, x=x, series=series, ghost_series=ghosts)
