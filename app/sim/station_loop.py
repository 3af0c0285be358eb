"""A point-feature task on the Panda as the pipeline (tutorial IV-A, eqs 20-31): tool points
on the hand driven to stationing points that a camera measures, with the controller's
beliefs (the camera's pose, the robot's kinematics) beside the truth.

The world is a :class:`StationScene`; the stages are those of
:mod:`app.sim.stages.station`: the camera in use measures the points (1, 2), the controller
believes a calibrated camera pose and its kinematic model (3), the task's law gives the
screw (4), and the arm holds it, after the latency line, in the frame the controller
believes (5). :class:`PointToPointLoop` (eqs 20-28) and :class:`PointToLineLoop` (eqs
29-31) are the two compositions, with what their views and checks read. The record (kind
``scene``) is described by :class:`~app.sim.stages.station.StationLaw`; the run stops
"converged", "max_time_s (... s) reached", or "done: the added motion ran for max_time_s
(... s)", or with the fault that stopped it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from app.control.endpoint import Endpoint
from app.core import geometry as geo
from app.core.camera import Camera
from app.core.fault import ServoFault
from app.robot.kinematic_error import ArmWithBelief, KinematicError
from app.sim.pipeline import LoopSettings, Pipeline, Seen
from app.sim.stages.station import (
    BelievedFrameHold,
    CalibratedBelief,
    CameraMount,
    ExactPoints,
    LineTask,
    PointToLineLaw,
    PointToPointLaw,
    Sample,
    Screw,
    StationBelief,
    StationCamera,
    StationLaw,
    StationTask,
    rank_and_singular_values,
)
from app.world.configurations import FixedCamera

__all__ = ["PointToLineLoop", "PointToPointLoop", "StationLoop", "StationScene"]


class StationScene:
    """The true scene: the Panda (moved by its believed model's resolved rate), a camera
    standing in the workspace (``fixed``) and one on the hand (``arm.T_ee_cam``), both with
    the model ``camera``; the stationing points ``S`` (N,3) [m, world] and the tool points
    ``P_ee`` (M,3) [m, hand]. ``S_names``, ``P_names``: the points as a stop names them."""

    def __init__(
        self,
        arm: ArmWithBelief,
        fixed: FixedCamera,
        camera: Camera,
        S_world: np.ndarray,
        P_ee: np.ndarray,
        S_names: tuple[str, ...],
        P_names: tuple[str, ...],
    ):
        self.arm = arm
        self.fixed = fixed
        self.camera = camera
        self.S = np.array(S_world, dtype=float).reshape(-1, 3)
        self.P_ee = np.array(P_ee, dtype=float).reshape(-1, 3)
        self.S_names, self.P_names = tuple(S_names), tuple(P_names)
        self.R_start = arm.T_world_ee()[:3, :3].copy()  # the hand's orientation at the start

    @property
    def device(self) -> ArmWithBelief:
        return self.arm

    def tools_world(self) -> np.ndarray:
        """The tool points (M,3) [m], world frame, true."""
        return geo.transform_points(self.arm.T_world_ee(), self.P_ee)

    def tool_world(self) -> np.ndarray:
        """The first tool point [m], world frame, true."""
        return self.tools_world()[0]

    def rotation_deg(self) -> float:
        """How far the hand has turned since the start [deg] (true)."""
        R = self.arm.T_world_ee()[:3, :3] @ self.R_start.T
        return float(np.degrees(geo.rotation_angle(R)))


class StationLoop(Pipeline):
    """A point-feature task: ``scene``, the camera ``sense``, the task's ``law``; the
    measurement, the belief and the arm are the station's stages. ``step()`` for the UI,
    ``run()`` headless; ``draw(loop)`` makes what the browser shows.

    ``FINAL``: the metrics read from the last sample (``{metric: column}``).
    """

    FINAL: dict[str, str] = {}

    def __init__(
        self,
        scene: StationScene,
        sense: StationCamera,
        law: StationLaw,
        settings: LoopSettings,
        meta: dict | None = None,
        draw: Callable[[Any], Any] | None = None,
    ):
        super().__init__(
            world=scene,
            sense=sense,
            extract=ExactPoints(),
            estimate=CalibratedBelief(scene),
            law=law,
            act=BelievedFrameHold(law.frame),
            settings=settings,
            columns=law.columns(),
            meta=meta,
            draw=draw,
            kind="scene",
        )

    # --- what the lessons set and read -----------------------------------------------------
    @property
    def scene(self) -> StationScene:
        return self.world

    @property
    def arm(self) -> ArmWithBelief:
        return self.world.arm

    @property
    def task(self) -> StationTask:
        """The law's knobs (gain, tolerance, time limit, ...), read at every sample."""
        return self.law.task

    @property
    def calibration(self) -> CalibratedBelief:
        """The believed camera poses (``T_world_cam_hat``, ``T_ee_cam_hat``)."""
        return self.estimate

    @property
    def camera_error(self) -> bool:
        return self.estimate.camera_error

    @property
    def limited(self) -> bool:
        """Whether the arm's latest motion hit a joint limit."""
        return self.act.limited

    def believe(self, error: KinematicError, camera_error_mm: float, camera_error_deg: float):
        """What the controller believes from now on: the robot's kinematic model off by
        ``error``, the camera's calibrated pose off by ``camera_error_mm`` and ``_deg``."""
        self.arm.set_error(error)
        self.estimate.believe_camera(camera_error_mm, camera_error_deg)

    def rate(self) -> float:
        """The rate [1/s] at which the error should decay: ``exp(-rate t)``."""
        return self.law.rate()

    def T_world_cam(self) -> np.ndarray:
        """The true pose of the camera in use."""
        return self.sense.T_world_cam(self.world)

    def rotation_deg(self) -> float:
        return self.world.rotation_deg()

    # --- the record ------------------------------------------------------------------------
    @property
    def samples(self) -> int:
        return len(self.recorder)

    def column(self, name: str) -> np.ndarray:
        """One column of the record so far (numbers as floats)."""
        return np.asarray(self.recorder.rows[name], dtype=float)

    def last(self, name: str):
        """The latest recorded value of a column (None before the first sample)."""
        values = self.recorder.rows[name]
        return values[-1] if values else None

    def tool_path(self, count: int | None = None) -> np.ndarray:
        """The first tool point's true path (K,3) [m]: its last ``count`` samples (all)."""
        return self.recorder.latest("tool_m", count).reshape(-1, 3)

    # --- the controller now, without a sample ----------------------------------------------
    def look(self) -> tuple[Seen, dict[str, np.ndarray], StationBelief]:
        """Stages 1-3 now, nothing recorded: what the camera gives, the measured points and
        what the controller believes; :class:`ServoFault` if a watched point is out of view."""
        seen = self.sense.sense(self.world)
        features = self.extract.extract(seen, self.rng, self.settings)
        return seen, features, self.estimate.estimate(seen, features)

    def preview(self) -> Sample:
        """The law's sample now (nothing recorded, nothing moved); :class:`ServoFault`."""
        return self.law.sample(*self.look())

    def metrics(self) -> dict:
        """The run's stop, samples, time, the ``FINAL`` columns and the task's own."""
        out: dict = {"stop_reason": self.stop_reason or "running", "samples": self.samples}
        if self.samples:
            out["time_s"] = self.last("t")
            out.update({name: self.last(column) for name, column in self.FINAL.items()})
        out.update(self.task_metrics())
        return out

    def task_metrics(self) -> dict:
        return {}


class PointToPointLoop(StationLoop):
    """The tool point P to the stationing point S, eqs (20)-(28), seen by the camera
    ``mount``, EOL or ECL (``endpoint``), by a 3-DOF or a full ``screw``."""

    FINAL = {
        "final_error_mm": "error_mm",
        "final_true_error_mm": "true_mm",
        "rotation_deg": "rotation_deg",
    }

    def __init__(
        self,
        scene: StationScene,
        mount: CameraMount,
        endpoint: Endpoint,
        screw: Screw,
        task: StationTask,
        settings: LoopSettings,
        meta: dict | None = None,
        draw: Callable[[Any], Any] | None = None,
    ):
        law = PointToPointLaw(scene, task, mount, endpoint, screw)
        sense = StationCamera(mount, tools_watched=1 if law.endpoint == Endpoint.ECL else 0)
        super().__init__(scene, sense, law, settings, meta, draw)
        self.mount, self.endpoint, self.screw = law.mount, law.endpoint, law.screw

    @property
    def fixed_camera(self) -> bool:
        return self.mount == CameraMount.FIXED

    def tool_believed(self) -> np.ndarray:
        """``x_e_hat(^eP)`` [m]: the tool point through the believed kinematics."""
        return geo.transform_points(self.arm.T_world_ee_believed(), self.world.P_ee)[0]

    def S_believed(self) -> np.ndarray:
        """Fixed camera: ``x_c_hat(^cS)`` [m], where the controller believes S is."""
        S_cam = geo.transform_points(geo.inverse(self.world.fixed.T_world_cam), self.world.S)
        return geo.transform_points(self.calibration.T_world_cam_hat, S_cam)[0]

    def hand_eol_end_mm(self) -> float:
        """Eye-in-hand EOL, eq (23) at ``E = 0``: S is seen at ``^cS = ^c x_e_hat(^eP)``,
        truly at ``^e x_c(^cS)`` on the hand; the distance [mm] from P, whatever the
        kinematics."""
        P_ee = self.world.P_ee
        S_cam = geo.transform_points(geo.inverse(self.calibration.T_ee_cam_hat), P_ee)
        S_ee = geo.transform_points(self.arm.T_ee_cam, S_cam)[0]
        return 1e3 * float(np.linalg.norm(S_ee - P_ee[0]))

    def kinematic_offset_mm(self) -> float:
        """``||x_e_hat(^eP) - x_e(^eP)||`` [mm] now: the believed model's error at the tool."""
        return 1e3 * float(np.linalg.norm(self.tool_believed() - self.world.tool_world()))

    def predicted_end_mm(self) -> float:
        """Where the run must end [mm from S], from the calibration alone: fixed EOL
        ``||x_c_hat(^cS) - S||`` (plus what the kinematics add), eye-in-hand EOL the
        hand-eye offset of eq (23), ECL zero."""
        if self.endpoint == Endpoint.ECL:
            return 0.0
        if self.fixed_camera:
            return 1e3 * float(np.linalg.norm(self.S_believed() - self.world.S[0]))
        return self.hand_eol_end_mm()

    def task_metrics(self) -> dict:
        return {"predicted_end_mm": self.predicted_end_mm()}


class PointToLineLoop(StationLoop):
    """The rod's point(s) to the line S1-S2 seen by the standing camera, eqs (29)-(31), EOL
    or ECL, one point or ``two``, with the motions of ``task`` added (see
    :class:`~app.sim.stages.station.PointToLineLaw`)."""

    FINAL = {
        "final_distance_mm": "error_mm",
        "final_true_distance_mm": "true_mm",
        "final_angle_deg": "angle_deg",
    }

    def __init__(
        self,
        scene: StationScene,
        endpoint: Endpoint,
        two: bool,
        task: LineTask,
        settings: LoopSettings,
        line_direction: np.ndarray,
        line_length_m: float,
        meta: dict | None = None,
        draw: Callable[[Any], Any] | None = None,
    ):
        law = PointToLineLaw(scene, task, endpoint, two, line_direction, line_length_m)
        watched = (2 if law.two else 1) if law.endpoint == Endpoint.ECL else 0
        sense = StationCamera(CameraMount.FIXED, tools_watched=watched)
        super().__init__(scene, sense, law, settings, meta, draw)
        self.endpoint, self.two = law.endpoint, law.two

    def believed(self) -> tuple[np.ndarray, np.ndarray]:
        """``(P_hat (2,3), S_hat (2,3))`` [m, base] the controller would use now;
        :class:`ServoFault` if the camera loses a point it needs."""
        return self.law.points(self.look()[2])

    @property
    def settled_at(self):
        """``(P1, R_world_ee)`` when the run first reached the line (None before)."""
        return self.law.settled_at

    def free_travel(self) -> tuple[float, float]:
        """Since the run first reached the line: P1's travel along it [mm], the hand's turn
        about it [deg] (true)."""
        return self.law.free_travel()

    def task_metrics(self) -> dict:
        """The free travel since the run reached the line, and the rank of the error
        Jacobian at the controller's points now (left out when a point is out of view)."""
        travel, turn = self.free_travel()
        out: dict = {"travel_along_mm": travel, "turn_about_deg": turn}
        try:
            P_hat, S_hat = self.believed()
        except ServoFault:
            return out
        rank, _ = rank_and_singular_values(self.law.error_jacobian(P_hat, S_hat))
        out["error_jacobian_rank"] = rank
        return out
