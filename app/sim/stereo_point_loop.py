"""Two fixed cameras servo a tool point to a stationing point (tutorial V-E-1, eq 56): the
pipeline composed of the stereo stages (:mod:`app.sim.stages.stereo`).

1. **sense**: both cameras' true projections of the tool point the device holds;
2. **extract**: measured pixels = true pixels + Gaussian noise (seeded);
3. **estimate**: what the *believed* cameras make of them (image-plane coordinates, the
   point triangulated (36));
4. **law**: each camera's point Jacobian (47), carried into the base frame by the screw
   transformation of that camera, stacks into the 4x6 Jacobian of the error (56),
   ``e_pp = f - f_d``: rank 3, since a point has three degrees of freedom. The law
   ``u = -K J^+ e_pp = K J^+ (f_d - f)`` on a chosen subset of the rows of
   ``f = [u1, v1, u2, v2]`` drives the point to its goal; the fourth coordinate is
   redundant, tied to the others by the epipolar constraint;
5. **act**: the screw ``[u; 0]`` passes the latency line and the device (the Panda, or the
   ideal device) holds it about the tool point, base axes.

f_d is taught by showing: the measured pixels of the stationing point S. Image-plane
coordinates (u, v) are metres (focal ``lambda``); pixels only in the images.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from app.sim.pipeline import LoopSettings
from app.sim.stages.stereo import (
    RigProjections,
    StackedPointLaw,
    StereoCell,
    StereoServo,
    epipolar_residual,
    image_coordinates,
    point_velocity,
    stacked_jacobian_px,
)
from app.world.stereo_rig import StereoRig

__all__ = [
    "StereoPointServo",
    "control",
    "epipolar_residual",
    "image_points",
    "stacked_jacobian",
    "taught_goal_px",
]


def image_points(rig: StereoRig, P_world: np.ndarray) -> np.ndarray:
    """f = [u1, v1, u2, v2] [m]: what ``rig``'s believed cameras make of the point's true
    pixels."""
    return image_coordinates(rig, rig.measure(P_world[None]))


def stacked_jacobian(rig: StereoRig, P_world: np.ndarray) -> np.ndarray:
    """The 4x6 Jacobian of V-E-1 at the point's true pixels
    (:func:`~app.sim.stages.stereo.stacked_jacobian_px`)."""
    return stacked_jacobian_px(rig, rig.measure(P_world[None]))


def control(rig: StereoRig, P_world, f_goal, gain: float, rows: Sequence[int]) -> np.ndarray:
    """V-E: the point's velocity [m/s] u = K J^+ (f_d - f) at the point's true pixels
    (:func:`~app.sim.stages.stereo.point_velocity`)."""
    return point_velocity(rig, rig.measure(P_world[None]), f_goal, gain, rows)


def taught_goal_px(rig: StereoRig, goal: np.ndarray) -> list[np.ndarray]:
    """The goal image, taught by showing: each camera's measured pixels (1,2) of the
    stationing point S (NaN where a camera does not see it)."""
    return [cam.measure(np.asarray(goal, dtype=float)[None]) for cam in rig.cameras]


class StereoPointServo(StereoServo):
    """The point-to-point stereo servo (see the module doc).

    ``cell``: the device holding the tool point (``cell.tool_ee``, one point) and the true
    rig; ``believed``: the rig the controller believes; ``goal`` [m]: S, whose measured pixels
    are f_d; ``gain`` K [1/s] and the ``rows`` of f the law uses; the run has converged when
    the point is within ``tolerance_m`` of S. The record holds, per sample, the state after
    its move: ``x, y, z`` [m], ``error_3d_m``, ``epipolar``, ``error_image_m`` [m] and
    ``limited``.
    """

    def __init__(
        self,
        cell: StereoCell,
        believed: StereoRig,
        goal,
        gain: float,
        rows: Sequence[int],
        tolerance_m: float,
        settings: LoopSettings,
        run_steps: int,
        seed: int = 0,
        meta: dict | None = None,
        draw: Callable[[StereoPointServo], Any] | None = None,
    ):
        self.start = cell.tool_world()[0].copy()  # [m]
        law = StackedPointLaw(taught_goal_px(cell.rig, goal), goal, gain, rows, tolerance_m)
        super().__init__(
            cell,
            RigProjections(("the tool point",)),
            believed,
            law,
            dict.fromkeys(StackedPointLaw.COLUMNS, ()),
            StackedPointLaw.COLUMNS,
            settings,
            run_steps,
            seed,
            meta,
            draw,
        )

    @property
    def P(self) -> np.ndarray:
        """The tool point now [m] (world)."""
        return self.world.tool_world()[0]

    @property
    def goal(self) -> np.ndarray:
        """S [m] (world)."""
        return self.law.goal

    @property
    def goal_px(self) -> list[np.ndarray]:
        """The taught goal pixels, per camera (1,2)."""
        return self.law.goal_px

    @property
    def f_goal(self) -> np.ndarray:
        """f_d (56) [m], through the believed cameras."""
        return self.law.f_goal(self.believed)

    def trail(self, samples: int) -> np.ndarray:
        """The point's start and its positions (M,3) [m] after the last ``samples`` samples."""
        rows = self.recorder.rows
        path = np.column_stack([rows[a][-samples:] for a in "xyz"]).reshape(-1, 3)
        return np.vstack([self.start[None], path])
