"""Strokes drawn on synthetic images (OpenCV, sub-pixel and anti-aliased): polylines through
image points and arrows between two of them.

Pixel coordinates are OpenCV's (the centre of pixel (i, j) is at (i, j)); colours are in the
image's own channel order.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["draw_arrow", "draw_polyline"]

SHIFT = 4  # fractional bits of OpenCV's sub-pixel drawing
SUB = 1 << SHIFT
FAR_PX = 1e5  # a polyline with a point farther than this (a point near the camera plane) is skipped


def draw_polyline(
    image: np.ndarray,
    points_px,
    color: tuple[int, int, int],
    thickness: int = 1,
    closed: bool = False,
) -> None:
    """The polyline through ``points_px`` (N,2), in place; nothing if a point is not finite
    or is farther than :data:`FAR_PX` from the pixel origin."""
    p = np.asarray(points_px, dtype=float)
    if not np.all(np.isfinite(p)) or np.abs(p).max() > FAR_PX:
        return
    poly = np.round(p * SUB).astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(image, [poly], closed, color, thickness, cv2.LINE_AA, SHIFT)


def draw_arrow(
    image: np.ndarray,
    start_px,
    end_px,
    color: tuple[int, int, int],
    thickness: int = 2,
    tip: float = 0.2,  # the head's length, as a fraction of the arrow's
) -> None:
    """An arrow from ``start_px`` to ``end_px`` (2,), in place; nothing if either is not finite."""
    ends = np.array([start_px, end_px], dtype=float)
    if not np.all(np.isfinite(ends)):
        return
    a, b = (tuple(int(round(c * SUB)) for c in q) for q in ends)
    cv2.arrowedLine(image, a, b, color, thickness, cv2.LINE_AA, SHIFT, tip)
