"""Lesson 6b's scene: a textured plane moving before a still camera, lit by a light that
changes, and the SSD tracker that follows a window of it (:mod:`app.tracking.ssd`).

The texture (:class:`app.imaging.texture_images.Texture`) is rendered exactly at every frame:
the truth of the window's centre and warp is known to rounding. The window's centre runs round
a square (:class:`Path`) by ``speed`` px along a side every frame (an integer speed moves it by
whole pixels); with ``motion = turn`` the texture also turns and breathes about the window's
centre. The light is ``I' = a(t) I + b(t)`` with ``a = 1 + (contrast - 1) s(t)``,
``b = brightness s(t)`` and ``s(t) = (1 - cos(2 pi t / light_period_s)) / 2``: the first image
(the template's) is lit as the texture is, and the change is whole at half a period.

A **cover** (``cover_fraction`` > 0; never on the first image, the template's): a flat patch
of grey ``cover_grey`` in front of the texture, moving with the true window and covering
``cover_fraction`` of its width, all its height: on its left side or as a stripe through its
middle (``cover_at``), over the light and under the noise (:func:`cover_rect`).

The template is always the first image's window (``template = first``); a change of the
tracker's settings starts a new tracker on it, placed at the truth, and so does a lost window
(the run goes on; the losses are counted).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from app.core.choice import Choice
from app.imaging.texture_images import Texture, cover, quantise
from app.tracking.ssd import SsdResult, SsdSettings, SsdTracker

SHAPE = (192, 256)  # the camera image (h, w) [px]
PERIOD = 0.04  # [s] one image per tick (25 Hz)
PATH_SIDE_PX = 48.0  # the square the window's centre runs round [px]
SEED = 3  # the texture's and the noise's
TRACKER_KEYS = ("search", "measure", "levels", "normalise", "model", "iterations", "accept",
                "subpixel", "range_px", "max_residual", "window", "robust")  # fmt: skip


class Motion(Choice):
    """What the textured plane does."""

    SLIDE = "slide", "slide (translation)"
    TURN = "turn", "slide, turn and breathe (affine)"


class CoverAt(Choice):
    """Where the flat patch covers the window."""

    SIDE = "side", "its left side"
    STRIPE = "stripe", "a stripe through its middle"


def cover_rect(centre, params) -> tuple[float, float, float, float] | None:
    """The cover's ``(x, y, w, h)`` [px] (rounded to whole pixels by
    :func:`app.imaging.texture_images.cover`) about the true window's ``centre``: a
    ``window`` px square, ``cover_fraction`` of its width covered on its left side or about
    its middle; None without a cover."""
    f = float(params["cover_fraction"])
    if f <= 0.0:
        return None
    n = float(params["window"])
    x0, y0 = centre[0] - n / 2.0, centre[1] - n / 2.0  # the window's outer edges
    if params["cover_at"] == CoverAt.STRIPE:
        x0 = centre[0] - f * n / 2.0
    return (x0, y0, f * n, n)


@functools.cache
def texture() -> Texture:
    return Texture.random(SEED)


def light(t: float, params) -> tuple[float, float, float]:
    """``(a, b, s)`` at time t [s]: contrast, brightness [grey] and the share of the change."""
    period = float(params["light_period_s"])
    s = 0.5 * (1.0 - math.cos(2.0 * math.pi * t / period))
    return 1.0 + (params["contrast"] - 1.0) * s, params["brightness"] * s, s


class Path:
    """The window centre's displacement from the start [px]: round a square of side about
    :data:`PATH_SIDE_PX`, right, down, left, up, by exactly ``speed`` px along the leg every
    frame (``round(side / speed)`` frames a leg), so an integer speed moves it by whole
    pixels, and a change of speed changes only the step."""

    DIRECTIONS = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])

    def __init__(self):
        self.displacement = np.zeros(2)
        self.leg, self.frames_on_leg = 0, 0

    def advance(self, speed: float) -> np.ndarray:
        frames_a_leg = max(1, round(PATH_SIDE_PX / speed)) if speed > 0 else 1
        if self.frames_on_leg >= frames_a_leg:
            self.leg, self.frames_on_leg = (self.leg + 1) % 4, 0
        self.displacement = self.displacement + speed * self.DIRECTIONS[self.leg]
        self.frames_on_leg += 1
        return self.displacement


def start_centre() -> np.ndarray:
    """Where the window's centre starts [px]: up and left of the image's centre by half the
    square, so that the square is centred in the image."""
    h, w = SHAPE
    return np.array([(w - 1) / 2.0, (h - 1) / 2.0]) - PATH_SIDE_PX / 2.0


def warp(displacement, t: float, motion) -> tuple[np.ndarray, np.ndarray]:
    """The true centre (2,) and linear part (2, 2) of the window's warp at time t [s] with the
    centre's ``displacement`` from the start."""
    c = start_centre() + np.asarray(displacement, dtype=float)
    if motion != Motion.TURN:
        return c, np.eye(2)
    angle = math.radians(12.0) * math.sin(2.0 * math.pi * t / 6.0)
    scale = 1.0 + 0.08 * math.sin(2.0 * math.pi * t / 9.0)
    ca, sa = math.cos(angle), math.sin(angle)
    return c, scale * np.array([[ca, -sa], [sa, ca]])


def render(k: int, centre, linear, params) -> np.ndarray:
    """Frame k: the texture with its warp (centre, linear), the light, the noise, 8 bits."""
    offset = np.asarray(centre) - np.asarray(linear) @ start_centre()  # c0 of frame 0 -> c
    a, b, _ = light(k * PERIOD, params)
    img = a * texture().render(SHAPE, offset, linear, dtype=np.float32) + b
    rect = cover_rect(centre, params) if k > 0 else None
    if rect is not None:
        img = cover(img, rect, float(params["cover_grey"]))
    if params["noise"] > 0:
        img = img + np.random.default_rng([SEED, k]).normal(0.0, params["noise"], SHAPE)
    return quantise(img)


def rect_of(params) -> tuple[float, float, int, int]:
    """The window in the first frame: ``window`` px square, centred at the start."""
    n = int(params["window"])
    c = start_centre()
    return (c[0] - (n - 1) / 2.0, c[1] - (n - 1) / 2.0, n, n)


def settings_of(params) -> SsdSettings:
    return SsdSettings(
        model=params["model"],
        search=params["search"],
        levels=int(params["levels"]),
        normalise=params["normalise"],
        measure=params["measure"],
        range_px=float(params["range_px"]),
        accept=float(params["accept"]),
        subpixel=bool(params["subpixel"]),
        iterations=int(params["iterations"]),
        max_residual=float(params["max_residual"]),
        period_s=PERIOD,
        robust=params["robust"],
    )


@dataclass
class Frame:
    """One frame and what the tracker made of it."""

    k: int
    image: np.ndarray  # (h, w) grey: uint8 rendered, float64 from a video
    truth: np.ndarray | None  # (2,) the true centre [px]; None: a video (no truth)
    truth_linear: np.ndarray | None  # (2, 2); None: a video
    result: SsdResult | None  # None: the first frame (the template's)
    reseeded: bool  # the tracker was (re)started in this frame (truth, or a video start)
    light: tuple[float, float, float] | None  # a, b, s; None: a video (its light is unknown)


class Tracking:
    """The tracker on the lesson's frames: :meth:`step` renders the next frame and tracks.
    (:class:`lessons.s6b_ssd_tracking.video.VideoTracking` is the same face on a video.)"""

    video = False  # the frames are rendered, with their truth

    def __init__(self, params):
        self.params = dict(params)
        self.path = Path()
        self.k = 0
        self.losses = 0
        self.since = 0  # the frame the settings in force (and the tracker) started at
        self.truth = warp(self.path.displacement, 0.0, self.params["motion"])
        self.first = render(0, *self.truth, self.params)
        self.tracker = self._new_tracker()
        self.last = Frame(0, self.first, *self.truth, None, True, light(0.0, self.params))

    def _new_tracker(self) -> SsdTracker:
        return SsdTracker(self.first, rect_of(self.params), settings_of(self.params))

    def _place_on_truth(self) -> None:
        c, A = self.truth
        self.tracker.centre = c.copy()
        self.tracker.linear = A.copy() if self.params["model"] == "affine" else np.eye(2)

    def configure(self, params) -> None:
        """New parameters: a change of the tracker's starts a new one on the truth (settings
        it refuses raise ValueError and change nothing)."""
        changed = [n for n in params if params[n] != self.params.get(n)]
        tracker = None
        if any(n in TRACKER_KEYS for n in changed):
            tracker = SsdTracker(self.first, rect_of(params), settings_of(params))
        self.params = dict(params)
        if tracker is not None:
            self.tracker = tracker
            self._place_on_truth()
        if changed:
            self.since = self.k

    def step(self) -> Frame:
        """The next frame, tracked; a lost window is put back on the truth after it."""
        self.k += 1
        k, p = self.k, self.params
        self.truth = warp(self.path.advance(p["speed"]), k * PERIOD, p["motion"])
        img = render(k, *self.truth, p)
        r = self.tracker.update(img)
        if not r.ok:
            self.losses += 1
            self._place_on_truth()
        self.last = Frame(k, img, *self.truth, r, not r.ok, light(k * PERIOD, p))
        return self.last
