"""Lesson 6a-edge-tracking: oriented acquisition windows on a moving edge (tutorial VI-A,
eq 60).

A dark bar moves slowly over a light background, rendered with its edges exactly known; its
top edge is tracked by the tutorial's window (row convolution with a Prewitt-like mask,
column and diagonal sums, a sub-pixel peak, brackets at +/- alpha, the update of the window)
and, with several windows, by a robust line through them. The window's contents are shown
magnified, the errors against the truth plotted; a distracting edge shows the tutorial's
mistracking and what the robust fit does about it.

The package: :mod:`.scene` (the bar, its truth, its image), :mod:`.content` (parameters,
equations, steps), :mod:`.loop`, :mod:`.view`, :mod:`.checks`; the tracker is
:mod:`app.tracking.edges`.
"""

from __future__ import annotations

from app.course.lesson import Lesson
from app.course.views.screen import SCREEN_VIEWPOINT
from lessons.s6a_edge_tracking.checks import CHECKS
from lessons.s6a_edge_tracking.content import EQUATIONS, ID, PARAMS, STEPS
from lessons.s6a_edge_tracking.loop import build, configure

LESSON = Lesson(
    id=ID,
    section="VI-A",
    title="Edge tracking with oriented windows",
    summary="A moving bar's edge tracked by the tutorial's oriented window: Prewitt row "
    "convolution, column and diagonal sums, a sub-pixel peak, brackets at +/- alpha; a "
    "distracting edge, and a robust line through several windows.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=SCREEN_VIEWPOINT,  # in front of the camera image
)
