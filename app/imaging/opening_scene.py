"""Images of a circular opening seen by a moving camera, with the truth exactly known (tutorial
VI-D's example: "a visual servoing task relies on tracking the image of a circular opening").

The opening projects to an ellipse; here it is drawn in the image directly, so its centre,
semi-axes and angle are known to the last digit: centre on a slow Lissajous path, the axes
breathing as the camera tilts and nears, the major axis turning. Each pixel's grey level is
the covered fraction of it (``SUPERSAMPLE`` x ``SUPERSAMPLE`` samples per pixel in the
ellipse's bounding box, exact elsewhere), between the opening's level and the surround's.

The conditions of VI-D, each a function of time so a tracker meets them one after another:

* **light**: the ambient illumination ``I' = a(t) I + b(t)`` (``light_swing``: 0 steady, 1 the
  gain swings between 0.4 and 1.6 over ``LIGHT_PERIOD_S``): the opening and its surround keep
  their brightness *ratio*;
* **background**: the surround is a textured surface that slides past the opening
  (``clutter``: the texture's contrast as a fraction of the surround's level, moving at
  ``CLUTTER_SPEED`` px/s): what is around the opening changes, its edge does not;
* **contrast**: the opening's level relative to its surround (1: black on light; near 0: a
  faint opening);
* **noise**: Gaussian sensor noise [grey levels]; **occluder**: a bar that crosses the image
  at ``occluder_speed_px_s``, covering the opening for a while.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from app.core.feature_params import Ellipse

__all__ = ["OpeningConditions", "OpeningScene", "opening_at"]

SIZE = (240, 320)  # (height, width) of the image [px]
SUPERSAMPLE = 6  # samples per pixel side on the ellipse's edge
SURROUND = 150.0  # the surround's grey level (before the light): 1.6 x 150 - 20 stays below 255
LIGHT_PERIOD_S = 4.0  # the light's swing period [s]
CLUTTER_SPEED = 40.0  # how fast the surround's texture slides [px/s]
OCCLUDER_GREY = 60.0  # a dark bar (a cable, a finger): darker than the threshold
OCCLUDER_WIDTH_PX = 26.0


@dataclass(frozen=True)
class OpeningConditions:
    """What the camera meets (module doc); the default: steady light, a plain surround."""

    light_swing: float = 0.0  # 0: steady; 1: the light's gain swings 0.4-1.6 [fraction]
    clutter: float = 0.0  # the surround's texture contrast [fraction of its level]
    contrast: float = 0.85  # (surround - opening) / surround [fraction]
    noise: float = 0.0  # std of the sensor noise [grey levels]
    occluder_speed_px_s: float = 0.0  # 0: no occluder; else the bar's speed across [px/s]
    speed: float = 1.0  # how fast the opening moves (1: the lesson's path) [factor]


def opening_at(t: float, speed: float = 1.0) -> Ellipse:
    """The opening's image at time ``t`` [s]: centre, semi-axes [px] and angle [rad]."""
    s = speed * t
    h, w = SIZE
    cx = w / 2.0 + 70.0 * np.sin(0.35 * s)
    cy = h / 2.0 + 45.0 * np.sin(0.5 * s + 0.6)
    a = 30.0 + 5.0 * np.sin(0.23 * s)
    b = a * (0.72 + 0.12 * np.sin(0.31 * s + 1.0))
    angle = 0.4 + 0.25 * np.sin(0.17 * s)
    return Ellipse(np.array([cx, cy]), float(a), float(b), float(angle))


def _coverage(ellipse: Ellipse, shape: tuple[int, int]) -> tuple[np.ndarray, tuple[slice, slice]]:
    """The fraction of each pixel the ellipse covers, in its bounding box (and the box): 1 or
    0 where the pixel is wholly in or out, ``SUPERSAMPLE`` x ``SUPERSAMPLE`` samples on the
    boundary's band (the pixels within 1 px of it)."""
    h, w = shape
    r = ellipse.a + 2.0
    cx, cy = ellipse.centre
    x0, x1 = max(int(np.floor(cx - r)), 0), min(int(np.ceil(cx + r)) + 1, w)
    y0, y1 = max(int(np.floor(cy - r)), 0), min(int(np.ceil(cy + r)) + 1, h)
    if x1 <= x0 or y1 <= y0:
        return np.zeros((0, 0)), (slice(0, 0), slice(0, 0))
    c, s = np.cos(ellipse.phi), np.sin(ellipse.phi)

    def radius(x, y):  # the ellipse's "radius" of points: < 1 inside
        u, v = c * (x - cx) + s * (y - cy), -s * (x - cx) + c * (y - cy)
        return np.sqrt((u / ellipse.a) ** 2 + (v / ellipse.b) ** 2)

    X, Y = np.meshgrid(np.arange(x0, x1, dtype=float), np.arange(y0, y1, dtype=float))
    rho = radius(X, Y)
    cover = (rho < 1.0).astype(float)
    band = np.abs(rho - 1.0) * ellipse.b < 1.0  # within about a pixel of the boundary
    n = SUPERSAMPLE
    offsets = (np.arange(n) + 0.5) / n - 0.5
    du, dv = (a.ravel() for a in np.meshgrid(offsets, offsets))
    bx, by = X[band][:, None] + du[None, :], Y[band][:, None] + dv[None, :]
    cover[band] = (radius(bx, by) < 1.0).mean(axis=1)
    return cover, (slice(y0, y1), slice(x0, x1))


def _clutter_texture(seed: int = 7) -> np.ndarray:
    """A smooth random texture (values about -1 to 1), wider than the image so it can slide."""
    rng = np.random.default_rng(seed)
    h, w = SIZE
    noise = rng.normal(0.0, 1.0, (h, 3 * w)).astype(np.float32)
    smooth = cv2.GaussianBlur(noise, (0, 0), 6.0)
    return smooth / (3.0 * float(smooth.std()))


class OpeningScene:
    """The sequence of images of the opening: :meth:`image` at time ``t`` [s] (grey, float64,
    0-255 before clipping: as a camera's 8 bits, rounded) and :meth:`truth`."""

    def __init__(self, seed: int = 0):
        self.seed = seed
        self.texture = _clutter_texture()

    def truth(self, t: float, conditions: OpeningConditions) -> Ellipse:
        return opening_at(t, conditions.speed)

    def light(self, t: float, conditions: OpeningConditions) -> tuple[float, float]:
        """The light's gain and offset ``(a, b)`` at ``t``: ``I' = a I + b``."""
        swing = conditions.light_swing
        gain = 1.0 + 0.6 * swing * np.sin(2.0 * np.pi * t / LIGHT_PERIOD_S)
        return float(gain), float(-20.0 * swing * np.sin(2.0 * np.pi * t / LIGHT_PERIOD_S + 1.0))

    def occluder_x(self, t: float, conditions: OpeningConditions) -> float | None:
        """The bar's centre [px] at ``t`` (None: no bar): it enters at the left at t = 0."""
        if conditions.occluder_speed_px_s <= 0:
            return None
        return -OCCLUDER_WIDTH_PX + conditions.occluder_speed_px_s * t

    def image(self, t: float, conditions: OpeningConditions, k: int = 0) -> np.ndarray:
        """The camera image at ``t`` (frame ``k`` seeds its noise)."""
        h, w = SIZE
        surround = np.full((h, w), SURROUND, np.float64)
        if conditions.clutter > 0:
            shift = int(round(CLUTTER_SPEED * t)) % w
            surround *= 1.0 + conditions.clutter * self.texture[:, shift : shift + w]
        opening = SURROUND * (1.0 - conditions.contrast)
        cover, box = _coverage(self.truth(t, conditions), (h, w))
        if cover.size:
            surround[box] = surround[box] * (1.0 - cover) + opening * cover
        gain, offset = self.light(t, conditions)
        image = gain * surround + offset
        bar = self.occluder_x(t, conditions)
        if bar is not None:
            left, right = bar - OCCLUDER_WIDTH_PX / 2.0, bar + OCCLUDER_WIDTH_PX / 2.0
            image[:, max(int(round(left)), 0) : max(min(int(round(right)), w), 0)] = OCCLUDER_GREY
        if conditions.noise > 0:
            rng = np.random.default_rng([self.seed, k])
            image = image + rng.normal(0.0, conditions.noise, image.shape)
        return np.clip(np.rint(image), 0.0, 255.0)
