"""Lesson 5a-image-jacobian: the image Jacobian of a point, seen (V-A, V-B, eqs 37-48).

One point P = (x, y, z) in the camera frame (x right, y down, z forward) and its 2x6 Jacobian
(47), live as numbers; each column drawn as the image-plane velocity field that a unit motion
along that degree of freedom causes over the whole image (a plane of points at the point's
depth z); ``n_points`` points stacked into the (2n x 6) Jacobian (48), its size and rank.
The sign convention (app/core/features.py): (47) is a point moving with screw (T, Omega) before a
fixed camera; a camera moving with screw v among static points sees them move with -v.
"""

from __future__ import annotations

from functools import cached_property, lru_cache

import cv2
import numpy as np

from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.core.features import StackedJacobian, jacobian_camera_motion, jacobian_point_motion
from app.core.jacobian_fields import COLUMN_NAMES, column_fields, image_grid
from app.course.lesson import Check, CheckResult, Equation, Lesson, Param, Step
from app.course.scene_loop import SceneLoop
from app.course.view import CameraView, Frame, ImagePanel, PointSet, View

ID = "5a-image-jacobian"

INTRINSICS = Intrinsics()  # lambda = 8 mm, 10 um pixels: 800 px focal length, 640 x 480
GRID = (12, 9)  # arrows across x 'down' the image of one field
DISPLAY_S = 0.05  # an arrow is the image displacement in 0.05 s of a unit motion [s]
MOTIONS = ("point (47)", "camera")
COLUMNS = ("all six",) + COLUMN_NAMES
# Where the extra points of the stack (48) sit, relative to the main point: [du, dv] [px], dz [m].
EXTRA_OFFSETS = np.array(
    [
        [-200.0, -120.0, 0.1],
        [180.0, -100.0, -0.05],
        [20.0, 150.0, 0.2],
        [-150.0, 100.0, -0.1],
        [200.0, 140.0, 0.15],
    ]
)
# T_world_cam: the camera 0.5 m above the floor, looking along world +x (z_cam -> +x_world,
# x_cam -> -y_world, y_cam -> -z_world).
T_WORLD_CAM = geo.make_pose(
    np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]), [0.0, 0.0, 0.5]
)

BACKGROUND_RGB = (250, 250, 247)
ARROW_RGB = (40, 110, 220)  # blue: the field
POINT_RGB = (220, 40, 40)  # red: the main point and its velocity
STACK_RGB = (30, 160, 70)  # green: the other stacked points
TEXT_RGB = (60, 60, 60)

PARAMS = (
    Param(
        "u_px",
        "float",
        400.0,
        "the point's image column (pixels from the left)",
        "px",
        0.0,
        float(INTRINSICS.resolution_px[0] - 1),
        1.0,
    ),
    Param(
        "v_px",
        "float",
        200.0,
        "the point's image row (pixels from the top)",
        "px",
        0.0,
        float(INTRINSICS.resolution_px[1] - 1),
        1.0,
    ),
    Param(
        "z_m",
        "float",
        1.0,
        "the point's depth z in the camera frame (along the optical axis); the fields are drawn "
        "for a plane of points at this depth; the image point stays where it is",
        "m",
        0.2,
        5.0,
        0.05,
    ),
    Param(
        "motion",
        "choice",
        MOTIONS[0],
        "who moves: the point with screw (T, Omega) before a fixed camera (47), or the camera "
        "with screw v among static points (the negative of (47))",
        choices=MOTIONS,
    ),
    Param(
        "column",
        "choice",
        COLUMNS[0],
        "which column of the Jacobian to draw as a velocity field (all six: a 2 x 3 mosaic)",
        choices=COLUMNS,
    ),
    Param(
        "n_points",
        "int",
        1,
        "how many points k/2 are stacked into the Jacobian (48)",
        "",
        1,
        1 + len(EXTRA_OFFSETS),
        1,
    ),
)

EQUATIONS = (
    Equation(
        "37",
        r"\dot{f} = J_v(r)\,\dot{r}",
        "the image Jacobian maps the velocity of the task (a screw) to the feature velocity",
    ),
    Equation(
        "38",
        r"J_v(r) = \frac{\partial f}{\partial r}",
        "a k x m matrix: k features, m degrees of freedom of the task",
    ),
    Equation(
        "39",
        r"\dot{P} = \Omega \times P + T",
        "the velocity of a point P moving with screw (T, Omega), in the camera frame",
    ),
    Equation(
        "16",
        r"u = \frac{\lambda x}{z}, \qquad v = \frac{\lambda y}{z}",
        "perspective projection (u, v on the image plane, in metres)",
    ),
    Equation(
        "43",
        r"\dot{u} = \lambda \frac{z \dot{x} - x \dot{z}}{z^2}",
        "the quotient rule; with (40)-(42) it gives (44) and (46)",
    ),
    Equation(
        "47",
        r"\begin{bmatrix} \dot{u} \\ \dot{v} \end{bmatrix} = \begin{bmatrix} "
        r"\frac{\lambda}{z} & 0 & -\frac{u}{z} & -\frac{u v}{\lambda} & "
        r"\frac{\lambda^2 + u^2}{\lambda} & -v \\ 0 & \frac{\lambda}{z} & -\frac{v}{z} & "
        r"\frac{-\lambda^2 - v^2}{\lambda} & \frac{u v}{\lambda} & u \end{bmatrix}"
        r"\begin{bmatrix} T \\ \Omega \end{bmatrix}",
        "the Jacobian of one point moving with screw (T, Omega) before a fixed camera; a camera "
        "moving with screw v among static points: (T, Omega) = -v",
    ),
    Equation(
        "48",
        r"\begin{bmatrix} \dot{u}_1 \\ \dot{v}_1 \\ \vdots \\ \dot{u}_{k/2} \\ \dot{v}_{k/2} "
        r"\end{bmatrix} = \begin{bmatrix} J_1 \\ \vdots \\ J_{k/2} \end{bmatrix}"
        r"\begin{bmatrix} T \\ \Omega \end{bmatrix}",
        "k/2 points: stack their 2 x 6 Jacobians (47), each with its own depth z_i",
    ),
)


# --- the numbers -------------------------------------------------------------------------


def points_cam(params) -> np.ndarray:
    """The ``n_points`` points (n,3) [m] in the camera frame; the first is seen at pixel
    (u_px, v_px) with depth z_m, the others at fixed pixel and depth offsets from it."""
    main = np.array([params["u_px"], params["v_px"], params["z_m"]])
    pxz = np.vstack([main, main + EXTRA_OFFSETS[: params["n_points"] - 1]])
    uv = INTRINSICS.px_to_image(pxz[:, :2])
    return np.c_[uv * pxz[:, 2:3] / INTRINSICS.focal_m, pxz[:, 2]]


def sign(params) -> float:
    """+1 for a moving point (47), -1 for a moving camera."""
    return 1.0 if params["motion"] == MOTIONS[0] else -1.0


class Analysis:
    """The Jacobians of one setting of the parameters."""

    def __init__(self, params):
        self.params = dict(params)

    @cached_property
    def points(self) -> np.ndarray:
        return points_cam(self.params)

    @cached_property
    def uv(self) -> np.ndarray:
        """Image-plane points (n,2) [m] by (16)."""
        P = self.points
        return INTRINSICS.focal_m * P[:, :2] / P[:, 2:3]

    @cached_property
    def J(self) -> np.ndarray:
        """The main point's 2x6 Jacobian (47) (negated for a moving camera)."""
        return self.stacked[:2]

    @cached_property
    def stacked(self) -> np.ndarray:
        """The stacked (2n x 6) Jacobian (48)."""
        jac = jacobian_point_motion if sign(self.params) > 0 else jacobian_camera_motion
        return jac(self.uv, self.points[:, 2], INTRINSICS.focal_m)

    @cached_property
    def singular_values(self) -> np.ndarray:
        return np.linalg.svd(self.stacked, compute_uv=False)

    @cached_property
    def rank(self) -> int:
        return int(np.linalg.matrix_rank(self.stacked))

    @cached_property
    def in_image(self) -> np.ndarray:
        return INTRINSICS.in_image(INTRINSICS.image_to_px(self.uv))

    def metrics(self) -> dict:
        J = self.J
        return {
            "u_mm": 1e3 * float(self.uv[0, 0]),
            "v_mm": 1e3 * float(self.uv[0, 1]),
            "z_m": float(self.points[0, 2]),
            "lambda_over_z": float(J[0, 0]),
            "J_rows": float(self.stacked.shape[0]),
            "rank": float(self.rank),
            "sigma_min": float(self.singular_values[-1]),
            "sign": sign(self.params),
        }


@lru_cache(maxsize=8)
def _analysis(setting: tuple) -> Analysis:
    return Analysis(dict(setting))


def analysis(loop: SceneLoop) -> Analysis:
    """The analysis of the loop's current parameters (one per setting, cached)."""
    return _analysis(tuple(sorted(loop.params.items())))


# --- drawing -----------------------------------------------------------------------------

SHIFT = 4  # fractional bits of OpenCV's sub-pixel drawing
SUB = 1 << SHIFT


def _pt(p) -> tuple[int, int]:
    return (int(round(p[0] * SUB)), int(round(p[1] * SUB)))


def _arrow(image, start, end, color, thickness=1) -> None:
    length = float(np.hypot(*(np.asarray(end) - start)))
    tip = min(0.3, 6.0 / length) if length > 1e-9 else 0.0
    cv2.arrowedLine(image, _pt(start), _pt(end), color, thickness, cv2.LINE_AA, SHIFT, tip)


def field_image(a: Analysis, column: int, scale: float = 1.0) -> np.ndarray:
    """Column ``column`` of the Jacobian as a velocity field (RGB, 640 x 480 times ``scale``):
    arrows are the image displacement in DISPLAY_S of a unit motion, for points at depth z."""
    w, h = INTRINSICS.resolution_px
    W, H = int(round(w * scale)), int(round(h * scale))
    image = np.empty((H, W, 3), np.uint8)
    image[:] = BACKGROUND_RGB
    half = np.asarray(INTRINSICS.resolution_px) * np.asarray(INTRINSICS.pixel_size_m) / 2.0
    grid = image_grid(half[0], half[1], *GRID)
    fields = column_fields(grid, a.points[0, 2], INTRINSICS.focal_m, sign(a.params))
    px_per_m = 1.0 / np.asarray(INTRINSICS.pixel_size_m)
    starts = INTRINSICS.image_to_px(grid) * scale
    ends = starts + fields[column] * DISPLAY_S * px_per_m * scale
    for s, e in zip(starts, ends, strict=True):
        _arrow(image, s, e, ARROW_RGB)
    cx, cy = np.asarray(INTRINSICS.principal_point_px) * scale
    cv2.drawMarker(image, (int(cx), int(cy)), (190, 190, 190), cv2.MARKER_CROSS, 14, 1)
    px = INTRINSICS.image_to_px(a.uv) * scale
    for i in range(1, len(px)):
        if a.in_image[i]:
            cv2.circle(image, _pt(px[i]), 4 * SUB, STACK_RGB, -1, cv2.LINE_AA, SHIFT)
    if a.in_image[0]:
        end = px[0] + a.J[:, column] * DISPLAY_S * px_per_m * scale
        _arrow(image, px[0], end, POINT_RGB, 2)
        cv2.circle(image, _pt(px[0]), 5 * SUB, POINT_RGB, -1, cv2.LINE_AA, SHIFT)
    label = f"column {COLUMN_NAMES[column]}"
    font, font_scale = cv2.FONT_HERSHEY_SIMPLEX, 0.9 * max(scale, 0.6)
    (tw, th), _ = cv2.getTextSize(label, font, font_scale, 2)
    cv2.rectangle(image, (4, 4), (16 + tw, 14 + th), BACKGROUND_RGB, -1)
    cv2.putText(image, label, (10, 8 + th), font, font_scale, TEXT_RGB, 2, cv2.LINE_AA)
    cv2.rectangle(image, (0, 0), (W - 1, H - 1), (200, 200, 200), 1)
    return image


def mosaic(a: Analysis) -> np.ndarray:
    """The six fields as a 2 x 3 mosaic (translations on top, rotations below)."""
    tiles = [field_image(a, j, 0.5) for j in range(6)]
    return np.vstack([np.hstack(tiles[:3]), np.hstack(tiles[3:])])


def _num(value: float) -> str:
    return f"{round(float(value), 3) + 0.0:9.3f}"


def readout(a: Analysis) -> str:
    """The markdown under the images (numbers and literal text only)."""
    J_mm = 1e3 * a.J  # [mm/s on the image plane] per [m/s] or [rad/s]
    who = (
        "the point moves with screw (T, Ω) before a fixed camera: eq (47)"
        if sign(a.params) > 0
        else "the camera moves with screw v = (T, Ω) among static points: J = -(47)"
    )
    u, v = 1e3 * a.uv[0]
    head = (
        f"**P = ({a.points[0, 0]:.3f}, {a.points[0, 1]:.3f}, {a.points[0, 2]:.3f}) m**, "
        f"u = {u:.3f} mm, v = {v:.3f} mm (pixel ({INTRINSICS.image_to_px(a.uv[0])[0]:.1f}, "
        f"{INTRINSICS.image_to_px(a.uv[0])[1]:.1f})); {who}.\n\n"
    )
    outside = int(np.sum(~a.in_image))
    if outside:
        verb = "lies" if outside == 1 else "lie"
        head += f"{outside} of the stacked points {verb} outside the image (not drawn).\n\n"
    lines = []
    for cols, unit in ((slice(0, 3), "per m/s"), (slice(3, 6), "per rad/s")):
        names = COLUMN_NAMES[cols]
        lines.append(" " + "".join(f"{c:>9}" for c in names) + f"   [mm/s {unit}]")
        for name, row in zip(("u", "v"), J_mm[:, cols], strict=True):
            lines.append(name + "".join(_num(x) for x in row))
    lines.append(f"J[u, Tx] = ±λ/z = {1e3 * a.J[0, 0]:+.3f} mm per m")
    n = a.stacked.shape[0] // 2
    sv = ", ".join(f"{1e3 * s:.3g}" for s in a.singular_values)
    stack = (
        "\n\nThe translation columns carry 1/z, the rotation columns do not depend on z."
        f"\n\n**Stack (48)** of k/2 = {n} point{'s' if n > 1 else ''}: J is {2 * n} x 6, "
        f"rank {a.rank} (at most min(k, 6) = {min(2 * n, 6)}); singular values (mixed units, "
        f"mm/s per m/s and per rad/s): {sv}"
    )
    if a.rank < 6:
        stack += f"; {6 - a.rank} direction(s) of motion leave every image point still"
    return head + "```\n" + "\n".join(lines) + "\n```" + stack


def draw(loop: SceneLoop) -> View:
    """The camera and points in 3D, the field image(s), the Jacobian in the readout."""
    a = analysis(loop)
    if loop.state.get("drawn") is a:
        return loop.state["view"]
    column = loop.params["column"]
    if column == COLUMNS[0]:
        image = mosaic(a)
        caption = "the six columns of J as image velocity fields (top: T, bottom: Ω)"
    else:
        j = COLUMN_NAMES.index(column)
        image = field_image(a, j)
        caption = f"column {column} of J as an image velocity field"
    caption += (
        f"; arrows: image motion in {DISPLAY_S} s of 1 m/s or 1 rad/s, points at "
        f"z = {a.points[0, 2]:.2f} m"
    )
    P_w = geo.transform_points(T_WORLD_CAM, a.points)
    points = [PointSet("point P", P_w[:1], POINT_RGB, 0.03)]
    if len(P_w) > 1:
        points.append(PointSet("stacked points", P_w[1:], STACK_RGB, 0.025))
    m = a.metrics()
    view = View(
        frames=[Frame("camera frame", T_WORLD_CAM, 0.1, "camera")],
        cameras=[
            CameraView("camera", T_WORLD_CAM, INTRINSICS.fov_y_rad, INTRINSICS.aspect, ARROW_RGB)
        ],
        points=points,
        images=[ImagePanel("jacobian fields", image, caption)],
        readout=readout(a),
        metric=f"J[u, Tx] = ±λ/z = {1e3 * m['lambda_over_z']:+.3f} mm/m; "
        f"stacked J {int(m['J_rows'])} x 6, "
        f"rank {int(m['rank'])}",
    )
    loop.state["drawn"], loop.state["view"] = a, view
    return view


# --- the loop ----------------------------------------------------------------------------


def _m(loop) -> dict:
    """The numbers of the current setting (the record's row, the headless metrics)."""
    return analysis(loop).metrics()


def build(params) -> SceneLoop:
    """A scene the student changes: nothing moves by itself (no run controls)."""
    return SceneLoop(params, draw, period=0.1, measure=_m)


def configure(loop: SceneLoop, params) -> None:
    """Every parameter is live: the next view uses the new values."""
    loop.configure(params)


# --- guided steps ------------------------------------------------------------------------


STEPS = (
    Step(
        "One point, twelve numbers",
        "The red dot is the image of the point P = (x, y, z). If P moves with a screw "
        "(T, Ω) — T in m/s, Ω in rad/s, in the camera frame — its image moves with "
        "(u̇, v̇) = J (T, Ω): **J is the 2 x 6 image Jacobian (47)**, shown in the readout. "
        "Its entries depend on where the point is in the image (u, v) and on its depth z.",
        "Set u_px = 560: the point is 240 px right of the centre, u = 2.4 mm; the Tz and "
        "rotation columns change, λ/z does not.",
        lambda loop, p: p["u_px"] >= 560 and _m(loop)["u_mm"] >= 2.4 - 1e-9,
    ),
    Step(
        "Each column is a flow over the image",
        "Column j of J is what a unit motion along one degree of freedom does to an image "
        "point. Drawn at every point of the image, it is a **velocity field**. Tx and Ty "
        "shift the whole image; Tz contracts it toward the centre (the point moves away); "
        "wx and wy shift it with a bend at the edges; wz turns it about the centre.",
        "Set column = Tz and look at the field: arrows point to the image centre, longest at "
        "the edges (-u/z, -v/z).",
        lambda loop, p: p["column"] == "Tz",
    ),
    Step(
        "Translation needs depth",
        "The translation columns carry 1/z: the same 1 m/s moves a far point's image less. "
        "The rotation columns have no z at all. This is why IBVS needs an estimate of the "
        "depth of each point (Section V-F).",
        "Set column = all six and z_m = 2: the top row (T) of arrows halves, the bottom row "
        "(Ω) stays; J[u, Tx] = λ/z reads +4.000 mm per m and the rotation columns of J keep "
        "their values.",
        lambda loop, p: p["z_m"] >= 2.0 and abs(_m(loop)["lambda_over_z"]) <= 0.004 + 1e-12,
    ),
    Step(
        "Who moves? The sign",
        "Eq (47) is a **point moving** with screw (T, Ω) before a **fixed** camera. An "
        "eye-in-hand camera moving with screw v among static points sees each point move "
        "with (T, Ω) = -v: its Jacobian is **-(47)**. Use the wrong one as a camera "
        "velocity and the servo moves the wrong way.",
        "Set motion = camera: every arrow flips and every number of J changes sign.",
        lambda loop, p: p["motion"] == "camera" and _m(loop)["lambda_over_z"] < 0.0,
    ),
    Step(
        "Stacking points (48)",
        "k/2 points give k equations: stack their 2 x 6 Jacobians, each with its own depth. "
        "One point gives rank 2 (four motions leave it still), two give rank 4, three "
        "points in general position give rank 6: every camera motion changes the image.",
        "Set n_points = 3: the readout's stack line says J is 6 x 6 with rank 6 (the "
        "matrix above stays the first point's 2 x 6).",
        lambda loop, p: p["n_points"] == 3 and _m(loop)["rank"] == 6,
    ),
)


# --- checks ------------------------------------------------------------------------------

FD_STEP_S = 1e-4  # central difference step [s] of unit screws
CHECK_POINTS_M = np.array(
    [[0.1, -0.05, 1.0], [-0.3, 0.2, 0.5], [0.4, 0.3, 2.5], [0.0, 0.0, 0.3], [-0.6, -0.4, 4.0]]
)


def _project(P: np.ndarray) -> np.ndarray:
    return INTRINSICS.focal_m * P[:2] / P[2]


def moving_point_velocity_fd(P: np.ndarray, screw: np.ndarray, h: float = FD_STEP_S) -> np.ndarray:
    """Image velocity [m/s] of point P moving rigidly with ``screw`` (T, Omega) in the camera
    frame (the exact motion exp(t screw) about the camera origin), by central difference."""
    fwd = geo.transform_points(geo.exp_screw(screw, h), P[None])[0]
    bwd = geo.transform_points(geo.exp_screw(screw, -h), P[None])[0]
    return (_project(fwd) - _project(bwd)) / (2.0 * h)


def moving_camera_velocity_fd(
    T_world_cam: np.ndarray, P_world: np.ndarray, v: np.ndarray, h: float = FD_STEP_S
) -> np.ndarray:
    """Image velocity [m/s] of a static world point seen by a camera moving with screw ``v``
    in its own frame (T_world_cam(t) = T_world_cam exp(t v), exact), by central difference."""

    def uv(t: float) -> np.ndarray:
        T = T_world_cam @ geo.exp_screw(v, t)
        return _project(geo.transform_points(geo.inverse(T), P_world[None])[0])

    return (uv(h) - uv(-h)) / (2.0 * h)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def check_finite_difference() -> CheckResult:
    lam = INTRINSICS.focal_m
    worst_point, worst_camera = 0.0, 0.0
    T_world_cam = geo.make_pose(geo.rotation_xyz(0.3, -0.2, 0.5), [0.2, -0.1, 0.4])
    for P in CHECK_POINTS_M:
        uv = _project(P)[None]
        J = jacobian_point_motion(uv, P[2:], lam)
        J_fd = np.column_stack([moving_point_velocity_fd(P, e) for e in np.eye(6)])
        worst_point = max(worst_point, _rel(J_fd, J))
        Jc = jacobian_camera_motion(uv, P[2:], lam)
        P_world = geo.transform_points(T_world_cam, P[None])[0]
        Jc_fd = np.column_stack(
            [moving_camera_velocity_fd(T_world_cam, P_world, e) for e in np.eye(6)]
        )
        worst_camera = max(worst_camera, _rel(Jc_fd, Jc))
    ok = worst_point < 1e-6 and worst_camera < 1e-6
    depths = ", ".join(f"{z:g}" for z in CHECK_POINTS_M[:, 2])
    return CheckResult(
        ok,
        f"{len(CHECK_POINTS_M)} points at depths {depths} m, all 6 columns by central "
        f"difference (h = {FD_STEP_S:g} s) of the exact motion: moving point vs (47) "
        f"{worst_point:.1e}, moving camera vs -(47) {worst_camera:.1e} relative (limit 1e-6)",
    )


def check_sign() -> CheckResult:
    lam = INTRINSICS.focal_m
    rng = np.random.default_rng(5)
    T_world_cam = geo.make_pose(geo.rotation_xyz(-0.4, 0.1, 0.2), [0.3, 0.2, 0.5])
    worst_minus, worst_plus_gap = 0.0, np.inf
    for P in CHECK_POINTS_M:
        uv = _project(P)[None]
        J = jacobian_point_motion(uv, P[2:], lam)
        P_world = geo.transform_points(T_world_cam, P[None])[0]
        for _ in range(4):
            v = rng.normal(size=6) * np.array([0.1, 0.1, 0.1, 0.3, 0.3, 0.3])
            seen = moving_camera_velocity_fd(T_world_cam, P_world, v)
            worst_minus = max(worst_minus, _rel(J @ -v, seen))
            worst_plus_gap = min(worst_plus_gap, _rel(J @ v, seen))
    # the lesson's own numbers flip with the choice
    a_point = Analysis(LESSON.defaults())
    a_cam = Analysis({**LESSON.defaults(), "motion": "camera"})
    flipped = float(np.abs(a_point.J + a_cam.J).max())
    ok = worst_minus < 1e-6 and worst_plus_gap > 1.0 and flipped == 0.0
    return CheckResult(
        ok,
        f"a camera moving with 20 random screws v among {len(CHECK_POINTS_M)} static points: "
        f"the image velocity equals J_point (-v) to {worst_minus:.1e} relative, and differs "
        f"from J_point (v) by at least {worst_plus_gap:.2f} times its size (the wrong sign); the "
        f"lesson's 'camera' Jacobian is -(47) exactly (max |sum| {flipped:g})",
    )


def check_stack_and_depth() -> CheckResult:
    lam = INTRINSICS.focal_m
    ranks = [Analysis(LESSON.resolve({"n_points": n})).rank for n in range(1, 5)]
    a = Analysis(LESSON.resolve({"n_points": 4}))
    blocks = np.vstack(
        [jacobian_point_motion(a.uv[i : i + 1], a.points[i, 2:], lam) for i in range(4)]
    )
    stack_err = float(np.abs(a.stacked - blocks).max())
    fast_err = float(np.abs(StackedJacobian(4, lam, 1.0)(a.uv, a.points[:, 2]) - blocks).max())
    uv = _project(CHECK_POINTS_M[0])[None]
    J1 = jacobian_point_motion(uv, np.array([1.0]), lam)
    J3 = jacobian_point_motion(uv, np.array([3.0]), lam)
    trans = float(np.abs(3.0 * J3[:, :3] - J1[:, :3]).max() / np.abs(J1[:, :3]).max())
    rot = float(np.abs(J3[:, 3:] - J1[:, 3:]).max())
    ok = ranks == [2, 4, 6, 6] and stack_err == 0.0 and fast_err < 1e-15 and trans < 1e-14
    ok = ok and rot == 0.0
    return CheckResult(
        ok,
        f"ranks of the stack (48) for 1-4 points: {ranks} (expected [2, 4, 6, 6]); stack = the "
        f"row pairs (47) exactly (max diff {stack_err:g}), StackedJacobian agrees to "
        f"{fast_err:.0e}; at depth 3 m vs 1 m the translation columns are 1/3 to {trans:.0e} "
        f"relative, the rotation columns unchanged (diff {rot:g})",
    )


CHECKS = (
    Check(
        "jacobian-equals-finite-difference",
        "the analytic Jacobian (47) equals a finite difference of the projection of the exact "
        "motion to 1e-6 relative, for moving points and (negated) for a moving camera, several "
        "points and depths",
        check_finite_difference,
    ),
    Check(
        "moving-camera-sign",
        "a camera moving with screw v sees a static point's image move with J_point (-v), not "
        "J_point (v)",
        check_sign,
    ),
    Check(
        "stacking-and-depth",
        "the stack (48) is the row pairs of (47), of rank min(k, 6) for points in general "
        "position; translation columns scale with 1/z, rotation columns do not depend on z",
        check_stack_and_depth,
    ),
)

LESSON = Lesson(
    id=ID,
    section="V-A, V-B",
    title="The image Jacobian of a point",
    summary="The 2 x 6 Jacobian (47) of one image point, live, each column drawn as an image "
    "velocity field; the sign for a moving camera; stacking k/2 points (48); the depth it needs.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((-1.2, -1.2, 1.3), (0.8, 0.0, 0.5)),
)
