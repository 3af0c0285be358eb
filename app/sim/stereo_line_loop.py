"""Two fixed cameras servo tool points to lines (tutorial V-E-2, eqs 57-59): what the cameras
see, and the loop's step.

An arm holds a rigid tool with points ``P_ee`` (in the hand frame); stationing points ``S``
fixed in the world define the lines (a :class:`~app.control.stereo.LineTask` puts tool point
``point`` on the line through ``S[line[0]]`` and ``S[line[1]]``). Each sample the rig measures
all of them (pixels plus seeded noise, through the believed calibration), the triple
products (57) stacked as (58) with their Jacobian (59) give the law ``u = -K J^+ e``, a screw
about the triangulated tip (the first tool point) in base axes, and the arm resolves it over
the period. The errors vanish exactly when the points are on their lines, whatever the
cameras' calibration.

Image-plane coordinates (u, v) are metres (focal ``lambda``); pixels only in the images.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from app.control import stereo as sv
from app.control.pbvs_point import distance_to_line
from app.control.stereo import LineTask
from app.core import geometry as geo
from app.estimation.stereo import triangulate_rig
from app.robot.devices import PandaArm
from app.world.stereo_rig import StereoRig

__all__ = ["Sight", "StereoLineServo", "to_line_m"]


class Sight:
    """What the cameras see at one sample, through the believed calibration."""

    def __init__(self, rig: StereoRig, P_tool, S, noise_px: float, rng: np.random.Generator):
        self.px_tool = rig.measure(P_tool, noise_px, rng)  # per camera (3,2) [px]
        self.px_station = rig.measure(S, noise_px, rng)  # per camera (4,2) [px]
        self.seen = all(np.all(np.isfinite(p)) for p in (*self.px_tool, *self.px_station))
        self.uv_tool = [c.believed_uv(p) for c, p in zip(rig.cameras, self.px_tool, strict=True)]
        self.uv_station = [
            c.believed_uv(p) for c, p in zip(rig.cameras, self.px_station, strict=True)
        ]
        self.focals = [c.intrinsics_believed.focal_m for c in rig.cameras]
        self.rig = rig

    def distances_px(self, tasks: Sequence[LineTask]) -> np.ndarray:
        """Each task's image distance in each camera [px, believed pixel size]: point to line."""
        out = []
        for task in tasks:
            for cam, tool, st in zip(self.rig.cameras, self.uv_tool, self.uv_station, strict=True):
                d = sv.image_line_distance(st[task.line[0]], st[task.line[1]], tool[task.point])
                out.append(d / cam.intrinsics_believed.pixel_size_m[0])
        return np.array(out)

    def jacobian(self, tasks: Sequence[LineTask]) -> tuple[np.ndarray, np.ndarray]:
        """(J, e): (59) and (58) for the tool screw about the triangulated tip, base axes."""
        P_est = triangulate_rig(self.rig, self.px_tool).points_a
        T_world_F = geo.make_pose(None, P_est[0])
        T_cams_F, depths = [], []
        for cam in self.rig.cameras:
            T_cam_world = cam.T_cam_world_believed
            T_cams_F.append(T_cam_world @ T_world_F)
            depths.append(geo.transform_points(T_cam_world, P_est)[:, 2])
        J = sv.line_jacobian(self.uv_tool, self.uv_station, depths, self.focals, T_cams_F, tasks)
        e = sv.line_errors(self.uv_tool, self.uv_station, self.focals, tasks)
        return J, e


def to_line_m(S: np.ndarray, P: np.ndarray, i: int) -> float:
    """Tool point i's 3D distance [m] from its line: L (S1 S2) for P1 and P2, M (S3 S4) for P3."""
    A, B = (S[0], S[1]) if i < 2 else (S[2], S[3])
    return distance_to_line(P[i], A, B)


class StereoLineServo:
    """The state of one point-to-line stereo servo run and its step.

    ``rig`` (what is believed of it may change between samples), the ``arm`` and the tool's
    points ``P_ee`` (3,3) [m] in its hand, the stationing points ``S`` (4,3) [m]; ``rng`` draws
    the pixel noise. The run has converged when every image point of the task is within
    ``tolerance_px`` of its image line; ``trail`` and ``trail_px`` keep the last
    ``trail_samples`` positions of P1 (world [m], and each camera's pixels); ``limited`` the
    last report of a joint or velocity limit (None if none was met).
    """

    def __init__(
        self,
        rig: StereoRig,
        arm: PandaArm,
        P_ee: np.ndarray,
        S: np.ndarray,
        rng: np.random.Generator,
        tolerance_px: float,
        trail_samples: int,
    ):
        self.rig, self.arm, self.P_ee, self.S, self.rng = rig, arm, P_ee, S, rng
        self.tolerance_px = tolerance_px
        self.trail_samples = trail_samples
        self.trail: list[np.ndarray] = []
        self.trail_px: list[list[np.ndarray]] = [[] for _ in rig.cameras]
        self.limited = None

    def tool_world(self) -> np.ndarray:
        """The tool's points (3,3) [m] in the world, now."""
        return geo.transform_points(self.arm.T_world_ee(), self.P_ee)

    def step(
        self, dt: float, tasks: Sequence[LineTask], gain: float, noise_px: float
    ) -> tuple[dict | None, str | None]:
        """One sample of ``dt`` [s]: sense (with ``noise_px`` [px] of noise), the law
        ``u = -K J^+ e`` with ``gain`` K [1/s] on ``tasks``, the arm moved.

        Returns the sample's record (``rows`` of (58) it served, the worst image distance
        ``image_px`` after the move, ``sigma_ratio`` of J, each tool point's 3D distance to its
        line ``P{i}_to_line_mm``; None when no sample was taken) and why the run stops (None
        while it goes on).
        """
        P = self.tool_world()
        sight = Sight(self.rig, P, self.S, noise_px, self.rng)
        if not sight.seen:
            return None, "a point left a camera's image"
        J, e = sight.jacobian(tasks)
        u = -gain * np.linalg.pinv(J) @ e  # screw about the tip, base axes [m/s, rad/s]
        T_ee_F = geo.inverse(self.arm.T_world_ee()) @ geo.make_pose(None, P[0])
        report = self.arm.apply(u, T_ee_F, dt)
        P = self.tool_world()
        after = Sight(self.rig, P, self.S, 0.0, self.rng)
        dist_px = after.distances_px(tasks) if after.seen else np.full(2 * len(tasks), np.nan)
        s = np.linalg.svd(J, compute_uv=False)
        row = dict(
            rows=2 * len(tasks),  # of (58): which task this sample served
            image_px=float(np.max(dist_px)),
            sigma_ratio=float(s[-1] / s[0]),
            **{f"P{i + 1}_to_line_mm": 1e3 * to_line_m(self.S, P, i) for i in range(3)},
        )
        n = self.trail_samples
        self.trail = (self.trail + [P[0]])[-n:]
        for i, cam in enumerate(self.rig.cameras):
            self.trail_px[i] = (self.trail_px[i] + [cam.measure(P[:1])[0]])[-n:]
        if report.limited:
            self.limited = report
        if not after.seen:
            return row, "a point left a camera's image"
        if row["image_px"] < self.tolerance_px:
            return row, "converged"
        return row, None
