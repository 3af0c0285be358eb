"""Pose-based motion (tutorial Section IV-B, eqs 32-34): the error ``e_x_e*`` and its laws.

The task: bring the end-effector frame e to a *stationing pose* ``t_x_e*`` given in the
target's frame t. Its kinematic error (32) is the pose of the goal frame e* seen from e::

    E_rp = e_x_e* = e_x_0 o x_t o t_x_e*

identity when the task is done. What the controller computes is an estimate: the target pose
comes from the image (``c_x_t``, Section IV-C), the rest from calibration and kinematics,
depending on what the camera sees:

* :func:`pose_error_eol_fixed`: a free-standing camera, the end-effector not observed (EOL):
  ``x_e`` from the kinematics, ``x_t = x_c o c_x_t`` through the believed camera pose;
* :func:`pose_error_eol_eye_in_hand`: a camera on the hand (EOL): ``e_x_c o c_x_t o t_x_e*``,
  the kinematics drop out as in (23) and the hand-eye pose ``e_x_c`` stays;
* :func:`pose_error_ecl`: the camera also sees the end-effector (ECL, the rewritten (32)):
  ``e_x_c o c_x_t o t_x_e*`` with ``e_x_c`` the inverse of the *observed* ``c_x_e``; neither
  the kinematics nor the camera's pose in the world appear.

The laws (33)-(34) turn the error's angle-axis rotation ``theta k`` and translation ``t``
into a screw. Write ``E = (R, t)`` and ``theta k = log(R)``: the rotation that turns e onto
e* and the position of e*'s origin, both in e coordinates. Then, with gains ``k1, k2 > 0``
[1/s]:

* in end-effector coordinates (:func:`law_ee`): ``^e Omega = k1 theta k``, ``^e T = k2 t``.
  The translation of a screw in a frame is the velocity of that frame's origin, so the origin
  of e moves straight at e*'s origin and ``theta`` decays as ``exp(-k1 t)`` about a fixed axis;
* in base coordinates (:func:`law_base`, the tutorial's form): ``Omega = k1 theta R_e k``
  (33) and ``T = k2 R_e t - Omega x t_e`` (34), ``t_e`` the end-effector's origin in the
  base. The base screw's ``T`` is the velocity of the body point at the base origin, so the
  rotation's own contribution ``Omega x t_e`` (eq 12) is subtracted, as in (31). The tutorial
  prints the cross product of (34) the other way round, ``t_e x Omega``; with (12) that would
  move e's origin by ``2 Omega x t_e`` off the straight line (tested).

Both forms are the same motion: :func:`law_base` is :func:`law_ee` expressed in the base
(the screw transformation of Section II-B). Screws are ``[T; Omega]`` [m/s, rad/s].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.core import geometry as geo

__all__ = [
    "AngleAxisError",
    "decompose",
    "law_base",
    "law_ee",
    "pose_error_ecl",
    "pose_error_eol_eye_in_hand",
    "pose_error_eol_fixed",
]


def pose_error_eol_fixed(
    T_world_ee: np.ndarray,
    T_world_cam: np.ndarray,
    T_cam_target: np.ndarray,
    T_target_ee_star: np.ndarray,
) -> np.ndarray:
    """Eq (32), free-standing camera, EOL: ``e_x_e* = e_x_0 o (x_c o c_x_t) o t_x_e*``.

    ``T_world_ee`` from the robot's kinematics, ``T_world_cam`` the believed camera pose,
    ``T_cam_target`` the target pose estimated from the image; errors in any of them move
    the equilibrium.
    """
    return geo.inverse(T_world_ee) @ T_world_cam @ T_cam_target @ T_target_ee_star


def pose_error_eol_eye_in_hand(
    T_ee_cam: np.ndarray, T_cam_target: np.ndarray, T_target_ee_star: np.ndarray
) -> np.ndarray:
    """Eq (32) for a camera on the end-effector, EOL: ``e_x_e* = e_x_c o c_x_t o t_x_e*``.

    ``e_x_0 o 0_x_c`` is the hand-eye pose ``e_x_c``: the kinematics drop out, as in (23);
    an error in the believed ``T_ee_cam`` moves the equilibrium.
    """
    return T_ee_cam @ T_cam_target @ T_target_ee_star


def pose_error_ecl(
    T_cam_ee: np.ndarray, T_cam_target: np.ndarray, T_target_ee_star: np.ndarray
) -> np.ndarray:
    """Eq (32) rewritten for ECL: ``e_x_e* = (c_x_e)^-1 o c_x_t o t_x_e*``.

    Both ``T_cam_ee`` and ``T_cam_target`` are estimated from the same image: the robot's
    kinematics and the camera's pose in the world have dropped out.
    """
    return geo.inverse(T_cam_ee) @ T_cam_target @ T_target_ee_star


@dataclass(frozen=True)
class AngleAxisError:
    """A pose error ``E = e_x_e*`` as angle-axis rotation and translation, in e coordinates."""

    theta: float  # [rad], 0 <= theta <= pi
    axis: np.ndarray  # (3,) unit vector k (x of e when theta = 0)
    translation: np.ndarray  # (3,) t [m], e*'s origin in e

    @property
    def theta_k(self) -> np.ndarray:
        """``theta k`` [rad]."""
        return self.theta * self.axis

    @property
    def vector(self) -> np.ndarray:
        """``[t; theta k]`` [m, rad]."""
        return np.concatenate([self.translation, self.theta_k])


def decompose(E: np.ndarray) -> AngleAxisError:
    """The angle ``theta``, unit axis ``k`` (``theta k = log R``) and translation of ``E``."""
    theta_k = geo.rotation_to_angle_axis(E[:3, :3])
    theta = float(np.linalg.norm(theta_k))
    axis = theta_k / theta if theta > 1e-15 else np.array([1.0, 0.0, 0.0])
    return AngleAxisError(theta, axis, np.array(E[:3, 3], dtype=float))


def law_ee(E: np.ndarray, k1: float, k2: float) -> np.ndarray:
    """Eqs (33)-(34) in end-effector coordinates: ``^e u = [k2 t; k1 theta k]`` [m/s, rad/s].

    ``k1`` [1/s] is the rotation gain, ``k2`` [1/s] the translation gain. The screw is
    expressed in e (apply it in the frame of the end-effector itself).
    """
    err = decompose(E)
    return np.concatenate([k2 * err.translation, k1 * err.theta_k])


def law_base(E: np.ndarray, T_world_ee: np.ndarray, k1: float, k2: float) -> np.ndarray:
    """Eqs (33)-(34) in base coordinates: ``Omega = k1 theta R_e k``,
    ``T = k2 R_e t - Omega x t_e`` [m/s, rad/s].

    ``T_world_ee = (R_e, t_e)`` is the end-effector's pose in the base. The cross product is
    ordered as eq (12) requires (the tutorial prints ``t_e x Omega``; see the module doc).
    """
    err = decompose(E)
    R_e, t_e = T_world_ee[:3, :3], T_world_ee[:3, 3]
    omega = k1 * err.theta * (R_e @ err.axis)
    T = k2 * (R_e @ err.translation) - np.cross(omega, t_e)
    return np.concatenate([T, omega])
