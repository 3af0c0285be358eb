"""Lesson 5e-stereo-line: two fixed cameras servo tool points to lines (tutorial V-E-2, 57-59).

The Panda holds a T-shaped tool: a rod with tip P1 and back P2, and a crossbar point P3. A
level stereo rig watches from the side. The task is written in the images only: the image of
P1 on the image line of S1 and S2 in both cameras, the triple products (57) stacked as (58),
with Jacobian (59) built from each camera's (47) and its screw transformation. Two tool points
on the line make a 4-DOF task; P3 on a second line M (through S3, S4) makes it rigid (6 DOF).
The law is ``u = -K J^+ e``, a screw about the (triangulated) tip in base axes, resolved by
the arm. The errors vanish exactly when the points are on their lines, whatever the cameras'
calibration; unless the line lies in a plane with both optical centres (the singular
configuration of V-F), where both cameras measure the same thing.

``scene``: the rig, the tool, the lines and the tasks; ``content``: parameters, equations,
steps; ``view``: what is shown and the loop (:mod:`app.sim.stereo_line_loop`); ``checks``.
Image-plane coordinates (u, v) are metres (focal ``lambda``); pixels only in the images.
"""

from __future__ import annotations

from app.course.lesson import Lesson
from lessons.s5e2_stereo_line.checks import CHECKS
from lessons.s5e2_stereo_line.content import EQUATIONS, PARAMS, STEPS
from lessons.s5e2_stereo_line.scene import ID
from lessons.s5e2_stereo_line.view import build, configure

LESSON = Lesson(
    id=ID,
    section="V-E-2",
    title="Stereo point to line",
    summary="Two fixed cameras put tool points on lines by triple products (57)-(59): the "
    "goal is exact whatever the calibration, 2, 4 or 6 DOF by stacking, and singular when the "
    "line is coplanar with both optical centres.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((1.45, 0.75, 1.25), (0.55, -0.3, 0.7)),
)
