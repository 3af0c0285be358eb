"""Lesson 5e-stereo-line: two fixed cameras servo tool points to lines (tutorial V-E-2, 57-59).

The Panda holds a T-shaped tool: a rod with tip P1 and back P2, and a crossbar point P3. A
level stereo rig watches from the side. The task is written in the images only: the image of
P1 on the image line of S1 and S2 in both cameras, the triple products (57) stacked as (58),
with Jacobian (59) built from each camera's (47) and its screw transformation. Two tool points
on the line make a 4-DOF task; P3 on a second line M (through S3, S4) makes it rigid (6 DOF).
The law is ``u = -K J^+ e``, a screw about the (triangulated) tip in base axes, resolved by
the arm. The errors vanish exactly when the points are on their lines, whatever the cameras'
calibration; unless the line lies in a plane with both optical centres (the singular
configuration of V-F), where both cameras measure the same thing.

Image-plane coordinates (u, v) are metres (focal ``lambda``); pixels only in the images.
"""

from __future__ import annotations

import cv2
import numpy as np

from app.control import stereo as sv
from app.control.pbvs_point import distance_to_line
from app.core import geometry as geo
from app.course.lesson import Check, CheckResult, Equation, Lesson, Param, ParamError, Step
from app.course.scene_loop import SceneLoop
from app.course.view import SCREW_COLUMNS, Frame, Plot, PointSet, Polyline, View, markdown_matrix
from app.course.views.stereo import rig_views
from app.estimation.stereo import triangulate_rig
from app.imaging.marks import draw_image_line, draw_marks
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
LINE_RED, LINE_M, EPI_BLUE = (220, 40, 40), (150, 60, 200), (60, 90, 230)  # RGB
TRAIL_GREEN, ERROR_MAGENTA, TOOL_GREY = (120, 200, 140), (230, 0, 160), (90, 90, 90)
POINT_COLOURS = ((20, 160, 60), (0, 150, 150), (240, 130, 20))  # P1, P2, P3
TASKS = {
    "2-DOF": (sv.LineTask(0, (0, 1)),),
    "4-DOF": (sv.LineTask(0, (0, 1)), sv.LineTask(1, (0, 1))),
    "6-DOF": (sv.LineTask(0, (0, 1)), sv.LineTask(1, (0, 1)), sv.LineTask(2, (2, 3))),
}


ERRORS = "calibration errors (both cameras)"
PARAMS = (
    Param("task", "choice", tuple(TASKS)[0], "the point-to-line tasks stacked in (58): 2-DOF, P1 "
          "to L; 4-DOF, P1 and P2 to L; 6-DOF, P3 to M as well", choices=tuple(TASKS)),
    Param("gain", "float", 2.0, "the gain K of u = -K J^+ e", "1/s", 0.1, 5.0, 0.1),
    Param("line_tilt_deg", "float", 35.0, "the angle of L out of the plane through both "
          "optical centres and the pivot; 0: the singular configuration", "deg", 0.0, 60.0, 0.5,
          live=False, group="the line"),
    Param("focal_error_pct", "float", 0.0, "the believed focal lengths are this much longer",
          "%", -20.0, 20.0, 1.0, group=ERRORS),
    Param("principal_point_error_px", "float", 0.0, "the believed principal points are "
          "shifted this much along both image axes", "px", -30.0, 30.0, 1.0, group=ERRORS),
    Param("camera_rotation_error_deg", "float", 0.0, "the believed camera poses are turned "
          "this much (about a fixed axis of each camera)", "deg", 0.0, 5.0, 0.1, group=ERRORS),
    Param("camera_position_error_mm", "float", 0.0, "the believed camera centres are off "
          "this much (along the same axis)", "mm", 0.0, 50.0, 1.0, group=ERRORS),
    Param("noise_px", "float", 0.0, "std of the Gaussian noise on every measured pixel "
          "coordinate", "px", 0.0, 2.0, 0.05, group="measurement"),
    Param("seed", "int", 0, "seed of the pixel noise", "", 0, 2**31 - 1, 1, live=False,
          group="measurement"),
)  # fmt: skip

EQUATIONS = (
    Equation("57", r"e_{pl}^l = \left( \begin{bmatrix} u_1^l \\ v_1^l \\ \lambda "
             r"\end{bmatrix} \times \begin{bmatrix} u_2^l \\ v_2^l \\ \lambda \end{bmatrix} "
             r"\right) \cdot \begin{bmatrix} u^l \\ v^l \\ \lambda \end{bmatrix}",
             "zero exactly when the images of S1, S2 and P are colinear (left camera)"),
    Equation("58", r"e(f) = \begin{bmatrix} e_{pl}^l \\ e_{pl}^r \end{bmatrix}", "one "
             "point-to-line task in both cameras; tasks stack for 4 and 6 DOF"),
    Equation("59", r"J_{pl}^l = \left( \begin{bmatrix} u_1^l \\ v_1^l \\ \lambda "
             r"\end{bmatrix} \times \begin{bmatrix} u_2^l \\ v_2^l \\ \lambda \end{bmatrix} "
             r"\right)^T \begin{bmatrix} J_p^l(P) \\ 0 \end{bmatrix}", "J_p: (47) of P, "
             "carried to the tool's screw by the camera's screw transformation"),
    Equation("V-E", r"u = -K J^{+} e", "the resolved-rate law on the stacked errors"),
)  # fmt: skip


# --- the scene ---------------------------------------------------------------------------------
def make_rig(params=None) -> StereoRig:
    """The level verging rig, believed with the parameters' calibration errors (both cameras)."""
    rig = StereoRig.verging(RIG_CENTRE, RIG_LOOKS_AT, BASELINE_M)
    if params is None:
        return rig
    errors = dict(
        focal_error=params["focal_error_pct"] / 100.0,
        principal_point_error_px=params["principal_point_error_px"],
        position_error_mm=params["camera_position_error_mm"],
        rotation_error_deg=params["camera_rotation_error_deg"],
    )
    for i in range(2):
        rig = rig.replace_camera(i, rig[i].with_errors(**errors))
    return rig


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


# --- sensing and control -----------------------------------------------------------------------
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

    def distances_px(self, tasks) -> np.ndarray:
        """Each task's image distance in each camera [px, believed pixel size]: point to line."""
        out = []
        for task in tasks:
            for cam, tool, st in zip(self.rig.cameras, self.uv_tool, self.uv_station, strict=True):
                d = sv.image_line_distance(st[task.line[0]], st[task.line[1]], tool[task.point])
                out.append(d / cam.intrinsics_believed.pixel_size_m[0])
        return np.array(out)

    def jacobian(self, tasks) -> tuple[np.ndarray, np.ndarray]:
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


# --- the loop ----------------------------------------------------------------------------------
def _tool_world(loop: SceneLoop) -> np.ndarray:
    return geo.transform_points(loop.state["arm"].T_world_ee(), loop.state["P_ee"])


def _advance(loop: SceneLoop, dt: float) -> None:
    st, p = loop.state, loop.params
    tasks = TASKS[p["task"]]
    P = _tool_world(loop)
    sight = Sight(st["rig"], P, st["S"], p["noise_px"], st["rng"])
    if not sight.seen:
        loop.stop("a point left a camera's image")
        return
    J, e = sight.jacobian(tasks)
    u = -p["gain"] * np.linalg.pinv(J) @ e  # screw about the tip, base axes [m/s, rad/s]
    arm = st["arm"]
    T_ee_F = geo.inverse(arm.T_world_ee()) @ geo.make_pose(None, P[0])
    report = arm.apply(u, T_ee_F, dt)
    P = _tool_world(loop)
    after = Sight(st["rig"], P, st["S"], 0.0, st["rng"])
    dist_px = after.distances_px(tasks) if after.seen else np.full(2 * len(tasks), np.nan)
    s = np.linalg.svd(J, compute_uv=False)
    row = dict(
        rows=2 * len(tasks),  # of (58): which task this sample served
        image_px=float(np.max(dist_px)),
        sigma_ratio=float(s[-1] / s[0]),
        **{f"P{i + 1}_to_line_mm": 1e3 * _to_line_m(st["S"], P, i) for i in range(3)},
    )
    loop.record(**row)
    st["trail"] = (st["trail"] + [P[0]])[-TRAIL:]
    for i, cam in enumerate(st["rig"].cameras):
        st["trail_px"][i] = (st["trail_px"][i] + [cam.measure(P[:1])[0]])[-TRAIL:]
    if report.limited:
        st["limited"] = report
    if not after.seen:
        loop.stop("a point left a camera's image")
    elif row["image_px"] < TOLERANCE_PX:
        loop.stop("converged")


def _to_line_m(S, P, i: int) -> float:
    """Tool point i's 3D distance from its line: L (S1 S2) for P1 and P2, M (S3 S4) for P3."""
    A, B = (S[0], S[1]) if i < 2 else (S[2], S[3])
    return distance_to_line(P[i], A, B)


def build(params) -> SceneLoop:
    rig = make_rig(params)
    arm = PandaArm()
    P_ee = tool_points_ee(arm)
    S = stationing_points(rig, params["line_tilt_deg"], P_ee)
    for cam in rig.cameras:
        if not np.all(np.isfinite(cam.measure(S))):
            raise ParamError(f"a stationing point is outside {cam.name}'s image")
    loop = SceneLoop(params, _draw, _advance, period=PERIOD_S, run_steps=500)
    loop.state.update(
        rig=rig, arm=arm, P_ee=P_ee, S=S, rng=np.random.default_rng(params["seed"]),
        draw_rng=np.random.default_rng(), trail=[], trail_px=[[], []],
    )  # fmt: skip
    return loop


def configure(loop: SceneLoop, params) -> None:
    task_changed = params.get("task", loop.params["task"]) != loop.params["task"]
    loop.params.update(params)
    loop.state["rig"] = make_rig(loop.params)
    if task_changed and loop.converged:
        loop.stop_reason = None  # converged on the old task: Play goes on with the new one


# --- the view ----------------------------------------------------------------------------------
def _px_line(a_px, b_px) -> np.ndarray:
    """The homogeneous pixel line through two pixels."""
    return np.cross(np.append(a_px, 1.0), np.append(b_px, 1.0))


def _foot_px(a_px, b_px, p_px) -> np.ndarray:
    d = (b_px - a_px) / np.linalg.norm(b_px - a_px)
    return a_px + ((p_px - a_px) @ d) * d


def _image(loop: SceneLoop, sight: Sight, i: int) -> np.ndarray:
    """Camera i's picture: L through S1, S2 (red), M through S3, S4 (violet, 6 DOF), the tool
    (P1 green, P2 teal, P3 orange) with the perpendicular to its line (magenta), P1's trail,
    and the other camera's epipolar line of P1 (blue)."""
    rig, tasks = loop.state["rig"], TASKS[loop.params["task"]]
    cam = rig[i]
    w, h = cam.intrinsics.resolution_px
    img = np.full((h, w, 3), 245, np.uint8)
    tool, st = sight.px_tool[i], sight.px_station[i]
    draw_image_line(img, _px_line(st[0], st[1]), LINE_RED, 3)
    six = len(tasks) == 3
    if six:
        draw_image_line(img, _px_line(st[2], st[3]), LINE_M, 3)
    other = sight.px_tool[1 - i][0]  # on top: at the singular configuration it lies on L
    if np.all(np.isfinite(other)):
        draw_image_line(img, rig.fundamental(1 - i, i) @ np.append(other, 1.0), EPI_BLUE)
    trail = np.array(loop.state["trail_px"][i]).reshape(-1, 2)
    trail = trail[np.all(np.isfinite(trail), axis=1)]
    if len(trail) > 1:
        cv2.polylines(img, [np.round(trail).astype(np.int32)], False, TRAIL_GREEN, 1)
    for task in tasks:
        a, b, p = st[task.line[0]], st[task.line[1]], tool[task.point]
        q = _foot_px(a, b, p)
        cv2.line(img, tuple(np.round(p).astype(int)), tuple(np.round(q).astype(int)),
                 ERROR_MAGENTA, 1, cv2.LINE_AA)  # fmt: skip
    mid = (tool[0] + tool[1]) / 2.0
    for a, b in ((tool[0], tool[1]), (mid, tool[2])):
        cv2.line(img, tuple(np.round(a).astype(int)), tuple(np.round(b).astype(int)),
                 TOOL_GREY, 2, cv2.LINE_AA)  # fmt: skip
    draw_marks(img, st[:2], LINE_RED, "ring", 7.0)
    if six:
        draw_marks(img, st[2:], LINE_M, "ring", 7.0)
    for k, colour in enumerate(POINT_COLOURS):
        draw_marks(img, tool[k][None], colour, "dot", 4.5)
    for name, q in (("S1", st[0]), ("S2", st[1]), ("P1", tool[0]), ("P2", tool[1]),
                    ("P3", tool[2]), *((("S3", st[2]), ("S4", st[3])) if six else ())):  # fmt: skip
        cv2.putText(img, name, (int(q[0]) + 9, int(q[1]) - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.6,
                    (40, 40, 40), 2, cv2.LINE_AA)  # fmt: skip
    return img


def _readout(loop: SceneLoop, sight: Sight, P: np.ndarray) -> str:
    rig, S, tasks = loop.state["rig"], loop.state["S"], TASKS[loop.params["task"]]
    J, e = sight.jacobian(tasks)
    lam3 = np.tile([f**3 for f in sight.focals], len(tasks))  # per row of (58)
    s = np.linalg.svd(J, compute_uv=False)
    rank = int(np.sum(s > RANK_TOL_SEEN * s[0]))
    dist = sight.distances_px(tasks)
    rows = "\n".join(
        f"| P{t.point + 1} to {'L' if t.line == (0, 1) else 'M'} | {c + 1} | "
        f"{e[2 * j + c] / lam3[2 * j + c]:+.1e} | {dist[2 * j + c]:.3f} | "
        f"{1e3 * _to_line_m(S, P, t.point):.3f} |"
        for j, t in enumerate(tasks)
        for c in range(2)
    )
    angle = np.degrees(sv.plane_angle(rig[0].centre_world, rig[1].centre_world, S[0], S[1]))
    text = (
        f"**the errors (58)**, one triple product (57) per task and camera:\n\n"
        f"| task | cam | e / λ³ | image [px] | 3D [mm] |\n"
        f"|---|---|---|---|---|\n{rows}\n\n"
        f"**the Jacobian (59)** / λ³, {J.shape[0]}x6, for the tool screw "
        f"[Tx Ty Tz ωx ωy ωz] about the tip in base axes:\n\n"
        f"{markdown_matrix(J / lam3[:, None], 3, SCREW_COLUMNS)}\n\n"
        f"(rotations about the tip do not move it: P1's rows have no rotation part)\n\n"
        f"singular values / λ³: {', '.join(f'{x / lam3[0]:.2e}' for x in s)} — "
        f"**rank {rank}** of {J.shape[0]} (below 1e-6 of the largest counts as zero)\n\n"
        f"angle between the planes (C1, S1, S2) and (C2, S1, S2): **{angle:.2f}°**"
    )
    if angle < SINGULAR_DEG:
        text += (
            "\n\n**singular configuration**: S1, S2 and both optical centres lie in one plane. "
            "Both cameras measure only the distance to that plane: a point can sit on the "
            "image line in both images and still be off L. In that plane J has rank 1 (σ_min "
            f"/ σ_max = {s[-1] / s[0]:.1e} here; at rounding level with exact calibration, "
            "larger when the believed cameras' planes do not quite coincide)."
        )
    if loop.state.get("limited") is not None:
        text += "\n\nThe arm reached a joint or velocity limit on the way."
    return text


def _draw(loop: SceneLoop) -> View:
    st, p = loop.state, loop.params
    rig, S, tasks = st["rig"], st["S"], TASKS[p["task"]]
    P = _tool_world(loop)
    sight = Sight(rig, P, S, p["noise_px"], st["draw_rng"])
    six = len(tasks) == 3
    d = (S[0] - S[1]) / np.linalg.norm(S[0] - S[1])
    A, B = PIVOT - 0.45 * d, PIVOT + 0.35 * d
    fans = [
        Polyline(f"plane of {cam.name}", np.array([cam.centre_world, A, B, cam.centre_world]),
                 cam.color, 0.002)
        for cam in rig.cameras
    ]  # fmt: skip
    lines = [
        Polyline("line L", np.array([A, B]), LINE_RED, 0.005),
        *fans,
        Polyline("rod", P[:2], TOOL_GREY, 0.008),
        Polyline("crossbar", np.array([(P[0] + P[1]) / 2.0, P[2]]), TOOL_GREY, 0.006),
    ]
    if six:
        m = (S[3] - S[2]) / np.linalg.norm(S[3] - S[2])
        M_ends = np.array([S[2] - 0.1 * m, S[3] + 0.08 * m])
        lines.append(Polyline("line M", M_ends, LINE_M, 0.004))
    trail = np.array(st["trail"]).reshape(-1, 3)
    if len(trail) > 1:
        lines.append(Polyline("trail of P1", trail, TRAIL_GREEN, 0.002))
    if sight.seen:
        images = [_image(loop, sight, i) for i in range(2)]
        readout = _readout(loop, sight, P)
    else:
        images = [None, None]
        readout = "**a point is outside a camera's image**: the errors (58) are undefined."
    captions = [
        f"camera {i + 1}: L (red), the error (magenta), camera {2 - i}'s epipolar line of P1 (blue)"
        for i in range(2)
    ]
    frusta, panels = rig_views(rig, images, captions)
    t = np.array([r["t"] for r in loop.rows])
    pos = lambda key: np.array([max(r[key], 1e-9) for r in loop.rows])  # noqa: E731
    constrained = sorted({task.point for task in tasks})
    plots = [
        Plot("image distance to the line [px] (log)", t, (("max over rows", pos("image_px")),),
             log_y=True),
        Plot("3D distance to the line [mm] (log)", t,
             tuple((f"P{i + 1}", pos(f"P{i + 1}_to_line_mm"), POINT_COLOURS[i])
                   for i in constrained), log_y=True),
        Plot("σ_min / σ_max of J (log)", t, (("J", pos("sigma_ratio")),), log_y=True),
    ]  # fmt: skip
    last = loop.rows[-1] if loop.rows else None
    worst = max((last[f"P{i + 1}_to_line_mm"] for i in constrained), default=0.0) if last else 0
    names = ", ".join(f"P{i + 1}" for i in constrained)
    metric = (
        f"image {last['image_px']:.3f} px · 3D {worst:.3f} mm (worst of {names})"
        if last
        else "press Play"
    )
    return View(
        frames=[Frame("base", np.eye(4), 0.15, "0")],
        cameras=frusta,
        points=[PointSet(f"P{i + 1}", P[i][None], POINT_COLOURS[i], 0.014) for i in range(3)]
        + [PointSet("S1, S2", S[:2], LINE_RED, 0.016)]
        + ([PointSet("S3, S4", S[2:], LINE_M, 0.016)] if six else []),
        lines=lines,
        arm_q=st["arm"].q.copy(),
        images=panels,
        plots=plots,
        readout=readout,
        metric=metric,
    )


# --- guided steps ------------------------------------------------------------------------------
def _done(loop, task: str) -> bool:
    """Converged on ``task`` itself (the last sample was taken with its rows)."""
    last = loop.rows[-1] if loop.rows else {}
    return (loop.params["task"] == task and loop.converged
            and last.get("rows") == 2 * len(TASKS[task]))  # fmt: skip


def _calibration_off(p) -> bool:
    return any(abs(p[k]) > 1e-9 for k in ("focal_error_pct", "principal_point_error_px",
                                          "camera_rotation_error_deg",
                                          "camera_position_error_mm"))  # fmt: skip


STEPS = (
    Step(
        "Colinear in both images",
        "The task is P1 (the rod's tip, green) on the line L through S1 and S2 (red). In each "
        "image it reads: the image of P1 on the image line through those of S1 and S2. Three "
        "image points are colinear when the vectors [u, v, λ] from the optical centre are "
        "coplanar, when their triple product (57) is zero. The magenta segment is the error "
        "each camera sees.",
        "Press Play (task = 2-DOF): both magenta segments shrink to nothing, and the 3D distance "
        "of P1 from L falls below 0.01 mm.",
        lambda loop, p: _done(loop, tuple(TASKS)[0]),
    ),
    Step(
        "Two planes make a line",
        "Why both images? Each camera's centre and L span a plane (the thin triangles in the "
        "3D view, in the camera's colour): zero error in one image only puts P1 in that "
        "plane. Two planes meet in L. The errors are computed from pixels alone, and "
        "colinearity survives a wrong focal length or principal point: the goal does not "
        "depend on the calibration; only the path does (J uses it). The planes' angle (in "
        "the readout) says how sharply they meet: with noise_px > 0, P1 wanders off L by "
        "about the noise's size over the sine of that angle.",
        "Open the calibration errors folder, set e.g. a 10 % focal error and a 3° camera "
        "rotation, then Reset and Play: P1 still ends on L to a few µm.",
        lambda loop, p: _calibration_off(p) and loop.converged,
    ),
    Step(
        "Four degrees of freedom",
        "Stack a second task, P2 (teal) to the same L: four rows in (58), and J (59) has rank "
        "4. The rod lies along the line; sliding along it and turning about it stay free.",
        "Set task = 4-DOF and play: both tool points reach L.",
        lambda loop, p: _done(loop, tuple(TASKS)[1]),
    ),
    Step(
        "A rigid positioning",
        "A third task, P3 (the crossbar, orange) to a second line M through S3 and S4 (violet), "
        "fixes the slide and the turn: six rows, rank 6, one pose.",
        "Set task = 6-DOF and play: the tool comes to rest with all three points on their lines.",
        lambda loop, p: _done(loop, tuple(TASKS)[2]),
    ),
    Step(
        "The singular configuration",
        "Turn L into a plane that holds both optical centres: then both cameras' planes are "
        "that one plane, and in each image L lies on the other camera's epipolar line of P1 "
        "(blue). The two rows of (58) measure the same thing: in that plane J has rank 1 "
        "(σ_min / σ_max in the readout and the plot falls to about 1e-7 with exact "
        "calibration; calibration errors blur it) and moving P1 within the plane is not "
        "observed.",
        "Set line_tilt_deg = 0 (the line folder) and play task 2-DOF: the image errors go to "
        "zero, yet P1 stops centimetres from L.",
        lambda loop, p: p["line_tilt_deg"] == 0.0 and _done(loop, tuple(TASKS)[0]),
    ),
)


# --- checks ------------------------------------------------------------------------------------
DEFAULTS = {p.name: p.default for p in PARAMS}
ERRORS_SET = dict(focal_error_pct=10.0, principal_point_error_px=15.0,
                  camera_rotation_error_deg=3.0, camera_position_error_mm=30.0)  # fmt: skip


def _goal_points(rig: StereoRig, tilt_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """(tool points at the rigid goal, stationing points) for the line tilted ``tilt_deg``."""
    P_ee = tool_points_ee(PandaArm())
    S = stationing_points(rig, tilt_deg, P_ee)
    return geo.transform_points(goal_pose(line_direction(rig, tilt_deg), P_ee), P_ee), S


def check_jacobian() -> CheckResult:
    """(59) stacked for 2, 4 and 6 DOF against a central difference of (58) under the tool's
    screw about the tip, at 10 random tool poses near the start, for 3 random screws each."""
    rig, rng, h = make_rig(), np.random.default_rng(7), 1e-6
    P_goal, S = _goal_points(rig, DEFAULTS["line_tilt_deg"])
    worst = 0.0
    for _ in range(10):
        xi = np.concatenate([rng.uniform(-0.05, 0.05, 3), rng.uniform(-0.2, 0.2, 3)])
        P = geo.transform_points(geo.exp_screw(xi, 1.0), P_goal)
        for tasks in TASKS.values():
            J, _ = Sight(rig, P, S, 0.0, rng).jacobian(tasks)
            for _ in range(3):
                u = rng.normal(size=6) * [0.1, 0.1, 0.1, 1.0, 1.0, 1.0]
                moved = [
                    P[0] + geo.transform_points(geo.exp_screw(u, s), P - P[0]) for s in (h, -h)
                ]
                e = [Sight(rig, M, S, 0.0, rng).jacobian(tasks)[1] for M in moved]
                fd = (e[0] - e[1]) / (2 * h)
                worst = max(worst, float(np.abs(J @ u - fd).max() / np.abs(fd).max()))
    return CheckResult(worst < 1e-6, f"10 poses x 3 tasks x 3 screws: |J u - finite difference| <= "
                                     f"{worst:.1e} of the largest rate")  # fmt: skip


def check_calibration_free() -> CheckResult:
    """With wrong focal lengths, principal points and camera poses, (57) from the pixels still
    vanishes on L (to rounding) and not 1 mm off it; and every task servoes to its lines."""
    rig, rng = make_rig(ERRORS_SET), np.random.default_rng(8)
    _, S = _goal_points(rig, DEFAULTS["line_tilt_deg"])
    on, off = [], []
    for s in rng.uniform(-0.2, 0.3, 20):
        P = np.tile(S[1] + s * (S[0] - S[1]), (3, 1))
        n = np.cross(S[0] - S[1], rng.normal(size=3))
        for X, out in ((P, on), (P + 1e-3 * n / np.linalg.norm(n), off)):
            out.append(np.abs(Sight(rig, X, S, 0.0, rng).jacobian(TASKS[tuple(TASKS)[0]])[1]).max())
    ratio = max(on) / min(off)
    parts, ok = [f"|e| on L / |e| 1 mm off L <= {ratio:.1e}"], ratio < 1e-9
    for task, tasks in TASKS.items():
        loop = build(LESSON.resolve({"task": task, **ERRORS_SET})).run()
        dist = max(loop.rows[-1][f"P{t.point + 1}_to_line_mm"] for t in tasks)
        ok &= loop.converged and dist < 0.01
        parts.append(f"{task}: {dist * 1e3:.1f} µm at t = {loop.t:.2f} s")
    return CheckResult(ok, "; ".join(parts))


def _ranks(tilt_deg: float) -> tuple[list[int], list[float]]:
    rig = make_rig()
    P, S = _goal_points(rig, tilt_deg)
    ranks, ratios = [], []
    for tasks in TASKS.values():
        J, _ = Sight(rig, P, S, 0.0, np.random.default_rng()).jacobian(tasks)
        s = np.linalg.svd(J, compute_uv=False)
        ranks.append(int(np.sum(s > RANK_TOL * s[0])))
        ratios.append(float(s[-1] / s[0]))
    return ranks, ratios


def check_singular_rank() -> CheckResult:
    """At the goal, J has full rank 2, 4, 6; with L in a plane with both optical centres it has
    rank 1, 2, 4, and a motion of P1 in that plane, across L, is not seen (J's null space);
    sigma_min / sigma_max of the 2-DOF J falls steadily as L turns into that plane."""
    rig = make_rig()
    full, _ = _ranks(DEFAULTS["line_tilt_deg"])
    singular, _ = _ranks(0.0)
    tilts = (20.0, 10.0, 5.0, 2.0, 1.0, 0.5)
    ratios = [_ranks(a)[1][0] for a in tilts]
    P, S = _goal_points(rig, 0.0)
    J, _ = Sight(rig, P, S, 0.0, np.random.default_rng()).jacobian(TASKS[tuple(TASKS)[0]])
    C1, C2 = rig[0].centre_world, rig[1].centre_world
    d = (S[0] - S[1]) / np.linalg.norm(S[0] - S[1])
    n = np.cross(C2 - C1, S[0] - C1)
    n /= np.linalg.norm(n)
    across = np.cross(n, d)  # in the plane, across L
    unseen = np.linalg.norm(J[:, :3] @ across) / np.linalg.norm(J[:, :3] @ n)
    angle = sv.plane_angle(C1, C2, S[0], S[1])
    ok = (full == [2, 4, 6] and singular == [1, 2, 4] and unseen < 1e-9 and angle < 1e-12
          and all(a > b for a, b in zip(ratios[:-1], ratios[1:], strict=True)))  # fmt: skip
    return CheckResult(ok, f"ranks {full} at {DEFAULTS['line_tilt_deg']:.0f}°, {singular} at 0°"
                           f"; across L in the plane: {unseen:.1e} of a push out of it; planes "
                           f"{np.degrees(angle):.1e}°; 2-DOF σ ratio at {tilts}°: "
                           + ", ".join(f"{r:.1e}" for r in ratios))  # fmt: skip


def check_singular_run() -> CheckResult:
    """At the singular configuration the images are satisfied with P1 off L; 2° away, not."""
    singular = build(LESSON.resolve({"line_tilt_deg": 0.0})).run()
    near = build(LESSON.resolve({"line_tilt_deg": 2.0})).run()
    d0, d2 = (r.rows[-1]["P1_to_line_mm"] for r in (singular, near))
    ok = singular.converged and d0 > 10.0 and near.converged and d2 < 0.01
    return CheckResult(ok, f"tilt 0°: image {singular.rows[-1]['image_px']:.1e} px, P1 "
                           f"{d0:.1f} mm from L; tilt 2°: {d2 * 1e3:.1f} µm")  # fmt: skip


CHECKS = (
    Check("jacobian-59", "(59) stacked for 2, 4 and 6 DOF is the derivative of (58)",
          check_jacobian),
    Check("calibration-free", "with camera calibration errors the errors vanish on the line "
          "and every task converges onto its lines (image error zero, 3D below 0.01 mm)",
          check_calibration_free),
    Check("singular-rank", "the Jacobian loses rank when L is coplanar with both optical "
          "centres; the motion across L in that plane is unobserved", check_singular_rank),
    Check("singular-run", "at the singular configuration zero image error leaves P1 off L",
          check_singular_run),
)  # fmt: skip

LESSON = Lesson(
    id=ID,
    section="V-E-2",
    title="Stereo point to line",
    summary="Two fixed cameras put tool points on lines by triple products (57)-(59): the "
    "goal is exact whatever the calibration, 2, 4 or 6 DOF by stacking, and singular when the "
    "line is coplanar with both optical centres.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((1.45, 0.75, 1.25), (0.55, -0.3, 0.7)),
)
