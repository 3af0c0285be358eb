"""Lesson 3's loop: the run of :mod:`app.course.runs.architectures`, drawn by
:mod:`app.course.views.architectures`."""

from __future__ import annotations

from app.course.lesson import resolve_params
from app.course.runs.architectures import JointStepLoop, architecture_loop, configure
from app.course.views.architectures import ArchitectureView
from app.sim.architectures import ArchitectureRun
from lessons.s3_architectures.content import ID, PARAMS

__all__ = ["build", "configure", "run_headless"]


def build(params) -> ArchitectureRun | JointStepLoop:
    """The arm with its joint dynamics, the chosen task and structure, as a runnable loop."""
    return architecture_loop(params, ArchitectureView())


def run_headless(**over) -> ArchitectureRun | JointStepLoop:
    """Build with the defaults overridden by ``over`` and run until the run stops."""
    loop = build(resolve_params(PARAMS, ID, over))
    loop.run()
    return loop
