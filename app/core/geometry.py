"""Poses, velocity screws and their algebra (tutorial Section II-A and II-B).

Conventions, stated once here and used everywhere:

* ``T_a_b`` is a 4x4 homogeneous matrix: the pose of frame ``b`` in frame ``a``. It maps
  ``b``-coordinates to ``a``-coordinates, ``P_a = T_a_b @ P_b`` (the tutorial's ``^a x_b``,
  eqs 1-2). Composition is ``T_a_c = T_a_b @ T_b_c`` (eqs 3-8).
* A velocity screw is a 6-vector ``[T; Omega]``: translation first [m/s], then angular
  velocity [rad/s]. Every screw is expressed in a named frame. This is also pinocchio's
  ``Motion`` order ``[linear; angular]``.
* Inside the code angles are radians; degrees only at the edges (pose strings, UI).

The heavy lifting (SE(3) exponential and logarithm, SO(3) exponential) is pinocchio's.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = [
    "A_of_point",
    "adjoint",
    "angle_axis_to_rotation",
    "compose",
    "compose_rt",
    "exp_screw",
    "format_pose",
    "inverse",
    "log_pose",
    "make_pose",
    "parse_pose",
    "pose_from_vector",
    "pose_to_vector",
    "pose_from_xyz_deg",
    "pose_to_xyz_deg",
    "rotation_angle",
    "rotation_to_angle_axis",
    "rotation_to_rpy",
    "rotation_to_xyz",
    "rotation_xyz",
    "rpy_to_rotation",
    "screw_transform",
    "skew",
    "transform_points",
]


def make_pose(R: np.ndarray | None = None, t=None) -> np.ndarray:
    """The 4x4 pose with rotation ``R`` (3x3, default I) and translation ``t`` [m] (default 0)."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if t is not None:
        T[:3, 3] = t
    return T


def compose(*poses: np.ndarray) -> np.ndarray:
    """``T_a_b @ T_b_c @ ...``: rotation (7) and translation (8) of the composition."""
    out = poses[0]
    for T in poses[1:]:
        out = out @ T
    return out


def compose_rt(R_x_y, t_x_y, R_y_z, t_y_z) -> tuple[np.ndarray, np.ndarray]:
    """``^x x_z = ^x x_y o ^y x_z`` written out.

    ``R_xz = R_xy R_yz`` (7) and ``t_xz = R_xy t_yz + t_xy`` (8).
    """
    R_x_y = np.asarray(R_x_y, dtype=float)
    return R_x_y @ R_y_z, R_x_y @ np.asarray(t_y_z, dtype=float) + t_x_y


def pose_to_vector(T: np.ndarray) -> np.ndarray:
    """The pose as ``r = [x, y, z, roll, pitch, yaw]`` in R^6 (m, rad; Section II-A).

    Roll-pitch-yaw is a local parameterisation: at pitch = +/-90 deg only roll -/+ yaw is
    defined (gimbal lock), and :func:`rotation_to_rpy` picks one of the many ``r``.
    """
    return np.concatenate([T[:3, 3], rotation_to_rpy(T[:3, :3])])


def pose_from_vector(r) -> np.ndarray:
    """Inverse of :func:`pose_to_vector`: the pose of ``r = [x, y, z, roll, pitch, yaw]``."""
    x, y, z, roll, pitch, yaw = (float(v) for v in r)
    return make_pose(rpy_to_rotation(roll, pitch, yaw), [x, y, z])


def inverse(T_a_b: np.ndarray) -> np.ndarray:
    """``T_b_a``, with ``R^T`` and ``-R^T t`` (no general 4x4 inverse)."""
    R = T_a_b[:3, :3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T_a_b[:3, 3]
    return out


def transform_points(T_a_b: np.ndarray, P_b: np.ndarray) -> np.ndarray:
    """Points (N,3) in frame b to frame a: ``R P + t`` (eq 2), row-wise."""
    return P_b @ T_a_b[:3, :3].T + T_a_b[:3, 3]


def skew(p) -> np.ndarray:
    """``sk(P)``, the matrix with ``sk(P) w = P x w`` (Section II-B, before eq 13)."""
    x, y, z = p
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def A_of_point(p) -> np.ndarray:
    """``A(P) = [I_3 | -sk(P)]`` (eq 14): ``P_dot = A(P) r_dot`` for a screw about the origin."""
    out = np.empty((3, 6))
    out[:, :3] = np.eye(3)
    out[:, 3:] = -skew(p)
    return out


def adjoint(T_a_b: np.ndarray) -> np.ndarray:
    """The 6x6 matrix mapping a screw expressed in frame b to the same motion in frame a.

    ``[T_a; W_a] = [[R, sk(t) R], [0, R]] [T_b; W_b]``; this is the screw transformation of
    Section II-B: ``T = R T_b - (R W_b) x t``, ``W = R W_b``.
    """
    R = T_a_b[:3, :3]
    out = np.zeros((6, 6))
    out[:3, :3] = R
    out[3:, 3:] = R
    out[:3, 3:] = skew(T_a_b[:3, 3]) @ R
    return out


def screw_transform(T_a_b: np.ndarray, screw_b: np.ndarray) -> np.ndarray:
    """The screw ``screw_b`` (expressed in frame b) expressed in frame a (Section II-B)."""
    R = T_a_b[:3, :3]
    w_a = R @ screw_b[3:]
    out = np.empty(6)
    out[:3] = R @ screw_b[:3] + np.cross(T_a_b[:3, 3], w_a)
    out[3:] = w_a
    return out


def exp_screw(screw_b: np.ndarray, duration: float) -> np.ndarray:
    """The exact displacement ``T_b_b'`` of frame b holding the constant screw ``screw_b``.

    ``screw_b`` [m/s, rad/s] is expressed in the moving frame b itself; after ``duration`` [s]
    the frame is at ``T_w_b @ exp_screw(screw_b, duration)``. This is the SE(3) exponential
    (pinocchio's ``exp6``), exact for any duration, not a first-order step.
    """
    return pin.exp6(np.asarray(screw_b, dtype=float) * duration).homogeneous


def log_pose(T_a_b: np.ndarray) -> np.ndarray:
    """The constant screw [T; Omega], held for 1 s, that moves frame a onto frame b (``log6``)."""
    return pin.log6(pin.SE3(T_a_b[:3, :3], T_a_b[:3, 3])).vector


def angle_axis_to_rotation(theta_u) -> np.ndarray:
    """Rotation matrix from the angle-axis vector ``theta * u`` [rad] (Rodrigues, ``exp3``)."""
    return pin.exp3(np.asarray(theta_u, dtype=float))


def rotation_to_angle_axis(R: np.ndarray) -> np.ndarray:
    """The angle-axis vector ``theta * u`` [rad], ``0 <= theta <= pi`` (``log3``)."""
    return pin.log3(np.asarray(R, dtype=float))


def rotation_angle(R: np.ndarray) -> float:
    """The angle [rad] of the rotation R, robust near 0 and pi."""
    c = (np.trace(R) - 1.0) / 2.0
    s = np.linalg.norm([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2.0
    return float(np.arctan2(s, c))


def rpy_to_rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Roll-pitch-yaw [rad] (Craig's convention, ``R = Rz(yaw) Ry(pitch) Rx(roll)``)."""
    return pin.rpy.rpyToMatrix(roll, pitch, yaw)


def rotation_to_rpy(R: np.ndarray) -> np.ndarray:
    """Inverse of :func:`rpy_to_rotation`: ``[roll, pitch, yaw]`` [rad], pitch in [-pi/2, pi/2]."""
    return pin.rpy.matrixToRpy(np.asarray(R, dtype=float))


def _rot(axis: int, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R = np.eye(3)
    R[i, i] = R[j, j] = c
    R[i, j], R[j, i] = -s, s
    return R


def rotation_xyz(rx: float, ry: float, rz: float) -> np.ndarray:
    """``R = Rx(rx) Ry(ry) Rz(rz)`` [rad]: the angles of a pose string (see :func:`parse_pose`)."""
    return _rot(0, rx) @ _rot(1, ry) @ _rot(2, rz)


def rotation_to_xyz(R: np.ndarray) -> np.ndarray:
    """Inverse of :func:`rotation_xyz`: ``[rx, ry, rz]`` [rad] with ``ry`` in [-pi/2, pi/2]."""
    cos_ry = float(np.hypot(R[0, 0], R[0, 1]))
    ry = np.arctan2(R[0, 2], cos_ry)  # accurate near +/-90 deg, unlike arcsin
    if cos_ry > 1e-12:
        rx = np.arctan2(-R[1, 2], R[2, 2])
        rz = np.arctan2(-R[0, 1], R[0, 0])
    else:  # gimbal lock: only rx +/- rz is defined; put it all in rx
        rx = np.arctan2(R[2, 1], R[1, 1])
        rz = 0.0
    return np.array([rx, ry, rz])


def pose_from_xyz_deg(values) -> np.ndarray:
    """The pose of ``(x, y, z [m], rx, ry, rz [deg])`` with ``R = Rx Ry Rz``."""
    x, y, z, rx, ry, rz = (float(v) for v in values)
    return make_pose(rotation_xyz(*np.radians([rx, ry, rz])), [x, y, z])


def pose_to_xyz_deg(T: np.ndarray) -> np.ndarray:
    """Inverse of :func:`pose_from_xyz_deg`: ``[x, y, z, rx, ry, rz]`` in metres and degrees."""
    return np.concatenate([T[:3, 3], np.degrees(rotation_to_xyz(T[:3, :3]))])


def parse_pose(text: str) -> np.ndarray:
    """Parse ``"x,y,z,rx,ry,rz"`` (metres, degrees, ``R = Rx(rx) Ry(ry) Rz(rz)``) to a pose.

    Raises ``ValueError`` with a readable message on anything else.
    """
    parts = [p.strip() for p in str(text).replace(";", ",").split(",")]
    if len(parts) != 6:
        raise ValueError(f"a pose is 6 numbers 'x,y,z,rx,ry,rz' (m, deg), got {len(parts)}")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"a pose is 6 numbers 'x,y,z,rx,ry,rz' (m, deg), got {text!r}") from None
    if not all(np.isfinite(values)):
        raise ValueError("a pose must be finite")
    return pose_from_xyz_deg(values)


def format_pose(T: np.ndarray, digits: int = 6) -> str:
    """The pose string of ``T`` (inverse of :func:`parse_pose`), ``digits`` after the point."""

    def fmt(v: float) -> str:
        text = f"{v:.{digits}f}".rstrip("0").rstrip(".")
        return "0" if text in ("", "-0") else text

    return ",".join(fmt(v) for v in pose_to_xyz_deg(T))


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """``T_a_cam`` of a camera at ``eye`` looking at ``target`` (both in frame a) [m].

    The camera's axes are OpenCV's: z points at the target, x to the right, y down, with the
    image's "up" toward ``up`` (made orthogonal to the line of sight; it must not be parallel
    to it). The one look-at of the course: every camera placed by aiming it comes from here.
    """
    eye = np.asarray(eye, dtype=float)
    z = np.asarray(target, dtype=float) - eye
    if not np.linalg.norm(z) > 1e-9:
        raise ValueError("look_at: the eye and the target are the same point")
    z /= np.linalg.norm(z)
    x = np.cross(-np.asarray(up, dtype=float), z)
    if not np.linalg.norm(x) > 1e-9:
        raise ValueError("look_at: the 'up' direction is along the line of sight")
    x /= np.linalg.norm(x)
    return make_pose(np.column_stack([x, np.cross(z, x), z]), eye)
