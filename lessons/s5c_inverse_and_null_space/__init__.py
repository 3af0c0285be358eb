"""Lesson 5c-inverse-and-null-space: inverting the image Jacobian (tutorial V-C, eqs 49-53).

The student picks 1 to 4 points (k = 2, 4, 6, 8 features against m = 6 degrees of freedom),
asks for an image velocity f_dot and sees the camera screw r_dot that (49) gives, with the
free vector b, the pseudo-inverse (50) or (52), the singular values and the condition number.
For one point the camera can move along a null-space vector (53) (an ideal device: the exact
SE(3) motion ``T_world_cam0 exp(s n)``) while the point's image stands still.

The camera here moves among static points, so J is the camera-motion Jacobian
(``-`` eq (47), see :mod:`app.core.features`); its null space is that of (47).

``model``: the numbers; ``content``: parameters, equations, steps; ``view``: what is shown and
the loop; ``checks``: the claims.
"""

from __future__ import annotations

from app.course.lesson import Lesson
from lessons.s5c_inverse_and_null_space.checks import CHECKS
from lessons.s5c_inverse_and_null_space.content import EQUATIONS, PARAMS, STEPS
from lessons.s5c_inverse_and_null_space.model import ID
from lessons.s5c_inverse_and_null_space.view import build, configure

LESSON = Lesson(
    id=ID,
    section="V-C",
    title="Inverting the image Jacobian: pseudo-inverses and the null space",
    summary="k = m, k > m, k < m by the number of points; the pseudo-inverses (50) and (52), "
    "the general solution (49) with a free vector b; moving the camera along the null space "
    "(53) of one point leaves its image still.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((-0.6, -1.4, 1.2), (0.5, 0.0, 0.6)),
)
