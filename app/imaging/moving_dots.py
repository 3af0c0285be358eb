"""Synthetic images of dark dots on a light background that move along a known trajectory.

For the trackers of Section VI (VI-C: feature prediction): a group of dots, rigidly together,
moves along a straight path with a known position, velocity and acceleration at every instant,
so that a tracker and a predictor can be compared with the truth. Pixel coordinates: x right,
y down, (0, 0) the centre of the top-left pixel, which covers ``[-0.5, 0.5]^2``.

Trajectories (path coordinate ``s(t)`` [px] from the start, along ``direction``), all starting
at rest at ``s = 0`` (so a filter that starts with zero velocity starts right):

- :meth:`Shuttle.constant`: back and forth over ``length_px`` at a constant speed ``V``, turning
  round at each end with a constant deceleration over ``turn_px`` (``a = V^2 / (2 turn_px)``);
- :meth:`Shuttle.accelerating`: back and forth with constant acceleration ``+-a`` and no cruise,
  the peak speed ``V`` at the middle (``a = V^2 / length_px``): the acceleration is ``+a`` on the
  half of the path nearest the start and ``-a`` on the other, for ``2 sqrt(length / a)`` s each;
- :class:`Sinusoid`: ``s = L/2 (1 - cos(omega t))`` with peak speed ``V = omega L / 2``.

Dots are rendered *area-exact* (each pixel's grey level is the exact fraction of it the disc
covers, from the closed-form area of a disc cut by a quadrant, :func:`disc_coverage`) or
*supersampled* (S x S point samples per pixel). An :class:`Occluder` (a light rectangle in front
of the dots) covers a region while it is on. Noise is Gaussian, seeded.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from app.core.choice import Choice

__all__ = [
    "DotsScene",
    "Motion",
    "Occluder",
    "Rendering",
    "Shuttle",
    "Sinusoid",
    "Trajectory",
    "disc_coverage",
    "trajectory",
]


class Motion(Choice):
    CONSTANT = "constant"  # constant speed, turning round at the ends
    SINUSOID = "sinusoid"
    ACCELERATING = "accelerating"  # constant acceleration, reversing


class Rendering(Choice):
    EXACT = "exact"  # the exact area of each pixel the disc covers
    SUPERSAMPLED = "supersampled"  # S x S point samples per pixel


class Trajectory(ABC):
    """A motion along a path: ``s(t)`` [px], ``ds/dt`` [px/s], ``d2s/dt2`` [px/s^2]."""

    @abstractmethod
    def s(self, t: float) -> float:
        """The distance along the path at ``t`` [s] [px]."""

    @abstractmethod
    def speed(self, t: float) -> float:
        """``ds/dt`` at ``t`` [px/s]."""

    @abstractmethod
    def accel(self, t: float) -> float:
        """``d2s/dt2`` at ``t`` [px/s^2]."""


@dataclass(frozen=True)
class Shuttle(Trajectory):
    """Back and forth between ``s = 0`` and ``s = length_px`` with a trapezoidal (or, if the
    cruise speed cannot be reached, triangular) speed profile: acceleration ``accel_px_s2``
    up to ``speed_px_s``, cruise, the same deceleration to rest at the far end, and back."""

    length_px: float
    speed_px_s: float  # the cruise (or peak) speed [px/s]
    accel_px_s2: float  # the magnitude of the acceleration [px/s^2]

    def __post_init__(self) -> None:
        if not (self.length_px > 0 and self.speed_px_s > 0 and self.accel_px_s2 > 0):
            raise ValueError("a shuttle needs a positive length, speed and acceleration")

    @classmethod
    def constant(cls, length_px: float, speed_px_s: float, turn_px: float) -> Shuttle:
        """Cruise at ``speed_px_s``; start, stop and turn with ``a = V^2 / (2 turn_px)``."""
        return cls(length_px, speed_px_s, speed_px_s**2 / (2.0 * turn_px))

    @classmethod
    def accelerating(cls, length_px: float, peak_speed_px_s: float) -> Shuttle:
        """No cruise: ``+a`` to the middle, ``-a`` from there (``a = V^2 / length``)."""
        a = peak_speed_px_s**2 / length_px
        return cls(length_px, peak_speed_px_s * (1.0 + 1e-9), a)

    @property
    def peak_px_s(self) -> float:
        """The speed actually reached [px/s]."""
        return min(self.speed_px_s, math.sqrt(self.accel_px_s2 * self.length_px))

    @property
    def ramp_s(self) -> float:
        """The time [s] to reach the peak speed from rest."""
        return self.peak_px_s / self.accel_px_s2

    @property
    def leg_s(self) -> float:
        """The time [s] of one leg, end to end."""
        v, a, L = self.peak_px_s, self.accel_px_s2, self.length_px
        return 2.0 * v / a + max(L - v * v / a, 0.0) / v

    @property
    def period_s(self) -> float:
        return 2.0 * self.leg_s

    def _leg(self, tau: float) -> tuple[float, float, float]:
        """(s, ds/dt, d2s/dt2) at ``tau`` [s] into a leg from 0 to L."""
        v, a = self.peak_px_s, self.accel_px_s2
        t1, leg = v / a, self.leg_s
        if tau < t1:
            return 0.5 * a * tau * tau, a * tau, a
        if tau < leg - t1:
            return 0.5 * a * t1 * t1 + v * (tau - t1), v, 0.0
        left = leg - tau
        return self.length_px - 0.5 * a * left * left, a * left, -a

    def _at(self, t: float) -> tuple[float, float, float]:
        phase = t % self.period_s
        if phase < self.leg_s:
            return self._leg(phase)
        s, v, a = self._leg(phase - self.leg_s)
        return self.length_px - s, -v, -a

    def s(self, t: float) -> float:
        return self._at(t)[0]

    def speed(self, t: float) -> float:
        return self._at(t)[1]

    def accel(self, t: float) -> float:
        return self._at(t)[2]


@dataclass(frozen=True)
class Sinusoid(Trajectory):
    """``s = L/2 (1 - cos(omega t))``: from rest at 0 to ``length_px`` and back; peak speed
    ``omega L / 2``."""

    length_px: float
    peak_speed_px_s: float

    @property
    def omega(self) -> float:
        return 2.0 * self.peak_speed_px_s / self.length_px

    @property
    def period_s(self) -> float:
        return 2.0 * math.pi / self.omega

    def s(self, t: float) -> float:
        return 0.5 * self.length_px * (1.0 - math.cos(self.omega * t))

    def speed(self, t: float) -> float:
        return 0.5 * self.length_px * self.omega * math.sin(self.omega * t)

    def accel(self, t: float) -> float:
        return 0.5 * self.length_px * self.omega**2 * math.cos(self.omega * t)


def trajectory(motion, length_px: float, speed_px_s: float, turn_px: float) -> Trajectory:
    """The trajectory of ``motion`` over ``length_px`` with peak speed ``speed_px_s``
    (``turn_px``: the constant motion's turning distance)."""
    motion = Motion(motion)
    if motion == Motion.CONSTANT:
        return Shuttle.constant(length_px, speed_px_s, turn_px)
    if motion == Motion.ACCELERATING:
        return Shuttle.accelerating(length_px, speed_px_s)
    return Sinusoid(length_px, speed_px_s)


@dataclass(frozen=True)
class Occluder:
    """A light rectangle ``(x, y, w, h)`` [px] in front of the dots (whole pixels: columns
    ``x .. x+w-1``, rows ``y .. y+h-1``), of grey ``level``. It is on from ``start_s`` for
    ``duration_s``, again every ``every_s`` if given."""

    rect: tuple[int, int, int, int]
    start_s: float
    duration_s: float
    every_s: float | None = None
    level: float = 215.0  # [grey levels]

    def on(self, t: float) -> bool:
        phase = t - self.start_s
        if self.every_s:
            phase = phase % self.every_s if phase >= 0 else phase
        return 0.0 <= phase < self.duration_s - 1e-9

    def covered(self, points_px: np.ndarray, radius_px: float) -> np.ndarray:
        """(N,) bool: the disc of each point touches the rectangle (whether it is on or not)."""
        x, y, w, h = self.rect
        p = np.asarray(points_px, dtype=float).reshape(-1, 2)
        dx = np.maximum(np.maximum(x - 0.5 - p[:, 0], p[:, 0] - (x + w - 0.5)), 0.0)
        dy = np.maximum(np.maximum(y - 0.5 - p[:, 1], p[:, 1] - (y + h - 0.5)), 0.0)
        return np.hypot(dx, dy) < radius_px


def _F(u: np.ndarray, r: float) -> np.ndarray:
    """An antiderivative of ``sqrt(r^2 - u^2)`` on ``[-r, r]``."""
    u = np.clip(u, -r, r)
    return 0.5 * (u * np.sqrt(np.maximum(r * r - u * u, 0.0)) + r * r * np.arcsin(u / r))


def _quadrant_area(x: np.ndarray, y: np.ndarray, r: float) -> np.ndarray:
    """The area of the disc of radius r at the origin within ``{u <= x, v <= y}``.

    ``G = int_{-r}^{x} max(0, min(y, s(u)) + s(u)) du`` with ``s(u) = sqrt(r^2 - u^2)``: with
    ``w = sqrt(r^2 - y^2)`` (0 if |y| >= r), the integrand is ``y + s`` for ``|u| < w`` and, when
    ``y >= 0``, ``2 s`` for ``|u| >= w`` (0 when ``y < 0``)."""
    xc = np.clip(x, -r, r)
    w = np.sqrt(np.maximum(r * r - y * y, 0.0))
    m = np.clip(xc, -w, w)
    middle = y * (m + w) + _F(m, r) - _F(-w, r)
    outer = 2.0 * (_F(np.clip(xc, -r, -w), r) - _F(-r, r) + _F(np.clip(xc, w, r), r) - _F(w, r))
    return middle + np.where(y >= 0.0, outer, 0.0)


def disc_coverage(
    centre_px, radius_px: float, box: tuple[int, int, int, int], supersample: int = 0
) -> np.ndarray:
    """The fraction of each pixel of ``box = (x0, y0, w, h)`` (whole pixels) that the disc
    covers, (h, w) in [0, 1]. ``supersample = 0``: exact (inclusion-exclusion of
    :func:`_quadrant_area` at the pixels' corners; the total is ``pi r^2`` when the disc lies
    inside the box); ``S >= 1``: the share of ``S x S`` point samples inside the disc."""
    x0, y0, w, h = box
    cx, cy = (float(c) for c in centre_px)
    r = float(radius_px)
    if supersample <= 0:
        xs = np.arange(x0, x0 + w + 1, dtype=float) - 0.5 - cx  # pixel edges
        ys = np.arange(y0, y0 + h + 1, dtype=float) - 0.5 - cy
        G = _quadrant_area(xs[None, :], ys[:, None], r)
        return np.clip(G[1:, 1:] - G[1:, :-1] - G[:-1, 1:] + G[:-1, :-1], 0.0, 1.0)
    S = int(supersample)
    off = (np.arange(S) + 0.5) / S - 0.5
    xs = (np.arange(x0, x0 + w)[:, None] + off[None, :]).reshape(-1) - cx
    ys = (np.arange(y0, y0 + h)[:, None] + off[None, :]).reshape(-1) - cy
    inside = (xs[None, :] ** 2 + ys[:, None] ** 2) < r * r
    return inside.reshape(h, S, w, S).mean(axis=(1, 3))


@dataclass
class DotsScene:
    """Dots at ``start_px + offsets_px`` moving together by ``s(t) * direction``.

    ``resolution_px`` (w, h); ``radius_px`` of every dot; grey ``background`` and ``ink``;
    ``rendering`` exact or supersampled (``supersample`` S); ``occluder`` (or None) drawn over
    the dots while on; ``noise_std`` [grey levels] of seeded Gaussian noise (``seed``; the
    noise of image k is drawn from ``seed`` and ``k``, so any frame can be made again).
    Images are float32 on the 0-255 scale (:meth:`image`): a coverage step of 2^-24 of the
    contrast, far below any tracker's resolution, at half the memory of float64.
    """

    trajectory: Trajectory
    start_px: tuple[float, float]
    direction: tuple[float, float] = (1.0, 0.0)
    offsets_px: np.ndarray = field(default_factory=lambda: np.zeros((1, 2)))
    radius_px: float = 5.0
    resolution_px: tuple[int, int] = (640, 480)
    background: float = 235.0
    ink: float = 35.0
    rendering: Rendering = Rendering.EXACT
    supersample: int = 4
    occluder: Occluder | None = None
    noise_std: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        d = np.asarray(self.direction, dtype=float)
        if not np.linalg.norm(d) > 0:
            raise ValueError("the direction of motion must be non-zero")
        self._d = d / np.linalg.norm(d)
        self.offsets_px = np.asarray(self.offsets_px, dtype=float).reshape(-1, 2)

    @property
    def unit_direction(self) -> np.ndarray:
        return self._d.copy()

    def reference(self, t: float) -> np.ndarray:
        """The moving reference point (2,) [px] at ``t`` [s] (dot offsets are from it)."""
        return np.asarray(self.start_px, dtype=float) + self.trajectory.s(t) * self._d

    def centres(self, t: float) -> np.ndarray:
        """The true dot centres (N, 2) [px] at ``t`` [s]."""
        return self.reference(t)[None, :] + self.offsets_px

    def velocity(self, t: float) -> np.ndarray:
        """The dots' image velocity (2,) [px/s] (the same for all)."""
        return self.trajectory.speed(t) * self._d

    def acceleration(self, t: float) -> np.ndarray:
        """The dots' image acceleration (2,) [px/s^2]."""
        return self.trajectory.accel(t) * self._d

    def occluded(self, t: float) -> np.ndarray:
        """(N,) bool: the occluder is on and touches the dot."""
        if self.occluder is None or not self.occluder.on(t):
            return np.zeros(len(self.offsets_px), bool)
        return self.occluder.covered(self.centres(t), self.radius_px)

    def image(self, t: float, frame: int = 0) -> np.ndarray:
        """The grey image (h, w) float32 at ``t`` [s]; ``frame`` seeds its noise."""
        w, h = self.resolution_px
        img = np.full((h, w), float(self.background), np.float32)
        r = self.radius_px
        contrast = self.background - self.ink
        S = 0 if self.rendering == Rendering.EXACT else max(int(self.supersample), 1)
        centres = self.centres(t)
        side = int(math.ceil(2.0 * r)) + 3
        corners = np.floor(centres - r).astype(int) - 1  # (N, 2) top-left of each dot's box
        if S == 0:  # every box at once: the exact areas, inclusion-exclusion at the corners
            edges = np.arange(side + 1, dtype=float) - 0.5
            ex = corners[:, :1] + edges[None, :] - centres[:, :1]  # (N, side+1)
            ey = corners[:, 1:] + edges[None, :] - centres[:, 1:]
            G = _quadrant_area(ex[:, None, :], ey[:, :, None], r)
            covers = np.clip(G[:, 1:, 1:] - G[:, 1:, :-1] - G[:, :-1, 1:] + G[:, :-1, :-1], 0, 1)
        else:
            covers = [
                disc_coverage(c, r, (*o, side, side), S)
                for c, o in zip(centres, corners, strict=True)
            ]
        for (x0, y0), cover in zip(corners, covers, strict=True):
            bx0, by0 = max(x0, 0), max(y0, 0)
            bx1, by1 = min(x0 + side, w), min(y0 + side, h)
            if bx1 <= bx0 or by1 <= by0:
                continue
            patch = img[by0:by1, bx0:bx1]
            patch -= (contrast * cover[by0 - y0 : by1 - y0, bx0 - x0 : bx1 - x0]).astype(np.float32)
            np.maximum(patch, min(self.ink, self.background), out=patch)  # overlaps: full ink
        if self.occluder is not None and self.occluder.on(t):
            x, y, ow, oh = self.occluder.rect
            img[max(y, 0) : max(y + oh, 0), max(x, 0) : max(x + ow, 0)] = self.occluder.level
        if self.noise_std > 0:
            rng = np.random.default_rng((int(self.seed), int(frame)))
            img += self.noise_std * rng.standard_normal(img.shape, dtype=np.float32)
        return img
