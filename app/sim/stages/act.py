"""Stage 5, act: the device realises a command over (part of) a period (tutorial Fig. 4)."""

from __future__ import annotations

import numpy as np

from app.core import geometry as geo

__all__ = ["ResolvedRate", "StraightLineHold", "straight_hold_screw"]


class ResolvedRate:
    """The device holds the screw as expressed in the frame the controller *believes* to sit
    at ``T_ee_frame`` on the hand (e.g. the estimated hand-eye pose): the Panda resolves it
    into joint velocities at its joint rate, the ideal device moves by its exponential."""

    def __init__(self, T_ee_frame: np.ndarray):
        self.T_ee_frame = np.array(T_ee_frame, dtype=float)

    def act(self, world, screw: np.ndarray, duration: float) -> bool:
        return world.device.apply(screw, self.T_ee_frame, duration).limited


def straight_hold_screw(screw_ee: np.ndarray, duration: float) -> np.ndarray:
    """The screw in e that, held for ``duration`` [s], moves e as ``screw_ee`` asks, sampled.

    ``screw_ee = [^eT; ^eOmega]``: the velocity of e's origin and e's angular velocity, in e
    coordinates at the sample. Held as a Cartesian linear move holds them (origin velocity
    and angular velocity fixed in the base over the period) they give the displacement
    ``D = (exp(^eOmega dt), ^eT dt)``: the origin ends on the straight line it was sent
    along. A screw held in e itself would move the origin on a helix instead (by about
    ``|T| |Omega| dt^2 / 2`` per period). The result is ``log(D) / dt``, which reaches ``D``
    exactly when held in e for ``dt``.
    """
    screw_ee = np.asarray(screw_ee, dtype=float)
    D = geo.make_pose(geo.angle_axis_to_rotation(screw_ee[3:] * duration), screw_ee[:3] * duration)
    return geo.log_pose(D) / duration


class StraightLineHold:
    """A screw in end-effector coordinates held as a Cartesian linear move holds it
    (:func:`straight_hold_screw`): no calibration is needed to apply a screw given in the
    end-effector's own frame."""

    def act(self, world, screw: np.ndarray, duration: float) -> bool:
        if duration <= 0:
            return False
        held = straight_hold_screw(screw, duration)
        return world.device.apply(held, np.eye(4), duration).limited
