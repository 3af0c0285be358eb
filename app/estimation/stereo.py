"""A point from two or more cameras by stacking linear equations (tutorial IV-C-2a, 35-36).

Camera i at ``a_x_ci`` sees the point ``aP = [x, y, z]^T`` (in a base frame a) at

    (35)  p_i = [u_i, v_i]^T = lambda / (z . aP + t_z) [x . aP + t_x, y . aP + t_y]^T

where ``x, y, z`` are the rows of ``ci_R_a`` and ``ci_t_a = [t_x, t_y, t_z]^T`` (the
inverse of the camera's pose). Multiplying through by the denominator,

    (36)  A_i(p_i) aP = b_i(p_i),   A_i = [lambda x - u_i z; lambda y - v_i z],
                                    b_i = [u_i t_z - lambda t_x; v_i t_z - lambda t_y],

two equations linear in ``aP``. Stacking them for two cameras gives 4 equations in 3
unknowns, solved in the least-squares sense; more cameras add rows. ``(u, v)`` are
image-plane coordinates [m] and ``lambda`` the focal length [m], as in (16).

The least-squares solution of (36) minimises an algebraic error, not the image distance:
each camera's rows are weighted by the point's depth in it. ``cv2.triangulatePoints``
solves the same rows in homogeneous form (``[A_i | -b_i] [aP; 1] = 0`` by SVD); the two
agree exactly on exact data.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.core import geometry as geo

__all__ = ["Triangulation", "point_equations", "triangulate", "triangulate_rig"]


def point_equations(
    uv: np.ndarray, focal_m: float, T_cam_a: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(A_i, b_i)`` of eq (36) for image points ``uv`` [m] of a camera with focal length
    ``focal_m`` whose base-to-camera transform is ``T_cam_a``: A (2,3) and b (2,) for one
    point (2,), or (N,2,3) and (N,2) for N points (N,2)."""
    uv = np.asarray(uv, dtype=float)
    u, v = uv[..., 0:1], uv[..., 1:2]
    R, t = T_cam_a[:3, :3], T_cam_a[:3, 3]
    x, y, z = R  # rows of c_R_a
    lam = focal_m
    A = np.stack([lam * x - u * z, lam * y - v * z], axis=-2)
    b = np.concatenate([u * t[2] - lam * t[0], v * t[2] - lam * t[1]], axis=-1)
    return A, b


@dataclass(frozen=True)
class Triangulation:
    """Points reconstructed by (36), with how well the stacked system determines them."""

    points_a: np.ndarray  # (N,3) [m]; NaN where a point was not seen by two cameras
    residual_m: np.ndarray  # (N,) |A P - b| / lambda: 0 when the rays meet [m, roughly]
    condition: np.ndarray  # (N,) of the stacked A: large when the rays are nearly parallel


def triangulate(
    uv: Sequence[np.ndarray], focal_m: Sequence[float], T_a_cam: Sequence[np.ndarray]
) -> Triangulation:
    """Points (N,3) in frame a from their images in two or more cameras, eq (36) stacked.

    ``uv[i]`` (N,2) are image-plane coordinates [m] in camera i (NaN rows: not seen),
    ``focal_m[i]`` its focal length, ``T_a_cam[i]`` its pose in frame a. Each point uses the
    cameras that saw it (the rows of the others are zero); with fewer than two its row is
    NaN. All points are solved at once, by the SVD of each stacked A.
    """
    if not (len(uv) == len(focal_m) == len(T_a_cam)) or len(uv) < 2:
        raise ValueError("triangulate needs the image points, focal length and pose of 2+ cameras")
    uv = [np.asarray(q, dtype=float).reshape(-1, 2) for q in uv]
    n = len(uv[0])
    if any(len(q) != n for q in uv):
        raise ValueError("triangulate: every camera must list the same N points")
    rows_A, rows_b, seen = [], [], []
    for q, f, T in zip(uv, focal_m, T_a_cam, strict=True):
        ok = np.all(np.isfinite(q), axis=1)
        A, b = point_equations(np.where(ok[:, None], q, 0.0), f, geo.inverse(np.asarray(T)))
        rows_A.append(A * ok[:, None, None])
        rows_b.append(b * ok[:, None])
        seen.append(ok)
    A = np.concatenate(rows_A, axis=1)  # (N, 2m, 3)
    b = np.concatenate(rows_b, axis=1)  # (N, 2m)
    U, S, Vt = np.linalg.svd(A, full_matrices=False)
    enough = (np.sum(seen, axis=0) >= 2) & (S[:, -1] > 0)
    S_safe = np.where(S > 0, S, 1.0)
    P = np.einsum("nji,nj->ni", Vt, np.einsum("nkj,nk->nj", U, b) / S_safe)
    residual = np.linalg.norm(np.einsum("nkj,nj->nk", A, P) - b, axis=1) / np.mean(focal_m)
    condition = np.where(enough, S[:, 0] / S_safe[:, -1], np.inf)
    P[~enough] = np.nan
    residual[~enough] = np.nan
    return Triangulation(P, residual, condition)


def triangulate_rig(rig, px: Sequence[np.ndarray]) -> Triangulation:
    """World points from every camera's measured pixels of a
    :class:`~app.world.stereo_rig.StereoRig`, by eq (36) stacked, through the *believed*
    cameras (their calibration errors go into the result)."""
    return triangulate(
        [cam.believed_uv(p) for cam, p in zip(rig.cameras, px, strict=True)],
        [cam.intrinsics_believed.focal_m for cam in rig.cameras],
        [cam.T_world_cam_believed for cam in rig.cameras],
    )
