"""Lesson 4c's content: parameters, the tutorial's equations, the guided steps."""

from __future__ import annotations

import numpy as np

from app.course.lesson import Equation, Param, Step
from app.course.scene_loop import SceneLoop
from app.estimation.plate_pipeline import Estimator
from app.estimation.plate_record import SETTLE_S, smoothing
from app.world.plate_scene import PlateMotion
from lessons.s4c_estimation.sample import frame, plate_run

ID = "4c-estimation"

G_EST, G_SCENE, G_CAL, G_EKF = "estimator", "target and noise", "calibration", "EKF"
PARAMS = (
    Param.choice("estimator", Estimator.ELLIPSE, group=G_EST,
                 help="what estimates the target: the ellipse of the opening, 4 coplanar "
                 "points, 6+ points (DLT), the EKF, or the two cameras"),
    Param.float("noise_px", 0.5, low=0.0, high=5.0, step=0.05, unit="px", group=G_SCENE,
                help="std of the Gaussian noise on every measured pixel coordinate (points "
                "and edge points)"),
    Param.choice("motion", PlateMotion.PATH, live=False, group=G_SCENE,
                 help="path: the plate sways smoothly (it accelerates); drift: constant "
                 "velocity and turn rate, back and forth every 8 s; still"),
    Param.float("speed", 1.0, low=0.0, high=3.0, step=0.1, unit="x", live=False,
                group=G_SCENE, help="how fast the plate goes along its motion"),
    Param.float("distance_m", 1.0, low=0.5, high=4.0, step=0.05, unit="m", live=False,
                group=G_SCENE, help="distance of the plate from the cameras (the path scales "
                "with it)"),
    Param.float("focal_error", 0.0, low=-0.3, high=0.3, step=0.01, unit="fraction",
                group=G_CAL, help="error of camera 1's focal length as believed by the "
                "estimators (not DLT, which estimates it)"),
    Param.float("rotation_error_deg", 0.0, low=0.0, high=5.0, step=0.05, unit="deg",
                group=G_CAL, help="error of camera 2's orientation as believed by the stereo "
                "estimators"),
    Param.float("baseline_m", 0.4, low=0.05, high=1.5, step=0.05, unit="m", live=False,
                group=G_CAL, help="distance between the two cameras"),
    Param.float("ekf_accel", 0.1, low=0.0005, high=5.0, step=0.0005, unit="m/s²",
                group=G_EKF, help="process noise: the std of the acceleration the filter "
                "expects; small = smooth but late"),
    Param.float("ekf_angular_accel", 30.0, low=0.05, high=1000.0, step=0.05, unit="deg/s²",
                group=G_EKF, help="process noise of the rotation: the std of the angular "
                "acceleration the filter expects"),
    Param.int("seed", 0, low=0, high=2**31 - 1, live=False, help="seed of the pixel noise"),
)  # fmt: skip

EQUATIONS = (
    Equation("IV-C-1a", r"Q = K^{T} C K, \quad n = s g e_{1} + h e_{3}, \quad "
             r"d = \frac{r \lambda_{2}}{\sqrt{-\lambda_{1} \lambda_{3}}}",
             "the ellipse C of a circle of radius r: the cone Q of its rays, the plane's normal "
             "n (s = +1 or -1: two solutions) and its distance d, from the eigenvalues "
             "l1 >= l2 > 0 > l3 of Q; g, h from the same eigenvalues"),
    Equation("IV-C-1b", r"x \sim K \begin{bmatrix} r_{1} & r_{2} & t \end{bmatrix} "
             r"\begin{bmatrix} X \\ Y \\ 1 \end{bmatrix}",
             "4 coplanar points: the plate's homography gives its pose, uniquely"),
    Equation("IV-C-1b", r"x \sim M \begin{bmatrix} P \\ 1 \end{bmatrix}, \quad "
             r"M = K \begin{bmatrix} R & t \end{bmatrix}",
             "6+ points not on one plane: the camera matrix M by DLT, decomposed (RQ) into "
             "the calibration K and the pose"),
    Equation("IV-C-1b", r"\min_{T} \sum_{i} \| x_{i} - \pi(T P_{i}) \|^{2}, \quad "
             r"T \leftarrow \exp(\delta) T",
             "iterative refinement (Levenberg-Marquardt) of the reprojection error; the "
             "Jacobian of pi is eq (47)"),
    Equation("IV-C-1b", r"\hat{x}_{k} = \hat{x}_{k}^{-} + K_{k} (z_{k} - h(\hat{x}_{k}^{-}))",
             "the extended Kalman filter: predict with constant velocity, correct with the "
             "image points z"),
    Equation("35", r"p_{1} = \begin{bmatrix} u_{1} \\ v_{1} \end{bmatrix} = \frac{\lambda}"
             r"{z P + t_{z}} \begin{bmatrix} x P + t_{x} \\ y P + t_{y} \end{bmatrix}",
             "a point P (base frame) in camera 1; x, y, z the rows of its rotation"),
    Equation("36", r"\begin{bmatrix} \lambda x - u_{1} z \\ \lambda y - v_{1} z "
             r"\end{bmatrix} P = \begin{bmatrix} u_{1} t_{z} - \lambda t_{x} \\ v_{1} t_{z} - "
             r"\lambda t_{y} \end{bmatrix}",
             "linear in P; stacked for two cameras: 4 equations, 3 unknowns, least squares"),
    Equation("IV-C-2b", r"H = \sum_{i} p_{i} q_{i}^{T} = U S V^{T}, \quad R = V "
             r"\begin{bmatrix} 1 & 0 & 0 \\ 0 & 1 & 0 \\ 0 & 0 & \det(V U^{T}) \end{bmatrix} "
             r"U^{T}",
             "absolute orientation: p, q the points about their centroids; the determinant "
             "keeps R a rotation (not a reflection)"),
)  # fmt: skip


# --- guided steps -------------------------------------------------------------------------------
def _error_now(loop: SceneLoop, key: Estimator) -> float:
    """The current frame's position error [mm] of an estimator (inf: none)."""
    return frame(loop).errors.get(key, (np.inf, np.inf))[0]


def _flipped(loop: SceneLoop) -> bool:
    return any(r.get("ippe_flip") == 1.0 for r in loop.rows)


LATE_MS = 50.0  # step 9: the smoothed EKF is later than this [ms]
ON_TIME_MS = 10.0  # step 10: with the right model its lag stays within this [ms]
PAST_REVERSAL_S = 8.5  # step 10: the drift reverses every 8 s


def _dlt_not_fooled(loop: SceneLoop, p) -> bool:
    """Step 6's claim: the refined pose is off along the axis by about the focal error times
    the depth (over half of it), the DLT's pose within 1 mm."""
    e = frame(loop)
    if e.dlt_pose is None:
        return False
    dlt_mm = 1e3 * float(np.linalg.norm(e.dlt_pose[:3, 3] - e.T_cam_target[:3, 3]))
    depth_mm = 1e3 * float(e.T_cam_target[2, 3])
    refined_mm = _error_now(loop, Estimator.POINTS6)
    return dlt_mm < 1.0 and refined_mm > 0.5 * abs(p["focal_error"]) * depth_mm


def _smoothed(loop: SceneLoop, p) -> dict:
    """The readout's jitter [mm] and lag [ms] of the per-frame and the EKF estimates."""
    return smoothing(loop.rows, plate_run(p))


def _mean_error_mm(loop: SceneLoop, key: str) -> float:
    """The mean position error [mm] of an estimator after the filter's first second."""
    errors = [r[f"{key}_mm"] for r in loop.rows if r["t"] >= SETTLE_S]
    return float(np.mean(errors)) if errors else float("nan")


STEPS = (
    Step(
        "A circle of known size",
        "The plate has a dark circular **opening of known diameter** (100 mm). Its image is an "
        "ellipse, five numbers. The rays through the ellipse form a cone; only a few planes cut "
        "that cone in a circle of the right size, and each gives the circle's **centre** "
        "(so its depth) and its plane's **normal**. The magenta ring and arrow are the "
        "estimate, the thin green outline the ellipse fitted to the noisy edge points.",
        "Press Play: the estimate follows the opening; the readout gives depth and normal.",
        lambda loop, p: p["estimator"] == Estimator.ELLIPSE and loop.k >= 25,
        setup={},
        tries={},
    ),
    Step(
        "One ellipse, two circles",
        "The cone is cut in a circle by **two** families of planes: there are two solutions, "
        "at the same distance of the plane, with different normals (grey: the other one). "
        "Both give exactly the same image. They merge when the plate faces the camera "
        "squarely and separate as it tilts.",
        "Set noise_px = 0: the estimate lands on the truth to well under a micrometre... and "
        "the grey solution is still there, just as exact a fit.",
        lambda loop, p: (
            p["estimator"] == Estimator.ELLIPSE
            and p["noise_px"] == 0.0
            and _error_now(loop, Estimator.ELLIPSE) < 1e-3
            and len(frame(loop).circles) == 2
        ),
        setup={},
        tries={"noise_px": 0.0},
    ),
    Step(
        "Four coplanar points",
        "With four dots on one plane, the image is a homography of the plate, "
        "x ~ K [r1 r2 t] (X, Y, 1): it gives the pose **uniquely**, here refined by "
        "Levenberg-Marquardt. OpenCV's IPPE returns the two local minima of the reprojection "
        "error of a plane: the readout lists both and their errors.",
        "Set estimator = 4 coplanar points and compare the reprojection errors of IPPE 1 and 2.",
        lambda loop, p: p["estimator"] == Estimator.PLANE and len(frame(loop).ippe) == 2,
        setup={},
        tries={"estimator": "plane"},
    ),
    Step(
        "Far away, the two planar poses compete",
        "'Unique' holds for exact data. Far from the camera the image is nearly affine: a "
        "plate tilted one way or the mirror way looks almost the same, the two IPPE errors "
        "come close, and pixel noise makes the wrong one fit better now and then (a flip: "
        "the estimate jumps in the error plot).",
        "Set distance_m = 3 (the run restarts) and play a few seconds: the readout's errors "
        "of IPPE 1 and 2 are a fraction of a pixel apart, and each flip is a spike of tens "
        "of degrees in the rotation error plot.",
        lambda loop, p: (
            p["estimator"] == Estimator.PLANE and p["distance_m"] >= 2.5 and _flipped(loop)
        ),
        setup={"estimator": Estimator.PLANE},
        tries={"distance_m": 3.0},
    ),
    Step(
        "Six or more points: the camera matrix",
        "Add the four posts: eight points not on one plane. The direct linear transformation "
        "solves x ~ M (P, 1) for the 3x4 camera matrix M = K [R | t] without knowing the "
        "camera; an RQ decomposition splits it into the calibration K and the pose. "
        "Refinement then uses the believed K.",
        "Set estimator = 6+ points (and distance_m back to 1): the readout compares the K of "
        "the DLT with the true one.",
        lambda loop, p: (
            p["estimator"] == Estimator.POINTS6 and frame(loop).dlt_calibration is not None
        ),
        setup={},
        tries={"estimator": "points6", "distance_m": 1.0},
    ),
    Step(
        "A wrong focal length",
        "Pose estimation needs the camera's calibration. With a focal length believed 10 % too "
        "long, the refined pose moves away along the optical axis (depth scales with the focal "
        "length) while it still reprojects onto the measured points; the DLT, which estimates "
        "K itself, is not fooled. (This step's set-up has noise_px = 0: the DLT's eight "
        "points are far more sensitive to pixel noise than the refinement.)",
        "Set focal_error = 0.1 and compare the DLT and refined rows.",
        lambda loop, p: (
            p["estimator"] == Estimator.POINTS6
            and abs(p["focal_error"]) >= 0.05
            and _dlt_not_fooled(loop, p)
        ),
        setup={"estimator": Estimator.POINTS6, "noise_px": 0.0},
        tries={"focal_error": 0.1},
    ),
    Step(
        "Noise",
        "Every estimate is a function of measured pixels. More noise, larger error: the "
        "check averages it over seeds and frames at 0.25, 0.5, 1 and 2 px for every estimator.",
        "Set focal_error back to 0 and noise_px = 2; watch the error plot grow.",
        lambda loop, p: p["noise_px"] >= 2.0 and loop.k >= 25,
        setup={},
        tries={"focal_error": 0.0, "noise_px": 2.0},
    ),
    Step(
        "Smoothing: an extended Kalman filter",
        "The EKF keeps the pose and its velocity, predicts them one frame ahead (constant "
        "velocity) and corrects them with the image points. It averages the noise of many "
        "frames: magenta is the filter, grey the per-frame 6+ point estimate it smooths. The "
        "readout measures both: **jitter** and **lag**.",
        "Set estimator = EKF (noise_px = 1) and play for a few seconds; see the depth error plot.",
        lambda loop, p: (
            p["estimator"] == Estimator.EKF
            and loop.k >= 50
            and _smoothed(loop, p).get("ekf_jitter_mm", np.inf)
            < _smoothed(loop, p).get("points6_jitter_mm", 0.0)
        ),
        setup={},
        tries={"estimator": "ekf", "noise_px": 1.0},
    ),
    Step(
        "Jitter against lag",
        "The process noise says how much the filter expects the target to accelerate. Small: "
        "it trusts its prediction, smooths more, and is late whenever the plate accelerates. "
        "The Plots tab sweeps it from 4x down to 1/64x of the current setting: jitter falls "
        "as lag grows. The defaults follow this sway well; smooth more and the lag shows.",
        "Set ekf_accel = 0.002 and ekf_angular_accel = 0.5 (1/50 of the defaults): the EKF's "
        "depth error turns into a smooth, late wave, the readout's lag grows from a few to "
        "over 50 milliseconds, and its error is now larger than the per-frame estimate's.",
        lambda loop, p: (
            p["estimator"] == Estimator.EKF
            and p["ekf_accel"] <= 0.01
            and loop.k >= 50
            and _smoothed(loop, p).get("ekf_lag_ms", 0.0) > LATE_MS
            and _mean_error_mm(loop, "ekf") > _mean_error_mm(loop, "points6")
        ),
        setup={"estimator": Estimator.EKF, "noise_px": 1.0},
        tries={"ekf_accel": 0.002, "ekf_angular_accel": 0.5},
    ),
    Step(
        "No lag when the model is right",
        "The lag comes from acceleration, which the constant-velocity model does not expect. "
        "When the plate drifts at constant speed and turn rate, the model is exact: the filter "
        "catches up and stays on the truth, until the motion reverses.",
        "Set motion = drift (the run restarts), estimator = EKF, and play past a reversal (8 s).",
        lambda loop, p: (
            p["estimator"] == Estimator.EKF
            and p["motion"] == PlateMotion.DRIFT
            and loop.t >= PAST_REVERSAL_S
            and abs(_smoothed(loop, p).get("ekf_lag_ms", np.inf)) < ON_TIME_MS
        ),
        setup={},
        tries={"motion": "drift", "estimator": "ekf"},
    ),
    Step(
        "Two cameras: a point from four equations (36)",
        "A point's image in one camera is a ray. Written out, each image gives two equations "
        "linear in the point, A_i P = b_i (36); two cameras give four equations in three "
        "unknowns, solved by least squares. No model of the object is needed.",
        "Set estimator = stereo point: both images, the rays, and each point's error.",
        lambda loop, p: p["estimator"] == Estimator.STEREO_POINT,
        setup={},
        tries={"estimator": "stereo_point"},
    ),
    Step(
        "Stereo pose, and the orientation of a camera",
        "From the reconstructed points, the plate's pose is an absolute orientation problem, "
        "solved in closed form by the SVD. But the reconstruction trusts the cameras' poses: "
        "a small error in one camera's orientation moves every point (tutorial IV-D).",
        "Set estimator = stereo pose, then rotation_error_deg = 0.5: the error grows from "
        "about 1 mm to over 10 mm.",
        lambda loop, p: (
            p["estimator"] == Estimator.STEREO_POSE
            and p["rotation_error_deg"] >= 0.3
            and _error_now(loop, Estimator.STEREO_POSE) > 10.0
        ),
        setup={},
        tries={"estimator": "stereo_pose", "rotation_error_deg": 0.5},
    ),
)
