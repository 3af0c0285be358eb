"""The numbers of lesson 5c: the points, J and the general solution (49), and the camera's
motion along a null-space vector (53) of the first point.

The camera here moves among static points, so J is the camera-motion Jacobian (``-`` eq (47),
see :mod:`app.core.features`); its null space is that of (47).
"""

from __future__ import annotations

import numpy as np

from app.control.null_space import (
    condition_number,
    general_solution,
    image_acceleration,
    normalised_motion,
    null_space_vectors,
    printed_fourth_vector,
    pseudo_inverse,
    singular_values,
)
from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.core.fault import ServoFault
from app.core.features import jacobian_camera_motion
from app.course.lesson import Choice

ID = "5c-inverse-and-null-space"
CAMERA = Intrinsics()  # lambda = 8 mm, 10 um pixels, 640 x 480
M_DOF = 6
ARROW_S = 3.0  # [s] image arrows show this long a motion at f_dot and at J r_dot
MOTION_PERIOD_S = 4.0  # one back-and-forth along the chosen null-space vector
# The camera at the start: optical axis along world +x, image x along world -y, y down.
T_WORLD_CAM0 = geo.make_pose(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]),
                             [0.0, 0.0, 0.6])  # fmt: skip
# Where the points sit in the image, in units of ``spread`` (normalised coordinates u / lambda).
LAYOUT = np.array([[1.0, 0.7], [-1.0, 0.7], [-1.0, -0.7], [1.0, -0.7]])
B_NAMES = ("b1", "b2", "b3", "b4", "b5", "b6")


class Vector(Choice):
    """The direction the camera moves along, back and forth: a null-space vector (53) of the
    first point, the tutorial's misprinted n4, a mix, or the projected free vector of (49)."""

    NONE = "none"
    N1 = "n1"
    N2 = "n2"
    N3 = "n3"
    N4 = "n4"
    N4_PRINTED = "n4 printed"
    N1_PLUS_N3 = "n1 + n3"
    PROJECTED_B = "(I - J+J) b"


NULL_SPACE = (Vector.N1, Vector.N2, Vector.N3, Vector.N4)  # the rows of (53), in order


def points_cam0(params) -> np.ndarray:
    """The points (N,3) [m] in the start camera frame."""
    xy = params["spread"] * LAYOUT[: params["n_points"]]
    return params["depth_m"] * np.column_stack([xy, np.ones(len(xy))])


def image_of(P_cam: np.ndarray) -> np.ndarray:
    """Perspective projection (16): image-plane (u, v) [m] of points (N,3) in the camera."""
    return CAMERA.focal_m * P_cam[:, :2] / P_cam[:, 2:3]


def free_vector(params) -> np.ndarray:
    return np.array([params[n] for n in B_NAMES], dtype=float)


def requested_fdot(params, n_points: int) -> np.ndarray:
    """f_dot [m/s] in the image plane: the same (u, v) velocity for every point, plus a fixed
    random disagreement per feature (seed 5), converted from px/s."""
    px = np.tile([params["fdot_u_px"], params["fdot_v_px"]], (n_points, 1))
    px = px + params["fdot_noise_px"] * np.random.default_rng(5).standard_normal((4, 2))[:n_points]
    return (px * np.array(CAMERA.pixel_size_m)).reshape(-1)


def solve(params) -> dict:
    """J (at the start pose), f_dot, r_dot by (49) and what the readout reports."""
    P = points_cam0(params)
    uv = image_of(P)
    J = jacobian_camera_motion(uv, P[:, 2], CAMERA.focal_m)
    f_dot = requested_fdot(params, len(P))
    out = {"J": J, "uv": uv, "P": P, "f_dot": f_dot, "sv": singular_values(J),
           "cond": condition_number(J), "k": J.shape[0]}  # fmt: skip
    try:
        out["J_plus"] = pseudo_inverse(J)
        out["r_dot"] = general_solution(J, f_dot, free_vector(params))
        out["projector_b"] = (np.eye(M_DOF) - out["J_plus"] @ J) @ free_vector(params)
    except ServoFault as fault:
        out["fault"] = str(fault)
    return out


def motion_screw(params) -> np.ndarray | None:
    """The chosen null-space direction of the first point, normalised, or None."""
    name = params["vector"]
    if name == Vector.NONE:
        return None
    P = points_cam0(params)
    (u, v), z = image_of(P[:1])[0], P[0, 2]
    N = null_space_vectors(u, v, z, CAMERA.focal_m)
    if name == Vector.N4_PRINTED:
        n = printed_fourth_vector(u, v, z, CAMERA.focal_m)
    elif name == Vector.N1_PLUS_N3:
        n = normalised_motion(N[0], z) + normalised_motion(N[2], z)
    elif name == Vector.PROJECTED_B:
        n = solve(params).get("projector_b", np.zeros(M_DOF))
        if np.linalg.norm(n) <= 1e-9 * np.linalg.norm(free_vector(params)) or not n.any():
            return None  # k >= m (or b = 0): no null space to move along, only rounding
    else:
        n = N[NULL_SPACE.index(name)]
    return normalised_motion(n, z)


def predicted_drift_px(params) -> float:
    """The second-order drift [px] of the first point at the turning point ``s = amount``:
    ``amount^2 / 2 * |d^2 uv / ds^2|`` (:func:`app.control.null_space.image_acceleration`)."""
    n = motion_screw(params)
    if n is None:
        return 0.0
    a = image_acceleration(n, points_cam0(params)[0], CAMERA.focal_m)
    return float(0.5 * params["amount"] ** 2 * np.linalg.norm(a / CAMERA.pixel_size_m))
