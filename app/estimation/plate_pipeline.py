"""Six estimators of the plate's pose, run on the same noisy measurements (tutorial IV-C).

At each sample the plate of :mod:`app.world.plate_scene` is measured by both cameras (the
true projection plus Gaussian noise on every pixel coordinate, seeded by ``(seed, k)``)
and every :class:`Estimator` runs on those measurements:

* **ellipse** (IV-C-1a): edge points of the opening -> ``cv2.fitEllipse`` -> the circle's
  centre and its plane's normal, two solutions (:func:`~app.estimation.ellipse_pose.circle_poses`);
  camera 1;
* **4 coplanar points** (IV-C-1b): the plate's pose from the homography of its dots (unique),
  refined by Levenberg-Marquardt; OpenCV's two IPPE solutions beside it; camera 1;
* **6+ points** (IV-C-1b): the camera matrix ``M = K [R | t]`` by DLT from all eight points,
  decomposed (RQ) into K and the pose, refined with the believed K; camera 1;
* **EKF** (IV-C-1b): the 6+ point pose smoothed by an extended Kalman filter (constant
  velocity) on the same image points; camera 1;
* **stereo point** (IV-C-2a): every point from both cameras by the stacked equations (36);
* **stereo pose** (IV-C-2b): the plate's pose from those points by absolute orientation.

Single-camera estimates are of ``c_x_t`` (camera 1's frame); stereo ones are in the world.
Errors are ``(position [mm], rotation [deg])`` against the truth (:func:`pose_error`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from app.core import feature_params as fp
from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.core.choice import Choice
from app.core.errors import pose_error
from app.estimation import pnp
from app.estimation.absolute_orientation import AbsoluteOrientation, absolute_orientation
from app.estimation.ekf import EkfSettings, PoseEkf
from app.estimation.ellipse_pose import CirclePose, circle_poses
from app.estimation.stereo import Triangulation, triangulate_rig
from app.world.plate_scene import CIRCLE_RADIUS_M, CORNERS, POINTS, PlatePath, plate_rig
from app.world.stereo_rig import RigCamera, StereoRig

__all__ = [
    "EDGE_POINTS",
    "PERIOD",
    "STEREO",
    "Estimates",
    "Estimator",
    "PlateRun",
    "add_ellipse",
    "add_plane",
    "add_points6",
    "add_stereo",
    "circle_error",
    "ekf_step",
    "estimate",
    "ippe_margin",
    "measure",
    "measure_edge",
    "run_errors",
]

PERIOD = 0.04  # [s] one image per camera per sample
EDGE_POINTS = 64  # points measured on the opening's edge, for the ellipse fit


class Estimator(Choice):
    """The estimators (value: the key of their errors and record columns; label: shown)."""

    ELLIPSE = "ellipse"
    PLANE = "plane", "4 coplanar points"
    POINTS6 = "points6", "6+ points"
    EKF = "ekf", "EKF"
    STEREO_POINT = "stereo_point", "stereo point"
    STEREO_POSE = "stereo_pose", "stereo pose"


STEREO = (Estimator.STEREO_POINT, Estimator.STEREO_POSE)


@dataclass(frozen=True)
class PlateRun:
    """Everything a sample's measurements and estimates depend on (besides ``k``)."""

    path: PlatePath
    noise_px: float  # std of the noise on every measured pixel coordinate
    focal_error: float  # [fraction] of camera 1's focal length, as the estimators believe it
    rotation_error_deg: float  # of camera 2's orientation, as the stereo estimators believe it
    baseline_m: float
    ekf_accel: float  # [m/s^2] the EKF's process noise
    ekf_angular_accel_deg: float  # [deg/s^2]
    seed: int

    def rig(self) -> StereoRig:
        """The two cameras, true and believed."""
        return plate_rig(self.path, self.baseline_m, self.focal_error, self.rotation_error_deg)

    def ekf_settings(self) -> EkfSettings:
        return EkfSettings(
            accel_std=self.ekf_accel,
            angular_accel_std=np.radians(self.ekf_angular_accel_deg),
            noise_px=self.noise_px,
        )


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
        if key == Estimator.PLANE and self.plane is not None:
            return self.plane.T_cam_obj
        if key == Estimator.POINTS6 and self.points6 is not None:
            return self.points6.T_cam_obj
        if key == Estimator.EKF and self.ekf is not None:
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


def measure(rig: StereoRig, run: PlateRun, k: int) -> tuple[Estimates, np.random.Generator]:
    """The truth at sample ``k`` and the points measured in both cameras; and the noise
    stream, to draw the edge points from next (a run is a pure function of the seed)."""
    t = k * PERIOD
    Tw = run.path.T_world_target(t)
    rng = np.random.default_rng([run.seed, k])
    px = rig.measure(geo.transform_points(Tw, POINTS), run.noise_px, rng)
    return Estimates(k, t, Tw, rig[0].T_cam_world @ Tw, px), rng


def estimate(rig: StereoRig, run: PlateRun, k: int, ekf_prior: PoseEkf | None) -> Estimates:
    """Measure the plate at sample ``k`` and run every estimator on the measurements.

    ``ekf_prior`` is the filter after the previous sample (None: start it from this sample's
    6+ point estimate); it is copied, not changed.
    """
    e, rng = measure(rig, run, k)
    intr = rig[0].intrinsics_believed
    add_ellipse(e, rig[0], run.noise_px, rng)
    add_plane(e, intr)
    add_points6(e, intr)
    prior = ekf_prior.copy() if ekf_prior is not None else None
    e.ekf = ekf_step(prior, e, run.ekf_settings(), intr)
    if e.ekf is None:
        e.notes[Estimator.EKF] = "waiting for a first 6+ point estimate to start from"
    else:
        e.errors[Estimator.EKF] = pose_error(e.T_cam_target, e.ekf.T)
    add_stereo(e, rig)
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


def add_ellipse(e: Estimates, camera: RigCamera, noise_px: float, rng) -> None:
    """The opening's ellipse -> its centre and normal (two solutions), camera 1 (IV-C-1a)."""
    e.edge_px = measure_edge(camera, e.T_cam_target, noise_px, rng)
    if e.edge_px is None:
        e.notes[Estimator.ELLIPSE] = "the opening is not wholly in the image"
        return
    e.ellipse = fp.ellipse_from_fit(cv2.fitEllipse(e.edge_px.astype(np.float32)))
    solutions = circle_poses(e.ellipse, camera.intrinsics_believed, CIRCLE_RADIUS_M)
    if not solutions:
        e.notes[Estimator.ELLIPSE] = "the fitted conic is not the image of a circle"
        return
    c, n = e.T_cam_target[:3, 3], e.T_cam_target[:3, 2]
    e.circles = tuple(sorted(solutions, key=lambda s: circle_error(s, c, n)[::-1]))
    e.errors[Estimator.ELLIPSE] = circle_error(e.circles[0], c, n)


def circle_error(s: CirclePose, centre_cam, normal_cam) -> tuple[float, float]:
    """(centre error [mm], angle between the normals [deg]) of a circle solution."""
    angle = np.degrees(np.arccos(np.clip(s.normal_cam @ normal_cam, -1.0, 1.0)))
    return 1e3 * float(np.linalg.norm(s.centre_cam - centre_cam)), float(angle)


def add_plane(e: Estimates, intr: Intrinsics) -> None:
    """4 coplanar points: the homography's pose, refined; IPPE's two solutions (IV-C-1b)."""
    if np.all(np.isfinite(e.px[0][:4])):
        e.plane_linear = pnp.pose_from_plane(CORNERS, e.px[0][:4], intr)
        e.ippe = pnp.ippe_solutions(CORNERS, e.px[0][:4], intr)
    if e.plane_linear is None:
        e.notes[Estimator.PLANE] = "the four dots are not all in the image"
        return
    e.plane = pnp.refine_pose(e.plane_linear, CORNERS, e.px[0][:4], intr)
    e.errors[Estimator.PLANE] = pose_error(e.T_cam_target, e.plane.T_cam_obj)


def add_points6(e: Estimates, intr: Intrinsics) -> None:
    """6+ points: DLT -> K and the pose; refined with the believed K (IV-C-1b)."""
    seen = np.all(np.isfinite(e.px[0]), axis=1)
    found = pnp.dlt(POINTS[seen], e.px[0][seen]) if seen.sum() >= 6 else None
    if found is None:
        e.notes[Estimator.POINTS6] = (
            f"only {int(seen.sum())} of the 8 points in the image (6 needed)"
            if seen.sum() < 6
            else "the points in view are (nearly) coplanar: the DLT has no unique solution"
        )
        return
    e.dlt_calibration, e.dlt_pose = pnp.decompose_projection(found[0])
    e.points6 = pnp.refine_pose(e.dlt_pose, POINTS[seen], e.px[0][seen], intr)
    e.errors[Estimator.POINTS6] = pose_error(e.T_cam_target, e.points6.T_cam_obj)


def add_stereo(e: Estimates, rig: StereoRig) -> None:
    """Two cameras: every point by (36), then the pose by absolute orientation (IV-C-2)."""
    e.stereo = triangulate_rig(rig, e.px)
    truth = geo.transform_points(e.T_world_target, POINTS)
    both = np.all(np.isfinite(e.stereo.points_a), axis=1)
    if not both.any():
        e.notes[Estimator.STEREO_POINT] = "no point is seen by both cameras"
    else:
        miss = np.linalg.norm(e.stereo.points_a[both] - truth[both], axis=1)
        e.errors[Estimator.STEREO_POINT] = (1e3 * float(miss.mean()), float("nan"))
    e.stereo_pose = absolute_orientation(POINTS, e.stereo.points_a)
    if e.stereo_pose is None:
        e.notes[Estimator.STEREO_POSE] = "fewer than 3 points (not in a line) seen by both cameras"
    else:
        e.errors[Estimator.STEREO_POSE] = pose_error(e.T_world_target, e.stereo_pose.T_a_obj)


def ippe_margin(e: Estimates) -> tuple[float, float]:
    """IPPE's two planar solutions: (reprojection error of the second minus the first [px],
    1 if the better-fitting one is the farther from the truth (a flip), else 0)."""
    if len(e.ippe) < 2:
        return float("nan"), float("nan")
    (T1, r1), (T2, r2) = e.ippe[:2]
    flip = pose_error(e.T_cam_target, T1)[1] > pose_error(e.T_cam_target, T2)[1]
    return r2 - r1, float(flip)


def run_errors(run: PlateRun, samples: int) -> dict[str, np.ndarray]:
    """Each estimator's errors (samples, 2) [mm, deg] over the first ``samples`` frames
    (NaN where it had no estimate)."""
    rig = run.rig()
    prior = None
    out = {key: np.full((samples, 2), np.nan) for key in Estimator}
    for k in range(samples):
        e = estimate(rig, run, k, prior)
        prior = e.ekf
        for key, err in e.errors.items():
            out[key][k] = err
    return out
