"""Lesson 7-dynamics' loop: :mod:`app.course.runs.dynamics` drawn by
:mod:`app.course.views.dynamics`."""

from __future__ import annotations

from app.course.runs import dynamics
from app.course.views.dynamics import DynamicsView

__all__ = ["build", "configure"]

configure = dynamics.configure


def build(params):
    """The loop of ``params`` (ideal device or joint servo), near the goal, with its view."""
    return dynamics.build(params, DynamicsView())
