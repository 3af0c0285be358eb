"""Lesson 4c-estimation: what position-based control feeds back, estimated (tutorial IV-C).

A known target moves in front of two fixed cameras: a plate with a dark circular opening of
known diameter, four coplanar dots and four posts of different heights
(:mod:`app.world.plate_scene`). Six estimators run on every frame, on the same noisy
measurements (:mod:`app.estimation.plate_pipeline`): the opening's ellipse (IV-C-1a), 4
coplanar points and 6+ points (IV-C-1b), an EKF on the image points, and, with both cameras,
every point by the stacked equations (36) and the plate's pose by absolute orientation
(IV-C-2). The estimate is drawn as a ghost beside the truth
(:mod:`app.course.views.estimation`); single-camera estimates are of ``c_x_t`` and are placed
from where camera 1 really is.

The package: :mod:`.content` (parameters, equations, steps), :mod:`.sample` (the estimates
at the loop's sample), :mod:`.loop`, :mod:`.view`, :mod:`.checks`.
"""

from __future__ import annotations

from app.course.lesson import Lesson
from lessons.s4c_estimation.checks import CHECKS
from lessons.s4c_estimation.content import EQUATIONS, ID, PARAMS, STEPS
from lessons.s4c_estimation.loop import build, configure

LESSON = Lesson(
    id=ID,
    section="IV-C",
    title="Estimating position and pose from images",
    summary="One camera: an opening's ellipse, 4 coplanar points, 6+ points and an EKF; two "
    "cameras: points by the stacked equations (36) and the pose by absolute orientation.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((0.0, 0.7, 0.85), (0.8, 0.0, 0.5)),
)
