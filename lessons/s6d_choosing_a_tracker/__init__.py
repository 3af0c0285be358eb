"""Lesson 6d-choosing-a-tracker: VI-D's four ways to track a circular opening, under changing
light and background, and an observer through an occlusion (tutorial VI-D).

The package: :mod:`.content` (parameters, equations, steps), :mod:`.loop`, :mod:`.checks`; the
run is :mod:`app.course.runs.opening`'s, the methods :mod:`app.tracking.opening_methods`'.
"""

from __future__ import annotations

from app.course.lesson import Lesson
from app.course.views.screen import SCREEN_VIEWPOINT
from lessons.s6d_choosing_a_tracker.checks import CHECKS
from lessons.s6d_choosing_a_tracker.content import EQUATIONS, ID, PARAMS, STEPS
from lessons.s6d_choosing_a_tracker.loop import build, configure

LESSON = Lesson(
    id=ID,
    section="VI-D",
    title="Choosing a tracker: a circular opening four ways",
    summary="Threshold and moments, normalised SSD, SSD on the first image, and edges with an "
    "ellipse fit, side by side on one opening under changing light, background and occlusion.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=SCREEN_VIEWPOINT,  # in front of the camera image
)
