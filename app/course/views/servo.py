"""The view of an eye-in-hand point servo loop (:class:`~app.sim.servo_loop.ServoLoop`).

3D: the arm, the hand and camera frames, the camera frustum with its image, the goal camera as
a green ghost, the textured target and its points, the camera's trail. Panel: the camera image
with current features (dots), desired ones (rings), their trails and the error vectors (the
trails also as data, and the image drawn again on demand with a previous run's trails under
its marks: see :class:`~app.course.view.ImagePanel`); plots of the error norm (log scale), the
velocity screw and the depths.
"""

from __future__ import annotations

import functools

import numpy as np

from app.course.view import (
    CameraView,
    Frame,
    ImagePanel,
    ImageTrail,
    Plot,
    PointSet,
    Polyline,
    TexturedPlane,
    View,
)
from app.course.views.tracked import tracked_image
from app.course.views.trails import feature_trails, under_marks
from app.imaging.render import TRAIL, Overlay
from app.imaging.target_layers import LayeredTargetRenderer, TargetLayer

__all__ = ["ServoView"]


CAMERA_COLOR = (255, 140, 40)  # orange, as the current features in the image
GOAL_COLOR = (60, 190, 60)  # green, as the desired features
VELOCITY_LABELS = ("Tx [m/s]", "Ty [m/s]", "Tz [m/s]", "Ωx [rad/s]", "Ωy [rad/s]", "Ωz [rad/s]")
TRAIL_RGB = TRAIL[::-1]  # the features' trails in the camera image


class ServoView:
    """Makes :class:`~app.course.view.View` s of an eye-in-hand point pipeline (an
    :class:`~app.world.scene.EyeInHandScene` world, an
    :class:`~app.sim.stages.laws.ImageLaw`): ``ServoView()(loop)``, as a loop's ``draw``
    (it keeps the renderer of the last loop it drew)."""

    def __init__(self):
        self.loop = None

    def __call__(self, loop) -> View:
        if loop is not self.loop:
            self.loop = loop
            scene = loop.world
            self.renderer = LayeredTargetRenderer(scene.camera.intrinsics, scene.points_target)
            self.texture_rgb = np.ascontiguousarray(self.renderer.texture[:, :, ::-1])
        return self.view()

    def view(self) -> View:
        loop = self.loop
        scene = loop.world
        device = scene.device
        rec = loop.recorder
        intrinsics = scene.camera.intrinsics
        T_world_cam = device.T_world_cam()
        panel = self.image_panel()
        image = panel.image_rgb
        cameras = [
            CameraView("camera", T_world_cam, intrinsics.fov_y_rad, intrinsics.aspect,
                       CAMERA_COLOR, image)
        ]  # fmt: skip
        goal = scene.T_world_cam_goal()
        if goal is not None:
            cameras.append(
                CameraView("goal camera", goal, intrinsics.fov_y_rad, intrinsics.aspect,
                           GOAL_COLOR)
            )  # fmt: skip
        n = scene.points_target.shape[0]
        t = rec.latest("t").reshape(-1)
        error = rec.latest("error_norm").reshape(-1)
        velocity = rec.latest("velocity_cam").reshape(-1, 6)
        depth = rec.latest("depth").reshape(-1, n)
        positive_error = np.where(error > 0, error, np.nan)
        return View(
            frames=[
                Frame("world", np.eye(4), 0.2),
                Frame("hand", device.T_world_ee()),
                Frame("camera frame", T_world_cam),
                Frame("target", scene.T_world_target),
            ],
            cameras=cameras,
            points=[PointSet("target points", self._points_world())],
            lines=[Polyline("camera path", self._camera_path(), CAMERA_COLOR, trail=True)],
            planes=[
                TexturedPlane(
                    "target plane",
                    scene.T_world_target,
                    self.texture_rgb,
                    self.renderer.plane_side_m,
                )
            ],  # fmt: skip
            arm_q=np.array(device.q, dtype=float) if device.q.size else None,
            images=[panel],
            plots=[
                Plot(
                    "feature error ‖f_d − f‖ [px] (log scale)",
                    t,
                    (("‖f_d − f‖ [px]", positive_error),),
                    log_y=True,
                ),
                Plot(
                    "camera velocity screw u = [T; Ω]",
                    t,
                    tuple(zip(VELOCITY_LABELS, velocity.T, strict=True)),
                ),
                Plot(
                    "depth of each point [m]",
                    t,
                    tuple((f"z{i + 1} [m]", depth[:, i]) for i in range(n)),
                ),
            ],  # fmt: skip
            metric=self.metric(),
        )

    def error_now(self) -> float:
        """||f_d - f|| [px] at the camera's current pose, the one the 3D view and the status
        line's t show (the sample about to be taken sees it, noise aside); the run's last
        sample if it converged there (NaN when a point is behind the camera: no image)."""
        errors = self.loop.recorder.rows["error_norm"]
        if errors and self.loop.converged:
            return float(errors[-1])
        proj = self.loop.world.observe().projection
        if proj.behind.any():
            return float("nan")
        error = self.loop.law.controller.desired_px - proj.px
        return float(np.sqrt(np.sum(error * error)))

    def metric(self) -> str:
        """The status line's number: ||e|| and the tolerance, or why there is none yet."""
        error = self.error_now()
        if not np.isfinite(error):
            behind = np.flatnonzero(self.loop.world.observe().projection.behind)
            if not self.loop.recorder.rows["error_norm"] and behind.size:
                return f"‖e‖ undefined: point {int(behind[0])} is behind the camera"
            return "‖e‖ undefined"
        tolerance = self.loop.law.tolerance_px(self.loop.settings)
        return f"‖e‖ = {error:.2f} px (tolerance {tolerance:.3g} px)"

    def _points_world(self) -> np.ndarray:
        scene = self.loop.world
        T = scene.T_world_target
        return scene.points_target @ T[:3, :3].T + T[:3, 3]

    def _camera_path(self) -> np.ndarray:
        loop = self.loop
        scene = loop.world
        T_cam_targets = loop.recorder.latest("T_cam_target").reshape(-1, 4, 4)
        now = scene.device.T_world_cam()[:3, 3][None]
        if not len(T_cam_targets):
            return now
        T_world_cams = scene.T_world_target @ _inverse_all(T_cam_targets)
        return np.concatenate([T_world_cams[:, :3, 3], now])

    def image(self) -> np.ndarray:
        """The camera image with overlays, RGB (:meth:`image_panel`'s)."""
        return self.image_panel().image_rgb

    def image_panel(self) -> ImagePanel:
        """The camera image with overlays (RGB), its feature trails as data, and how to draw
        it again with another run's trails under its marks.

        It is the image at the camera's current pose (the one the 3D view and the status
        line's t show) with the true projections, so a feature that left the image, or a
        point behind the camera, is shown where it went; the trails are what the controller
        measured. A converged run shows its last sample (it did not act on it).
        """
        loop = self.loop
        rec = loop.recorder
        desired = loop.law.controller.desired_px
        n = desired.shape[0]
        failed = loop.stopped and not loop.converged
        if len(rec) and loop.converged:
            T_cam_target = rec.rows["T_cam_target"][-1]
            features = np.asarray(rec.rows["features_px"][-1]).reshape(n, 2)
        else:
            obs = loop.world.observe()
            T_cam_target, features = obs.T_cam_target, obs.projection.px
        trails = rec.latest("features_px").reshape(-1, n, 2)  # the whole run's paths
        message = loop.stop_reason if failed else ""
        tracked = tracked_image(loop)
        if tracked is None:
            overlay = Overlay(features, desired, trails, message)
            layer = self.renderer.target_layer(T_cam_target)
        else:  # what the tracker saw at the last sample, and its windows
            image, windows, found = tracked
            layer = TargetLayer(T_cam_target, image)
            overlay = Overlay(found, desired, trails, message, windows)
        return ImagePanel(
            "camera image",
            self.renderer.with_marks(layer, overlay)[:, :, ::-1],
            trails=feature_trails(trails, TRAIL_RGB),
            ghosted=functools.partial(_with_trails_under, self.renderer, layer, overlay),
        )


def _with_trails_under(
    renderer: LayeredTargetRenderer,
    layer: TargetLayer,
    overlay: Overlay,
    trails: tuple[ImageTrail, ...],
) -> np.ndarray:
    """The image of ``layer`` and ``overlay`` with ``trails`` under the marks, RGB."""
    return renderer.with_marks(layer, overlay, under_marks(trails))[:, :, ::-1]


def _inverse_all(T: np.ndarray) -> np.ndarray:
    """Inverses of a stack of rigid poses (M,4,4)."""
    R_t = np.transpose(T[:, :3, :3], (0, 2, 1))
    out = np.zeros_like(T)
    out[:, :3, :3] = R_t
    out[:, :3, 3] = -np.einsum("mij,mj->mi", R_t, T[:, :3, 3])
    out[:, 3, 3] = 1.0
    return out
