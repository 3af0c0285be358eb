"""Lesson 5f-ibvs-vs-pbvs: image-based and position-based servoing from the same start, side by
side (tutorial V-F, with the calibration sensitivity of IV-D).

Lesson 5d's IBVS (55) and lesson 4b's eye-in-hand PBVS (32)-(34) (the runs of
:mod:`app.course.runs.ibvs` and :mod:`app.course.runs.pbvs`) are built from the same start and
the same goal image, stepped together (:class:`app.sim.side_by_side.SideBySide`) and drawn in
one scene: the IBVS camera (orange, with its image) and the PBVS camera (a purple ghost), both
trails in one camera image. The calibration errors and the depth choices act on both laws as in
their own lessons.

``content``: parameters, equations, steps; ``runs``: the two runs' parameters; ``measure``:
what is compared; ``view``: what is shown and the pair; ``checks``: the claims.
"""

from __future__ import annotations

from app.course.lesson import Lesson
from lessons.s5f_ibvs_vs_pbvs.checks import CHECKS
from lessons.s5f_ibvs_vs_pbvs.content import EQUATIONS, ID, PARAMS, STEPS
from lessons.s5f_ibvs_vs_pbvs.runs import configure
from lessons.s5f_ibvs_vs_pbvs.view import build

LESSON = Lesson(
    id=ID,
    section="V-F",
    title="IBVS and PBVS side by side",
    summary="The same start run with the image-based and the position-based law, drawn "
    "together: straight image paths against a straight 3D path, and what a calibration error "
    "does to each.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((0.6, -1.5, 1.5), (0.8, -0.05, 0.9)),  # beside the two cameras and the target
)
