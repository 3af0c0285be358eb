"""Drawings on synthetic camera images (OpenCV): a blank sensor, wire frames, segments, paths
(solid or dashed), dots, a cross and text, all anti-aliased.

Pixel coordinates are OpenCV's (the centre of pixel (i, j) is at (i, j)); points given as
floats are drawn with sub-pixel precision (:data:`SHIFT` fractional bits) unless said
otherwise. Colours are in the image's own channel order (the caller's RGB or BGR; see
:func:`app.imaging.palette.bgr`). Every function draws in place.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import cv2
import numpy as np

__all__ = [
    "blank_image",
    "draw_cross",
    "draw_dots",
    "draw_edges",
    "draw_path",
    "draw_principal_point",
    "draw_segments",
    "draw_text",
    "draw_titles",
    "gray_to_bgr",
]

SHIFT = 4  # fractional bits of OpenCV's sub-pixel drawing
SUB = 1 << SHIFT
FONT = cv2.FONT_HERSHEY_SIMPLEX
FAR_PX = 1e5  # [px] points farther than this from the origin are not drawn (int32 overflow)
Color = tuple[int, int, int]


def _sub_px(p) -> tuple[int, int]:
    """A point [px] in OpenCV's fixed-point coordinates (``SHIFT`` fractional bits)."""
    return (int(round(p[0] * SUB)), int(round(p[1] * SUB)))


def blank_image(resolution_px: tuple[int, int], color: Color) -> np.ndarray:
    """A (h, w, 3) uint8 image of one colour; ``resolution_px`` is (w, h)."""
    w, h = resolution_px
    image = np.empty((h, w, 3), np.uint8)
    image[:] = color
    return image


def draw_principal_point(image: np.ndarray, principal_point_px, color: Color, half_px=12) -> None:
    """A thin upright cross of half-width ``half_px`` [px] at the principal point (whole
    pixels: the coordinates are truncated)."""
    cx, cy = (int(v) for v in principal_point_px)
    cv2.line(image, (cx - half_px, cy), (cx + half_px, cy), color, 1, cv2.LINE_AA)
    cv2.line(image, (cx, cy - half_px), (cx, cy + half_px), color, 1, cv2.LINE_AA)


def draw_edges(
    image: np.ndarray,
    points_px: np.ndarray,
    edges: Iterable[tuple[int, int]],
    color: Color,
    thickness: int = 1,
) -> None:
    """A wire frame: the segment between ``points_px[i]`` and ``points_px[j]`` for every edge
    ``(i, j)``."""
    for i, j in edges:
        cv2.line(
            image, _sub_px(points_px[i]), _sub_px(points_px[j]), color, thickness,
            cv2.LINE_AA, SHIFT,
        )  # fmt: skip


def draw_segments(
    image: np.ndarray,
    starts_px: np.ndarray,
    ends_px: np.ndarray,
    color: Color,
    thickness: int = 1,
    subpixel: bool = True,
) -> None:
    """One segment from each start to its end (N,2) [px]; ``subpixel=False`` rounds both
    ends to whole pixels first."""
    for p, q in zip(np.asarray(starts_px), np.asarray(ends_px), strict=True):
        if subpixel:
            cv2.line(image, _sub_px(p), _sub_px(q), color, thickness, cv2.LINE_AA, SHIFT)
        else:
            a = tuple(np.round(p).astype(int).tolist())
            b = tuple(np.round(q).astype(int).tolist())
            cv2.line(image, a, b, color, thickness, cv2.LINE_AA)


def draw_path(
    image: np.ndarray,
    points_px: np.ndarray,
    color: Color,
    thickness: int = 1,
    dash_px: float | None = None,
) -> None:
    """The path through ``points_px`` (M,2) [px], in order; non-finite and far points
    (beyond :data:`FAR_PX`) are left out. ``dash_px``: dashes and gaps of this length along
    the path (a resampling every third of a dash, in one OpenCV call); None: solid."""
    path = np.asarray(points_px, dtype=float).reshape(-1, 2)
    path = path[np.all(np.isfinite(path), axis=1) & np.all(np.abs(path) < FAR_PX, axis=1)]
    if len(path) < 2:
        return
    if dash_px is None:
        poly = np.round(path * SUB).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(image, [poly], False, color, thickness, cv2.LINE_AA, SHIFT)
        return
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])  # [px]
    s = np.arange(0.0, arc[-1], dash_px / 3.0)
    if len(s) < 2:
        return
    q = np.column_stack([np.interp(s, arc, path[:, 0]), np.interp(s, arc, path[:, 1])])
    on = (np.floor(s[:-1] / dash_px) % 2) == 0  # segment j starts in a dash, not a gap
    pieces = np.round(np.stack([q[:-1][on], q[1:][on]], axis=1) * SUB).astype(np.int32)
    if len(pieces):
        cv2.polylines(image, list(pieces), False, color, thickness, cv2.LINE_AA, SHIFT)


def draw_dots(image: np.ndarray, points_px: np.ndarray, color: Color, radius_px: float) -> None:
    """Filled discs of ``radius_px`` [px] at ``points_px`` (N,2)."""
    radius = int(round(radius_px * SUB))
    for p in np.asarray(points_px, dtype=float).reshape(-1, 2):
        cv2.circle(image, _sub_px(p), radius, color, -1, cv2.LINE_AA, SHIFT)


def draw_cross(
    image: np.ndarray, point_px, color: Color, size_px: int = 16, thickness: int = 2
) -> None:
    """OpenCV's upright cross marker of ``size_px`` at ``point_px`` (truncated to a pixel)."""
    at = (int(point_px[0]), int(point_px[1]))
    cv2.drawMarker(image, at, color, cv2.MARKER_CROSS, size_px, thickness)


def draw_text(
    image: np.ndarray,
    text: str,
    origin_px: tuple[int, int],
    color: Color,
    scale: float = 0.5,
    thickness: int = 1,
) -> None:
    """``text`` in the Hershey simplex font, its baseline starting at ``origin_px``."""
    cv2.putText(image, text, origin_px, FONT, scale, color, thickness, cv2.LINE_AA)


def draw_titles(image: np.ndarray, lines: Sequence[tuple[str, Color]]) -> None:
    """Title lines ``(text, colour)`` stacked at the top left, legible at panel size."""
    for i, (line, color) in enumerate(lines):
        draw_text(image, line, (12, 36 + 36 * i), color, 0.95, 2)


def gray_to_bgr(image_gray: np.ndarray) -> np.ndarray:
    """A grey image as a three-channel one (to draw colours on)."""
    return cv2.cvtColor(image_gray, cv2.COLOR_GRAY2BGR)
