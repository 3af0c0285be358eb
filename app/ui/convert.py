"""Poses to viser's scene arguments: the one place where quaternions change order.

pinocchio's quaternions are (x, y, z, w); viser takes ``wxyz``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["wxyz_position"]


def wxyz_position(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(wxyz, position)`` of the 4x4 pose ``T`` for viser (position in metres)."""
    x, y, z, w = pin.Quaternion(np.asarray(T[:3, :3], dtype=float)).coeffs()
    return np.array([w, x, y, z]), np.array(T[:3, 3], dtype=float)
