"""Acquisition windows, eq (60): a small image related to a larger one by a mapping.

``W(x; c, A) = I(c + A x)``: window coordinates ``x = [u, v]`` are centred (``x = 0`` at the
window's centre, pixel pitch 1), ``c`` is the window's centre in the image and ``A`` its 2x2
linear part: the rotation ``R(theta)`` of eq (60) for an edge window, a general affine matrix for
an SSD window. Image coordinates: x right, y down, (0, 0) the centre of the top-left pixel. The
image is sampled bilinearly in float64 (no fixed-point weights: OpenCV's remap rounds positions
to 1/32 px), and every window says which of its pixels lay inside the image.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Window", "acquire", "grid", "rotation", "sample"]


def rotation(theta: float) -> np.ndarray:
    """``R(theta)`` of eq (60) [rad]: a window's u axis at angle theta from the image's x axis
    (y down, so a positive theta turns clockwise on screen)."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def grid(height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Window coordinates ``(u, v)`` of a ``height x width`` window, each (height, width):
    ``u = j - (width - 1) / 2``, ``v = i - (height - 1) / 2`` for pixel (row i, column j)."""
    u = np.arange(width, dtype=float) - (width - 1) / 2.0
    v = np.arange(height, dtype=float) - (height - 1) / 2.0
    return np.meshgrid(u, v)


@dataclass
class Window:
    """An acquired window: ``pixels`` (h, w) float64, ``inside`` (h, w) bool (the sample lay
    within the image; outside pixels hold the nearest border value), and the mapping."""

    pixels: np.ndarray
    inside: np.ndarray
    centre: np.ndarray  # c [px]
    linear: np.ndarray  # A (2x2)

    @property
    def fraction_inside(self) -> float:
        return float(self.inside.mean())


def acquire(
    image: np.ndarray, centre, shape: tuple[int, int], linear: np.ndarray | None = None
) -> Window:
    """The window of ``shape = (height, width)`` at ``centre`` (x, y) [px] with linear part
    ``linear`` (identity if None): ``W(x) = I(c + A x)``, eq (60), bilinear."""
    img = np.asarray(image)
    if img.ndim != 2:
        raise ValueError(f"acquire: a grey image (2D) is expected, got shape {img.shape}")
    A = np.eye(2) if linear is None else np.asarray(linear, dtype=float)
    c = np.asarray(centre, dtype=float).reshape(2)
    u, v = grid(*shape)
    x = c[0] + A[0, 0] * u + A[0, 1] * v
    y = c[1] + A[1, 0] * u + A[1, 1] * v
    return Window(sample(img, x, y), _inside(img, x, y), c, A)


def _inside(img: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    h, w = img.shape
    return (x >= 0) & (x <= w - 1) & (y >= 0) & (y <= h - 1)


def sample(img: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear samples of ``img`` at (x, y) [px] (any equal shapes); positions outside the
    image take the nearest border value."""
    h, w = img.shape
    x = np.clip(x, 0.0, w - 1.0)
    y = np.clip(y, 0.0, h - 1.0)
    x0 = np.minimum(np.floor(x).astype(np.intp), max(w - 2, 0))
    y0 = np.minimum(np.floor(y).astype(np.intp), max(h - 2, 0))
    fx, fy = x - x0, y - y0
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)

    def at(rows, cols):  # the neighbours, in float64 (only they are converted)
        return img[rows, cols].astype(np.float64, copy=False)

    top = at(y0, x0) * (1.0 - fx) + at(y0, x1) * fx
    bottom = at(y1, x0) * (1.0 - fx) + at(y1, x1) * fx
    return top * (1.0 - fy) + bottom * fy
