"""Lesson 2d's scene: a fixed camera, the feature target at the pose of the sliders (rocked
about it when sweeping), and the image taken of it (:mod:`app.imaging.feature_shot`)."""

from __future__ import annotations

import functools

import numpy as np

from app.core import feature_params as fp
from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.course.lesson import Choice
from app.course.scene_loop import SceneLoop
from app.imaging import feature_shot
from app.imaging.feature_shot import Shot
from app.imaging.render_features import FeatureRenderer

TARGET = fp.FeatureTarget()
INTRINSICS = Intrinsics()
POSE_NAMES = ("x", "y", "z", "rx", "ry", "rz")
DEFAULT_POSE = (0.0, 0.0, 0.6, 20.0, -25.0, 10.0)  # [m, m, m, deg, deg, deg]
# The camera is fixed in the world: 0.5 m up, looking along world +x (its y points down).
T_WORLD_CAM = geo.make_pose(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]),
                            [0.0, 0.0, 0.5])  # fmt: skip
PERIOD = 0.1  # [s] one image and one measurement per tick
SWEEP_STEPS = 120  # what a headless run of the sweep takes (12 s)


class Motion(Choice):
    """What the target does while the loop runs."""

    STILL = "still"  # the pose of the sliders
    SWEEP = "sweep"  # rocking about that pose


def pose_of(params, t: float = 0.0) -> np.ndarray:
    """``T_cam_target`` from the pose sliders, rocked about them at time t [s] when sweeping."""
    x, y, z, rx, ry, rz = (float(params[n]) for n in POSE_NAMES)
    if params.get("motion") == Motion.SWEEP:
        s = lambda period: np.sin(2.0 * np.pi * t / period)  # noqa: E731
        x, z = x + 0.03 * s(7.0), z * (1.0 + 0.15 * s(10.0))
        rx, ry, rz = rx + 15.0 * s(6.0), ry + 15.0 * s(9.0), rz + 30.0 * s(12.0)
    return geo.pose_from_xyz_deg((x, y, z, rx, ry, rz))


def take(
    T_cam_target: np.ndarray,
    supersample: int = 4,
    noise: float = 0.0,
    rng: np.random.Generator | None = None,
    renderer: FeatureRenderer | None = None,
) -> Shot:
    """Render the lesson's target at ``T_cam_target``, measure it, and compare with F(pose)."""
    return feature_shot.take(T_cam_target, TARGET, INTRINSICS, supersample, noise, rng, renderer)


def shot(loop: SceneLoop) -> Shot:
    """The shot at the loop's time and parameters (kept until either changes)."""
    p = loop.params
    T = pose_of(p, loop.t)
    noisy = p["noise"] > 0
    key = (tuple(np.round(T, 12).ravel()), p["supersample"], p["noise"], loop.k if noisy else -1)
    cached = loop.state.get("shot")
    if cached is not None and cached[0] == key:
        return cached[1]
    rng = np.random.default_rng([p["seed"], loop.k]) if noisy else None
    result = take(T, p["supersample"], p["noise"], rng, loop.state["renderer"])
    loop.state["shot"] = (key, result)
    return result


@functools.cache
def texture() -> np.ndarray:
    """The plate head-on (RGB), for the 3D view: the same for every run."""
    texture = FeatureRenderer(TARGET, INTRINSICS).texture()
    texture.flags.writeable = False
    return texture
