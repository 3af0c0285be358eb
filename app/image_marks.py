"""Marks drawn on synthetic images (OpenCV, sub-pixel and anti-aliased): dots, rings and
crosses at image points, and whole image lines given in homogeneous pixel coordinates.

Pixel coordinates are OpenCV's: the centre of pixel (i, j) is at (i, j). Colours are in the
image's own channel order (the caller's RGB or BGR).
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["draw_image_line", "draw_marks"]

SHIFT = 4  # fractional bits of OpenCV's sub-pixel drawing
SUB = 1 << SHIFT


def draw_marks(
    image_bgr: np.ndarray,
    points_px: np.ndarray,
    color: tuple[int, int, int],
    style: str = "dot",
    size_px: float = 3.0,
) -> None:
    """Marks at ``points_px`` (N,2) on ``image_bgr``, in place: "dot", "ring" or "cross".

    Non-finite points and points far outside the image are skipped.
    """
    h, w = image_bgr.shape[:2]
    r = int(round(size_px * SUB))
    for x, y in np.asarray(points_px, dtype=float).reshape(-1, 2):
        if not (np.isfinite(x) and np.isfinite(y)) or not (-w < x < 2 * w and -h < y < 2 * h):
            continue
        c = (int(round(x * SUB)), int(round(y * SUB)))
        if style == "dot":
            cv2.circle(image_bgr, c, r, color, -1, cv2.LINE_AA, SHIFT)
        elif style == "ring":
            cv2.circle(image_bgr, c, r, color, 1, cv2.LINE_AA, SHIFT)
        else:
            cv2.line(image_bgr, (c[0] - r, c[1] - r), (c[0] + r, c[1] + r), color, 1,
                     cv2.LINE_AA, SHIFT)  # fmt: skip
            cv2.line(image_bgr, (c[0] - r, c[1] + r), (c[0] + r, c[1] - r), color, 1,
                     cv2.LINE_AA, SHIFT)  # fmt: skip


def draw_image_line(
    image: np.ndarray, line_px, color: tuple[int, int, int], thickness: int = 1
) -> bool:
    """The whole line ``a x + b y + c = 0`` (``line_px = (a, b, c)``, pixels) across
    ``image``, in place; False (nothing drawn) when it misses the image or is undefined."""
    a, b, c = (float(x) for x in line_px)
    norm = np.hypot(a, b)
    if not (np.isfinite(norm) and np.isfinite(c)) or norm < 1e-12:
        return False
    a, b, c = a / norm, b / norm, c / norm
    h, w = image.shape[:2]
    if abs(c) > 2.0 * (w + h):
        return False  # farther from the pixel origin than any pixel
    x0, y0 = -a * c, -b * c  # the line's point nearest the pixel origin
    reach = 4.0 * (w + h)
    p = np.array([x0 - b * reach, y0 + a * reach])
    q = np.array([x0 + b * reach, y0 - a * reach])
    inside, p1, p2 = cv2.clipLine(
        (0, 0, w * SUB, h * SUB),
        tuple(np.round(p * SUB).astype(int)),
        tuple(np.round(q * SUB).astype(int)),
    )
    if not inside:
        return False
    cv2.line(image, p1, p2, color, thickness, cv2.LINE_AA, SHIFT)
    return True
