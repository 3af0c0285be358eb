"""Sanderson and Weiss's two questions as runnable loops on the Panda (tutorial Section III).

**Hierarchical or direct?** At each camera sample (period ``T``) vision gives a task error
``e`` and the visual law its camera (or tool) screw ``u``; then either

* **dynamic look-and-move** (Figs. 3, 4): ``u`` goes to the robot's resolved-rate interface
  (:meth:`~app.robot.devices.PandaArm.joint_velocities`: damped least squares, posture pull in the
  null space, velocity limits), whose joint velocity ``dq_ref`` is held as the reference of
  the PD joint servo running at the joint period ``h`` (1 ms): the set-point ``q_ref``
  advances by ``dq_ref h`` each joint period; or
* **direct visual servo** (Figs. 5, 6): there is no joint servo. The visual controller itself
  computes the torques, held for the whole period ``T``::

      tau = s Kd R(u - v_hat)        v_hat = the task-frame velocity seen in the last two samples

  ``R`` is the same resolved-rate map (minimum-norm damped least squares), ``Kd`` the joint
  servo's velocity gain and ``s`` a scale (1: the same gain). It is the joint servo's
  velocity loop with the encoders replaced by vision: the velocity comes from the difference
  of two images and the loop is closed only at the camera rate. The robot's kinematic model
  (the Jacobian at the measured ``q``) is used by both.

The arm is the plant of :mod:`app.robot.joint_servo` (decoupled joints, inertia from the Panda's
model) under the Panda's kinematics (:class:`DynamicPanda`); :class:`JointStepRun` is the
joint servo alone. A run has converged when the error is within tolerance *and* the task
frame (camera or tool point) is at rest.

**Error in the image or in 3D?** :class:`ImageTask` is the 4-point eye-in-hand IBVS of eq (55);
:class:`PointTask` brings the tool point P to a stationing point S seen by a fixed camera,
eq (21) when the end-effector is not observed (EOL: P from the kinematics, S through the
believed camera pose) and eq (24) when it is (ECL: both points seen by the camera).

Nothing here raises on a bad state: a point that leaves the image, a diverging error or a run
out of time stops the run with a readable ``stop_reason``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from app.control.ibvs import ResolvedRateIbvs, pseudo_inverse_solve
from app.core import geometry as geo
from app.core.camera import Camera
from app.core.fault import ServoFault
from app.core.features import jacobian_camera_motion
from app.robot.devices import PandaArm
from app.robot.joint_servo import (
    JointLog,
    JointPlant,
    JointSim,
    PdGains,
    damping_ratio,
    design_pd,
    natural_frequency,
    overshoot,
    peak_time,
    phi_functions,
    step_response,
)
from app.sim.pipeline import RunState
from app.world.scene import EyeInHandScene

__all__ = [
    "ENDPOINTS",
    "STRUCTURES",
    "ArchitectureRun",
    "DynamicPanda",
    "ImageTask",
    "JointStepRun",
    "PointTask",
    "RunSettings",
    "Sense",
    "direct_loop_matrix",
    "direct_period_limit",
    "direct_spectral_radius",
    "resolve_min_norm",
]

STRUCTURES = ("look-and-move", "direct")
ENDPOINTS = ("EOL", "ECL")
SETTLED_SPEED = (0.002, 0.02)  # [m/s, rad/s] converged only when the task frame is this slow
DIVERGED_RATIO = 20.0  # an error this many times the first one has diverged


class DynamicPanda(PandaArm):
    """The Panda's kinematics with joint positions set from outside (by the joint dynamics).

    ``tool_frame`` names the tool point P: the TCP between the fingertips, 0.1034 m along the
    hand's z axis.
    """

    tool_frame = "panda_hand_tcp"

    def __init__(self, q: np.ndarray | None = None, **kwargs):
        super().__init__(q, **kwargs)
        self.tool_id = self.model.getFrameId(self.tool_frame)
        self.P_ee = (geo.inverse(self.T_world_ee()) @ self.data.oMf[self.tool_id].homogeneous)[
            :3, 3
        ].copy()  # [m] the tool point in the hand frame, ^eP

    def set_q(self, q: np.ndarray) -> None:
        """Put the arm at ``q`` [rad] (kinematics only: the dynamics live in JointSim)."""
        self._q = np.array(q, dtype=float)
        self._update()

    def P_world(self) -> np.ndarray:
        """The tool point P in the world [m], through the true kinematics."""
        return geo.transform_points(self.T_world_ee(), self.P_ee[None])[0]

    def joint_origins_world(self) -> np.ndarray:
        """The base, the joint origins and the tool point (9,3) [m]: a stick figure."""
        points = [np.zeros(3)] + [self.data.oMi[j].translation.copy() for j in range(1, 8)]
        return np.array([*points, self.P_world()])


def resolve_min_norm(arm: PandaArm, screw: np.ndarray, T_ee_frame: np.ndarray) -> np.ndarray:
    """``J^T (J J^T + d^2 I)^-1 screw`` [rad/s]: joint velocities realising ``screw`` (in the
    frame at ``T_ee_frame``) with minimum norm; linear in ``screw`` (no posture term, no limit
    scaling), ``d`` the arm's damping."""
    J_ee = pin.computeFrameJacobian(arm.model, arm.data, arm.q, arm.ee_id, pin.LOCAL)
    J = geo.adjoint(geo.inverse(T_ee_frame)) @ J_ee
    return J.T @ np.linalg.solve(J @ J.T + arm.damping**2 * np.eye(6), screw)


def direct_loop_matrix(g: float, beta: float, x: float) -> np.ndarray:
    """The sampled direct loop of one joint-space mode, on ``[y_k, y_{k-1}, T q'_k]``.

    Linearised (the visual law and the resolution invert the task Jacobian on its row
    space), one mode ``y`` of the joint error obeys ``I y'' + b y' = tau`` with the torque
    ``tau_k = c (-K y_k - (y_k - y_{k-1}) / T)`` held over ``T``. With the velocity-loop gain
    ``g = c T / I``, ``beta = K T`` and ``x = b T / I``, the exact zero-order-hold step is::

        y_{k+1}   = y_k + phi1 z_k + phi2 a_k        a_k = g (-(1 + beta) y_k + y_{k-1})
        z_{k+1}   = e^-x z_k + phi1 a_k              z_k = T y'_k

    (``phi1, phi2`` as in :meth:`app.robot.joint_servo.JointPlant.discretise`). The loop is stable
    iff every eigenvalue lies inside the unit circle.
    """
    phi1, phi2 = (float(v) for v in phi_functions(np.array(x)))
    return np.array(
        [
            [1.0 - phi2 * g * (1.0 + beta), phi2 * g, phi1],
            [1.0, 0.0, 0.0],
            [-phi1 * g * (1.0 + beta), phi1 * g, float(np.exp(-x))],
        ]
    )


def direct_spectral_radius(
    plant: JointPlant, gains: PdGains, scale: float, gain: float, period: float
) -> float:
    """The largest eigenvalue modulus of :func:`direct_loop_matrix` over the joints, for the
    direct law with velocity gain ``c = scale Kd`` [N m s/rad], visual gain ``gain`` [1/s]
    and camera period ``period`` [s]. Below 1: stable."""
    worst = 0.0
    for I, b, kd in zip(plant.inertia, plant.damping, gains.kd, strict=True):
        A = direct_loop_matrix(scale * kd * period / I, gain * period, b * period / I)
        worst = max(worst, float(np.abs(np.linalg.eigvals(A)).max()))
    return worst


def direct_period_limit(
    plant: JointPlant, gains: PdGains, scale: float, gain: float, longest: float = 1.0
) -> float:
    """The longest camera period [s] for which the direct loop is stable (bisection on
    :func:`direct_spectral_radius`; ``longest`` if it is stable up to there). 0 when
    ``gain <= 0``: without position feedback the loop is never asymptotically stable."""
    if gain <= 0:
        return 0.0
    if direct_spectral_radius(plant, gains, scale, gain, longest) < 1.0:
        return longest
    low, high = 1e-6, longest
    for _ in range(60):
        mid = 0.5 * (low + high)
        if direct_spectral_radius(plant, gains, scale, gain, mid) < 1.0:
            low = mid
        else:
            high = mid
    return low


@dataclass
class Sense:
    """What vision gives at one camera sample."""

    signal: np.ndarray  # what is measured: f (image plane [m], stacked) or E (world [m])
    norm: float  # ||e|| in the task's display unit (px or mm)
    true_error_mm: float = float("nan")  # PointTask: the true ||P - S|| [mm]
    features_px: np.ndarray | None = None  # what is drawn in the camera image (N,2)


class ImageTask:
    """Eye-in-hand IBVS with four points, eq (55): ``u = K J^+ (f_d - f)``, a camera screw.

    ``T_ee_cam_estimated`` is the believed hand-eye pose the screw is resolved with.
    """

    unit = "px"

    def __init__(
        self,
        scene: EyeInHandScene,
        controller: ResolvedRateIbvs,
        T_ee_cam_estimated: np.ndarray,
    ):
        self.scene = scene
        self.controller = controller
        self.T_ee_cam_estimated = np.array(T_ee_cam_estimated, dtype=float)
        self._px = np.empty((0, 2))  # the latest measured features [px] and true depths [m]
        self._depth = np.empty(0)

    def sense(self, arm: DynamicPanda) -> Sense:
        proj = self.scene.observe().projection
        if proj.behind.any():
            i = int(np.flatnonzero(proj.behind)[0])
            raise ServoFault(f"point {i} went behind the camera (z = {proj.depth[i]:.3f} m)")
        if proj.outside.any():
            i = int(np.flatnonzero(proj.outside)[0])
            u, v = proj.px[i]
            raise ServoFault(f"feature {i} left the image at ({u:.0f}, {v:.0f}) px")
        c = self.controller
        e_px = c.desired_px - proj.px
        self._px, self._depth = proj.px, proj.depth
        uv = c.intrinsics.px_to_image(proj.px)
        return Sense(
            signal=uv.reshape(-1),
            norm=float(np.sqrt(np.sum(e_px * e_px))),
            features_px=proj.px,
        )

    def frame(self, arm: DynamicPanda) -> np.ndarray:
        return self.T_ee_cam_estimated

    def screw(self, sense: Sense, gain: float) -> np.ndarray:
        """Eq (55), the camera screw [m/s, rad/s] in the (believed) camera frame."""
        self.controller.settings.gain = gain
        return self.controller.command(self._px, self._depth)

    def rate_screw(self, sense: Sense, previous: Sense, period: float) -> np.ndarray:
        """The camera screw that explains the image motion between two samples:
        ``J^+ (f_k - f_{k-1}) / T`` with the current Jacobian (camera-motion sign)."""
        J = jacobian_camera_motion(
            sense.signal.reshape(-1, 2), self._depth, self.controller.intrinsics.focal_m
        )
        v, _ = pseudo_inverse_solve(J, (sense.signal - previous.signal) / period)
        return v


class PointTask:
    """Point-to-point positioning of the tool point P at S, seen by a fixed camera.

    The camera measures 3D points in its own frame exactly (the reconstruction of Section
    IV-C is not the topic here); what the controller gets wrong is the camera's pose in the
    world, ``T_world_cam_estimated`` (the camera-to-base, "eye-to-hand", calibration). The
    error, in world coordinates [m]:

    * EOL, eq (21): ``E = x_e(^eP) - x_c_hat(^cS)``: P from the kinematics, S through the
      believed camera pose;
    * ECL, eq (24): ``E = x_c_hat(^cP - ^cS)``: both points seen by the camera (only the
      believed rotation touches their difference).

    ``u3 = -K E`` is the translation of a world-aligned frame at P. The point fixes 3 of the
    arm's 7 degrees of freedom; the hand also keeps the orientation it had at the first
    sample, ``Omega = -K phi`` with ``phi = log(R R_0^T)`` (world axes), where ``R`` is the
    hand's orientation from the kinematics (EOL) or seen on the tool by the camera (ECL, a
    marker on the tool, through the believed camera rotation). So the direct structure sees,
    and damps, six degrees of freedom, as in the image task.
    """

    unit = "mm"

    def __init__(
        self,
        S_world: np.ndarray,
        camera: Camera,
        T_world_cam: np.ndarray,
        T_world_cam_estimated: np.ndarray,
        endpoint: str,
    ):
        if endpoint not in ENDPOINTS:
            raise ValueError(f"endpoint must be one of {ENDPOINTS}, got {endpoint!r}")
        self.S_world = np.asarray(S_world, dtype=float)
        self.camera = camera
        self.T_world_cam = np.array(T_world_cam, dtype=float)
        self.T_world_cam_estimated = np.array(T_world_cam_estimated, dtype=float)
        self.endpoint = endpoint
        self.R_start: np.ndarray | None = None  # the hand orientation to hold (as measured)

    @property
    def S_believed_world(self) -> np.ndarray:
        """Where the controller believes S is: ``x_c_hat(^cS)`` [m]."""
        S_cam = geo.transform_points(geo.inverse(self.T_world_cam), self.S_world[None])
        return geo.transform_points(self.T_world_cam_estimated, S_cam)[0]

    def sense(self, arm: DynamicPanda) -> Sense:
        P_world = arm.P_world()
        T_cam_world = geo.inverse(self.T_world_cam)
        S_cam, P_cam = geo.transform_points(T_cam_world, np.array([self.S_world, P_world]))
        proj = self.camera.project(np.array([S_cam, P_cam]))
        names = ("the stationing point S", "the tool point P")
        watched = 2 if self.endpoint == "ECL" else 1  # EOL never looks at the tool
        for i in range(watched):
            if proj.behind[i] or proj.outside[i]:
                raise ServoFault(f"{names[i]} is out of the fixed camera's view")
        R_hat = self.T_world_cam_estimated[:3, :3]
        if self.endpoint == "EOL":
            E = P_world - geo.transform_points(self.T_world_cam_estimated, S_cam[None])[0]
            R = arm.T_world_ee()[:3, :3]
        else:
            E = R_hat @ (P_cam - S_cam)
            R = R_hat @ (T_cam_world[:3, :3] @ arm.T_world_ee()[:3, :3])  # the tool, as seen
        if self.R_start is None:
            self.R_start = R.copy()
        phi = geo.rotation_to_angle_axis(R @ self.R_start.T)
        return Sense(
            signal=np.concatenate([E, phi]),
            norm=1e3 * float(np.linalg.norm(E)),
            true_error_mm=1e3 * float(np.linalg.norm(P_world - self.S_world)),
            features_px=proj.px,
        )

    def frame(self, arm: DynamicPanda) -> np.ndarray:
        """A frame at P with world-aligned axes, as seen from the hand (this instant)."""
        return geo.make_pose(arm.T_world_ee()[:3, :3].T, arm.P_ee)

    def screw(self, sense: Sense, gain: float) -> np.ndarray:
        """``[u3; Omega] = -K [E; phi]`` [m/s, rad/s] (eqs 21, 24; orientation held)."""
        return -gain * sense.signal

    def rate_screw(self, sense: Sense, previous: Sense, period: float) -> np.ndarray:
        """``([E; phi]_k - [E; phi]_{k-1}) / T``: the motion of the tool seen in two samples."""
        return (sense.signal - previous.signal) / period


@dataclass
class RunSettings:
    """The knobs of a run; any may change between two camera samples."""

    structure: str = "look-and-move"  # look-and-move | direct
    gain: float = 1.0  # K [1/s] of the visual law
    camera_steps: int = 40  # joint periods per camera period (T = camera_steps h)
    joint_period: float = 1e-3  # h [s]
    joint_bandwidth_hz: float = 10.0  # wn / 2 pi of each closed joint loop
    joint_zeta: float = 0.7  # damping ratio of each closed joint loop
    direct_gain_scale: float = 1.0  # s: the direct law's velocity gain as a fraction of Kd
    tolerance: float = 0.5  # converged when the error is below this (task unit) ...
    max_time_s: float = 20.0  # [s] the run gives up after this

    @property
    def camera_period(self) -> float:
        """T [s]."""
        return self.camera_steps * self.joint_period

    def __post_init__(self) -> None:
        if self.structure not in STRUCTURES:
            raise ValueError(f"structure must be one of {STRUCTURES}, got {self.structure!r}")
        if self.camera_steps < 1:
            raise ValueError("a camera period is at least one joint period")


@dataclass
class Record:
    """Camera-rate samples of a run (lists, one entry per sample)."""

    t: list = field(default_factory=list)  # [s]
    error: list = field(default_factory=list)  # ||e|| [task unit]
    true_error_mm: list = field(default_factory=list)
    q: list = field(default_factory=list)  # [rad]
    command: list = field(default_factory=list)  # dq_ref [rad/s] or tau [N m]
    features_px: list = field(default_factory=list)
    tool_world: list = field(default_factory=list)  # [m] the tool point P
    cam_world: list = field(default_factory=list)  # [m] the (eye-in-hand) camera centre


class ArchitectureRun(RunState):
    """One task under one structure: :meth:`step` is one camera period (see the module doc)."""

    def __init__(
        self,
        arm: DynamicPanda,
        plant: JointPlant,
        task: ImageTask | PointTask,
        settings: RunSettings,
    ):
        self.arm = arm
        self.plant = plant
        self.task = task
        self.settings = settings
        self.sim = JointSim(plant, arm.q.copy(), settings.joint_period)
        self.q_ref = arm.q.copy()  # the joint servo's set-point [rad]
        self.record = Record()
        self.joint_logs: list[JointLog] = []
        self.previous: Sense | None = None
        self.first_norm: float | None = None
        self.stop_reason: str | None = None
        self.torque_saturated = False
        self.stopped_at_limit: set[int] = set()
        self.k = 0  # camera samples taken

    @property
    def gains(self) -> PdGains:
        s = self.settings
        return design_pd(self.plant, s.joint_bandwidth_hz, s.joint_zeta)

    @property
    def t(self) -> float:
        return self.sim.t

    def step(self) -> bool:
        """Sample, decide, act for one camera period; False once the run has stopped."""
        if self.stopped:
            return False
        s = self.settings
        if abs(self.sim.h - s.joint_period) > 1e-15:
            self.sim.set_period(s.joint_period)
        arm, task = self.arm, self.task
        arm.set_q(self.sim.q)
        try:
            sense = task.sense(arm)
        except ServoFault as fault:
            return self._stop(str(fault))
        if self.first_norm is None:
            self.first_norm = max(sense.norm, 1e-12)
        rec = self.record
        rec.t.append(self.sim.t)
        rec.error.append(sense.norm)
        rec.true_error_mm.append(sense.true_error_mm)
        rec.q.append(self.sim.q.copy())
        rec.features_px.append(sense.features_px)
        rec.tool_world.append(arm.P_world())
        rec.cam_world.append(arm.T_world_cam()[:3, 3].copy())
        frame = task.frame(arm)
        if sense.norm < s.tolerance and self._settled(frame):
            rec.command.append(np.zeros(self.plant.n))
            return self._stop("converged")
        if sense.norm > DIVERGED_RATIO * self.first_norm:
            rec.command.append(np.zeros(self.plant.n))
            return self._stop(
                f"diverged: the error grew to {sense.norm / self.first_norm:.0f} times "
                "its first value"
            )
        if self.sim.t >= s.max_time_s - 1e-9:
            rec.command.append(np.zeros(self.plant.n))
            return self._stop(f"not converged after {s.max_time_s:g} s")

        u = task.screw(sense, s.gain)
        try:
            if s.structure == "look-and-move":
                dq_ref, _ = arm.joint_velocities(u, frame)
                log, self.q_ref = self.sim.servo(self.gains, self.q_ref, dq_ref, s.camera_steps)
                rec.command.append(dq_ref)
            else:
                v_hat = (
                    np.zeros(6)
                    if self.previous is None
                    else task.rate_screw(sense, self.previous, s.camera_period)
                )
                tau = s.direct_gain_scale * self.gains.kd * resolve_min_norm(arm, u - v_hat, frame)
                log = self.sim.hold_torque(tau, s.camera_steps)
                self.q_ref = self.sim.q.copy()  # a later switch to the joint servo starts here
                rec.command.append(np.clip(tau, -self.plant.torque_limit, self.plant.torque_limit))
        except (ServoFault, np.linalg.LinAlgError) as err:
            rec.command.append(np.zeros(self.plant.n))
            return self._stop(f"the control law failed: {err}")
        self.joint_logs.append(log)
        self.torque_saturated |= log.saturated
        self.stopped_at_limit |= set(log.stopped_at_limit)
        self.previous = sense
        self.k += 1
        return True

    def frame_speed(self, T_ee_frame: np.ndarray) -> tuple[float, float]:
        """Speeds [m/s, rad/s] of the task frame (at ``T_ee_frame``) now, from ``J q'``.

        Converged means: the error is within tolerance *and* the task frame is at rest. The
        arm may still move in the null space of the task (the elbow's self-motion), which
        the camera cannot see.
        """
        arm = self.arm
        J_ee = pin.computeFrameJacobian(arm.model, arm.data, arm.q, arm.ee_id, pin.LOCAL)
        twist = geo.adjoint(geo.inverse(T_ee_frame)) @ (J_ee @ self.sim.qd)
        return float(np.linalg.norm(twist[:3])), float(np.linalg.norm(twist[3:]))

    def _settled(self, T_ee_frame: np.ndarray) -> bool:
        linear, angular = self.frame_speed(T_ee_frame)
        return linear < SETTLED_SPEED[0] and angular < SETTLED_SPEED[1]

    def run(self) -> ArchitectureRun:
        while self.step():
            pass
        return self

    # --- what a run achieved -----------------------------------------------------------
    def joint_history(self) -> JointLog:
        """All joint-rate samples so far, as one log."""
        logs = self.joint_logs
        n = self.plant.n
        if not logs:
            empty = np.empty((0, n))
            return JointLog(np.empty(0), empty, empty, empty)
        return JointLog(
            np.concatenate([g.t for g in logs]),
            np.concatenate([g.q for g in logs]),
            np.concatenate([g.qd for g in logs]),
            np.concatenate([g.tau for g in logs]),
        )

    def metrics(self) -> dict:
        """Convergence, time, final errors, how much the error rose, torque peaks."""
        rec = self.record
        err = np.asarray(rec.error)
        out: dict = {
            "converged": self.converged,
            "stop_reason": self.stop_reason or "running",
            "time_s": float(self.sim.t),
            "camera_samples": len(err),
            "time_to_converge_s": float(rec.t[-1]) if self.converged else None,
            "first_error": float(err[0]) if err.size else float("nan"),
            "final_error": float(err[-1]) if err.size else float("nan"),
            "error_unit": self.task.unit,
            "max_error_ratio": float(err.max() / max(err[0], 1e-12)) if err.size else float("nan"),
            "error_rises": int(np.sum(np.diff(err) > 0.01 * err[0])) if err.size > 1 else 0,
        }
        true = np.asarray(rec.true_error_mm)
        if true.size and np.isfinite(true[-1]):
            out["final_true_error_mm"] = float(true[-1])
        history = self.joint_history()
        out["max_torque_nm"] = float(np.abs(history.tau).max()) if history.tau.size else 0.0
        out["max_joint_speed_rad_s"] = float(np.abs(history.qd).max()) if history.qd.size else 0.0
        out["torque_saturated"] = self.torque_saturated
        out["joints_at_limit"] = sorted(j + 1 for j in self.stopped_at_limit)
        return out


class JointStepRun(RunState):
    """The joint servo alone on the arm: joint ``joint`` (0-based) has its set-point stepped
    by ``step_rad`` [rad] at t = 0, watched for ``duration`` [s]; ``step(dt)`` advances dt."""

    SETTLED = 0.02  # converged: within 2 % of the step at the end

    def __init__(
        self,
        arm: DynamicPanda,
        plant: JointPlant,
        gains: PdGains,
        joint: int,
        step_rad: float,
        joint_period: float,
        duration: float,
    ):
        self.arm = arm
        self.plant = plant
        self.gains = gains
        self.sim = JointSim(plant, arm.q.copy(), joint_period)
        self.q0 = arm.q.copy()
        self.joint = int(joint)
        self.step_rad = float(step_rad)
        self.duration = float(duration)
        self.q_ref = self.q0.copy()
        self.q_ref[self.joint] += self.step_rad
        self.logs: list[JointLog] = []
        self.stop_reason: str | None = None

    @property
    def t(self) -> float:
        return self.sim.t

    def step(self, dt: float) -> None:
        if self.stopped:
            return
        n = max(1, int(round(dt / self.sim.h)))
        log, _ = self.sim.servo(self.gains, self.q_ref, np.zeros(self.plant.n), n)
        self.logs.append(log)
        self.arm.set_q(self.sim.q)
        if self.sim.t >= self.duration - 1e-9:
            settled = abs(self.response()[1][-1] - 1.0) < self.SETTLED
            self.stop_reason = (
                "converged" if settled else f"not within 2 % of the step after {self.duration:g} s"
            )

    def history(self) -> JointLog:
        """All joint-rate samples so far."""
        n = self.plant.n
        if not self.logs:
            empty = np.empty((0, n))
            return JointLog(np.empty(0), empty, empty, empty)
        return JointLog(*(np.concatenate([getattr(g, k) for g in self.logs]) for k in
                          ("t", "q", "qd", "tau")))  # fmt: skip

    def response(self) -> tuple[np.ndarray, np.ndarray]:
        """Times [s] and the stepped joint's normalised response ``(q - q0) / step``."""
        h = self.history()
        return h.t, (h.q[:, self.joint] - self.q0[self.joint]) / self.step_rad

    def analytic(self) -> dict:
        """The stepped joint's ``wn`` [rad/s], ``zeta``, overshoot [fraction], ``tp`` [s]."""
        wn = float(natural_frequency(self.plant, self.gains)[self.joint])
        zeta = float(damping_ratio(self.plant, self.gains)[self.joint])
        return {"wn": wn, "zeta": zeta, "overshoot": overshoot(zeta), "tp": peak_time(wn, zeta)}

    def metrics(self) -> dict:
        """The formulas' overshoot and peak time against the simulated ones."""
        a = self.analytic()
        t, y = self.response()
        tau = self.history().tau
        out = {
            "stop_reason": self.stop_reason or "running",
            "converged": self.converged,
            "wn_rad_s": a["wn"],
            "zeta": a["zeta"],
            "overshoot_formula_pct": 100 * a["overshoot"],
            "peak_time_formula_s": a["tp"],
        }
        if y.size:
            i = int(np.argmax(y))
            out["overshoot_measured_pct"] = 100 * float(y[i] - 1.0)
            out["peak_time_measured_s"] = float(t[i])
            out["max_deviation_from_formula"] = float(
                np.abs(y - step_response(t, a["wn"], a["zeta"])).max()
            )
            out["max_torque_nm"] = float(np.abs(tau[:, self.joint]).max())
            out["torque_saturated"] = bool(np.any(np.abs(tau) >= self.plant.torque_limit - 1e-9))
        return out
