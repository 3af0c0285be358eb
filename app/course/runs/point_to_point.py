"""Lesson 4a-point-to-point's run: a tool point P to a stationing point S (tutorial IV-A,
eqs 20-28).

The Panda's fingertip P (the TCP) is driven to S. A fixed camera (eqs 21, 24) or a camera on
the hand (eqs 23, 25) measures points exactly in its own frame (the reconstruction of IV-C
is not the topic); what the controller gets wrong is what it *believes*: the camera's pose
(in the world, or on the hand) and the robot's kinematics. The command is a translation of
P (3-DOF, the hand keeps its orientation) or the minimum-norm screw ``A(P)^+ u3`` (eqs 27,
28). The run is a :class:`~app.course.runs.station.Station`.
"""

from __future__ import annotations

import numpy as np

from app.control import pbvs_point as pp
from app.control.endpoint import Endpoint
from app.core import geometry as geo
from app.core.camera import Camera
from app.core.choice import Choice
from app.course.runs.station import (
    INTRINSICS,
    Sample,
    Station,
    base_frame_on_hand,
    check_in_view,
    fixed_camera,
    station_loop,
    tool_point_ee,
)
from app.course.scene_loop import SceneLoop
from app.robot.devices import T_EE_CAM_DEFAULT

__all__ = [
    "CameraMount",
    "PointToPoint",
    "Screw",
    "metrics",
    "point_to_point_loop",
    "predicted_end_mm",
]


class CameraMount(Choice):
    """Where the camera is: standing in the workspace, or on the hand."""

    FIXED = "fixed"  # eqs 21, 24
    EYE_IN_HAND = "eye-in-hand"  # eqs 23, 25: it also sees the fingertip


class Screw(Choice):
    """What the command moves: P alone, or the whole hand by the minimum-norm screw."""

    THREE_DOF = "3-DOF"  # P translates, the hand keeps its orientation
    FULL = "full screw"  # u = A(P)^+ u3 (eqs 27, 28)


S_WORLD = np.array([0.55, 0.04, 0.755])  # [m] 13 cm ahead of the fingertip's start, a bit aside
FIXED_EYE = (0.75, -0.55, 1.0)  # [m] the fixed camera, about 0.7 m from the work ...
FIXED_LOOKS_AT = (0.49, 0.02, 0.77)  # ... looking between the fingertip and S
# The hand camera of app/robot/devices.py tilted 25 deg toward the fingers: it sees the fingertip
# (at about (320, 392) px) and the space ahead of it.
T_EE_CAM_4A = T_EE_CAM_DEFAULT @ geo.make_pose(geo.rotation_xyz(np.radians(-25.0), 0.0, 0.0))


class PointToPoint(Station):
    """The tool point P to the stationing point S, eqs (20)-(28)."""

    def __init__(self, params):
        fixed = fixed_camera(FIXED_EYE, FIXED_LOOKS_AT)
        super().__init__(params, T_EE_CAM_4A, fixed)
        self.camera = Camera(INTRINSICS)
        self.S = S_WORLD.copy()
        self.P_ee = tool_point_ee(self.arm.true)
        self.kind = (
            CameraMount(params["camera"]),
            Endpoint(params["endpoint"]),
            Screw(params["screw"]),
        )

    def tool_world(self) -> np.ndarray:
        return geo.transform_points(self.arm.T_world_ee(), self.P_ee[None])[0]

    def tool_believed(self) -> np.ndarray:
        """``x_e_hat(^eP)`` [m]: the tool point through the believed kinematics."""
        return geo.transform_points(self.arm.T_world_ee_believed(), self.P_ee[None])[0]

    def T_world_cam(self) -> np.ndarray:
        """The true pose of the camera in use."""
        if self.kind[0] == CameraMount.FIXED:
            return self.fixed.T_world_cam
        return self.arm.T_world_cam()

    def measured(self) -> tuple[np.ndarray, np.ndarray]:
        """``^cS``, ``^cP`` [m]: what the camera in use measures (exactly)."""
        T_cam_world = geo.inverse(self.T_world_cam())
        S_cam, P_cam = geo.transform_points(T_cam_world, np.array([self.S, self.tool_world()]))
        return S_cam, P_cam

    def sense(self) -> Sample:
        camera, endpoint, screw = self.kind
        S_cam, P_cam = self.measured()
        watched = ("the stationing point S", "the tool point P")
        watched = watched[: 2 if endpoint == Endpoint.ECL else 1]
        check_in_view(
            self.camera,
            np.array([S_cam, P_cam])[: len(watched)],
            watched,
            "fixed" if camera == CameraMount.FIXED else "hand",
        )
        # E is what the law multiplies by -k: each law at unit gain, negated.
        if camera == CameraMount.FIXED:
            if endpoint == Endpoint.EOL:  # (21), P through the believed kinematics
                E = -pp.u3_fixed_eol(
                    1.0, self.arm.T_world_ee_believed(), self.T_world_cam_hat, S_cam, self.P_ee
                )
                P_hat = self.tool_believed()
            else:  # (24), P seen by the camera
                E = -pp.u3_fixed_ecl(1.0, self.T_world_cam_hat, P_cam, S_cam)
                P_hat = geo.transform_points(self.T_world_cam_hat, P_cam[None])[0]
            frame = base_frame_on_hand(self.arm)  # u3 and u are in base coordinates
        else:
            if endpoint == Endpoint.EOL:  # (23): no x_e_hat at all
                E = -pp.u3_hand_eol(1.0, self.T_ee_cam_hat, S_cam, self.P_ee)
                P_hat = self.P_ee
            else:  # (25): the hand camera sees the fingertip
                E = -pp.u3_hand_ecl(1.0, self.T_ee_cam_hat, P_cam, S_cam)
                P_hat = geo.transform_points(self.T_ee_cam_hat, P_cam[None])[0]
            frame = np.eye(4)  # ^e u3 and ^e u are in end-effector coordinates
        u3 = -self.params["gain"] * E
        if screw == Screw.THREE_DOF:
            u = np.concatenate([u3, np.zeros(3)])
        else:
            u = pp.full_screw(P_hat, u3)
        true_mm = 1e3 * float(np.linalg.norm(self.tool_world() - self.S))
        return Sample(
            1e3 * float(np.linalg.norm(E)),
            true_mm,
            u,
            frame,
            float(np.linalg.norm(u3)),
            {"omega_deg_s": float(np.degrees(np.linalg.norm(u[3:])))},
        )

    # --- where EOL must end ----------------------------------------------------------
    def S_believed(self) -> np.ndarray:
        """Fixed camera: ``x_c_hat(^cS)`` [m], where the controller believes S is."""
        S_cam = geo.transform_points(geo.inverse(self.fixed.T_world_cam), self.S[None])
        return geo.transform_points(self.T_world_cam_hat, S_cam)[0]

    def hand_eol_end_mm(self) -> float:
        """Eye-in-hand EOL, eq (23) at ``E = 0``: S is seen at ``^cS = ^c x_e_hat(^eP)``, truly
        at ``^e x_c(^cS)`` on the hand; the distance [mm] from P, whatever the kinematics."""
        S_cam = geo.transform_points(geo.inverse(self.T_ee_cam_hat), self.P_ee[None])
        return 1e3 * float(
            np.linalg.norm(geo.transform_points(self.arm.T_ee_cam, S_cam)[0] - self.P_ee)
        )

    def kinematic_offset_mm(self) -> float:
        """``||x_e_hat(^eP) - x_e(^eP)||`` [mm] now: the believed model's error at the tool."""
        return 1e3 * float(np.linalg.norm(self.tool_believed() - self.tool_world()))


def point_to_point_loop(params, draw) -> SceneLoop:
    """The run as a loop drawn by ``draw(loop) -> View``."""
    return station_loop(params, PointToPoint(params), draw, metrics)


def metrics(loop: SceneLoop) -> dict:
    """The run's stop, time, final errors [mm], the hand's turn, and the predicted end."""
    run: PointToPoint = loop.state["run"]
    out = run.metrics(
        final_error_mm="error_mm", final_true_error_mm="true_mm", rotation_deg="rotation_deg"
    )
    out["predicted_end_mm"] = predicted_end_mm(run)
    return out


def predicted_end_mm(run: PointToPoint) -> float:
    """Where the run must end [mm from S], from the calibration alone: fixed EOL
    ``||x_c_hat(^cS) - S||`` (plus what the kinematics add), eye-in-hand EOL the hand-eye
    offset of eq (23), ECL zero."""
    camera, endpoint, _ = run.kind
    if endpoint == Endpoint.ECL:
        return 0.0
    if camera == CameraMount.FIXED:
        return 1e3 * float(np.linalg.norm(run.S_believed() - run.S))
    return run.hand_eol_end_mm()
