"""Lesson 2e-configurations: where the cameras are, and calibrating them (tutorial II-E).

The Panda carries a camera on its hand (eye-in-hand); a fixed camera stands in the workcell;
an agile camera on a pan/tilt head keeps the hand in view. A chessboard lies on the table.
The arm sways (every camera's image is shown, and how far the board moves in it), or it tours
the postures of a calibration: the hand camera's intrinsics are recovered from its views of the
board (``cv2.calibrateCamera``), its mount ``e_x_c`` from the arm's motions
(``cv2.calibrateHandEye``). Noise: Gaussian, added to every corner found in the (clean)
rendered images. A calibration is recomputed when its parameters change (at the next tick);
the measurements and the calibrations are :mod:`app.calibration.workcell`'s.

The package: :mod:`.content` (parameters, equations, steps), :mod:`.choices` (the parameters'
enums), :mod:`.motion` (the arm, and what the run recorded), :mod:`.view` (what is shown),
:mod:`.loop`, :mod:`.checks`.
"""

from __future__ import annotations

from app.course.lesson import Lesson
from lessons.s2e_configurations.checks import CHECKS
from lessons.s2e_configurations.content import EQUATIONS, ID, PARAMS, STEPS
from lessons.s2e_configurations.loop import build, configure

LESSON = Lesson(
    id=ID,
    section="II-E",
    title="Camera configurations and calibration",
    summary="Eye-in-hand, fixed and agile cameras around a Panda; the hand camera's "
    "intrinsics from views of a chessboard, and its mount e_x_c from the arm's motions.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((0.5, -2.4, 1.5), (0.95, -0.35, 0.45)),  # the arm, the board, all 3 cameras
)
