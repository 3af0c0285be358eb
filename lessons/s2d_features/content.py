"""Lesson 2d's content: its parameters, the tutorial's equations and the guided steps."""

from __future__ import annotations

import numpy as np

from app.core import feature_params as fp
from app.core import geometry as geo
from app.course.lesson import Equation, Param, Step
from lessons.s2d_features.scene import (
    DEFAULT_POSE,
    INTRINSICS,
    POSE_NAMES,
    TARGET,
    Motion,
    shot,
)

ID = "2d-features"
SWEEP_IMAGES_SHOWN = 20  # step 8: the sweep's images that show f changing (2 s)

_POSE_GROUP = "target pose in the camera frame (c x t; R = Rx Ry Rz)"
_IMAGE_GROUP = "the image"
PARAMS = (
    Param.float("x", DEFAULT_POSE[0], low=-0.3, high=0.3, step=0.005, unit="m",
                help="x of the target's centre in the camera frame (right)", group=_POSE_GROUP),
    Param.float("y", DEFAULT_POSE[1], low=-0.3, high=0.3, step=0.005, unit="m",
                help="y of the target's centre in the camera frame (down)", group=_POSE_GROUP),
    Param.float("z", DEFAULT_POSE[2], low=0.3, high=2.0, step=0.01, unit="m",
                help="depth of the target's centre along the optical axis", group=_POSE_GROUP),
    Param.float("rx", DEFAULT_POSE[3], low=-60.0, high=60.0, step=1.0, unit="deg",
                help="rotation about x (tilts the plate up and down)", group=_POSE_GROUP),
    Param.float("ry", DEFAULT_POSE[4], low=-60.0, high=60.0, step=1.0, unit="deg",
                help="rotation about y (turns the plate left and right)", group=_POSE_GROUP),
    Param.float("rz", DEFAULT_POSE[5], low=-180.0, high=180.0, step=1.0, unit="deg",
                help="rotation about the plate's normal", group=_POSE_GROUP),
    Param.int("supersample", 4, low=1, high=8, step=1,
              help="S: each pixel's colour is the ink coverage of S x S sample rays "
              "(anti-aliasing); 1 = one ray per pixel", group=_IMAGE_GROUP),
    Param.float("noise", 0.0, low=0.0, high=10.0, step=0.5, unit="grey levels",
                help="std of the Gaussian noise added to each colour channel",
                group=_IMAGE_GROUP),
    Param.choice("motion", Motion.STILL, help="still: the pose of the sliders; sweep: the "
                 "target rocks about that pose while the loop runs", group="motion"),
    Param.int("seed", 0, low=0, high=2**31 - 1, step=1, help="seed of the image noise",
              live=False),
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


def _centre_shift(loop) -> float:
    a = shot(loop).analytic
    if a.ellipse is None or a.circle_centre_image is None:
        return 0.0
    return float(np.linalg.norm(a.ellipse.centre - a.circle_centre_image))


def projected(params, **pose) -> fp.Features:
    """F(pose) (geometry alone) for the target at the sliders' pose with ``pose`` changed."""
    values = {**{n: params[n] for n in POSE_NAMES}, **pose}
    T = geo.pose_from_xyz_deg(tuple(values[n] for n in POSE_NAMES))
    return fp.project_features(TARGET, fp.homography(T, INTRINSICS.K))


def _ratio(measured: float | None, reference: float | None) -> float:
    return measured / reference if measured is not None and reference else float("nan")


def _farther_as_said(loop, p) -> bool:
    """Step 1's claim: at depth z, OpenCV's d12 and ellipse axes scale by about z0 / z and
    the area by about (z0 / z)^2 (z0: the default depth), within 15 % and 25 %."""
    if p["z"] < 1.15:
        return False
    m, start = shot(loop).measured, projected(p, z=DEFAULT_POSE[2])
    scale = DEFAULT_POSE[2] / p["z"]
    if m.ellipse is None or start.ellipse is None:
        return False
    near = lambda value, want, rel: abs(value - want) <= rel * want  # noqa: E731
    return (
        near(_ratio(m.distance, start.distance), scale, 0.15)
        and near(_ratio(m.ellipse.a, start.ellipse.a), scale, 0.15)
        and near(_ratio(m.area, start.area), scale**2, 0.25)
    )


def _turned_in_the_image(loop, p) -> bool:
    """Step 2's claim: facing the camera, a turn rz turns OpenCV's alpha12 by as much
    (within 0.2 deg) and keeps d12 (within 0.2 px) of the projection at the default rz."""
    if abs(p["rx"]) >= 1 or abs(p["ry"]) >= 1 or abs(p["rz"] - DEFAULT_POSE[5]) < 80:
        return False
    m, start = shot(loop).measured, projected(p, rz=DEFAULT_POSE[5])
    if m.orientation is None or m.distance is None:
        return False
    turn = fp.angle_difference(m.orientation, start.orientation)
    return (
        abs(np.degrees(turn) - (p["rz"] - DEFAULT_POSE[5])) <= 0.2
        and abs(m.distance - start.distance) <= 0.2
    )


def _tilt_shrinks_the_area(loop, p) -> bool:
    """Step 3's claim: tilted by rx, the polygon's measured area is smaller than untilted."""
    area = shot(loop).measured.area
    return abs(p["rx"]) >= 45.0 and area is not None and area < projected(p, rx=0.0).area


def _hough_coarser(loop, p) -> bool:
    """Step 5's claim: near rz = 45 deg the Hough line is off by tenths of a pixel, the
    moments' principal axis by hundredths."""
    d = shot(loop).difference
    return (
        abs(p["rz"] - 45.0) <= 5.0
        and 0.1 <= d.get("line_hough", 0.0) < 1.0
        and d.get("line", 1.0) < 0.1
    )


def _sweep_rows(loop) -> list[dict]:
    return [row for row in loop.rows if row.get("sweep")]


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
        _farther_as_said,
        setup={},
        tries={"z": 1.2},
    ),
    Step(
        "Points, distance and orientation",
        "P1 and P2 are point features: their image coordinates (16). From the pair come two "
        "more parameters: the distance d12 and the orientation α12 of the line from P1 to "
        "P2 (angles run from +x toward +y, clockwise on the screen because y points down).",
        "Face the camera (rx = 0, ry = 0), then set rz = 100: α12 turns by exactly 90° and "
        "d12 stays, since a turn about the optical axis rotates the image. Tilt the plate "
        "again and the same turn changes d12 too.",
        _turned_in_the_image,
        setup={},
        tries={"rx": 0.0, "ry": 0.0, "rz": 100.0},
    ),
    Step(
        "Area, centroid and second moments",
        "The polygon's area A = m00, centroid (m10, m01) / m00 and central moments μ20, μ11, "
        "μ02 are sums over its pixels; OpenCV's `cv2.moments` weighs each pixel by how much "
        "ink covers it. The moments are drawn as the axes of the ellipse that has the same "
        "moments.",
        "Tilt the plate: set rx = 50. The area shrinks and the moment axes turn and stretch.",
        _tilt_shrinks_the_area,
        setup={},
        tries={"rx": 50.0},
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
        setup={},
        tries={"z": 0.4, "rx": 50.0},
    ),
    Step(
        "Lines: rho and theta",
        "An image line is x cos θ + y sin θ = ρ with 0 ≤ θ < 180°. Two measurements of the "
        "bar's centre line: its principal axis from moments (sub-pixel), and `cv2.HoughLines` "
        "on its edges, which is only as fine as its bins (1 px in ρ, 0.5° in θ).",
        "Set rz = 45 and compare the two line rows: Hough is off by a few tenths of a pixel, "
        "the moments by hundredths.",
        _hough_coarser,
        setup={},
        tries={"rz": 45.0},
    ),
    Step(
        "Anti-aliasing sets the tolerance",
        "Each pixel's colour is the ink coverage of S x S sample rays. A sample cell can "
        "misjudge half its area, so an edge can be misplaced by up to 1/(√2 S) px; "
        "measurements that average many edge pixels do much better. That bound, plus the "
        "computed bias of each method, is the tolerance column.",
        "Set supersample = 1 (no anti-aliasing): the differences grow several times, and so "
        "does the tolerance (0.71 px).",
        lambda loop, p: p["supersample"] == 1 and round(shot(loop).edge_px, 2) == 0.71,
        setup={},
        tries={"supersample": 1},
    ),
    Step(
        "Noise",
        "Real images are noisy. Noise on the grey levels moves the coverage of every edge "
        "pixel, and the tolerance, made for a clean image, no longer covers it.",
        "Set noise = 8 grey levels and watch the differences and the metric (worst difference "
        "/ tolerance above 1).",
        lambda loop, p: p["noise"] >= 5.0 and shot(loop).worst_ratio() > 1.0,
        setup={},
        tries={"noise": 8.0},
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
        lambda loop, p: (
            p["motion"] == Motion.SWEEP
            and len(_sweep_rows(loop)) >= SWEEP_IMAGES_SHOWN
            and max(row["worst_ratio"] for row in _sweep_rows(loop)) <= 1.0
        ),
        setup={},
        tries={"motion": "sweep"},
    ),
)
