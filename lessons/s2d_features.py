"""Lesson 2d-features: image feature parameters and the map F: T -> F (tutorial II-D, eq 19).

A fixed camera looks at a plate that carries a polygon, two dots P1 and P2, a circle and a
bar. Pose sliders move the plate in the camera frame; every feature parameter the tutorial
lists is computed twice, from geometry (the exact projection F(pose)) and by OpenCV from the
rendered image, and the two are compared against a tolerance derived from the rendering's
anti-aliasing (app.imaging.render_features.edge_bound_px) and the measuring methods' own biases
(app.core.feature_params.method_biases).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from app.core import feature_params as fp
from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.course.lesson import Check, CheckResult, Equation, Lesson, Param, Step
from app.course.scene_loop import SceneLoop
from app.course.view import (
    CameraView,
    Frame,
    ImagePanel,
    Plot,
    PointSet,
    Polyline,
    TexturedPlane,
    View,
)
from app.imaging.render_features import FeatureRenderer, draw_overlay, edge_bound_px

ID = "2d-features"
TARGET = fp.FeatureTarget()
INTRINSICS = Intrinsics()
POSE_NAMES = ("x", "y", "z", "rx", "ry", "rz")
DEFAULT_POSE = (0.0, 0.0, 0.6, 20.0, -25.0, 10.0)  # [m, m, m, deg, deg, deg]
# The camera is fixed in the world: 0.5 m up, looking along world +x (its y points down).
T_WORLD_CAM = geo.make_pose(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]),
                            [0.0, 0.0, 0.5])  # fmt: skip
PERIOD = 0.1  # [s] one image and one measurement per tick
SWEEP_STEPS = 120  # what a headless run of the sweep takes (12 s)
RAY_COLOR = (200, 30, 200)

_POSE_GROUP = "target pose in the camera frame (c x t; R = Rx Ry Rz)"
PARAMS = (
    Param("x", "float", DEFAULT_POSE[0], "x of the target's centre in the camera frame (right)",
          "m", -0.3, 0.3, 0.005, group=_POSE_GROUP),
    Param("y", "float", DEFAULT_POSE[1], "y of the target's centre in the camera frame (down)",
          "m", -0.3, 0.3, 0.005, group=_POSE_GROUP),
    Param("z", "float", DEFAULT_POSE[2], "depth of the target's centre along the optical axis",
          "m", 0.3, 2.0, 0.01, group=_POSE_GROUP),
    Param("rx", "float", DEFAULT_POSE[3], "rotation about x (tilts the plate up and down)",
          "deg", -60.0, 60.0, 1.0, group=_POSE_GROUP),
    Param("ry", "float", DEFAULT_POSE[4], "rotation about y (turns the plate left and right)",
          "deg", -60.0, 60.0, 1.0, group=_POSE_GROUP),
    Param("rz", "float", DEFAULT_POSE[5], "rotation about the plate's normal",
          "deg", -180.0, 180.0, 1.0, group=_POSE_GROUP),
    Param("supersample", "int", 4, "S: each pixel's colour is the ink coverage of S x S sample "
          "rays (anti-aliasing); 1 = one ray per pixel", "", 1, 8, 1, group="the image"),
    Param("noise", "float", 0.0, "std of the Gaussian noise added to each colour channel",
          "grey levels", 0.0, 10.0, 0.5, group="the image"),
    Param("motion", "choice", "still", "still: the pose of the sliders; sweep: the target "
          "rocks about that pose while the loop runs", choices=("still", "sweep"),
          group="motion"),
    Param("seed", "int", 0, "seed of the image noise", "", 0, 2**31 - 1, 1, live=False),
)  # fmt: skip

EQUATIONS = (
    Equation("16", r"\begin{bmatrix} u \\ v \end{bmatrix} = \frac{\lambda}{z}"
             r"\begin{bmatrix} x \\ y \end{bmatrix}",
             "perspective projection: the point features P1 and P2"),
    Equation("19", r"f = \begin{bmatrix} f_{1} & \cdots & f_{k} \end{bmatrix}^{T} \in "
             r"\mathcal{F} \subseteq \mathbb{R}^{k}, \qquad F: \mathcal{T} \rightarrow "
             r"\mathcal{F}", "the feature vector, and the map from the target's pose to it"),
    Equation("16, plane", r"\begin{bmatrix} x \\ y \\ 1 \end{bmatrix} \sim H "
             r"\begin{bmatrix} X \\ Y \\ 1 \end{bmatrix}, \qquad H = K \begin{bmatrix} r_{1} & "
             r"r_{2} & t \end{bmatrix}", "the image of the target plane is a homography: "
             "polygons stay polygons, circles become conics"),
    Equation("d, alpha", r"d_{12} = \| P_{2} - P_{1} \|, \qquad \alpha_{12} = "
             r"\mathrm{atan2}(y_{2} - y_{1}, x_{2} - x_{1})",
             "distance and orientation of the segment P1 P2"),
    Equation("moments", r"m_{pq} = \sum_{x,y} x^{p} y^{q} I(x,y), \quad x_{c} = "
             r"\frac{m_{10}}{m_{00}}, \quad \mu_{20} = \frac{m_{20}}{m_{00}} - x_{c}^{2}",
             "area m00, centroid, second-order central moments (mu11, mu02 alike); I is the "
             "ink coverage of each pixel"),
    Equation("ellipse", r"C = H^{-T} Q H^{-1}, \qquad Q = \begin{bmatrix} 1 & 0 & -c_{x} \\ "
             r"0 & 1 & -c_{y} \\ -c_{x} & -c_{y} & c_{x}^{2} + c_{y}^{2} - r^{2} "
             r"\end{bmatrix}", "the image of a circle (centre c, radius r) is the conic C: its "
             "centre is not the image of c"),
    Equation("line", r"x \cos\theta + y \sin\theta = \rho, \qquad 0 \le \theta < \pi",
             "the normal form of an image line, rho from the top-left pixel"),
)  # fmt: skip


# --- one image and its features ------------------------------------------------------------


@dataclass
class Shot:
    """One camera image of the target and everything measured and computed on it."""

    T_cam_target: np.ndarray
    image_bgr: np.ndarray  # the rendered image (no overlay)
    analytic: fp.Features  # F(pose): the projection of the known shapes
    measured: fp.Features  # OpenCV on the image
    difference: dict[str, float]  # [px] fp.discrepancies
    tolerance: dict[str, float]  # [px] fp.tolerances
    bias: dict[str, float]  # [px] fp.method_biases
    edge_px: float  # the rendering's edge bound [px]
    supersample: int  # S: S x S sample rays per pixel

    def worst_ratio(self) -> float:
        """The largest difference / tolerance (0 if nothing could be compared)."""
        return max((self.difference[k] / self.tolerance[k] for k in self.difference), default=0.0)


def pose_of(params, t: float = 0.0) -> np.ndarray:
    """``T_cam_target`` from the pose sliders, rocked about them at time t [s] when sweeping."""
    x, y, z, rx, ry, rz = (float(params[n]) for n in POSE_NAMES)
    if params.get("motion") == "sweep":
        s = lambda period: np.sin(2.0 * np.pi * t / period)  # noqa: E731
        x, z = x + 0.03 * s(7.0), z * (1.0 + 0.15 * s(10.0))
        rx, ry, rz = rx + 15.0 * s(6.0), ry + 15.0 * s(9.0), rz + 30.0 * s(12.0)
    return geo.pose_from_xyz_deg((x, y, z, rx, ry, rz))


def take(
    T_cam_target: np.ndarray,
    supersample: int = 4,
    noise: float = 0.0,
    rng: np.random.Generator | None = None,
    renderer: FeatureRenderer | None = None,
) -> Shot:
    """Render the target at ``T_cam_target``, measure it, and compare with F(pose)."""
    renderer = renderer or FeatureRenderer(TARGET, INTRINSICS)
    H = fp.homography(T_cam_target, INTRINSICS.K)
    image = renderer.render(T_cam_target, supersample, noise, rng)
    analytic = fp.project_features(TARGET, H)
    measured = fp.measure_features(image, TARGET)
    bias = fp.method_biases(TARGET, H)
    edge = edge_bound_px(supersample, TARGET)
    return Shot(
        T_cam_target, image, analytic, measured, fp.discrepancies(analytic, measured),
        fp.tolerances(analytic, bias, edge), bias, edge, supersample,
    )  # fmt: skip


def shot(loop: SceneLoop) -> Shot:
    """The shot at the loop's time and parameters (kept until either changes)."""
    p = loop.params
    T = pose_of(p, loop.t)
    noisy = p["noise"] > 0
    key = (tuple(np.round(T, 12).ravel()), p["supersample"], p["noise"], loop.k if noisy else -1)
    cached = loop.state.get("shot")
    if cached is not None and cached[0] == key:
        return cached[1]
    rng = np.random.default_rng([p["seed"], loop.k]) if noisy else None
    result = take(T, p["supersample"], p["noise"], rng, loop.state["renderer"])
    loop.state["shot"] = (key, result)
    return result


# --- the loop -----------------------------------------------------------------------------


def build(params) -> SceneLoop:
    run_steps = SWEEP_STEPS if params["motion"] == "sweep" else 1
    loop = SceneLoop(params, draw, advance, PERIOD, run_steps=run_steps, metrics=metrics)
    loop.state["renderer"] = FeatureRenderer(TARGET, INTRINSICS)
    loop.state["texture"] = _texture()
    return loop


@functools.cache
def _texture() -> np.ndarray:
    """The plate head-on (RGB), for the 3D view: the same for every run."""
    texture = FeatureRenderer(TARGET, INTRINSICS).texture()
    texture.flags.writeable = False
    return texture


def configure(loop: SceneLoop, params) -> None:
    """Live parameters act at the next image."""
    loop.params = dict(params)
    loop.run_steps = SWEEP_STEPS if params["motion"] == "sweep" else 1


def advance(loop: SceneLoop, dt: float) -> None:
    """Measure the image at the current time and record it; then time moves on."""
    s = shot(loop)
    a = s.analytic
    values = {f"{k}_err_px": v for k, v in s.difference.items()}
    values["worst_ratio"] = s.worst_ratio()
    if a.distance is not None:
        values["d12_px"] = a.distance
    if a.area is not None:
        values["area_px2"] = a.area
    if a.ellipse is not None and a.circle_centre_image is not None:
        values["centre_shift_px"] = float(np.linalg.norm(a.ellipse.centre - a.circle_centre_image))
    values["measured"] = len(s.difference)
    loop.record(**values)


def metrics(loop: SceneLoop) -> dict:
    """The current image's differences [px] and how they compare with their tolerances."""
    s = shot(loop)
    out = {"measured_parameters": len(s.difference), "worst_ratio": s.worst_ratio()}
    out.update({f"{k}_err_px": v for k, v in s.difference.items()})
    if loop.rows:
        ratios = [row["worst_ratio"] for row in loop.rows]
        out["worst_ratio_over_run"] = max(ratios)
        out["images"] = len(ratios)
    return out


# --- the view -----------------------------------------------------------------------------

PLOT_ROWS = 600  # the plots show the last 60 s

ROWS = (  # key of the difference, label (pixels unless marked)
    ("p1", "P1 (x1, y1)"),
    ("p2", "P2 (x2, y2)"),
    ("distance", "d12"),
    ("orientation", "α12 [°]"),
    ("area", "area A [px²]"),
    ("centroid", "centroid (xc, yc)"),
    ("moments", "μ20, μ11, μ02 [px²]"),
    ("ellipse_centre", "ellipse centre"),
    ("ellipse_axes", "ellipse a, b"),
    ("ellipse_orientation", "ellipse φ [°]"),
    ("line", "line ρ, θ [°] (moments)"),
    ("line_hough", "line ρ, θ [°] (Hough)"),
)
NOTE_OF = {  # the notes that may explain a missing row
    "p1": ("p1",), "p2": ("p2",), "distance": ("p1", "p2"), "orientation": ("p1", "p2"),
    "area": ("polygon",), "centroid": ("polygon",), "moments": ("polygon",),
    "ellipse_centre": ("circle",), "ellipse_axes": ("circle",),
    "ellipse_orientation": ("circle",), "line": ("line",), "line_hough": ("line", "line_hough"),
}  # fmt: skip


def _value(f: fp.Features, key: str, measured: bool) -> str:
    """The parameter(s) of row ``key`` as text (the projection has one line for both rows)."""

    def pair(p):
        return f"({p[0]:.2f}, {p[1]:.2f})"

    e, line = f.ellipse, f.line_hough if key == "line_hough" and measured else f.line
    if key in ("p1", "p2", "centroid"):
        p = getattr(f, key)
        return pair(p) if p is not None else "—"
    if key == "distance":
        return f"{f.distance:.2f}" if f.distance is not None else "—"
    if key == "orientation":
        return f"{np.degrees(f.orientation):.2f}" if f.orientation is not None else "—"
    if key == "area":
        return f"{f.area:.1f}" if f.area is not None else "—"
    if key == "moments":
        return ", ".join(f"{v:.1f}" for v in f.moments) if f.moments is not None else "—"
    if key == "ellipse_centre":
        return pair(e.centre) if e is not None else "—"
    if key == "ellipse_axes":
        return f"{e.a:.2f}, {e.b:.2f}" if e is not None else "—"
    if key == "ellipse_orientation":
        return f"{np.degrees(e.phi):.2f}" if e is not None else "—"
    return f"{line.rho:.2f}, {np.degrees(line.theta):.2f}" if line is not None else "—"


def readout(s: Shot) -> str:
    """The table: per feature parameter, F(pose), OpenCV, their difference and tolerance."""
    a, m = s.analytic, s.measured
    lines = [
        "Pixels unless marked. Δ: the difference, as a displacement of the outline [px].",
        "",
        "| parameter | F(pose) | OpenCV | Δ [px] | tol [px] |",
        "|---|---|---|---|---|",
    ]
    for key, label in ROWS:
        if key in s.difference:
            ok = "✓" if s.difference[key] <= s.tolerance[key] else "✗"
            diff = f"{s.difference[key]:.3f} {ok}"
            tol = f"{s.tolerance[key]:.3f}"
        else:
            notes = [f.notes[n] for n in NOTE_OF[key] for f in (a, m) if n in f.notes]
            why = notes[0] if notes else "not measured"
            diff, tol = f"— ({why})", ""
        row = f"| {label} | {_value(a, key, False)} | {_value(m, key, True)} | {diff} | {tol} |"
        lines.append(row)
    out = "\n".join(lines)
    out += (
        f"\n\nAn angle error counts by how far it turns the shape's ends. The tolerance is "
        f"{s.edge_px:.3f} px, the most that {_samples(s)} can misplace an edge, plus the "
        f"bias of the method"
    )
    b1, b2, bl = (s.bias.get(k, np.nan) for k in ("p1", "p2", "line"))
    out += (
        f" (a dot's blob centroid is the centre of its image ellipse, {b1:.3f} and "
        f"{b2:.3f} px from the image of its centre; the bar's principal axis is "
        f"{bl:.3f} px from the image of its centre line)."
    )
    if a.ellipse is not None and a.circle_centre_image is not None:
        shift = float(np.linalg.norm(a.ellipse.centre - a.circle_centre_image))
        c = a.circle_centre_image
        out += (
            f"\n\n**Image of the circle's centre** ({c[0]:.2f}, {c[1]:.2f}) px (white ×): "
            f"**{shift:.2f} px** from the ellipse's centre (black +, see the inset)."
        )
    if s.measured.notes.get("all") or a.notes.get("all"):
        out += "\n\nThe target plane passes through the camera's centre: nothing to measure."
    return out


def _samples(s: Shot) -> str:
    n = s.supersample
    return f"{n} × {n} samples per pixel" if n > 1 else "one sample per pixel"


def draw(loop: SceneLoop) -> View:
    s = shot(loop)
    p = loop.params
    image = draw_overlay(s.image_bgr, s.measured, s.analytic)[:, :, ::-1]
    T_world_target = T_WORLD_CAM @ s.T_cam_target
    dots = np.array([[*TARGET.p1_m, 0.0], [*TARGET.p2_m, 0.0], [*TARGET.circle_centre_m, 0.0]])
    dots_world = geo.transform_points(T_world_target, dots)
    centre = T_WORLD_CAM[:3, 3]
    rays = [
        Polyline(f"ray to {name}", np.array([centre, point]), RAY_COLOR, 0.002)
        for name, point in zip(("P1", "P2", "the circle's centre"), dots_world, strict=True)
    ]
    rows = loop.rows[-PLOT_ROWS:]
    t = np.array([r["t"] for r in rows])
    series = []
    for key, label in (("p1", "P1"), ("p2", "P2"), ("area", "area"), ("moments", "moments"),
                       ("ellipse_centre", "ellipse centre"), ("ellipse_axes", "ellipse axes"),
                       ("line", "line (moments)"), ("line_hough", "line (Hough)")):  # fmt: skip
        series.append((f"{label} [px]", np.array([r.get(f"{key}_err_px", np.nan) for r in rows])))
    ratio = np.array([r["worst_ratio"] for r in rows])
    shift = np.array([r.get("centre_shift_px", np.nan) for r in rows])
    noise = ""
    if p["noise"] > 0:
        noise = f"; noise {p['noise']:g} grey levels (the tolerance is for a clean image)"
    metric = (
        f"worst difference / tolerance = {s.worst_ratio():.2f} over "
        f"{len(s.difference)} of {len(ROWS)} parameters{noise}"
    )
    return View(
        frames=[
            Frame("camera frame", T_WORLD_CAM, 0.08),
            Frame("target frame", T_world_target, 0.06),
        ],
        cameras=[
            CameraView(
                "camera",
                T_WORLD_CAM,
                INTRINSICS.fov_y_rad,
                INTRINSICS.aspect,
                image_rgb=image,
                scale=0.15,
            )
        ],  # fmt: skip
        points=[PointSet("P1, P2 and the circle's centre", dots_world, RAY_COLOR, 0.008)],
        lines=rays,
        planes=[
            TexturedPlane("target", T_world_target, loop.state["texture"], TARGET.plate_side_m)
        ],
        images=[
            ImagePanel(
                "camera image",
                image,
                "black: measured by OpenCV · white ×: image of the circle's centre",
            )
        ],
        plots=[
            Plot("measured − projected, as outline displacement [px]", t, tuple(series)),
            Plot(
                "worst difference / tolerance, and the circle's centre shift [px]",
                t,
                (("worst ratio", ratio), ("centre shift [px]", shift)),
            ),
        ],
        readout=readout(s),
        metric=metric,
    )


# --- guided steps -------------------------------------------------------------------------


def _centre_shift(loop) -> float:
    a = shot(loop).analytic
    if a.ellipse is None or a.circle_centre_image is None:
        return 0.0
    return float(np.linalg.norm(a.ellipse.centre - a.circle_centre_image))


STEPS = (
    Step(
        "Feature parameters are numbers from an image",
        "The plate carries a blue **polygon**, two dots **P1** and **P2**, a red **circle** and "
        "a green **bar**. Each row of the table is one *feature parameter*: a real number "
        "computed from the image. The column *F(pose)* comes from geometry alone (the known "
        "shapes projected by eq 16); *OpenCV* measured it in the rendered image. "
        "Press **Play** to start the camera.",
        "Set z = 1.2 (twice as far): the distance d12 and the ellipse's axes about halve, "
        "the area drops to about a quarter.",
        lambda loop, p: p["z"] >= 1.15,
    ),
    Step(
        "Points, distance and orientation",
        "P1 and P2 are point features: their image coordinates (16). From the pair come two "
        "more parameters: the distance d12 and the orientation α12 of the line from P1 to "
        "P2 (angles run from +x toward +y, clockwise on the screen because y points down).",
        "Face the camera (rx = 0, ry = 0), then set rz = 100: α12 turns by exactly 90° and "
        "d12 stays, since a turn about the optical axis rotates the image. Tilt the plate "
        "again and the same turn changes d12 too.",
        lambda loop, p: (
            abs(p["rx"]) < 1 and abs(p["ry"]) < 1 and abs(p["rz"] - DEFAULT_POSE[5]) >= 80
        ),
    ),
    Step(
        "Area, centroid and second moments",
        "The polygon's area A = m00, centroid (m10, m01) / m00 and central moments μ20, μ11, "
        "μ02 are sums over its pixels; OpenCV's `cv2.moments` weighs each pixel by how much "
        "ink covers it. The moments are drawn as the axes of the ellipse that has the same "
        "moments.",
        "Tilt the plate: set rx = 50. The area shrinks and the moment axes turn and stretch.",
        lambda loop, p: abs(p["rx"]) >= 45.0,
    ),
    Step(
        "A circle's image is an ellipse, off centre",
        "Under perspective a circle becomes an ellipse, the conic C = H^-T Q H^-1. OpenCV's "
        "`cv2.fitEllipse` recovers it from sub-pixel edge points (its axes come back in either "
        "order: the code sorts them). But the **ellipse's centre is not the image of the "
        "circle's centre**: the nearer half of the circle looks bigger. The inset shows both.",
        "Set z = 0.4 and rx = 50: the white × moves several pixels away from the ellipse "
        "centre (+).",
        lambda loop, p: _centre_shift(loop) > 3.0,
    ),
    Step(
        "Lines: rho and theta",
        "An image line is x cos θ + y sin θ = ρ with 0 ≤ θ < 180°. Two measurements of the "
        "bar's centre line: its principal axis from moments (sub-pixel), and `cv2.HoughLines` "
        "on its edges, which is only as fine as its bins (1 px in ρ, 0.5° in θ).",
        "Set rz = 45 and compare the two line rows: Hough is off by a few tenths of a pixel, "
        "the moments by hundredths.",
        lambda loop, p: abs(p["rz"] - 45.0) <= 5.0,
    ),
    Step(
        "Anti-aliasing sets the tolerance",
        "Each pixel's colour is the ink coverage of S x S sample rays. A sample cell can "
        "misjudge half its area, so an edge can be misplaced by up to 1/(√2 S) px; "
        "measurements that average many edge pixels do much better. That bound, plus the "
        "computed bias of each method, is the tolerance column.",
        "Set supersample = 1 (no anti-aliasing): the differences grow several times, and so "
        "does the tolerance (0.71 px).",
        lambda loop, p: p["supersample"] == 1,
    ),
    Step(
        "Noise",
        "Real images are noisy. Noise on the grey levels moves the coverage of every edge "
        "pixel, and the tolerance, made for a clean image, no longer covers it.",
        "Set noise = 8 grey levels and watch the differences and the metric.",
        lambda loop, p: p["noise"] >= 5.0,
    ),
    Step(
        "The feature vector f and the map F (19)",
        "Stack the k parameters into f = [f1 … fk]^T: here k = 19 (x1, y1, x2, y2, d12, α12, "
        "A, xc, yc, μ20, μ11, μ02, xe, ye, a, b, φ, ρ, θ). The *projection* column is "
        "F(pose): a function from the target's pose, a point of the task space T, to the "
        "feature space F ⊆ R^k. Visual servoing runs it backwards: it moves the pose to make "
        "f reach a desired value.",
        "Set motion = sweep and press Play: the target rocks, f changes at every image, and "
        "the plots show measured − projected staying inside the tolerance.",
        lambda loop, p: p["motion"] == "sweep" and loop.k >= 20,
    ),
)


# --- checks -------------------------------------------------------------------------------

CHECK_POSES = (  # x, y, z [m], rx, ry, rz [deg]: facing, near, far, tilted, rolled
    (0.0, 0.0, 0.6, 20.0, -25.0, 10.0),
    (0.02, -0.02, 0.5, 0.0, 0.0, 0.0),
    (0.0, 0.0, 1.2, 40.0, 10.0, -60.0),
    (0.0, 0.0, 0.8, 55.0, -50.0, 170.0),
    (-0.03, 0.02, 0.55, -35.0, 30.0, 95.0),
    (0.0, 0.02, 1.6, -50.0, -45.0, -140.0),
)


def _tilt_deg(T_cam_target: np.ndarray) -> float:
    """Angle [deg] between the plate's normal and the optical axis."""
    return float(np.degrees(np.arccos(abs(T_cam_target[2, 2]))))


def _shots(supersample: int) -> list[Shot]:
    renderer = FeatureRenderer(TARGET, INTRINSICS)
    return [take(geo.pose_from_xyz_deg(p), supersample, renderer=renderer) for p in CHECK_POSES]


def check_agreement() -> CheckResult:
    shots = _shots(4)
    keys = [k for k, _ in ROWS]
    counts = sum(len(s.difference) for s in shots)
    worst = {k: max(s.difference[k] / s.tolerance[k] for s in shots if k in s.difference)
             for k in keys if any(k in s.difference for s in shots)}  # fmt: skip
    err = {k: max(s.difference.get(k, 0.0) for s in shots) for k in keys}
    complete = counts == len(keys) * len(shots)
    ok = complete and all(r <= 1.0 for r in worst.values())
    top = sorted(worst, key=worst.get, reverse=True)[:4]
    tilt = max(_tilt_deg(s.T_cam_target) for s in shots)
    depth = [s.T_cam_target[2, 3] for s in shots]
    detail = (
        f"{len(shots)} poses (z {min(depth):.1f}-{max(depth):.1f} m, tilt up to {tilt:.0f}°), "
        f"S = 4, tolerance {shots[0].edge_px:.3f} px + method bias; "
        f"{counts}/{len(keys) * len(shots)} parameters measured; worst difference/tolerance: "
        + ", ".join(f"{k} {worst[k]:.2f} ({err[k]:.3f} px)" for k in top)
        + f"; points {max(err['p1'], err['p2']):.3f} px, ellipse centre "
        f"{err['ellipse_centre']:.3f} px, area {err['area']:.4f} px, Hough line "
        f"{err['line_hough']:.2f} px"
    )
    return CheckResult(ok, detail)


def check_centre_shift() -> CheckResult:
    """Contrast: taking the image of the circle's centre for the ellipse's centre fails."""
    s = take(geo.pose_from_xyz_deg((0.0, 0.0, 0.4, 50.0, 0.0, 0.0)))
    e, c = s.measured.ellipse, s.analytic.circle_centre_image
    if e is None or c is None:
        return CheckResult(False, f"the ellipse was not measured: {s.measured.notes}")
    wrong = float(np.linalg.norm(e.centre - c))
    right = s.difference["ellipse_centre"]
    tol = s.tolerance["ellipse_centre"]
    ok = right <= tol and wrong > 10 * tol
    return CheckResult(
        ok,
        f"z 0.4 m, tilt 50°: fitted ellipse centre is {right:.3f} px from the conic's centre "
        f"(tolerance {tol:.3f}) and {wrong:.2f} px from the image of the circle's centre",
    )


def check_antialiasing() -> CheckResult:
    """The tolerance scales with the anti-aliasing: errors grow without it, within its bound."""
    fine, coarse = _shots(4), _shots(1)

    def worst_minus_bias(shots):  # the rendering's part: centroid, area, ellipse
        keys = ("centroid", "area", "moments", "ellipse_centre", "ellipse_axes")
        return max(s.difference[k] for s in shots for k in keys if k in s.difference)

    e4, e1 = worst_minus_bias(fine), worst_minus_bias(coarse)
    within = all(s.difference[k] <= s.tolerance[k] for s in coarse for k in s.difference)
    ok = e1 > 2.0 * e4 and within
    return CheckResult(
        ok,
        f"largest centroid/area/moment/ellipse difference: {e4:.3f} px with 4 x 4 samples, "
        f"{e1:.3f} px with 1 (x{e1 / e4:.1f}); with 1 sample all within their tolerance "
        f"({coarse[0].edge_px:.3f} px + bias): {within}",
    )


CHECKS = (
    Check(
        "image-agrees-with-projection",
        "Feature values extracted from the rendered image (moments, ellipse fit, Hough) agree "
        "with the analytic projection within the stated pixel tolerance, over six poses",
        check_agreement,
    ),
    Check(
        "ellipse-centre-is-not-the-centre-image",
        "The measured ellipse centre is the conic's centre, not the image of the circle's "
        "centre (the two differ by far more than the tolerance)",
        check_centre_shift,
    ),
    Check(
        "anti-aliasing-sets-the-tolerance",
        "Without anti-aliasing the differences grow, and stay within the larger bound",
        check_antialiasing,
    ),
)

LESSON = Lesson(
    id=ID,
    section="II-D",
    title="Image features and the feature map F",
    summary="Feature parameters of a moving target (points, distance, angle, area, moments, "
    "ellipse, line), computed from geometry and measured with OpenCV, side by side.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((-0.25, -0.8, 0.9), (0.35, 0.0, 0.5)),  # beside and above the camera
)
