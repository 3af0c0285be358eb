"""How a :class:`~app.sim.station_loop.StationLoop` run is drawn (both lessons of tutorial IV-A).

The 3D colours of the goal, the tool and the believed model, the cameras' frustum sizes and
the trail's length; the synthetic camera image of world points and polylines (rings, dots,
crosses) with the arm as a stick figure in it; ``positive`` for the log-scale error plots.
"""

from __future__ import annotations

import cv2
import numpy as np

from app.core import geometry as geo
from app.core.camera import Camera
from app.imaging.marks import draw_message
from app.imaging.render import BACKGROUND
from app.robot.devices import PandaArm
from app.world.configurations import arm_skeleton_world, draw_polyline

TRAIL_SAMPLES = 400  # [samples] of the tool's path drawn in the camera image
FIXED_FRUSTUM_M = 0.1  # [m] drawn depth of the fixed camera's frustum (it stands close by)
HAND_FRUSTUM_M = 0.05  # [m] ... of the hand camera's (the fingertip is 10 cm in front of it)
BELIEVED = (220, 40, 40)  # red: what the controller believes (3D, RGB)
GOAL = (60, 190, 60)  # green: the stationing point(s)
TOOL = (255, 140, 40)  # orange: the tool point(s)


def _pt(p) -> tuple[int, int]:
    return (int(round(p[0] * 16)), int(round(p[1] * 16)))


def camera_image(
    camera: Camera, T_world_cam: np.ndarray, marks, lines=(), caption="", message=""
) -> np.ndarray:
    """A synthetic camera image (RGB): ``lines`` are ``(points_world (M,3), BGR, thickness)``
    polylines, ``marks`` are ``(kind, point_world, BGR, label)`` with kind ring | dot | cross;
    what is behind the camera or outside the image is left out."""
    w, h = camera.intrinsics.resolution_px
    img = np.empty((h, w, 3), np.uint8)
    img[:] = BACKGROUND
    T_cam_world = geo.inverse(T_world_cam)
    for points, color, thickness in lines:
        if len(points) > 1:
            draw_polyline(img, camera.intrinsics, T_cam_world, np.asarray(points), color, thickness)
    for kind, point, color, label in marks:
        proj = camera.project(geo.transform_points(T_cam_world, np.asarray(point)[None]))
        if proj.behind[0] or proj.outside[0]:
            continue
        c = _pt(proj.px[0])
        if kind == "ring":
            cv2.circle(img, c, 11 * 16, color, 2, cv2.LINE_AA, 4)
        elif kind == "dot":
            cv2.circle(img, c, 6 * 16, color, -1, cv2.LINE_AA, 4)
        else:
            r = 8 * 16
            for a, b in (((-r, -r), (r, r)), ((-r, r), (r, -r))):
                cv2.line(
                    img,
                    (c[0] + a[0], c[1] + a[1]),
                    (c[0] + b[0], c[1] + b[1]),
                    color,
                    2,
                    cv2.LINE_AA,
                    4,
                )
        if label:
            x, y = proj.px[0]
            cv2.putText(
                img,
                label,
                (int(x) + 12, int(y) - 10),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.5,
                color,
                1,
                cv2.LINE_AA,
            )
    if caption:
        cv2.putText(
            img,
            caption,
            (10, h - 14),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.55,
            (230, 230, 230),
            1,
            cv2.LINE_AA,
        )
    if message:
        draw_message(img, message)
    return np.ascontiguousarray(img[:, :, ::-1])


def arm_lines(arm: PandaArm, tool_world: np.ndarray) -> list:
    """The arm as a stick figure for :func:`camera_image` (base, joints, hand, tool point)."""
    skeleton = arm_skeleton_world(arm)[:-1]  # without the camera on the hand
    return [(np.vstack([skeleton, tool_world[None]]), (200, 200, 200), 6)]


def positive(values: np.ndarray) -> np.ndarray:
    """The values, with those <= 0 as NaN (for a log-scale plot)."""
    return np.where(values > 0, values, np.nan)
