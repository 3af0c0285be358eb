"""Lesson 2c-projection: perspective, scaled orthographic and affine cameras (II-C, eqs 16-18).

One box, seen three ways. Perspective (16) is the real camera; scaled orthography (17) uses one
scale ``s = lambda / z_bar`` for the whole box (``z_bar`` = depth of the box's centroid); the
affine camera (18) is fitted by linear least squares to the perspective images of a small
calibration cube of 27 points around a *fit point* on the box's depth axis. Everything is in
the camera frame (x right, y down, z forward) and on the image plane in metres; errors are
converted to pixels for the student.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np

from app.core import geometry as geo
from app.core.camera import (
    AffineFit,
    AffineProjection,
    Camera,
    Intrinsics,
    ScaledOrthographicProjection,
    fit_affine,
    perspective_linearization,
)
from app.course.lesson import Check, CheckResult, Equation, Lesson, Param, Step
from app.course.scene_loop import SceneLoop
from app.course.view import CameraView, Frame, ImagePanel, Plot, PointSet, Polyline, View
from app.imaging.marks import draw_message

ID = "2c-projection"

BOX_SIZE_M = (0.2, 0.15)  # width (camera x) and height (camera y) of the box [m]
DEPTH_MAX_M = 1.0  # the largest box depth the student can set [m]
NEAR_M = 0.05  # every box corner and calibration point must be this far in front [m]
PATCH_STEPS = (-0.5, 0.0, 0.5)  # the calibration cube: 3 x 3 x 3 points, side patch_m
SWEEP_SAMPLES = 41  # samples of the plots
INTRINSICS = Intrinsics()  # lambda = 8 mm, 10 um pixels: 800 px focal length, 640 x 480

# T_world_cam: the camera 0.6 m above the floor, looking along world +x (z_cam -> +x_world,
# x_cam -> -y_world, y_cam -> -z_world).
T_WORLD_CAM = geo.make_pose(
    np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]), [-0.2, 0.0, 0.6]
)

# Colours (RGB).
PERSPECTIVE_RGB = (40, 110, 220)  # blue
ORTHO_RGB = (235, 130, 20)  # orange
AFFINE_RGB = (30, 160, 70)  # green
FAINT_RGB = (175, 195, 230)  # the perspective image under the other two
ERROR_RGB = (220, 40, 40)  # red: model minus perspective
BOX_RGB = (70, 70, 70)
BACKGROUND_RGB = (250, 250, 247)
WARNING_RGB = (255, 80, 80)  # light red on draw_message's dark box
SHIFT = 4  # fractional bits of OpenCV's sub-pixel drawing
SUB = 1 << SHIFT

# The 12 edges of the box; corners 0-3 are the front face, 4-7 the back face.
EDGES = ((0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4)) + tuple(
    (i, i + 4) for i in range(4)
)

PARAMS = (
    Param(
        "distance_m",
        "float",
        1.0,
        "depth of the box's centroid z_bar in the camera frame (its distance from the camera)",
        "m",
        0.2,
        5.0,
        0.05,
    ),
    Param(
        "depth_m",
        "float",
        0.4,
        "extent of the box along the optical axis: its depth spread",
        "m",
        0.0,
        DEPTH_MAX_M,
        0.01,
    ),
    Param(
        "offset_x_m",
        "float",
        0.2,
        "sideways offset of the box's centre from the optical axis (camera x, to the right)",
        "m",
        -0.5,
        0.5,
        0.01,
    ),
    Param(
        "offset_y_m",
        "float",
        0.12,
        "offset of the box's centre from the optical axis along camera y (down)",
        "m",
        -0.4,
        0.4,
        0.01,
    ),
    Param(
        "fit_at",
        "float",
        0.0,
        "where the affine model is fitted, on the box's depth axis: -1 front face, "
        "0 centroid, +1 back face",
        "",
        -1.0,
        1.0,
        0.05,
    ),
    Param(
        "patch_m",
        "float",
        0.05,
        "side of the calibration cube of 27 points around the fit point: its 3D points and "
        "their images are the correspondences of the regression",
        "m",
        0.005,
        1.0,
        0.005,
    ),
    Param(
        "data",
        "choice",
        "perspective",
        "which camera images the calibration points: the real (perspective) one, or an "
        "ideal scaled-orthographic one (exactly affine data)",
        choices=("perspective", "orthographic"),
    ),
    Param("overlay", "bool", True, "draw the perspective image faintly under the other two"),
)

EQUATIONS = (
    Equation(
        "16",
        r"\pi(x,y,z) = \begin{bmatrix} u \\ v \end{bmatrix} = "
        r"\frac{\lambda}{z}\begin{bmatrix} x \\ y \end{bmatrix}",
        "perspective projection: the real camera",
    ),
    Equation(
        "17",
        r"\begin{bmatrix} u \\ v \end{bmatrix} = s \begin{bmatrix} x \\ y \end{bmatrix},"
        r" \qquad s = \frac{\lambda}{\bar z}",
        "scaled orthographic projection; here the fixed scale s uses the depth z̄ of the "
        "box's centroid",
    ),
    Equation(
        "18",
        r"\begin{bmatrix} u \\ v \end{bmatrix} = A\,P + c",
        "affine projection: A is any 2x3 matrix and c any 2-vector; (17) is the case "
        "A = s [I | 0], c = 0",
    ),
    Equation(
        "18'",
        r"\min_{A, c} \sum_{i} \left| A P_i + c - p_i \right|^2",
        "A and c by linear regression from correspondences P_i -> p_i (least squares)",
    ),
    Equation(
        "16'",
        r"A_0 = \frac{\lambda}{z_0}\begin{bmatrix} 1 & 0 & -\frac{x_0}{z_0} \\ "
        r"0 & 1 & -\frac{y_0}{z_0} \end{bmatrix}, \qquad c_0 = \pi(P_0)",
        "the first-order Taylor expansion of (16) at the fit point P0: the affine camera "
        "the regression approaches as the calibration cube shrinks",
    ),
)


# --- the geometry ------------------------------------------------------------------------


def box_corners(params) -> np.ndarray:
    """The 8 corners (8,3) [m] of the box in the camera frame; 0-3 front face, 4-7 back."""
    w, h = BOX_SIZE_M
    d = params["depth_m"]
    centre = np.array([params["offset_x_m"], params["offset_y_m"], params["distance_m"]])
    face = np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) / 2.0
    front = np.c_[face, np.full(4, -d / 2.0)]
    back = np.c_[face, np.full(4, d / 2.0)]
    return centre + np.vstack([front, back])


def fit_point(params) -> np.ndarray:
    """The fit point P0 (3,) [m] on the box's depth axis, ``fit_at`` half-depths from the centre."""
    return np.array(
        [
            params["offset_x_m"],
            params["offset_y_m"],
            params["distance_m"] + params["fit_at"] * params["depth_m"] / 2.0,
        ]
    )


def calibration_points(params) -> np.ndarray:
    """The 27 points (27,3) [m] of the calibration cube of side ``patch_m`` around P0."""
    grid = np.array([(a, b, c) for a in PATCH_STEPS for b in PATCH_STEPS for c in PATCH_STEPS])
    return fit_point(params) + params["patch_m"] * grid


def _error_px(uv_model: np.ndarray, uv_true: np.ndarray) -> np.ndarray:
    """Distances (N,) [px] between two sets of image-plane points (N,2) [m]."""
    d = (uv_model - uv_true) / np.asarray(INTRINSICS.pixel_size_m)
    return np.sqrt(np.sum(d * d, axis=1))


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(values**2)))


@dataclass
class Analysis:
    """The three models for one setting of the parameters, and their errors."""

    params: dict

    @cached_property
    def corners(self) -> np.ndarray:
        return box_corners(self.params)

    @cached_property
    def patch(self) -> np.ndarray:
        return calibration_points(self.params)

    @cached_property
    def P0(self) -> np.ndarray:
        return fit_point(self.params)

    @cached_property
    def nearest_m(self) -> float:
        """The smallest depth of a corner or calibration point [m]."""
        return float(min(self.corners[:, 2].min(), self.patch[:, 2].min()))

    @property
    def ok(self) -> bool:
        return self.nearest_m >= NEAR_M

    @property
    def problem(self) -> str:
        """Why the models cannot be compared ("" if they can)."""
        if self.ok:
            return ""
        return (
            f"the box or the calibration cube comes within {100 * NEAR_M:.0f} cm of the camera "
            f"(nearest point at z = {self.nearest_m:.2f} m): increase distance_m or reduce "
            "depth_m / patch_m"
        )

    @cached_property
    def ortho(self) -> ScaledOrthographicProjection:
        """Eq (17) with the reference depth of the box's centroid."""
        return ScaledOrthographicProjection.about_centroid(self.corners)

    @property
    def data_model(self) -> ScaledOrthographicProjection | None:
        """The camera that images the calibration points (None: perspective)."""
        return self.ortho if self.params["data"] == "orthographic" else None

    @cached_property
    def fit(self) -> AffineFit:
        """Eq (18) fitted to the calibration cube's correspondences (perspective or ortho)."""
        return fit_affine(self.patch, project_uv(self.patch, self.data_model))

    @cached_property
    def taylor(self) -> AffineProjection:
        return perspective_linearization(self.P0, INTRINSICS.focal_m)

    def uv(self, model, points: np.ndarray | None = None) -> np.ndarray:
        """Image-plane points (N,2) [m] of the box corners (or ``points``) by ``model``."""
        return project_uv(self.corners if points is None else points, model)

    def errors_px(self, model, points: np.ndarray | None = None) -> np.ndarray:
        """Per point distance [px] between ``model`` and perspective (16)."""
        return _error_px(self.uv(model, points), self.uv(None, points))

    def metrics(self) -> dict:
        """The numbers of this setting (NaN where the models cannot be compared)."""
        return dict(self._metrics)

    @cached_property
    def _metrics(self) -> dict:
        d, z_bar = self.params["depth_m"], self.params["distance_m"]
        out = {"depth_ratio": d / z_bar, "nearest_m": self.nearest_m}
        names = (
            "ortho_rms_px",
            "ortho_max_px",
            "affine_rms_px",
            "affine_max_px",
            "affine_front_rms_px",
            "affine_back_rms_px",
            "affine_at_fit_px",
            "taylor_rms_px",
            "taylor_max_px",
            "fit_residual_px",
            "fit_vs_taylor",
        )
        if not self.ok:
            return {**out, **dict.fromkeys(names, float("nan")), "fit_rank": 0}
        ortho = self.errors_px(self.ortho)
        affine = self.errors_px(self.fit.model)
        taylor = self.errors_px(self.taylor)
        A_taylor = self.taylor.A
        residual = self.fit.residuals_m / np.asarray(INTRINSICS.pixel_size_m)
        values = (
            _rms(ortho),
            float(ortho.max()),
            _rms(affine),
            float(affine.max()),
            _rms(affine[:4]),
            _rms(affine[4:]),
            float(self.errors_px(self.fit.model, self.P0[None])[0]),
            _rms(taylor),
            float(taylor.max()),
            float(np.sqrt(np.mean(np.sum(residual**2, axis=1)))),
            float(np.linalg.norm(self.fit.model.A - A_taylor) / np.linalg.norm(A_taylor)),
        )
        return {**out, **dict(zip(names, values, strict=True)), "fit_rank": self.fit.rank}


def project_uv(points: np.ndarray, model=None) -> np.ndarray:
    """Image-plane points (N,2) [m] of ``points`` (N,3) by ``model`` (None: perspective)."""
    camera = Camera(INTRINSICS) if model is None else Camera(INTRINSICS, model)
    return camera.project(points).uv


def depth_sweep(params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """RMS errors [px] of (17) and of the fitted (18) as the box depth goes from 0 to its
    maximum at the current distance: (depth / distance, ortho, affine), valid settings only."""
    ratio, ortho, affine = [], [], []
    for d in np.linspace(0.0, DEPTH_MAX_M, SWEEP_SAMPLES):
        a = Analysis({**params, "depth_m": float(d)})
        if a.ok:
            ratio.append(d / params["distance_m"])
            ortho.append(_rms(a.errors_px(a.ortho)))
            affine.append(_rms(a.errors_px(a.fit.model)))
    return np.array(ratio), np.array(ortho), np.array(affine)


def axis_sweep(analysis: Analysis) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Errors [px] of each model at points on the box's depth axis, against their signed
    distance z - z0 [m] from the fit point (within the box's depth, at least +-5 cm)."""
    p = analysis.params
    half = max(p["depth_m"] / 2.0, 0.05)
    centre_z = p["distance_m"]
    z = np.linspace(centre_z - half, centre_z + half, SWEEP_SAMPLES)
    z = z[z >= NEAR_M]
    points = np.c_[np.full_like(z, p["offset_x_m"]), np.full_like(z, p["offset_y_m"]), z]
    series = {
        "scaled orthographic (17)": analysis.errors_px(analysis.ortho, points),
        "affine fit (18)": analysis.errors_px(analysis.fit.model, points),
        "Taylor at P0": analysis.errors_px(analysis.taylor, points),
    }
    return z - analysis.P0[2], series


def analysis(loop: SceneLoop) -> Analysis:
    """The analysis of the loop's current parameters (computed once per setting)."""
    key = tuple(sorted(loop.params.items()))
    if loop.state.get("key") != key:
        loop.state["key"] = key
        loop.state["analysis"] = Analysis(dict(loop.params))
        loop.state.pop("view", None)
    return loop.state["analysis"]


# --- drawing -----------------------------------------------------------------------------


def _pt(p: np.ndarray) -> tuple[int, int]:
    return (int(round(p[0] * SUB)), int(round(p[1] * SUB)))


def _draw_box(image, px: np.ndarray, color, thickness: int) -> None:
    for i, j in EDGES:
        cv2.line(image, _pt(px[i]), _pt(px[j]), color, thickness, cv2.LINE_AA, SHIFT)


def _text(image, lines: list[tuple[str, tuple[int, int, int]]]) -> None:
    font = cv2.FONT_HERSHEY_SIMPLEX
    for i, (line, color) in enumerate(lines):
        cv2.putText(image, line, (12, 36 + 36 * i), font, 0.95, color, 2, cv2.LINE_AA)


def _canvas() -> np.ndarray:
    w, h = INTRINSICS.resolution_px
    image = np.empty((h, w, 3), np.uint8)
    image[:] = BACKGROUND_RGB
    cx, cy = INTRINSICS.principal_point_px
    grey = (215, 215, 215)
    cv2.line(image, (int(cx) - 12, int(cy)), (int(cx) + 12, int(cy)), grey, 1, cv2.LINE_AA)
    cv2.line(image, (int(cx), int(cy) - 12), (int(cx), int(cy) + 12), grey, 1, cv2.LINE_AA)
    return image


def panel_images(a: Analysis) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The perspective, scaled-orthographic and affine images (RGB, 640 x 480)."""
    images = [_canvas() for _ in range(3)]
    if not a.ok:
        for image in images:
            draw_message(image, a.problem, WARNING_RGB, max_lines=6)
        return tuple(images)
    to_px = INTRINSICS.image_to_px
    persp = to_px(a.uv(None))
    m = a.metrics()
    _draw_box(images[0], persp, PERSPECTIVE_RGB, 2)
    _text(images[0], [("perspective (16)", PERSPECTIVE_RGB)])
    for image, model, color, title in (
        (images[1], a.ortho, ORTHO_RGB, f"scaled orthographic (17): {m['ortho_rms_px']:.2f} px"),
        (images[2], a.fit.model, AFFINE_RGB, f"affine fit (18): {m['affine_rms_px']:.2f} px"),
    ):
        if a.params["overlay"]:
            _draw_box(image, persp, FAINT_RGB, 2)
        px = to_px(a.uv(model))
        _draw_box(image, px, color, 2)
        for p, q in zip(persp, px, strict=True):
            cv2.line(image, _pt(p), _pt(q), ERROR_RGB, 1, cv2.LINE_AA, SHIFT)
        _text(image, [(title, color), ("RMS error at the corners", (90, 90, 90))])
    measured = a.data_model  # the calibration points as the regression saw them
    for p in to_px(a.uv(measured, a.patch)):
        cv2.circle(images[2], _pt(p), 2 * SUB, AFFINE_RGB, -1, cv2.LINE_AA, SHIFT)
    p0 = to_px(a.uv(measured, a.P0[None]))[0]
    cv2.drawMarker(images[2], (int(p0[0]), int(p0[1])), (0, 90, 30), cv2.MARKER_CROSS, 16, 2)
    return tuple(images)


def _matrix_rows(A: np.ndarray, c: np.ndarray) -> list[str]:
    """Rows of [A | c] in mm/m and mm, 4 decimals (no "-0.0000")."""

    def num(v: float) -> str:
        return f"{round(1e3 * float(v), 4) + 0.0:8.4f}"

    return [" ".join(num(v) for v in A[i]) + f"  | {num(c[i])}" for i in range(2)]


def readout(a: Analysis) -> str:
    """The markdown under the images (numbers and literal text only)."""
    if not a.ok:
        return f"**Cannot compare the models:** {a.problem}."
    m = a.metrics()
    s = a.ortho.scale(INTRINSICS.focal_m)
    fit = a.fit
    rows = [
        "| model vs perspective (16) | RMS [px] | max [px] |",
        "|---|---|---|",
        f"| scaled orthographic (17), s = λ/z̄ = {1e3 * s:.3f} mm/m "
        f"| {m['ortho_rms_px']:.3f} | {m['ortho_max_px']:.3f} |",
        f"| affine (18), fitted | {m['affine_rms_px']:.3f} | {m['affine_max_px']:.3f} |",
        f"| Taylor expansion of (16) at P0 | {m['taylor_rms_px']:.3f} | {m['taylor_max_px']:.3f} |",
    ]
    rank = "" if fit.unique else f" (rank {fit.rank} < 4: A is not unique)"
    text = "\n".join(rows)
    text += (
        f"\n\ndepth spread / distance = {m['depth_ratio']:.3f}; fit point "
        f"P0 = ({a.P0[0]:.3f}, {a.P0[1]:.3f}, {a.P0[2]:.3f}) m; regression on "
        f"{len(a.patch)} {a.params['data']} correspondences{rank}: residual "
        f"{m['fit_residual_px']:.2e} px RMS; front / back face error "
        f"{m['affine_front_rms_px']:.2f} / {m['affine_back_rms_px']:.2f} px; "
        f"|A - A0| / |A0| = {m['fit_vs_taylor']:.1e}\n\n"
    )
    block = ["fitted [A | c]   (A in mm/m, c in mm)"] + _matrix_rows(fit.model.A, fit.model.c)
    block += ["Taylor [A0 | c0] at P0"] + _matrix_rows(a.taylor.A, a.taylor.c)
    return text + "```\n" + "\n".join(block) + "\n```"


def _world(points_cam: np.ndarray) -> np.ndarray:
    return geo.transform_points(T_WORLD_CAM, points_cam)


def draw(loop: SceneLoop) -> View:
    """The view: the box and camera in 3D, the three images, the readout and two plots."""
    a = analysis(loop)
    if "view" in loop.state:
        return loop.state["view"]
    images = panel_images(a)
    corners_w = _world(a.corners)
    lines = [
        Polyline(f"box edge {n}", corners_w[[i, j]], BOX_RGB, 0.004)
        for n, (i, j) in enumerate(EDGES)
    ]
    z_bar = a.ortho.reference_depth_m
    dropped = np.c_[a.corners[:, :2], np.full(8, z_bar)]
    dropped_w = _world(dropped)
    lines += [
        Polyline(f"orthographic drop {i}", np.array([corners_w[i], dropped_w[i]]), ORTHO_RGB)
        for i in range(8)
    ]
    lines.append(Polyline("plane z = z_bar", dropped_w[[0, 1, 2, 3, 0]], ORTHO_RGB, 0.002))
    centre_w = T_WORLD_CAM[:3, 3]
    lines += [
        Polyline(f"perspective ray {i}", np.array([centre_w, corners_w[i]]), FAINT_RGB, 0.002)
        for i in range(8)
    ]
    points = [
        PointSet("calibration cube", _world(a.patch), AFFINE_RGB, 0.012),
        PointSet("fit point P0", _world(a.P0[None]), (0, 90, 30), 0.03),
        PointSet("centroid (depth z_bar)", _world(a.corners.mean(axis=0)[None]), ORTHO_RGB, 0.03),
    ]
    camera = CameraView(
        "camera", T_WORLD_CAM, INTRINSICS.fov_y_rad, INTRINSICS.aspect, PERSPECTIVE_RGB, images[0]
    )
    m = a.metrics()
    view = View(
        frames=[Frame("camera frame", T_WORLD_CAM, 0.1)],
        cameras=[camera],
        points=points,
        lines=lines,
        images=[
            ImagePanel("perspective", images[0], "perspective (16)"),
            ImagePanel("scaled orthographic", images[1], "scaled orthographic (17)"),
            ImagePanel("affine", images[2], "affine (18), fitted by regression"),
        ],
        plots=_plots(a),
        readout=readout(a),
        metric=(
            f"RMS error vs perspective: orthographic {m['ortho_rms_px']:.2f} px, "
            f"affine {m['affine_rms_px']:.2f} px"
            if a.ok
            else "the box reaches the camera: no comparison"
        ),
    )
    loop.state["view"] = view
    return view


def _plots(a: Analysis) -> list[Plot]:
    ratio, ortho, affine = depth_sweep(a.params)
    plots = []
    if len(ratio) > 1:
        plots.append(
            Plot(
                "RMS error vs perspective [px] as the depth spread grows",
                ratio,
                (("scaled orthographic (17)", ortho), ("affine fit (18)", affine)),
                x_label="depth spread / distance",
            )
        )
    if a.ok:
        z, series = axis_sweep(a)
        if len(z) > 1:
            plots.append(
                Plot(
                    "error [px] on the box's depth axis, against the distance from P0",
                    z,
                    tuple(series.items()),
                    x_label="z - z0 [m]",
                )
            )
    return plots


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
        "Three cameras, one box",
        "The blue panel is the real camera, **perspective (16)**: a point is divided by its "
        "own depth z, so the back face of the box looks smaller than the front. The orange "
        "panel is **scaled orthography (17)**: every point is first slid along the optical "
        "axis onto the plane z = z̄ through the box's centroid (orange lines in 3D), then "
        "projected; one scale s = λ/z̄ for all. The green panel is an **affine camera (18)** "
        "fitted to measurements. Red segments join each corner's model image to its true "
        "(perspective) image.",
        "Press Play, then drag distance_m and watch the three panels.",
        None,
    ),
    Step(
        "A flat box is imaged exactly",
        "Orthography is wrong only by how much the depths differ from z̄: the error of a corner "
        "at depth z is λ|(x, y)| |1/z - 1/z̄|. With no depth spread every point is at z̄ and "
        "(17) equals (16).",
        "Set depth_m = 0: the orthographic error drops to 0.000 px.",
        lambda loop, p: p["depth_m"] == 0.0 and _m(loop)["ortho_max_px"] < 1e-6,
    ),
    Step(
        "Far away, orthography is good enough",
        "What matters is the ratio depth spread / distance. The first plot (Plots tab) sweeps "
        "the depth at the current distance: the orthographic error grows with the ratio, "
        "steadily. Moving the box away shrinks the ratio.",
        "Set depth_m = 0.4 and distance_m = 4: the ratio is 0.1 and the orthographic RMS error "
        "falls below 3 px (it was 45 px at 1 m).",
        lambda loop, p: (
            p["depth_m"] >= 0.3 and p["distance_m"] >= 4.0 and _m(loop)["ortho_rms_px"] < 3.0
        ),
    ),
    Step(
        "Fitting an affine camera by regression",
        "The green dots are a calibration cube of 27 points around the fit point P0. Their 3D "
        "positions and their measured images give 54 linear equations in the 8 numbers of A "
        "and c: least squares solves them (the readout shows [A | c] and the residual). If the "
        "camera really is affine, the fit is exact.",
        "Set distance_m = 1 again, then data = orthographic: the calibration points are now "
        "imaged by (17), the residual falls to about 1e-13 px and A becomes s [I | 0] "
        "(8 mm/m on the diagonal).",
        lambda loop, p: p["data"] == "orthographic" and _m(loop)["fit_residual_px"] < 1e-9,
    ),
    Step(
        "The best linear approximation near P0",
        "Back on perspective data, a small cube gives A close to A0, the first-order Taylor "
        "expansion of (16) at P0 (readout, and eq 16' in Equations): the regression finds the "
        "tangent of perspective. Near P0 it is very good; its error grows with the distance "
        "from P0 (second plot: inside the small cube the fit and the tangent agree to a "
        "fraction of a pixel).",
        "Set data = perspective, depth_m = 0.4 and fit_at = -1: the fit moves to the front "
        "face, whose error becomes much smaller than the back face's.",
        lambda loop, p: (
            p["data"] == "perspective"
            and p["fit_at"] <= -0.9
            and p["depth_m"] >= 0.2
            and _m(loop)["affine_front_rms_px"] < 0.5 * _m(loop)["affine_back_rms_px"]
        ),
    ),
    Step(
        "Affine sees where the box is, orthography does not",
        "Scaled orthography ignores where the box is: its A has no third column. The affine "
        "camera's third column, -λx0/z0² (and -λy0/z0²), makes a point slide sideways in the "
        "image as it moves in depth, as it does in perspective off the axis. On the axis the "
        "two linear models are the same.",
        "Set fit_at = 0, offset_x_m = 0 and offset_y_m = 0: both errors are 21.2 px. Then set "
        "offset_x_m = 0.5: the orthographic error quadruples (88 px), the affine one grows "
        "only to 27 px.",
        lambda loop, p: (
            abs(p["offset_x_m"]) >= 0.45
            and _m(loop)["affine_rms_px"] < 0.5 * _m(loop)["ortho_rms_px"]
        ),
    ),
    Step(
        "A bigger calibration cube",
        "No affine camera can follow perspective over the whole box: what is left is the "
        "curvature of (16). With a cube as big as the box, the regression no longer reproduces "
        "the tangent at P0: it spreads the error over the volume and lowers the worst corner, at "
        "the cost of exactness at P0, as a calibration from points spread over the workspace "
        "does. (A cube much bigger than the box, patch_m = 1, fits points the box does not "
        "have, and is worse.)",
        "Set patch_m = 0.4: the largest corner error drops by about a third (from 34 px to "
        "25 px with the box where it started), while the error at P0 rises from a fraction of "
        "a pixel to several pixels.",
        lambda loop, p: (
            p["patch_m"] >= 0.3
            and _m(loop)["affine_max_px"] < 0.85 * _m(loop)["taylor_max_px"]
            and _m(loop)["affine_at_fit_px"] > 1.0
        ),
    ),
)


# --- checks ------------------------------------------------------------------------------


def _metrics(**over) -> dict:
    return LESSON.run(**over).metrics()


def _strictly_increasing(values) -> bool:
    return bool(np.all(np.diff(np.asarray(values)) > 0))


def _closed_form_ortho_px(params) -> np.ndarray:
    """Per corner error of (17) against (16), written out: lambda |(x, y)| |1/z - 1/z_bar|."""
    P = box_corners(params)
    z_bar = params["distance_m"]
    err_m = INTRINSICS.focal_m * np.linalg.norm(P[:, :2], axis=1) * np.abs(1 / P[:, 2] - 1 / z_bar)
    return err_m / INTRINSICS.pixel_size_m[0]


def check_ortho_monotone() -> CheckResult:
    base = LESSON.defaults()
    distances = np.linspace(0.8, 5.0, 15)
    by_distance = [_metrics(distance_m=float(z)) for z in distances]
    depths = np.linspace(0.0, DEPTH_MAX_M, 11)
    by_depth = [_metrics(depth_m=float(d)) for d in depths]
    far_rms = [m["ortho_rms_px"] for m in by_distance]
    deep_rms = [m["ortho_rms_px"] for m in by_depth]
    deep_max = [m["ortho_max_px"] for m in by_depth]
    closed = max(
        abs(float(_closed_form_ortho_px({**base, "depth_m": float(d)}).max()) - m["ortho_max_px"])
        for d, m in zip(depths, by_depth, strict=True)
    )
    ok = (
        _strictly_increasing(far_rms[::-1])
        and _strictly_increasing(deep_rms)
        and _strictly_increasing(deep_max)
        and deep_max[0] < 1e-9
        and closed < 1e-9
    )
    return CheckResult(
        ok,
        f"RMS error of (17) at depth 0.4 m: {far_rms[0]:.2f} px at 0.8 m -> {far_rms[-1]:.3f} "
        f"px at 5 m, strictly decreasing over {len(distances)} distances; at 1 m over depths "
        f"0..1 m: {deep_rms[0]:.1e} -> {deep_rms[-1]:.2f} px, strictly increasing (ratio "
        f"0 -> 1); max error vs the closed form lambda|(x,y)||1/z - 1/z_bar|: {closed:.1e} px",
    )


def check_affine_exact() -> CheckResult:
    settings = (
        {},
        {"offset_x_m": -0.4, "fit_at": -1.0},
        {"patch_m": 0.8, "distance_m": 2.5, "depth_m": 1.0},
    )
    worst_residual, worst_A, worst_image, ranks = 0.0, 0.0, 0.0, []
    for over in settings:
        params = LESSON.resolve({**over, "data": "orthographic"})
        a = Analysis(params)
        m = a.metrics()
        expected = a.ortho.as_affine(INTRINSICS.focal_m)
        worst_residual = max(worst_residual, m["fit_residual_px"])
        scale = np.abs(expected.A).max()
        dA = np.abs(a.fit.model.A - expected.A).max() / scale
        dc = np.abs(a.fit.model.c - expected.c).max() / INTRINSICS.focal_m
        worst_A = max(worst_A, dA, dc)
        worst_image = max(worst_image, abs(m["affine_max_px"] - m["ortho_max_px"]))
        ranks.append(m["fit_rank"])
    perspective = _metrics()
    ok = (
        worst_residual < 1e-10
        and worst_A < 1e-12
        and worst_image < 1e-9
        and ranks == [4] * len(settings)
        and perspective["fit_residual_px"] > 1e-4
    )
    return CheckResult(
        ok,
        f"on scaled-orthographic (affine) data in {len(settings)} settings: residual "
        f"<= {worst_residual:.1e} px, fitted [A | c] = [s I | 0] to {worst_A:.1e} relative, "
        f"image = (17) to {worst_image:.1e} px, rank {ranks}; on perspective data the "
        f"residual is {perspective['fit_residual_px']:.2e} px (not affine)",
    )


def check_affine_local() -> CheckResult:
    patches = (0.16, 0.08, 0.04, 0.02, 0.01)  # [m]
    runs = [_metrics(patch_m=h) for h in patches]
    gaps = np.array([m["fit_vs_taylor"] for m in runs])
    at_p0 = np.array([m["affine_at_fit_px"] for m in runs])
    gap_order = np.log2(gaps[:-1] / gaps[1:])
    p0_order = np.log2(at_p0[:-1] / at_p0[1:])
    a = Analysis(LESSON.defaults())
    taylor_at_p0 = float(a.errors_px(a.taylor, a.P0[None])[0])
    z, series = axis_sweep(a)
    affine = series["affine fit (18)"]
    ortho = series["scaled orthographic (17)"]
    tangent = series["Taylor at P0"]
    i0 = int(np.argmin(np.abs(z)))
    after, before = z >= a.params["patch_m"] / 2, z <= -a.params["patch_m"] / 2  # off the cube
    grows = (
        _strictly_increasing(tangent[i0:])
        and _strictly_increasing(tangent[: i0 + 1][::-1])
        and _strictly_increasing(affine[after])
        and _strictly_increasing(affine[before][::-1])
    )
    inside = float(affine[~after & ~before].max())
    near = (np.abs(z) <= 0.011) & (np.abs(z) > 1e-9)  # within 1 cm of P0, P0 itself excluded
    ratio = float(affine[near].max() / ortho[near].min())
    ok = (
        bool(np.all((gap_order > 1.8) & (gap_order < 2.2)))
        and bool(np.all((p0_order > 1.8) & (p0_order < 2.2)))
        and gaps[-1] < 1e-4
        and taylor_at_p0 < 1e-9
        and grows
        and ratio < 0.1
    )
    return CheckResult(
        ok,
        f"cubes of {patches[0]} -> {patches[-1]} m: |A - A0| / |A0| {gaps[0]:.1e} -> "
        f"{gaps[-1]:.1e} and error at P0 {at_p0[0]:.1e} -> {at_p0[-1]:.1e} px, both of order "
        f"{min(gap_order.min(), p0_order.min()):.2f}-{max(gap_order.max(), p0_order.max()):.2f} "
        f"(2: the fit tends to the Taylor expansion, whose error at P0 is {taylor_at_p0:.0e} "
        f"px); on the depth axis the Taylor error grows monotonically from 0 at P0, the 5 cm "
        f"fit's stays <= {inside:.3f} px inside its cube and grows monotonically outside it to "
        f"{affine[0]:.2f} / {affine[-1]:.2f} px; within 1 cm of P0 it is at most "
        f"{100 * ratio:.1f} % of the orthographic error",
    )


CHECKS = (
    Check(
        "orthographic-error-monotone",
        "the scaled-orthographic error shrinks monotonically as depth spread / distance "
        "shrinks, to zero for a flat box, and equals its closed form",
        check_ortho_monotone,
    ),
    Check(
        "affine-fit-exact-on-affine-data",
        "the least-squares affine fit reproduces an affine camera exactly (residual ~1e-13 px, "
        "A = s [I | 0])",
        check_affine_exact,
    ),
    Check(
        "affine-fit-best-near-fit-point",
        "the affine fit is the best linear approximation near the fit point: it tends to the "
        "first-order Taylor expansion of (16) there and its error grows away from it",
        check_affine_local,
    ),
)

LESSON = Lesson(
    id=ID,
    section="II-C",
    title="Camera projection models",
    summary="One box imaged by perspective (16), scaled orthography (17) and an affine camera "
    "(18) fitted by linear regression: where the linear models hold and where they fail.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
)
