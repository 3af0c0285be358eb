"""A planar target whose texture has a dark circular opening at its centre (tutorial IV-C-1a:
a circle of known diameter, whose image is an ellipse); lesson 4c's plate."""

from __future__ import annotations

import functools

import cv2
import numpy as np

from app.core.camera import Intrinsics
from app.imaging.palette import PLATE_OPENING, bgr
from app.imaging.render import TargetRenderer

__all__ = ["renderer_with_opening"]

SUPERSAMPLE = 16  # sub-pixel steps of the disc's centre and radius (4 fractional bits)


@functools.cache
def renderer_with_opening(
    intrinsics: Intrinsics, dots_m: tuple, plane_side_m: float, radius_m: float
) -> TargetRenderer:
    """The target (its dots ``dots_m``, a tuple of (x, y, z) rows on a plane of side
    ``plane_side_m``) for a camera with ``intrinsics``, with a dark disc of radius
    ``radius_m`` drawn into its texture at the plane's centre. Cached: the texture is
    read-only."""
    renderer = TargetRenderer(intrinsics, np.array(dots_m), plane_side_m)
    n = renderer.texture.shape[0]
    centre = int(round((n / 2.0 - 0.5) * SUPERSAMPLE))
    radius = int(round(radius_m * n / plane_side_m * SUPERSAMPLE))
    cv2.circle(renderer.texture, (centre, centre), radius, bgr(PLATE_OPENING), -1, cv2.LINE_AA, 4)
    renderer.texture.flags.writeable = False
    return renderer
