"""What the two stereo servo lessons share (tutorial V-E-1 and V-E-2): the declarations of the
rig's calibration errors and of the pixel noise, and the rig the controller believes.

Both cameras of a rig get the same errors (:meth:`~app.world.stereo_rig.RigCamera.with_errors`):
the truth makes the images, the belief reconstructs them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from app.course.lesson import Param
from app.world.stereo_rig import StereoRig

__all__ = ["CALIBRATION_ERRORS", "CALIBRATION_PARAMS", "MEASUREMENT_PARAMS", "believed_rig",
           "calibration_off"]  # fmt: skip

CALIBRATION_ERRORS = "calibration errors (both cameras)"  # the browser's folder

CALIBRATION_PARAMS = (
    Param.float("focal_error_pct", 0.0, low=-20.0, high=20.0, step=1.0, unit="%",
                help="the believed focal lengths are this much longer", group=CALIBRATION_ERRORS),
    Param.float("principal_point_error_px", 0.0, low=-30.0, high=30.0, step=1.0, unit="px",
                help="the believed principal points are shifted this much along both image "
                "axes", group=CALIBRATION_ERRORS),
    Param.float("camera_rotation_error_deg", 0.0, low=0.0, high=5.0, step=0.1, unit="deg",
                help="the believed camera poses are turned this much (about a fixed axis of "
                "each camera)", group=CALIBRATION_ERRORS),
    Param.float("camera_position_error_mm", 0.0, low=0.0, high=50.0, step=1.0, unit="mm",
                help="the believed camera centres are off this much (along the same axis)",
                group=CALIBRATION_ERRORS),
)  # fmt: skip

MEASUREMENT_PARAMS = (
    Param.float("noise_px", 0.0, low=0.0, high=2.0, step=0.05, unit="px",
                help="std of the Gaussian noise on every measured pixel coordinate",
                group="measurement"),
    Param.int("seed", 0, low=0, high=2**31 - 1, step=1, help="seed of the pixel noise",
              live=False, group="measurement"),
)  # fmt: skip


def believed_rig(rig: StereoRig, params: Mapping[str, Any]) -> StereoRig:
    """``rig`` as the controller believes it: both cameras with the calibration errors of
    :data:`CALIBRATION_PARAMS` in ``params`` (the truth untouched)."""
    errors = dict(
        focal_error=params["focal_error_pct"] / 100.0,
        principal_point_error_px=params["principal_point_error_px"],
        position_error_mm=params["camera_position_error_mm"],
        rotation_error_deg=params["camera_rotation_error_deg"],
    )
    for i in range(len(rig.cameras)):
        rig = rig.replace_camera(i, rig[i].with_errors(**errors))
    return rig


def calibration_off(params: Mapping[str, Any]) -> bool:
    """Whether any calibration error is set."""
    return any(abs(params[p.name]) > 1e-9 for p in CALIBRATION_PARAMS)
