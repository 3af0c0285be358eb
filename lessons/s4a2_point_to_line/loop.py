"""Lesson 4a-point-to-line's loop: a :class:`~app.sim.station_loop.PointToLineLoop` built by
:mod:`app.course.runs.point_to_line`, drawn by :mod:`app.course.views.point_to_line`."""

from __future__ import annotations

from app.course.lesson import resolve_params
from app.course.runs.point_to_line import point_to_line_loop
from app.course.runs.station import configure_station as configure
from app.course.views.point_to_line import draw_view
from app.sim.station_loop import PointToLineLoop
from lessons.s4a2_point_to_line.content import ID, PARAMS

__all__ = ["build", "configure", "run_headless"]


def build(params) -> PointToLineLoop:
    """The rod's point(s) to the line S1-S2, with the added motions the params set."""
    return point_to_line_loop(params, draw_view)


def run_headless(**over) -> PointToLineLoop:
    """Build with the defaults overridden by ``over`` and run until the run stops."""
    loop = build(resolve_params(PARAMS, ID, over))
    loop.run()
    return loop
