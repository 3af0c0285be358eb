"""Lesson 2c's content: its parameters, the tutorial's equations and the guided steps."""

from __future__ import annotations

from app.course.lesson import Equation, Param, Step
from lessons.s2c_projection.analysis import DEPTH_MAX_M, DataCamera, setting_metrics

ID = "2c-projection"

PARAMS = (
    Param.float(
        "distance_m", 1.0, low=0.2, high=5.0, step=0.05, unit="m",
        help="depth of the box's centroid z_bar in the camera frame (its distance from the camera)",
    ),
    Param.float(
        "depth_m", 0.4, low=0.0, high=DEPTH_MAX_M, step=0.01, unit="m",
        help="extent of the box along the optical axis: its depth spread",
    ),
    Param.float(
        "offset_x_m", 0.2, low=-0.5, high=0.5, step=0.01, unit="m",
        help="sideways offset of the box's centre from the optical axis (camera x, to the right)",
    ),
    Param.float(
        "offset_y_m", 0.12, low=-0.4, high=0.4, step=0.01, unit="m",
        help="offset of the box's centre from the optical axis along camera y (down)",
    ),
    Param.float(
        "fit_at", 0.0, low=-1.0, high=1.0, step=0.05,
        help="where the affine model is fitted, on the box's depth axis: -1 front face, "
        "0 centroid, +1 back face",
    ),
    Param.float(
        "patch_m", 0.05, low=0.005, high=1.0, step=0.005, unit="m",
        help="side of the calibration cube of 27 points around the fit point: its 3D points and "
        "their images are the correspondences of the regression",
    ),
    Param.choice(
        "data", DataCamera.PERSPECTIVE,
        help="which camera images the calibration points: the real (perspective) one, or an "
        "ideal scaled-orthographic one (exactly affine data)",
    ),
    Param.bool("overlay", True, help="draw the perspective image faintly under the other two"),
)  # fmt: skip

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
        "Drag distance_m (to 1.5, say) and watch the three panels.",
        None,
        setup={},
        tries={"distance_m": 1.5},
    ),
    Step(
        "A flat box is imaged exactly",
        "Orthography is wrong only by how much the depths differ from z̄: the error of a corner "
        "at depth z is λ|(x, y)| |1/z - 1/z̄|. With no depth spread every point is at z̄ and "
        "(17) equals (16).",
        "Set depth_m = 0: the orthographic error drops to 0.000 px.",
        lambda loop, p: p["depth_m"] == 0.0 and setting_metrics(loop)["ortho_max_px"] < 1e-6,
        setup={},
        tries={"depth_m": 0.0},
    ),
    Step(
        "Far away, orthography is good enough",
        "What matters is the ratio depth spread / distance. The first plot (Plots tab) sweeps "
        "the depth at the current distance: the orthographic error grows with the ratio, "
        "steadily. Moving the box away shrinks the ratio.",
        "Set depth_m = 0.4 and distance_m = 4: the ratio is 0.1 and the orthographic RMS error "
        "falls below 3 px (it was 45 px at 1 m).",
        lambda loop, p: (
            p["depth_m"] >= 0.3
            and p["distance_m"] >= 4.0
            and setting_metrics(loop)["ortho_rms_px"] < 3.0
        ),
        setup={},
        tries={"depth_m": 0.4, "distance_m": 4.0},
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
        lambda loop, p: (
            p["data"] == DataCamera.ORTHOGRAPHIC and setting_metrics(loop)["fit_residual_px"] < 1e-9
        ),
        setup={},
        tries={"distance_m": 1.0, "data": "orthographic"},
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
            p["data"] == DataCamera.PERSPECTIVE
            and p["fit_at"] <= -0.9
            and p["depth_m"] >= 0.2
            and setting_metrics(loop)["affine_front_rms_px"]
            < 0.5 * setting_metrics(loop)["affine_back_rms_px"]
        ),
        setup={},
        tries={"data": "perspective", "depth_m": 0.4, "fit_at": -1.0},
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
            and 3.0 * setting_metrics(loop)["affine_rms_px"] < setting_metrics(loop)["ortho_rms_px"]
        ),
        setup={},
        tries={"fit_at": 0.0, "offset_x_m": 0.5, "offset_y_m": 0.0},
    ),
    Step(
        "A bigger calibration cube",
        "No affine camera can follow perspective over the whole box: what is left is the "
        "curvature of (16). With a cube as big as the box, the regression no longer reproduces "
        "the tangent at P0: it spreads the error over the volume and lowers the worst corner, at "
        "the cost of exactness at P0, as a calibration from points spread over the workspace "
        "does. (A cube much bigger than the box, patch_m = 1, fits points the box does not "
        "have, and is worse.)",
        "Set patch_m = 0.4: the largest corner error drops by about a quarter (from 34 px to "
        "25 px with the box where it started), while the readout's affine error at P0 rises "
        "from a fraction of a pixel to several pixels.",
        lambda loop, p: (
            p["patch_m"] >= 0.3
            and setting_metrics(loop)["affine_max_px"]
            < 0.8 * setting_metrics(loop)["taylor_max_px"]
            and setting_metrics(loop)["affine_at_fit_px"] > 2.0
        ),
        setup={},
        tries={"patch_m": 0.4},
    ),
)
