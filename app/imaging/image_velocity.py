"""Image velocities drawn over a camera image: the one asked for and the one a camera screw
gives (tutorial V-C, eqs 49-52: ``f_dot`` against ``J r_dot``).

Each point's start is a ring; from it, the requested velocity ``f_dot`` (a wide green arrow)
and the achieved ``J r_dot`` (a thin red one), both drawn as ``arrow_s`` seconds of motion; the
points where the camera sees them now are dots. Images are RGB; coordinates are image-plane
metres (u, v) of the camera's intrinsics, drawn in its pixels.
"""

from __future__ import annotations

import cv2
import numpy as np

from app.core.camera import Intrinsics
from app.imaging import palette

__all__ = ["velocity_request_image"]

BACKGROUND = (235, 235, 235)  # a light grey sensor


def _int(p) -> tuple[int, int]:
    return int(round(float(np.clip(p[0], -1e4, 1e4)))), int(round(float(np.clip(p[1], -1e4, 1e4))))


def velocity_request_image(
    intrinsics: Intrinsics,
    start_uv: np.ndarray,
    f_dot: np.ndarray,
    achieved: np.ndarray,
    now_uv: np.ndarray,
    in_front: np.ndarray,
    arrow_s: float,
) -> np.ndarray:
    """The camera image (RGB): ``start_uv`` (N,2) [m] the points where they started (rings),
    ``f_dot`` and ``achieved`` (2N,) [m/s] the requested and achieved image velocities (arrows
    of ``arrow_s`` [s] of motion from the start), ``now_uv`` (N,2) [m] where the camera sees
    the points now (dots, for those ``in_front`` of it)."""
    w, h = intrinsics.resolution_px
    img = np.full((h, w, 3), BACKGROUND[0], np.uint8)
    c = tuple(int(x) for x in intrinsics.principal_point_px)
    cv2.line(img, (c[0] - 10, c[1]), (c[0] + 10, c[1]), palette.MID_GREY, 1)
    cv2.line(img, (c[0], c[1] - 10), (c[0], c[1] + 10), palette.MID_GREY, 1)
    start = intrinsics.image_to_px(start_uv)
    arrows = ((f_dot, palette.REQUESTED_VELOCITY, 6), (achieved, palette.ACHIEVED_VELOCITY, 2))
    for vel, color, width in arrows:
        ends = intrinsics.image_to_px(start_uv + arrow_s * vel.reshape(-1, 2))
        for a, b in zip(start, ends, strict=True):
            cv2.arrowedLine(img, _int(a), _int(b), color, width, cv2.LINE_AA, tipLength=0.2)
    for q in start:
        cv2.circle(img, _int(q), 9, palette.DARK_GREY, 1, cv2.LINE_AA)
    for q, front in zip(intrinsics.image_to_px(now_uv), in_front, strict=True):
        if front and np.all(np.isfinite(q)):
            cv2.circle(img, _int(q), 5, palette.SCENE_POINT, -1, cv2.LINE_AA)
    return img
