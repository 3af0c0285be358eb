"""The eye-in-hand four-point IBVS run (tutorial V-D, eqs 54-55): lessons 5d and 5f build it
(and 4b's checks, to compare).

:data:`PARAMS` declares the run (lesson 5d shows exactly these; 4b and 5f borrow some);
:func:`build` places the square target at ``start`` in the camera frame, teaches the goal
image at ``goal`` and makes the :class:`~app.sim.servo_loop.ServoLoop` with the resolved-rate law
``u = K J+ e`` (55) on the Panda or the ideal device (:func:`make_device`); :func:`configure`
applies the live parameters, among them what the controller believes of the camera: the true
one with errors, or the one lesson 2e's calibrations recover (:mod:`app.calibration.workcell`).
:func:`ibvs_ee_path` is the hand's path in a trace of the run.
"""

from __future__ import annotations

import numpy as np

from app.calibration.workcell import DEFAULT_SETTING, calibrate, calibration_key
from app.control.ibvs import DEPTH_CHOICES, JACOBIAN_CHOICES, IbvsSettings, ResolvedRateIbvs
from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.core.errors import hand_eye_estimate
from app.course.lesson import Param, ParamError
from app.course.views.servo import ServoView
from app.robot.devices import IdealDevice, PandaArm, panda_home_T_world_ee
from app.sim.pipeline import LoopSettings
from app.sim.servo_loop import ServoLoop
from app.world.scene import EyeInHandScene, square_target

LESSON_ID = "5d-resolved-rate"  # the lesson that teaches this run: every trace's meta names it

PARAMS = (
    Param(
        "robot",
        "choice",
        "panda",
        "what moves the camera: the Panda arm, or an ideal "
        "Cartesian device that applies the screw exactly",
        choices=("panda", "ideal"),
        live=False,
    ),
    Param(
        "start",
        "pose",
        "0.15,-0.1,1.0,10,-10,50",
        "pose of the target in the camera frame "
        "at the start: x,y,z [m], rx,ry,rz [deg], R = Rx Ry Rz",
        live=False,
    ),
    Param(
        "goal",
        "pose",
        "0,0,0.75,0,0,0",
        "pose of the target in the camera frame at the goal: where the desired image is taught",
        live=False,
    ),
    Param("side", "float", 0.2, "side of the square target", "m", 0.05, 0.5, 0.01, live=False),
    Param("gain", "float", 0.5, "K in u = K J+ e", "1/s", 0.0, 10.0, 0.05),
    Param("period", "float", 0.04, "sample period T of the vision loop", "s", 0.005, 0.2, 0.005),
    Param(
        "jacobian",
        "choice",
        "current",
        "where J is evaluated: at the current features "
        "and depths, at the goal, or the mean of the two",
        choices=JACOBIAN_CHOICES,
    ),
    Param(
        "depth",
        "choice",
        "true",
        "the depths z in J: the true ones, those at the goal, or one fixed value",
        choices=DEPTH_CHOICES,
    ),
    Param("depth_value", "float", 1.0, "the depth used when depth = fixed", "m", 0.1, 5.0, 0.05),
    Param(
        "delay_frames",
        "int",
        0,
        "samples of latency between the image and the command that acts on it",
        "samples",
        0,
        10,
        1,
    ),
    Param(
        "noise_px",
        "float",
        0.0,
        "std of the Gaussian noise on each measured pixel coordinate",
        "px",
        0.0,
        5.0,
        0.1,
    ),
    Param(
        "focal_error",
        "float",
        0.0,
        "relative error of the focal length the controller believes",
        "fraction",
        -0.5,
        0.5,
        0.01,
    ),
    Param(
        "principal_point_error_px",
        "float",
        0.0,
        "error of the believed principal point, along both image axes",
        "px",
        -100.0,
        100.0,
        1.0,
    ),
    Param(
        "hand_eye_error_mm",
        "float",
        0.0,
        "translation error of the believed hand-eye pose",
        "mm",
        0.0,
        100.0,
        1.0,
    ),
    Param(
        "hand_eye_error_deg",
        "float",
        0.0,
        "rotation error of the believed hand-eye pose",
        "deg",
        0.0,
        30.0,
        0.5,
    ),
    Param(
        "estimated_camera",
        "choice",
        "error sliders",
        "what the controller believes of the camera: the true one with the error sliders "
        "above, or the intrinsics and hand-eye pose that lesson 2e's calibrations recover",
        choices=("error sliders", "calibrated (2e)"),
    ),
    Param(
        "calibration_noise_px",
        "float",
        0.25,
        "corner noise of those calibrations (estimated_camera = calibrated (2e))",
        "px",
        0.0,
        2.0,
        0.05,
    ),
    Param(
        "tolerance_px",
        "float",
        0.5,
        "the run has converged when ||f_d - f|| is below "
        "this (raised to 3 sigma of the noise floor)",
        "px",
        1e-6,
        20.0,
        0.1,
    ),
    Param("max_steps", "int", 1000, "samples before the run gives up", "samples", 1, 20000, 1),
    Param("seed", "int", 0, "seed of the pixel noise", "", 0, 2**31 - 1, 1, live=False),
)


def make_device(params):
    """What moves the camera (``params["robot"]``): the Panda, or the ideal device at its hand."""
    if params["robot"] == "panda":
        return PandaArm()
    return IdealDevice(panda_home_T_world_ee())  # where the Panda's hand starts


def build(params) -> ServoLoop:
    """The scene (target placed at ``start`` from the camera), the law, the loop."""
    camera = Camera(Intrinsics())
    start = geo.parse_pose(params["start"])
    goal = geo.parse_pose(params["goal"])
    points = square_target(params["side"])
    goal_view = camera.project(geo.transform_points(goal, points))
    if not goal_view.ok:
        raise ParamError("goal: the target is not fully in view of the camera at the goal pose")
    device = make_device(params)
    scene = EyeInHandScene(device, camera, device.T_world_cam() @ start, points, goal)
    controller = ResolvedRateIbvs(goal_view.px, goal_view.depth, camera.intrinsics)
    meta = {
        "lesson": LESSON_ID,
        "goal_T_cam_target": goal.tolist(),
        "start_T_cam_target": start.tolist(),
        "intrinsics_true": camera.intrinsics.as_dict(),
    }
    loop = ServoLoop(
        scene, controller, device.T_ee_cam, LoopSettings(), params["seed"], meta, ServoView()
    )
    configure(loop, params)
    return loop


def calibrated_camera(noise_px: float) -> tuple[Intrinsics, np.ndarray]:
    """The intrinsics and ``e_x_c`` that lesson 2e's calibrations recover (its default views
    and motions, corner noise ``noise_px`` [px]): deterministic, and cached (see
    :func:`app.calibration.workcell.calibrate`)."""
    setting = {**DEFAULT_SETTING, "noise_px": noise_px, "he_noise_px": noise_px}
    cal = calibrate(*calibration_key(setting))
    if not (cal.intrinsic.ok and cal.hand_eye.ok):
        raise ParamError("estimated_camera: the calibration of lesson 2e failed at this noise")
    return cal.intrinsic.intrinsics, cal.hand_eye.T_ee_cam


def configure(loop: ServoLoop, params) -> None:
    """Apply the live parameters to a loop (at its next tick)."""
    loop.controller.settings = IbvsSettings(
        gain=params["gain"],
        jacobian=params["jacobian"],
        depth=params["depth"],
        depth_value=params["depth_value"],
    )
    if params["estimated_camera"] == "calibrated (2e)":
        estimated, loop.T_ee_cam_estimated = calibrated_camera(params["calibration_noise_px"])
    else:
        estimated = loop.scene.camera.intrinsics.with_errors(
            params["focal_error"], params["principal_point_error_px"]
        )
        loop.T_ee_cam_estimated = hand_eye_estimate(
            loop.scene.device.T_ee_cam, params["hand_eye_error_mm"], params["hand_eye_error_deg"]
        )
    loop.controller.set_intrinsics(estimated)
    loop.settings.take(params)
    loop.recorder.meta.update(
        params=dict(params),
        seed=params["seed"],
        intrinsics_estimated=estimated.as_dict(),
        T_ee_cam_estimated=loop.T_ee_cam_estimated.tolist(),
    )


def ibvs_ee_path(trace, T_world_target: np.ndarray, T_ee_cam: np.ndarray) -> np.ndarray:
    """The end-effector's positions (N,3) [m] in a trace of this run (``trace.T_cam_target``,
    the target in the camera): ``x_t o (c_x_t)^-1 o c_x_e``."""
    T_world_cam = T_world_target @ np.array([geo.inverse(T) for T in trace.T_cam_target])
    return (T_world_cam @ geo.inverse(T_ee_cam))[:, :3, 3]
