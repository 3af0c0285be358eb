"""Lesson 4a-point-to-line: tool points to the line through S1 and S2 (tutorial IV-A, 29-31).

The Panda holds a rod between its fingers: one point (29), then the whole rod (30)-(31), to
a line seen by a fixed camera; what the constraint fixes, and the slide and turn it leaves
free. The package: :mod:`.content` (parameters, equations, steps), :mod:`.loop` (a
:class:`~app.sim.station_loop.PointToLineLoop`, the pipeline composed of the stages of
:mod:`app.sim.stages.station` as in lesson 4a-point-to-point, built by
:mod:`app.course.runs.point_to_line`, drawn by :mod:`app.course.views.point_to_line`),
:mod:`.checks`.
"""

from __future__ import annotations

from app.course.lesson import Lesson
from lessons.s4a2_point_to_line.checks import CHECKS
from lessons.s4a2_point_to_line.content import EQUATIONS, ID, PARAMS, STEPS
from lessons.s4a2_point_to_line.loop import build, configure

LESSON = Lesson(
    id=ID,
    section="IV-A",
    title="Point to line: one point, then a rod on the line",
    summary="The tip of a rod to a line (29), then the whole rod onto it (30)-(31): what the "
    "constraint fixes, and the slide and turn it leaves free.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((1.15, 0.85, 1.1), (0.62, 0.05, 0.72)),  # facing the fixed camera
)
