"""Tracks drawn on a frame (``vservo track --draw DIR``): windows, segments, sites, dots and
the trail of what was tracked, on the frame as read.

A :class:`Canvas` holds the frame as a BGR uint8 image, enlarged by a whole factor (nearest
neighbour) when it is small, so that sub-pixel marks stay legible; every point given to it is
in the frame's pixel coordinates (x right, y down, (0, 0) the centre of the top-left pixel) and
mapped to the enlarged image as ``x' = s x + (s - 1) / 2``.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from app.imaging import annotate
from app.imaging.palette import bgr

__all__ = ["Canvas", "to_bgr8"]

MIN_WIDTH_PX = 480  # a frame narrower than this is enlarged by a whole factor
MAX_SCALE = 4


def to_bgr8(frame: np.ndarray) -> np.ndarray:
    """A frame as read (grey or BGR/BGRA; uint8, uint16 or float on 0-255) as BGR uint8."""
    img = np.asarray(frame)
    if img.dtype == np.uint16:
        img = (img / 257.0).round()
    if img.dtype != np.uint8:
        img = np.clip(np.asarray(img, dtype=float), 0, 255).round().astype(np.uint8)
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if img.ndim == 2:
        return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    if img.shape[2] == 4:
        return cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    return img.copy()


class Canvas:
    """A frame to draw tracks on; colours are RGB (the palette's), drawn in BGR."""

    def __init__(self, frame: np.ndarray, min_width_px: int = MIN_WIDTH_PX):
        base = to_bgr8(frame)
        h, w = base.shape[:2]
        self.scale = int(min(MAX_SCALE, max(1, -(-min_width_px // max(w, 1)))))
        if self.scale > 1:
            base = cv2.resize(base, (w * self.scale, h * self.scale),
                              interpolation=cv2.INTER_NEAREST)  # fmt: skip
        self.image = base

    def to_px(self, points) -> np.ndarray:
        """Frame coordinates (..., 2) [px] to the canvas's."""
        s = self.scale
        return np.asarray(points, dtype=float) * s + (s - 1) / 2.0

    def path(self, points, color, thickness: int = 1, closed: bool = False) -> None:
        """The path through ``points`` (M,2) (non-finite points left out)."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        p = p[np.all(np.isfinite(p), axis=1)]
        if closed and len(p) > 2:
            p = np.vstack([p, p[:1]])
        annotate.draw_path(self.image, self.to_px(p), bgr(color), thickness)

    def quad(self, corners, color, thickness: int = 1) -> None:
        """A closed outline through ``corners`` (4,2) (a window's corners, in order)."""
        self.path(corners, color, thickness, closed=True)

    def segment(self, p, q, color, thickness: int = 2) -> None:
        if np.all(np.isfinite(p)) and np.all(np.isfinite(q)):
            annotate.draw_segments(self.image, self.to_px([p]), self.to_px([q]), bgr(color),
                                   thickness)  # fmt: skip

    def dots(self, points, color, radius_px: float = 2.5) -> None:
        """Filled discs of ``radius_px`` [canvas px] at ``points`` (N,2) (finite ones)."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        p = p[np.all(np.isfinite(p), axis=1)]
        annotate.draw_dots(self.image, self.to_px(p), bgr(color), radius_px)

    def cross(self, point, color, size_px: int = 9, thickness: int = 1) -> None:
        """A diagonal cross of ``size_px`` [canvas px] centred on ``point`` (sub-pixel)."""
        if not np.all(np.isfinite(point)):
            return
        c = self.to_px(point)
        d = size_px / 2.0
        for a, b in (((-d, -d), (d, d)), ((-d, d), (d, -d))):
            annotate.draw_segments(self.image, [c + a], [c + b], bgr(color), thickness)

    def text(self, lines: list[str], color, paper) -> None:
        """Lines of text at the top left, on a box of ``paper`` so they read on any frame."""
        scale, height = 0.5, 18
        width = max((cv2.getTextSize(t, annotate.FONT, scale, 1)[0][0] for t in lines), default=0)
        box = (4, 4, width + 12, height * len(lines) + 8)
        cv2.rectangle(self.image, box[:2], (box[0] + box[2], box[1] + box[3]), bgr(paper), -1)
        for i, line in enumerate(lines):
            annotate.draw_text(self.image, line, (10, 4 + height * (i + 1)), bgr(color), scale)

    def save(self, path: str | Path) -> Path:
        """Write the canvas as a PNG; OSError if it cannot be written."""
        path = Path(path)
        ok, data = cv2.imencode(".png", self.image, [cv2.IMWRITE_PNG_COMPRESSION, 6])
        if not ok:
            raise OSError(f"cannot encode {path.name} as a PNG")
        path.write_bytes(data.tobytes())
        return path
