"""The position-based servo loop with the target pose estimated from the image (Section IV-B).

The pipeline (:mod:`app.sim.pipeline`) composed of

1. **sense** (:class:`~app.sim.stages.sense.PoseTargets`): the true camera (on the hand, or
   standing in the world) projects the target's four points and, when the end-effector is
   observed, the four points of a marker on the hand;
2. **extract**: measured pixels = true pixels + Gaussian noise (seeded);
3. **estimate** (:class:`~app.sim.stages.estimate.SquarePoses`): the target pose ``c_x_t``
   (and the marker's, hence ``c_x_e``) by ``cv2.solvePnP`` on the measured pixels with the
   *estimated* intrinsics (four coplanar points give a unique pose, Section IV-C);
4. **law** (:class:`~app.sim.stages.laws.PoseLaw`): the pose error ``e_x_e*`` (32), with the
   believed camera mount (``e_x_c`` on the hand, ``0_x_c`` standing) where the setup needs
   it, and the angle-axis law (33)-(34) in end-effector coordinates;
5. **act** (:class:`~app.sim.stages.act.StraightLineHold`): the screw passes the latency line
   and is held by the device as a Cartesian linear move holds it.

A run never raises on a bad state: a feature leaving the image, a point behind the camera, a
failed pose estimate or a runaway command stop it with a readable ``stop_reason``. It is a
pure function of the scene, the settings and the seed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics, Projection
from app.core.choice import Choice
from app.estimation.square_pose import PNP_METHODS, estimate_square_pose
from app.robot.devices import Device
from app.sim.pipeline import LoopSettings, Pipeline
from app.sim.stages.act import StraightLineHold, straight_hold_screw
from app.sim.stages.estimate import SquarePoses
from app.sim.stages.extract import ProjectionWithNoise
from app.sim.stages.laws import PoseLaw
from app.sim.stages.sense import PoseTargets
from app.sim.trace import chord_deviation, servo_columns
from app.world.scene import square_target

__all__ = [
    "ECL",
    "PNP_METHODS",
    "SETUPS",
    "PoseObservation",
    "PoseScene",
    "PoseServoLoop",
    "PoseSettings",
    "Setup",
    "chord_deviation",
    "estimate_square_pose",
    "straight_hold_screw",
]


class Setup(Choice):
    """Where the camera is and what it watches (tutorial IV-A, IV-B)."""

    EYE_IN_HAND_EOL = "eye-in-hand EOL"  # on the hand; the end-effector is not observed
    FIXED_EOL = "fixed EOL"  # standing; it does not look at the hand
    FIXED_ECL = "fixed ECL"  # standing, watching a marker on the hand


SETUPS = tuple(m.value for m in Setup)
ECL = Setup.FIXED_ECL


@dataclass
class PoseObservation:
    """What the true camera sees at one instant."""

    T_world_cam: np.ndarray
    T_cam_target: np.ndarray
    T_cam_marker: np.ndarray | None  # None when the scene has no marker
    target: Projection
    marker: Projection | None


class PoseScene:
    """The true world: a device, a target, a camera on the hand or standing, a hand marker.

    ``T_world_cam_fixed`` None: the camera rides on the end-effector (``device.T_ee_cam``);
    otherwise it stands there. ``T_ee_marker`` (or None): a square marker of side
    ``marker_side_m`` fixed to the end-effector, for a standing camera to observe it.
    """

    def __init__(
        self,
        device: Device,
        camera: Camera,
        T_world_target: np.ndarray,
        target_side_m: float,
        T_target_ee_star: np.ndarray,
        T_world_cam_fixed: np.ndarray | None = None,
        T_ee_marker: np.ndarray | None = None,
        marker_side_m: float = 0.08,
    ):
        self.device = device
        self.camera = camera
        self.T_world_target = np.array(T_world_target, dtype=float)
        self.target_side_m = float(target_side_m)
        self.points_target = square_target(target_side_m)
        self.T_target_ee_star = np.array(T_target_ee_star, dtype=float)
        self.T_world_cam_fixed = None if T_world_cam_fixed is None else np.array(T_world_cam_fixed)
        self.T_ee_marker = None if T_ee_marker is None else np.array(T_ee_marker, dtype=float)
        self.marker_side_m = float(marker_side_m)
        self.points_marker = square_target(marker_side_m)

    @property
    def eye_in_hand(self) -> bool:
        return self.T_world_cam_fixed is None

    def T_world_cam(self) -> np.ndarray:
        if self.T_world_cam_fixed is None:
            return self.device.T_world_cam()
        return self.T_world_cam_fixed

    def T_mount(self) -> np.ndarray:
        """The camera's true mount: ``e_x_c`` on the hand, ``0_x_c`` standing."""
        return self.device.T_ee_cam if self.eye_in_hand else self.T_world_cam_fixed

    def T_world_ee_star(self) -> np.ndarray:
        """The stationing pose in the world: ``x_t o t_x_e*``."""
        return self.T_world_target @ self.T_target_ee_star

    def T_world_marker(self) -> np.ndarray | None:
        if self.T_ee_marker is None:
            return None
        return self.device.T_world_ee() @ self.T_ee_marker

    def T_world_cam_at_goal(self) -> np.ndarray:
        """Where the camera is when the end-effector is at e* (a standing camera: where it is)."""
        if self.T_world_cam_fixed is None:
            return self.T_world_ee_star() @ self.device.T_ee_cam
        return self.T_world_cam_fixed

    def observe(self, T_world_ee: np.ndarray | None = None) -> PoseObservation:
        """The true projections with the end-effector at ``T_world_ee`` (default: where it is)."""
        T_world_ee = self.device.T_world_ee() if T_world_ee is None else T_world_ee
        if self.T_world_cam_fixed is None:
            T_world_cam = T_world_ee @ self.device.T_ee_cam
        else:
            T_world_cam = self.T_world_cam_fixed
        T_cam_world = geo.inverse(T_world_cam)
        T_cam_target = T_cam_world @ self.T_world_target
        target = self.camera.project(geo.transform_points(T_cam_target, self.points_target))
        T_cam_marker = marker = None
        if self.T_ee_marker is not None:
            T_cam_marker = T_cam_world @ T_world_ee @ self.T_ee_marker
            marker = self.camera.project(geo.transform_points(T_cam_marker, self.points_marker))
        return PoseObservation(T_world_cam, T_cam_target, T_cam_marker, target, marker)


STALL_SAMPLES = 25  # [samples] a run whose arm has been held back this long (1 s at 25 Hz) ...
STALL_PROGRESS = 0.01  # ... while its estimated error fell by less than this fraction: stalled
BIASED_GOAL_MM = 1.0  # a believed goal this far from e* is worth naming [mm]


@dataclass
class PoseSettings:
    """What the controller believes and its gains; any field may change between two ticks."""

    k1: float = 1.0  # rotation gain [1/s], eq (33)
    k2: float = 1.0  # translation gain [1/s], eq (34)
    pnp: str = "ITERATIVE"  # one of PNP_METHODS
    intrinsics: Intrinsics = field(default_factory=Intrinsics)  # the believed camera
    # The believed camera mount: e_x_c on the hand, 0_x_c standing (None: the true one).
    T_mount: np.ndarray | None = None
    tolerance_mm: float = 0.5  # converged when the estimated error is below both tolerances
    tolerance_deg: float = 0.05


class PoseServoLoop(Pipeline):
    """A pose-based servo loop; ``step()`` for the UI, ``run()`` headless (see the module doc).

    ``setup`` is one of :class:`Setup`. ``draw(loop) -> View`` makes what the browser shows.
    ``pose`` (:class:`PoseSettings`) is what the estimate and the law believe, read at every
    sample.
    """

    def __init__(
        self,
        scene: PoseScene,
        setup: str,
        settings: LoopSettings,
        pose: PoseSettings,
        seed: int = 0,
        meta: dict | None = None,
        draw: Callable[[PoseServoLoop], Any] | None = None,
    ):
        if setup not in SETUPS:
            raise ValueError(f"setup must be one of {SETUPS}, got {setup!r}")
        setup = Setup(setup)
        if scene.eye_in_hand != setup.startswith("eye-in-hand"):
            raise ValueError(f"setup {setup!r} does not match the scene's camera")
        if setup == ECL and scene.T_ee_marker is None:
            raise ValueError("ECL needs a marker on the end-effector")
        self.setup = setup
        self.pose = pose
        sense = PoseTargets(observe_marker=setup == ECL)
        desired = sense.pixels_at(scene, scene.T_world_ee_star())
        super().__init__(
            world=scene,
            sense=sense,
            extract=ProjectionWithNoise(),
            estimate=SquarePoses(scene, pose),
            law=PoseLaw(scene, setup, pose, desired),
            act=StraightLineHold(),
            settings=settings,
            columns=servo_columns(len(desired), scene.device.q.size, **PoseLaw.COLUMNS),
            seed=seed,
            meta=meta,
            draw=draw,
            kind="pbvs",
        )
        self.desired_px = desired

    @property
    def scene(self) -> PoseScene:
        return self.world

    @property
    def observes_ee(self) -> bool:
        return self.setup == ECL

    @property
    def last_estimate(self) -> dict[str, np.ndarray]:
        """The latest ``T_cam_target`` (and ``T_cam_ee``) estimated; empty before any."""
        return self.belief or {}

    def T_mount_believed(self) -> np.ndarray:
        """The believed ``e_x_c`` (hand camera) or ``0_x_c`` (standing camera)."""
        return self.law.T_mount_believed()

    def pose_error(self, est: dict[str, np.ndarray]) -> np.ndarray:
        """Eq (32) as this setup computes it from the estimates."""
        return self.law.pose_error(est)

    def true_error(self) -> np.ndarray:
        """The true ``e_x_e*`` now."""
        return self.law.true_error()

    def believed_goal(self) -> np.ndarray | None:
        """Where the law drives the end-effector, ê* = x_e o ᵉx̂_e* at the latest sample (the
        true e* when the estimate is exact); None before the first sample."""
        rows = self.recorder.rows
        if not rows["error_estimated"]:
            return None
        w = np.asarray(rows["error_estimated"][-1])
        E_hat = geo.make_pose(geo.angle_axis_to_rotation(w[3:]), w[:3])
        return np.asarray(rows["T_world_ee"][-1]) @ E_hat

    def goal_bias_mm(self) -> float:
        """How far ê* is from the true e* [mm] (0 before the first sample)."""
        goal = self.believed_goal()
        if goal is None:
            return 0.0
        return 1e3 * float(np.linalg.norm(goal[:3, 3] - self.scene.T_world_ee_star()[:3, 3]))

    def calibration_believed_wrong(self) -> bool:
        """Whether the controller believes another camera than the true one (intrinsics or
        mount): what biases its pose estimate."""
        mount = self.pose.T_mount
        return self.pose.intrinsics != self.scene.camera.intrinsics or (
            mount is not None and not np.allclose(mount, self.scene.T_mount(), atol=1e-12)
        )

    def acted(self) -> None:
        """After each sample: end a run that has stalled (:meth:`stall_reason`)."""
        reason = self.stall_reason()
        if reason is not None:
            self._stop(reason)

    def stall_reason(self) -> str | None:
        """Why the run has stalled, or None: for the last STALL_SAMPLES samples the arm could
        not realise the command (its joints at a velocity or position limit) and the
        estimated error, in position or in rotation, stayed above its tolerance and fell by
        less than STALL_PROGRESS. The reason names what holds the arm and where the law
        drives it: PBVS goes to the goal its pose estimate gives, ê*, and a believed camera
        that is not the true one biases that estimate (IV-B)."""
        rows = self.recorder.rows
        n = STALL_SAMPLES
        held = rows["limited"][-n:]
        if len(held) < n or not all(held):
            return None
        est = np.asarray(rows["error_estimated"][-n:])
        mm = 1e3 * np.linalg.norm(est[:, :3], axis=1)
        deg = np.degrees(np.linalg.norm(est[:, 3:], axis=1))
        stuck_mm = mm[-1] > self.pose.tolerance_mm and mm[-1] >= (1 - STALL_PROGRESS) * mm[0]
        stuck_deg = deg[-1] > self.pose.tolerance_deg and deg[-1] >= (1 - STALL_PROGRESS) * deg[0]
        if not (stuck_mm or stuck_deg):
            return None
        reason = (
            f"stalled: for {n} samples the estimated error stayed at {mm[-1]:.1f} mm, "
            f"{deg[-1]:.2f}° while the arm could not follow the command"
        )
        device = self.scene.device
        if hasattr(device, "joint_velocities"):
            report = device.joint_velocities(np.asarray(rows["velocity_ee"][-1]), np.eye(4))[1]
            reason += (
                f" (its joint rates clipped at their limits; smallest singular value of its "
                f"Jacobian {report.manipulability:.1e}"
                + (": near a singular posture)" if report.manipulability < 1e-2 else ")")
            )
        bias = self.goal_bias_mm()
        if bias > BIASED_GOAL_MM:
            reason += f"; the goal it drives to, ê*, is {bias:.0f} mm from e*"
            if self.calibration_believed_wrong():
                reason += (
                    ": the believed camera biases the pose estimate, and PBVS goes where the "
                    "estimate says (IV-B: it is as accurate as its calibration)"
                )
        return reason
