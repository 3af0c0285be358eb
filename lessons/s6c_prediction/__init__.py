"""Lesson 6c-prediction: feature prediction (tutorial VI-C), and VI-D's observer.

Three dots on a card shuttle across the image; a threshold-and-moments tracker
(:mod:`app.tracking.blobs`) finds each in a search window centred on its prediction: none (the
last position), the commanded motion ``f + tau J_v u`` (VI-C's equation), or an alpha-beta,
alpha-beta-gamma or Kalman filter (:mod:`app.tracking.predict`). An observer
(:mod:`app.tracking.observer`) coasts each dot through an occlusion, and gives up on a long one.

With ``images = video`` the frames are the server's video (``vservo serve --video PATH``):
the same tracker, predictors and observers on dots seeded on its first frame, with no truth
(:mod:`.video`); the checks and the guided steps stay on the rendered scene.

The package: :mod:`.content` (parameters, equations, steps), :mod:`.scene` (the dots, the
tracker, the observers, frame by frame), :mod:`.video` (the same on the server's video),
:mod:`.view`, :mod:`.loop`, :mod:`.checks`.
"""

from __future__ import annotations

from app.course.lesson import Lesson
from app.course.views.screen import SCREEN_VIEWPOINT
from lessons.s6c_prediction.checks import CHECKS
from lessons.s6c_prediction.content import EQUATIONS, ID, PARAMS, STEPS
from lessons.s6c_prediction.loop import build, configure

LESSON = Lesson(
    id=ID,
    section="VI-C",
    title="Feature prediction: where to put the window",
    summary="A fast target in a small search window: predicted from the commanded motion "
    "(f + τ J u) or by alpha-beta and Kalman filters, and coasted through an occlusion.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=SCREEN_VIEWPOINT,  # in front of the camera image
)
