"""Lesson 5a-image-jacobian: the image Jacobian of a point, seen (V-A, V-B, eqs 37-48).

One point P = (x, y, z) in the camera frame (x right, y down, z forward) and its 2x6 Jacobian
(47), live as numbers; each column drawn as the image-plane velocity field that a unit motion
along that degree of freedom causes over the whole image (a plane of points at the point's
depth z); ``n_points`` points stacked into the (2n x 6) Jacobian (48), its size and rank.
The sign convention (app/core/features.py): (47) is a point moving with screw (T, Omega) before a
fixed camera; a camera moving with screw v among static points sees them move with -v.

``model``: the numbers; ``content``: parameters, equations, steps; ``view``: what is shown and
the loop; ``checks``: the claims.
"""

from __future__ import annotations

from app.course.lesson import Lesson
from lessons.s5a_image_jacobian.checks import CHECKS
from lessons.s5a_image_jacobian.content import EQUATIONS, PARAMS, STEPS
from lessons.s5a_image_jacobian.model import ID
from lessons.s5a_image_jacobian.view import build, configure

LESSON = Lesson(
    id=ID,
    section="V-A, V-B",
    title="The image Jacobian of a point",
    summary="The 2 x 6 Jacobian (47) of one image point, live, each column drawn as an image "
    "velocity field; the sign for a moving camera; stacking k/2 points (48); the depth it needs.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((-1.2, -1.2, 1.3), (0.8, 0.0, 0.5)),
)
