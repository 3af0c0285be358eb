"""Lesson 4a-point-to-point: a tool point to a stationing point (tutorial IV-A, eqs 20-28).

The Panda's fingertip P (the TCP) is driven to a stationing point S, seen by a fixed camera
(eqs 21, 24) or a camera on the hand (eqs 23, 25), with the camera's pose and the robot's
kinematics believed wrong. The package: :mod:`.content` (parameters, equations, steps),
:mod:`.loop` (a :class:`~app.sim.station_loop.PointToPointLoop`, the pipeline composed of
the stages of :mod:`app.sim.stages.station` as in lesson 4a-point-to-line, built by
:mod:`app.course.runs.point_to_point`, drawn by :mod:`app.course.views.point_to_point`),
:mod:`.checks`.
"""

from __future__ import annotations

from app.course.lesson import Lesson
from lessons.s4a1_point_to_point.checks import CHECKS
from lessons.s4a1_point_to_point.content import EQUATIONS, ID, PARAMS, STEPS
from lessons.s4a1_point_to_point.loop import build, configure

LESSON = Lesson(
    id=ID,
    section="IV-A",
    title="Point to point: fixed and eye-in-hand, EOL and ECL",
    summary="The Panda's fingertip to a stationing point, with the camera's pose and the "
    "robot's kinematics believed wrong: which errors move the end point, and which do not.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((1.05, 0.75, 1.1), (0.48, 0.0, 0.76)),  # facing the fixed camera
)
