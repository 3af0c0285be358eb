"""Lesson 2c-projection: perspective, scaled orthographic and affine cameras (II-C, eqs 16-18).

One box, seen three ways. Perspective (16) is the real camera; scaled orthography (17) uses one
scale ``s = lambda / z_bar`` for the whole box (``z_bar`` = depth of the box's centroid); the
affine camera (18) is fitted by linear least squares to the perspective images of a small
calibration cube of 27 points around a *fit point* on the box's depth axis. Everything is in
the camera frame (x right, y down, z forward) and on the image plane in metres; errors are
converted to pixels for the student.

The package: :mod:`.content` (parameters, equations, steps), :mod:`.analysis` (the box and
the models compared on it), :mod:`.view` (what is shown), :mod:`.loop`, :mod:`.checks`.
"""

from __future__ import annotations

from app.course.lesson import Lesson
from lessons.s2c_projection.checks import CHECKS
from lessons.s2c_projection.content import EQUATIONS, ID, PARAMS, STEPS
from lessons.s2c_projection.loop import build, configure

LESSON = Lesson(
    id=ID,
    section="II-C",
    title="Camera projection models",
    summary="One box imaged by perspective (16), scaled orthography (17) and an affine camera "
    "(18) fitted by linear regression: where the linear models hold and where they fail.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
)
