"""Sanderson and Weiss's two questions as runnable loops on the Panda (tutorial Section III).

**Hierarchical or direct?** (:class:`Structure`) At each camera sample (period ``T``) vision
gives a task error ``e`` and the visual law its camera (or tool) screw ``u``; then either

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

:class:`ArchitectureRun` is the pipeline (:mod:`app.sim.pipeline`) composed of the task's
sense and estimate, the task's law (:class:`~app.sim.stages.joint_dynamics.TaskLaw`, or
:class:`~app.sim.stages.joint_dynamics.VelocityError` around it for direct) and the act of the
structure (:class:`~app.sim.stages.joint_dynamics.JointServoRate` or
:class:`~app.sim.stages.joint_dynamics.HeldTorque`), on the plant of
:mod:`app.robot.joint_servo` (decoupled joints, inertia from the Panda's model) under the Panda's
kinematics (:class:`DynamicPanda`). The structure may change between two samples. A run has
converged when the error is within tolerance *and* the task frame is at rest.
:class:`JointStepRun` is the joint servo alone (a scene in time: no camera, no law).

**Error in the image or in 3D?** :class:`ImageTask` is the 4-point eye-in-hand IBVS of eq (55);
:class:`PointTask` brings the tool point P to a stationing point S seen by a fixed camera,
eq (21) when the end-effector is not observed (EOL: P from the kinematics, S through the
believed camera pose) and eq (24) when it is (ECL: both points seen by the camera).

Nothing here raises on a bad state: a point that leaves the image, a diverging error or a run
out of time stops the run with a readable ``stop_reason``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.control.endpoint import Endpoint
from app.control.ibvs import ResolvedRateIbvs, pseudo_inverse_solve
from app.core import geometry as geo
from app.core.camera import Camera
from app.core.choice import Choice
from app.core.fault import ServoFault
from app.core.features import jacobian_camera_motion
from app.robot.devices import PandaArm
from app.robot.joint_servo import (
    JointLog,
    JointPlant,
    PdGains,
    damping_ratio,
    natural_frequency,
    overshoot,
    peak_time,
    phi_functions,
    step_response,
)
from app.sim.pipeline import LoopSettings, Pipeline, RunState, Seen
from app.sim.stages.extract import ProjectionWithNoise
from app.sim.stages.joint_dynamics import (
    DIVERGED_RATIO,
    SETTLED_SPEED,
    HeldTorque,
    JointArm,
    JointServoRate,
    Measured,
    TaskLaw,
    VelocityError,
    resolve_min_norm,
)
from app.sim.trace import Trace
from app.world.scene import EyeInHandScene

__all__ = [
    "ARCHITECTURE_COLUMNS",
    "DIVERGED_RATIO",
    "SETTLED_SPEED",
    "ArchitectureRun",
    "DynamicPanda",
    "ImageTask",
    "JointStepRun",
    "Measured",
    "PointTask",
    "RunSettings",
    "Structure",
    "architecture_metrics",
    "direct_loop_matrix",
    "direct_period_limit",
    "direct_spectral_radius",
    "resolve_min_norm",
]


class Structure(Choice):
    """Hierarchical or direct (the first of Sanderson and Weiss's two questions)."""

    LOOK_AND_MOVE = "look-and-move"  # vision gives joint velocity set-points (Figs. 3, 4)
    DIRECT = "direct"  # vision computes the joint torques (Figs. 5, 6)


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


# --- the tasks: stages 1 and 3, and what the laws ask of them ------------------------------


class ImageTask:
    """Eye-in-hand IBVS with four points, eq (55): ``u = K J^+ (f_d - f)``, a camera screw.

    Stage 1 (:meth:`sense`): the hand camera's true projections; stage 3 (:meth:`estimate`):
    the error in pixels and the features on the image plane through the believed intrinsics.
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

    @property
    def n_points(self) -> int:
        return self.scene.points_target.shape[0]

    def sense(self, world) -> Seen:
        obs = self.scene.observe()
        proj = obs.projection
        if proj.behind.any():
            i = int(np.flatnonzero(proj.behind)[0])
            raise ServoFault(f"point {i} went behind the camera (z = {proj.depth[i]:.3f} m)")
        if proj.outside.any():
            i = int(np.flatnonzero(proj.outside)[0])
            u, v = proj.px[i]
            raise ServoFault(f"feature {i} left the image at ({u:.0f}, {v:.0f}) px")
        return Seen(obs.T_cam_target, {"target": proj}, {"T_world_cam": obs.T_world_cam})

    def estimate(self, seen: Seen, features: dict[str, np.ndarray]) -> Measured:
        """``||f_d - f||`` [px] of the measured features; ``f`` on the image plane [m]
        (believed intrinsics) and the true depths, for the law."""
        c = self.controller
        px = features["target"]
        e_px = c.desired_px - px
        uv = c.intrinsics.px_to_image(px)
        return Measured(
            signal=uv.reshape(-1),
            norm=float(np.sqrt(np.sum(e_px * e_px))),
            px=px,
            depth=seen.projections["target"].depth,
        )

    def meta(self) -> dict:
        return {}

    def frame(self, arm: DynamicPanda) -> np.ndarray:
        return self.T_ee_cam_estimated

    def screw(self, measured: Measured, gain: float) -> np.ndarray:
        """Eq (55), the camera screw [m/s, rad/s] in the (believed) camera frame."""
        self.controller.settings.gain = gain
        return self.controller.command(measured.px, measured.depth)

    def rate_screw(self, measured: Measured, previous: Measured, period: float) -> np.ndarray:
        """The camera screw that explains the image motion between two samples:
        ``J^+ (f_k - f_{k-1}) / T`` with the current Jacobian (camera-motion sign)."""
        J = jacobian_camera_motion(
            measured.signal.reshape(-1, 2), measured.depth, self.controller.intrinsics.focal_m
        )
        v, _ = pseudo_inverse_solve(J, (measured.signal - previous.signal) / period)
        return v


class PointTask:
    """Point-to-point positioning of the tool point P at S, seen by a fixed camera.

    The camera measures 3D points in its own frame exactly (the reconstruction of Section
    IV-C is not the topic here); what the controller gets wrong is the camera's pose in the
    world, ``T_world_cam_estimated`` (the camera-to-base, "eye-to-hand", calibration). The
    error (:meth:`estimate`), in world coordinates [m]:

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
    n_points = 2  # S, then P, in the fixed camera's image

    def __init__(
        self,
        S_world: np.ndarray,
        camera: Camera,
        T_world_cam: np.ndarray,
        T_world_cam_estimated: np.ndarray,
        endpoint: str,
    ):
        self.S_world = np.asarray(S_world, dtype=float)
        self.camera = camera
        self.T_world_cam = np.array(T_world_cam, dtype=float)
        self.T_world_cam_estimated = np.array(T_world_cam_estimated, dtype=float)
        self.endpoint = Endpoint(endpoint)
        self.R_start: np.ndarray | None = None  # the hand orientation to hold (as measured)

    @property
    def S_believed_world(self) -> np.ndarray:
        """Where the controller believes S is: ``x_c_hat(^cS)`` [m]."""
        S_cam = geo.transform_points(geo.inverse(self.T_world_cam), self.S_world[None])
        return geo.transform_points(self.T_world_cam_estimated, S_cam)[0]

    @property
    def eol_offset_mm(self) -> float:
        """Where EOL must end, analytically: ``||x_c_hat(^cS) - S||`` [mm] (eq 21 at E = 0)."""
        return 1e3 * float(np.linalg.norm(self.S_believed_world - self.S_world))

    def sense(self, world) -> Seen:
        """What the fixed camera sees (S and P in its frame, exactly; their pixels; the tool's
        orientation) and what the arm's kinematics give (P and the hand's orientation)."""
        arm = world.arm
        P_world = arm.P_world()
        T_cam_world = geo.inverse(self.T_world_cam)
        S_cam, P_cam = geo.transform_points(T_cam_world, np.array([self.S_world, P_world]))
        proj = self.camera.project(np.array([S_cam, P_cam]))
        names = ("the stationing point S", "the tool point P")
        watched = 2 if self.endpoint == Endpoint.ECL else 1  # EOL never looks at the tool
        for i in range(watched):
            if proj.behind[i] or proj.outside[i]:
                raise ServoFault(f"{names[i]} is out of the fixed camera's view")
        R_world_ee = arm.T_world_ee()[:3, :3]
        extra = {
            "S_cam": S_cam,
            "P_cam": P_cam,
            "R_cam_ee": T_cam_world[:3, :3] @ R_world_ee,  # the tool, as the camera sees it
            "P_world": P_world,  # the kinematics' (a perfect model: the true one)
            "R_world_ee": R_world_ee,
        }
        T_cam_S = geo.make_pose(T_cam_world[:3, :3], S_cam)  # a world-aligned frame at S
        return Seen(T_cam_S, {"points": proj}, extra)

    def estimate(self, seen: Seen, features: dict[str, np.ndarray]) -> Measured:
        """``[E; phi]`` (eq 21 or 24, and the held orientation) through the believed camera
        pose; ``||E||`` [mm] and the true ``||P - S||`` [mm]."""
        x = seen.extra
        R_hat = self.T_world_cam_estimated[:3, :3]
        if self.endpoint == Endpoint.EOL:
            E = x["P_world"] - geo.transform_points(self.T_world_cam_estimated, x["S_cam"][None])[0]
            R = x["R_world_ee"]
        else:
            E = R_hat @ (x["P_cam"] - x["S_cam"])
            R = R_hat @ x["R_cam_ee"]
        if self.R_start is None:
            self.R_start = R.copy()
        phi = geo.rotation_to_angle_axis(R @ self.R_start.T)
        return Measured(
            signal=np.concatenate([E, phi]),
            norm=1e3 * float(np.linalg.norm(E)),
            true_error_mm=1e3 * float(np.linalg.norm(x["P_world"] - self.S_world)),
        )

    def meta(self) -> dict:
        return {"eol_offset_mm": self.eol_offset_mm}

    def frame(self, arm: DynamicPanda) -> np.ndarray:
        """A frame at P with world-aligned axes, as seen from the hand (this instant)."""
        return geo.make_pose(arm.T_world_ee()[:3, :3].T, arm.P_ee)

    def screw(self, measured: Measured, gain: float) -> np.ndarray:
        """``[u3; Omega] = -K [E; phi]`` [m/s, rad/s] (eqs 21, 24; orientation held)."""
        return -gain * measured.signal

    def rate_screw(self, measured: Measured, previous: Measured, period: float) -> np.ndarray:
        """``([E; phi]_k - [E; phi]_{k-1}) / T``: the motion of the tool seen in two samples."""
        return (measured.signal - previous.signal) / period


# --- the run ---------------------------------------------------------------------------------


@dataclass
class RunSettings(LoopSettings):
    """The knobs of a run; any may change between two camera samples. ``period`` is the
    camera period T [s], a whole number of joint periods: set it through ``camera_steps``.
    The pipeline's ``delay_frames`` and ``noise_px`` act as in every loop (0 by default);
    the convergence threshold is ``tolerance``, in the task's unit (``tolerance_px`` is not
    used)."""

    period: float = 0.04  # T [s] = camera_steps joint periods
    max_steps: int = 10**12  # the run ends by its own time limit (max_time_s)
    gain: float = 1.0  # K [1/s] of the visual law
    joint_period: float = 1e-3  # h [s]
    joint_bandwidth_hz: float = 10.0  # wn / 2 pi of each closed joint loop
    joint_zeta: float = 0.7  # damping ratio of each closed joint loop
    direct_gain_scale: float = 1.0  # s: the direct law's velocity gain as a fraction of Kd
    tolerance: float = 0.5  # converged when the error is below this (task unit) ...
    max_time_s: float = 20.0  # [s] the run gives up after this

    @property
    def camera_steps(self) -> int:
        """Joint periods per camera period (T = camera_steps h)."""
        return int(round(self.period / self.joint_period))

    @camera_steps.setter
    def camera_steps(self, steps: int) -> None:
        if steps < 1:
            raise ValueError("a camera period is at least one joint period")
        self.period = steps * self.joint_period

    def __post_init__(self) -> None:
        if self.camera_steps < 1:
            raise ValueError("a camera period is at least one joint period")


ARCHITECTURE_COLUMNS = (  # the record of one camera sample (after t), in this order
    "error",  # ||e|| [task unit: px or mm]
    "true_error_mm",  # the point task: the true ||P - S|| [mm] (NaN for the image task)
    "q",  # [rad] the joints
    "command",  # dq_ref [rad/s] (look-and-move) or tau [N m] (direct) applied; 0 at the end
    "features_px",  # what is drawn in the camera image [px]
    "tool_world",  # [m] the tool point P
    "cam_world",  # [m] the (eye-in-hand) camera centre
    "direct",  # 1 when the sample ran under direct visual servo (its command is a torque)
)


class ArchitectureRun(Pipeline):
    """One task under one structure: :meth:`step` is one camera period (see the module doc).

    The pipeline of the task's sense and estimate (``task``), the measured pixels
    (:class:`~app.sim.stages.extract.ProjectionWithNoise`), the law and the act of
    ``structure``, on the world :class:`~app.sim.stages.joint_dynamics.JointArm`. Assigning
    :attr:`structure` swaps the law and the act between two samples; the arm, the joint
    servo's set-point, the first error and the previous sample stay. The record is one
    :class:`~app.sim.trace.Trace` of kind ``architecture`` (:data:`ARCHITECTURE_COLUMNS`;
    :func:`architecture_metrics`).
    """

    def __init__(
        self,
        arm: DynamicPanda,
        plant: JointPlant,
        task: ImageTask | PointTask,
        settings: RunSettings,
        structure: str = Structure.LOOK_AND_MOVE,
        meta: dict | None = None,
        draw: Callable[[ArchitectureRun], Any] | None = None,
    ):
        world = JointArm(arm, plant, settings.joint_period)
        self.task = task
        self.task_law = TaskLaw(world, task)
        self._structure = Structure(structure)
        law, act = self._stages(self._structure, settings)
        n = plant.n
        shapes = {"error": (), "true_error_mm": (), "q": (n,), "command": (n,),
                  "features_px": (2 * task.n_points,), "tool_world": (3,), "cam_world": (3,),
                  "direct": ()}  # fmt: skip
        super().__init__(
            world=world,
            sense=task,
            extract=ProjectionWithNoise(),
            estimate=task,
            law=law,
            act=act,
            settings=settings,
            columns={name: shapes[name] for name in ARCHITECTURE_COLUMNS},
            meta=meta,
            draw=draw,
            kind="architecture",
        )

    def _stages(self, structure: Structure, settings: RunSettings):
        if structure == Structure.DIRECT:
            return VelocityError(self.task_law), HeldTorque(self.task, settings)
        return self.task_law, JointServoRate(self.task, settings)

    @property
    def structure(self) -> Structure:
        return self._structure

    @structure.setter
    def structure(self, structure: str) -> None:
        self._structure = Structure(structure)
        self.law, self.act = self._stages(self._structure, self.settings)

    @property
    def t(self) -> float:
        """The simulated time [s] (the camera period may change during the run)."""
        return self.world.sim.t

    @property
    def arm(self) -> DynamicPanda:
        return self.world.arm

    @property
    def plant(self) -> JointPlant:
        return self.world.plant

    @property
    def sim(self):
        """The joints in time (:class:`~app.robot.joint_servo.JointSim`)."""
        return self.world.sim

    @property
    def gains(self) -> PdGains:
        """The joint servo's PD gains now."""
        return self.world.gains(self.settings)

    @property
    def rows(self) -> dict[str, list]:
        """The record so far, column by column (lists)."""
        return self.recorder.rows

    @property
    def meta(self) -> dict:
        """The record's metadata (the course adds its lesson and parameters)."""
        return self.recorder.meta

    def joint_history(self) -> JointLog:
        """All joint-rate samples so far, as one log."""
        return self.world.history()

    def measure_now(self) -> Measured | None:
        """What vision gives of the arm as it is (None if the task cannot be sensed)."""
        try:
            seen = self.task.sense(self.world)
        except ServoFault:
            return None
        return self.task.estimate(seen, {k: p.px for k, p in seen.projections.items()})

    def acted(self) -> None:
        """The sample's ``command`` is what the act stage applied."""
        if self.act.applied is not None:
            self.recorder.rows["command"][-1] = self.act.applied
            self.act.applied = None

    def trace(self) -> Trace:
        """The record so far; its metadata says what the joints did until now."""
        self.recorder.meta.update(self.law.meta(self.settings))
        self.recorder.meta.update(self.world.summary())
        return super().trace()

    def metrics(self) -> dict:
        """:func:`architecture_metrics` of the record so far."""
        return architecture_metrics(self.trace())


def architecture_metrics(trace: Trace) -> dict:
    """What an architecture run achieved: convergence, time, final errors, how much the error
    rose, the joints' peaks (from the metadata the run writes), and for the point task where
    EOL must end (``eol_offset_mm``)."""
    err = trace.error
    meta = trace.meta
    converged = trace.stop_reason == "converged"
    out: dict = {
        "converged": converged,
        "stop_reason": trace.stop_reason,
        "time_s": float(meta["time_s"]),
        "camera_samples": len(err),
        "time_to_converge_s": float(trace.t[-1]) if converged else None,
        "first_error": float(err[0]) if err.size else float("nan"),
        "final_error": float(err[-1]) if err.size else float("nan"),
        "error_unit": meta["error_unit"],
        "max_error_ratio": float(err.max() / max(err[0], 1e-12)) if err.size else float("nan"),
        "error_rises": int(np.sum(np.diff(err) > 0.01 * err[0])) if err.size > 1 else 0,
    }
    true = trace.true_error_mm
    if true.size and np.isfinite(true[-1]):
        out["final_true_error_mm"] = float(true[-1])
    for key in ("max_torque_nm", "max_joint_speed_rad_s", "torque_saturated", "joints_at_limit"):
        out[key] = meta[key]
    if "eol_offset_mm" in meta:
        out["eol_offset_mm"] = meta["eol_offset_mm"]
    return out


class JointStepRun(RunState):
    """The joint servo alone on the arm: joint ``joint`` (0-based) has its set-point stepped
    by ``step_rad`` [rad] at t = 0, watched for ``duration`` [s]; ``step(dt)`` advances dt.

    Not a pipeline: nothing is sensed and no law decides; it is the act stage of
    look-and-move (the PD servo) given a constant set-point, a scene in time.
    """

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
        self.joints = JointArm(arm, plant, joint_period)
        self.q0 = arm.q.copy()
        self.joint = int(joint)
        self.step_rad = float(step_rad)
        self.duration = float(duration)
        self.q_ref = self.q0.copy()
        self.q_ref[self.joint] += self.step_rad
        self.stop_reason: str | None = None

    @property
    def sim(self):
        return self.joints.sim

    @property
    def logs(self) -> list[JointLog]:
        return self.joints.logs

    @property
    def t(self) -> float:
        return self.sim.t

    def step(self, dt: float) -> None:
        if self.stopped:
            return
        n = max(1, int(round(dt / self.sim.h)))
        log, _ = self.sim.servo(self.gains, self.q_ref, np.zeros(self.plant.n), n)
        self.joints.took(log)
        if self.sim.t >= self.duration - 1e-9:
            settled = abs(self.response()[1][-1] - 1.0) < self.SETTLED
            self.stop_reason = (
                "converged" if settled else f"not within 2 % of the step after {self.duration:g} s"
            )

    def history(self) -> JointLog:
        """All joint-rate samples so far."""
        return self.joints.history()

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
