"""A known target for pose estimation, its motion, and the two cameras that watch it
(tutorial IV-C; lesson 4c).

The **plate** (its frame: z = 0 on its face, z < 0 toward the cameras) carries a dark
circular opening of known diameter at its centre (IV-C-1a), four coplanar dots (IV-C-1b, 4
points) and four posts of different heights, whose tops with the dots make 8 points not on
one plane (6+ points). At rest it faces the rig ``distance_m`` away.

Its **motion** (:class:`PlatePath`): ``path``, a smooth sway (it accelerates); ``drift``,
constant velocity and turn rate (what a constant-velocity filter assumes), reversing every
8 s; ``still``. The rotation is ``R = R0 exp(theta u)``, the turn ``theta u`` in the plate's
own frame.

The **rig** (:func:`plate_rig`): two cameras on a bar at :data:`RIG_CENTRE`, ``baseline_m``
apart, aimed at the plate's rest position; what they are believed to be carries the
calibration errors (:class:`~app.world.stereo_rig.RigCamera`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.core.choice import Choice
from app.world.scene import square_target
from app.world.stereo_rig import StereoRig

__all__ = [
    "CIRCLE_RADIUS_M",
    "CORNERS",
    "INTRINSICS",
    "PLATE_SIDE_M",
    "POINTS",
    "POINT_NAMES",
    "POSTS",
    "POST_BASES",
    "RIG_CENTRE",
    "WIREFRAME",
    "PlateMotion",
    "PlatePath",
    "plate_rig",
]

# --- the plate: an opening, four coplanar dots and four posts ---------------------------------
PLATE_SIDE_M = 0.30
CIRCLE_RADIUS_M = 0.05  # the opening of known diameter (0.1 m), at the plate's centre
CORNERS = square_target(0.2)  # (4,3) on the plate, z = 0
POSTS = np.array([[0.1, 0.0, -0.04], [0.0, 0.1, -0.07], [-0.1, 0.0, -0.10], [0.0, -0.1, -0.13]])
POINTS = np.vstack([CORNERS, POSTS])  # (8,3): z < 0 is toward the cameras
POINT_NAMES = ("dot 1", "dot 2", "dot 3", "dot 4", "post 1", "post 2", "post 3", "post 4")
POST_BASES = POSTS * [1.0, 1.0, 0.0]
# A path along the plate's square and up and down each post (one polyline).
WIREFRAME = np.array([
    CORNERS[0], CORNERS[1], POST_BASES[0], POSTS[0], POST_BASES[0], CORNERS[2], POST_BASES[1],
    POSTS[1], POST_BASES[1], CORNERS[3], POST_BASES[2], POSTS[2], POST_BASES[2], CORNERS[0],
    POST_BASES[3], POSTS[3], POST_BASES[3], CORNERS[1],
])  # fmt: skip

# --- the cameras --------------------------------------------------------------------------------
RIG_CENTRE = (0.0, 0.0, 0.5)  # [m] the middle of the bar carrying the two cameras
INTRINSICS = (Intrinsics(), Intrinsics(focal_m=0.006, principal_point_px=(328.0, 236.0)))
# The plate at rest faces the rig: its z along world +x, its x along world -y, y down.
R_WORLD_TARGET = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


class PlateMotion(Choice):
    """How the plate moves (see the module)."""

    PATH = "path"  # a sway of periods 5-11 s
    DRIFT = "drift"  # constant velocity and turn rate, back and forth every 8 s
    STILL = "still"


def _triangle(s: np.ndarray, leg: float = 8.0) -> np.ndarray:
    """Back and forth between -leg and leg at unit speed: s while 0 <= s <= leg [s]."""
    phase = np.mod(s + leg, 4.0 * leg) - leg  # in [-leg, 3 leg)
    return np.where(phase <= leg, phase, 2.0 * leg - phase)


@dataclass(frozen=True)
class PlatePath:
    """Where the plate is at any time: its motion, how fast it goes along it, how far."""

    motion: PlateMotion
    speed: float  # [x] the time scale of the motion
    distance_m: float  # [m] of the rest position from the rig (the sway scales with it)

    def offsets(self, t) -> tuple[np.ndarray, np.ndarray]:
        """The plate's offset from its rest position (N,3) [m] (world) and its rotation
        vector ``theta u`` (N,3) [rad] in its own frame, at the times ``t`` (N,) [s]."""
        s = self.speed * np.atleast_1d(np.asarray(t, dtype=float))
        if self.motion == PlateMotion.STILL:
            s = np.zeros_like(s)
        a = 0.1 * self.distance_m  # [m] the sway scales with the distance
        if self.motion == PlateMotion.DRIFT:
            d = _triangle(s) / 8.0  # -1 .. 1 over a leg
            offset = np.column_stack([0.3 * a * d, a * d, 0.5 * a * d])
            turn = np.radians(np.column_stack([20.0 * d, -20.0 * d, 25.0 * d]))
            return offset, turn
        w = 2.0 * np.pi
        offset = np.column_stack(
            [
                0.6 * a * np.sin(w * s / 9.0),
                a * np.sin(w * s / 7.0),
                0.7 * a * np.sin(w * s / 5 + 0.5),
            ]
        )
        turn = np.radians(
            np.column_stack(
                [
                    25.0 * np.sin(w * s / 8.0),
                    25.0 * np.sin(w * s / 6.0 + 1.0),
                    30.0 * np.sin(w * s / 11.0),
                ]
            )
        )
        return offset, turn

    def rest_position(self) -> np.ndarray:
        """The plate's origin at rest [m] (world), level with the rig."""
        return np.array([self.distance_m, 0.0, RIG_CENTRE[2]])

    def T_world_target(self, t: float) -> np.ndarray:
        """The true pose of the plate at time ``t`` [s]."""
        offset, turn = self.offsets([t])
        R = R_WORLD_TARGET @ geo.angle_axis_to_rotation(turn[0])
        return geo.make_pose(R, self.rest_position() + offset[0])

    def positions_in(self, T_cam_world: np.ndarray, t) -> np.ndarray:
        """The plate's origin (N,3) [m] at the times ``t`` (N,), in a camera's frame."""
        offset, _ = self.offsets(t)
        return geo.transform_points(T_cam_world, self.rest_position() + offset)


def plate_rig(
    path: PlatePath,
    baseline_m: float,
    focal_error: float = 0.0,  # [fraction] of camera 1's believed focal length
    rotation_error_deg: float = 0.0,  # of camera 2's believed orientation
) -> StereoRig:
    """The two cameras aimed at the plate's rest position, with the believed calibrations."""
    rig = StereoRig.verging(RIG_CENTRE, path.rest_position(), baseline_m, INTRINSICS)
    rig = rig.replace_camera(0, rig[0].with_errors(focal_error=focal_error))
    camera2 = rig[1].with_errors(rotation_error_deg=rotation_error_deg)
    return rig.replace_camera(1, camera2)
