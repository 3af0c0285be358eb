"""Panels that show a picture from a file, or only say something (OpenCV).

A lesson's panel may show a drawing kept in ``assets/`` (:func:`image_file_rgb`: if the file
is missing, the panel says which and how to make it) or a notice where there is nothing to
show (:func:`notice_image`, e.g. no camera in a task). Colours are named in
:mod:`app.imaging.palette` (RGB).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from app.imaging.annotate import blank_image, draw_text
from app.imaging.palette import DARK_GREY, MISSING, WHITE, Color, bgr

__all__ = ["NoticeLine", "image_file_rgb", "notice_image"]

MISSING_IMAGE_PX = (960, 420)  # (w, h) of the image that stands in for a missing file

# One line of a notice: its text, where its baseline starts [px], its colour (RGB), its
# Hershey font scale and stroke thickness [px].
NoticeLine = tuple[str, tuple[int, int], Color, float, int]


def notice_image(resolution_px: tuple[int, int], background: Color, lines: Sequence[NoticeLine]):
    """An RGB image of one colour (``resolution_px`` is (w, h)) with ``lines`` of text."""
    image = blank_image(resolution_px, background)
    for text, origin_px, color, scale, thickness in lines:
        draw_text(image, text, origin_px, color, scale, thickness)
    return image


def image_file_rgb(path: Path, shown_as: str, remedy: str) -> np.ndarray:
    """The image file at ``path`` as an RGB array; if it cannot be read, a white image that
    says ``missing: <shown_as>`` and, below, ``remedy`` (how to make it)."""
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)  # BGR
    if image is None:
        image = blank_image(MISSING_IMAGE_PX, WHITE)
        draw_text(image, f"missing: {shown_as}", (20, 200), bgr(MISSING), 0.9, 2)
        draw_text(image, remedy, (20, 250), bgr(DARK_GREY), 0.8, 2)
    return np.ascontiguousarray(image[:, :, ::-1])
