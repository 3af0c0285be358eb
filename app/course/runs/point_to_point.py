"""Lesson 4a-point-to-point's run: a tool point P to a stationing point S (tutorial IV-A,
eqs 20-28).

The Panda's fingertip P (the TCP) is driven to S. A fixed camera (eqs 21, 24) or a camera on
the hand (eqs 23, 25) measures points exactly in its own frame (the reconstruction of IV-C
is not the topic); what the controller gets wrong is what it *believes*: the camera's pose
(in the world, or on the hand) and the robot's kinematics. The command is a translation of
P (3-DOF, the hand keeps its orientation) or the minimum-norm screw ``A(P)^+ u3`` (eqs 27,
28). The run is a :class:`~app.sim.station_loop.PointToPointLoop`; this module gives its
scene and its parameters.
"""

from __future__ import annotations

import numpy as np

from app.control.endpoint import Endpoint
from app.core import geometry as geo
from app.core.camera import Camera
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
from app.sim.stages.station import CameraMount, Screw, StationTask
from app.sim.station_loop import PointToPointLoop, StationScene

__all__ = ["CameraMount", "Screw", "point_to_point_loop"]

S_WORLD = np.array([0.55, 0.04, 0.755])  # [m] 13 cm ahead of the fingertip's start, a bit aside
FIXED_EYE = (0.75, -0.55, 1.0)  # [m] the fixed camera, about 0.7 m from the work ...
FIXED_LOOKS_AT = (0.49, 0.02, 0.77)  # ... looking between the fingertip and S
# The hand camera of app/robot/devices.py tilted 25 deg toward the fingers: it sees the fingertip
# (at about (320, 392) px) and the space ahead of it.
T_EE_CAM_4A = T_EE_CAM_DEFAULT @ geo.make_pose(geo.rotation_xyz(np.radians(-25.0), 0.0, 0.0))


def point_to_point_loop(params, draw) -> PointToPointLoop:
    """The run of the parameter values ``params``, drawn by ``draw(loop) -> View``."""
    fixed = fixed_camera(FIXED_EYE, FIXED_LOOKS_AT)
    arm = ArmWithBelief(kinematic_error(params), T_ee_cam=T_EE_CAM_4A)
    scene = StationScene(
        arm,
        fixed,
        Camera(INTRINSICS),
        S_WORLD[None],
        tool_point_ee(arm.true)[None],
        S_names=("the stationing point S",),
        P_names=("the tool point P",),
    )
    loop = PointToPointLoop(
        scene,
        CameraMount(params["camera"]),
        Endpoint(params["endpoint"]),
        Screw(params["screw"]),
        StationTask(),
        station_settings(),
        meta={"params": dict(params)},
        draw=draw,
    )
    configure_station(loop, params)
    return loop
