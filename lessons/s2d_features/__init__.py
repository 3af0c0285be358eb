"""Lesson 2d-features: image feature parameters and the map F: T -> F (tutorial II-D, eq 19).

A fixed camera looks at a plate that carries a polygon, two dots P1 and P2, a circle and a
bar. Pose sliders move the plate in the camera frame; every feature parameter the tutorial
lists is computed twice, from geometry (the exact projection F(pose)) and by OpenCV from the
rendered image, and the two are compared against a tolerance derived from the rendering's
anti-aliasing (app.imaging.render_features.edge_bound_px) and the measuring methods' own biases
(app.core.feature_params.method_biases); :mod:`app.imaging.feature_shot` takes one image.

The package: :mod:`.content` (parameters, equations, steps), :mod:`.scene` (the pose and the
image of it), :mod:`.view` (what is shown), :mod:`.loop`, :mod:`.checks`.
"""

from __future__ import annotations

from app.course.lesson import Lesson
from lessons.s2d_features.checks import CHECKS
from lessons.s2d_features.content import EQUATIONS, ID, PARAMS, STEPS
from lessons.s2d_features.loop import build, configure

LESSON = Lesson(
    id=ID,
    section="II-D",
    title="Image features and the feature map F",
    summary="Feature parameters of a moving target (points, distance, angle, area, moments, "
    "ellipse, line), computed from geometry and measured with OpenCV, side by side.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((-0.25, -0.8, 0.9), (0.35, 0.0, 0.5)),  # beside and above the camera
)
