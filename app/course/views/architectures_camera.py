"""What lesson 3's fixed camera sees in the point task (tutorial Section III, eqs 21, 24).

The arm as a stick figure, the stationing point S (green ring), the tool point P (orange
dot) and its trail and, for EOL, S where the controller believes it is (red cross: the
believed camera pose puts it there, eq 21), with a legend; a stopped run's reason on top.
The marks are taken from the run first (:func:`fixed_camera_marks`), then drawn
(:func:`draw_fixed_camera`), so that the same image can be drawn again with a previous run's
trails under it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from app.control.endpoint import Endpoint
from app.core import geometry as geo
from app.imaging.annotate import draw_dots, draw_path, draw_text
from app.imaging.marks import draw_message
from app.imaging.palette import CAPTION_ON_DARK, LIGHT_GREY, bgr
from app.imaging.render import BACKGROUND, CURRENT, DESIRED, ERROR, TRAIL
from app.imaging.target_layers import UNDER_DASH_PX
from app.sim.architectures import ArchitectureRun, PointTask

__all__ = ["FixedCameraMarks", "draw_fixed_camera", "fixed_camera_image", "fixed_camera_marks"]

SHIFT = 4  # fractional bits of OpenCV's sub-pixel drawing
SUB = 1 << SHIFT
TRAIL_SAMPLES = 300  # [camera samples] of the tool's path drawn


def _sub_px(p) -> tuple[int, int]:
    return (int(round(p[0] * SUB)), int(round(p[1] * SUB)))


@dataclass(frozen=True)
class FixedCameraMarks:
    """What the fixed camera's image shows of a run at one instant, in pixels (None: not in
    the image), so that it can be drawn again later (with a previous run's trails under it)."""

    size_px: tuple[int, int]  # (w, h)
    stick: tuple[tuple[np.ndarray, np.ndarray], ...]  # the arm's segments in front of the camera
    trail_px: np.ndarray  # (M,2) the tool point's recent path
    S_px: np.ndarray | None
    S_believed_px: np.ndarray | None  # EOL only, when it is not on S
    P_px: np.ndarray | None
    eol: bool
    message: str  # a stopped run's reason


def fixed_camera_marks(run: ArchitectureRun) -> FixedCameraMarks:
    """The marks of a point-task run's fixed camera image now."""
    task: PointTask = run.task
    T_cam_world = geo.inverse(task.T_world_cam)

    def px(points_world):
        proj = task.camera.project(geo.transform_points(T_cam_world, np.atleast_2d(points_world)))
        return proj.px, proj.behind | proj.outside, proj.behind

    stick, _, behind = px(run.arm.joint_origins_world())
    segments = tuple(
        (a, b)
        for a, b, ba, bb in zip(stick[:-1], stick[1:], behind[:-1], behind[1:], strict=True)
        if not (ba or bb)  # OpenCV clips what leaves the image
    )
    trail = np.array(run.rows["tool_world"][-TRAIL_SAMPLES:]).reshape(-1, 3)
    trail_px = np.zeros((0, 2))
    if len(trail) > 1:
        tpx, tbad, _ = px(trail)
        trail_px = tpx[~tbad]
    (s_px,), (s_bad,), _ = px(task.S_world)
    believed = None
    eol = task.endpoint == Endpoint.EOL
    if eol:
        (b_px,), (b_bad,), _ = px(task.S_believed_world)
        if not b_bad and np.linalg.norm(b_px - s_px) > 0.5:
            believed = b_px
    (p_px,), (p_bad,), _ = px(run.arm.P_world())
    return FixedCameraMarks(
        size_px=tuple(task.camera.intrinsics.resolution_px),
        stick=segments,
        trail_px=trail_px,
        S_px=None if s_bad else s_px,
        S_believed_px=believed,
        P_px=None if p_bad else p_px,
        eol=eol,
        message=run.stop_reason if run.stopped and not run.converged else "",
    )


def draw_fixed_camera(
    marks: FixedCameraMarks, under: Sequence[tuple[np.ndarray, tuple[int, int, int]]] = ()
) -> np.ndarray:
    """The fixed camera's image (RGB) of ``marks``, with the paths ``under`` ((M,2) [px] and a
    BGR colour each: a previous run's trails) dashed under the tool's trail and marks."""
    w, h = marks.size_px
    img = np.full((h, w, 3), BACKGROUND, np.uint8)  # BGR
    for a, b in marks.stick:
        cv2.line(img, _sub_px(a), _sub_px(b), bgr(LIGHT_GREY), 6, cv2.LINE_AA, SHIFT)
    for path_px, color in under:
        draw_path(img, path_px, color, 1, UNDER_DASH_PX)
    draw_path(img, marks.trail_px, TRAIL)
    if marks.S_px is not None:
        s_px = marks.S_px
        cv2.circle(img, _sub_px(s_px), 11 * SUB, DESIRED, 2, cv2.LINE_AA, SHIFT)
        draw_text(img, "S", (int(s_px[0]) - 28, int(s_px[1]) - 12), DESIRED, 0.6, 2)
    if marks.S_believed_px is not None:
        c = _sub_px(marks.S_believed_px)
        r = 8 * SUB
        cv2.line(img, (c[0] - r, c[1] - r), (c[0] + r, c[1] + r), ERROR, 2, cv2.LINE_AA,
                 SHIFT)  # fmt: skip
        cv2.line(img, (c[0] - r, c[1] + r), (c[0] + r, c[1] - r), ERROR, 2, cv2.LINE_AA,
                 SHIFT)  # fmt: skip
    if marks.P_px is not None:
        draw_dots(img, marks.P_px[None], CURRENT, 6)
    legend = [("S: green ring", DESIRED), ("tool point P: orange", CURRENT)]
    if marks.eol:
        legend.append(("S as the EOL controller believes: red x", ERROR))
    legend.append(("fixed camera", bgr(CAPTION_ON_DARK)))
    for i, (label, color) in enumerate(reversed(legend)):
        draw_text(img, label, (10, h - 14 - 22 * i), color, 0.55)
    if marks.message:
        draw_message(img, marks.message)
    return np.ascontiguousarray(img[:, :, ::-1])


def fixed_camera_image(run: ArchitectureRun) -> np.ndarray:
    """The fixed camera's image of a point-task run (RGB)."""
    return draw_fixed_camera(fixed_camera_marks(run))
