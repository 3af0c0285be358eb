"""What the two lessons of tutorial IV-A share: the Panda's tool point, the cameras, the
calibration-error parameters and how they configure a run.

The run itself is a :class:`~app.sim.station_loop.StationLoop` (the pipeline composed of the
stages of :mod:`app.sim.stages.station`): a camera, fixed in the workspace or on the hand,
measures points exactly in its own frame; what the controller gets wrong is what it
*believes*: the camera's pose (in the world, or on the hand) and the robot's kinematics (a
Panda model with longer links and a joint offset, :mod:`app.robot.kinematic_error`). This
module maps the lessons' parameters onto it, sampled at :data:`PERIOD_S`.
"""

from __future__ import annotations

import numpy as np

from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.course.lesson import Param
from app.robot.devices import PandaArm
from app.robot.kinematic_error import KinematicError
from app.sim.pipeline import LoopSettings
from app.sim.station_loop import StationLoop
from app.world.configurations import FixedCamera

PERIOD_S = 0.04  # [s] the vision loop's sample period T (a 25 Hz camera)
MAX_SAMPLES = 10_000_000  # never reached: the run ends at max_time_s
TOOL_FRAME = "panda_hand_tcp"  # P: between the fingertips, 0.1034 m along the hand's z
INTRINSICS = Intrinsics()  # both cameras: 8 mm lens, 10 um pixels, 640 x 480
# The believed model's errors: the upper arm and the forearm stretched, joint 2's zero off.
LINK_JOINTS = (3, 5)  # pinocchio joints placed by the upper arm (0.316 m), forearm (0.384 m)
OFFSET_JOINT = 2  # the shoulder

ERROR_GROUP = "calibration errors (what the controller believes)"


def calibration_params(camera_help: str) -> tuple[Param, ...]:
    """The camera-pose and robot-kinematics error sliders (both lessons of IV-A)."""
    return (
        Param.float(
            "camera_error_mm", 0.0, low=0.0, high=50.0, step=1.0, unit="mm", group=ERROR_GROUP,
            help=camera_help + ": translation error",
        ),
        Param.float(
            "camera_error_deg", 0.0, low=0.0, high=5.0, step=0.1, unit="deg", group=ERROR_GROUP,
            help=camera_help + ": rotation error (about the same axis)",
        ),
        Param.float(
            "link_error_mm", 0.0, low=-30.0, high=30.0, step=1.0, unit="mm", group=ERROR_GROUP,
            help="robot kinematics: the believed upper arm and forearm are each this much "
            "longer than the true ones",
        ),
        Param.float(
            "joint_offset_deg", 0.0, low=-3.0, high=3.0, step=0.1, unit="deg", group=ERROR_GROUP,
            help="robot kinematics: the believed zero of joint 2 (the shoulder) is off by this "
            "much",
        ),
    )  # fmt: skip


def kinematic_error(params) -> KinematicError:
    """The believed model's error of the sliders ``link_error_mm``, ``joint_offset_deg``."""
    return KinematicError(
        link_mm={j: params["link_error_mm"] for j in LINK_JOINTS},
        offset_deg={OFFSET_JOINT: params["joint_offset_deg"]},
    )


def tool_point_ee(arm: PandaArm, frame: str = TOOL_FRAME) -> np.ndarray:
    """``^eP`` [m]: a frame of the Panda's model, in the hand's coordinates."""
    return arm.point_in_hand(frame)


def fixed_camera(eye, looks_at) -> FixedCamera:
    return FixedCamera(geo.look_at(eye, looks_at), INTRINSICS)


def station_settings() -> LoopSettings:
    """The loop's settings: sampled at :data:`PERIOD_S`, no delay (the time limit ends it)."""
    return LoopSettings(period=PERIOD_S, max_steps=MAX_SAMPLES)


def configure_station(loop: StationLoop, params) -> None:
    """Apply the live parameters: the task's gains, tolerance, time limit (and added
    motions), the believed kinematics and the believed camera pose."""
    loop.meta["params"] = dict(params)
    loop.task.take(params)
    loop.believe(kinematic_error(params), params["camera_error_mm"], params["camera_error_deg"])
