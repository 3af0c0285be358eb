"""What lesson 3's fixed camera sees in the point task (tutorial Section III, eqs 21, 24).

The arm as a stick figure, the stationing point S (green ring), the tool point P (orange
dot) and its trail and, for EOL, S where the controller believes it is (red cross: the
believed camera pose puts it there, eq 21), with a legend; a stopped run's reason on top.
"""

from __future__ import annotations

import cv2
import numpy as np

from app.control.endpoint import Endpoint
from app.core import geometry as geo
from app.imaging.annotate import draw_dots, draw_text
from app.imaging.marks import draw_message
from app.imaging.palette import CAPTION_ON_DARK, LIGHT_GREY, bgr
from app.imaging.render import BACKGROUND, CURRENT, DESIRED, ERROR, TRAIL
from app.sim.architectures import ArchitectureRun, PointTask

__all__ = ["fixed_camera_image"]

SHIFT = 4  # fractional bits of OpenCV's sub-pixel drawing
SUB = 1 << SHIFT
TRAIL_SAMPLES = 300  # [camera samples] of the tool's path drawn


def _sub_px(p) -> tuple[int, int]:
    return (int(round(p[0] * SUB)), int(round(p[1] * SUB)))


def fixed_camera_image(run: ArchitectureRun) -> np.ndarray:
    """The fixed camera's image of a point-task run (RGB)."""
    task: PointTask = run.task
    intr = task.camera.intrinsics
    w, h = intr.resolution_px
    img = np.full((h, w, 3), BACKGROUND, np.uint8)  # BGR
    T_cam_world = geo.inverse(task.T_world_cam)

    def px(points_world):
        proj = task.camera.project(geo.transform_points(T_cam_world, np.atleast_2d(points_world)))
        return proj.px, proj.behind | proj.outside, proj.behind

    stick, _, behind = px(run.arm.joint_origins_world())
    for a, b, ba, bb in zip(stick[:-1], stick[1:], behind[:-1], behind[1:], strict=True):
        if not (ba or bb):  # OpenCV clips what leaves the image
            cv2.line(img, _sub_px(a), _sub_px(b), bgr(LIGHT_GREY), 6, cv2.LINE_AA, SHIFT)
    trail = np.array(run.rows["tool_world"][-TRAIL_SAMPLES:]).reshape(-1, 3)
    if len(trail) > 1:
        tpx, tbad, _ = px(trail)
        poly = np.round(tpx[~tbad] * SUB).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(img, [poly], False, TRAIL, 1, cv2.LINE_AA, SHIFT)
    (s_px,), (s_bad,), _ = px(task.S_world)
    if not s_bad:
        cv2.circle(img, _sub_px(s_px), 11 * SUB, DESIRED, 2, cv2.LINE_AA, SHIFT)
        draw_text(img, "S", (int(s_px[0]) - 28, int(s_px[1]) - 12), DESIRED, 0.6, 2)
    if task.endpoint == Endpoint.EOL:
        (b_px,), (b_bad,), _ = px(task.S_believed_world)
        if not b_bad and np.linalg.norm(b_px - s_px) > 0.5:
            c = _sub_px(b_px)
            r = 8 * SUB
            cv2.line(img, (c[0] - r, c[1] - r), (c[0] + r, c[1] + r), ERROR, 2, cv2.LINE_AA,
                     SHIFT)  # fmt: skip
            cv2.line(img, (c[0] - r, c[1] + r), (c[0] + r, c[1] - r), ERROR, 2, cv2.LINE_AA,
                     SHIFT)  # fmt: skip
    (p_px,), (p_bad,), _ = px(run.arm.P_world())
    if not p_bad:
        draw_dots(img, p_px[None], CURRENT, 6)
    legend = [("S: green ring", DESIRED), ("tool point P: orange", CURRENT)]
    if task.endpoint == Endpoint.EOL:
        legend.append(("S as the EOL controller believes: red x", ERROR))
    legend.append(("fixed camera", bgr(CAPTION_ON_DARK)))
    for i, (label, color) in enumerate(reversed(legend)):
        draw_text(img, label, (10, h - 14 - 22 * i), color, 0.55)
    if run.stopped and not run.converged:
        draw_message(img, run.stop_reason)
    return np.ascontiguousarray(img[:, :, ::-1])
