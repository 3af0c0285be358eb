"""The columns of the point Jacobian (47) drawn as image velocity fields (Section V-B, eqs 47-48).

Column j of (47) at every point of a grid over the sensor (a fronto-parallel plane of points at
one depth z, :func:`app.core.jacobian_fields.column_fields`) is drawn as arrows: each arrow is
the image displacement in ``display_s`` of a unit motion (1 m/s or 1 rad/s) along degree of
freedom j. Over it: the main point with its own column (a thicker arrow) and the other points
of the stack (48). Images are RGB, pixels as OpenCV's (the centre of pixel (i, j) at (i, j)).
"""

from __future__ import annotations

import cv2
import numpy as np

from app.core.camera import Intrinsics
from app.core.jacobian_fields import COLUMN_NAMES, column_fields, image_grid
from app.imaging import palette

__all__ = ["field_image", "field_mosaic"]

SHIFT = 4  # fractional bits of OpenCV's sub-pixel drawing
SUB = 1 << SHIFT
CENTRE_MARK = (190, 190, 190)  # the principal point's cross: a light grey


def _pt(p) -> tuple[int, int]:
    return (int(round(p[0] * SUB)), int(round(p[1] * SUB)))


def _arrow(image, start, end, color, thickness=1) -> None:
    length = float(np.hypot(*(np.asarray(end) - start)))
    tip = min(0.3, 6.0 / length) if length > 1e-9 else 0.0
    cv2.arrowedLine(image, _pt(start), _pt(end), color, thickness, cv2.LINE_AA, SHIFT, tip)


def field_image(
    intrinsics: Intrinsics,
    uv: np.ndarray,
    depth_m: float,
    in_image: np.ndarray,
    J_main: np.ndarray,
    sign: float,
    column: int,
    *,
    grid: tuple[int, int],
    display_s: float,
    scale: float = 1.0,
) -> np.ndarray:
    """Column ``column`` of the Jacobian as a velocity field (RGB, the sensor's size times
    ``scale``).

    ``uv`` (n,2) [m]: the image-plane points of the stack (48), the first the main point;
    ``depth_m``: the depth of the field's plane (the main point's z); ``in_image`` (n,): which
    points are drawn; ``J_main`` (2,6): the main point's Jacobian, (47) times ``sign`` (+1 a
    moving point, -1 a moving camera); ``grid`` (nx, ny) arrows; ``display_s`` [s]: an arrow
    is the image displacement in this time of a unit motion.
    """
    w, h = intrinsics.resolution_px
    W, H = int(round(w * scale)), int(round(h * scale))
    image = np.empty((H, W, 3), np.uint8)
    image[:] = palette.PAPER
    half = np.asarray(intrinsics.resolution_px) * np.asarray(intrinsics.pixel_size_m) / 2.0
    points = image_grid(half[0], half[1], *grid)
    fields = column_fields(points, depth_m, intrinsics.focal_m, sign)
    px_per_m = 1.0 / np.asarray(intrinsics.pixel_size_m)
    starts = intrinsics.image_to_px(points) * scale
    ends = starts + fields[column] * display_s * px_per_m * scale
    for s, e in zip(starts, ends, strict=True):
        _arrow(image, s, e, palette.FIELD)
    cx, cy = np.asarray(intrinsics.principal_point_px) * scale
    cv2.drawMarker(image, (int(cx), int(cy)), CENTRE_MARK, cv2.MARKER_CROSS, 14, 1)
    px = intrinsics.image_to_px(uv) * scale
    for i in range(1, len(px)):
        if in_image[i]:
            cv2.circle(image, _pt(px[i]), 4 * SUB, palette.STACKED_POINT, -1, cv2.LINE_AA, SHIFT)
    if in_image[0]:
        end = px[0] + J_main[:, column] * display_s * px_per_m * scale
        _arrow(image, px[0], end, palette.ERROR, 2)
        cv2.circle(image, _pt(px[0]), 5 * SUB, palette.ERROR, -1, cv2.LINE_AA, SHIFT)
    label = f"column {COLUMN_NAMES[column]}"
    font, font_scale = cv2.FONT_HERSHEY_SIMPLEX, 0.9 * max(scale, 0.6)
    (tw, th), _ = cv2.getTextSize(label, font, font_scale, 2)
    cv2.rectangle(image, (4, 4), (16 + tw, 14 + th), palette.PAPER, -1)
    cv2.putText(image, label, (10, 8 + th), font, font_scale, palette.DARK_GREY, 2, cv2.LINE_AA)
    cv2.rectangle(image, (0, 0), (W - 1, H - 1), palette.LIGHT_GREY, 1)
    return image


def field_mosaic(
    intrinsics: Intrinsics,
    uv: np.ndarray,
    depth_m: float,
    in_image: np.ndarray,
    J_main: np.ndarray,
    sign: float,
    *,
    grid: tuple[int, int],
    display_s: float,
) -> np.ndarray:
    """The six fields of :func:`field_image` at half size as a 2 x 3 mosaic (translations on
    top, rotations below)."""
    tiles = [
        field_image(intrinsics, uv, depth_m, in_image, J_main, sign, j, grid=grid,
                    display_s=display_s, scale=0.5)
        for j in range(6)
    ]  # fmt: skip
    return np.vstack([np.hstack(tiles[:3]), np.hstack(tiles[3:])])
