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


class StackedJacobian:
    """A fast evaluator of the stacked Jacobian (48) for ``n`` points and focal ``focal_m``.

    Each point's row pair is a linear map of its monomials ``[1/z, u/z, v/z, uv, u^2, v^2,
    u, v, 1]``: one small matrix product instead of a dozen column writes. ``sign`` +1 gives
    :func:`jacobian_point_motion`, -1 :func:`jacobian_camera_motion` (equal to them to
    rounding; the functions above are the readable reference).
    """

    def __init__(self, n: int, focal_m: float, sign: float = -1.0):
        lam = float(focal_m)
        C = np.zeros((9, 12))  # monomial -> [u-row | v-row] coefficients, eq (47)
        C[0, 0] = C[0, 7] = lam  # lambda / z
        C[1, 2] = C[2, 8] = -1.0  # -u/z, -v/z
        C[3, 3], C[3, 10] = -1.0 / lam, 1.0 / lam  # -uv/lambda, uv/lambda
        C[4, 4], C[8, 4] = 1.0 / lam, lam  # (lambda^2 + u^2) / lambda
        C[5, 9], C[8, 9] = -1.0 / lam, -lam  # (-lambda^2 - v^2) / lambda
        C[7, 5], C[6, 11] = -1.0, 1.0  # -v, u
        self.n = n
        self.focal_m = lam
        self._C = sign * C
        self._M = np.empty((n, 9))
        self._M[:, 8] = 1.0
        self._out = np.empty((2 * n, 6))

    def __call__(self, uv: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """The (2n,6) Jacobian at ``uv`` (n,2) [m] and ``depth`` (n,) [m] (a reused buffer)."""
        M = self._M
        np.divide(1.0, depth, out=M[:, 0])
        np.multiply(uv, M[:, :1], out=M[:, 1:3])
        np.multiply(uv[:, 0], uv[:, 1], out=M[:, 3])
        np.multiply(uv, uv, out=M[:, 4:6])
        M[:, 6:8] = uv
        np.matmul(M, self._C, out=self._out.reshape(self.n, 12))
        return self._out
