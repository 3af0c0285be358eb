"""Calibration errors as parameters (tutorial II-E): what the controller believes, stated
as the truth composed with an error whose directions are fixed, so that a run is a pure
function of its parameters; and the error of an estimated pose.

The intrinsic errors are :meth:`app.core.camera.Intrinsics.with_errors`.
"""

from __future__ import annotations

import numpy as np

from app.core import geometry as geo

__all__ = ["HAND_EYE_ERROR_AXIS", "hand_eye_estimate", "pose_error"]

# The hand-eye error translates along, and rotates about, this unit axis of the camera frame.
HAND_EYE_ERROR_AXIS = np.array([1.0, 1.0, 1.0]) / np.sqrt(3.0)


def hand_eye_estimate(T_ee_cam: np.ndarray, error_mm: float, error_deg: float) -> np.ndarray:
    """The believed hand-eye pose ``T_ee_cam_est = T_ee_cam @ E``.

    ``E`` rotates by ``error_deg`` about :data:`HAND_EYE_ERROR_AXIS` and translates by
    ``error_mm`` along it (both in the true camera frame).
    """
    E = geo.make_pose(
        geo.angle_axis_to_rotation(np.radians(error_deg) * HAND_EYE_ERROR_AXIS),
        1e-3 * error_mm * HAND_EYE_ERROR_AXIS,
    )
    return T_ee_cam @ E


def pose_error(T_true: np.ndarray, T_est: np.ndarray) -> tuple[float, float]:
    """(translation error [mm], rotation error [deg]) of an estimated pose ``T_a_b``.

    ``|t_est - t_true|`` in frame a, and the angle of ``R_true^T R_est``.
    """
    dt = 1e3 * float(np.linalg.norm(T_est[:3, 3] - T_true[:3, 3]))
    dr = float(np.degrees(geo.rotation_angle(T_true[:3, :3].T @ T_est[:3, :3])))
    return dt, dr
