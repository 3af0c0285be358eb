"""Point features and their image Jacobians (tutorial Sections II-D and V-B).

A point feature is the pair ``(u, v)`` of image-plane coordinates [m]; ``k/2`` points stack to
the feature vector ``f = [u1, v1, ..., u_{k/2}, v_{k/2}]``.

**The sign of the image Jacobian.** Eq (47) gives the image velocity of a point that moves
with the screw ``(T, Omega)`` *relative to a fixed camera* (the tutorial's end-effector point
seen by a fixed camera): :func:`jacobian_point_motion`. An eye-in-hand camera that moves with
the screw ``v`` (expressed in its own frame) among static points sees each point move with
``(T, Omega) = -v``, so its Jacobian is the negative: :func:`jacobian_camera_motion`. Applying
the tutorial's ``u`` as a camera velocity moves the camera the wrong way.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "jacobian_camera_motion",
    "jacobian_point_motion",
    "stack",
    "unstack",
]


def stack(uv: np.ndarray) -> np.ndarray:
    """Points (N,2) to the feature vector ``f`` (2N,) = ``[u1, v1, u2, v2, ...]``."""
    return np.asarray(uv).reshape(-1)


def unstack(f: np.ndarray) -> np.ndarray:
    """The feature vector (2N,) back to points (N,2)."""
    return np.asarray(f).reshape(-1, 2)


def jacobian_point_motion(
    uv: np.ndarray, depth: np.ndarray, focal_m: float, out: np.ndarray | None = None
) -> np.ndarray:
    """The stacked image Jacobian (48) of points moving relative to a fixed camera.

    Rows ``2i, 2i+1`` are eq (47) for point i at image-plane coordinates ``uv[i]`` [m] and
    depth ``depth[i]`` [m]; columns act on ``[Tx, Ty, Tz, wx, wy, wz]`` (the point's screw,
    in the camera frame). ``out`` (2N,6) may be passed to avoid an allocation.
    """
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    n = uv.shape[0]
    if out is not None and out.shape == (2 * n, 6) and out.flags.c_contiguous:
        J = out
    else:
        J = np.empty((2 * n, 6))
    lam = focal_m
    u = uv[:, 0]
    v = uv[:, 1]
    inv_z = 1.0 / np.asarray(depth, dtype=float)
    uv_lam = u * v / lam
    Jr = J.reshape(n, 12)  # row pairs side by side: [u-row | v-row] of each point
    Jr[:, 0] = lam * inv_z
    Jr[:, 1] = 0.0
    Jr[:, 2] = -u * inv_z
    Jr[:, 3] = -uv_lam
    Jr[:, 4] = lam + u * u / lam
    Jr[:, 5] = -v
    Jr[:, 6] = 0.0
    Jr[:, 7] = Jr[:, 0]
    Jr[:, 8] = -v * inv_z
    Jr[:, 9] = -lam - v * v / lam
    Jr[:, 10] = uv_lam
    Jr[:, 11] = u
    if out is not None and J is not out:
        out[...] = J  # any other layout (or a wrong shape, which raises) gets a copy
        return out
    return J


def jacobian_camera_motion(
    uv: np.ndarray, depth: np.ndarray, focal_m: float, out: np.ndarray | None = None
) -> np.ndarray:
    """The stacked image Jacobian of static points seen by a camera moving with screw ``v``.

    ``f_dot = J v`` with ``v = [T; Omega]`` the camera's screw in its own frame. It is
    ``-jacobian_point_motion`` (see the module docstring); in normalised coordinates
    ``x = u / lambda`` it is ViSP's and Corke's interaction matrix ``L``.
    """
    J = jacobian_point_motion(uv, depth, focal_m, out)
    np.negative(J, out=J)
    return J
