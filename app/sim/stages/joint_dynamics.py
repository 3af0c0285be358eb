"""The stages of a servo on an arm with joint dynamics (tutorial Section III, Figs. 3-6).

The world is a :class:`JointArm`: the Panda's kinematics moved by decoupled joint dynamics
in time (:class:`~app.robot.joint_servo.JointSim`), with the joint servo's set-point. On it:

* stage 4, the law: :class:`TaskLaw`, the visual law of a task (``u = K J^+ e``, eq 55, or
  ``-K E``, eqs 21, 24) and the run's end (converged, diverged, out of time); and
  :class:`VelocityError` around it for direct visual servo, ``u - v_hat`` with the velocity
  ``v_hat`` seen in the last two samples;
* stage 5, the act: :class:`JointServoRate` (dynamic look-and-move, Figs. 3, 4: resolved
  rate, then the PD joint servo at the joint period) or :class:`HeldTorque` (direct visual
  servo, Figs. 5, 6: torques from the visual law, held for the camera period).

A *task* (:class:`~app.sim.architectures.ImageTask`, :class:`~app.sim.architectures.PointTask`)
is the sense and estimate stages; the laws and acts use its ``unit``, ``frame(arm)`` (where
its screw is expressed, seen from the hand), ``screw(measured, gain)``,
``rate_screw(measured, previous, period)`` and ``meta()``. ``settings`` is the run's
:class:`~app.sim.architectures.RunSettings`, read at every sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from app.core import geometry as geo
from app.robot.devices import PandaArm
from app.robot.joint_servo import JointLog, JointPlant, JointSim, PdGains, design_pd
from app.sim.pipeline import Command, LoopSettings, Seen

__all__ = [
    "DIVERGED_RATIO",
    "SETTLED_SPEED",
    "HeldTorque",
    "JointArm",
    "JointServoRate",
    "Measured",
    "TaskLaw",
    "VelocityError",
    "resolve_min_norm",
]

SETTLED_SPEED = (0.002, 0.02)  # [m/s, rad/s] converged only when the task frame is this slow
DIVERGED_RATIO = 20.0  # an error this many times the first one has diverged


def resolve_min_norm(arm: PandaArm, screw: np.ndarray, T_ee_frame: np.ndarray) -> np.ndarray:
    """``J^T (J J^T + d^2 I)^-1 screw`` [rad/s]: joint velocities realising ``screw`` (in the
    frame at ``T_ee_frame``) with minimum norm; linear in ``screw`` (no posture term, no limit
    scaling), ``d`` the arm's damping."""
    J_ee = pin.computeFrameJacobian(arm.model, arm.data, arm.q, arm.ee_id, pin.LOCAL)
    J = geo.adjoint(geo.inverse(T_ee_frame)) @ J_ee
    return J.T @ np.linalg.solve(J @ J.T + arm.damping**2 * np.eye(6), screw)


class JointArm:
    """The world: ``arm`` (kinematics, with ``set_q``) at the joints of ``sim``, the joint
    dynamics of ``plant`` advanced at the joint period [s]; ``q_ref`` [rad] the joint servo's
    set-point; what the joints did (``logs``, the peaks, saturation, hard stops)."""

    def __init__(self, arm, plant: JointPlant, joint_period: float):
        self.arm = arm
        self.plant = plant
        self.sim = JointSim(plant, arm.q.copy(), joint_period)
        self.q_ref = arm.q.copy()  # the joint servo's set-point [rad]
        self.logs: list[JointLog] = []
        self.torque_saturated = False
        self.stopped_at_limit: set[int] = set()
        self.peak_torque_nm = 0.0  # max |tau| so far
        self.peak_speed_rad_s = 0.0  # max |q'| so far

    @property
    def device(self):
        """What the record's ``q`` is read from: the arm."""
        return self.arm

    def use_period(self, joint_period: float) -> None:
        """Step the joints at ``joint_period`` [s] from now on."""
        if abs(self.sim.h - joint_period) > 1e-15:
            self.sim.set_period(joint_period)

    def joint_periods(self, duration: float) -> int:
        """How many joint periods make the next ``duration`` [s] (rounded on the joints'
        clock, so that the pieces of one camera period add up to it)."""
        h = self.sim.h
        return int(round((self.sim.t + duration) / h)) - int(round(self.sim.t / h))

    def took(self, log: JointLog) -> None:
        """The joints moved through ``log``: keep it, and put the arm where they are."""
        self.logs.append(log)
        self.torque_saturated |= log.saturated
        self.stopped_at_limit |= set(log.stopped_at_limit)
        if log.tau.size:
            self.peak_torque_nm = max(self.peak_torque_nm, float(np.abs(log.tau).max()))
            self.peak_speed_rad_s = max(self.peak_speed_rad_s, float(np.abs(log.qd).max()))
        self.arm.set_q(self.sim.q)

    def gains(self, settings) -> PdGains:
        """The PD gains of the joint servo designed for ``settings`` (bandwidth, damping)."""
        return design_pd(self.plant, settings.joint_bandwidth_hz, settings.joint_zeta)

    def history(self) -> JointLog:
        """All joint-rate samples so far, as one log."""
        if not self.logs:
            empty = np.empty((0, self.plant.n))
            return JointLog(np.empty(0), empty, empty, empty)
        return JointLog(*(np.concatenate([getattr(g, k) for g in self.logs]) for k in
                          ("t", "q", "qd", "tau")))  # fmt: skip

    def summary(self) -> dict:
        """What the joints did so far, for the record's metadata: the simulated time [s],
        the peaks, saturation and the (1-based) joints that hit a hard stop."""
        return {
            "time_s": float(self.sim.t),
            "max_torque_nm": self.peak_torque_nm,
            "max_joint_speed_rad_s": self.peak_speed_rad_s,
            "torque_saturated": self.torque_saturated,
            "joints_at_limit": sorted(j + 1 for j in self.stopped_at_limit),
        }

    def frame_speed(self, T_ee_frame: np.ndarray) -> tuple[float, float]:
        """Speeds [m/s, rad/s] of the frame at ``T_ee_frame`` on the hand now, ``J q'``."""
        arm = self.arm
        J_ee = pin.computeFrameJacobian(arm.model, arm.data, arm.q, arm.ee_id, pin.LOCAL)
        twist = geo.adjoint(geo.inverse(T_ee_frame)) @ (J_ee @ self.sim.qd)
        return float(np.linalg.norm(twist[:3])), float(np.linalg.norm(twist[3:]))

    def settled(self, T_ee_frame: np.ndarray) -> bool:
        """The task frame is at rest (below :data:`SETTLED_SPEED`). The arm may still move in
        the null space of the task (the elbow's self-motion), which the camera cannot see."""
        linear, angular = self.frame_speed(T_ee_frame)
        return linear < SETTLED_SPEED[0] and angular < SETTLED_SPEED[1]


@dataclass
class Measured:
    """What vision gives at one camera sample (a task's stage 3)."""

    signal: np.ndarray  # what is measured: f (image plane [m], stacked) or [E; phi] [m, rad]
    norm: float  # ||e|| in the task's display unit (px or mm)
    true_error_mm: float = float("nan")  # the point task: the true ||P - S|| [mm]
    px: np.ndarray | None = None  # the image task: the measured features [px] (N,2) ...
    depth: np.ndarray | None = None  # ... and the depths its Jacobian uses [m]


class TaskLaw:
    """Stage 4: the task's visual law ``u = task.screw(measured, K)`` (eq 55, or eqs 21, 24),
    in the task's frame; and the run's end. Converged when the error is within tolerance
    *and* the task frame is at rest; diverged when the error has grown
    :data:`DIVERGED_RATIO` times its first value; out of time at ``max_time_s``.

    It keeps the error of the first sample and the measurement of the latest sample it
    commanded on (``previous``: what the direct law differentiates, kept across a change of
    structure).
    """

    def __init__(self, world: JointArm, task):
        self.world = world
        self.task = task
        self.first_norm: float | None = None
        self.previous: Measured | None = None

    def meta(self, settings: LoopSettings) -> dict:
        return {"error_unit": self.task.unit, "tolerance": settings.tolerance, **self.task.meta()}

    def command(self, seen: Seen, features, measured: Measured, settings) -> Command:
        s, arm = settings, self.world.arm
        if self.first_norm is None:
            self.first_norm = max(measured.norm, 1e-12)
        columns = {
            "error": measured.norm,
            "true_error_mm": measured.true_error_mm,
            "command": np.zeros(self.world.plant.n),  # what the act stage applies (or 0)
            "tool_world": arm.P_world(),
            "cam_world": arm.T_world_cam()[:3, 3].copy(),
            "direct": 0.0,
        }
        rest = np.zeros(6)
        frame = self.task.frame(arm)
        if measured.norm < s.tolerance and self.world.settled(frame):
            return Command(rest, columns, converged=True)
        if measured.norm > DIVERGED_RATIO * self.first_norm:
            ratio = measured.norm / self.first_norm
            reason = f"diverged: the error grew to {ratio:.0f} times its first value"
            return Command(rest, columns, stop=reason)
        if self.world.sim.t >= s.max_time_s - 1e-9:
            return Command(rest, columns, stop=f"not converged after {s.max_time_s:g} s")
        u = self.task.screw(measured, s.gain)
        self.previous = measured
        return Command(u, columns)


class VelocityError:
    """Stage 4 of direct visual servo (Figs. 5, 6): ``u - v_hat``, the task law's screw ``u``
    less the task-frame velocity seen in the last two samples,
    ``v_hat = task.rate_screw(measured, previous, T)`` (0 at the first sample)."""

    def __init__(self, law: TaskLaw):
        self.law = law

    def meta(self, settings: LoopSettings) -> dict:
        return self.law.meta(settings)

    def command(self, seen: Seen, features, measured: Measured, settings) -> Command:
        previous = self.law.previous
        command = self.law.command(seen, features, measured, settings)
        command.columns["direct"] = 1.0
        if command.converged or command.stop is not None:
            return command
        if previous is None:
            v_hat = np.zeros(6)
        else:
            v_hat = self.law.task.rate_screw(measured, previous, settings.period)
        return Command(command.screw - v_hat, command.columns)


class _JointAct:
    """What both joint-level act stages share: the task (its frame), the settings (the joint
    period), and ``applied``, the latest joint command."""

    def __init__(self, task, settings):
        self.task = task
        self.settings = settings
        self.applied: np.ndarray | None = None

    def _joint_periods(self, world: JointArm, duration: float) -> int:
        """The joint periods in ``duration`` [s], at the joint period in force."""
        world.use_period(self.settings.joint_period)
        return world.joint_periods(duration)


class JointServoRate(_JointAct):
    """Stage 5 of dynamic look-and-move (Figs. 3, 4): the robot's resolved-rate interface
    (:meth:`~app.robot.devices.PandaArm.joint_velocities`: damped least squares, posture
    pull in the null space, velocity limits) turns the screw, in the task's frame now, into
    ``dq_ref`` [rad/s], held as the reference of the PD joint servo at the joint period
    ``h``: the set-point ``q_ref`` advances by ``dq_ref h`` each joint period.
    ``applied``: the latest ``dq_ref``."""

    def act(self, world: JointArm, screw: np.ndarray, duration: float) -> bool:
        s = self.settings
        n = self._joint_periods(world, duration)
        if n < 1:
            return False
        dq_ref, report = world.arm.joint_velocities(screw, self.task.frame(world.arm))
        log, world.q_ref = world.sim.servo(world.gains(s), world.q_ref, dq_ref, n)
        world.took(log)
        self.applied = dq_ref
        return report.velocity_limited or bool(log.stopped_at_limit)


class HeldTorque(_JointAct):
    """Stage 5 of direct visual servo (Figs. 5, 6): no joint servo; the torques
    ``tau = s Kd R(screw)`` [N m] (``R`` the minimum-norm resolution in the task's frame at
    the measured joints, :func:`resolve_min_norm`; ``Kd`` the joint servo's velocity gain,
    ``s`` the settings' ``direct_gain_scale``) are held for the duration. ``applied``: the
    latest torques, as the joints' limits clip them. The joint servo's set-point follows
    the arm, so that a change to look-and-move starts where the arm is."""

    def act(self, world: JointArm, screw: np.ndarray, duration: float) -> bool:
        s = self.settings
        n = self._joint_periods(world, duration)
        if n < 1:
            return False
        resolved = resolve_min_norm(world.arm, screw, self.task.frame(world.arm))
        tau = s.direct_gain_scale * world.gains(s).kd * resolved
        log = world.sim.hold_torque(tau, n)
        world.q_ref = world.sim.q.copy()
        world.took(log)
        limit = world.plant.torque_limit
        self.applied = np.clip(tau, -limit, limit)
        return log.saturated or bool(log.stopped_at_limit)
