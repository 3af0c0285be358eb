"""Lesson 6b-ssd-tracking: area-based tracking (tutorial VI-B, eqs 61-64).

A window of a moving texture is followed by discrete SSD/SAD search over a set of
displacements (coarse to fine, most likely first, stopped at an acceptable score, refined to
sub-pixel), or by continuous SSD, the solve of (64) iterated (Gauss-Newton) for a translation
or an affine warp, down an image pyramid; under a changing light, with and without
normalisation (:mod:`app.tracking.ssd`). The images are rendered with exactly known motion, so
every frame's error against the truth is shown; or, with ``images = video``, they are the
video the server was started with (``vservo serve --video PATH``), which has no truth (the
checks and the guided steps stay on the rendered scene).

The package: :mod:`.content` (parameters, equations, steps), :mod:`.scene` (the texture, its
motion, the light, the tracker), :mod:`.video` (the tracker on the server's video),
:mod:`.view`, :mod:`.loop`, :mod:`.checks`.
"""

from __future__ import annotations

from app.course.lesson import Lesson
from app.course.views.screen import SCREEN_VIEWPOINT
from lessons.s6b_ssd_tracking.checks import CHECKS
from lessons.s6b_ssd_tracking.content import EQUATIONS, ID, PARAMS, STEPS
from lessons.s6b_ssd_tracking.loop import build, configure

LESSON = Lesson(
    id=ID,
    section="VI-B",
    title="Area-based tracking: SSD, discrete and continuous",
    summary="A window of texture followed by discrete SSD/SAD search and by continuous SSD "
    "(64) down an image pyramid, under a changing light, with and without normalisation.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=SCREEN_VIEWPOINT,  # in front of the camera image
)
