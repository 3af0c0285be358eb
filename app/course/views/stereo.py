"""What the browser shows of a :class:`~app.world.stereo_rig.StereoRig`: each camera as a
frustum at its true pose with its image, and an image panel per camera."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from app.course.view import CameraView, ImagePanel
from app.world.stereo_rig import RigCamera, StereoRig

__all__ = ["rig_camera_view", "rig_views"]


def rig_camera_view(
    cam: RigCamera, image_rgb: np.ndarray | None = None, scale: float = 0.08
) -> CameraView:
    """The camera's frustum at its true pose, with its image."""
    i = cam.intrinsics
    return CameraView(cam.name, cam.T_world_cam, i.fov_y_rad, i.aspect, cam.color, image_rgb, scale)


def rig_views(
    rig: StereoRig, images_rgb: Sequence[np.ndarray | None], captions: Sequence[str] | None = None
) -> tuple[list[CameraView], list[ImagePanel]]:
    """Each camera's frustum with its image, and an image panel per camera."""
    frusta = [rig_camera_view(cam, im) for cam, im in zip(rig.cameras, images_rgb, strict=True)]
    captions = captions or [cam.name for cam in rig.cameras]
    panels = [
        ImagePanel(f"{cam.name} image", im, cap)
        for cam, im, cap in zip(rig.cameras, images_rgb, captions, strict=True)
        if im is not None
    ]
    return frusta, panels
