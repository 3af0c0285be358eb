"""Lesson 4c-estimation: what position-based control feeds back, estimated (tutorial IV-C).

A known target moves in front of two fixed cameras: a plate with a dark circular opening of
known diameter, four coplanar dots and four posts of different heights. Six estimators run on
every frame, on the same noisy measurements (Gaussian noise on every pixel coordinate):

* **ellipse**: the circle's centre and its plane's normal from the ellipse it images to
  (IV-C-1a; two solutions); camera 1;
* **4 coplanar points**: the plate's pose from its homography (unique), refined by
  Levenberg-Marquardt; OpenCV's two IPPE solutions beside it; camera 1;
* **6+ points**: the camera matrix by DLT from all eight points, decomposed into K and the
  pose, refined; camera 1;
* **EKF**: the pose of 6+ points smoothed by an extended Kalman filter (constant velocity)
  on the same image points; camera 1;
* **stereo point**: every point from both cameras by the stacked equations (36);
* **stereo pose**: the plate's pose from those points by absolute orientation (SVD).

The estimate is drawn as a ghost (magenta wireframe) beside the truth; single-camera
estimates are of ``c_x_t`` and are placed from where camera 1 really is.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import cv2
import numpy as np

from app.core import feature_params as fp
from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.core.errors import pose_error
from app.course.lesson import Check, CheckResult, Equation, Lesson, Param, Step
from app.course.scene_loop import SceneLoop
from app.course.view import ArrowSet, Frame, Plot, PointSet, Polyline, TexturedPlane, View
from app.course.views.stereo import rig_views
from app.estimation import pnp
from app.estimation.absolute_orientation import AbsoluteOrientation, absolute_orientation
from app.estimation.ekf import EkfSettings, PoseEkf
from app.estimation.ellipse_pose import CirclePose, circle_poses
from app.estimation.jitter_lag import jitter, lag
from app.estimation.stereo import Triangulation, triangulate_rig
from app.imaging.marks import draw_marks
from app.imaging.render import Overlay, TargetRenderer
from app.world.scene import square_target
from app.world.stereo_rig import RigCamera, StereoRig

ID = "4c-estimation"
ESTIMATORS = ("ellipse", "4 coplanar points", "6+ points", "EKF", "stereo point", "stereo pose")
KEYS = dict(
    zip(
        ESTIMATORS,
        ("ellipse", "plane", "points6", "ekf", "stereo_point", "stereo_pose"),
        strict=True,
    )
)
STEREO = ("stereo point", "stereo pose")
MOTIONS = ("path", "drift", "still")
PERIOD = 0.04  # [s] one image per camera per tick
RUN_STEPS = 250  # a headless run: 10 s

# --- the target: a plate with an opening, four coplanar dots and four posts ---------------
PLATE_SIDE_M = 0.30
CIRCLE_RADIUS_M = 0.05  # the opening of known diameter (0.1 m), at the plate's centre
CORNERS = square_target(0.2)  # (4,3) on the plate, z = 0
POSTS = np.array([[0.1, 0.0, -0.04], [0.0, 0.1, -0.07], [-0.1, 0.0, -0.10], [0.0, -0.1, -0.13]])
POINTS = np.vstack([CORNERS, POSTS])  # (8,3): z < 0 is toward the cameras
POST_BASES = POSTS * [1.0, 1.0, 0.0]
EDGE_POINTS = 64  # points measured on the opening's edge, for the ellipse fit
# A path along the plate's square and up and down each post (one polyline).
WIREFRAME = np.array([
    CORNERS[0], CORNERS[1], POST_BASES[0], POSTS[0], POST_BASES[0], CORNERS[2], POST_BASES[1],
    POSTS[1], POST_BASES[1], CORNERS[3], POST_BASES[2], POSTS[2], POST_BASES[2], CORNERS[0],
    POST_BASES[3], POSTS[3], POST_BASES[3], CORNERS[1],
])  # fmt: skip

# --- the cameras ----------------------------------------------------------------------------
RIG_CENTRE = (0.0, 0.0, 0.5)  # [m] the middle of the bar carrying the two cameras
INTRINSICS = (Intrinsics(), Intrinsics(focal_m=0.006, principal_point_px=(328.0, 236.0)))
# The plate at rest faces the rig: its z along world +x, its x along world -y, y down.
R_WORLD_TARGET = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])

TRUTH = (40, 40, 40)
GHOST = (230, 40, 200)  # magenta: the estimate
OTHER = (150, 150, 150)  # grey: the other solution, the per-frame estimate
MEASURED_BGR = (60, 190, 60)
GHOST_BGR = (200, 40, 230)
OTHER_BGR = (150, 150, 150)
CAPTIONS = ("camera 1: the single camera", "camera 2: the stereo partner")
PLOT_ROWS = 500  # the plots show the last 20 s
TRAIL_ROWS = 150

G_EST, G_SCENE, G_CAL, G_EKF = "estimator", "target and noise", "calibration", "EKF"
PARAMS = (
    Param("estimator", "choice", "ellipse", "what estimates the target: the ellipse of the "
          "opening, 4 coplanar points, 6+ points (DLT), the EKF, or the two cameras",
          choices=ESTIMATORS, group=G_EST),
    Param("noise_px", "float", 0.5, "std of the Gaussian noise on every measured pixel "
          "coordinate (points and edge points)", "px", 0.0, 5.0, 0.05, group=G_SCENE),
    Param("motion", "choice", "path", "path: the plate sways smoothly (it accelerates); "
          "drift: constant velocity and turn rate, back and forth every 8 s; still",
          choices=MOTIONS, live=False, group=G_SCENE),
    Param("speed", "float", 1.0, "how fast the plate goes along its motion", "x", 0.0, 3.0,
          0.1, live=False, group=G_SCENE),
    Param("distance_m", "float", 1.0, "distance of the plate from the cameras (the path "
          "scales with it)", "m", 0.5, 4.0, 0.05, live=False, group=G_SCENE),
    Param("focal_error", "float", 0.0, "error of camera 1's focal length as believed by the "
          "estimators (not DLT, which estimates it)", "fraction", -0.3, 0.3, 0.01,
          group=G_CAL),
    Param("rotation_error_deg", "float", 0.0, "error of camera 2's orientation as believed "
          "by the stereo estimators", "deg", 0.0, 5.0, 0.05, group=G_CAL),
    Param("baseline_m", "float", 0.4, "distance between the two cameras", "m", 0.05, 1.5,
          0.05, live=False, group=G_CAL),
    Param("ekf_accel", "float", 0.1, "process noise: the std of the acceleration the filter "
          "expects; small = smooth but late", "m/s²", 0.0005, 5.0, 0.0005, group=G_EKF),
    Param("ekf_angular_accel", "float", 30.0, "process noise of the rotation: the std of the "
          "angular acceleration the filter expects", "deg/s²", 0.05, 1000.0, 0.05,
          group=G_EKF),
    Param("seed", "int", 0, "seed of the pixel noise", "", 0, 2**31 - 1, 1, live=False),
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


# --- the motion -----------------------------------------------------------------------------
def _triangle(s: np.ndarray, leg: float = 8.0) -> np.ndarray:
    """Back and forth between -leg and leg at unit speed: s while 0 <= s <= leg [s]."""
    phase = np.mod(s + leg, 4.0 * leg) - leg  # in [-leg, 3 leg)
    return np.where(phase <= leg, phase, 2.0 * leg - phase)


def path(params, t) -> tuple[np.ndarray, np.ndarray]:
    """The plate's offset from its rest position [m] (world) and its rotation vector
    ``theta u`` [rad] in its own frame (``R = R0 exp(theta u)``), at the times ``t`` (N,) [s].

    path: a sway of periods 5-11 s; drift: along a fixed line at constant speed while
    turning about a fixed axis at a constant rate (what a constant-velocity model assumes),
    reversing every 8 s."""
    s = params["speed"] * np.atleast_1d(np.asarray(t, dtype=float))
    if params["motion"] == "still":
        s = np.zeros_like(s)
    a = 0.1 * params["distance_m"]  # [m] the sway scales with the distance
    if params["motion"] == "drift":
        d = _triangle(s) / 8.0  # -1 .. 1 over a leg
        offset = np.column_stack([0.3 * a * d, a * d, 0.5 * a * d])
        turn = np.radians(np.column_stack([20.0 * d, -20.0 * d, 25.0 * d]))
        return offset, turn
    w = 2.0 * np.pi
    offset = np.column_stack(
        [0.6 * a * np.sin(w * s / 9.0), a * np.sin(w * s / 7.0), 0.7 * a * np.sin(w * s / 5 + 0.5)]
    )
    turn = np.radians(
        np.column_stack(
            [
                25.0 * np.sin(w * s / 8.0),
                25.0 * np.sin(w * s / 6.0 + 1.0),
                30.0 * np.sin(w * s / 11.0),
            ]
        )
    )
    return offset, turn


def rest_position(params) -> np.ndarray:
    return np.array([params["distance_m"], 0.0, RIG_CENTRE[2]])


def T_world_target(params, t: float) -> np.ndarray:
    """The true pose of the plate at time ``t`` [s]."""
    offset, turn = path(params, [t])
    R = R_WORLD_TARGET @ geo.angle_axis_to_rotation(turn[0])
    return geo.make_pose(R, rest_position(params) + offset[0])


def positions_in(params, T_cam_world: np.ndarray, t) -> np.ndarray:
    """The plate's origin (N,3) [m] at the times ``t`` (N,), in a camera's frame."""
    offset, _ = path(params, t)
    return geo.transform_points(T_cam_world, rest_position(params) + offset)


# --- the setup: cameras with their beliefs ----------------------------------------------------
def make_rig(params) -> StereoRig:
    """The two cameras aimed at the plate's rest position, with the believed calibrations."""
    rig = StereoRig.verging(RIG_CENTRE, rest_position(params), params["baseline_m"], INTRINSICS)
    rig = rig.replace_camera(0, rig[0].with_errors(focal_error=params["focal_error"]))
    camera2 = rig[1].with_errors(rotation_error_deg=params["rotation_error_deg"])
    return rig.replace_camera(1, camera2)


def ekf_settings(params) -> EkfSettings:
    return EkfSettings(
        accel_std=params["ekf_accel"],
        angular_accel_std=np.radians(params["ekf_angular_accel"]),
        noise_px=params["noise_px"],
    )


# --- one frame: measurements and every estimate -------------------------------------------------
@dataclass
class Estimates:
    """Everything measured and estimated at one instant (single-camera poses are c_x_t)."""

    k: int
    t: float
    T_world_target: np.ndarray  # the truth
    T_cam_target: np.ndarray  # the truth in camera 1
    px: list[np.ndarray]  # measured pixels (8,2) of the points, per camera (NaN: not seen)
    edge_px: np.ndarray | None = None  # measured edge points of the opening (camera 1)
    ellipse: fp.Ellipse | None = None
    circles: tuple[CirclePose, ...] = ()  # the two solutions, the one nearer the truth first
    plane_linear: np.ndarray | None = None  # from the homography
    plane: pnp.Refinement | None = None
    ippe: list = field(default_factory=list)  # [(T, rms_px)], best first
    dlt_calibration: np.ndarray | None = None
    dlt_pose: np.ndarray | None = None
    points6: pnp.Refinement | None = None
    ekf: PoseEkf | None = None  # the filter after this frame's update
    stereo: Triangulation | None = None
    stereo_pose: AbsoluteOrientation | None = None
    notes: dict[str, str] = field(default_factory=dict)  # key -> why there is no estimate
    errors: dict[str, tuple[float, float]] = field(default_factory=dict)  # key -> (mm, deg)

    def T_cam_estimate(self, key: str) -> np.ndarray | None:
        """The pose estimate of a single-camera estimator (c_x_t), if any."""
        if key == "plane" and self.plane is not None:
            return self.plane.T_cam_obj
        if key == "points6" and self.points6 is not None:
            return self.points6.T_cam_obj
        if key == "ekf" and self.ekf is not None:
            return self.ekf.T
        return None


def measure_edge(
    camera: RigCamera, T_cam_target: np.ndarray, noise_px: float, rng: np.random.Generator
) -> np.ndarray | None:
    """``EDGE_POINTS`` points on the opening's exact image ellipse, plus Gaussian noise
    (drawn in any case); None if the ellipse is not wholly in the image."""
    noise = rng.normal(0.0, 1.0, (EDGE_POINTS, 2)) * noise_px
    H = fp.homography(T_cam_target, camera.intrinsics.K)
    exact = fp.ellipse_from_conic(fp.conic_image(H, fp.circle_conic((0.0, 0.0), CIRCLE_RADIUS_M)))
    if exact is None:
        return None
    points = exact.boundary(EDGE_POINTS) + noise
    return points if np.all(camera.intrinsics.in_image(points)) else None


def measure(rig: StereoRig, params, k: int) -> tuple[Estimates, np.random.Generator]:
    """The truth at sample ``k`` and the points measured in both cameras; and the noise
    stream, to draw the edge points from next (a run is a pure function of the seed)."""
    t = k * PERIOD
    Tw = T_world_target(params, t)
    rng = np.random.default_rng([params["seed"], k])
    px = rig.measure(geo.transform_points(Tw, POINTS), params["noise_px"], rng)
    return Estimates(k, t, Tw, rig[0].T_cam_world @ Tw, px), rng


def estimate(rig: StereoRig, params, k: int, ekf_prior: PoseEkf | None) -> Estimates:
    """Measure the plate at sample ``k`` and run every estimator on the measurements.

    ``ekf_prior`` is the filter after the previous sample (None: start it from this sample's
    6+ point estimate); it is copied, not changed.
    """
    e, rng = measure(rig, params, k)
    intr = rig[0].intrinsics_believed
    _ellipse(e, rig[0], params["noise_px"], rng)
    _plane(e, intr)
    _points6(e, intr)
    prior = ekf_prior.copy() if ekf_prior is not None else None
    e.ekf = ekf_step(prior, e, ekf_settings(params), intr)
    if e.ekf is None:
        e.notes["ekf"] = "waiting for a first 6+ point estimate to start from"
    else:
        e.errors["ekf"] = pose_error(e.T_cam_target, e.ekf.T)
    _stereo(e, rig)
    return e


def ekf_step(
    ekf: PoseEkf | None, e: Estimates, settings: EkfSettings, intr: Intrinsics
) -> PoseEkf | None:
    """The filter after frame ``e``: ``ekf`` (changed in place) predicted one period and
    corrected with camera 1's points; with no filter yet, one started from the frame's 6+
    point estimate (None if there is none)."""
    if ekf is None:
        if e.points6 is None:
            return None
        return PoseEkf(e.points6.T_cam_obj, POINTS, intr, settings)
    ekf.settings, ekf.intrinsics = settings, intr
    ekf.predict(PERIOD)
    ekf.update(e.px[0])
    return ekf


def _ellipse(e: Estimates, camera: RigCamera, noise_px: float, rng) -> None:
    """The opening's ellipse -> its centre and normal (two solutions), camera 1."""
    e.edge_px = measure_edge(camera, e.T_cam_target, noise_px, rng)
    if e.edge_px is None:
        e.notes["ellipse"] = "the opening is not wholly in the image"
        return
    e.ellipse = fp.ellipse_from_fit(cv2.fitEllipse(e.edge_px.astype(np.float32)))
    solutions = circle_poses(e.ellipse, camera.intrinsics_believed, CIRCLE_RADIUS_M)
    if not solutions:
        e.notes["ellipse"] = "the fitted conic is not the image of a circle"
        return
    c, n = e.T_cam_target[:3, 3], e.T_cam_target[:3, 2]
    e.circles = tuple(sorted(solutions, key=lambda s: circle_error(s, c, n)[::-1]))
    e.errors["ellipse"] = circle_error(e.circles[0], c, n)


def circle_error(s: CirclePose, centre_cam, normal_cam) -> tuple[float, float]:
    """(centre error [mm], angle between the normals [deg]) of a circle solution."""
    angle = np.degrees(np.arccos(np.clip(s.normal_cam @ normal_cam, -1.0, 1.0)))
    return 1e3 * float(np.linalg.norm(s.centre_cam - centre_cam)), float(angle)


def _plane(e: Estimates, intr: Intrinsics) -> None:
    """4 coplanar points: the homography's pose, refined; IPPE's two solutions."""
    if np.all(np.isfinite(e.px[0][:4])):
        e.plane_linear = pnp.pose_from_plane(CORNERS, e.px[0][:4], intr)
        e.ippe = pnp.ippe_solutions(CORNERS, e.px[0][:4], intr)
    if e.plane_linear is None:
        e.notes["plane"] = "the four dots are not all in the image"
        return
    e.plane = pnp.refine_pose(e.plane_linear, CORNERS, e.px[0][:4], intr)
    e.errors["plane"] = pose_error(e.T_cam_target, e.plane.T_cam_obj)


def _points6(e: Estimates, intr: Intrinsics) -> None:
    """6+ points: DLT -> K and the pose; refined with the believed K."""
    seen = np.all(np.isfinite(e.px[0]), axis=1)
    found = pnp.dlt(POINTS[seen], e.px[0][seen]) if seen.sum() >= 6 else None
    if found is None:
        e.notes["points6"] = (
            f"only {int(seen.sum())} of the 8 points in the image (6 needed)"
            if seen.sum() < 6
            else "the points in view are (nearly) coplanar: the DLT has no unique solution"
        )
        return
    e.dlt_calibration, e.dlt_pose = pnp.decompose_projection(found[0])
    e.points6 = pnp.refine_pose(e.dlt_pose, POINTS[seen], e.px[0][seen], intr)
    e.errors["points6"] = pose_error(e.T_cam_target, e.points6.T_cam_obj)


def _stereo(e: Estimates, rig: StereoRig) -> None:
    """Two cameras: every point by (36), then the pose by absolute orientation."""
    e.stereo = triangulate_rig(rig, e.px)
    truth = geo.transform_points(e.T_world_target, POINTS)
    both = np.all(np.isfinite(e.stereo.points_a), axis=1)
    if not both.any():
        e.notes["stereo_point"] = "no point is seen by both cameras"
    else:
        miss = np.linalg.norm(e.stereo.points_a[both] - truth[both], axis=1)
        e.errors["stereo_point"] = (1e3 * float(miss.mean()), float("nan"))
    e.stereo_pose = absolute_orientation(POINTS, e.stereo.points_a)
    if e.stereo_pose is None:
        e.notes["stereo_pose"] = "fewer than 3 points (not in a line) seen by both cameras"
    else:
        e.errors["stereo_pose"] = pose_error(e.T_world_target, e.stereo_pose.T_a_obj)


# --- the loop -------------------------------------------------------------------------------
def _live_key(params) -> tuple:
    return tuple(params[p.name] for p in PARAMS if p.live)


def frame(loop: SceneLoop) -> Estimates:
    """The estimates at the loop's sample (kept until it or a live parameter changes)."""
    key = (loop.k, _live_key(loop.params))
    cached = loop.state.get("frame")
    if cached is None or cached[0] != key:
        cached = (key, estimate(loop.state["rig"], loop.params, loop.k, loop.state["ekf"]))
        loop.state["frame"] = cached
    return cached[1]


def build(params) -> SceneLoop:
    loop = SceneLoop(params, draw, advance, PERIOD, run_steps=RUN_STEPS, metrics=metrics)
    loop.state.update(ekf=None, rig=make_rig(params))
    return loop


def configure(loop: SceneLoop, params) -> None:
    """Live parameters act at the next frame (a new belief of the cameras, noise, filter)."""
    loop.params = dict(params)
    loop.state["rig"] = make_rig(params)


def advance(loop: SceneLoop, dt: float) -> None:
    """Record this frame's errors, keep the filter, then time moves on."""
    e = frame(loop)
    loop.state["ekf"] = e.ekf
    values = {}
    for key in KEYS.values():
        mm, deg = e.errors.get(key, (np.nan, np.nan))
        values[f"{key}_mm"], values[f"{key}_deg"] = mm, deg
    values["ippe_gap_px"], values["ippe_flip"] = ippe_margin(e)
    truth = e.T_cam_target[:3, 3]
    values.update(true_x_mm=1e3 * truth[0], true_y_mm=1e3 * truth[1], true_z_mm=1e3 * truth[2])
    for key in ("points6", "ekf"):
        T = e.T_cam_estimate(key)
        p = T[:3, 3] if T is not None else np.full(3, np.nan)
        values.update({f"{key}_{c}_mm": 1e3 * p[i] for i, c in enumerate("xyz")})
    loop.record(**values)


def ippe_margin(e: Estimates) -> tuple[float, float]:
    """IPPE's two planar solutions: (reprojection error of the second minus the first [px],
    1 if the better-fitting one is the farther from the truth (a flip), else 0)."""
    if len(e.ippe) < 2:
        return float("nan"), float("nan")
    (T1, r1), (T2, r2) = e.ippe[:2]
    flip = pose_error(e.T_cam_target, T1)[1] > pose_error(e.T_cam_target, T2)[1]
    return r2 - r1, float(flip)


def metrics(loop: SceneLoop) -> dict:
    """Mean errors over the run, per estimator; the filter's jitter and lag beside 6+ points."""
    out: dict = {"samples": len(loop.rows)}
    if not loop.rows:
        return out
    for key in KEYS.values():
        for unit in ("mm", "deg"):
            v = np.array([r[f"{key}_{unit}"] for r in loop.rows])
            if np.isfinite(v).any():
                out[f"{key}_mean_error_{unit}"] = float(np.nanmean(v))
    out.update(smoothing(loop.rows, loop.params))
    return out


def smoothing(rows: list[dict], params) -> dict:
    """Jitter [mm] and lag [ms] of the 6+ point estimate and of the EKF, from recorded rows
    (after the first second, which belongs to the filter's start)."""
    rows = [r for r in rows if r["t"] >= 1.0]
    if len(rows) < 10:
        return {}
    t = np.array([r["t"] for r in rows])
    T_cam1_world = make_rig(params)[0].T_cam_world
    truth = np.array([[r[f"true_{c}_mm"] for c in "xyz"] for r in rows]) / 1e3
    out = {}
    for key in ("points6", "ekf"):
        est = np.array([[r[f"{key}_{c}_mm"] for c in "xyz"] for r in rows]) / 1e3
        out[f"{key}_jitter_mm"] = 1e3 * jitter(est - truth)
        moving = params["motion"] != "still" and params["speed"] > 0
        out[f"{key}_lag_ms"] = (
            1e3 * lag(t, est, lambda tt: positions_in(params, T_cam1_world, tt), 1.0)
            if moving
            else float("nan")
        )
    return out


# --- images -------------------------------------------------------------------------------------
@functools.cache
def _renderer(intrinsics: Intrinsics) -> TargetRenderer:
    """The plate (its four dots, and the opening drawn into its texture) for one camera."""
    renderer = TargetRenderer(intrinsics, CORNERS, PLATE_SIDE_M)
    n = renderer.texture.shape[0]
    sub = 16
    centre = int(round((n / 2.0 - 0.5) * sub))
    radius = int(round(CIRCLE_RADIUS_M * n / PLATE_SIDE_M * sub))
    cv2.circle(renderer.texture, (centre, centre), radius, (45, 40, 38), -1, cv2.LINE_AA, 4)
    renderer.texture.flags.writeable = False
    return renderer


def _texture_rgb() -> np.ndarray:
    return np.ascontiguousarray(_renderer(INTRINSICS[0]).texture[:, :, ::-1])


def _px(camera_intr: Intrinsics, T_cam_obj: np.ndarray, P_obj: np.ndarray) -> np.ndarray:
    X = geo.transform_points(T_cam_obj, P_obj)
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = camera_intr.focal_m * X[:, :2] / X[:, 2:3]
    uv[X[:, 2] <= 1e-6] = np.nan
    return camera_intr.image_to_px(uv)


def _polyline(image, points_px, color, thickness=1, closed=False) -> None:
    p = np.asarray(points_px, dtype=float)
    if not np.all(np.isfinite(p)) or np.abs(p).max() > 1e5:
        return
    poly = np.round(p * 16).astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(image, [poly], closed, color, thickness, cv2.LINE_AA, 4)


def camera_image(
    camera: RigCamera, e: Estimates, index: int, estimator: str, message: str = ""
) -> np.ndarray:
    """Camera ``index``'s image (RGB): the plate and its posts as the camera sees them, the
    measured features (green) and the estimate as it would project (magenta)."""
    T_cam_target = camera.T_cam_world @ e.T_world_target
    image = _renderer(camera.intrinsics).render(T_cam_target, Overlay(message=message))
    bases = _px(camera.intrinsics, T_cam_target, POST_BASES)
    tops = _px(camera.intrinsics, T_cam_target, POSTS)
    depth = geo.transform_points(T_cam_target, POSTS)[:, 2]
    for b, p, z in zip(bases, tops, depth, strict=True):
        _polyline(image, [b, p], (90, 90, 90), 3)
        r = 0.012 * camera.intrinsics.focal_px[0] / max(z, 1e-3)
        draw_marks(image, p[None], (20, 20, 20), "dot", r)
    key = KEYS[estimator]
    believed = camera.intrinsics_believed
    if key == "ellipse" and index == 0:
        if e.edge_px is not None:
            draw_marks(image, e.edge_px, MEASURED_BGR, "dot", 1.5)
        if e.ellipse is not None:
            _polyline(image, e.ellipse.boundary(120), MEASURED_BGR, 1, closed=True)
        for s, color in zip(e.circles, (GHOST_BGR, OTHER_BGR), strict=False):
            tip = s.centre_cam - 0.08 * s.normal_cam  # the normal, drawn toward the camera
            ends = _px(believed, np.eye(4), np.array([s.centre_cam, tip]))
            if np.all(np.isfinite(ends)):
                a, b = (tuple(int(round(c * 16)) for c in q) for q in ends)
                cv2.arrowedLine(image, a, b, color, 2, cv2.LINE_AA, 4, 0.2)
        return image[:, :, ::-1].copy()
    draw_marks(image, e.px[index], MEASURED_BGR, "ring", 6)
    T_est = None
    if key == "stereo_pose" and e.stereo_pose is not None:
        T_est = geo.inverse(camera.T_world_cam_believed) @ e.stereo_pose.T_a_obj
    elif index == 0:
        T_est = e.T_cam_estimate(key)
        if key == "plane" and len(e.ippe) > 1:
            _polyline(image, _px(believed, e.ippe[1][0], WIREFRAME), OTHER_BGR)
    if key == "stereo_point" and e.stereo is not None:
        P_cam = geo.transform_points(geo.inverse(camera.T_world_cam_believed), e.stereo.points_a)
        draw_marks(image, _px(believed, np.eye(4), P_cam), GHOST_BGR, "cross", 5)
    if T_est is not None:
        _polyline(image, _px(believed, T_est, WIREFRAME), GHOST_BGR, 2)
    return image[:, :, ::-1].copy()


# --- the view ---------------------------------------------------------------------------------
def _ghost_pose(loop: SceneLoop, e: Estimates, key: str) -> np.ndarray | None:
    """The estimate as a world pose (single-camera ones placed from camera 1's true pose)."""
    if key == "stereo_pose":
        return e.stereo_pose.T_a_obj if e.stereo_pose is not None else None
    T = e.T_cam_estimate(key)
    return loop.state["rig"][0].T_world_cam @ T if T is not None else None


def _circle_world(T_world_cam: np.ndarray, s: CirclePose, n: int = 48) -> np.ndarray:
    """The solution's circle (n + 1 points) in the world, lifted 3 mm off its plane toward
    the camera so that it is not hidden in the plate it should lie on."""
    a = np.linspace(0.0, 2.0 * np.pi, n + 1)
    ring = np.column_stack([CIRCLE_RADIUS_M * np.cos(a), CIRCLE_RADIUS_M * np.sin(a),
                            np.full_like(a, -0.003)])  # fmt: skip
    return geo.transform_points(T_world_cam @ s.frame(), ring)


def draw(loop: SceneLoop) -> View:
    e = frame(loop)
    p = loop.params
    rig: StereoRig = loop.state["rig"]
    estimator = p["estimator"]
    key = KEYS[estimator]
    note = e.notes.get(key, "")
    message = f"{estimator}: no estimate, {note}" if note else ""
    cams = (0, 1) if estimator in STEREO else (0,)
    images = [
        camera_image(rig[i], e, i, estimator, message) if i in cams else None for i in range(2)
    ]
    frusta, panels = rig_views(rig, images, CAPTIONS)
    Tw = e.T_world_target
    truth_points = geo.transform_points(Tw, POINTS)
    frames = [Frame("world", np.eye(4), 0.1, "0"), Frame("target", Tw, 0.08, "t")]
    frames += [Frame(c.name, c.T_world_cam, 0.06, f"c{i + 1}") for i, c in enumerate(rig.cameras)]
    points = [PointSet("target points", truth_points, TRUTH, 0.014)]
    lines = [
        Polyline(f"post {i + 1}", geo.transform_points(Tw, np.array([b, q])), (90, 90, 90), 0.006)
        for i, (b, q) in enumerate(zip(POST_BASES, POSTS, strict=True))
    ]
    arrows = []
    ghost = _ghost_pose(loop, e, key)
    if ghost is not None:
        frames.append(Frame("estimate", ghost, 0.1, "t̂"))
        lines.append(Polyline("estimate", geo.transform_points(ghost, WIREFRAME), GHOST, 0.003))
    T_wc1 = rig[0].T_world_cam
    if key == "ellipse":
        for i, (s, color) in enumerate(zip(e.circles, (GHOST, OTHER), strict=False)):
            name = "estimate: circle" if i == 0 else "other solution: circle"
            lines.append(Polyline(name, _circle_world(T_wc1, s), color, 0.004))
            c = geo.transform_points(T_wc1, s.centre_cam[None])
            toward_camera = -(T_wc1[:3, :3] @ s.normal_cam)[None]  # as in the image
            arrows.append(ArrowSet(f"normal {i + 1}", c, toward_camera, color, 0.1))
    if key == "plane" and len(e.ippe) > 1:
        other = T_wc1 @ e.ippe[1][0]
        lines.append(
            Polyline("IPPE's other solution", geo.transform_points(other, WIREFRAME), OTHER, 0.002)
        )
    if key == "ekf" and e.points6 is not None:
        raw = T_wc1 @ e.points6.T_cam_obj
        lines.append(
            Polyline(
                "per-frame estimate (6+ points)", geo.transform_points(raw, WIREFRAME), OTHER, 0.002
            )
        )
    if key in ("stereo_point", "stereo_pose") and e.stereo is not None:
        est = e.stereo.points_a
        ok = np.all(np.isfinite(est), axis=1)
        points.append(PointSet("reconstructed points", est[ok], GHOST, 0.012))
        lines.append(Polyline("rays", _rays(rig, est[ok]), (200, 120, 220), 0.0015))
    lines += _trails(loop, key)
    return View(
        frames=frames,
        cameras=frusta,
        points=points,
        arrows=arrows,
        lines=lines,
        planes=[TexturedPlane("plate", Tw, _texture_rgb(), PLATE_SIDE_M)],
        images=panels,
        plots=_plots(loop),
        readout=readout(loop, e),
        metric=_metric(e, estimator),
    )


def _rays(rig: StereoRig, points_world: np.ndarray) -> np.ndarray:
    """A zig-zag whose every segment is a ray: c1, P1, c2, P2, c1, P3, ... (believed centres)."""
    centres = [c.T_world_cam_believed[:3, 3] for c in rig.cameras[:2]]
    out = [centres[0]]
    for j, P in enumerate(points_world):
        out += [P, centres[(j + 1) % 2]]
    return np.array(out)


def _trails(loop: SceneLoop, key: str) -> list[Polyline]:
    """The plate's origin over the last samples: truth, and the estimate when it is a pose."""
    rows = loop.rows[-TRAIL_ROWS:]
    if len(rows) < 2:
        return []
    T_wc1 = loop.state["rig"][0].T_world_cam
    out = []
    for name, prefix, color in (
        ("trail: truth", "true", TRUTH),
        ("trail: EKF", "ekf", GHOST),
        ("trail: per-frame", "points6", OTHER),
    ):
        if prefix != "true" and key != "ekf":
            continue
        P = np.array([[r[f"{prefix}_{c}_mm"] for c in "xyz"] for r in rows]) / 1e3
        P = P[np.all(np.isfinite(P), axis=1)]
        if len(P) > 1:
            out.append(Polyline(name, geo.transform_points(T_wc1, P), color, 0.002))
    return out


ERROR_LABELS = {  # key -> (position label, rotation label)
    "ellipse": ("centre [mm]", "normal [deg]"),
    "stereo_point": ("mean point error [mm]", None),
}


def _plots(loop: SceneLoop) -> list[Plot]:
    rows = loop.rows[-PLOT_ROWS:]

    def col(name: str) -> np.ndarray:
        return np.array([r[name] for r in rows], dtype=float)

    estimator = loop.params["estimator"]
    key = KEYS[estimator]
    t = col("t")
    pos_label, rot_label = ERROR_LABELS.get(key, ("position [mm]", "rotation [deg]"))
    pos = [(f"{estimator}: {pos_label}", col(f"{key}_mm"), GHOST)]
    rot = [(f"{estimator}: {rot_label}", col(f"{key}_deg"), GHOST)] if rot_label else []
    if key == "ekf":
        pos.append(("per-frame (6+ points) [mm]", col("points6_mm"), OTHER))
        rot.append(("per-frame (6+ points) [deg]", col("points6_deg"), OTHER))
    plots = [Plot("estimation error: position", t, tuple(pos))]
    if rot:
        plots.append(Plot("estimation error: rotation", t, tuple(rot)))
    if key != "ekf":
        return plots
    depth = col("true_z_mm")
    plots.append(
        Plot(
            "depth error in camera 1, estimate - truth [mm]",
            t,
            (
                ("per-frame (6+ points)", col("points6_z_mm") - depth, OTHER),
                ("EKF", col("ekf_z_mm") - depth, GHOST),
            ),
        )
    )
    curve = tradeoff(*_tradeoff_key(loop.params))
    raw = np.full(len(curve["lag_ms"]), curve["raw_jitter_mm"])
    plots.append(
        Plot(
            "EKF: jitter vs lag, process noise from 4x down to 1/64x",
            curve["lag_ms"],
            (("EKF jitter [mm]", curve["jitter_mm"], GHOST), ("per-frame jitter [mm]", raw, OTHER)),
            x_label="lag [ms]",
        )
    )
    return plots


def _metric(e: Estimates, estimator: str) -> str:
    key = KEYS[estimator]
    if key not in e.errors:
        return f"{estimator}: no estimate"
    mm, deg = e.errors[key]
    text = f"{estimator}: error {mm:.2f} mm"
    if np.isfinite(deg):
        text += f", {deg:.2f}°"
    return text


# --- the jitter / lag trade-off ------------------------------------------------------------------
TRADEOFF_FACTORS = (4.0, 1.0, 1 / 4, 1 / 16, 1 / 64)
TRADEOFF_SAMPLES = 250  # 10 s


# What the sweep depends on (its cache key).
TRADEOFF_PARAMS = ("noise_px", "motion", "speed", "distance_m", "focal_error", "baseline_m",
                   "ekf_accel", "ekf_angular_accel", "seed")  # fmt: skip


def _tradeoff_key(params) -> tuple:
    return tuple((n, params[n]) for n in TRADEOFF_PARAMS)


@functools.lru_cache(maxsize=8)
def tradeoff(*items) -> dict[str, np.ndarray]:
    """Jitter [mm], lag [ms] and mean position error [mm] of the EKF with its process noise
    scaled by each of ``TRADEOFF_FACTORS``, on one run of ``TRADEOFF_SAMPLES`` frames (after
    the first second); and those of the per-frame 6+ point estimate on the same frames.
    Sorted by lag."""
    params = {**LESSON.defaults(), **dict(items)}
    rig = make_rig(params)
    intr = rig[0].intrinsics_believed
    frames = [measure(rig, params, k)[0] for k in range(TRADEOFF_SAMPLES)]
    for f in frames:
        _points6(f, intr)
    T_cw = rig[0].T_cam_world
    t = np.array([f.t for f in frames])
    truth = np.array([f.T_cam_target[:3, 3] for f in frames])
    settle = t >= 1.0

    def measures(est: np.ndarray) -> tuple[float, float, float]:
        j = 1e3 * jitter((est - truth)[settle])
        lg = 1e3 * lag(t[settle], est[settle], lambda tt: positions_in(params, T_cw, tt), 2.0)
        return j, lg, 1e3 * float(np.nanmean(np.linalg.norm((est - truth)[settle], axis=1)))

    raw = np.array(
        [
            f.points6.T_cam_obj[:3, 3] if f.points6 is not None else np.full(3, np.nan)
            for f in frames
        ]
    )
    raw_jitter, raw_lag, raw_error = measures(raw)
    jit, lags, errors = [], [], []
    for factor in TRADEOFF_FACTORS:
        s = ekf_settings(
            {
                **params,
                "ekf_accel": factor * params["ekf_accel"],
                "ekf_angular_accel": factor * params["ekf_angular_accel"],
            }
        )
        ekf, est = None, []
        for f in frames:
            ekf = ekf_step(ekf, f, s, intr)
            est.append(ekf.p.copy() if ekf is not None else np.full(3, np.nan))
        j, lg, err = measures(np.array(est))
        jit.append(j)
        lags.append(lg)
        errors.append(err)
    order = np.argsort(lags)
    return {
        "factor": np.array(TRADEOFF_FACTORS)[order],
        "jitter_mm": np.array(jit)[order],
        "lag_ms": np.array(lags)[order],
        "error_mm": np.array(errors)[order],
        "raw_jitter_mm": raw_jitter,
        "raw_lag_ms": raw_lag,
        "raw_error_mm": raw_error,
    }


# --- the readout ------------------------------------------------------------------------------
def _vec(v, scale=1.0, digits=1) -> str:
    return ", ".join(f"{scale * c:.{digits}f}" for c in v)


def _pose_row(label: str, T: np.ndarray, T_true: np.ndarray) -> str:
    """A table row: the position [mm] and the errors of the pose ``T`` against ``T_true``."""
    if T is T_true:
        return f"| {label} | {_vec(1e3 * T[:3, 3], digits=0)} | | |"
    mm, deg = pose_error(T_true, T)
    return f"| {label} | {_vec(1e3 * T[:3, 3], digits=0)} | {mm:.2f} | {deg:.3f} |"


def _pose_table(T_true: np.ndarray, *rows: tuple[str, np.ndarray | None]) -> list[str]:
    """A markdown table of the truth and of the ``(label, pose)`` rows (None: left out)."""
    out = ["| | position [mm] | error [mm] | error [°] |", "|---|---|---|---|"]
    out.append(_pose_row("truth", T_true, T_true))
    return out + [_pose_row(label, T, T_true) for label, T in rows if T is not None]


def readout(loop: SceneLoop, e: Estimates) -> str:
    """The markdown under the images (numbers and literal text only)."""
    estimator = loop.params["estimator"]
    key = KEYS[estimator]
    lines = []
    if key in e.notes:
        lines += [f"**{estimator}: no estimate**: {e.notes[key]}.", ""]
    if key == "ellipse":
        lines += _ellipse_text(e)
    elif key == "plane":
        lines += _plane_text(e)
    elif key == "points6":
        lines += _points6_text(loop, e)
    elif key == "ekf":
        lines += _ekf_text(loop, e)
    else:
        lines += _stereo_text(loop, e, key)
    return "\n".join(lines)


def _ellipse_text(e: Estimates) -> list[str]:
    c, n = e.T_cam_target[:3, 3], e.T_cam_target[:3, 2]
    lines = [
        f"The opening (diameter {2e3 * CIRCLE_RADIUS_M:.0f} mm) seen as an ellipse; "
        f"{EDGE_POINTS} edge points fitted by cv2.fitEllipse, then the cone of its rays "
        "cut in a circle. Camera frame of camera 1."
    ]
    if e.ellipse is not None:
        el = e.ellipse
        lines += [
            "",
            f"ellipse: centre ({el.centre[0]:.1f}, {el.centre[1]:.1f}) px, semi-axes "
            f"{el.a:.2f}, {el.b:.2f} px, φ {np.degrees(el.phi):.1f}°",
        ]
    if not e.circles:
        return lines
    lines += ["", "| | centre [mm] | normal | error [mm] | error [°] |", "|---|---|---|---|---|"]
    lines.append(f"| truth | {_vec(1e3 * c, digits=0)} | {_vec(n, digits=2)} | | |")
    for i, s in enumerate(e.circles):
        miss, angle = circle_error(s, c, n)
        label = "estimate" if i == 0 else "other"
        lines.append(
            f"| {label} | {_vec(1e3 * s.centre_cam, digits=0)} | "
            f"{_vec(s.normal_cam, digits=2)} | {miss:.2f} | {angle:.2f} |"
        )
    if len(e.circles) == 2:
        gap = np.degrees(
            np.arccos(np.clip(e.circles[0].normal_cam @ e.circles[1].normal_cam, -1.0, 1.0))
        )
        lines += [
            "",
            f"Both solutions image to the same ellipse and lie at the same plane "
            f"distance d = {1e3 * e.circles[0].plane_distance_m:.1f} mm; their normals are "
            f"**{gap:.1f}°** apart. One image cannot tell them apart: the estimate is the "
            "one nearer the truth, the other is grey.",
        ]
    centre_px = e.ellipse.centre if e.ellipse is not None else None
    image_of_centre = _px(INTRINSICS[0], np.eye(4), c[None])[0]
    if centre_px is not None:
        lines += [
            "",
            f"The ellipse's centre is {np.linalg.norm(centre_px - image_of_centre):.2f}"
            " px from the image of the circle's centre (lesson 2d).",
        ]
    return lines


def _plane_text(e: Estimates) -> list[str]:
    refined = (f"refined ({e.plane.iterations} it.)", e.plane.T_cam_obj) if e.plane else ("", None)
    ippe = [(f"IPPE {i + 1}", T) for i, (T, _) in enumerate(e.ippe)]
    lines = [
        "Four coplanar dots: their homography gives the pose (linear, unique), then "
        "Levenberg-Marquardt on the reprojection error. OpenCV's IPPE finds two poses.",
        "",
        *_pose_table(e.T_cam_target, ("homography", e.plane_linear), refined, *ippe),
    ]
    if len(e.ippe) == 2:
        (_, r1), (_, r2) = e.ippe
        lines += [
            "",
            f"Reprojection error: IPPE 1 **{r1:.3f} px**, IPPE 2 **{r2:.3f} px** "
            f"(grey). With exact data only one fits exactly: the solution is unique. The "
            "farther the plate, the closer the two errors, and noise can swap them.",
        ]
    return lines


def _points6_text(loop: SceneLoop, e: Estimates) -> list[str]:
    r = e.points6
    refined = (f"refined ({r.iterations} it.)", r.T_cam_obj) if r is not None else ("", None)
    lines = [
        "All eight points (four on the plate, four on posts): the camera matrix "
        "M = K [R | t] by DLT, decomposed into K and the pose, then refined with the "
        "believed K.",
        "",
        *_pose_table(e.T_cam_target, ("DLT", e.dlt_pose), refined),
    ]
    if r is not None:
        lines += [
            "",
            f"reprojection error {r.rms_start_px:.3f} px (DLT) → {r.rms_px:.3f} px (refined)",
        ]
    if e.dlt_calibration is not None:
        K0 = loop.state["rig"][0].intrinsics.K
        Kb = loop.state["rig"][0].intrinsics_believed.K
        lines += ["", "| K [px] | f_x | f_y | c_x | c_y | skew |", "|---|---|---|---|---|---|"]
        for label, K in (("true", K0), ("from the DLT", e.dlt_calibration), ("believed", Kb)):
            lines.append(
                f"| {label} | {K[0, 0]:.1f} | {K[1, 1]:.1f} | {K[0, 2]:.1f} | "
                f"{K[1, 2]:.1f} | {K[0, 1]:.2f} |"
            )
    return lines


def _ekf_text(loop: SceneLoop, e: Estimates) -> list[str]:
    raw = e.points6.T_cam_obj if e.points6 is not None else None
    ekf = e.ekf.T if e.ekf is not None else None
    lines = [
        "An extended Kalman filter on the image points of all eight points: constant "
        "velocity, the rotation kept as a matrix with a small-angle error state. Grey: "
        "the per-frame 6+ point estimate it smooths.",
        "",
        *_pose_table(e.T_cam_target, ("per frame (6+ points)", raw), ("EKF", ekf)),
    ]
    if e.ekf is not None:
        v, w = e.ekf.v, np.degrees(e.ekf.w)
        lines += ["", f"velocity {_vec(1e3 * v)} mm/s, angular velocity {_vec(w)} deg/s"]
    m = smoothing(loop.rows[-PLOT_ROWS:], loop.params)
    if m:
        lag_text = lambda x: f"{x:.0f} ms" if np.isfinite(x) else "—"  # noqa: E731
        lines += [
            "",
            "| the last 20 s | jitter [mm] | lag |",
            "|---|---|---|",
            f"| per frame | {m['points6_jitter_mm']:.3f} | {lag_text(m['points6_lag_ms'])} |",
            f"| EKF | {m['ekf_jitter_mm']:.3f} | {lag_text(m['ekf_lag_ms'])} |",
            "",
            "Jitter: the std of the error's sample-to-sample part (second differences "
            "/ √6). Lag: the delay that best aligns the estimate with the truth.",
        ]
    return lines


def _stereo_text(loop: SceneLoop, e: Estimates, key: str) -> list[str]:
    rig: StereoRig = loop.state["rig"]
    lines = [
        f"Two cameras {1e3 * rig.baseline_m:.0f} mm apart; each point from both images "
        "by the four equations (36), least squares. World frame."
    ]
    if e.stereo is None:
        return lines
    truth = geo.transform_points(e.T_world_target, POINTS)
    lines += ["", "| point | reconstructed [mm] | error [mm] | cond(A) |", "|---|---|---|---|"]
    names = ["dot 1", "dot 2", "dot 3", "dot 4", "post 1", "post 2", "post 3", "post 4"]
    for j, name in enumerate(names):
        P = e.stereo.points_a[j]
        if np.all(np.isfinite(P)):
            lines.append(
                f"| {name} | {_vec(1e3 * P, digits=0)} | "
                f"{1e3 * np.linalg.norm(P - truth[j]):.2f} | "
                f"{e.stereo.condition[j]:.0f} |"
            )
        else:
            lines.append(f"| {name} | not seen by both cameras | | |")
    if key == "stereo_pose" and e.stereo_pose is not None:
        ao = e.stereo_pose
        lines += [
            "",
            "Absolute orientation (SVD) of the model onto the reconstructed points:",
            "",
            *_pose_table(e.T_world_target, ("estimate", ao.T_a_obj)),
            "",
            f"fit residual {1e3 * ao.rms_m:.2f} mm; V Uᵀ was a reflection: "
            f"{'yes, corrected' if ao.reflection_corrected else 'no'}",
        ]
    return lines


# --- guided steps -------------------------------------------------------------------------------
def _error_now(loop: SceneLoop, key: str) -> float:
    """The current frame's position error [mm] of an estimator (inf: none)."""
    return frame(loop).errors.get(key, (np.inf, np.inf))[0]


def _flipped(loop: SceneLoop) -> bool:
    return any(r.get("ippe_flip") == 1.0 for r in loop.rows)


STEPS = (
    Step(
        "A circle of known size",
        "The plate has a dark circular **opening of known diameter** (100 mm). Its image is an "
        "ellipse, five numbers. The rays through the ellipse form a cone; only a few planes cut "
        "that cone in a circle of the right size, and each gives the circle's **centre** "
        "(so its depth) and its plane's **normal**. The magenta ring and arrow are the "
        "estimate, the thin green outline the ellipse fitted to the noisy edge points.",
        "Press Play: the estimate follows the opening; the readout gives depth and normal.",
        lambda loop, p: p["estimator"] == "ellipse" and loop.k >= 25,
    ),
    Step(
        "One ellipse, two circles",
        "The cone is cut in a circle by **two** families of planes: there are two solutions, "
        "at the same distance of the plane, with different normals (grey: the other one). "
        "Both give exactly the same image. They merge when the plate faces the camera "
        "squarely and separate as it tilts.",
        "Set noise_px = 0: the estimate lands on the truth to well under a micrometre... and "
        "the grey solution is still there, just as exact a fit.",
        lambda loop, p: p["estimator"] == "ellipse" and _error_now(loop, "ellipse") < 0.01,
    ),
    Step(
        "Four coplanar points",
        "With four dots on one plane, the image is a homography of the plate, "
        "x ~ K [r1 r2 t] (X, Y, 1): it gives the pose **uniquely**, here refined by "
        "Levenberg-Marquardt. OpenCV's IPPE returns the two local minima of the reprojection "
        "error of a plane: the readout lists both and their errors.",
        "Set estimator = 4 coplanar points and compare the reprojection errors of IPPE 1 and 2.",
        lambda loop, p: p["estimator"] == "4 coplanar points" and len(frame(loop).ippe) == 2,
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
            p["estimator"] == "4 coplanar points" and p["distance_m"] >= 2.5 and _flipped(loop)
        ),
    ),
    Step(
        "Six or more points: the camera matrix",
        "Add the four posts: eight points not on one plane. The direct linear transformation "
        "solves x ~ M (P, 1) for the 3x4 camera matrix M = K [R | t] without knowing the "
        "camera; an RQ decomposition splits it into the calibration K and the pose. "
        "Refinement then uses the believed K.",
        "Set estimator = 6+ points (and distance_m back to 1): the readout compares the K of "
        "the DLT with the true one.",
        lambda loop, p: p["estimator"] == "6+ points" and frame(loop).dlt_calibration is not None,
    ),
    Step(
        "A wrong focal length",
        "Pose estimation needs the camera's calibration. With a focal length believed 10 % too "
        "long, the refined pose moves away along the optical axis (depth scales with the focal "
        "length) while it still reprojects onto the measured points; the DLT, which estimates "
        "K itself, is not fooled.",
        "Set focal_error = 0.1 and compare the DLT and refined rows.",
        lambda loop, p: p["estimator"] == "6+ points" and abs(p["focal_error"]) >= 0.05,
    ),
    Step(
        "Noise",
        "Every estimate is a function of measured pixels. More noise, larger error: the "
        "check averages it over seeds and frames at 0.25, 0.5, 1 and 2 px for every estimator.",
        "Set focal_error back to 0 and noise_px = 2; watch the error plot grow.",
        lambda loop, p: p["noise_px"] >= 2.0 and loop.k >= 25,
    ),
    Step(
        "Smoothing: an extended Kalman filter",
        "The EKF keeps the pose and its velocity, predicts them one frame ahead (constant "
        "velocity) and corrects them with the image points. It averages the noise of many "
        "frames: magenta is the filter, grey the per-frame 6+ point estimate it smooths. The "
        "readout measures both: **jitter** and **lag**.",
        "Set estimator = EKF (noise_px = 1) and play for a few seconds; see the depth error plot.",
        lambda loop, p: p["estimator"] == "EKF" and loop.k >= 50,
    ),
    Step(
        "Jitter against lag",
        "The process noise says how much the filter expects the target to accelerate. Small: "
        "it trusts its prediction, smooths more, and is late whenever the plate accelerates. "
        "The Plots tab sweeps it from 4x down to 1/64x of the current setting: jitter falls "
        "as lag grows. The defaults follow this sway well; smooth more and the lag shows.",
        "Set ekf_accel = 0.002 and ekf_angular_accel = 0.5 (1/50 of the defaults): the EKF's "
        "depth error turns into a smooth, late wave, the readout's lag grows to tens of "
        "milliseconds, and its error is now larger than the per-frame estimate's.",
        lambda loop, p: p["estimator"] == "EKF" and p["ekf_accel"] <= 0.01 and loop.k >= 50,
    ),
    Step(
        "No lag when the model is right",
        "The lag comes from acceleration, which the constant-velocity model does not expect. "
        "When the plate drifts at constant speed and turn rate, the model is exact: the filter "
        "catches up and stays on the truth, until the motion reverses.",
        "Set motion = drift (the run restarts), estimator = EKF, and play past a reversal (8 s).",
        lambda loop, p: p["estimator"] == "EKF" and p["motion"] == "drift" and loop.k >= 50,
    ),
    Step(
        "Two cameras: a point from four equations (36)",
        "A point's image in one camera is a ray. Written out, each image gives two equations "
        "linear in the point, A_i P = b_i (36); two cameras give four equations in three "
        "unknowns, solved by least squares. No model of the object is needed.",
        "Set estimator = stereo point: both images, the rays, and each point's error.",
        lambda loop, p: p["estimator"] == "stereo point",
    ),
    Step(
        "Stereo pose, and the orientation of a camera",
        "From the reconstructed points, the plate's pose is an absolute orientation problem, "
        "solved in closed form by the SVD. But the reconstruction trusts the cameras' poses: "
        "a small error in one camera's orientation moves every point (tutorial IV-D).",
        "Set estimator = stereo pose, then rotation_error_deg = 0.5: the error grows from "
        "about 1 mm to over 10 mm.",
        lambda loop, p: p["estimator"] == "stereo pose" and p["rotation_error_deg"] >= 0.3,
    ),
)


# --- checks -------------------------------------------------------------------------------------
NOISE_FREE_TOLERANCE = {  # key -> ([mm], [deg]); the ellipse's fit is in float32 (cv2)
    "ellipse": (1e-3, 1e-3),
    "plane": (1e-6, 1e-6),
    "points6": (1e-6, 1e-6),
    "ekf": (1e-6, 1e-6),
    "stereo_point": (1e-6, None),
    "stereo_pose": (1e-6, 1e-6),
}
NOISE_LEVELS = (0.25, 0.5, 1.0, 2.0)  # [px]
NOISE_SEEDS = (0, 1, 2)
NOISE_SAMPLES = 25  # frames per seed (1 s): the EKF's part includes its start
EKF_DRIFT_SAMPLES = 190  # 7.6 s, before the drift reverses at 8 s


def run_errors(params, samples: int) -> dict[str, np.ndarray]:
    """Each estimator's errors (samples, 2) [mm, deg] over the first ``samples`` frames."""
    rig = make_rig(params)
    prior = None
    out = {key: np.full((samples, 2), np.nan) for key in KEYS.values()}
    for k in range(samples):
        e = estimate(rig, params, k, prior)
        prior = e.ekf
        for key, err in e.errors.items():
            out[key][k] = err
    return out


def _ekf_drift_error() -> tuple[float, float]:
    """The EKF's error [mm, deg] at the end of a noise-free constant-velocity leg."""
    params = LESSON.resolve({"noise_px": 0.0, "motion": "drift"})
    rig = make_rig(params)
    intr = rig[0].intrinsics_believed
    ekf = None
    for k in range(EKF_DRIFT_SAMPLES):
        e, _ = measure(rig, params, k)
        if ekf is None:
            _points6(e, intr)
        ekf = ekf_step(ekf, e, ekf_settings(params), intr)
    return pose_error(e.T_cam_target, ekf.T)


def check_noise_free() -> CheckResult:
    params = LESSON.resolve({"noise_px": 0.0})
    rig = make_rig(params)
    frames = [estimate(rig, params, k, None) for k in range(0, 250, 25)]
    worst = {
        key: (max(f.errors[key][0] for f in frames), max(f.errors[key][1] for f in frames))
        for key in NOISE_FREE_TOLERANCE
        if key != "ekf"
    }
    complete = all(key in f.errors for f in frames for key in worst)
    worst["ekf"] = _ekf_drift_error()
    ok = complete
    parts = []
    for key, (mm, deg) in worst.items():
        tol_mm, tol_deg = NOISE_FREE_TOLERANCE[key]
        ok &= mm <= tol_mm and (tol_deg is None or deg <= tol_deg)
        parts.append(f"{key} {mm:.1e} mm" + (f" / {deg:.1e}°" if tol_deg else ""))
    return CheckResult(
        ok,
        f"noise 0, {len(frames)} poses along the path (EKF: end of a {EKF_DRIFT_SAMPLES}-frame "
        f"constant-velocity leg): " + ", ".join(parts) + "; tolerances 1e-6 mm and deg (the "
        "ellipse 1e-3: cv2.fitEllipse works in float32)",
    )


def noise_sweep() -> dict[str, np.ndarray]:
    """Mean errors [mm] and [deg] of each estimator at each of ``NOISE_LEVELS`` (seeds and
    frames averaged)."""
    out = {f"{key}_{unit}": [] for key in KEYS.values() for unit in ("mm", "deg")}
    for level in NOISE_LEVELS:
        runs = [
            run_errors(LESSON.resolve({"noise_px": level, "seed": s}), NOISE_SAMPLES)
            for s in NOISE_SEEDS
        ]
        for key in KEYS.values():
            errors = np.concatenate([r[key] for r in runs])
            out[f"{key}_mm"].append(float(np.nanmean(errors[:, 0])))
            out[f"{key}_deg"].append(
                float(np.nanmean(errors[:, 1])) if key != "stereo_point" else float("nan")
            )
    return {k: np.array(v) for k, v in out.items()}


def check_noise_grows() -> CheckResult:
    sweep = noise_sweep()
    ok = True
    parts = []
    for key in KEYS.values():
        mm, deg = sweep[f"{key}_mm"], sweep[f"{key}_deg"]
        rising = bool(np.all(np.diff(mm) > 0)) and (
            key == "stereo_point" or bool(np.all(np.diff(deg) > 0))
        )
        ok &= rising
        parts.append(f"{key} " + "/".join(f"{v:.2f}" for v in mm) + " mm")
    levels = "/".join(f"{v:g}" for v in NOISE_LEVELS)
    return CheckResult(
        ok,
        f"mean position error at {levels} px ({len(NOISE_SEEDS)} seeds x {NOISE_SAMPLES} "
        f"frames): " + "; ".join(parts) + " (rotation errors rise too)",
    )


def _factor(f: float) -> str:
    return f"{f:g}x" if f >= 1 else f"1/{1 / f:g}x"


def check_ekf_tradeoff() -> CheckResult:
    params = LESSON.resolve({"noise_px": 1.0})
    curve = tradeoff(*_tradeoff_key(params))
    by_factor = np.argsort(curve["factor"])[::-1]  # the most process noise first
    factor = curve["factor"][by_factor]
    jit, lg = curve["jitter_mm"][by_factor], curve["lag_ms"][by_factor]
    raw_j, raw_l = curve["raw_jitter_mm"], curve["raw_lag_ms"]
    smoother = bool(np.all(jit < raw_j))
    trade = bool(np.all(np.diff(jit) < 0) and np.all(np.diff(lg) > 0))
    late = lg[-1] > 50.0 and abs(raw_l) < 5.0
    ok = smoother and trade and late
    rows = ", ".join(
        f"{_factor(f)} {j:.3f} mm / {d:.1f} ms" for f, j, d in zip(factor, jit, lg, strict=True)
    )
    return CheckResult(
        ok,
        f"1 px, 10 s of the path; per-frame (6+ points): jitter {raw_j:.3f} mm, lag "
        f"{raw_l:.1f} ms; EKF with the process noise from 4x the default down: {rows} "
        "(jitter below the per-frame one and falling, lag rising, past 50 ms)",
    )


CHECKS = (
    Check("noise-free-ground-truth", "each estimator recovers the ground truth on noise-free "
          "data, to the stated tolerances", check_noise_free),
    Check("error-grows-with-noise", "each estimator's error grows with the pixel noise "
          "(averaged over seeds and frames)", check_noise_grows),
    Check("ekf-jitter-vs-lag", "the EKF lowers the pose jitter at the cost of lag (both "
          "measured), and its process noise trades one for the other", check_ekf_tradeoff),
)  # fmt: skip

LESSON = Lesson(
    id=ID,
    section="IV-C",
    title="Estimating position and pose from images",
    summary="One camera: an opening's ellipse, 4 coplanar points, 6+ points and an EKF; two "
    "cameras: points by the stacked equations (36) and the pose by absolute orientation.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((0.0, 0.7, 0.85), (0.8, 0.0, 0.5)),
)
