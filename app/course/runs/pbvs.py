"""The pose-based run on the estimated target pose (tutorial IV-B, eqs 32-34; IV-C): lessons
4b and 5f build it.

:data:`PARAMS` declares the run (lesson 4b shows exactly these; several are lesson 5d's
run's, :mod:`app.course.runs.ibvs`). :func:`build` places the target from the home hand camera,
checks that the camera sees it (and, ECL, the hand's marker) at the stationing pose, and
makes the :class:`~app.sim.pose_loop.PoseServoLoop` of one of three setups: a camera on the hand
(EOL), a standing camera that does not look at the hand (EOL), the same standing camera
watching a marker on the hand (ECL); drawn by :class:`~app.course.views.pose.PoseView`.
:func:`configure` applies the live parameters, among them what the estimate believes.
"""

from __future__ import annotations

import numpy as np

from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.core.choice import Choice
from app.core.errors import hand_eye_estimate
from app.course.lesson import Param, ParamError, borrow_param
from app.course.runs import ibvs as ibvs_run
from app.course.runs.tracked_image import IMAGE_PARAMS, configure_image, track_in_image
from app.course.views.pose import PoseView
from app.estimation.square_pose import PnpMethod
from app.robot.devices import Robot
from app.sim.pipeline import LoopSettings
from app.sim.pose_loop import ECL, PoseScene, PoseServoLoop, PoseSettings, Setup

LESSON_ID = "4b-pose-based"  # the lesson that teaches this run: every trace's meta names it


# Starts: the pose of the target in the hand camera with the arm at home (as in 5d).
class Start(Choice):
    """Where the target is at the start."""

    IMAGE_PATH_CURVES = "image path curves"  # lesson 5d's default start
    FEATURE_LEAVES = "a feature leaves the image"
    CUSTOM = "custom"  # custom_start


STARTS = {
    Start.IMAGE_PATH_CURVES: "0.15,-0.1,1.0,10,-10,50",
    Start.FEATURE_LEAVES: "0,0,1.2,30,0,150",
}
# e* 0.77 m in front of the target, turned so that the hand camera sees it as 5d's goal image
# (0,0,0.75,0,0,0): t_x_e* = (e_x_c o c*_x_t)^-1.
STATIONING = "0,0.06,-0.77,0,0,-90"
# The standing camera: behind, left of and above the arm, looking at the work.
FIXED_EYE = (-0.6, -0.4, 1.1)  # [m]
# A square marker on the hand, 10 cm along the hand's y (toward the standing camera), facing
# along the hand's z like the target at e*.
T_EE_MARKER = geo.make_pose(None, [0.0, 0.10, 0.0])
MARKER_SIDE_M = 0.08
CAL = "calibration errors (what the estimate uses)"


def _as_in_5d(name: str, **changes) -> Param:
    """Lesson 5d's run's parameter of that name (same range, unit and meaning), with ``changes``."""
    return borrow_param(ibvs_run.PARAMS, name, **changes)


PARAMS = (
    Param.choice(
        "setup",
        Setup.EYE_IN_HAND_EOL,
        help="eye-in-hand EOL: the camera on the hand, its mount e_x_c believed; fixed EOL: a "
        "standing camera, its pose 0_x_c believed and the hand from the kinematics; fixed "
        "ECL: the standing camera also sees a marker on the hand",
        live=False,
    ),
    Param.choice(
        "robot",
        Robot.PANDA,
        help="what moves the hand: the Panda arm, or an ideal Cartesian device",
        live=False,
    ),
    Param.choice(
        "start",
        Start.IMAGE_PATH_CURVES,
        help="where the target is at the start, seen from the hand camera at home: "
        + "; ".join(f"{k} = {v}" for k, v in STARTS.items())
        + "; custom = custom_start",
        live=False,
    ),
    Param.pose(
        "custom_start",
        STARTS[Start.IMAGE_PATH_CURVES],
        help="start = custom: the target in the home camera frame, x,y,z [m], rx,ry,rz [deg], "
        "R = Rx Ry Rz",
        live=False,
    ),
    Param.pose(
        "stationing",
        STATIONING,
        help="the stationing pose t_x_e*: where the end-effector should be in the target's frame",
        live=False,
    ),
    _as_in_5d("side"),
    Param.float("k1", 1.0, low=0.0, high=10.0, step=0.05, unit="1/s",
                help="rotation gain of (33)"),
    Param.float("k2", 1.0, low=0.0, high=10.0, step=0.05, unit="1/s",
                help="translation gain of (34)"),
    Param.choice(
        "pnp",
        PnpMethod.ITERATIVE,
        help="how the pose is estimated from the 4 dots: ITERATIVE (Levenberg-Marquardt from "
        "the previous estimate) or IPPE_SQUARE (the closed form for a square, afresh each "
        "sample)",
    ),
    *(_as_in_5d(name) for name in ("period", "delay_frames", "noise_px")),
    _as_in_5d("focal_error", help="relative error of the focal length the estimate uses",
              group=CAL),
    _as_in_5d("principal_point_error_px", group=CAL),
    _as_in_5d("hand_eye_error_mm", help="translation error of the believed camera mount: e_x_c "
              "on the hand, or the standing camera's pose 0_x_c", group=CAL),
    _as_in_5d("hand_eye_error_deg", help="rotation error of the believed camera mount (about "
              "the same axis as the translation)", group=CAL),
    Param.float("tolerance_mm", 0.5, low=1e-6, high=50.0, step=0.1, unit="mm",
                help="converged when the estimated position error is below this ..."),
    Param.float("tolerance_deg", 0.05, low=1e-6, high=10.0, step=0.01, unit="deg",
                help="... and the estimated rotation error below this"),
    _as_in_5d("max_steps", default=1500),
    _as_in_5d("seed"),
    *IMAGE_PARAMS,
)  # fmt: skip


def start_pose(params) -> np.ndarray:
    """The target in the home hand-camera frame at the start."""
    custom = params["start"] == Start.CUSTOM
    text = params["custom_start"] if custom else STARTS[Start(params["start"])]
    return geo.parse_pose(text)


def make_scene(params) -> PoseScene:
    """The true world: the target placed from the home camera, the camera(s), the marker."""
    device = ibvs_run.make_device(params)
    camera = Camera(Intrinsics())
    T_world_target = device.T_world_cam() @ start_pose(params)
    star = geo.parse_pose(params["stationing"])
    if params["setup"] == Setup.EYE_IN_HAND_EOL:
        return PoseScene(device, camera, T_world_target, params["side"], star)
    T_world_ee_star = T_world_target @ star
    centre = np.mean([T_world_target[:3, 3], device.T_world_ee()[:3, 3],
                      T_world_ee_star[:3, 3]], axis=0)  # fmt: skip
    T_world_cam = geo.look_at(FIXED_EYE, centre)
    return PoseScene(device, camera, T_world_target, params["side"], star, T_world_cam,
                     T_EE_MARKER, MARKER_SIDE_M)  # fmt: skip


def build(params) -> PoseServoLoop:
    """The scene, the PBVS loop and its view; refuses a goal the camera cannot see."""
    scene = make_scene(params)
    at_goal = scene.observe(scene.T_world_ee_star())
    if not at_goal.target.ok:
        raise ParamError(
            "stationing: at this pose the camera does not see the whole target (the run "
            "could not converge); try " + STATIONING
        )
    if params["setup"] == ECL and not at_goal.marker.ok:
        raise ParamError("stationing: the standing camera does not see the hand's marker there")
    meta = {
        "lesson": LESSON_ID,
        "setup": params["setup"],
        "T_target_ee_star": scene.T_target_ee_star.tolist(),
        "T_world_target": scene.T_world_target.tolist(),
        "intrinsics_true": scene.camera.intrinsics.as_dict(),
    }
    view = PoseView(scene)
    loop = PoseServoLoop(scene, params["setup"], LoopSettings(), PoseSettings(),
                         params["seed"], meta, view)  # fmt: skip
    track_in_image(
        loop, lambda seen: view.picture(seen.T_cam_target, seen.extra.get("T_cam_marker")), params
    )
    configure(loop, params)
    return loop


def configure(loop: PoseServoLoop, params) -> None:
    """Apply the live parameters (at the next tick)."""
    p = loop.pose
    p.k1, p.k2, p.pnp = params["k1"], params["k2"], params["pnp"]
    p.intrinsics = loop.scene.camera.intrinsics.with_errors(
        params["focal_error"], params["principal_point_error_px"]
    )
    p.T_mount = hand_eye_estimate(
        loop.scene.T_mount(), params["hand_eye_error_mm"], params["hand_eye_error_deg"]
    )
    p.tolerance_mm, p.tolerance_deg = params["tolerance_mm"], params["tolerance_deg"]
    loop.settings.take(params)
    configure_image(loop, params)
    loop.recorder.meta.update(
        params=dict(params),
        seed=params["seed"],
        intrinsics_estimated=p.intrinsics.as_dict(),
        T_mount_estimated=p.T_mount.tolist(),
    )
