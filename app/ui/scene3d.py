"""The 3D scene of one browser tab, drawn from :class:`~app.runner.Snapshot` s.

The arm (meshes posed by pinocchio), the world / end-effector / camera / target frames as small
axes, the camera frustum carrying the live camera image, the goal camera as a green ghost
frustum, the textured target with its feature points, and the trail of the camera's path.
World z is up.
"""

from __future__ import annotations

import time

import numpy as np

from app.runner import Snapshot
from app.ui.arm3d import ArmView, ArmVisual
from app.ui.convert import wxyz_position

__all__ = ["SceneView", "VIEWPOINT"]

# Where the student's viewer starts [m]: behind and left of the arm, the target in view.
VIEWPOINT = {"position": (0.15, -1.75, 1.3), "look_at": (0.75, 0.05, 0.6), "up": (0.0, 0.0, 1.0)}
FRUSTUM_SCALE = 0.18  # [m] drawn depth of the camera frustum
FRUSTUM_IMAGE_PX = (320, 240)  # the image on the frustum is sent at this size
CAMERA_COLOR = (255, 140, 40)  # orange, as the current features in the image
GOAL_COLOR = (60, 190, 60)  # green, as the desired features
TRAIL_PERIOD = 0.25  # [s] the whole trail is re-sent at most this often


class SceneView:
    """Draws one lesson's run into the scene of ``client`` (one browser tab)."""

    def __init__(self, client, arm: ArmVisual | None):
        self.scene = scene = client.scene
        scene.set_up_direction("+z")
        scene.configure_default_lights(cast_shadow=False)  # shadows halve software-WebGL rates
        scene.add_grid("/grid", width=3.0, height=3.0, cell_size=0.25, position=(0.5, 0.0, 0.0))
        scene.add_frame("/world", axes_length=0.2, axes_radius=0.006)
        self.arm = ArmView(scene, arm) if arm is not None else None
        self.ee = scene.add_frame("/ee", axes_length=0.08, axes_radius=0.004)
        self.camera = scene.add_frame("/camera", axes_length=0.08, axes_radius=0.004)
        self.frustum = None
        self.goal = None
        self.target = None
        self.points = None
        self.trail = None
        self.revision = -1
        self._next_trail = 0.0

    def _new_run(self, snap: Snapshot) -> None:
        """Objects whose shape depends on the run (target size, camera model, goal)."""
        scene = self.scene
        self.frustum = scene.add_camera_frustum(
            "/camera/frustum",
            fov=snap.fov_y,
            aspect=snap.aspect,
            scale=FRUSTUM_SCALE,
            thickness=0.004,
            color=CAMERA_COLOR,
        )
        if snap.T_world_cam_goal is not None:
            wxyz, position = wxyz_position(snap.T_world_cam_goal)
            self.goal = scene.add_camera_frustum(
                "/goal_camera",
                fov=snap.fov_y,
                aspect=snap.aspect,
                scale=FRUSTUM_SCALE,
                thickness=0.003,
                color=GOAL_COLOR,
                wxyz=wxyz,
                position=position,
            )
        elif self.goal is not None:
            self.goal.remove()
            self.goal = None
        wxyz, position = wxyz_position(snap.T_world_target)
        scene.add_frame(
            "/target", axes_length=0.08, axes_radius=0.004, wxyz=wxyz, position=position
        )
        side = snap.target_side_m
        # viser draws an image centred in its frame's xy-plane with columns along +x and rows
        # along +y, as the texture's pixels (a, b) map to the target's (X, Y): no flip (checked
        # with a marked dot under a point at its 3D position, seen from +z).
        self.target = scene.add_image(
            "/target/texture",
            np.ascontiguousarray(snap.target_texture_bgr[:, :, ::-1]),  # BGR -> RGB
            render_width=side,
            render_height=side,
            format="jpeg",
        )
        self.points = scene.add_point_cloud(
            "/target/points",
            snap.points_target,
            colors=(20, 20, 20),
            point_size=0.02,
            point_shape="circle",
        )

    def update(self, snap: Snapshot, send_image: bool) -> None:
        """Move everything to the snapshot's state; ``send_image``: refresh the frustum image."""
        new_run = snap.revision != self.revision
        if new_run:
            self._new_run(snap)
            self.revision = snap.revision
        if self.arm is not None:
            self.arm.visible = snap.q.size > 0  # the ideal device has no arm
            if snap.q.size:
                self.arm.update(snap.q)
        self.ee.wxyz, self.ee.position = wxyz_position(snap.T_world_ee)
        self.camera.wxyz, self.camera.position = wxyz_position(snap.T_world_cam)
        if send_image and snap.image_rgb is not None:
            w, h = FRUSTUM_IMAGE_PX
            image = snap.image_rgb
            self.frustum.image = image[
                :: max(1, image.shape[0] // h), :: max(1, image.shape[1] // w)
            ]
        now = time.monotonic()
        if new_run or now >= self._next_trail or snap.stop_reason or not snap.playing:
            self._next_trail = now + TRAIL_PERIOD
            self._draw_trail(snap.camera_path_world)

    def _draw_trail(self, path: np.ndarray) -> None:
        if len(path) >= 2:
            segments = np.stack([path[:-1], path[1:]], axis=1)
            self.trail = self.scene.add_line_segments(
                "/trail", segments, colors=CAMERA_COLOR, thickness=0.004
            )
        elif self.trail is not None:
            self.trail.remove()
            self.trail = None
