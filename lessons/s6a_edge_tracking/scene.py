"""Lesson 6a's scene: a dark bar moving slowly over a light background, rendered with its
edges exactly known, and the bar's top edge, whose truth the tracker is measured against.

The bar (240 x 80 px) translates along its top edge's normal (25 px amplitude, 8 s period of
the motion's phase), slides along it (10 px, 13 s) and turns (6 deg, 10 s) about its start
pose; ``speed`` scales how fast the phase runs. Its top edge runs from the dark bar to the
light background along the outward normal, the edge's polarity. Grey levels: bar 50,
background 140 (contrast 90); the optional distractor is a lit strip of the background,
parallel to the edge and ``distractor_offset_px`` beyond it, 110 grey levels brighter (a
stronger edge than the bar's), moving with the bar; ``distractor_length_px`` long, starting
at the tracked segment's far end and reaching toward its middle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.imaging.edge_images import Antialias, HalfPlane, rectangle_image, rectangle_sides
from app.tracking.edges import SegmentResult

SHAPE = (240, 320)  # (height, width) [px] of the camera image
PERIOD = 0.04  # [s] one frame (25 Hz)
BAR_SIZE = (240.0, 80.0)  # [px] along the tracked edge, across it
BAR_CENTRE = np.array([160.0, 140.0])  # [px] at phase 0
BAR_ANGLE_DEG = -8.0  # the bar's long axis from the image's x axis at phase 0
BAR_GREY, BACKGROUND_GREY = 50.0, 140.0  # the edge's contrast: 90 grey levels
DISTRACTOR_GREY = 110.0  # added to the lit strip: a 110 grey-level edge against the bar's 90
SEGMENT_MAX_PX = 200.0  # [px] the tracked segment at most (the bar is 240 px long)
DISTRACTOR_WIDTH_PX = 30.0  # across the edge: the strip's far side is out of the windows
MOTION = {  # amplitude, period of the phase [s]
    "across_px": (25.0, 8.0),
    "along_px": (4.0, 13.0),
    "turn_deg": (6.0, 10.0),
}


@dataclass(frozen=True)
class BarPose:
    """The bar at one phase: its centre [px] and angle [rad] (its long axis)."""

    centre: np.ndarray
    angle_rad: float

    def sides(self) -> list[HalfPlane]:
        return rectangle_sides(self.centre, BAR_SIZE, self.angle_rad)

    @property
    def edge_theta_rad(self) -> float:
        """The top edge's normal, from the bar (dark) out to the background (light)."""
        return self.angle_rad - math.pi / 2

    @property
    def edge_rho_px(self) -> float:
        """``x cos(theta) + y sin(theta) = rho`` of the top edge."""
        top = self.sides()[1]  # inward normal at angle + 90 deg
        return -top.rho_px

    def along(self) -> np.ndarray:
        """The unit vector along the top edge (the bar's long axis)."""
        return np.array([math.cos(self.angle_rad), math.sin(self.angle_rad)])

    def normal(self) -> np.ndarray:
        t = self.edge_theta_rad
        return np.array([math.cos(t), math.sin(t)])

    def edge_midpoint(self) -> np.ndarray:
        """The middle of the top edge [px]."""
        return self.centre + 0.5 * BAR_SIZE[1] * self.normal()


def pose(phase_s: float) -> BarPose:
    """The bar at motion phase ``phase_s`` [s] (the time at speed 1)."""
    a0 = math.radians(BAR_ANGLE_DEG)
    along0 = np.array([math.cos(a0), math.sin(a0)])
    normal0 = np.array([math.sin(a0), -math.cos(a0)])  # outward, at a0 - 90 deg

    def wave(name):
        amplitude, period = MOTION[name]
        return amplitude * math.sin(2.0 * math.pi * phase_s / period)

    centre = BAR_CENTRE + wave("across_px") * normal0 + wave("along_px") * along0
    return BarPose(centre, a0 + math.radians(wave("turn_deg")))


def segment_ends(bar: BarPose, length_px: float) -> np.ndarray:
    """A segment of ``length_px`` centred on the bar's top edge, left to right (2,2)."""
    mid, t = bar.edge_midpoint(), bar.along()
    return np.array([mid - 0.5 * length_px * t, mid + 0.5 * length_px * t])


def distractor_planes(bar: BarPose, offset_px: float, length_px: float, segment_px: float):
    """The lit strip's half-planes: from ``offset_px`` to ``offset_px + 30`` px beyond the
    top edge, ``length_px`` long, ending at the far (right) end of the tracked segment."""
    theta, rho = bar.edge_theta_rad, bar.edge_rho_px
    mid = bar.edge_midpoint()
    t_mid = float(bar.along() @ mid)  # along-edge coordinate of the segment's middle
    t1 = t_mid + 0.5 * segment_px
    t0 = t1 - length_px
    along = bar.angle_rad  # t = x cos(a) + y sin(a)
    return [
        HalfPlane(rho + offset_px, theta),
        HalfPlane(-(rho + offset_px + DISTRACTOR_WIDTH_PX), theta + math.pi),
        HalfPlane(t0, along),
        HalfPlane(-t1, along + math.pi),
    ]


def render(
    bar: BarPose,
    *,
    noise: float,
    blur_px: float,
    rng: np.random.Generator,
    distractor: tuple[float, float, float] | None = None,
) -> np.ndarray:
    """The 8-bit camera image of the bar (area-exact edges, see app.imaging.edge_images),
    with the lit strip ``distractor = (offset_px, length_px, segment_px)`` if given, blurred
    by ``blur_px`` and with ``noise`` grey levels of Gaussian noise."""
    extra = []
    if distractor is not None and distractor[1] > 0:
        extra.append((distractor_planes(bar, *distractor), DISTRACTOR_GREY))
    return rectangle_image(
        SHAPE, bar.centre, BAR_SIZE, bar.angle_rad, background=BACKGROUND_GREY,
        foreground=BAR_GREY, antialias=Antialias.AREA, distractors=extra,
        blur_sigma_px=blur_px, noise_sigma=noise, seed=rng, quantise=True,
    )  # fmt: skip


def segment_px(params) -> float:
    """The tracked segment: the windows end to end, at most :data:`SEGMENT_MAX_PX`."""
    return min(float(params["sites"] * params["window_length_px"]), SEGMENT_MAX_PX)


def errors(result: SegmentResult, bar: BarPose | None) -> tuple[float, float, float]:
    """(offset error [px]: the tracked segment's centre from the true edge, signed along
    the true normal; angle error [deg], signed; the largest distance of an end [px]); NaN
    for a lost frame, or with no truth (``bar`` None: a video)."""
    if not result.ok or bar is None:
        return math.nan, math.nan, math.nan
    n, rho = bar.normal(), bar.edge_rho_px
    offset = float(n @ result.centre - rho)
    angle = math.degrees(math.remainder(result.theta_rad - bar.edge_theta_rad, 2 * math.pi))
    ends = float(np.abs(result.ends @ n - rho).max())
    return offset, angle, ends


def middle(result: SegmentResult) -> int:
    """The site whose window the lesson shows: the middle one (the left of two)."""
    return (len(result.windows) - 1) // 2
