"""The choices of the workcell's calibrations (tutorial II-E), as enums: their values are the
keys :func:`app.calibration.workcell.calibrate` takes (and :data:`DEFAULT_SETTING` holds)."""

from __future__ import annotations

from app.core.choice import Choice

__all__ = ["Distortion", "HandEyeMethod", "MotionSet", "PnpIntrinsics"]


class Distortion(Choice):
    """The lens distortion coefficients estimated with f and c (keys of
    :data:`app.calibration.calibrate.DISTORTION_MODELS`)."""

    NONE = "none"
    K1_K2 = "k1,k2"
    FULL = "k1,k2,p1,p2,k3"


class MotionSet(Choice):
    """The hand-eye stations (the kinds of ``Workcell.board_views``)."""

    VARIED = "varied"  # varied views
    ONE_AXIS = "one axis"  # turns about the last joint only: one rotation axis


class HandEyeMethod(Choice):
    """The solver of A X = X B, ``cv2.calibrateHandEye``'s (keys of
    :data:`app.calibration.calibrate.HAND_EYE_METHODS`)."""

    TSAI = "Tsai"
    PARK = "Park"
    HORAUD = "Horaud"
    ANDREFF = "Andreff"
    DANIILIDIS = "Daniilidis"


class PnpIntrinsics(Choice):
    """The intrinsics solvePnP uses for the board's pose at each hand-eye station."""

    CALIBRATED = "calibrated"  # those of the intrinsic calibration, as in practice
    TRUE = "true"  # the true camera's
