"""The camera images of stereo servoing (tutorial V-E): what each camera of a rig sees of a
point servoed to a point (V-E-1, eq 56) and of tool points servoed to lines (V-E-2, 57-59).

Images are RGB, drawn in the camera's true pixels (OpenCV's convention: the centre of pixel
(i, j) at (i, j)); epipolar lines are the true rig's (:meth:`StereoRig.fundamental`).
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from app.control.stereo import LineTask
from app.imaging import palette
from app.imaging.marks import draw_image_line, draw_marks
from app.sim.stereo_line_loop import Sight
from app.world.stereo_rig import StereoRig

__all__ = ["line_task_image", "point_goal_image"]

BACKGROUND = (245, 245, 245)  # a light grey sensor
LABEL = (40, 40, 40)  # the names of the points


def _blank(rig: StereoRig, i: int) -> np.ndarray:
    w, h = rig[i].intrinsics.resolution_px
    return np.full((h, w, 3), BACKGROUND[0], np.uint8)


def _trail(img: np.ndarray, px: np.ndarray) -> None:
    """A polyline through the finite pixels ``px`` (N,2), if there are two."""
    px = np.asarray(px, dtype=float).reshape(-1, 2)
    px = px[np.all(np.isfinite(px), axis=1)]
    if len(px) > 1:
        cv2.polylines(img, [np.round(px).astype(np.int32)], False, palette.TOOL_TRAIL, 1)


def point_goal_image(
    rig: StereoRig, i: int, px_now: np.ndarray, px_goal: np.ndarray, trail_world: np.ndarray
) -> np.ndarray:
    """Camera i's picture of a point servoed to a point (V-E-1): the goal (a red ring), the
    point (a green dot), its trail (``trail_world`` (N,3) [m]), and in camera 2 the epipolar
    line of camera 1's measurement (blue). ``px_now``, ``px_goal``: per camera, the measured
    pixels (1,2) of the point now and of the goal (the image the law servoes to): drawn where
    they were measured, whatever the cameras are believed to be."""
    cam = rig[i]
    img = _blank(rig, i)
    q1 = np.asarray(px_now[0], dtype=float).reshape(2)
    if i == 1 and np.all(np.isfinite(q1)):
        draw_image_line(img, rig.fundamental() @ np.append(q1, 1.0), palette.EPIPOLAR_LINE)
    if len(trail_world) > 1:
        _trail(img, cam.measure(trail_world))
    draw_marks(img, np.reshape(px_goal[i], (1, 2)), palette.TOOL_GOAL, "ring", 8.0)
    draw_marks(img, np.reshape(px_now[i], (1, 2)), palette.TOOL_POINTS[0], "dot", 5.0)
    return img


def _px_line(a_px, b_px) -> np.ndarray:
    """The homogeneous pixel line through two pixels."""
    return np.cross(np.append(a_px, 1.0), np.append(b_px, 1.0))


def _foot_px(a_px, b_px, p_px) -> np.ndarray:
    d = (b_px - a_px) / np.linalg.norm(b_px - a_px)
    return a_px + ((p_px - a_px) @ d) * d


def _segment(img, a, b, color, thickness: int) -> None:
    cv2.line(img, tuple(np.round(a).astype(int)), tuple(np.round(b).astype(int)), color,
             thickness, cv2.LINE_AA)  # fmt: skip


def line_task_image(
    rig: StereoRig, sight: Sight, i: int, tasks: Sequence[LineTask], trail_px: np.ndarray
) -> np.ndarray:
    """Camera i's picture of tool points servoed to lines (V-E-2): L through S1, S2 (red), M
    through S3, S4 (violet, when a task uses it: three tasks), the tool (P1 green, P2 teal, P3
    orange) with the perpendicular from each task's point to its line (magenta), P1's trail
    (``trail_px`` (N,2) [px]), and the other camera's epipolar line of P1 (blue)."""
    img = _blank(rig, i)
    tool, st = sight.px_tool[i], sight.px_station[i]
    draw_image_line(img, _px_line(st[0], st[1]), palette.TOOL_GOAL, 3)
    six = len(tasks) == 3
    if six:
        draw_image_line(img, _px_line(st[2], st[3]), palette.SECOND_LINE, 3)
    other = sight.px_tool[1 - i][0]  # on top: at the singular configuration it lies on L
    if np.all(np.isfinite(other)):
        epipolar = rig.fundamental(1 - i, i) @ np.append(other, 1.0)
        draw_image_line(img, epipolar, palette.EPIPOLAR_LINE)
    _trail(img, trail_px)
    for task in tasks:
        a, b, p = st[task.line[0]], st[task.line[1]], tool[task.point]
        _segment(img, p, _foot_px(a, b, p), palette.LINE_ERROR, 1)
    mid = (tool[0] + tool[1]) / 2.0
    for a, b in ((tool[0], tool[1]), (mid, tool[2])):
        _segment(img, a, b, palette.TOOL_BODY, 2)
    draw_marks(img, st[:2], palette.TOOL_GOAL, "ring", 7.0)
    if six:
        draw_marks(img, st[2:], palette.SECOND_LINE, "ring", 7.0)
    for k, colour in enumerate(palette.TOOL_POINTS):
        draw_marks(img, tool[k][None], colour, "dot", 4.5)
    for name, q in (("S1", st[0]), ("S2", st[1]), ("P1", tool[0]), ("P2", tool[1]),
                    ("P3", tool[2]), *((("S3", st[2]), ("S4", st[3])) if six else ())):  # fmt: skip
        cv2.putText(img, name, (int(q[0]) + 9, int(q[1]) - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.6,
                    LABEL, 2, cv2.LINE_AA)  # fmt: skip
    return img
