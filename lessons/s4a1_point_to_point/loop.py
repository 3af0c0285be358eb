"""Lesson 4a-point-to-point's loop: a :class:`~app.sim.station_loop.PointToPointLoop` built by
:mod:`app.course.runs.point_to_point`, drawn by :mod:`app.course.views.point_to_point`."""

from __future__ import annotations

from app.course.lesson import resolve_params
from app.course.runs.point_to_point import point_to_point_loop
from app.course.runs.station import configure_station as configure
from app.course.views.point_to_point import draw_view
from app.sim.station_loop import PointToPointLoop
from lessons.s4a1_point_to_point.content import ID, PARAMS

__all__ = ["build", "configure", "run_headless"]


def build(params) -> PointToPointLoop:
    """The fingertip P to the stationing point S, with the camera and law the params choose."""
    return point_to_point_loop(params, draw_view)


def run_headless(**over) -> PointToPointLoop:
    """Build with the defaults overridden by ``over`` and run until the run stops."""
    loop = build(resolve_params(PARAMS, ID, over))
    loop.run()
    return loop
