"""Lesson 4a-point-to-line's run: tool points to the line through S1 and S2 (tutorial IV-A,
eqs 29-31).

The Panda holds a rod between its fingers: its tip P1 (10 cm beyond the fingertips) and its
back P2 (the fingertip point) are the tool points. A fixed camera measures S1, S2 (and, ECL,
the rod's points) exactly in its frame. One point: ``u = -k A(P)^+ E_pl`` (29). Two points:
the rotation (30) turns the rod parallel to the line while the translation (31) takes P1 to
it. What the task leaves free (sliding along the line, turning about it) can be added to the
command, and a push across the line shows a constrained direction. The run is a
:class:`~app.course.runs.station.Station`, as in lesson 4a-point-to-point.
"""

from __future__ import annotations

import numpy as np

from app.control import pbvs_point as pp
from app.control.endpoint import Endpoint
from app.core import geometry as geo
from app.core.camera import Camera
from app.core.choice import Choice
from app.core.fault import ServoFault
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
    "LINE_DIRECTION",
    "PointToLine",
    "Points",
    "metrics",
    "point_to_line_loop",
    "rank_and_singular_values",
]


class Points(Choice):
    """How many of the rod's points go to the line."""

    ONE = "one", "one point (29)"  # the rod's tip
    TWO = "two", "two points (30)-(31)"  # the whole rod


ROD_M = 0.10  # [m] the rod sticks out this far beyond the fingertips
# The line: direction D (28 deg from the rod at the start), S2 just ahead of where the rod's
# tip meets it, S1 = S2 - L D further out; L = |S2 - S1| = 0.4 m enters E_pl squared.
LINE_DIRECTION = np.array([-1.0, -0.45, 0.3]) / np.linalg.norm([-1.0, -0.45, 0.3])
LINE_LENGTH_M = 0.4
S2_WORLD = np.array([0.55, 0.07, 0.72]) - 0.04 * LINE_DIRECTION
S1_WORLD = S2_WORLD - LINE_LENGTH_M * LINE_DIRECTION
FIXED_EYE = (0.95, -0.85, 1.15)  # [m] the fixed camera ...
FIXED_LOOKS_AT = (0.65, 0.1, 0.7)  # ... watching the line and the rod
RANK_TOL = 1e-9  # singular values below this times the largest count as zero


class PointToLine(Station):
    """The rod's point(s) to the line S1-S2, eqs (29)-(31), plus the added motions."""

    def __init__(self, params):
        super().__init__(params, T_EE_CAM_DEFAULT, fixed_camera(FIXED_EYE, FIXED_LOOKS_AT))
        self.camera = Camera(INTRINSICS)
        back = tool_point_ee(self.arm.true)  # the fingertip point, on the hand's z axis
        self.P_ee = np.array([back + [0.0, 0.0, ROD_M], back])  # P1 (tip), P2 (back)
        self.S = np.array([S1_WORLD, S2_WORLD])
        self.two = params["points"] == Points.TWO
        self.endpoint = Endpoint(params["endpoint"])
        self.settled_at: tuple[np.ndarray, np.ndarray] | None = None  # (P1, R) on reaching it

    def rate(self) -> float:
        """``k |S2 - S1|^2`` [1/s]: (29) carries the length of S2 - S1 squared."""
        return self.params["gain"] * LINE_LENGTH_M**2

    @property
    def moving(self) -> bool:
        """Whether a motion is added to the law's (then the run does not stop on the line)."""
        p = self.params
        return any(p[n] != 0 for n in ("slide_mm_s", "spin_deg_s", "push_mm_s"))

    def tool_world(self) -> np.ndarray:
        return self.tools_world()[0]

    def tools_world(self) -> np.ndarray:
        """P1, P2 (2,3) [m], true."""
        return geo.transform_points(self.arm.T_world_ee(), self.P_ee)

    def believed(self) -> tuple[np.ndarray, np.ndarray]:
        """What the controller uses: ``(P_hat (2,3), S_hat (2,3))`` in base coordinates [m].

        S through the believed camera pose; P through the believed kinematics (EOL) or seen
        by the camera (ECL). Raises :class:`ServoFault` if the camera loses a point it needs.
        """
        T_cam_world = geo.inverse(self.fixed.T_world_cam)
        S_cam = geo.transform_points(T_cam_world, self.S)
        P_cam = geo.transform_points(T_cam_world, self.tools_world())
        names = ["S1", "S2"]
        seen = [*S_cam]
        if self.endpoint == Endpoint.ECL:
            names += ["the rod's tip P1", "the rod's back P2"][: 2 if self.two else 1]
            seen += [*P_cam[: 2 if self.two else 1]]
        check_in_view(self.camera, np.array(seen), tuple(names), "fixed")
        S_hat = geo.transform_points(self.T_world_cam_hat, S_cam)
        if self.endpoint == Endpoint.EOL:
            P_hat = geo.transform_points(self.arm.T_world_ee_believed(), self.P_ee)
        else:
            P_hat = geo.transform_points(self.T_world_cam_hat, P_cam)
        return P_hat, S_hat

    def free_screws(self, P_hat, S_hat) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Unit base screws: slide along the line, spin about it, push across it."""
        slide, spin = pp.free_screws_line(P_hat[0], *S_hat, P_hat[1] if self.two else None)
        d = slide[:3]
        across = np.cross(d, [0.0, 0.0, 1.0])  # horizontal, perpendicular to the line
        push = np.concatenate([across / np.linalg.norm(across), np.zeros(3)])
        return slide, spin, push

    def added(self, P_hat, S_hat) -> np.ndarray:
        """The motion added to the law's screw: the sliders times the unit screws."""
        slide, spin, push = self.free_screws(P_hat, S_hat)
        p = self.params
        return (
            1e-3 * p["slide_mm_s"] * slide
            + np.radians(p["spin_deg_s"]) * spin
            + 1e-3 * p["push_mm_s"] * push
        )

    def law(self, P_hat, S_hat) -> np.ndarray:
        """The regulator's base screw: after (29) with one point, (30)-(31) with two."""
        p = self.params
        if self.two:
            return pp.u_ppl(p["rotation_gain"], p["gain"], P_hat[0], P_hat[1], *S_hat)
        return pp.u_pl(p["gain"], P_hat[0], *S_hat)

    def distances_mm(self, P, S) -> np.ndarray:
        n = 2 if self.two else 1
        return np.array([1e3 * pp.distance_to_line(P[i], *S) for i in range(n)])

    def angle_deg(self, P, S) -> float:
        """The angle between P2 - P1 and S2 - S1 [deg]."""
        a, b = P[1] - P[0], S[1] - S[0]
        return float(np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b)), a @ b)))

    def sense(self) -> Sample:
        P_hat, S_hat = self.believed()
        u = self.law(P_hat, S_hat) + self.added(P_hat, S_hat)
        seen = self.distances_mm(P_hat, S_hat)
        P = self.tools_world()
        true = self.distances_mm(P, self.S)
        velocity = u[:3] + np.cross(u[3:], P_hat[0])  # (12): of P1, as the controller sees it
        extra = {
            "d1_mm": seen[0],
            "angle_deg": self.angle_deg(P, self.S),
            "d_true_mm": float(true.max()),
        }
        if self.two:
            extra["d2_mm"] = seen[1]
        return Sample(
            float(seen.max()),
            float(true.max()),
            u,
            base_frame_on_hand(self.arm),
            float(np.linalg.norm(velocity)),
            extra,
            decaying_mm=float(seen[0]),
        )

    def settled(self, sample: Sample) -> bool:
        on = sample.error_mm < self.params["tolerance_mm"]
        if on and self.settled_at is None:
            self.settled_at = (self.tool_world().copy(), self.arm.T_world_ee()[:3, :3].copy())
        return on and not self.moving

    def free_travel(self) -> tuple[float, float]:
        """Since the run first reached the line: P1's travel along it [mm], the hand's turn
        about it [deg] (true)."""
        if self.settled_at is None:
            return 0.0, 0.0
        P1, R = self.settled_at
        d = LINE_DIRECTION
        travel = 1e3 * float((self.tool_world() - P1) @ d)
        turn = geo.rotation_to_angle_axis(self.arm.T_world_ee()[:3, :3] @ R.T) @ d
        return travel, float(np.degrees(turn))

    def error_jacobian(self, P_hat, S_hat) -> np.ndarray:
        """``dE/du`` at the controller's points: 3x6 (29) or 6x6 (E_ppl)."""
        if self.two:
            return pp.E_ppl_rate(P_hat[0], P_hat[1], *S_hat)
        return pp.E_pl_rate(P_hat[0], *S_hat)


def rank_and_singular_values(J: np.ndarray) -> tuple[int, np.ndarray]:
    """The rank of ``J`` (singular values above :data:`RANK_TOL` times the largest) and its
    singular values."""
    s = np.linalg.svd(J, compute_uv=False)
    return int(np.sum(s > RANK_TOL * s[0])), s


def point_to_line_loop(params, draw) -> SceneLoop:
    """The run as a loop drawn by ``draw(loop) -> View``."""
    return station_loop(params, PointToLine(params), draw, metrics)


def metrics(loop: SceneLoop) -> dict:
    """The run's stop, time, final distances [mm] and angle, the free travel since it reached
    the line, and the rank of the error Jacobian there."""
    run: PointToLine = loop.state["run"]
    out = run.metrics(
        final_distance_mm="error_mm", final_true_distance_mm="true_mm", final_angle_deg="angle_deg"
    )
    travel, turn = run.free_travel()
    out.update(travel_along_mm=travel, turn_about_deg=turn)
    try:
        P_hat, S_hat = run.believed()
        out["error_jacobian_rank"] = rank_and_singular_values(run.error_jacobian(P_hat, S_hat))[0]
    except ServoFault:
        pass
    return out
