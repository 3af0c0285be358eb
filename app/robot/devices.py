"""Motion devices: the Franka Panda arm and the ideal Cartesian device (tutorial Section III).

Both have the same face, :class:`Device`: a true end-effector pose, a true camera mount
``T_ee_cam``, and :meth:`Device.apply`, which holds a velocity screw expressed in a frame
*as the controller believes it to be attached* (``T_ee_frame``, e.g. the estimated hand-eye
pose) for a duration. The look-and-move structure of Fig. 4: the vision loop hands a
Cartesian velocity to the device, whose own inner loop realises it.

* :class:`IdealDevice`: the "robot as an ideal Cartesian motion device": the end-effector
  moves by the exact SE(3) exponential of the held screw.
* :class:`PandaArm`: the Panda of example-robot-data (fingers removed), kinematics by
  pinocchio. Its joint loop runs at ``joint_period`` and resolves the screw into joint
  velocities by damped least squares; joint velocity and position limits are respected and
  reported in :class:`ActReport`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import pinocchio as pin

from app.core import geometry as geo
from app.core.choice import Choice

__all__ = [
    "ActReport",
    "Robot",
    "Device",
    "IdealDevice",
    "PandaArm",
    "T_EE_CAM_DEFAULT",
    "load_panda_model",
    "panda_home_T_world_ee",
]

# A wrist camera 6 cm above the flange axis, 2 cm forward, looking along the hand's z axis.
# Camera axes in hand axes: x_cam = y_hand, y_cam = -x_hand, z_cam = z_hand (Rz(+90 deg)).
T_EE_CAM_DEFAULT = geo.make_pose(geo.rotation_xyz(0.0, 0.0, np.pi / 2), [0.06, 0.0, 0.02])

# The Panda's "ready" posture with the wrist pitched up by 90 deg: the camera looks straight
# ahead (along world +x, its x along world -y) from (0.35, 0, 0.85) m; a target on a wall 1 m
# ahead is in plain view.
PANDA_HOME_Q = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi, np.pi / 4])


class Robot(Choice):
    """What moves the camera."""

    PANDA = "panda"  # the Panda arm: resolved rate at its joint loop, limits
    IDEAL = "ideal"  # the ideal Cartesian device: the screw's exact exponential


@dataclass
class ActReport:
    """What the device did with a command over one application."""

    velocity_limited: bool = False  # joint velocities were scaled down to their limits
    position_limited: list[int] = field(default_factory=list)  # joints stopped at a limit
    manipulability: float = float("inf")  # smallest singular value of the resolved Jacobian

    def merge(self, other: ActReport) -> None:
        self.velocity_limited |= other.velocity_limited
        self.position_limited = sorted(set(self.position_limited) | set(other.position_limited))
        self.manipulability = min(self.manipulability, other.manipulability)

    @property
    def limited(self) -> bool:
        return self.velocity_limited or bool(self.position_limited)


class Device(Protocol):
    """A device that moves an end-effector carrying a camera (see the module docstring)."""

    name: str
    T_ee_cam: np.ndarray  # the true camera mount

    @property
    def q(self) -> np.ndarray: ...  # joint positions [rad]; empty for the ideal device

    def T_world_ee(self) -> np.ndarray: ...

    def T_world_cam(self) -> np.ndarray: ...

    def apply(self, screw: np.ndarray, T_ee_frame: np.ndarray, duration: float) -> ActReport: ...


class IdealDevice:
    """The ideal Cartesian motion device: applies the commanded screw exactly."""

    name = "ideal"

    def __init__(self, T_world_ee: np.ndarray, T_ee_cam: np.ndarray = T_EE_CAM_DEFAULT):
        self._T_world_ee = np.array(T_world_ee, dtype=float)
        self.T_ee_cam = np.array(T_ee_cam, dtype=float)

    @property
    def q(self) -> np.ndarray:
        return np.empty(0)

    def T_world_ee(self) -> np.ndarray:
        return self._T_world_ee

    def T_world_cam(self) -> np.ndarray:
        return self._T_world_ee @ self.T_ee_cam

    def apply(self, screw: np.ndarray, T_ee_frame: np.ndarray, duration: float) -> ActReport:
        """Hold ``screw`` (expressed in the frame at ``T_ee_frame``) for ``duration`` [s]."""
        if duration > 0:
            # Moving frame f rigidly attached to ee: T_w_ee' = T_w_ee T_ee_f exp(v dt) T_f_ee.
            step = T_ee_frame @ geo.exp_screw(screw, duration) @ geo.inverse(T_ee_frame)
            self._T_world_ee = self._T_world_ee @ step
        return ActReport()


PANDA_FINGERS = ("panda_finger_joint1", "panda_finger_joint2")  # locked: the task has 7 joints


@functools.lru_cache(maxsize=1)
def load_panda_model() -> tuple[pin.Model, str]:
    """The Panda's kinematic model without fingers (7 joints), and its URDF path."""
    import example_robot_data

    robot = example_robot_data.load("panda")
    full = robot.model
    fingers = [full.getJointId(n) for n in PANDA_FINGERS]
    model = pin.buildReducedModel(full, fingers, robot.q0)
    return model, robot.urdf


@functools.lru_cache(maxsize=1)
def _panda_home_ee() -> tuple:
    return tuple(map(tuple, PandaArm().T_world_ee()))


def panda_home_T_world_ee() -> np.ndarray:
    """The Panda's hand pose at its home posture (where the ideal device starts too)."""
    return np.array(_panda_home_ee())


class PandaArm:
    """The Franka Panda with a camera on ``panda_hand``, driven by resolved-rate control.

    ``joint_period`` [s] is the rate of the arm's own joint loop; within one ``apply`` the
    screw is re-resolved at that rate (the Cartesian velocity interface of a real arm).
    ``damping`` [m, rad] is the damped-least-squares factor: ``dq = J^T (J J^T + d^2 I)^-1 v``.
    The seventh joint is redundant for a 6-DOF screw: ``posture_gain`` [1/s] pulls the arm
    toward its home posture in the null space of J, which leaves the commanded screw intact.
    """

    name = "panda"
    ee_frame = "panda_hand"

    def __init__(
        self,
        q: np.ndarray | None = None,
        T_ee_cam: np.ndarray = T_EE_CAM_DEFAULT,
        joint_period: float = 0.002,
        damping: float = 1e-3,
        posture_gain: float = 2.0,
    ):
        model, self.urdf_path = load_panda_model()
        self.model = model.copy()
        self.T_ee_cam = np.array(T_ee_cam, dtype=float)
        ee_id = self.model.getFrameId(self.ee_frame)
        ee = self.model.frames[ee_id]
        self.model.addFrame(
            pin.Frame(
                "camera",
                ee.parentJoint,
                ee_id,
                ee.placement * pin.SE3(self.T_ee_cam[:3, :3], self.T_ee_cam[:3, 3]),
                pin.FrameType.OP_FRAME,
            )
        )
        self.data = self.model.createData()
        self.ee_id = ee_id
        self.cam_id = self.model.getFrameId("camera")
        self.lower = self.model.lowerPositionLimit.copy()  # [rad]
        self.upper = self.model.upperPositionLimit.copy()  # [rad]
        self.velocity_limit = self.model.velocityLimit.copy()  # [rad/s]
        self.joint_period = joint_period
        self.damping = damping
        self.posture_gain = posture_gain  # [1/s], null-space pull toward the home posture
        self.home = PANDA_HOME_Q.copy()
        self._q = np.array(PANDA_HOME_Q if q is None else q, dtype=float)
        if self._q.shape != (self.model.nq,):
            raise ValueError(
                f"the Panda has {self.model.nq} joints, got q of shape {self._q.shape}"
            )
        self._update()

    @property
    def q(self) -> np.ndarray:
        return self._q

    def set_q(self, q: np.ndarray) -> None:
        """Place the arm at joint positions ``q`` [rad] (checked against the limits)."""
        q = np.array(q, dtype=float)
        if q.shape != (self.model.nq,):
            raise ValueError(f"the Panda has {self.model.nq} joints, got q of shape {q.shape}")
        if np.any(q < self.lower - 1e-9) or np.any(q > self.upper + 1e-9):
            raise ValueError("q is outside the Panda's joint limits")
        self._q = q
        self._update()

    def _update(self) -> None:
        pin.framesForwardKinematics(self.model, self.data, self._q)

    def T_world_ee(self) -> np.ndarray:
        return self.data.oMf[self.ee_id].homogeneous

    def point_in_hand(self, frame: str) -> np.ndarray:
        """``^eP`` [m]: the origin of the model's frame ``frame`` in the hand's coordinates
        (e.g. "panda_hand_tcp", between the fingertips, 0.1034 m along the hand's z)."""
        hand = self.model.frames[self.ee_id].placement
        placement = self.model.frames[self.model.getFrameId(frame)].placement
        return (hand.inverse() * placement).translation.copy()

    def T_world_cam(self) -> np.ndarray:
        return self.data.oMf[self.cam_id].homogeneous

    def joint_velocities(
        self, screw: np.ndarray, T_ee_frame: np.ndarray
    ) -> tuple[np.ndarray, ActReport]:
        """Resolved rate: joint velocities [rad/s] realising ``screw`` in frame ``T_ee_frame``.

        Damped least squares on the frame Jacobian ``Ad(T_frame_ee) J_ee``, then a uniform
        scale that keeps every joint within its velocity limit (the direction is kept).
        """
        return self._resolve(
            screw, geo.adjoint(geo.inverse(T_ee_frame)), self.damping**2 * np.eye(6)
        )

    def _resolve(self, screw: np.ndarray, Ad_frame_ee: np.ndarray, damping_I: np.ndarray):
        """:meth:`joint_velocities` given ``adjoint(inverse(T_ee_frame))`` and ``d^2 I``
        (constant over one :meth:`apply`: computed once there)."""
        J_ee = pin.computeFrameJacobian(self.model, self.data, self._q, self.ee_id, pin.LOCAL)
        J = Ad_frame_ee @ J_ee
        JJt = J @ J.T
        sigma_min = float(np.sqrt(max(np.linalg.eigvalsh(JJt)[0], 0.0)))
        damped = JJt + damping_I
        dq = J.T @ np.linalg.solve(damped, screw)
        if self.posture_gain > 0 and sigma_min > 10 * self.damping:
            # Redundancy: move toward home along the exact null space of J (7 joints, 6 DOF).
            pull = self.posture_gain * (self.home - self._q)
            dq += pull - J.T @ np.linalg.solve(JJt, J @ pull)
        report = ActReport(manipulability=sigma_min)
        ratio = float(np.max(np.abs(dq) / self.velocity_limit))
        if ratio > 1.0:
            dq /= ratio
            report.velocity_limited = True
        return dq, report

    def apply(self, screw: np.ndarray, T_ee_frame: np.ndarray, duration: float) -> ActReport:
        """Hold ``screw`` (expressed in the frame at ``T_ee_frame``) for ``duration`` [s]."""
        report = ActReport()
        if duration <= 0:
            return report
        n_sub = max(1, int(round(duration / self.joint_period)))
        dt = duration / n_sub
        Ad_frame_ee = geo.adjoint(geo.inverse(T_ee_frame))  # the frame is fixed on the hand
        damping_I = self.damping**2 * np.eye(6)
        for _ in range(n_sub):
            dq, sub = self._resolve(screw, Ad_frame_ee, damping_I)
            q = self._q + dq * dt
            hit = np.flatnonzero((q < self.lower) | (q > self.upper))
            if hit.size:
                sub.position_limited = [int(i) for i in hit]
                q = np.clip(q, self.lower, self.upper)
            self._q = q
            self._update()
            report.merge(sub)
        return report
