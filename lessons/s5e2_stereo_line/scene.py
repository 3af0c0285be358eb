"""Lesson 5e-stereo-line's scene: the level verging rig at the robot's side, the T-shaped tool
in the Panda's hand, the lines L and M through their stationing points, and the tasks.

The tool: a rod with tip P1 and back P2, and a crossbar point P3. L is tilted out of the plane
through both optical centres and the pivot by ``line_tilt_deg``; at 0 it lies in that plane,
the singular configuration of V-F.
"""

from __future__ import annotations

import numpy as np

from app.control import stereo as sv
from app.core import geometry as geo
from app.course.lesson import Choice
from app.course.runs.stereo import believed_rig
from app.robot.devices import PandaArm
from app.world.stereo_rig import StereoRig

ID = "5e-stereo-line"
PERIOD_S = 0.04  # [s] a 25 Hz camera
RIG_CENTRE = (0.55, -1.0, 1.0)  # [m] the rig stands at the robot's side, a little high ...
RIG_LOOKS_AT = (0.55, 0.0, 0.68)  # ... looking at the work; its baseline is along the base x
BASELINE_M = 0.4
PIVOT = np.array([0.60, 0.05, 0.66])  # [m] on the line L: the tip's place in the rigid task
ROD_M = 0.10  # [m] the rod sticks out this far beyond the fingertips
CROSSBAR_M = 0.06  # [m] P3 sits this far from the rod's middle, along the hand's x
S_ALONG_L = (0.22, 0.06)  # [m] S1, S2 ahead of the pivot along L
S_ALONG_M = (0.04, 0.16)  # [m] S3, S4 beyond P3's goal along M
TOLERANCE_PX = 1e-3  # converged when every image point is this close to its image line
RANK_TOL = 1e-9  # exact geometry (checks): singular values below this times the largest are zero
RANK_TOL_SEEN = 1e-6  # the readout: measured pixels are converged to 1e-3 px, not exact
SINGULAR_DEG = 0.5  # [deg] planes closer than this: the readout calls it singular
TRAIL = 300  # samples of P1's trail


class Task(Choice):
    """The point-to-line tasks stacked in (58)."""

    TWO_DOF = "2-DOF"  # P1 to L
    FOUR_DOF = "4-DOF"  # P1 and P2 to L
    SIX_DOF = "6-DOF"  # and P3 to M


TASKS = {
    Task.TWO_DOF: (sv.LineTask(0, (0, 1)),),
    Task.FOUR_DOF: (sv.LineTask(0, (0, 1)), sv.LineTask(1, (0, 1))),
    Task.SIX_DOF: (sv.LineTask(0, (0, 1)), sv.LineTask(1, (0, 1)), sv.LineTask(2, (2, 3))),
}


def make_rig(params=None) -> StereoRig:
    """The level verging rig; with ``params``, as believed with their calibration errors
    (both cameras, :func:`app.course.runs.stereo.believed_rig`)."""
    rig = StereoRig.verging(RIG_CENTRE, RIG_LOOKS_AT, BASELINE_M)
    return rig if params is None else believed_rig(rig, params)


def tool_points_ee(arm: PandaArm) -> np.ndarray:
    """P1 (tip), P2 (back: the fingertip point), P3 (crossbar), (3,3) in the hand frame [m]."""
    tcp = arm.point_in_hand("panda_hand_tcp")
    tip = tcp + [0.0, 0.0, ROD_M]
    return np.array([tip, tcp, (tip + tcp) / 2.0 + [CROSSBAR_M, 0.0, 0.0]])


def line_direction(rig: StereoRig, tilt_deg: float) -> np.ndarray:
    """L's direction: the baseline's, turned by ``tilt_deg`` out of the plane through both
    optical centres and the pivot (toward its downward normal). At 0 the line lies in that
    plane: the singular configuration."""
    C1, C2 = rig[0].centre_world, rig[1].centre_world
    b = (C2 - C1) / np.linalg.norm(C2 - C1)
    p = PIVOT - C1
    p -= (p @ b) * b
    n = np.cross(b, p / np.linalg.norm(p))  # the plane's normal, up and toward the robot
    a = np.radians(tilt_deg)
    return np.cos(a) * b - np.sin(a) * n


def goal_pose(d: np.ndarray, P_ee: np.ndarray) -> np.ndarray:
    """T_world_ee of the rigid goal: the rod along d with its tip at the pivot, the hand's x
    as near the base's z (up) as it can be."""
    z = d / np.linalg.norm(d)
    x = np.array([0.0, 0.0, 1.0]) - z[2] * z
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(z, x), z])
    return geo.make_pose(R, PIVOT - R @ P_ee[0])


def stationing_points(rig: StereoRig, tilt_deg: float, P_ee: np.ndarray) -> np.ndarray:
    """S1, S2 on L ahead of the pivot; S3, S4 on M, the line through P3's rigid goal
    perpendicular to L (radial: it fixes the slide along L and the turn about it), (4,3)."""
    d = line_direction(rig, tilt_deg)
    P3_goal = geo.transform_points(goal_pose(d, P_ee), P_ee)[2]
    radial = P3_goal - PIVOT - ((P3_goal - PIVOT) @ d) * d
    radial /= np.linalg.norm(radial)
    return np.array(
        [PIVOT + S_ALONG_L[0] * d, PIVOT + S_ALONG_L[1] * d]
        + [P3_goal + s * radial for s in S_ALONG_M]
    )
