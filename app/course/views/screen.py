"""A lesson's camera image as a screen standing in the 3D view, for the image-plane lessons of
Section VI that have no 3D scene of their own: the middle of the page shows the image large
instead of an empty floor (the figure column keeps it too, with the other panels)."""

from __future__ import annotations

import numpy as np

from app.course.view import TexturedPlane

__all__ = ["SCREEN_VIEWPOINT", "screen"]

SCREEN_WIDTH_M = 0.64  # the image's width in the 3D view [m]
SCREEN_POSE = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0], [0, -1.0, 0, 0.4], [0, 0, 0, 1.0]])
"""Upright in the world's xz-plane, facing -y, its centre 0.4 m above the floor."""
SCREEN_VIEWPOINT = ((0.0, -0.62, 0.42), (0.0, 0.0, 0.4))  # a lesson's viewpoint: in front of it
BAND_GREY = 30  # the bands that pad the image to a square


def screen(rgb: np.ndarray, name: str = "camera image") -> TexturedPlane:
    """The RGB image on the screen (padded to the square a textured plane is, centred)."""
    h, w = rgb.shape[:2]
    side = max(h, w)
    square = np.full((side, side, 3), BAND_GREY, np.uint8)
    top, left = (side - h) // 2, (side - w) // 2
    square[top : top + h, left : left + w] = rgb
    return TexturedPlane(name, SCREEN_POSE, square, SCREEN_WIDTH_M * side / w)
