"""The choices of lesson 2e's own parameters (the calibration's are
:mod:`app.calibration.choices`)."""

from __future__ import annotations

from app.course.lesson import Choice


class Configuration(Choice):
    """Which camera the task would use (Fig. 2); the keys of ``Workcell.cameras()``."""

    EYE_IN_HAND = "eye-in-hand"
    FIXED = "fixed"
    AGILE = "agile"


class ArmMode(Choice):
    """What the arm does."""

    SWAY = "sway"  # about its start posture
    INTRINSIC_VIEWS = "intrinsic views"  # tours the views of the intrinsic calibration
    HAND_EYE_STATIONS = "hand-eye stations"  # tours the stations of the hand-eye calibration
    STILL = "still"
