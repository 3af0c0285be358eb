"""The true world of a run: a device carrying a camera, and a target (tutorial Fig. 2).

Nothing here is an estimate: the scene is what the images are made of. What the controller
believes (estimated intrinsics, hand-eye pose, depths) lives in the loop's estimates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.core import geometry as geo
from app.core.camera import Camera, Projection
from app.robot.devices import Device

__all__ = ["EyeInHandScene", "Observation", "square_target"]


def square_target(side_m: float) -> np.ndarray:
    """The 4 corners (4,3) of a square of side ``side_m`` centred in the target's z = 0 plane.

    Order as in ViSP's tutorials: (-,-), (+,-), (+,+), (-,+).
    """
    h = side_m / 2.0
    return np.array([[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]])


@dataclass
class Observation:
    """What the true camera sees at one instant."""

    T_world_cam: np.ndarray
    T_cam_target: np.ndarray
    points_cam: np.ndarray  # (N,3) target points in the camera frame [m]
    projection: Projection


class EyeInHandScene:
    """A camera on the end-effector of ``device`` looking at a static target."""

    def __init__(
        self,
        device: Device,
        camera: Camera,
        T_world_target: np.ndarray,
        points_target: np.ndarray,
        T_cam_target_goal: np.ndarray | None = None,
    ):
        self.device = device
        self.camera = camera
        self.T_world_target = np.array(T_world_target, dtype=float)
        self.points_target = np.array(points_target, dtype=float).reshape(-1, 3)
        # Where the desired image was taught (None if the lesson has no goal pose).
        self.T_cam_target_goal = None if T_cam_target_goal is None else np.array(T_cam_target_goal)

    def T_world_cam_goal(self) -> np.ndarray | None:
        """The camera pose at the goal, in the world (None if there is no goal pose)."""
        if self.T_cam_target_goal is None:
            return None
        return self.T_world_target @ geo.inverse(self.T_cam_target_goal)

    def T_cam_target(self) -> np.ndarray:
        return geo.inverse(self.device.T_world_cam()) @ self.T_world_target

    def observe(self) -> Observation:
        T_world_cam = self.device.T_world_cam()
        T_cam_target = geo.inverse(T_world_cam) @ self.T_world_target
        points_cam = geo.transform_points(T_cam_target, self.points_target)
        return Observation(T_world_cam, T_cam_target, points_cam, self.camera.project(points_cam))
