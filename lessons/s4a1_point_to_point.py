"""Lesson 4a-point-to-point: a tool point to a stationing point (tutorial IV-A, eqs 20-28).

The Panda's fingertip P (the TCP) is driven to a stationing point S. A fixed camera (eqs 21,
24) or a camera on the hand (eqs 23, 25) measures points exactly in its own frame (the
reconstruction of IV-C is not the topic); what the controller gets wrong is what it
*believes*: the camera's pose (in the world, or on the hand) and the robot's kinematics (a
Panda model with longer links and a joint offset, :mod:`app.robot.kinematic_error`). The command is
a translation of P (3-DOF, the hand keeps its orientation) or the minimum-norm screw
``A(P)^+ u3`` (eqs 27, 28). The run is a :class:`app.course.runs.station.Station` (shared with
lesson 4a-point-to-line), drawn as :mod:`app.course.views.station` draws one.
"""

from __future__ import annotations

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
    HAND_FRUSTUM_M,
    TOOL,
    TRAIL_SAMPLES,
    arm_lines,
    camera_image,
    positive,
)
from app.imaging.render import CURRENT, DESIRED, ERROR, TRAIL
from app.robot.devices import T_EE_CAM_DEFAULT
from app.world.configurations import arm_skeleton_world

ID = "4a-point-to-point"
CAMERAS = ("fixed", "eye-in-hand")
ENDPOINTS = ("EOL", "ECL")
SCREWS = ("3-DOF", "full screw")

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
        self.kind = (params["camera"], params["endpoint"], params["screw"])

    def tool_world(self) -> np.ndarray:
        return geo.transform_points(self.arm.T_world_ee(), self.P_ee[None])[0]

    def tool_believed(self) -> np.ndarray:
        """``x_e_hat(^eP)`` [m]: the tool point through the believed kinematics."""
        return geo.transform_points(self.arm.T_world_ee_believed(), self.P_ee[None])[0]

    def T_world_cam(self) -> np.ndarray:
        """The true pose of the camera in use."""
        return self.fixed.T_world_cam if self.kind[0] == "fixed" else self.arm.T_world_cam()

    def measured(self) -> tuple[np.ndarray, np.ndarray]:
        """``^cS``, ``^cP`` [m]: what the camera in use measures (exactly)."""
        T_cam_world = geo.inverse(self.T_world_cam())
        S_cam, P_cam = geo.transform_points(T_cam_world, np.array([self.S, self.tool_world()]))
        return S_cam, P_cam

    def sense(self) -> Sample:
        camera, endpoint, screw = self.kind
        S_cam, P_cam = self.measured()
        watched = ("the stationing point S", "the tool point P")[: 2 if endpoint == "ECL" else 1]
        check_in_view(
            self.camera,
            np.array([S_cam, P_cam])[: len(watched)],
            watched,
            "fixed" if camera == "fixed" else "hand",
        )
        # E is what the law multiplies by -k: each law at unit gain, negated.
        if camera == "fixed":
            if endpoint == "EOL":  # (21), P through the believed kinematics
                E = -pp.u3_fixed_eol(
                    1.0, self.arm.T_world_ee_believed(), self.T_world_cam_hat, S_cam, self.P_ee
                )
                P_hat = self.tool_believed()
            else:  # (24), P seen by the camera
                E = -pp.u3_fixed_ecl(1.0, self.T_world_cam_hat, P_cam, S_cam)
                P_hat = geo.transform_points(self.T_world_cam_hat, P_cam[None])[0]
            frame = base_frame_on_hand(self.arm)  # u3 and u are in base coordinates
        else:
            if endpoint == "EOL":  # (23): no x_e_hat at all
                E = -pp.u3_hand_eol(1.0, self.T_ee_cam_hat, S_cam, self.P_ee)
                P_hat = self.P_ee
            else:  # (25): the hand camera sees the fingertip
                E = -pp.u3_hand_ecl(1.0, self.T_ee_cam_hat, P_cam, S_cam)
                P_hat = geo.transform_points(self.T_ee_cam_hat, P_cam[None])[0]
            frame = np.eye(4)  # ^e u3 and ^e u are in end-effector coordinates
        u3 = -self.params["gain"] * E
        u = np.concatenate([u3, np.zeros(3)]) if screw == "3-DOF" else pp.full_screw(P_hat, u3)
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


# --- the lesson's loop ---------------------------------------------------------------------

PARAMS = (
    Param(
        "camera",
        "choice",
        "fixed",
        "fixed: a camera standing in the workspace (eqs 21, "
        "24); eye-in-hand: a camera on the hand that also sees the fingertip (eqs 23, 25)",
        choices=CAMERAS,
        live=False,
    ),
    Param(
        "endpoint",
        "choice",
        "EOL",
        "EOL: the tool point comes from the robot model; ECL: the camera sees the tool point too",
        choices=ENDPOINTS,
        live=False,
    ),
    Param(
        "screw",
        "choice",
        "3-DOF",
        "3-DOF: P translates, the hand keeps its orientation; "
        "full screw: the minimum-norm screw A(P)+ u3 (eqs 27, 28)",
        choices=SCREWS,
        live=False,
    ),
    Param("gain", "float", 1.5, "k of the proportional law u3 = -k E", "1/s", 0.0, 10.0, 0.1),
    *calibration_params("camera pose (fixed: in the world; eye-in-hand: on the hand)"),
    Param(
        "tolerance_mm",
        "float",
        0.1,
        "converged when the error the controller sees is below this",
        "mm",
        0.01,
        20.0,
        0.01,
    ),
    Param("max_time_s", "float", 20.0, "the run gives up after this", "s", 1.0, 120.0, 1.0),
)

EQUATIONS = (
    Equation(
        "20",
        r"E_{pp}(x_e; S, {}^{e}P) = x_e({}^{e}P) - S",
        "the kinematic error: the tool point minus the stationing point (base frame)",
    ),
    Equation(
        "21",
        r"u_3 = -k \left(\hat x_e({}^{e}P) - \hat x_c({}^{c}\hat S)\right)",
        "fixed camera, EOL: P from the robot's kinematics, S through the camera's pose",
    ),
    Equation(
        "22", r"{}^{e}E_{pp} = {}^{e}P - {}^{e}x_0(S)", "the same error in end-effector coordinates"
    ),
    Equation(
        "23",
        r"{}^{e}u_3 = -k \left({}^{e}P - {}^{e}\hat x_c({}^{c}\hat S)\right)",
        "eye-in-hand, EOL: the robot's kinematics have dropped out",
    ),
    Equation(
        "24",
        r"u_3 = -k\, \hat x_c({}^{c}\hat P - {}^{c}\hat S)",
        "fixed camera, ECL: both points seen, only the camera's rotation acts",
    ),
    Equation(
        "25",
        r"{}^{e}u_3 = -k\, {}^{e}\hat x_c({}^{c}\hat P - {}^{c}\hat S)",
        "eye-in-hand, ECL (the second line of the paper's 24)",
    ),
    Equation(
        "26",
        r"\dot P = u_3 = A(P)\, u, \qquad A(P) = \begin{bmatrix} I_3 & -sk(P) "
        r"\end{bmatrix}",
        "the screw u gives P the velocity u3",
    ),
    Equation(
        "27",
        r"u = A(P)^{+} u_3, \qquad M^{+} = M^{T} (M M^{T})^{-1}",
        "fixed camera: the minimum-norm screw, base frame",
    ),
    Equation(
        "28",
        r"{}^{e}u = A({}^{e}P)^{+}\, {}^{e}u_3",
        "eye-in-hand: the same in end-effector coordinates",
    ),
)


def build(params) -> SceneLoop:
    return station_loop(params, PointToPoint(params), draw_view, _metrics)


def _metrics(loop: SceneLoop) -> dict:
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
    if endpoint == "ECL":
        return 0.0
    if camera == "fixed":
        return 1e3 * float(np.linalg.norm(run.S_believed() - run.S))
    return run.hand_eol_end_mm()


# --- the camera image ----------------------------------------------------------------------


def _image(run: PointToPoint, failed: str) -> np.ndarray:
    camera, endpoint, _ = run.kind
    P = run.tool_world()
    trail = np.array(run.path[-TRAIL_SAMPLES:]).reshape(-1, 3)
    marks = [("ring", run.S, DESIRED, "S"), ("dot", P, CURRENT, "")]
    if camera == "fixed":
        lines = [*arm_lines(run.arm.true, P), (trail, TRAIL, 1)]
        if endpoint == "EOL" and np.linalg.norm(run.S_believed() - run.S) > 1e-4:
            marks.append(("cross", run.S_believed(), ERROR, "S as believed"))
        caption = "fixed camera"
    else:
        lines = []
        if endpoint == "EOL":  # where (23) brings S in this image: ^cS = ^c x_e_hat(^eP)
            S_cam_goal = geo.transform_points(geo.inverse(run.T_ee_cam_hat), run.P_ee[None])
            goal_world = geo.transform_points(run.T_world_cam(), S_cam_goal)[0]
            if np.linalg.norm(goal_world - P) > 1e-4:
                marks.append(("cross", goal_world, ERROR, "EOL brings S here"))
        caption = "hand camera (eye-in-hand): the fingertip stays put, S moves"
    return camera_image(run.camera, run.T_world_cam(), marks, lines, caption, failed)


# --- the view ------------------------------------------------------------------------------

LAWS = {
    ("fixed", "EOL"): "u3 = −k (x̂_e(ᵉP) − x̂_c(ᶜŜ)), eq (21)",
    ("fixed", "ECL"): "u3 = −k x̂_c(ᶜP̂ − ᶜŜ), eq (24)",
    ("eye-in-hand", "EOL"): "ᵉu3 = −k (ᵉP − ᵉx̂_c(ᶜŜ)), eq (23)",
    ("eye-in-hand", "ECL"): "ᵉu3 = −k ᵉx̂_c(ᶜP̂ − ᶜŜ), eq (25)",
}


def error_plots(run: Station, title: str) -> list[Plot]:
    t = run.column("t")
    return [
        Plot(
            f"{title} [mm] (log scale)",
            t,
            (
                ("seen by the controller [mm]", positive(run.column("error_mm")), TOOL),
                ("true [mm]", positive(run.column("true_mm")), (60, 120, 220)),
                ("E0 exp(−k t) [mm]", positive(run.column("reference_mm")), (150, 150, 150)),
            ),
            log_y=True,
        ),
        Plot(
            "the hand's rotation since the start [deg]",
            t,
            (("rotation [deg]", run.column("rotation_deg"), (140, 60, 200)),),
        ),
    ]


def draw_view(loop: SceneLoop) -> View:
    run: PointToPoint = loop.state["run"]
    camera, endpoint, screw = run.kind
    arm = run.arm
    failed = run.stop_reason if run.stop_reason and run.stop_reason != "converged" else ""
    image = _image(run, failed)
    T_world_cam = run.T_world_cam()
    intr = INTRINSICS
    cam_name = "fixed camera" if camera == "fixed" else "hand camera"
    size = FIXED_FRUSTUM_M if camera == "fixed" else HAND_FRUSTUM_M
    cameras = [CameraView(cam_name, T_world_cam, intr.fov_y_rad, intr.aspect, TOOL, image, size)]
    if run.camera_error:
        believed = (
            run.T_world_cam_hat if camera == "fixed" else (arm.T_world_ee() @ run.T_ee_cam_hat)
        )
        cameras.append(
            CameraView(
                "believed camera", believed, intr.fov_y_rad, intr.aspect, BELIEVED, scale=size
            )
        )
    P = run.tool_world()
    points = [PointSet("S", run.S[None], GOAL, 0.022), PointSet("tool point P", P[None], TOOL)]
    lines = [Polyline("tool path", np.array([*run.path, P]), TOOL)]
    if not arm.error.zero:
        lines.append(
            Polyline(
                "the arm the controller believes",
                arm_skeleton_world(arm.believed)[:-1],
                BELIEVED,
                0.006,
            )
        )
        if endpoint == "EOL" and camera == "fixed":
            points.append(PointSet("P as believed", run.tool_believed()[None], BELIEVED, 0.014))
    if camera == "fixed" and endpoint == "EOL" and run.camera_error:
        points.append(PointSet("S as believed", run.S_believed()[None], BELIEVED, 0.016))
    velocity = np.zeros(3)
    if not run.stop_reason:
        try:
            s = run.sense()
            v_world = geo.screw_transform(arm.T_world_ee() @ s.T_ee_frame, s.screw)
            velocity = v_world[:3] + np.cross(v_world[3:], P)  # (12): the velocity of P
        except (ServoFault, ValueError):
            pass
    arrows = [
        ArrowSet("P to S", P[None], (run.S - P)[None], (30, 30, 30)),
        ArrowSet("velocity of P x 0.5 s", P[None], velocity[None], TOOL, 0.5),
    ]
    last = run.rows[-1] if run.rows else None
    now_err = last["error_mm"] if last else float("nan")
    now_true = last["true_mm"] if last else 1e3 * float(np.linalg.norm(P - run.S))
    lines_md = [
        f"**{camera} camera, {endpoint}, {screw}**: {LAWS[(camera, endpoint)]}"
        + ("; then u = A(P)⁺ u3, eq (27)" if screw != "3-DOF" and camera == "fixed" else "")
        + ("; then ᵉu = A(ᵉP)⁺ ᵉu3, eq (28)" if screw != "3-DOF" and camera != "fixed" else ""),
        (f"error the controller sees ‖E‖ = {now_err:.3f} mm; " if last else "")
        + f"true ‖P − S‖ = {now_true:.3f} mm",
    ]
    if endpoint == "EOL":
        if camera == "fixed":
            lines_md.append(
                f"EOL ends where x̂_e(ᵉP) = x̂_c(ᶜS): the camera error moves S by "
                f"{1e3 * np.linalg.norm(run.S_believed() - run.S):.2f} mm, the kinematic "
                f"model misplaces P by {run.kinematic_offset_mm():.2f} mm (now)"
            )
        else:
            lines_md.append(
                f"eq (23) ends {run.hand_eol_end_mm():.2f} mm from S: the hand-eye error alone; "
                f"the kinematic model (off by {run.kinematic_offset_mm():.2f} mm at the tool) "
                "does not enter"
            )
    else:
        lines_md.append("ECL: the error vanishes only when the camera sees P on S")
    k, T = run.params["gain"], PERIOD_S
    e = run.column("error_mm")
    if len(e) > 2 and e[-2] > 0:
        lines_md.append(
            f"per sample the error shrinks by {e[-1] / e[-2]:.4f} (1 − kT = "
            f"{1 - k * T:.4f}; exp(−kT) = {np.exp(-k * T):.4f})"
        )
    lines_md.append(
        f"hand turned {run.rotation_deg():.2f}° since the start"
        + (" · **a joint reached its limit**" if run.limited else "")
    )
    return View(
        frames=[Frame("world", np.eye(4), 0.2, "0"), Frame("hand", arm.T_world_ee(), 0.08, "e")],
        cameras=cameras,
        points=points,
        arrows=arrows,
        lines=lines,
        arm_q=arm.q.copy(),
        images=[ImagePanel("camera", image, "what the camera in use sees")],
        plots=error_plots(run, "‖E‖ and ‖P − S‖"),
        readout="\n\n".join(lines_md),
        metric=f"‖P − S‖ = {now_true:.2f} mm"
        + (f" (controller sees {now_err:.2f} mm)" if last else " (press Play)"),
    )


# --- guided steps --------------------------------------------------------------------------


def _true(loop) -> float:
    rows = loop.state["run"].rows
    return rows[-1]["true_mm"] if rows else float("nan")


def _kin(p) -> bool:
    return abs(p["link_error_mm"]) >= 5 or abs(p["joint_offset_deg"]) >= 0.5


def _cam(p) -> bool:
    return p["camera_error_mm"] >= 5 or p["camera_error_deg"] >= 0.5


def _is(p, camera, endpoint, screw="3-DOF") -> bool:
    return (p["camera"], p["endpoint"], p["screw"]) == (camera, endpoint, screw)


STEPS = (
    Step(
        "A point to a point (20)",
        "The task: bring the fingertip **P** (orange) to the stationing point **S** (green). "
        "Its kinematic error is a 3-vector, **E = x_e(ᵉP) − S** (20): zero means done. It "
        "fixes 3 of the hand's 6 degrees of freedom (a *spherical joint* between P and S). "
        "A fixed camera measures S; the controller locates P through the robot's kinematics "
        "and commands P's velocity **u3 = −k E** (21): P heads straight for S.",
        "Press Play and watch P slide onto S along a straight line.",
        lambda loop, p: _is(p, "fixed", "EOL") and loop.converged,
    ),
    Step(
        "The error decays as exp(−kt)",
        "With u3 = −k E the error obeys Ė = −k E: it shrinks by the same factor every "
        "second, a straight line on the log plot (Plots tab, grey: E0 exp(−kt)). Sampled at "
        "T = 40 ms it shrinks by 1 − kT per sample (the readout compares).",
        "Set gain = 4 and play: the line is steeper, the run 2.7x shorter.",
        lambda loop, p: _is(p, "fixed", "EOL") and p["gain"] >= 3.5 and loop.converged,
    ),
    Step(
        "EOL and the camera's pose",
        "The camera measures S in *its* frame; the controller needs S in the base, so it "
        "uses the camera's pose from an off-line calibration, Ŝ = x̂_c(ᶜŜ). If that pose is "
        "wrong, Ŝ is not S (red), and the controller, blind to the tool, drives P to Ŝ "
        "with a perfectly zero error.",
        "Set camera_error_mm = 20 and play: the run converges and P stops about 20 mm from "
        "S. Try 40 mm: twice as far.",
        lambda loop, p: _is(p, "fixed", "EOL") and _cam(p) and loop.converged and _true(loop) > 5.0,
    ),
    Step(
        "EOL and the robot's kinematics",
        "The controller also believes a kinematic model of the arm (red stick figure): "
        "x̂_e(ᵉP), where it thinks the fingertip is. The real Panda's links are never exactly "
        "as modelled. A few millimetres of link length or a fraction of a degree at the "
        "shoulder, and the fixed-camera EOL run ends off target again.",
        "Set camera_error_mm = 0, link_error_mm = 10 and play: P ends about 10 mm from S.",
        lambda loop, p: (
            _is(p, "fixed", "EOL")
            and _kin(p)
            and not _cam(p)
            and loop.converged
            and _true(loop) > 3.0
        ),
    ),
    Step(
        "Eye-in-hand: the kinematics drop out (23)",
        "Put the camera on the hand. It measures S relative to the hand directly, and "
        "(23) needs only the hand-eye pose: ᵉu3 = −k(ᵉP − ᵉx̂_c(ᶜŜ)). The robot's model "
        "no longer enters the equilibrium — *a fundamental benefit of visual servoing*.",
        "Keep link_error_mm = 10, set camera = eye-in-hand and play: P ends on S.",
        lambda loop, p: (
            _is(p, "eye-in-hand", "EOL")
            and _kin(p)
            and not _cam(p)
            and loop.converged
            and _true(loop) < 0.5
        ),
    ),
    Step(
        "…but the hand-eye pose still counts",
        "Eye-in-hand EOL still trusts where the camera sits on the hand. In the image, S "
        "(green ring) is driven to the red cross, where the controller expects the "
        "fingertip, not onto the fingertip itself.",
        "Set camera_error_mm = 10 and play: P ends off S by the amount the readout predicts, "
        "with or without the kinematic error.",
        lambda loop, p: (
            _is(p, "eye-in-hand", "EOL") and _cam(p) and loop.converged and _true(loop) > 3.0
        ),
    ),
    Step(
        "ECL: watch the tool (24), (25)",
        "Let the camera see P as well. The error is then the difference of two points seen "
        "by the same camera, u3 = −k x̂_c(ᶜP̂ − ᶜŜ): the calibration only rotates the "
        "correction, and the robot's model does not enter. Zero error means P on S, "
        "whatever the calibration.",
        "Keep the errors (camera_error_mm = 10, link_error_mm = 10), set endpoint = ECL and "
        "play, with either camera: ‖P − S‖ ends below 0.1 mm.",
        lambda loop, p: (
            p["endpoint"] == "ECL"
            and _cam(p)
            and _kin(p)
            and loop.converged
            and _true(loop) < p["tolerance_mm"] + 0.05
        ),
    ),
    Step(
        "The full screw (27), (28)",
        "A 3-DOF command leaves the hand's orientation alone. To command all six degrees "
        "we need u with A(P) u = u3 (26): A is 3x6, so take the minimum-norm solution "
        "u = A(P)⁺ u3 with the right inverse M⁺ = Mᵀ(MMᵀ)⁻¹ (27). P moves exactly as before "
        "— the same exp(−kt) — but the screw also turns the hand: rotation about the base "
        "origin is 'cheap' in the norm of u. With the hand camera, (28) works in the hand's "
        "frame, where P is 10 cm away: it hardly turns.",
        "Set screw = full screw, camera = fixed, and play; compare the rotation plot with "
        "screw = 3-DOF.",
        lambda loop, p: (
            p["screw"] == "full screw" and loop.converged and loop.state["run"].rotation_deg() > 1.0
        ),
    ),
)


# --- checks --------------------------------------------------------------------------------


def run_headless(**over) -> SceneLoop:
    loop = LESSON.build(LESSON.resolve(over))
    loop.run()
    return loop


def final(loop) -> dict:
    return _metrics(loop)


CHECK_TOLERANCE_MM = 0.01  # the checks run to this residual (the lesson's default is 0.1)


def check_fixed_eol_camera_error() -> CheckResult:
    """EOL ends at ``E = 0``, ``P = x_c_hat(^cS)``: ``| ||P - S|| - ||S_hat - S|| |`` is at most
    the residual ``||E||``; ECL's residual is the true error."""
    errors = (0.0, 10.0, 20.0, 40.0)
    eol, predicted, residual, ecl, ok = [], [], [], [], True
    for e in errors:
        for endpoint in ENDPOINTS:
            loop = run_headless(
                camera="fixed",
                endpoint=endpoint,
                camera_error_mm=e,
                camera_error_deg=e / 20.0,
                gain=3.0,
                tolerance_mm=CHECK_TOLERANCE_MM,
            )
            m = final(loop)
            ok &= loop.converged
            if endpoint == "EOL":
                eol.append(m["final_true_error_mm"])
                predicted.append(m["predicted_end_mm"])
                residual.append(m["final_error_mm"])
            else:
                ecl.append(m["final_true_error_mm"])
    eol, predicted, residual, ecl = map(np.array, (eol, predicted, residual, ecl))
    tol = CHECK_TOLERANCE_MM
    ok = (
        ok
        and bool(np.all(np.diff(eol) > 0))
        and bool(np.all(np.abs(eol - predicted) <= residual + 1e-9))
        and bool(np.all(ecl < tol))
    )
    f = ", ".join
    return CheckResult(
        ok,
        f"fixed camera, pose error {f(f'{e:g} mm/{e / 20:g} deg' for e in errors)}"
        f": EOL ends {f(f'{v:.3f}' for v in eol)} mm from S (predicted "
        f"{f(f'{v:.3f}' for v in predicted)} mm, within the residual < {tol:g} "
        f"mm); ECL ends {f(f'{v:.4f}' for v in ecl)} mm from S",
    )


KINEMATIC_ERRORS = ((0.0, 0.0), (10.0, 0.5), (20.0, 1.0))  # (link_error_mm, joint_offset_deg)


def check_hand_eol_ignores_kinematics() -> CheckResult:
    """Eq (23) has no x_e_hat: its end point is the same with any kinematic model (within the
    two runs' residuals), and is the predicted hand-eye offset; the fixed EOL run's is not."""
    tol = CHECK_TOLERANCE_MM
    ok, parts = True, []
    for cam_mm, cam_deg in ((0.0, 0.0), (10.0, 0.5)):
        ends, residuals = [], []
        for link, offset in KINEMATIC_ERRORS:
            loop = run_headless(
                camera="eye-in-hand",
                camera_error_mm=cam_mm,
                gain=3.0,
                tolerance_mm=tol,
                camera_error_deg=cam_deg,
                link_error_mm=link,
                joint_offset_deg=offset,
            )
            m = final(loop)
            ok &= loop.converged
            ends.append(m["final_true_error_mm"])
            residuals.append(m["final_error_mm"])
        spread = max(ends) - min(ends)
        predicted = m["predicted_end_mm"]
        ok &= spread <= 2 * max(residuals) + 1e-9
        ok &= all(abs(e - predicted) <= r + 1e-9 for e, r in zip(ends, residuals, strict=True))
        parts.append(
            f"hand-eye error {cam_mm:g} mm/{cam_deg:g} deg: ends "
            f"{', '.join(f'{e:.3f}' for e in ends)} mm from S (predicted "
            f"{predicted:.3f} mm, spread {spread:.3f} mm)"
        )
    fixed = []
    for link, offset in KINEMATIC_ERRORS:
        loop = run_headless(
            camera="fixed", link_error_mm=link, joint_offset_deg=offset, gain=3.0, tolerance_mm=tol
        )
        ok &= loop.converged
        fixed.append(final(loop)["final_true_error_mm"])
    ok &= bool(np.all(np.diff(fixed) > 1.0)) and fixed[0] < tol
    kin = ", ".join(f"{a:g} mm/{b:g} deg" for a, b in KINEMATIC_ERRORS)
    return CheckResult(
        ok,
        f"kinematic errors {kin}: eye-in-hand EOL (23), "
        + "; ".join(parts)
        + f"; fixed-camera EOL (21) ends {', '.join(f'{e:.2f}' for e in fixed)} "
        "mm from S",
    )


def check_ecl_zero() -> CheckResult:
    tol = CHECK_TOLERANCE_MM
    errors = dict(
        camera_error_mm=20.0,
        camera_error_deg=1.0,
        link_error_mm=10.0,
        joint_offset_deg=0.5,
        gain=3.0,
        tolerance_mm=tol,
    )
    ok, parts = True, []
    for camera in CAMERAS:
        for screw in SCREWS:
            loop = run_headless(camera=camera, endpoint="ECL", screw=screw, **errors)
            m = final(loop)
            ok &= loop.converged and m["final_true_error_mm"] < tol
            parts.append(f"{camera} {screw}: {m['final_true_error_mm']:.4f} mm")
    return CheckResult(
        ok,
        "camera pose error 20 mm/1 deg and kinematic error 10 mm/0.5 deg, "
        f"ECL ends at (tolerance {tol:g} mm): " + ", ".join(parts),
    )


def check_exponential_decay() -> CheckResult:
    """Sampled at T the law gives ``E_{n+1} = (1 - kT) E_n`` (Euler's exp(-kT)); the full screw
    (27) moves P the same way to first order, while it turns the hand and 3-DOF does not."""
    k = 2.0
    ok, parts = True, []
    for screw in SCREWS:
        loop = run_headless(camera="fixed", screw=screw, gain=k)
        run = loop.state["run"]
        e = run.column("error_mm")
        ratios = e[1:] / e[:-1]
        worst = float(np.max(np.abs(ratios - (1.0 - k * PERIOD_S))))
        rot = float(run.column("rotation_deg").max())
        ok &= loop.converged and worst < 1e-3
        ok &= rot < 0.05 if screw == "3-DOF" else rot > 1.0
        parts.append(
            f"{screw}: per-sample ratio within {worst:.1e} of 1 - kT = "
            f"{1 - k * PERIOD_S:.3f} over {len(e)} samples, hand turned {rot:.3f} deg"
        )
    return CheckResult(ok, f"k = {k:g} 1/s, T = {PERIOD_S:g} s: " + "; ".join(parts))


CHECKS = (
    Check(
        "fixed-eol-grows-with-camera-error",
        "with a fixed camera, the EOL run ends off target by the displacement the "
        "camera-pose error gives S, growing with it; the ECL run ends on S",
        check_fixed_eol_camera_error,
    ),
    Check(
        "eye-in-hand-eol-ignores-kinematics",
        "the eye-in-hand law (23) ends at the same point whatever the robot's kinematic "
        "error (the hand-eye offset it predicts); the fixed-camera EOL run does not",
        check_hand_eol_ignores_kinematics,
    ),
    Check(
        "ecl-zero-under-both",
        "ECL ends on S under camera-pose and kinematic errors, fixed or eye-in-hand, "
        "3-DOF or full screw",
        check_ecl_zero,
    ),
    Check(
        "error-decays-exponentially",
        "u3 = -k E makes the error decay as exp(-kt) (sampled: 1 - kT per sample); the "
        "full screw of (27) moves P the same way while it turns the hand",
        check_exponential_decay,
    ),
)

LESSON = Lesson(
    id=ID,
    section="IV-A",
    title="Point to point: fixed and eye-in-hand, EOL and ECL",
    summary="The Panda's fingertip to a stationing point, with the camera's pose and the "
    "robot's kinematics believed wrong: which errors move the end point, and which do not.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure_station,
    checks=CHECKS,
    viewpoint=((1.05, 0.75, 1.1), (0.48, 0.0, 0.76)),  # facing the fixed camera
)
