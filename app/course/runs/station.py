"""A point-feature task on the Panda, its believed model beside the true one (tutorial IV-A).

A :class:`Station` run drives tool point(s) on the hand to stationing point(s) measured by a
camera, fixed in the workspace or on the hand. The camera measures points exactly in its own
frame; what the controller gets wrong is what it *believes*: the camera's pose (in the world,
or on the hand) and the robot's kinematics (a Panda model with longer links and a joint
offset, :mod:`app.robot.kinematic_error`). A subclass gives the task's camera sample (its error and
law, eqs 20-31); this module gives the calibration-error parameters, the run's tick and its
:class:`~app.course.scene_loop.SceneLoop`, sampled at :data:`PERIOD_S`.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field

import numpy as np

from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.core.errors import hand_eye_estimate
from app.core.fault import ServoFault
from app.course.lesson import Param
from app.course.scene_loop import SceneLoop
from app.robot.devices import PandaArm
from app.robot.kinematic_error import ArmWithBelief, KinematicError
from app.world.configurations import FixedCamera

PERIOD_S = 0.04  # [s] the vision loop's sample period T (a 25 Hz camera)
TOOL_FRAME = "panda_hand_tcp"  # P: between the fingertips, 0.1034 m along the hand's z
INTRINSICS = Intrinsics()  # both cameras: 8 mm lens, 10 um pixels, 640 x 480
# The believed model's errors: the upper arm and the forearm stretched, joint 2's zero off.
LINK_JOINTS = (3, 5)  # pinocchio joints placed by the upper arm (0.316 m), forearm (0.384 m)
OFFSET_JOINT = 2  # the shoulder

ERROR_GROUP = "calibration errors (what the controller believes)"


def calibration_params(camera_help: str) -> tuple[Param, ...]:
    """The camera-pose and robot-kinematics error sliders (both lessons of IV-A)."""
    return (
        Param(
            "camera_error_mm",
            "float",
            0.0,
            camera_help + ": translation error",
            "mm",
            0.0,
            50.0,
            1.0,
            group=ERROR_GROUP,
        ),
        Param(
            "camera_error_deg",
            "float",
            0.0,
            camera_help + ": rotation error (about the same axis)",
            "deg",
            0.0,
            5.0,
            0.1,
            group=ERROR_GROUP,
        ),
        Param(
            "link_error_mm",
            "float",
            0.0,
            "robot kinematics: the believed upper arm and "
            "forearm are each this much longer than the true ones",
            "mm",
            -30.0,
            30.0,
            1.0,
            group=ERROR_GROUP,
        ),
        Param(
            "joint_offset_deg",
            "float",
            0.0,
            "robot kinematics: the believed zero of joint 2 (the shoulder) is off by this much",
            "deg",
            -3.0,
            3.0,
            0.1,
            group=ERROR_GROUP,
        ),
    )


def kinematic_error(params) -> KinematicError:
    """The believed model's error of the sliders ``link_error_mm``, ``joint_offset_deg``."""
    return KinematicError(
        link_mm={j: params["link_error_mm"] for j in LINK_JOINTS},
        offset_deg={OFFSET_JOINT: params["joint_offset_deg"]},
    )


def tool_point_ee(arm: PandaArm, frame: str = TOOL_FRAME) -> np.ndarray:
    """``^eP`` [m]: a frame of the Panda's model, in the hand's coordinates."""
    return arm.point_in_hand(frame)


def fixed_camera(eye, looks_at) -> FixedCamera:
    return FixedCamera(geo.look_at(eye, looks_at), INTRINSICS)


@dataclass
class Sample:
    """What the controller made of one camera sample."""

    error_mm: float  # the error it sees, ||E|| [mm] (line tasks: the largest distance)
    true_mm: float  # the same, measured on the true scene [mm]
    screw: np.ndarray  # [T; Omega] [m/s, rad/s] in the frame at T_ee_frame
    T_ee_frame: np.ndarray  # where that frame is on the hand, as the controller believes
    speed: float  # |velocity of the (first) tool point| [m/s]
    extra: dict = field(default_factory=dict)
    decaying_mm: float | None = None  # what E0 exp(-k t) follows (default: error_mm)


class Station(abc.ABC):
    """One run of a point-feature task on the Panda, the believed model beside the true one.

    Subclasses give :meth:`sense` (camera sample -> :class:`Sample`); this class holds the
    arm, the fixed camera, the believed camera poses, the record, and the loop's tick:
    sense, record, stop (converged below ``tolerance_mm``, or out of time), act for ``T``.
    """

    def __init__(self, params, T_ee_cam: np.ndarray, fixed: FixedCamera):
        self.fixed = fixed
        self.arm = ArmWithBelief(kinematic_error(params), T_ee_cam=T_ee_cam)
        self.R_start = self.arm.T_world_ee()[:3, :3].copy()
        self.rows: list[dict] = []
        self.path: list[np.ndarray] = []  # the first tool point's true path [m]
        self.reference_mm: float | None = None  # E0 exp(-k t), advanced with the gain in force
        self.stop_reason: str | None = None
        self.limited = False
        self.configure(params)

    def configure(self, params) -> None:
        """Live parameters: gain, calibration errors, tolerance, time limit."""
        self.params = dict(params)
        self.arm.set_error(kinematic_error(params))
        mm, deg = params["camera_error_mm"], params["camera_error_deg"]
        self.T_world_cam_hat = hand_eye_estimate(self.fixed.T_world_cam, mm, deg)
        self.T_ee_cam_hat = hand_eye_estimate(self.arm.T_ee_cam, mm, deg)

    @property
    def camera_error(self) -> bool:
        return self.params["camera_error_mm"] > 0 or self.params["camera_error_deg"] > 0

    def rate(self) -> float:
        """The rate [1/s] at which the error should decay: ``exp(-rate t)``."""
        return self.params["gain"]

    @property
    def moving(self) -> bool:
        """Whether a motion is added to the law's (then the run does not stop at the goal)."""
        return False

    @abc.abstractmethod
    def sense(self) -> Sample:
        """Take the camera sample of this task."""

    def settled(self, sample: Sample) -> bool:
        return sample.error_mm < self.params["tolerance_mm"]

    def rotation_deg(self) -> float:
        """How far the hand has turned since the start [deg] (true)."""
        return float(np.degrees(geo.rotation_angle(self.arm.T_world_ee()[:3, :3] @ self.R_start.T)))

    def step(self, t: float, dt: float) -> None:
        if self.stop_reason:
            return
        try:
            s = self.sense()
        except (ServoFault, ValueError) as err:
            self.stop_reason = str(err)
            return
        if self.reference_mm is None:
            self.reference_mm = s.error_mm if s.decaying_mm is None else s.decaying_mm
        self.rows.append(
            dict(
                t=t,
                error_mm=s.error_mm,
                true_mm=s.true_mm,
                reference_mm=self.reference_mm,
                rotation_deg=self.rotation_deg(),
                speed_mm_s=1e3 * s.speed,
                limited=float(self.limited),
                **s.extra,
            )
        )
        self.path.append(self.tool_world().copy())
        if self.settled(s):
            self.stop_reason = "converged"
            return
        if t >= self.params["max_time_s"] - 1e-9:
            limit = f"max_time_s ({self.params['max_time_s']:g} s)"
            self.stop_reason = (
                f"done: the added motion ran for {limit}" if self.moving else f"{limit} reached"
            )
            return
        self.limited = self.arm.apply(s.screw, s.T_ee_frame, dt).limited
        self.reference_mm *= float(np.exp(-self.rate() * dt))

    @abc.abstractmethod
    def tool_world(self) -> np.ndarray:
        """Where the tool point(s) truly are [m], world frame."""

    def column(self, name: str) -> np.ndarray:
        return np.array([r[name] for r in self.rows], dtype=float)

    def metrics(self, **columns: str) -> dict:
        """How the run went: its stop, samples, time and, from the last row, ``columns``
        (``{metric name: column}``)."""
        out = {"stop_reason": self.stop_reason or "running", "samples": len(self.rows)}
        if self.rows:
            out["time_s"] = self.rows[-1]["t"]
            out.update({name: self.rows[-1][column] for name, column in columns.items()})
        return out


def base_frame_on_hand(arm: ArmWithBelief) -> np.ndarray:
    """The base frame seen from the hand through the believed kinematics, ``ê x_0``: a base
    screw held in it is a constant screw about the base origin."""
    return geo.inverse(arm.T_world_ee_believed())


def check_in_view(camera: Camera, P_cam: np.ndarray, names: tuple[str, ...], which: str):
    """Raise :class:`ServoFault` if one of the points (N,3, camera frame) is out of view."""
    proj = camera.project(P_cam)
    for i, name in enumerate(names):
        if proj.behind[i] or proj.outside[i]:
            raise ServoFault(f"{name} is out of the {which} camera's view")
    return proj


def station_loop(params, run: Station, draw, metrics) -> SceneLoop:
    """The :class:`SceneLoop` of a :class:`Station` run (both lessons of IV-A)."""
    loop = SceneLoop(params, draw, advance_station, PERIOD_S, 10_000_000, 10_000_000, metrics)
    loop.state["run"] = run
    return loop


def configure_station(loop: SceneLoop, params) -> None:
    """Apply the live parameters (a :class:`Station` loop)."""
    loop.params = dict(params)
    loop.state["run"].configure(params)


def advance_station(loop: SceneLoop, dt: float) -> None:
    """One camera sample of the run; its row joins the loop's record (the run's CSV)."""
    run: Station = loop.state["run"]
    run.step(loop.t, dt)
    if run.rows and (not loop.rows or loop.rows[-1]["t"] != run.rows[-1]["t"]):
        loop.rows.append(dict(run.rows[-1]))
    if run.stop_reason:
        loop.stop(run.stop_reason)
