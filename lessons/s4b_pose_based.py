"""Lesson 4b-pose-based: position-based servoing on the estimated target pose (tutorial IV-B,
eqs 32-34; the single-camera pose estimate of IV-C).

Each sample the target's four dots give its pose ``c_x_t`` (``cv2.solvePnP`` on the noisy
pixels, with the camera the controller believes); the error ``e_x_e*`` (32) against the
stationing pose ``t_x_e*`` is turned into a screw by the angle-axis laws (33)-(34). Three
setups: a camera on the hand (EOL), a standing camera that does not look at the hand (EOL),
and the same standing camera watching a marker on the hand (ECL).
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from app import geometry as geo
from app.calibration import hand_eye_estimate, pose_error
from app.camera import Camera, Intrinsics
from app.configurations import look_at
from app.control import pbvs_pose
from app.lesson import Check, CheckResult, Equation, Lesson, Param, ParamError, Step
from app.loop import LoopSettings
from app.pose_loop import (
    ECL,
    PNP_METHODS,
    SETUPS,
    PoseScene,
    PoseServoLoop,
    PoseSettings,
    chord_deviation,
)
from app.render import BACKGROUND, Overlay, TargetRenderer
from app.robot import IdealDevice, PandaArm, panda_home_T_world_ee
from app.view import CameraView, Frame, ImagePanel, Plot, PointSet, Polyline, TexturedPlane, View
from lessons.s5d_resolved_rate import LESSON as IBVS

ID = "4b-pose-based"

# Starts: the pose of the target in the hand camera with the arm at home (as in 5d).
STARTS = {
    "image path curves": "0.15,-0.1,1.0,10,-10,50",  # lesson 5d's default start
    "a feature leaves the image": "0,0,1.2,30,0,150",
}
START_CHOICES = (*STARTS, "custom")
# e* 0.77 m in front of the target, turned so that the hand camera sees it as 5d's goal image
# (0,0,0.75,0,0,0): t_x_e* = (e_x_c o c*_x_t)^-1.
STATIONING = "0,0.06,-0.77,0,0,-90"
# The standing camera: behind, left of and above the arm, looking at the work.
FIXED_EYE = (-0.6, -0.4, 1.1)  # [m]
# A square marker on the hand, 10 cm along the hand's y (toward the standing camera), facing
# along the hand's z like the target at e*.
T_EE_MARKER = geo.make_pose(None, [0.0, 0.10, 0.0])
MARKER_SIDE_M = 0.08
TRAIL_SAMPLES = 200
EE_COLOR = (255, 140, 40)
GOAL_COLOR = (60, 190, 60)
GHOST_COLOR = (150, 90, 220)  # what the controller believes
CAPTION = "the camera image: features (dots), where they are at e* (rings), their trails"

CAL = "calibration errors (what the estimate uses)"


def _as_in_5d(name: str, **changes) -> Param:
    """Lesson 5d's parameter of that name (same range, unit and meaning), with ``changes``."""
    return dataclasses.replace(IBVS.param(name), **changes)


PARAMS = (
    Param(
        "setup",
        "choice",
        SETUPS[0],
        "eye-in-hand EOL: the camera on the hand, its mount e_x_c believed; fixed EOL: a "
        "standing camera, its pose 0_x_c believed and the hand from the kinematics; fixed "
        "ECL: the standing camera also sees a marker on the hand",
        choices=SETUPS,
        live=False,
    ),
    Param(
        "robot",
        "choice",
        "panda",
        "what moves the hand: the Panda arm, or an ideal Cartesian device",
        choices=("panda", "ideal"),
        live=False,
    ),
    Param(
        "start",
        "choice",
        START_CHOICES[0],
        "where the target is at the start, seen from the hand camera at home: "
        + "; ".join(f"{k} = {v}" for k, v in STARTS.items())
        + "; custom = custom_start",
        choices=START_CHOICES,
        live=False,
    ),
    Param(
        "custom_start",
        "pose",
        STARTS["image path curves"],
        "start = custom: the target in the home camera frame, x,y,z [m], rx,ry,rz [deg], "
        "R = Rx Ry Rz",
        live=False,
    ),
    Param(
        "stationing",
        "pose",
        STATIONING,
        "the stationing pose t_x_e*: where the end-effector should be in the target's frame",
        live=False,
    ),
    _as_in_5d("side"),
    Param("k1", "float", 1.0, "rotation gain of (33)", "1/s", 0.0, 10.0, 0.05),
    Param("k2", "float", 1.0, "translation gain of (34)", "1/s", 0.0, 10.0, 0.05),
    Param(
        "pnp",
        "choice",
        "ITERATIVE",
        "how the pose is estimated from the 4 dots: ITERATIVE (Levenberg-Marquardt from the "
        "previous estimate) or IPPE_SQUARE (the closed form for a square, afresh each sample)",
        choices=PNP_METHODS,
    ),
    *(_as_in_5d(name) for name in ("period", "delay_frames", "noise_px")),
    _as_in_5d("focal_error", help="relative error of the focal length the estimate uses",
              group=CAL),
    _as_in_5d("principal_point_error_px", group=CAL),
    _as_in_5d("hand_eye_error_mm", help="translation error of the believed camera mount: e_x_c "
              "on the hand, or the standing camera's pose 0_x_c", group=CAL),
    _as_in_5d("hand_eye_error_deg", help="rotation error of the believed camera mount (about "
              "the same axis as the translation)", group=CAL),
    Param(
        "tolerance_mm",
        "float",
        0.5,
        "converged when the estimated position error is below this ...",
        "mm",
        1e-6,
        50.0,
        0.1,
    ),  # fmt: skip
    Param(
        "tolerance_deg",
        "float",
        0.05,
        "... and the estimated rotation error below this",
        "deg",
        1e-6,
        10.0,
        0.01,
    ),  # fmt: skip
    _as_in_5d("max_steps", default=1500),
    _as_in_5d("seed"),
)  # fmt: skip

EQUATIONS = (
    Equation(
        "32",
        r"E_{rp} = {}^{e}x_{e^*} = {}^{e}x_0 \circ x_t \circ {}^{t}x_{e^*}, \qquad "
        r"\hat x_t = \hat x_c \circ {}^{c}\hat x_t",
        "the pose error: where the stationing pose e* is, seen from the end-effector "
        "(identity at the goal); fixed camera, EOL",
    ),
    Equation(
        "32, hand",
        r"{}^{e}\hat x_{e^*} = {}^{e}\hat x_c \circ {}^{c}\hat x_t \circ {}^{t}x_{e^*}",
        "camera on the hand: the kinematics drop out, the believed mount stays (as in 23)",
    ),
    Equation(
        "32, ECL",
        r"{}^{e}\hat x_{e^*} = ({}^{c}\hat x_e)^{-1} \circ {}^{c}\hat x_t \circ {}^{t}x_{e^*}",
        "the end-effector observed too: the kinematics and the camera's pose drop out",
    ),
    Equation(
        "33",
        r"\Omega = k_1\,\theta\,R_e\,k, \qquad {}^{e}\Omega = k_1\,\theta\,k",
        "theta k: the angle-axis of the rotation of e* in e (in base / in e coordinates)",
    ),
    Equation(
        "34",
        r"T = k_2\,R_e\,t - \Omega \times t_e, \qquad {}^{e}T = k_2\,t",
        "t: e*'s origin in e; the origin of e moves straight at it. The tutorial prints "
        "t_e x Omega; eq (12) needs Omega x t_e subtracted (as in 31)",
    ),
    Equation(
        "IV-C",
        r"\min_{{}^{c}x_t} \sum_{i=1}^{4} \| p_i - \pi(\hat K, {}^{c}x_t({}^{t}P_i)) \|^2",
        "the target pose from 4 coplanar dots (unique): the pose that best reprojects the "
        "measured pixels p_i through the believed camera K-hat is the estimate",
    ),
)


# --- build -----------------------------------------------------------------------------------


def start_pose(params) -> np.ndarray:
    """The target in the home hand-camera frame at the start."""
    text = params["custom_start"] if params["start"] == "custom" else STARTS[params["start"]]
    return geo.parse_pose(text)


def _device(params):
    if params["robot"] == "panda":
        return PandaArm()
    return IdealDevice(panda_home_T_world_ee())


def make_scene(params) -> PoseScene:
    """The true world: the target placed from the home camera, the camera(s), the marker."""
    device = _device(params)
    camera = Camera(Intrinsics())
    T_world_target = device.T_world_cam() @ start_pose(params)
    star = geo.parse_pose(params["stationing"])
    if params["setup"].startswith("eye-in-hand"):
        return PoseScene(device, camera, T_world_target, params["side"], star)
    T_world_ee_star = T_world_target @ star
    centre = np.mean([T_world_target[:3, 3], device.T_world_ee()[:3, 3],
                      T_world_ee_star[:3, 3]], axis=0)  # fmt: skip
    T_world_cam = look_at(FIXED_EYE, centre)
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
        "lesson": ID,
        "setup": params["setup"],
        "T_target_ee_star": scene.T_target_ee_star.tolist(),
        "T_world_target": scene.T_world_target.tolist(),
        "intrinsics_true": scene.camera.intrinsics.as_dict(),
    }
    loop = PoseServoLoop(scene, params["setup"], LoopSettings(), PoseSettings(),
                         params["seed"], meta, PoseView(scene))  # fmt: skip
    configure(loop, params)
    return loop


def true_mount(scene: PoseScene) -> np.ndarray:
    return scene.device.T_ee_cam if scene.eye_in_hand else scene.T_world_cam_fixed


def configure(loop: PoseServoLoop, params) -> None:
    """Apply the live parameters (at the next tick)."""
    p = loop.pose
    p.k1, p.k2, p.pnp = params["k1"], params["k2"], params["pnp"]
    p.intrinsics = loop.scene.camera.intrinsics.with_errors(
        params["focal_error"], params["principal_point_error_px"]
    )
    p.T_mount = hand_eye_estimate(
        true_mount(loop.scene), params["hand_eye_error_mm"], params["hand_eye_error_deg"]
    )
    p.tolerance_mm, p.tolerance_deg = params["tolerance_mm"], params["tolerance_deg"]
    s = loop.settings
    s.period = params["period"]
    s.delay_frames = params["delay_frames"]
    s.noise_px = params["noise_px"]
    s.max_steps = params["max_steps"]
    loop.recorder.meta.update(
        params=dict(params),
        seed=params["seed"],
        intrinsics_estimated=p.intrinsics.as_dict(),
        T_mount_estimated=p.T_mount.tolist(),
    )


# --- the view --------------------------------------------------------------------------------


def _angle_axis_text(R: np.ndarray) -> str:
    err = pbvs_pose.decompose(geo.make_pose(R))
    k = np.round(err.axis, 3) + 0.0  # no "-0.000"
    return f"θ = {np.degrees(err.theta):.2f}° about k = ({k[0]:.3f}, {k[1]:.3f}, {k[2]:.3f})"


def _pose_text(T: np.ndarray) -> str:
    x, y, z = T[:3, 3]
    return f"t = ({x:.4f}, {y:.4f}, {z:.4f}) m, {_angle_axis_text(T[:3, :3])}"


class PoseView:
    """Makes the lesson's :class:`~app.view.View` of a :class:`PoseServoLoop` (keeps the
    renderers of the target and of the hand's marker)."""

    def __init__(self, scene: PoseScene):
        intr = scene.camera.intrinsics
        self.target = TargetRenderer(intr, scene.points_target)
        self.marker = (
            TargetRenderer(intr, scene.points_marker, 1.6 * scene.marker_side_m)
            if scene.T_ee_marker is not None
            else None
        )

    def __call__(self, loop: PoseServoLoop) -> View:
        scene = loop.scene
        device = scene.device
        T_world_ee = device.T_world_ee()
        T_world_cam = scene.T_world_cam()
        intr = scene.camera.intrinsics
        image = self.image(loop)
        sample = self.latest_sample(loop)
        E_hat = None if sample is None else sample[1]
        star = scene.T_target_ee_star
        frames = [
            Frame("world", np.eye(4), 0.2),
            Frame("hand", T_world_ee, 0.1, "e"),
            Frame("stationing pose", scene.T_world_ee_star(), 0.1, "e*"),
            Frame("target", scene.T_world_target, 0.1, "t"),
            Frame("camera frame", T_world_cam, 0.06),
        ]
        lines = [
            Polyline("end-effector path", self._ee_path(loop), EE_COLOR, 0.007),
            Polyline("straight line to e*", np.array([self._ee_path(loop)[0],
                     scene.T_world_ee_star()[:3, 3]]), GOAL_COLOR, 0.003),
        ]  # fmt: skip
        size = 0.18 if scene.eye_in_hand else 0.1  # [m] a standing camera is nearer the eye
        cameras = [CameraView("camera", T_world_cam, intr.fov_y_rad, intr.aspect,
                              EE_COLOR, image, size)]  # fmt: skip
        if scene.eye_in_hand:
            cameras.append(CameraView("camera at e*", scene.T_world_cam_at_goal(),
                                      intr.fov_y_rad, intr.aspect, GOAL_COLOR))  # fmt: skip
        believed_cam = self.believed_camera(loop)
        if believed_cam is not None:
            cameras.append(CameraView("believed camera", believed_cam, intr.fov_y_rad,
                                      intr.aspect, GHOST_COLOR, scale=0.7 * size))  # fmt: skip
        if sample is not None:
            # The target as the controller saw it from the hand at the latest sample.
            believed_star = sample[0] @ E_hat
            ghost = believed_star @ geo.inverse(star)
            frames.append(Frame("estimated target", ghost, 0.1, "t̂"))
            lines.append(Polyline("estimated target outline", self._outline(ghost),
                                  GHOST_COLOR, 0.003))  # fmt: skip
            dt_mm, dr_deg = pose_error(scene.T_world_ee_star(), believed_star)
            if dt_mm > 1.0 or dr_deg > 0.1:
                frames.append(Frame("believed stationing pose", believed_star, 0.1, "ê*"))
        texture = np.ascontiguousarray(self.target.texture[:, :, ::-1])
        planes = [TexturedPlane("target plane", scene.T_world_target, texture,
                                self.target.plane_side_m)]  # fmt: skip
        if self.marker is not None:
            planes.append(TexturedPlane("hand marker", scene.T_world_marker(),
                                        np.ascontiguousarray(self.marker.texture[:, :, ::-1]),
                                        self.marker.plane_side_m))  # fmt: skip
        if scene.eye_in_hand:
            lines.append(Polyline("camera path", self._camera_path(loop), (250, 200, 120),
                                  0.002))  # fmt: skip
        return View(
            frames=frames,
            cameras=cameras,
            points=[PointSet("target points", geo.transform_points(scene.T_world_target,
                                                                   scene.points_target))],
            lines=lines,
            planes=planes,
            arm_q=np.array(device.q, dtype=float) if device.q.size else None,
            images=[ImagePanel("camera image", image, CAPTION)],
            plots=self.plots(loop),
            readout=self.readout(loop, E_hat),
            metric=self.metric(E_hat),
        )  # fmt: skip

    # --- pieces ------------------------------------------------------------------------
    @staticmethod
    def latest_sample(loop: PoseServoLoop) -> tuple[np.ndarray, np.ndarray] | None:
        """The end-effector pose at the latest sample and the e_x_e* estimated there."""
        est = loop.extra["error_estimated"]
        if not est:
            return None
        w = np.asarray(est[-1])
        E_hat = geo.make_pose(geo.angle_axis_to_rotation(w[3:]), w[:3])
        return np.asarray(loop.extra["T_world_ee"][-1]), E_hat

    def believed_camera(self, loop: PoseServoLoop) -> np.ndarray | None:
        """Where the controller believes the camera is, if that is off the true pose."""
        if loop.setup == ECL:
            return None
        scene = loop.scene
        T_mount = loop.T_mount_believed()
        true = true_mount(scene)
        dt, dr = pose_error(true, T_mount)
        if dt < 0.5 and dr < 0.05:
            return None
        return scene.device.T_world_ee() @ T_mount if scene.eye_in_hand else T_mount

    def _outline(self, T_world_target: np.ndarray) -> np.ndarray:
        corners = np.vstack([self.target.corners_target, self.target.corners_target[:1]])
        return geo.transform_points(T_world_target, corners)

    @staticmethod
    def _ee_path(loop: PoseServoLoop) -> np.ndarray:
        now = loop.scene.device.T_world_ee()[:3, 3][None]
        past = np.asarray(loop.extra["T_world_ee"]).reshape(-1, 4, 4)[:, :3, 3]
        return np.concatenate([past, now])

    @staticmethod
    def _camera_path(loop: PoseServoLoop) -> np.ndarray:
        T_ee_cam = loop.scene.device.T_ee_cam
        past = np.asarray(loop.extra["T_world_ee"]).reshape(-1, 4, 4) @ T_ee_cam
        now = loop.scene.device.T_world_cam()[:3, 3][None]
        return np.concatenate([past[:, :3, 3], now])

    def image(self, loop: PoseServoLoop) -> np.ndarray:
        """The camera image (RGB) with the features the estimate used, their trails, where
        they are at e*; before the first sample or after a failure, the true projections."""
        scene = loop.scene
        rec = loop.recorder
        n = len(loop.desired_px)
        failed = loop.stopped and not loop.converged
        obs = scene.observe()
        if len(rec) and not failed:
            features = np.asarray(rec.rows["features_px"][-1]).reshape(n, 2)
        else:
            features = np.concatenate(
                [obs.target.px] + ([obs.marker.px] if loop.observes_ee else [])
            )
        trails = rec.latest("features_px", TRAIL_SAMPLES).reshape(-1, n, 2)
        overlay = Overlay(features, loop.desired_px, trails, loop.stop_reason if failed else "")
        if self.marker is None:
            bgr = self.target.render(obs.T_cam_target, overlay)
            label = "hand camera: the target's 4 dots"
        else:
            bgr = self.target.render(obs.T_cam_target)  # the target, then the (nearer) marker
            front = self.marker.render(obs.T_cam_marker, overlay)
            covered = np.any(front != np.array(BACKGROUND, np.uint8), axis=2)
            bgr[covered] = front[covered]
            label = "standing camera: target" + (" and hand marker" if loop.observes_ee else "")
        cv2.putText(bgr, label, (10, bgr.shape[0] - 14), cv2.FONT_HERSHEY_SIMPLEX, 0.55,
                    (230, 230, 230), 1, cv2.LINE_AA)  # fmt: skip
        return np.ascontiguousarray(bgr[:, :, ::-1])

    @staticmethod
    def plots(loop: PoseServoLoop) -> list[Plot]:
        rec = loop.recorder
        t = rec.latest("t").reshape(-1)
        est = np.asarray(loop.extra["error_estimated"]).reshape(-1, 6)
        true = np.asarray(loop.extra["error_true"]).reshape(-1, 6)
        screw = np.asarray(loop.extra["velocity_ee"]).reshape(-1, 6)

        def positive(values):
            return np.where(values > 0, values, np.nan)

        labels = ("T_x [mm/s]", "T_y [mm/s]", "T_z [mm/s]", "Ω_x [deg/s]", "Ω_y [deg/s]",
                  "Ω_z [deg/s]")  # fmt: skip
        scaled = np.hstack([1e3 * screw[:, :3], np.degrees(screw[:, 3:])])
        return [
            Plot(
                "position error ‖t‖ of e_x_e* [mm] (log scale)",
                t,
                (
                    ("estimated [mm]", positive(1e3 * np.linalg.norm(est[:, :3], axis=1)),
                     GHOST_COLOR),
                    ("true [mm]", positive(1e3 * np.linalg.norm(true[:, :3], axis=1)),
                     EE_COLOR),
                ),
                log_y=True,
            ),
            Plot(
                "rotation error θ of e_x_e* [deg] (log scale)",
                t,
                (
                    ("estimated [deg]", positive(np.degrees(np.linalg.norm(est[:, 3:], axis=1))),
                     GHOST_COLOR),
                    ("true [deg]", positive(np.degrees(np.linalg.norm(true[:, 3:], axis=1))),
                     EE_COLOR),
                ),
                log_y=True,
            ),
            Plot("end-effector screw ᵉu = [T; Ω] (33)-(34)", t,
                 tuple(zip(labels, scaled.T, strict=True))),
        ]  # fmt: skip

    @staticmethod
    def metric(E_hat: np.ndarray | None) -> str:
        if E_hat is None:
            return "press play: the pose is estimated at each sample"
        err = pbvs_pose.decompose(E_hat)
        return (
            f"estimated ‖t‖ = {1e3 * np.linalg.norm(err.translation):.2f} mm, "
            f"θ = {np.degrees(err.theta):.3f}°"
        )

    @staticmethod
    def readout(loop: PoseServoLoop, E_hat: np.ndarray | None) -> str:
        scene = loop.scene
        star = scene.T_target_ee_star
        kind = {
            "eye-in-hand EOL": "camera on the hand, EOL: ᵉx̂ₑ\\* = ᵉx̂_c ∘ ᶜx̂_t ∘ ᵗxₑ\\*",
            "fixed EOL": "standing camera, EOL: ᵉx̂ₑ\\* = (x̂ₑ)⁻¹ ∘ x̂_c ∘ ᶜx̂_t ∘ ᵗxₑ\\*",
            "fixed ECL": "standing camera, ECL: ᵉx̂ₑ\\* = (ᶜx̂ₑ)⁻¹ ∘ ᶜx̂_t ∘ ᵗxₑ\\*",
        }[loop.setup]
        lines = [f"**{kind}**", f"stationing pose ᵗxₑ\\*: {_pose_text(star)}"]
        est = loop.last_estimate
        if "T_cam_target" in est:
            dt, dr = pose_error(loop.recorder.rows["T_cam_target"][-1], est["T_cam_target"])
            lines.append(
                f"target pose from the image ᶜx̂_t: {_pose_text(est['T_cam_target'])} "
                f"(off the true one by {dt:.2f} mm, {dr:.3f}°)"
            )
        if E_hat is not None:
            err = pbvs_pose.decompose(E_hat)
            t = 1e3 * err.translation
            lines.append(
                f"**error ᵉx̂ₑ\\* (32)**: {_angle_axis_text(E_hat[:3, :3])} (in e); "
                f"t = ({t[0]:.1f}, {t[1]:.1f}, {t[2]:.1f}) mm, ‖t‖ = {np.linalg.norm(t):.2f} mm"
            )
        true = loop.true_error()
        lines.append(
            f"true error: ‖t‖ = {1e3 * np.linalg.norm(true[:3, 3]):.3f} mm, "
            f"θ = {np.degrees(geo.rotation_angle(true[:3, :3])):.4f}°"
        )
        path = PoseView._ee_path(loop)
        if len(path) > 2:
            lines.append(
                f"end-effector path: {1e3 * np.linalg.norm(path[-1] - path[0]):.1f} mm long "
                f"chord, farthest point {1e3 * chord_deviation(path):.4f} mm off it"
            )
        screw = loop.extra["velocity_ee"]
        if screw:
            v = np.asarray(screw[-1])
            T, W = 1e3 * v[:3], np.degrees(v[3:])
            lines.append(
                f"screw ᵉu: T = ({T[0]:.1f}, {T[1]:.1f}, {T[2]:.1f}) mm/s, "
                f"Ω = ({W[0]:.2f}, {W[1]:.2f}, {W[2]:.2f}) deg/s"
            )
        return "\n\n".join(lines)


# --- guided steps ----------------------------------------------------------------------------


def _true_mm(loop) -> float:
    return 1e3 * float(np.linalg.norm(loop.true_error()[:3, 3]))


def _estimated(loop) -> tuple[float, float]:
    est = loop.extra["error_estimated"]
    if not est:
        return float("inf"), float("inf")
    w = np.asarray(est[-1])
    return 1e3 * float(np.linalg.norm(w[:3])), float(np.degrees(np.linalg.norm(w[3:])))


def _ee_deviation_mm(loop) -> float:
    return 1e3 * chord_deviation(PoseView._ee_path(loop))


STEPS = (
    Step(
        "The target's pose from one image",
        "The camera rides on the Panda's hand and sees four dots of a known square. Four "
        "coplanar points fix the target's pose uniquely (IV-C): at every sample "
        "`solvePnP` turns the measured pixels into **ᶜx̂_t**, the target in the camera frame. "
        "The purple outline **t̂** is that estimate placed in the world; with a perfect "
        "camera it lies on the true target.",
        "Press play and read the estimated target pose in the readout.",
        lambda loop, p: loop.k > 10,
    ),
    Step(
        "The stationing pose and the error (32)",
        "The task is a pose, not an image: the hand should end at **ᵗxₑ\\*** (the green frame "
        "**e\\***), 0.77 m in front of the target. The error (32) is where e\\* is seen from "
        "the hand, ᵉxₑ\\*: a rotation by **θ about the axis k** and a translation t. The laws "
        "(33)-(34) turn about k at k1 θ and move the hand's origin toward e\\* at k2 ‖t‖.",
        "Set k2 = 0: the hand turns in place about k until θ = 0, its origin does not move "
        "and ‖t‖ stays. (With k1 = 0 instead it would slide to e\\* without turning, and the "
        "target would leave the image on the way.)",
        lambda loop, p: p["k2"] == 0.0 and loop.k > 20 and _estimated(loop)[1] < 0.1,
    ),
    Step(
        "A straight line in 3D",
        "With both gains on, e's origin always heads for e\\*'s: its path (orange) is the "
        "straight green line, whatever the rotation does. The dots in the image are not "
        "asked to do anything, and their trails **curve**. (Lesson 5d's IBVS, from this same "
        "start, draws straight image trails and a curved 3D path.)",
        "Reset with k1 = k2 = 1 and play to the end: the readout says how far the path "
        "strays from its chord: about 0.2 mm on the Panda (its joint loop integrates joint "
        "rates every 2 ms), micrometres with robot = ideal.",
        lambda loop, p: loop.converged and p["k1"] > 0 and _ee_deviation_mm(loop) < 0.5,
    ),
    Step(
        "The image is not controlled",
        "Nothing keeps the dots in view. From a start turned 150° about the optical axis "
        "and tilted 30°, the straight path and the steady turn sweep a dot out of the image "
        "and the pose can no longer be measured: the run stops. IBVS (lesson 5d) keeps all "
        "four dots in view from there (it retreats along the axis instead).",
        "Set start = a feature leaves the image and play.",
        lambda loop, p: "left the image" in (loop.stop_reason or ""),
    ),
    Step(
        "Calibration errors move the end (EOL)",
        "The error (32) is computed through what the controller believes. With a camera on "
        "the hand, the believed mount ᵉx̂_c sits inside it: a wrong mount moves the purple "
        "estimated target, and the hand stops at the believed e\\* (**ê\\***) instead of e\\*. The "
        "controller's error goes to zero; the true error does not.",
        "Set hand_eye_error_deg = 2 and hand_eye_error_mm = 5, and play to the end.",
        lambda loop, p: (
            p["setup"] != ECL
            and p["hand_eye_error_deg"] >= 1.0
            and loop.converged
            and _true_mm(loop) > 1.0
        ),
    ),
    Step(
        "Observe the end-effector (ECL)",
        "A standing camera that also sees a marker on the hand estimates ᶜx̂ₑ from the same "
        "image as ᶜx̂_t. The error becomes (ᶜx̂ₑ)⁻¹ ∘ ᶜx̂_t ∘ ᵗxₑ\\*: the camera's pose in the "
        "world and the robot's kinematics have dropped out. First try fixed EOL with a "
        "camera-pose error (the hand ends centimetres off: the camera is far away), then "
        "ECL with the same error.",
        "Set setup = fixed ECL, hand_eye_error_deg = 2, and play: the true error ends at zero.",
        lambda loop, p: (
            p["setup"] == ECL
            and p["hand_eye_error_deg"] >= 1.0
            and loop.converged
            and _true_mm(loop) < 0.6
        ),
    ),
    Step(
        "What ECL does not remove",
        "ECL cancels errors in *where the camera is*, not in *how it projects*. A wrong "
        "focal length scales the depths of both estimated poses, and the target (2.0 m away) "
        "and the marker (1.3 m) are scaled by different amounts: a residual stays, here about "
        "a third of fixed EOL's (60 mm against 190 mm at 10 %). It would vanish only if the "
        "marker at e\\* coincided with the target's dots, as the points of (24) do.",
        "With setup = fixed ECL, set focal_error = 0.1 and compare the true error with "
        "fixed EOL at the same focal error.",
        lambda loop, p: abs(p["focal_error"]) >= 0.05 and loop.converged,
    ),
    Step(
        "Noise in the pose estimate",
        "Pixel noise makes the estimated pose jitter from sample to sample, most *across* "
        "the line of sight: a small error in the target's tilt, times the 0.77 m from the "
        "target to e\\*. The hand shakes with it (lesson 4c smooths the estimate with a "
        "Kalman filter), and the tolerance can no longer be met. pnp = ITERATIVE refines the "
        "previous pose; IPPE_SQUARE solves afresh and picks the better of two poses, which "
        "swap near a fronto-parallel view: the hand shakes about three times as much.",
        "Set noise_px = 0.5 and watch the error plots level off; then try pnp = IPPE_SQUARE.",
        lambda loop, p: p["noise_px"] >= 0.2 and loop.k > 100,
    ),
)


# --- checks ----------------------------------------------------------------------------------

STRAIGHT_MM = 0.01  # PBVS: the end-effector's path within 10 micrometres of its chord
CURVED_MM = 10.0  # IBVS's end-effector path strays farther than this from its chord


def ibvs_ee_path(trace, T_world_target: np.ndarray, T_ee_cam: np.ndarray) -> np.ndarray:
    """The end-effector's positions (N,3) [m] in a 5d trace: ``x_t o (c_x_t)^-1 o c_x_e``."""
    T_world_cam = T_world_target @ np.array([geo.inverse(T) for T in trace.T_cam_target])
    return (T_world_cam @ geo.inverse(T_ee_cam))[:, :3, 3]


def _ibvs(**over):
    params = IBVS.resolve({"robot": "ideal", **over})
    loop = IBVS.build(params)
    T_world_target = loop.scene.T_world_target.copy()
    return loop.run(), T_world_target, loop.scene.device.T_ee_cam


def check_straight() -> CheckResult:
    pbvs = LESSON.run(robot="ideal")
    m = pbvs.metrics()
    trace, T_world_target, T_ee_cam = _ibvs(start=STARTS["image path curves"])
    ibvs_dev = 1e3 * chord_deviation(ibvs_ee_path(trace, T_world_target, T_ee_cam))
    ibvs_image = trace.metrics()["image_straightness"]
    ok = (
        m["converged"]
        and m["final_position_error_mm"] < 0.5
        and m["ee_path_deviation_mm"] < STRAIGHT_MM
        and trace.metrics()["converged"]
        and ibvs_dev > CURVED_MM
        and m["image_straightness"] < ibvs_image
    )
    return CheckResult(
        ok,
        f"PBVS converged={m['converged']} in {m['samples_to_converge']} samples to "
        f"{m['final_position_error_mm']:.3f} mm / {m['final_rotation_error_deg']:.4f} deg; its "
        f"end-effector path strays {m['ee_path_deviation_mm']:.2e} mm from the chord "
        f"(< {STRAIGHT_MM} mm), IBVS's (5d, same start) {ibvs_dev:.1f} mm (> {CURVED_MM} mm); "
        f"image straightness PBVS {m['image_straightness']:.3f} < IBVS {ibvs_image:.4f}",
    )


def check_panda() -> CheckResult:
    m = LESSON.run(robot="panda").metrics()
    ok = (
        m["converged"]
        and m["final_position_error_mm"] < 0.5
        and m["ee_path_deviation_mm"] < 0.5
        and not m["joint_limits_hit"]
    )
    return CheckResult(
        ok,
        f"Panda: converged={m['converged']} in {m['samples_to_converge']} samples, true error "
        f"{m['final_position_error_mm']:.3f} mm / {m['final_rotation_error_deg']:.4f} deg, "
        f"path {m['ee_path_deviation_mm']:.3f} mm off its chord (< 0.5 mm), joint limits hit: "
        f"{m['joint_limits_hit']}",
    )


def check_leaves_image() -> CheckResult:
    start = "a feature leaves the image"
    pbvs = LESSON.run(robot="ideal", start=start)
    trace, _, _ = _ibvs(start=STARTS[start])
    ok = "left the image" in pbvs.stop_reason and len(pbvs) > 10 and trace.metrics()["converged"]
    return CheckResult(
        ok,
        f"PBVS from {STARTS[start]}: after {len(pbvs)} samples, {pbvs.stop_reason!r}; IBVS "
        f"(5d): {trace.stop_reason} (retreating to {trace.metrics()['max_depth_m']:.2f} m)",
    )


def predicted_eol_error(setup: str, scene: PoseScene, T_mount_hat: np.ndarray) -> np.ndarray:
    """Where EOL ends, analytically (perfect intrinsics, no noise, E-hat = I): the true
    ``e_x_e*``. Hand camera: ``X X-hat^-1`` (X = e_x_c); standing camera:
    ``(x_e*)^-1 X X-hat^-1 x_e*`` (X = 0_x_c)."""
    X = true_mount(scene)
    D = X @ geo.inverse(T_mount_hat)
    if setup.startswith("eye-in-hand"):
        return D
    x_star = scene.T_world_ee_star()
    return geo.inverse(x_star) @ D @ x_star


def check_calibration() -> CheckResult:
    tight = dict(robot="ideal", tolerance_mm=1e-4, tolerance_deg=1e-5, max_steps=3000)
    levels = (1.0, 2.0, 4.0)  # error = (2 mm, 0.5 deg) times the level
    eol: dict[str, list[float]] = {"eye-in-hand EOL": [], "fixed EOL": []}
    mismatch = 0.0
    for setup in eol:
        for s in levels:
            params = LESSON.resolve(
                {**tight, "setup": setup, "hand_eye_error_mm": 2 * s, "hand_eye_error_deg": 0.5 * s}
            )
            loop = LESSON.build(params)
            m = loop.run().metrics()
            E = predicted_eol_error(setup, loop.scene, loop.T_mount_believed())
            predicted = 1e3 * float(np.linalg.norm(E[:3, 3]))
            mismatch = max(mismatch, abs(m["final_position_error_mm"] - predicted))
            eol[setup].append(m["final_position_error_mm"] if m["converged"] else float("nan"))
    ecl = []
    for s in levels:
        m = LESSON.run(**tight, setup=ECL, hand_eye_error_mm=2 * s,
                       hand_eye_error_deg=0.5 * s).metrics()  # fmt: skip
        ecl.append(m["final_position_error_mm"] if m["converged"] else float("nan"))
    grows = all(np.all(np.diff(v) > 0) for v in eol.values())
    ok = grows and mismatch < 0.01 and max(ecl) < 1e-3
    fmt = ", ".join
    return CheckResult(
        ok,
        "mount error (2 mm, 0.5 deg) x "
        + fmt(f"{s:g}" for s in levels)
        + ": final true error [mm] eye-in-hand EOL "
        + fmt(f"{v:.3f}" for v in eol["eye-in-hand EOL"])
        + "; fixed EOL "
        + fmt(f"{v:.2f}" for v in eol["fixed EOL"])
        + f" (analytic to {mismatch:.1e} mm); fixed ECL "
        + fmt(f"{v:.1e}" for v in ecl)
        + " (< 1e-3 mm)",
    )


CHECKS = (
    Check(
        "straight-3d-path",
        "converges, with the end-effector on a straight line in 3D (IBVS's path from the same "
        "start is curved, its image path straighter)",
        check_straight,
    ),
    Check(
        "panda-converges", "the same run on the Panda converges on a straight line", check_panda
    ),  # fmt: skip
    Check(
        "leaves-the-image",
        "from a start turned 150 deg the PBVS image path leaves the field of view; IBVS "
        "keeps the features in view",
        check_leaves_image,
    ),
    Check(
        "eol-grows-ecl-zero",
        "the EOL residual grows with the camera-mount error (as predicted by (32)); the ECL "
        "residual is zero",
        check_calibration,
    ),
)

LESSON = Lesson(
    id=ID,
    section="IV-B",
    title="Pose-based motion: servoing on the estimated target pose",
    summary="The target's pose from four dots, the stationing pose ᵗxₑ*, the angle-axis laws "
    "(33)-(34): a straight path in 3D, an image path that may leave the view, and EOL vs ECL "
    "under calibration errors.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((0.2, -1.9, 1.5), (0.6, 0.0, 0.9)),
)
