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
from app.control.gain_schedule import VISP_TUTORIAL_GAIN, GainSchedule
from app.control.ibvs import DepthIn, IbvsSettings, JacobianAt, ResolvedRateIbvs
from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.core.choice import Choice
from app.core.errors import hand_eye_estimate
from app.course.lesson import Param, ParamError
from app.course.runs.tracked_image import (
    IMAGE_PARAMS,
    configure_image,
    target_picture,
    track_in_image,
)
from app.course.views.servo import ServoView
from app.imaging.render import TargetRenderer
from app.robot.devices import IdealDevice, PandaArm, Robot, panda_home_T_world_ee
from app.sim.pipeline import LoopSettings
from app.sim.servo_loop import ServoLoop
from app.world.scene import EyeInHandScene, square_target

LESSON_ID = "5d-resolved-rate"  # the lesson that teaches this run: every trace's meta names it


class EstimatedCamera(Choice):
    """What the controller believes of the camera."""

    ERROR_SLIDERS = "error sliders"  # the true camera with the error sliders' errors
    CALIBRATED = "calibrated", "calibrated (2e)"  # what lesson 2e's calibrations recover


PARAMS = (
    Param.choice(
        "robot",
        Robot.PANDA,
        help="what moves the camera: the Panda arm, or an ideal Cartesian device that applies "
        "the screw exactly",
        live=False,
    ),
    Param.pose(
        "start",
        "0.15,-0.1,1.0,10,-10,50",
        help="pose of the target in the camera frame at the start: x,y,z [m], rx,ry,rz [deg], "
        "R = Rx Ry Rz",
        live=False,
    ),
    Param.pose(
        "goal",
        "0,0,0.75,0,0,0",
        help="pose of the target in the camera frame at the goal: where the desired image is "
        "taught",
        live=False,
    ),
    Param.float("side", 0.2, low=0.05, high=0.5, step=0.01, unit="m",
                help="side of the square target", live=False),
    Param.float("gain", 0.5, low=0.0, high=10.0, step=0.05, unit="1/s",
                help="K in u = K J+ e (gain_schedule = constant)"),
    Param.choice(
        "gain_schedule",
        GainSchedule.CONSTANT,
        help="K constant (gain), or ViSP's adaptive gain lambda(x) = (l0 - linf) "
        "exp(-(l0' / (l0 - linf)) x) + linf of x = ||J+ e||_inf (vpAdaptiveGain)",
    ),
    Param.float("gain_at_zero", VISP_TUTORIAL_GAIN[0], low=0.0, high=10.0, step=0.05,
                unit="1/s", help="adaptive gain: l0 = lambda(0), the gain near the goal"),
    Param.float("gain_at_infinity", VISP_TUTORIAL_GAIN[1], low=0.0, high=10.0, step=0.05,
                unit="1/s", help="adaptive gain: linf, the gain for a large ||J+ e||_inf"),
    Param.float("gain_slope_at_zero", VISP_TUTORIAL_GAIN[2], low=0.0, high=100.0, step=0.5,
                unit="1/(s m)", help="adaptive gain: l0', minus the slope of lambda at 0 "
                "(per m or rad of ||J+ e||_inf)"),
    Param.float("continuous_start_mu", 0.0, low=0.0, high=20.0, step=0.5, unit="1/s",
                help="ViSP's continuous start: u = K J+ e - K x(0) exp(-mu t), x(0) the first "
                "J+ e, so the command starts from zero (0 = off)"),
    Param.float("period", 0.04, low=0.005, high=0.2, step=0.005, unit="s",
                help="sample period T of the vision loop"),
    Param.choice(
        "jacobian",
        JacobianAt.CURRENT,
        help="where J is evaluated: at the current features and depths, at the goal, or the "
        "mean of the two",
    ),
    Param.choice(
        "depth",
        DepthIn.TRUE,
        help="the depths z in J: the true ones, those at the goal, or one fixed value",
    ),
    Param.float("depth_value", 1.0, low=0.1, high=5.0, step=0.05, unit="m",
                help="the depth used when depth = fixed"),
    Param.int("delay_frames", 0, low=0, high=10, unit="samples",
              help="samples of latency between the image and the command that acts on it"),
    Param.float("noise_px", 0.0, low=0.0, high=5.0, step=0.1, unit="px",
                help="std of the Gaussian noise on each measured pixel coordinate"),
    Param.float("focal_error", 0.0, low=-0.5, high=0.5, step=0.01, unit="fraction",
                help="relative error of the focal length the controller believes"),
    Param.float("principal_point_error_px", 0.0, low=-100.0, high=100.0, step=1.0, unit="px",
                help="error of the believed principal point, along both image axes"),
    Param.float("hand_eye_error_mm", 0.0, low=0.0, high=100.0, step=1.0, unit="mm",
                help="translation error of the believed hand-eye pose"),
    Param.float("hand_eye_error_deg", 0.0, low=0.0, high=30.0, step=0.5, unit="deg",
                help="rotation error of the believed hand-eye pose"),
    Param.choice(
        "estimated_camera",
        EstimatedCamera.ERROR_SLIDERS,
        help="what the controller believes of the camera: the true one with the error sliders "
        "above, or the intrinsics and hand-eye pose that lesson 2e's calibrations recover",
    ),
    Param.float("calibration_noise_px", 0.25, low=0.0, high=2.0, step=0.05, unit="px",
                help="corner noise of those calibrations (estimated_camera = calibrated)"),
    Param.float("tolerance_px", 0.5, low=1e-6, high=20.0, step=0.1, unit="px",
                help="the run has converged when ||f_d - f|| is below this (raised to 3 sigma "
                "of the noise floor)"),
    Param.int("max_steps", 1000, low=1, high=20000, unit="samples",
              help="samples before the run gives up"),
    Param.int("seed", 0, low=0, high=2**31 - 1, help="seed of the pixel noise", live=False),
    *IMAGE_PARAMS,
)  # fmt: skip


def make_device(params):
    """What moves the camera (``params["robot"]``): the Panda, or the ideal device at its hand."""
    if params["robot"] == Robot.PANDA:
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
    track_in_image(loop, target_picture(TargetRenderer(camera.intrinsics, points)), params)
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
        gain_schedule=params["gain_schedule"],
        gain_at_zero=params["gain_at_zero"],
        gain_at_infinity=params["gain_at_infinity"],
        gain_slope_at_zero=params["gain_slope_at_zero"],
        continuous_start_mu=params["continuous_start_mu"],
        period=params["period"],
    )
    if params["estimated_camera"] == EstimatedCamera.CALIBRATED:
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
    configure_image(loop, params)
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
