"""The images of feature prediction (tutorial VI-C): the camera image with each dot's search
window centred on its prediction, and one window magnified.

Marks: the search window (light blue while the dot is measured in it, dashed violet while the
observer coasts, red once it has given up), the prediction (violet cross: the window's
centre), the measured centroid (orange ring) and the true centre (small green dot). Images
are RGB uint8; pixel coordinates as the trackers' (the centre of the top-left pixel at (0, 0)).
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from app.imaging import palette
from app.imaging.annotate import draw_path, draw_text
from app.imaging.marks import draw_marks

__all__ = ["tracking_image", "window_zoom"]

TRACKING, COASTING, LOST = "tracking", "coasting", "lost"


def _grey_rgb(image: np.ndarray) -> np.ndarray:
    g = np.clip(np.asarray(image, dtype=float), 0.0, 255.0).astype(np.uint8)
    return cv2.cvtColor(g, cv2.COLOR_GRAY2RGB)


def _window_outline(
    img, left: float, top: float, right: float, bottom: float, state: str, thickness: int = 1
):
    """The outline of a window whose pixels' outer edges are at ``left .. right``,
    ``top .. bottom`` in ``img``'s pixel coordinates, drawn on the whole pixels just outside
    them (crisp lines that leave the window's own pixels visible)."""
    a, b = float(np.floor(left)), float(np.floor(top))
    c, d = float(np.ceil(right)), float(np.ceil(bottom))
    corners = np.array([[a, b], [c, b], [c, d], [a, d], [a, b]])
    if state == COASTING:
        draw_path(img, corners, palette.ESTIMATE, 2, dash_px=6.0)
    elif state == LOST:
        draw_path(img, corners, palette.ERROR, 2)
    else:
        draw_path(img, corners, palette.HIGHLIGHT, thickness)


def tracking_image(
    image: np.ndarray,
    truth_px: np.ndarray,
    predicted_px: np.ndarray,
    measured_px: np.ndarray,
    window_px: int,
    states: Sequence[str],
    titles: Sequence[str] = (),
) -> np.ndarray:
    """The grey ``image`` as RGB with, for each dot i, its search window of side
    ``window_px`` centred (to the pixel, as the tracker takes it) on ``predicted_px[i]``, the
    prediction, the measurement (NaN: none) and the truth; ``titles`` at the top left."""
    img = _grey_rgb(image)
    for p, state in zip(np.asarray(predicted_px, float), states, strict=True):
        if not np.all(np.isfinite(p)):
            continue
        x0, y0 = np.round(p - (window_px - 1) / 2.0)  # the tracker's top-left pixel
        _window_outline(img, x0 - 0.5, y0 - 0.5, x0 + window_px - 0.5, y0 + window_px - 0.5,
                        str(state))  # fmt: skip
    draw_marks(img, truth_px, palette.GOAL, "dot", 1.5)
    draw_marks(img, measured_px, palette.CURRENT, "ring", 4.0)
    draw_marks(img, predicted_px, palette.ESTIMATE, "cross", 3.0)
    for i, line in enumerate(titles):
        draw_text(img, line, (10, 22 + 22 * i), palette.INK, 0.55, 1)
    return img


def window_zoom(
    image: np.ndarray,
    predicted_px,
    measured_px,
    truth_px,
    window_px: int,
    state: str,
    scale: int = 8,
    margin_px: int = 4,
) -> np.ndarray:
    """Dot 0's search window and ``margin_px`` around it, magnified ``scale`` times (nearest
    pixel), with the prediction (the window's centre), the measurement and the truth."""
    img = np.asarray(image, dtype=float)
    h, w = img.shape
    p = np.asarray(predicted_px, dtype=float)
    side = window_px + 2 * margin_px
    if not np.all(np.isfinite(p)):
        p = np.array([w / 2.0, h / 2.0])
    x0 = int(np.round(p[0] - (window_px - 1) / 2.0)) - margin_px
    y0 = int(np.round(p[1] - (window_px - 1) / 2.0)) - margin_px
    crop = np.full((side, side), 255.0)
    sx0, sy0 = max(x0, 0), max(y0, 0)
    sx1, sy1 = min(x0 + side, w), min(y0 + side, h)
    if sx1 > sx0 and sy1 > sy0:
        crop[sy0 - y0 : sy1 - y0, sx0 - x0 : sx1 - x0] = img[sy0:sy1, sx0:sx1]
    big = cv2.resize(_grey_rgb(crop), (side * scale, side * scale),
                     interpolation=cv2.INTER_NEAREST)  # fmt: skip
    inner = (margin_px * scale - 0.5, (margin_px + window_px) * scale - 0.5)
    _window_outline(big, inner[0], inner[0], inner[1], inner[1], str(state), 2)

    def local(q):  # image pixel -> the magnified crop (pixel centres at (j + 0.5) scale)
        q = np.asarray(q, dtype=float).reshape(-1, 2)
        return (q - [x0, y0] + 0.5) * scale - 0.5

    draw_marks(big, local(truth_px), palette.GOAL, "dot", 3.0)
    draw_marks(big, local(measured_px), palette.CURRENT, "ring", 7.0)
    draw_marks(big, local(p), palette.ESTIMATE, "cross", 6.0)
    return big
