"""The robot the controller believes, beside the robot that moves (tutorial IV-A, eq 21).

"Errors in x_e_hat (robot kinematics) can lead to positioning errors": the controller
computes the end-effector pose and the Jacobian from a kinematic model, and a real arm's
model is never exact. Here the true arm is the Panda of :class:`~app.robot.devices.PandaArm`; the
believed arm is the same Panda with perturbed joint placements (a pinocchio model):

* a **link-length error** of joint j: the placement of joint j in its parent (the link
  before it) is stretched along its own translation by ``mm``;
* a **joint-offset error** of joint j: the encoder's zero is off by ``deg``, i.e. the
  believed joint sits turned by that angle about its axis (``placement * R_axis(delta)``):
  the believed arm at ``q`` is the true arm at ``q + delta e_j``.

:class:`ArmWithBelief` is a device (the face of :class:`~app.robot.devices.Device`): both arms read
the same encoders ``q``; a commanded screw is resolved into joint velocities with the
*believed* Jacobian (the robot's own controller uses its model), and the true arm moves by
those joint velocities. Joint numbers are pinocchio's, 1 to 7 on the Panda.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from app.core import geometry as geo
from app.robot.devices import T_EE_CAM_DEFAULT, ActReport, PandaArm

__all__ = ["ArmWithBelief", "BelievedPanda", "KinematicError", "believed_model"]

_AXES = {
    "RX": np.array([1.0, 0.0, 0.0]),
    "RY": np.array([0.0, 1.0, 0.0]),
    "RZ": np.array([0.0, 0.0, 1.0]),
}


@dataclass(frozen=True)
class KinematicError:
    """What the believed model gets wrong: ``{joint: mm}`` link stretches and
    ``{joint: deg}`` encoder offsets (see the module docstring)."""

    link_mm: dict[int, float] = field(default_factory=dict)
    offset_deg: dict[int, float] = field(default_factory=dict)

    @property
    def zero(self) -> bool:
        return not any(self.link_mm.values()) and not any(self.offset_deg.values())


def believed_model(model: pin.Model, error: KinematicError) -> pin.Model:
    """A copy of ``model`` with the joint placements perturbed by ``error``.

    Raises ``ValueError`` for a joint that does not exist, a stretch of a placement with no
    length, or an offset of a joint that is not a revolute joint about x, y or z.
    """
    out = model.copy()
    for j in set(error.link_mm) | set(error.offset_deg):
        if not 1 <= j < model.njoints:
            raise ValueError(f"joint {j} does not exist (the model has 1 to {model.njoints - 1})")
    for j, mm in error.link_mm.items():
        M = out.jointPlacements[j]
        length = float(np.linalg.norm(M.translation))
        if not length > 0:
            raise ValueError(f"joint {j}'s placement has no length to stretch")
        M.translation = M.translation * (1.0 + 1e-3 * mm / length)
        out.jointPlacements[j] = M
    for j, deg in error.offset_deg.items():
        kind = out.joints[j].shortname().replace("JointModel", "")
        if kind not in _AXES:
            raise ValueError(f"joint {j} is {kind}: an offset needs a revolute joint about x/y/z")
        R = geo.angle_axis_to_rotation(np.radians(deg) * _AXES[kind])
        out.jointPlacements[j] = out.jointPlacements[j] * pin.SE3(R, np.zeros(3))
    return out


class BelievedPanda(PandaArm):
    """A :class:`PandaArm` whose kinematic model carries ``error``: its ``T_world_ee``,
    Jacobian and resolved rate are what the controller believes."""

    def __init__(self, error: KinematicError, q=None, T_ee_cam=T_EE_CAM_DEFAULT, **kwargs):
        super().__init__(q, T_ee_cam, **kwargs)
        self.error = error
        self.model = believed_model(self.model, error)
        self.data = self.model.createData()
        self._update()


class ArmWithBelief:
    """The true Panda, moved by the resolved rate of the believed one (module docstring).

    ``true`` and ``believed`` always have the same joint positions; the device's pose
    (``T_world_ee``, ``T_world_cam``) is the true one.
    """

    name = "panda"

    def __init__(
        self,
        error: KinematicError | None = None,
        q=None,
        T_ee_cam: np.ndarray = T_EE_CAM_DEFAULT,
        joint_period: float = 0.002,
    ):
        self.true = PandaArm(q, T_ee_cam, joint_period=joint_period)
        self.T_ee_cam = self.true.T_ee_cam
        self.believed = BelievedPanda(
            error or KinematicError(), self.true.q, T_ee_cam, joint_period=joint_period
        )

    @property
    def error(self) -> KinematicError:
        return self.believed.error

    def set_error(self, error: KinematicError) -> None:
        """Believe another model (at the same joint positions)."""
        if error != self.believed.error:
            self.believed = BelievedPanda(
                error, self.true.q, self.T_ee_cam, joint_period=self.true.joint_period
            )

    @property
    def q(self) -> np.ndarray:
        return self.true.q

    def T_world_ee(self) -> np.ndarray:
        """The true hand pose."""
        return self.true.T_world_ee()

    def T_world_cam(self) -> np.ndarray:
        """The true pose of the camera on the hand."""
        return self.true.T_world_cam()

    def T_world_ee_believed(self) -> np.ndarray:
        """``x_e_hat``: the hand pose the kinematic model gives at the encoders' ``q``."""
        return self.believed.T_world_ee()

    def apply(self, screw: np.ndarray, T_ee_frame: np.ndarray, duration: float) -> ActReport:
        """Hold ``screw`` (in the frame at ``T_ee_frame`` on the hand) for ``duration`` [s]:
        the believed arm's joint loop computes the joint motion, the true arm makes it."""
        report = self.believed.apply(screw, T_ee_frame, duration)
        self.true.set_q(self.believed.q)
        return report
