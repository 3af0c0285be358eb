"""Image-based servoing with two fixed cameras (tutorial V-E): stacked point Jacobians (V-E-1)
and point-to-line errors by scalar triple products, eqs (57)-(59) (V-E-2).

The tool is rigid and moves with the screw ``u = [T; Omega]`` [m/s, rad/s] of a frame F fixed
to it; ``T_cam_F`` is F's pose in a camera, so that ``adjoint(T_cam_F) u`` is the same motion
in that camera's frame, where eq (47) applies (:func:`app.core.features.jacobian_point_motion`: a
point moving before a fixed camera). Image-plane coordinates ``(u, v)`` are metres and
``lambda`` is the focal length [m]; a "homogeneous image point" is ``[u, v, lambda]``, the
vector from the optical centre to the image point (57).

Three image points are colinear exactly when their homogeneous vectors are coplanar, i.e.
when the triple product (57) vanishes. Colinearity survives any homography of the image, so
the zero set of (57) computed with wrong intrinsics (a wrong ``lambda`` or principal point)
is the zero set of the true one: the task's accuracy does not depend on calibration (V-F).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.core import geometry as geo
from app.core.features import jacobian_point_motion

__all__ = [
    "LineTask",
    "homogeneous",
    "image_line_distance",
    "line_errors",
    "line_jacobian",
    "plane_angle",
    "point_jacobian",
    "stacked_point_jacobian",
    "triple_product_error",
    "triple_product_jacobian",
]


def point_jacobian(uv, depth_m: float, focal_m: float, T_cam_F: np.ndarray) -> np.ndarray:
    """The 2x6 Jacobian of one image point for the tool screw ``u`` in F: ``f_dot = J u``.

    Eq (47) at ``uv`` [m] and ``depth_m`` (the point's z in the camera), times the screw
    transformation ``adjoint(T_cam_F)`` of F's screw into the camera frame (Section II-B).
    """
    return jacobian_point_motion(uv, [depth_m], focal_m) @ geo.adjoint(T_cam_F)


def stacked_point_jacobian(
    uvs: Sequence, depths_m: Sequence[float], focals_m: Sequence[float], T_cams_F: Sequence
) -> np.ndarray:
    """(47) of one point in every camera, stacked (V-E-1): the (2n,6) Jacobian of
    ``f = [u^1, v^1, u^2, v^2, ...]``, camera by camera. Two cameras give 4x6 of rank 3."""
    return np.vstack(
        [
            point_jacobian(uv, z, lam, T)
            for uv, z, lam, T in zip(uvs, depths_m, focals_m, T_cams_F, strict=True)
        ]
    )


def homogeneous(uv, focal_m: float) -> np.ndarray:
    """``[u, v, lambda]`` [m]: the vector from the optical centre to the image point (57)."""
    return np.array([uv[0], uv[1], focal_m], dtype=float)


def triple_product_error(s1_uv, s2_uv, p_uv, focal_m: float) -> float:
    """Eq (57): ``e_pl = ([u1, v1, lambda] x [u2, v2, lambda]) . [u, v, lambda]`` [m^3].

    Zero exactly when the image of P is on the image line through the images of S1 and S2.
    """
    n = np.cross(homogeneous(s1_uv, focal_m), homogeneous(s2_uv, focal_m))
    return float(n @ homogeneous(p_uv, focal_m))


def triple_product_jacobian(s1_uv, s2_uv, J_p: np.ndarray, focal_m: float) -> np.ndarray:
    """Eq (59): ``J_pl = ([u1, v1, lambda] x [u2, v2, lambda])^T [J_p; 0]``, (1,6).

    ``J_p`` (2,6) is the image Jacobian of P; lambda does not move, hence the zero row. S1
    and S2 are fixed in the world and seen by a fixed camera: their images do not move.
    """
    n = np.cross(homogeneous(s1_uv, focal_m), homogeneous(s2_uv, focal_m))
    return (n[:2] @ J_p)[None, :]


def image_line_distance(s1_uv, s2_uv, p_uv) -> float:
    """Distance [m, in the image plane] of the image of P from the line through the images
    of S1 and S2 (what a student measures on the screen; zero with (57))."""
    a, b, p = (np.asarray(x, dtype=float) for x in (s1_uv, s2_uv, p_uv))
    d = b - a
    return float(abs(d[0] * (p[1] - a[1]) - d[1] * (p[0] - a[0])) / np.linalg.norm(d))


@dataclass(frozen=True)
class LineTask:
    """Tool point ``point`` to the line through stationing points ``line = (i, j)``."""

    point: int
    line: tuple[int, int]


def line_errors(
    uv_tool: Sequence[np.ndarray],
    uv_station: Sequence[np.ndarray],
    focals_m: Sequence[float],
    tasks: Sequence[LineTask],
) -> np.ndarray:
    """Eq (58) stacked over tasks: ``[e^1_1, e^2_1, e^1_2, e^2_2, ...]`` [m^3], task by task
    and camera by camera. ``uv_tool[c]`` (N,2), ``uv_station[c]`` (M,2): camera c's image
    points [m] of the tool points and the stationing points."""
    return np.array(
        [
            triple_product_error(st[task.line[0]], st[task.line[1]], tool[task.point], lam)
            for task in tasks
            for tool, st, lam in zip(uv_tool, uv_station, focals_m, strict=True)
        ]
    )


def line_jacobian(
    uv_tool: Sequence[np.ndarray],
    uv_station: Sequence[np.ndarray],
    depths_m: Sequence[np.ndarray],
    focals_m: Sequence[float],
    T_cams_F: Sequence[np.ndarray],
    tasks: Sequence[LineTask],
) -> np.ndarray:
    """The Jacobian of :func:`line_errors` for the tool screw in F, (2T,6): eq (59) for each
    task in each camera, with (47) carried to F by each camera's screw transformation (V-E-2:
    one task gives 2 rows, two tasks 4 for a 4-DOF positioning, three 6 for a rigid one).
    ``depths_m[c]`` (N,): the tool points' depths in camera c."""
    rows = []
    for task in tasks:
        for tool, st, z, lam, T in zip(
            uv_tool, uv_station, depths_m, focals_m, T_cams_F, strict=True
        ):
            J_p = point_jacobian(tool[task.point], z[task.point], lam, T)
            rows.append(triple_product_jacobian(st[task.line[0]], st[task.line[1]], J_p, lam))
    return np.vstack(rows) if rows else np.zeros((0, 6))


def plane_angle(C1, C2, S1, S2) -> float:
    """The angle [rad, 0 to pi/2] between the planes (C1, S1, S2) and (C2, S1, S2): each
    optical centre with the line. Their intersection is the line (V-E-2) unless the angle is
    zero: the stationing points are coplanar with both optical centres, the singular
    configuration of V-F."""
    C1, C2, S1, S2 = (np.asarray(x, dtype=float) for x in (C1, C2, S1, S2))
    n1 = np.cross(S1 - C1, S2 - C1)
    n2 = np.cross(S1 - C2, S2 - C2)
    return float(np.arctan2(np.linalg.norm(np.cross(n1, n2)), abs(n1 @ n2)))
