"""What the browser shows of a :class:`~app.sim.pose_loop.PoseServoLoop` (lessons 4b and 5f).

:class:`PoseView` draws the hand, the stationing pose e*, the target and the target as the
controller estimated it (the ghost), the believed camera when it is off the true one, the
end-effector's path against its chord, the camera image with the features the estimate used,
the error plots of ``e_x_e*`` (32) and the screw (33)-(34), and a readout of the numbers.
"""

from __future__ import annotations

import cv2
import numpy as np

from app.control import pbvs_pose
from app.core import geometry as geo
from app.core.errors import pose_error
from app.course.view import (
    CameraView,
    Frame,
    ImagePanel,
    Plot,
    PointSet,
    Polyline,
    TexturedPlane,
    View,
)
from app.course.views.tracked import tracked_image
from app.imaging.render import BACKGROUND, Overlay, TargetRenderer
from app.sim.pose_loop import BIASED_GOAL_MM, ECL, PoseScene, PoseServoLoop, chord_deviation

TRAIL_SAMPLES = 200  # [samples] of the features' trails drawn in the camera image
EE_COLOR = (255, 140, 40)
GOAL_COLOR = (60, 190, 60)
GHOST_COLOR = (150, 90, 220)  # what the controller believes
CAPTION = "the camera image: features (dots), where they are at e* (rings), their trails"


def _angle_axis_text(R: np.ndarray) -> str:
    err = pbvs_pose.decompose(geo.make_pose(R))
    k = np.round(err.axis, 3) + 0.0  # no "-0.000"
    return f"θ = {np.degrees(err.theta):.2f}° about k = ({k[0]:.3f}, {k[1]:.3f}, {k[2]:.3f})"


def _pose_text(T: np.ndarray) -> str:
    x, y, z = T[:3, 3]
    return f"t = ({x:.4f}, {y:.4f}, {z:.4f}) m, {_angle_axis_text(T[:3, :3])}"


class PoseView:
    """Makes the lesson's :class:`~app.course.view.View` of a :class:`PoseServoLoop` (keeps the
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
            Polyline("end-effector path", self.ee_path(loop), EE_COLOR, 0.007, trail=True),
            Polyline("straight line to e*", np.array([self.ee_path(loop)[0],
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
                                  0.002, trail=True))  # fmt: skip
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
        est = loop.recorder.rows["error_estimated"]
        if not est:
            return None
        w = np.asarray(est[-1])
        E_hat = geo.make_pose(geo.angle_axis_to_rotation(w[3:]), w[:3])
        return np.asarray(loop.recorder.rows["T_world_ee"][-1]), E_hat

    def believed_camera(self, loop: PoseServoLoop) -> np.ndarray | None:
        """Where the controller believes the camera is, if that is off the true pose."""
        if loop.setup == ECL:
            return None
        scene = loop.scene
        T_mount = loop.T_mount_believed()
        true = scene.T_mount()
        dt, dr = pose_error(true, T_mount)
        if dt < 0.5 and dr < 0.05:
            return None
        return scene.device.T_world_ee() @ T_mount if scene.eye_in_hand else T_mount

    def _outline(self, T_world_target: np.ndarray) -> np.ndarray:
        corners = np.vstack([self.target.corners_target, self.target.corners_target[:1]])
        return geo.transform_points(T_world_target, corners)

    @staticmethod
    def ee_path(loop: PoseServoLoop) -> np.ndarray:
        now = loop.scene.device.T_world_ee()[:3, 3][None]
        past = np.asarray(loop.recorder.rows["T_world_ee"]).reshape(-1, 4, 4)[:, :3, 3]
        return np.concatenate([past, now])

    @staticmethod
    def _camera_path(loop: PoseServoLoop) -> np.ndarray:
        T_ee_cam = loop.scene.device.T_ee_cam
        past = np.asarray(loop.recorder.rows["T_world_ee"]).reshape(-1, 4, 4) @ T_ee_cam
        now = loop.scene.device.T_world_cam()[:3, 3][None]
        return np.concatenate([past[:, :3, 3], now])

    def picture(
        self,
        T_cam_target: np.ndarray,
        T_cam_marker: np.ndarray | None = None,
        overlay: Overlay | None = None,
    ) -> np.ndarray:
        """The camera's BGR image of the target and, on a standing camera, of the (nearer)
        hand marker, with ``overlay`` on top."""
        if self.marker is None or T_cam_marker is None:
            return self.target.render(T_cam_target, overlay)
        bgr = self.target.render(T_cam_target)
        front = self.marker.render(T_cam_marker, overlay)
        covered = np.any(front != np.array(BACKGROUND, np.uint8), axis=2)
        bgr[covered] = front[covered]
        return bgr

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
        message = loop.stop_reason if failed else ""
        overlay = Overlay(features, loop.desired_px, trails, message)
        tracked = tracked_image(loop)
        if tracked is not None:  # what the tracker saw at the last sample, and its windows
            bgr, windows, found = tracked
            overlay = Overlay(found, loop.desired_px, trails, message, windows)
            TargetRenderer.draw_overlay(bgr, overlay)
        else:
            bgr = self.picture(obs.T_cam_target, obs.T_cam_marker, overlay)
        if self.marker is None:
            label = "hand camera: the target's 4 dots"
        else:
            label = "standing camera: target" + (" and hand marker" if loop.observes_ee else "")
        cv2.putText(bgr, label, (10, bgr.shape[0] - 14), cv2.FONT_HERSHEY_SIMPLEX, 0.55,
                    (230, 230, 230), 1, cv2.LINE_AA)  # fmt: skip
        return np.ascontiguousarray(bgr[:, :, ::-1])

    @staticmethod
    def plots(loop: PoseServoLoop) -> list[Plot]:
        rec = loop.recorder
        t = rec.latest("t").reshape(-1)
        est = np.asarray(loop.recorder.rows["error_estimated"]).reshape(-1, 6)
        true = np.asarray(loop.recorder.rows["error_true"]).reshape(-1, 6)
        screw = np.asarray(loop.recorder.rows["velocity_ee"]).reshape(-1, 6)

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
        bias = loop.goal_bias_mm()
        if bias > BIASED_GOAL_MM:
            why = (
                ": the believed camera biases the pose estimate, and PBVS goes where the "
                "estimate says (IV-B)"
                if loop.calibration_believed_wrong()
                else ": the estimate is off (noise)"
            )
            lines.append(f"the goal the law drives to, ê\\*, is {bias:.1f} mm from e\\*{why}")
        path = PoseView.ee_path(loop)
        if len(path) > 2:
            lines.append(
                f"end-effector path: {1e3 * np.linalg.norm(path[-1] - path[0]):.1f} mm long "
                f"chord, farthest point {1e3 * chord_deviation(path):.4f} mm off it"
            )
        screw = loop.recorder.rows["velocity_ee"]
        if screw:
            v = np.asarray(screw[-1])
            T, W = 1e3 * v[:3], np.degrees(v[3:])
            lines.append(
                f"screw ᵉu: T = ({T[0]:.1f}, {T[1]:.1f}, {T[2]:.1f}) mm/s, "
                f"Ω = ({W[0]:.2f}, {W[1]:.2f}, {W[2]:.2f}) deg/s"
            )
        return "\n\n".join(lines)
