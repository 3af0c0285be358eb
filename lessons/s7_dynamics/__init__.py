"""Lesson 7-dynamics: the servo loop as a discrete-time system (tutorial Section VII).

Lesson 5d's IBVS near its goal, sampled at the camera period with a latency budget in
milliseconds, on the ideal device or with lesson 3's joint servo in the plant; the
closed-loop poles in the z-plane as the gain rises, and the measured stability bound against
the analytic one. The package: :mod:`.content`, :mod:`.loop`, :mod:`.checks`.
"""

from __future__ import annotations

from app.course.lesson import Lesson
from app.course.views.screen import SCREEN_VIEWPOINT
from lessons.s7_dynamics.checks import CHECKS
from lessons.s7_dynamics.content import EQUATIONS, ID, PARAMS, STEPS
from lessons.s7_dynamics.loop import build, configure

LESSON = Lesson(
    id=ID,
    section="VII",
    title="The servo loop as a discrete-time system",
    summary="Frame period and latency make the loop a sampled system: raise the gain until "
    "the poles leave the unit circle, at 2 sin(π / (2 (2d + 1))) / T.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=SCREEN_VIEWPOINT,  # in front of the z-plane
)
