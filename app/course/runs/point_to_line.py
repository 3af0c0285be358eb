"""Lesson 4a-point-to-line's run: tool points to the line through S1 and S2 (tutorial IV-A,
eqs 29-31).

The Panda holds a rod between its fingers: its tip P1 (10 cm beyond the fingertips) and its
back P2 (the fingertip point) are the tool points. A fixed camera measures S1, S2 (and, ECL,
the rod's points) exactly in its frame. One point: ``u = -k A(P)^+ E_pl`` (29). Two points:
the rotation (30) turns the rod parallel to the line while the translation (31) takes P1 to
it. What the task leaves free (sliding along the line, turning about it) can be added to the
command, and a push across the line shows a constrained direction. The run is a
:class:`~app.sim.station_loop.PointToLineLoop`; this module gives its scene and its
parameters.
"""

from __future__ import annotations

import numpy as np

from app.control.endpoint import Endpoint
from app.core.camera import Camera
from app.core.choice import Choice
from app.course.runs.station import (
    INTRINSICS,
    configure_station,
    fixed_camera,
    kinematic_error,
    station_settings,
    tool_point_ee,
)
from app.robot.devices import T_EE_CAM_DEFAULT
from app.robot.kinematic_error import ArmWithBelief
from app.sim.stages.station import LineTask
from app.sim.station_loop import PointToLineLoop, StationScene

__all__ = ["LINE_DIRECTION", "Points", "point_to_line_loop"]


class Points(Choice):
    """How many of the rod's points go to the line."""

    ONE = "one", "one point (29)"  # the rod's tip
    TWO = "two", "two points (30)-(31)"  # the whole rod


ROD_M = 0.10  # [m] the rod sticks out this far beyond the fingertips
# The line: direction D (28 deg from the rod at the start), S2 just ahead of where the rod's
# tip meets it, S1 = S2 - L D further out; L = |S2 - S1| = 0.4 m enters E_pl squared.
LINE_DIRECTION = np.array([-1.0, -0.45, 0.3]) / np.linalg.norm([-1.0, -0.45, 0.3])
LINE_LENGTH_M = 0.4
S2_WORLD = np.array([0.55, 0.07, 0.72]) - 0.04 * LINE_DIRECTION
S1_WORLD = S2_WORLD - LINE_LENGTH_M * LINE_DIRECTION
FIXED_EYE = (0.95, -0.85, 1.15)  # [m] the fixed camera ...
FIXED_LOOKS_AT = (0.65, 0.1, 0.7)  # ... watching the line and the rod


def point_to_line_loop(params, draw) -> PointToLineLoop:
    """The run of the parameter values ``params``, drawn by ``draw(loop) -> View``."""
    arm = ArmWithBelief(kinematic_error(params), T_ee_cam=T_EE_CAM_DEFAULT)
    back = tool_point_ee(arm.true)  # the fingertip point, on the hand's z axis
    scene = StationScene(
        arm,
        fixed_camera(FIXED_EYE, FIXED_LOOKS_AT),
        Camera(INTRINSICS),
        np.array([S1_WORLD, S2_WORLD]),
        np.array([back + [0.0, 0.0, ROD_M], back]),  # P1 (tip), P2 (back)
        S_names=("S1", "S2"),
        P_names=("the rod's tip P1", "the rod's back P2"),
    )
    loop = PointToLineLoop(
        scene,
        Endpoint(params["endpoint"]),
        params["points"] == Points.TWO,
        LineTask(),
        station_settings(),
        LINE_DIRECTION,
        LINE_LENGTH_M,
        meta={"params": dict(params)},
        draw=draw,
    )
    configure_station(loop, params)
    return loop
