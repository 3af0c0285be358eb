"""Calibration errors: what the controller believes, as the truth composed with an error.

The true scene never changes; an estimate is made from it here. Directions of the errors are
fixed (and stated) so that a run is a pure function of its parameters.
"""

from __future__ import annotations

import numpy as np

from app import geometry as geo

__all__ = ["HAND_EYE_ERROR_AXIS", "hand_eye_estimate"]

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
