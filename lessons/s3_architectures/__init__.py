"""Lesson 3-architectures: Sanderson and Weiss's taxonomy on a Panda with joint dynamics
(tutorial Section III, Figs. 3-6; EOL and ECL with eqs 21 and 24).

The package: :mod:`.content` (parameters, equations, steps), :mod:`.loop` (the run of
:mod:`app.course.runs.architectures` drawn by :mod:`app.course.views.architectures`),
:mod:`.checks`.
"""

from __future__ import annotations

from app.course.lesson import Lesson
from lessons.s3_architectures.checks import CHECKS
from lessons.s3_architectures.content import EQUATIONS, ID, PARAMS, STEPS
from lessons.s3_architectures.loop import build, configure

LESSON = Lesson(
    id=ID,
    section="III",
    title="Servoing architectures: look-and-move, direct, EOL and ECL",
    summary="Sanderson and Weiss's taxonomy on a Panda with joint dynamics: a fast joint "
    "servo under vision, vision alone, and what observing the tool buys.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
)
