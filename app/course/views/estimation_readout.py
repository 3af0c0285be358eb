"""The readout under lesson 4c's images: per estimator, its numbers against the truth, as
markdown made from numbers and literal text only (tutorial IV-C)."""

from __future__ import annotations

import numpy as np

from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.core.errors import pose_error
from app.estimation.plate_pipeline import EDGE_POINTS, Estimates, Estimator, PlateRun, circle_error
from app.estimation.plate_record import smoothing
from app.world.plate_scene import CIRCLE_RADIUS_M, INTRINSICS, POINT_NAMES, POINTS
from app.world.stereo_rig import StereoRig

__all__ = ["PLOT_ROWS", "project_px", "readout"]

PLOT_ROWS = 500  # the plots (and the readout's jitter and lag) show the last 20 s


def _vec(v, scale=1.0, digits=1) -> str:
    return ", ".join(f"{scale * c:.{digits}f}" for c in v)


def project_px(camera_intr: Intrinsics, T_cam_obj: np.ndarray, P_obj: np.ndarray) -> np.ndarray:
    """Pixels (N,2) of object points seen from ``T_cam_obj`` (16); NaN behind the camera."""
    X = geo.transform_points(T_cam_obj, P_obj)
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = camera_intr.focal_m * X[:, :2] / X[:, 2:3]
    uv[X[:, 2] <= 1e-6] = np.nan
    return camera_intr.image_to_px(uv)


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


def readout(
    e: Estimates, rig: StereoRig, rows: list[dict], run: PlateRun, estimator: Estimator
) -> str:
    """The markdown under the images for ``estimator`` at sample ``e``."""
    lines = []
    if estimator in e.notes:
        lines += [f"**{estimator.label}: no estimate**: {e.notes[estimator]}.", ""]
    if estimator == Estimator.ELLIPSE:
        lines += _ellipse_text(e)
    elif estimator == Estimator.PLANE:
        lines += _plane_text(e)
    elif estimator == Estimator.POINTS6:
        lines += _points6_text(e, rig)
    elif estimator == Estimator.EKF:
        lines += _ekf_text(e, rows, run)
    else:
        lines += _stereo_text(e, rig, estimator)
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
    image_of_centre = project_px(INTRINSICS[0], np.eye(4), c[None])[0]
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


def _points6_text(e: Estimates, rig: StereoRig) -> list[str]:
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
        K0 = rig[0].intrinsics.K
        Kb = rig[0].intrinsics_believed.K
        lines += ["", "| K [px] | f_x | f_y | c_x | c_y | skew |", "|---|---|---|---|---|---|"]
        for label, K in (("true", K0), ("from the DLT", e.dlt_calibration), ("believed", Kb)):
            lines.append(
                f"| {label} | {K[0, 0]:.1f} | {K[1, 1]:.1f} | {K[0, 2]:.1f} | "
                f"{K[1, 2]:.1f} | {K[0, 1]:.2f} |"
            )
    return lines


def _ekf_text(e: Estimates, rows: list[dict], run: PlateRun) -> list[str]:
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
    m = smoothing(rows[-PLOT_ROWS:], run)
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


def _stereo_text(e: Estimates, rig: StereoRig, estimator: Estimator) -> list[str]:
    lines = [
        f"Two cameras {1e3 * rig.baseline_m:.0f} mm apart; each point from both images "
        "by the four equations (36), least squares. World frame."
    ]
    if e.stereo is None:
        return lines
    truth = geo.transform_points(e.T_world_target, POINTS)
    lines += ["", "| point | reconstructed [mm] | error [mm] | cond(A) |", "|---|---|---|---|"]
    for j, name in enumerate(POINT_NAMES):
        P = e.stereo.points_a[j]
        if np.all(np.isfinite(P)):
            lines.append(
                f"| {name} | {_vec(1e3 * P, digits=0)} | "
                f"{1e3 * np.linalg.norm(P - truth[j]):.2f} | "
                f"{e.stereo.condition[j]:.0f} |"
            )
        else:
            lines.append(f"| {name} | not seen by both cameras | | |")
    if estimator == Estimator.STEREO_POSE and e.stereo_pose is not None:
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
