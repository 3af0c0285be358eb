"""Two fixed cameras servo a point to a point (tutorial V-E-1, eq 56): the model, the law and
the loop's step.

A point on the tool, moved by an ideal Cartesian motion (its velocity in the base frame,
integrated by Euler over each period), is seen by a stereo rig. Each camera's point Jacobian
(47), carried into the base frame by the screw transformation of that camera, stacks into the
4x6 Jacobian of the error (56), ``e_pp = f - f_d``: rank 3, since a point has three degrees of
freedom. The law ``u = -K J^+ e_pp = K J^+ (f_d - f)`` on a chosen subset of the rows of
``f = [u1, v1, u2, v2]`` drives the point to its goal; the fourth coordinate is redundant, tied
to the others by the epipolar constraint.

Image-plane coordinates (u, v) are metres (focal ``lambda``); pixels only in the images. The
depths of the Jacobian come from the point triangulated (36) in the believed cameras.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from app.control import stereo as sv
from app.core import geometry as geo
from app.estimation.stereo import triangulate_rig
from app.world.stereo_rig import StereoRig

__all__ = [
    "StereoPointServo",
    "control",
    "epipolar_residual",
    "image_points",
    "stacked_jacobian",
]


def image_points(rig: StereoRig, P_world: np.ndarray) -> np.ndarray:
    """f = [u1, v1, u2, v2] [m]: the point's true image-plane coordinates in both cameras."""
    return np.concatenate([cam.believed_uv(cam.measure(P_world[None])[0]) for cam in rig.cameras])


def stacked_jacobian(rig: StereoRig, P_world: np.ndarray) -> np.ndarray:
    """The 4x6 Jacobian of V-E-1, (47) stacked: f_dot = J r_dot, r_dot the tool's screw in
    the base frame (:func:`app.control.stereo.stacked_point_jacobian` with F the base).

    Depths come from the triangulated point (36), in the believed cameras.
    """
    px = rig.measure(P_world[None])
    P_est = triangulate_rig(rig, px).points_a[0]
    return sv.stacked_point_jacobian(
        [cam.believed_uv(q[0]) for cam, q in zip(rig.cameras, px, strict=True)],
        [geo.transform_points(cam.T_cam_world_believed, P_est[None])[0, 2] for cam in rig.cameras],
        [cam.intrinsics_believed.focal_m for cam in rig.cameras],
        [cam.T_cam_world_believed for cam in rig.cameras],
    )


def epipolar_residual(rig: StereoRig, f: np.ndarray) -> float:
    """x2^T E x1 for the pair f = [u1, v1, u2, v2] [m], x_i = [u_i/lambda, v_i/lambda, 1]
    [m, as t]: zero exactly when the two rays meet."""
    x1 = np.append(f[:2] / rig[0].intrinsics.focal_m, 1.0)
    x2 = np.append(f[2:] / rig[1].intrinsics.focal_m, 1.0)
    return float(x2 @ rig.essential() @ x1)


def control(rig: StereoRig, P_world, f_goal, gain: float, rows: Sequence[int]) -> np.ndarray:
    """V-E: the point's velocity [m/s] u = K J^+ (f_d - f) on the rows ``rows`` of
    ``[u1, v1, u2, v2]`` of J's translation block (4x3); ``gain`` K [1/s]."""
    J3 = stacked_jacobian(rig, P_world)[:, :3][rows]
    e = (f_goal - image_points(rig, P_world))[rows]
    return gain * np.linalg.pinv(J3) @ e


class StereoPointServo:
    """The state of one point-to-point stereo servo run and its step.

    ``P`` [m] the point now (base frame), ``start`` and ``goal`` [m]; ``f_goal`` its goal's
    image coordinates (56), NaN where the goal is outside a camera's image; the run has
    converged when the point is within ``tolerance_m`` of its goal (3D).
    """

    def __init__(self, rig: StereoRig, start, goal, tolerance_m: float):
        self.rig = rig
        self.start = np.array(start, dtype=float)
        self.P = self.start.copy()
        self.goal = np.array(goal, dtype=float)
        self.f_goal = image_points(rig, self.goal)
        self.tolerance_m = tolerance_m

    def step(self, dt: float, gain: float, rows: Sequence[int]) -> tuple[dict | None, str | None]:
        """One sample of ``dt`` [s]: sense, the law on ``rows``, the point moved by ``dt u``.

        Returns the sample's record (the point [m], its 3D error [m], the epipolar residual
        and the image error [m] after the move; None when no sample was taken) and why the
        run stops (None while it goes on).
        """
        rig, P = self.rig, self.P
        if not np.all(np.isfinite(image_points(rig, P))):
            return None, "the point left a camera's image"
        u = control(rig, P, self.f_goal, gain, rows)
        self.P = P = P + dt * u
        f = image_points(rig, P)
        err = float(np.linalg.norm(P - self.goal))
        row = dict(x=P[0], y=P[1], z=P[2], error_3d_m=err,
                   epipolar=epipolar_residual(rig, f) if np.all(np.isfinite(f)) else np.nan,
                   error_image_m=float(np.linalg.norm(self.f_goal - f)))  # fmt: skip
        return row, ("converged" if err < self.tolerance_m else None)
