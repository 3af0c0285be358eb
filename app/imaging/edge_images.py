"""Synthetic images with exactly known straight edges (for Section VI-A's edge tracker).

A straight edge is the line ``x cos(theta) + y sin(theta) = rho`` [px] in the image's pixel
coordinates (x right, y down, (0, 0) the centre of the top-left pixel); its normal
``n = (cos theta, sin theta)`` points to the bright side. A pixel is the unit square about its
centre, and its grey level is the mean of the scene over that square:

* ``Antialias.AREA``: the exact area of the pixel on the bright side
  (:func:`pixel_coverage`, a closed form), so a step edge at any sub-pixel position and any
  angle is rendered with no approximation;
* ``Antialias.SUPERSAMPLE``: the mean of ``S x S`` point samples per pixel (the usual
  renderer; its coverage is a multiple of ``1/S^2``, off by up to about ``1/S`` of the area
  of a pixel an edge crosses).

Regions bounded by several lines (a rectangle, a distractor edge of finite length) are the
product of their half-planes' coverages with ``AREA``: exact for every pixel crossed by one
boundary line, an approximation (not more than the pixel's corner area) only for the few
pixels within a pixel of a corner; ``SUPERSAMPLE`` intersects the half-planes exactly per
sample. :func:`finish` then blurs (Gaussian), adds seeded Gaussian noise and optionally rounds
to 8 bits, in that order (the optics, then the sensor).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from app.core.choice import Choice

__all__ = [
    "Antialias",
    "Distractor",
    "HalfPlane",
    "finish",
    "pixel_coverage",
    "region_coverage",
    "rectangle_sides",
    "rectangle_image",
    "step_edge_image",
]


class Antialias(Choice):
    """How a pixel's grey level averages the scene over the pixel's square."""

    AREA = "area", "area-exact"
    SUPERSAMPLE = "supersample", "supersampled"


def pixel_coverage(distance_px, theta_rad: float) -> np.ndarray:
    """The fraction of a unit pixel on the side ``n . x > rho`` of a line with normal angle
    ``theta``, given the signed distance ``d = n . c - rho`` of the pixel's centre c [px].

    Exact: projected on n, a point uniform in the square is the sum of two uniform variables
    of widths ``a = |cos theta|`` and ``b = |sin theta|``, whose distribution function is
    piecewise quadratic (a trapezoid's integral). ``F(d) + F(-d) = 1`` and ``F(0) = 1/2``."""
    d = np.asarray(distance_px, dtype=float)
    a, b = abs(np.cos(theta_rad)), abs(np.sin(theta_rad))
    a, b = max(a, b), min(a, b)  # a >= 1/sqrt(2)
    lo, hi = 0.5 * (a - b), 0.5 * (a + b)
    out = (d > 0.0).astype(float)  # pixels the line does not cross: all or nothing
    band = np.abs(d) < hi
    if not band.any():
        return out
    s = d[band]
    if b < 1e-12:
        out[band] = np.clip(0.5 + s / a, 0.0, 1.0)
        return out
    linear = 0.5 + s / a  # |d| <= (a - b) / 2: the line crosses two opposite sides
    corner = (hi - np.abs(s)) ** 2 / (2.0 * a * b)  # else the area of the corner it cuts
    out[band] = np.where(np.abs(s) <= lo, linear, np.where(s > 0, 1.0 - corner, corner))
    return out


@dataclass(frozen=True)
class HalfPlane:
    """The side ``x cos(theta) + y sin(theta) > rho`` [px, rad]."""

    rho_px: float
    theta_rad: float

    def distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Signed distance [px] of (x, y) from the boundary, positive inside."""
        return x * np.cos(self.theta_rad) + y * np.sin(self.theta_rad) - self.rho_px


def _pixel_grid(shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    h, w = shape
    return np.arange(w, dtype=float)[None, :], np.arange(h, dtype=float)[:, None]


def region_coverage(
    shape: tuple[int, int],
    planes: Sequence[HalfPlane],
    antialias: Antialias = Antialias.AREA,
    supersample: int = 8,
) -> np.ndarray:
    """Per pixel, the fraction of its area inside the intersection of ``planes`` (h, w).

    ``AREA``: the product of the half-planes' exact coverages (exact where one boundary
    crosses the pixel, see the module's docstring); ``SUPERSAMPLE``: the fraction of the
    ``supersample x supersample`` sample points (a regular grid, cell centres) inside all."""
    x, y = _pixel_grid(shape)
    if antialias == Antialias.AREA:
        out = np.ones(shape)
        for p in planes:
            out = out * pixel_coverage(p.distance(x, y), p.theta_rad)
        return out
    n = int(supersample)
    if n < 1:
        raise ValueError(f"supersample must be at least 1, got {supersample}")
    offsets = (np.arange(n) + 0.5) / n - 0.5
    xs = x[..., None] + offsets  # (1, w, n): the sample columns of every pixel
    out = np.zeros(shape)
    for dy in offsets:
        inside = np.ones((*shape, n), dtype=bool)
        for p in planes:
            inside &= p.distance(xs, y[..., None] + dy) > 0.0
        out += inside.sum(axis=-1)
    return out / (n * n)


def finish(
    image: np.ndarray,
    *,
    blur_sigma_px: float = 0.0,
    noise_sigma: float = 0.0,
    seed: int | np.random.Generator | None = 0,
    quantise: bool = False,
) -> np.ndarray:
    """Blur (Gaussian of ``blur_sigma_px``, borders reflected), then add Gaussian noise of
    ``noise_sigma`` grey levels (seeded), then round and clip to uint8 if ``quantise``."""
    out = np.asarray(image, dtype=float)
    if blur_sigma_px > 0:
        out = cv2.GaussianBlur(out, (0, 0), blur_sigma_px, borderType=cv2.BORDER_REFLECT)
    if noise_sigma > 0:
        rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        out = out + rng.normal(0.0, noise_sigma, out.shape)
    if quantise:
        return np.clip(np.rint(out), 0, 255).astype(np.uint8)
    return out


@dataclass(frozen=True)
class Distractor:
    """A second edge parallel to the first, ``offset_px`` along the normal (positive: on the
    bright side), adding ``contrast`` grey levels on its own bright side. ``span_px``:
    ``(t0, t1)``, where it exists along the edge, in the along-edge coordinate
    ``t = -x sin(theta) + y cos(theta)`` [px]; None: the whole line."""

    offset_px: float
    contrast: float
    span_px: tuple[float, float] | None = None

    def planes(self, rho_px: float, theta_rad: float) -> list[HalfPlane]:
        planes = [HalfPlane(rho_px + self.offset_px, theta_rad)]
        if self.span_px is not None:
            t0, t1 = self.span_px
            along = theta_rad + np.pi / 2  # t = x cos(theta + 90) + y sin(theta + 90)
            planes += [HalfPlane(t0, along), HalfPlane(-t1, along + np.pi)]
        return planes


def step_edge_image(
    shape: tuple[int, int],
    rho_px: float,
    theta_rad: float,
    *,
    dark: float = 80.0,
    contrast: float = 100.0,
    antialias: Antialias = Antialias.AREA,
    supersample: int = 8,
    distractor: Distractor | None = None,
    blur_sigma_px: float = 0.0,
    noise_sigma: float = 0.0,
    seed: int | np.random.Generator | None = 0,
    quantise: bool = False,
) -> np.ndarray:
    """A straight step edge on the line ``x cos(theta) + y sin(theta) = rho``: grey ``dark``
    on the side ``n . x < rho``, ``dark + contrast`` on the other (brightness and contrast),
    plus an optional :class:`Distractor`; then :func:`finish`. Float64 (h, w), or uint8 if
    ``quantise``."""
    edge = region_coverage(shape, [HalfPlane(rho_px, theta_rad)], antialias, supersample)
    image = dark + contrast * edge
    if distractor is not None:
        planes = distractor.planes(rho_px, theta_rad)
        image = image + distractor.contrast * region_coverage(shape, planes, antialias, supersample)
    return finish(
        image, blur_sigma_px=blur_sigma_px, noise_sigma=noise_sigma, seed=seed, quantise=quantise
    )


def rectangle_sides(centre_px, size_px: tuple[float, float], angle_rad: float) -> list[HalfPlane]:
    """The four half-planes whose intersection is the rectangle of ``size_px = (width,
    height)`` centred at ``centre_px`` and turned by ``angle_rad`` (its width along
    ``(cos a, sin a)``; y down, so a positive angle turns clockwise on the screen). Each side's
    normal points into the rectangle; the order is: left, top, right, bottom (at angle 0)."""
    cx, cy = (float(v) for v in centre_px)
    w, h = (float(v) for v in size_px)
    out = []
    for k, half in enumerate((w / 2, h / 2, w / 2, h / 2)):
        theta = angle_rad + k * np.pi / 2  # the inward normal of side k
        rho = cx * np.cos(theta) + cy * np.sin(theta) - half
        out.append(HalfPlane(rho, theta))
    return out


def rectangle_image(
    shape: tuple[int, int],
    centre_px,
    size_px: tuple[float, float],
    angle_rad: float,
    *,
    background: float = 200.0,
    foreground: float = 60.0,
    antialias: Antialias = Antialias.AREA,
    supersample: int = 4,
    distractors: Sequence[tuple[Sequence[HalfPlane], float]] = (),
    blur_sigma_px: float = 0.0,
    noise_sigma: float = 0.0,
    seed: int | np.random.Generator | None = 0,
    quantise: bool = False,
) -> np.ndarray:
    """A rectangle of grey ``foreground`` on ``background`` (:func:`rectangle_sides`), with
    extra regions ``(planes, grey added)`` drawn over it, then :func:`finish`."""
    inside = region_coverage(shape, rectangle_sides(centre_px, size_px, angle_rad), antialias,
                             supersample)  # fmt: skip
    image = background + (foreground - background) * inside
    for planes, grey in distractors:
        image = image + grey * region_coverage(shape, planes, antialias, supersample)
    return finish(
        image, blur_sigma_px=blur_sigma_px, noise_sigma=noise_sigma, seed=seed, quantise=quantise
    )
