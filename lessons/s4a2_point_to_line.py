"""Lesson 4a-point-to-line: tool points to the line through S1 and S2 (tutorial IV-A, 29-31).

The Panda holds a rod between its fingers: its tip P1 (10 cm beyond the fingertips) and its
back P2 (the fingertip point) are the tool points. A fixed camera measures S1, S2 (and, ECL,
the rod's points) exactly in its frame. One point: ``u = -k A(P)^+ E_pl`` (29). Two points:
the rotation (30) turns the rod parallel to the line while the translation (31) takes P1 to
it. What the task leaves free (sliding along the line, turning about it) can be added to the
command with sliders, and a push across the line shows a constrained direction. The run is a
:class:`app.course.runs.station.Station`, as in lesson 4a-point-to-point.
"""

from __future__ import annotations

import contextlib

import numpy as np

from app.control import pbvs_point as pp
from app.control.ibvs import ServoFault
from app.core import geometry as geo
from app.core.camera import Camera
from app.course.lesson import Check, CheckResult, Equation, Lesson, Param, Step
from app.course.runs.station import (
    INTRINSICS,
    PERIOD_S,
    Sample,
    Station,
    base_frame_on_hand,
    calibration_params,
    check_in_view,
    configure_station,
    fixed_camera,
    station_loop,
    tool_point_ee,
)
from app.course.scene_loop import SceneLoop
from app.course.view import ArrowSet, CameraView, Frame, ImagePanel, Plot, PointSet, Polyline, View
from app.course.views.station import (
    BELIEVED,
    FIXED_FRUSTUM_M,
    GOAL,
    TOOL,
    TRAIL_SAMPLES,
    arm_lines,
    camera_image,
    positive,
)
from app.imaging.render import CURRENT, DESIRED, ERROR, TRAIL
from app.robot.devices import T_EE_CAM_DEFAULT
from app.world.configurations import arm_skeleton_world

ID = "4a-point-to-line"
POINTS = ("one point (29)", "two points (30)-(31)")
ENDPOINTS = ("EOL", "ECL")

ROD_M = 0.10  # [m] the rod sticks out this far beyond the fingertips
# The line: direction D (28 deg from the rod at the start), S2 just ahead of where the rod's
# tip meets it, S1 = S2 - L D further out; L = |S2 - S1| = 0.4 m enters E_pl squared.
LINE_DIRECTION = np.array([-1.0, -0.45, 0.3]) / np.linalg.norm([-1.0, -0.45, 0.3])
LINE_LENGTH_M = 0.4
S2_WORLD = np.array([0.55, 0.07, 0.72]) - 0.04 * LINE_DIRECTION
S1_WORLD = S2_WORLD - LINE_LENGTH_M * LINE_DIRECTION
FIXED_EYE = (0.95, -0.85, 1.15)  # [m] the fixed camera ...
FIXED_LOOKS_AT = (0.65, 0.1, 0.7)  # ... watching the line and the rod
FREE = (40, 170, 230)  # blue: the free motions (3D, RGB)
PUSH = (150, 70, 200)  # violet: a push across the line
RANK_TOL = 1e-9  # singular values below this times the largest count as zero


class PointToLine(Station):
    """The rod's point(s) to the line S1-S2, eqs (29)-(31), plus the added motions."""

    def __init__(self, params):
        super().__init__(params, T_EE_CAM_DEFAULT, fixed_camera(FIXED_EYE, FIXED_LOOKS_AT))
        self.camera = Camera(INTRINSICS)
        back = tool_point_ee(self.arm.true)  # the fingertip point, on the hand's z axis
        self.P_ee = np.array([back + [0.0, 0.0, ROD_M], back])  # P1 (tip), P2 (back)
        self.S = np.array([S1_WORLD, S2_WORLD])
        self.two = params["points"] == POINTS[1]
        self.endpoint = params["endpoint"]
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
        if self.endpoint == "ECL":
            names += ["the rod's tip P1", "the rod's back P2"][: 2 if self.two else 1]
            seen += [*P_cam[: 2 if self.two else 1]]
        check_in_view(self.camera, np.array(seen), tuple(names), "fixed")
        S_hat = geo.transform_points(self.T_world_cam_hat, S_cam)
        if self.endpoint == "EOL":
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
    s = np.linalg.svd(J, compute_uv=False)
    return int(np.sum(s > RANK_TOL * s[0])), s


# --- the lesson's loop ---------------------------------------------------------------------

MOTION_GROUP = "added motions (free or not)"

PARAMS = (
    Param(
        "points",
        "choice",
        POINTS[0],
        "one point: the rod's tip to the line (29); two "
        "points: the whole rod onto the line (30)-(31)",
        choices=POINTS,
        live=False,
    ),
    Param(
        "endpoint",
        "choice",
        "EOL",
        "EOL: the rod's points from the robot model; ECL: the fixed camera sees them too",
        choices=ENDPOINTS,
        live=False,
    ),
    Param(
        "gain",
        "float",
        10.0,
        "k (k2 in eq 31) on E_pl; the distance decays at the rate k |S2 - S1|^2 = 0.16 k",
        "1/(m² s)",
        0.0,
        60.0,
        0.5,
    ),
    Param(
        "rotation_gain", "float", 1.5, "k1 of the rotation (30), two points", "1/s", 0.0, 10.0, 0.1
    ),
    Param(
        "slide_mm_s",
        "float",
        0.0,
        "added motion along the line (free)",
        "mm/s",
        -50.0,
        50.0,
        1.0,
        group=MOTION_GROUP,
    ),
    Param(
        "spin_deg_s",
        "float",
        0.0,
        "added turn about the line through the tool point(s) (free)",
        "deg/s",
        -60.0,
        60.0,
        1.0,
        group=MOTION_GROUP,
    ),
    Param(
        "push_mm_s",
        "float",
        0.0,
        "added motion across the line (constrained: the law resists it)",
        "mm/s",
        -50.0,
        50.0,
        1.0,
        group=MOTION_GROUP,
    ),
    *calibration_params("fixed camera pose in the world"),
    Param(
        "tolerance_mm",
        "float",
        0.1,
        "on the line when every tool point the controller sees is closer than this",
        "mm",
        0.01,
        20.0,
        0.01,
    ),
    Param(
        "max_time_s",
        "float",
        20.0,
        "the run gives up (or, with an added motion, ends) after this",
        "s",
        1.0,
        120.0,
        1.0,
    ),
)

EQUATIONS = (
    Equation(
        "29",
        r"E_{pl}(x_e; S_1, S_2, {}^{e}P) = (S_2 - S_1) \times \left((x_e({}^{e}P) "
        r"- S_1) \times (S_2 - S_1)\right)",
        "the point-to-line error: |S2 − S1|² times the perpendicular from the line to P (degree 2)",
    ),
    Equation(
        "29, law",
        r"u = -k\, A(\hat x_e({}^{e}P))^{+}\, E_{pl}(\hat x_e; \hat S_1, "
        r"\hat S_2, {}^{e}P)",
        "one point: P moves along the perpendicular",
    ),
    Equation(
        "29, two points",
        r"E_{ppl} = \begin{bmatrix} E_{pl}(x_e; S_1, S_2, {}^{e}P_1) \\ "
        r"E_{pl}(x_e; S_1, S_2, {}^{e}P_2) \end{bmatrix}",
        "two points on the line: a constraint of degree 4",
    ),
    Equation(
        "30",
        r"k = \overline{(S_2 - S_1)} \times \overline{R_e({}^{e}P_2 - {}^{e}P_1)},"
        r" \qquad \Omega = -k_1 k",
        "turn the rod parallel to the line (the bar: a unit vector)",
    ),
    Equation(
        "31",
        r"T = -k_2\, E_{pl}(\hat x_e; S_1, S_2, {}^{e}P_1) - \Omega \times \hat "
        r"x_e({}^{e}P_1)",
        "take P1 to the line, cancelling what the rotation does to it (12)",
    ),
)


def build(params) -> SceneLoop:
    return station_loop(params, PointToLine(params), draw_view, _metrics)


def _metrics(loop: SceneLoop) -> dict:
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


# --- the view ------------------------------------------------------------------------------


def _foot(P, S) -> np.ndarray:
    """The foot of the perpendicular from each point P (N,3) to the line through S[0], S[1]."""
    d = (S[1] - S[0]) / np.linalg.norm(S[1] - S[0])
    return S[0] + np.outer((P - S[0]) @ d, d)


def _line_points(S) -> np.ndarray:
    """The drawn line: from a little beyond S1 to well past S2, through the rod and hand."""
    d = (S[1] - S[0]) / np.linalg.norm(S[1] - S[0])
    return np.array([S[0] - 0.05 * d, S[1] + 0.35 * d])


def _image(run: PointToLine, failed: str) -> np.ndarray:
    P = run.tools_world()
    trail = np.array(run.path[-TRAIL_SAMPLES:]).reshape(-1, 3)
    lines = [
        *arm_lines(run.arm.true, P[1]),
        (_line_points(run.S), DESIRED, 2),
        (P, CURRENT, 5),
        (trail, TRAIL, 1),
    ]
    if run.endpoint == "EOL" and run.camera_error:
        with contextlib.suppress(ServoFault):  # a lost point is reported by the run
            lines.append((_line_points(run.believed()[1]), ERROR, 1))
    marks = [
        ("ring", run.S[0], DESIRED, "S1"),
        ("ring", run.S[1], DESIRED, "S2"),
        ("dot", P[0], CURRENT, "P1"),
    ]
    if run.two:
        marks.append(("dot", P[1], CURRENT, "P2"))
    return camera_image(
        run.camera,
        run.fixed.T_world_cam,
        marks,
        lines,
        "fixed camera: the line S1-S2 (green), the rod (orange)",
        failed,
    )


def _spin_arrows(axis_point, axis, radius=0.045, n=6, length=0.03):
    """Tangent arrows on a circle about ``axis`` through ``axis_point``: a turn about it."""
    a = axis / np.linalg.norm(axis)
    e1 = np.cross(a, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
    starts = axis_point + radius * (np.outer(np.cos(angles), e1) + np.outer(np.sin(angles), e2))
    tangents = np.cross(a, starts - axis_point)
    return starts, tangents / np.linalg.norm(tangents, axis=1, keepdims=True) * length


def _readout(run: PointToLine, P_hat, S_hat) -> str:
    p = run.params
    lines = []
    if run.two:
        lines.append("**two points**: Ω = −k1 k (30), T = −k2 E_pl(P1) − Ω × P1 (31)")
    else:
        lines.append("**one point**: u = −k A(P)⁺ E_pl (29)")
    seen = run.distances_mm(P_hat, S_hat)
    true = run.distances_mm(run.tools_world(), run.S)
    names = ("P1", "P2")
    lines.append(
        "distance to the line: "
        + ", ".join(
            f"{names[i]} {seen[i]:.3f} mm (true {true[i]:.3f} mm)" for i in range(len(seen))
        )
        + f"; the rod is {run.angle_deg(run.tools_world(), run.S):.2f}° off the line"
    )
    J = run.error_jacobian(P_hat, S_hat)
    rank, s = rank_and_singular_values(J)
    slide, spin, _ = run.free_screws(P_hat, S_hat)
    free = (
        "slide along the line and any turn about P1 (4 free)"
        if not run.two
        else ("slide along the line and turn about the rod's axis (2 free)")
    )
    lines.append(
        f"error Jacobian ∂E/∂u ({J.shape[0]}×6): singular values "
        + ", ".join(f"{v:.3g}" for v in s)
        + f" → **rank {rank}**, the degree of the "
        f"constraint; null space: {free}. ‖J·slide‖ = {np.linalg.norm(J @ slide):.1e}, "
        f"‖J·spin‖ = {np.linalg.norm(J @ spin):.1e}"
    )
    lines.append(f"the distance decays at k |S2 − S1|² = {run.rate():.2f} 1/s")
    if p["push_mm_s"] != 0 and run.rate() > 0:
        lines.append(
            f"a push of {p['push_mm_s']:g} mm/s across the line holds P1 at "
            f"{abs(p['push_mm_s']) / run.rate():.2f} mm from it (push / (k |S2 − "
            "S1|²)): a constrained direction"
        )
    if run.settled_at is not None:
        travel, turn = run.free_travel()
        lines.append(f"since reaching the line: {travel:+.1f} mm along it, {turn:+.1f}° about it")
    if run.limited:
        lines.append("**a joint reached its limit**")
    return "\n\n".join(lines)


def draw_view(loop: SceneLoop) -> View:
    run: PointToLine = loop.state["run"]
    arm = run.arm
    failed = run.stop_reason if run.stop_reason and run.stop_reason != "converged" else ""
    image = _image(run, failed)
    intr = INTRINSICS
    cameras = [
        CameraView(
            "fixed camera",
            run.fixed.T_world_cam,
            intr.fov_y_rad,
            intr.aspect,
            TOOL,
            image,
            FIXED_FRUSTUM_M,
        )
    ]
    if run.camera_error:
        cameras.append(
            CameraView(
                "believed camera",
                run.T_world_cam_hat,
                intr.fov_y_rad,
                intr.aspect,
                BELIEVED,
                scale=FIXED_FRUSTUM_M,
            )
        )
    P = run.tools_world()
    shown = P if run.two else P[:1]
    lines = [
        Polyline("the line S1-S2", _line_points(run.S), GOAL, 0.003),
        Polyline("rod", P, TOOL, 0.008),
        Polyline("tip path", np.array([*run.path, P[0]]), TOOL, 0.002),
    ]
    if not arm.error.zero:
        lines.append(
            Polyline(
                "the arm the controller believes",
                arm_skeleton_world(arm.believed)[:-1],
                BELIEVED,
                0.006,
            )
        )
    points = [PointSet("S1, S2", run.S, GOAL, 0.02), PointSet("tool points", shown, TOOL, 0.016)]
    arrows = [ArrowSet("to the line", shown, _foot(shown, run.S) - shown, (30, 30, 30))]
    readout = f"stopped: {run.stop_reason}" if failed else ""
    now = run.rows[-1]["error_mm"] if run.rows else float("nan")  # [mm] as the controller sees
    try:
        P_hat, S_hat = run.believed()
        if run.endpoint == "EOL" and run.camera_error:
            lines.append(Polyline("the line as believed", _line_points(S_hat), BELIEVED, 0.002))
        slide, spin, push = run.free_screws(P_hat, S_hat)
        d, axis = slide[:3], spin[3:]
        starts, tangents = _spin_arrows(P[0], axis)
        arrows += [
            ArrowSet(
                "free: slide along the line",
                np.array([P[0], P[0]]),
                np.array([0.07 * d, -0.07 * d]),
                FREE,
            ),
            ArrowSet("free: turn about the line", starts, tangents, FREE),
        ]
        if run.params["push_mm_s"] != 0:
            arrows.append(
                ArrowSet(
                    "push across (constrained)",
                    P[:1],
                    0.06 * np.sign(run.params["push_mm_s"]) * push[None, :3],
                    PUSH,
                )
            )
        readout = "\n\n".join(filter(None, [readout, _readout(run, P_hat, S_hat)]))
        now = float(run.distances_mm(P_hat, S_hat).max())  # now, as the readout
    except ServoFault as fault:
        readout = readout or str(fault)
    t = run.column("t")
    series = [("P1 seen [mm]", positive(run.column("d1_mm")), TOOL)]
    if run.two:
        series.append(("P2 seen [mm]", positive(run.column("d2_mm")), (200, 90, 40)))
    series += [
        ("true, farthest [mm]", positive(run.column("d_true_mm")), (60, 120, 220)),
        ("E0 exp(−k|S2−S1|² t) [mm]", positive(run.column("reference_mm")), (150, 150, 150)),
    ]
    plots = [
        Plot("distance to the line [mm] (log scale)", t, tuple(series), log_y=True),
        Plot(
            "angle rod-line and the hand's rotation [deg]",
            t,
            (
                ("rod to line [deg]", run.column("angle_deg"), (220, 60, 60)),
                ("hand rotation since the start [deg]", run.column("rotation_deg"), (140, 60, 200)),
            ),
        ),
    ]
    return View(
        frames=[Frame("world", np.eye(4), 0.2, "0"), Frame("hand", arm.T_world_ee(), 0.08, "e")],
        cameras=cameras,
        points=points,
        arrows=arrows,
        lines=lines,
        arm_q=arm.q.copy(),
        images=[ImagePanel("camera", image, "what the fixed camera sees")],
        plots=plots,
        readout=readout,
        metric=f"distance to the line {now:.2f} mm (controller), rod "
        f"{run.angle_deg(P, run.S):.1f}° off the line",
    )


# --- guided steps --------------------------------------------------------------------------


def _run(loop) -> PointToLine:
    return loop.state["run"]


def _on_line(loop, p) -> bool:
    rows = _run(loop).rows
    return bool(rows) and rows[-1]["error_mm"] < p["tolerance_mm"]


def _held_by_push(loop, p) -> bool:
    """The tip's distance has settled within 5 % of push / (k L^2) (and is not ~0)."""
    run = _run(loop)
    if len(run.rows) < 10 or run.rate() <= 0:
        return False
    expected = abs(p["push_mm_s"]) / run.rate()  # [mm]: (mm/s) / (1/s)
    return expected > 0.5 and abs(run.rows[-1]["d1_mm"] - expected) < 0.05 * expected


STEPS = (
    Step(
        "A point to a line (29)",
        "Now the goal is not a point but a **line** through two stationing points S1 and S2 "
        "(green). The error (29) is E_pl = (S2 − S1) × ((P − S1) × (S2 − S1)): the "
        "perpendicular from the line to P, times |S2 − S1|². Zero anywhere on the line. The "
        "law u = −k A(P)⁺ E_pl moves the rod's tip P1 straight down that perpendicular.",
        "Press Play: the tip goes to the line along the shortest path (black arrow).",
        lambda loop, p: p["points"] == POINTS[0] and loop.converged,
    ),
    Step(
        "Degree 2: what the line leaves free",
        "E_pl is a 3-vector, but the readout shows its Jacobian has **rank 2**: moving "
        "along the line changes nothing, nor does any turn about P1. The blue arrows show "
        "the slide and one such turn. Add a slide to the command and the tip travels along "
        "the line with its error still zero.",
        "Set slide_mm_s = 20 and play: once on the line, the tip slides along it (the "
        "readout counts the millimetres) and the error stays below the tolerance.",
        lambda loop, p: (
            p["slide_mm_s"] != 0 and _on_line(loop, p) and abs(_run(loop).free_travel()[0]) > 30.0
        ),
    ),
    Step(
        "Two points: the rod onto the line (30)-(31)",
        "Put both ends of the rod on the line: E_ppl stacks two E_pl (degree 4). The "
        "tutorial splits the screw: the rotation Ω = −k1 k (30) turns the rod parallel to "
        "the line (k is the cross product of the two unit directions), and the translation "
        "(31) takes P1 to the line while cancelling the motion the rotation gives P1 "
        "(− Ω × P1).",
        "Set slide_mm_s = 0, points = two points and play: the rod turns and lands on the "
        "line; the angle plot goes to zero.",
        lambda loop, p: p["points"] == POINTS[1] and loop.converged,
    ),
    Step(
        "Degree 4: slide along, turn about",
        "Two points on a line fix 4 of the 6 degrees of freedom: the Jacobian has rank 4. "
        "The rod can still slide along the line and turn about it, like a bead on a wire — "
        "the two blue motions.",
        "Set spin_deg_s = 30 (and slide_mm_s = 10 if you like) and play: on the line the "
        "hand keeps turning about the rod while the distances stay at zero.",
        lambda loop, p: (
            p["points"] == POINTS[1]
            and p["spin_deg_s"] != 0
            and _on_line(loop, p)
            and abs(_run(loop).free_travel()[1]) > 30.0
        ),
    ),
    Step(
        "A constrained direction resists",
        "Push across the line instead. The law fights the push: the tip settles where the "
        "correction −k E_pl balances it, at push / (k |S2 − S1|²) from the line (readout).",
        "Set spin_deg_s = 0, push_mm_s = 10 and play: the distance levels off near 6 mm at "
        "k = 10; double the gain and it halves.",
        lambda loop, p: p["push_mm_s"] != 0 and _held_by_push(loop, p),
    ),
    Step(
        "EOL or ECL",
        "The stationing points come through the fixed camera's believed pose, the rod's "
        "points through the robot model (EOL). Give the camera a pose error: the line moves "
        "(red) and the rod lands on the wrong line. With ECL the camera sees the rod too: "
        "E_pl of points all seen by one camera is only rotated by its pose, so the rod lands "
        "on the true line.",
        "Set push_mm_s = 0, camera_error_mm = 20 and play (the true distance ends far from "
        "zero); then endpoint = ECL.",
        lambda loop, p: (
            p["endpoint"] == "ECL"
            and p["camera_error_mm"] >= 5
            and loop.converged
            and _run(loop).rows[-1]["true_mm"] < 0.5
        ),
    ),
)


# --- checks --------------------------------------------------------------------------------


def run_headless(**over) -> SceneLoop:
    loop = LESSON.build(LESSON.resolve(over))
    loop.run()
    return loop


def check_converges() -> CheckResult:
    """Both tasks reach the line; the tip's distance shrinks by ``1 - k L^2 T`` per sample
    (the sampled exp(-k L^2 t)); the error Jacobians have rank 2 and 4 there."""
    ok, parts = True, []
    tol = 0.01
    for points, rank_expected in zip(POINTS, (2, 4), strict=True):
        loop = run_headless(points=points, tolerance_mm=tol)
        run = _run(loop)
        m = _metrics(loop)
        d1 = run.column("d1_mm")
        ratio = d1[1:] / d1[:-1]
        expected = 1.0 - run.rate() * PERIOD_S
        worst = float(np.max(np.abs(ratio - expected)))
        ok &= loop.converged and m["final_true_distance_mm"] < tol
        ok &= m["error_jacobian_rank"] == rank_expected and worst < 1e-3
        ok &= m["final_angle_deg"] < 0.05 if points == POINTS[1] else True
        parts.append(
            f"{points}: converged={loop.converged} in {m['time_s']:.2f} s, true "
            f"distance {m['final_true_distance_mm']:.4f} mm, rod {m['final_angle_deg']:.3f}"
            f" deg off the line, per-sample ratio of P1's distance within {worst:.1e} "
            f"of 1 - kL^2 T = {expected:.4f}, rank of dE/du = {m['error_jacobian_rank']}"
        )
    return CheckResult(ok, "; ".join(parts))


def check_free_motions() -> CheckResult:
    """Sliding along and turning about the line, added from the start, leave the distance
    history unchanged (within 1 % of the largest) and the run on the line, while the rod
    travels and turns; a push across settles at push / (k L^2) instead."""
    ok, parts = True, []
    base = dict(points=POINTS[1], max_time_s=8.0)
    still = _run(run_headless(**base))
    moving = run_headless(**base, slide_mm_s=15.0, spin_deg_s=25.0)
    run = _run(moving)
    n = len(still.rows)
    a, b = still.column("error_mm"), run.column("error_mm")[:n]
    gap = float(np.max(np.abs(a - b)) / a.max())
    travel, turn = run.free_travel()
    on = run.column("error_mm")[n:]
    ok &= still.stop_reason == "converged" and gap < 0.01 and on.size > 20
    ok &= float(on.max()) < run.params["tolerance_mm"] and travel > 40.0 and turn > 60.0
    parts.append(
        f"two points with slide 15 mm/s and spin 25 deg/s: distance history within "
        f"{100 * gap:.2f} % of the unmoved run; then on the line for {on.size} samples "
        f"(largest distance {on.max():.4f} mm, last {on[-1]:.4f} mm) while the tip "
        f"travelled {travel:.1f} mm along it and the hand turned {turn:.1f} deg about "
        "it"
    )
    push = 10.0
    pushed = _run(run_headless(points=POINTS[0], push_mm_s=push, max_time_s=6.0))
    expected = push / pushed.rate()
    end = float(pushed.column("d1_mm")[-1])
    ok &= abs(end - expected) < 0.01 * expected
    parts.append(
        f"a push of {push:g} mm/s across ends at {end:.3f} mm (push / kL^2 = {expected:.3f} mm)"
    )
    return CheckResult(ok, "; ".join(parts))


CHECKS = (
    Check(
        "converges-to-the-line",
        "one point (29) and two points (30)-(31) reach the line, the distance decaying as "
        "exp(-k|S2-S1|^2 t); the error Jacobian has rank 2 and 4, the constraints' degrees",
        check_converges,
    ),
    Check(
        "free-motions-stay-free",
        "sliding along and turning about the line leave the error unchanged while the rod "
        "moves; a push across the line is resisted (settles at push / (k|S2-S1|^2))",
        check_free_motions,
    ),
)

LESSON = Lesson(
    id=ID,
    section="IV-A",
    title="Point to line: one point, then a rod on the line",
    summary="The tip of a rod to a line (29), then the whole rod onto it (30)-(31): what the "
    "constraint fixes, and the slide and turn it leaves free.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure_station,
    checks=CHECKS,
    viewpoint=((1.15, 0.85, 1.1), (0.62, 0.05, 0.72)),  # facing the fixed camera
)
