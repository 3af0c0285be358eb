"""The image-plane velocity field of each column of the point Jacobian (47) (Section V-B).

Column j of (47) at an image point ``(u, v)`` on a fronto-parallel plane at depth ``z`` is the
image velocity [m/s on the image plane] that a unit motion along degree of freedom j (1 m/s or
1 rad/s of the point's screw ``[Tx, Ty, Tz, wx, wy, wz]`` in the camera frame) causes there.
Over a grid of image points this is a flow field; pass ``sign=-1`` for the moving-camera form
(static points, camera screw ``v``: the points move with ``-v``).
"""

from __future__ import annotations

import numpy as np

from app.core.features import jacobian_camera_motion, jacobian_point_motion

__all__ = ["COLUMN_NAMES", "column_fields", "image_grid"]

COLUMN_NAMES = ("Tx", "Ty", "Tz", "wx", "wy", "wz")  # the screw's components, in order


def image_grid(half_width_m: float, half_height_m: float, nx: int, ny: int) -> np.ndarray:
    """Image-plane points (ny*nx, 2) [m] at the centres of an ny x nx tiling of the sensor."""
    u = (np.arange(nx) + 0.5) / nx * 2.0 * half_width_m - half_width_m
    v = (np.arange(ny) + 0.5) / ny * 2.0 * half_height_m - half_height_m
    uu, vv = np.meshgrid(u, v)
    return np.c_[uu.ravel(), vv.ravel()]


def column_fields(uv: np.ndarray, depth_m: float, focal_m: float, sign: float = 1.0) -> np.ndarray:
    """The six fields (6, N, 2) [m/s per unit screw]: ``out[j, i]`` is column j of (47) at
    image point ``uv[i]`` with depth ``depth_m`` (``sign`` -1: the moving-camera Jacobian)."""
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    depth = np.full(len(uv), float(depth_m))
    jac = jacobian_point_motion if sign > 0 else jacobian_camera_motion
    J = jac(uv, depth, focal_m)  # (2N, 6), rows u_i, v_i
    return J.reshape(len(uv), 2, 6).transpose(2, 0, 1).copy()
