"""What the browser shows of the plate's estimators (tutorial IV-C; lesson 4c).

The camera images (the plate and its posts as each camera sees them, the measured features
in green and the chosen estimate as it would project, in magenta), the 3D scene (the truth,
the estimate as a ghost, the ellipse's two circles and normals, the stereo rays, trails),
the error plots and, for the EKF, the jitter-lag curve. Single-camera estimates (``c_x_t``)
are placed in the world from where camera 1 really is. The readout is
:mod:`app.course.views.estimation_readout`.
"""

from __future__ import annotations

import numpy as np

from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.course.view import ArrowSet, Frame, Plot, PointSet, Polyline, TexturedPlane, View
from app.course.views.estimation_readout import PLOT_ROWS, project_px, readout
from app.course.views.stereo import rig_views
from app.estimation.ellipse_pose import CirclePose
from app.estimation.plate_pipeline import STEREO, Estimates, Estimator, PlateRun
from app.estimation.plate_tradeoff import tradeoff
from app.imaging.marks import draw_marks
from app.imaging.opening import renderer_with_opening
from app.imaging.palette import (
    ESTIMATED_POSE,
    INK,
    MEASURED_POINT,
    MID_GREY,
    PLATE_POST,
    STEREO_RAY,
    TRUE_TARGET,
    bgr,
)
from app.imaging.render import Overlay, TargetRenderer
from app.imaging.strokes import draw_arrow, draw_polyline
from app.world.plate_scene import (
    CIRCLE_RADIUS_M,
    CORNERS,
    INTRINSICS,
    PLATE_SIDE_M,
    POINTS,
    POST_BASES,
    POSTS,
    WIREFRAME,
)
from app.world.stereo_rig import RigCamera, StereoRig

__all__ = ["CAPTIONS", "camera_image", "estimation_view"]

CAPTIONS = ("camera 1: the single camera", "camera 2: the stereo partner")
TRAIL_ROWS = 150
OTHER = MID_GREY  # the other solution, the per-frame estimate the EKF smooths
ERROR_LABELS = {  # key -> (position label, rotation label)
    Estimator.ELLIPSE: ("centre [mm]", "normal [deg]"),
    Estimator.STEREO_POINT: ("mean point error [mm]", None),
}


def _renderer(intrinsics: Intrinsics) -> TargetRenderer:
    """The plate (its four dots, and the opening drawn into its texture) for one camera."""
    dots = tuple(tuple(p) for p in CORNERS)
    return renderer_with_opening(intrinsics, dots, PLATE_SIDE_M, CIRCLE_RADIUS_M)


def _texture_rgb() -> np.ndarray:
    return np.ascontiguousarray(_renderer(INTRINSICS[0]).texture[:, :, ::-1])


def camera_image(
    camera: RigCamera, e: Estimates, index: int, estimator: Estimator, message: str = ""
) -> np.ndarray:
    """Camera ``index``'s image (RGB): the plate and its posts as the camera sees them, the
    measured features (green) and the estimate as it would project (magenta)."""
    T_cam_target = camera.T_cam_world @ e.T_world_target
    image = _renderer(camera.intrinsics).render(T_cam_target, Overlay(message=message))
    bases = project_px(camera.intrinsics, T_cam_target, POST_BASES)
    tops = project_px(camera.intrinsics, T_cam_target, POSTS)
    depth = geo.transform_points(T_cam_target, POSTS)[:, 2]
    for b, p, z in zip(bases, tops, depth, strict=True):
        draw_polyline(image, [b, p], bgr(PLATE_POST), 3)
        r = 0.012 * camera.intrinsics.focal_px[0] / max(z, 1e-3)
        draw_marks(image, p[None], bgr(INK), "dot", r)
    believed = camera.intrinsics_believed
    measured, ghost, other = bgr(MEASURED_POINT), bgr(ESTIMATED_POSE), bgr(OTHER)
    if estimator == Estimator.ELLIPSE and index == 0:
        if e.edge_px is not None:
            draw_marks(image, e.edge_px, measured, "dot", 1.5)
        if e.ellipse is not None:
            draw_polyline(image, e.ellipse.boundary(120), measured, 1, closed=True)
        for s, color in zip(e.circles, (ghost, other), strict=False):
            tip = s.centre_cam - 0.08 * s.normal_cam  # the normal, drawn toward the camera
            ends = project_px(believed, np.eye(4), np.array([s.centre_cam, tip]))
            draw_arrow(image, ends[0], ends[1], color, 2, 0.2)
        return image[:, :, ::-1].copy()
    draw_marks(image, e.px[index], measured, "ring", 6)
    T_est = None
    if estimator == Estimator.STEREO_POSE and e.stereo_pose is not None:
        T_est = geo.inverse(camera.T_world_cam_believed) @ e.stereo_pose.T_a_obj
    elif index == 0:
        T_est = e.T_cam_estimate(estimator)
        if estimator == Estimator.PLANE and len(e.ippe) > 1:
            draw_polyline(image, project_px(believed, e.ippe[1][0], WIREFRAME), other)
    if estimator == Estimator.STEREO_POINT and e.stereo is not None:
        P_cam = geo.transform_points(geo.inverse(camera.T_world_cam_believed), e.stereo.points_a)
        draw_marks(image, project_px(believed, np.eye(4), P_cam), ghost, "cross", 5)
    if T_est is not None:
        draw_polyline(image, project_px(believed, T_est, WIREFRAME), ghost, 2)
    return image[:, :, ::-1].copy()


# --- the 3D scene -------------------------------------------------------------------------------
def _ghost_pose(T_world_cam1: np.ndarray, e: Estimates, key: Estimator) -> np.ndarray | None:
    """The estimate as a world pose (single-camera ones placed from camera 1's true pose)."""
    if key == Estimator.STEREO_POSE:
        return e.stereo_pose.T_a_obj if e.stereo_pose is not None else None
    T = e.T_cam_estimate(key)
    return T_world_cam1 @ T if T is not None else None


def _circle_world(T_world_cam: np.ndarray, s: CirclePose, n: int = 48) -> np.ndarray:
    """The solution's circle (n + 1 points) in the world, lifted 3 mm off its plane toward
    the camera so that it is not hidden in the plate it should lie on."""
    a = np.linspace(0.0, 2.0 * np.pi, n + 1)
    ring = np.column_stack([CIRCLE_RADIUS_M * np.cos(a), CIRCLE_RADIUS_M * np.sin(a),
                            np.full_like(a, -0.003)])  # fmt: skip
    return geo.transform_points(T_world_cam @ s.frame(), ring)


def _rays(rig: StereoRig, points_world: np.ndarray) -> np.ndarray:
    """A zig-zag whose every segment is a ray: c1, P1, c2, P2, c1, P3, ... (believed centres)."""
    centres = [c.T_world_cam_believed[:3, 3] for c in rig.cameras[:2]]
    out = [centres[0]]
    for j, P in enumerate(points_world):
        out += [P, centres[(j + 1) % 2]]
    return np.array(out)


def _trails(rows: list[dict], T_wc1: np.ndarray, key: Estimator) -> list[Polyline]:
    """The plate's origin over the last samples: truth, and the estimate when it is a pose."""
    rows = rows[-TRAIL_ROWS:]
    if len(rows) < 2:
        return []
    out = []
    for name, prefix, color in (
        ("trail: truth", "true", TRUE_TARGET),
        ("trail: EKF", "ekf", ESTIMATED_POSE),
        ("trail: per-frame", "points6", OTHER),
    ):
        if prefix != "true" and key != Estimator.EKF:
            continue
        P = np.array([[r[f"{prefix}_{c}_mm"] for c in "xyz"] for r in rows]) / 1e3
        P = P[np.all(np.isfinite(P), axis=1)]
        if len(P) > 1:
            out.append(Polyline(name, geo.transform_points(T_wc1, P), color, 0.002, trail=True))
    return out


def _estimate_lines(e: Estimates, rig: StereoRig, key: Estimator):
    """What the 3D view adds for the chosen estimator: frames, points, arrows, lines."""
    frames, points, arrows, lines = [], [], [], []
    T_wc1 = rig[0].T_world_cam
    ghost = _ghost_pose(T_wc1, e, key)
    if ghost is not None:
        frames.append(Frame("estimate", ghost, 0.1, "t̂"))
        lines.append(
            Polyline("estimate", geo.transform_points(ghost, WIREFRAME), ESTIMATED_POSE, 0.003)
        )
    if key == Estimator.ELLIPSE:
        for i, (s, color) in enumerate(zip(e.circles, (ESTIMATED_POSE, OTHER), strict=False)):
            name = "estimate: circle" if i == 0 else "other solution: circle"
            lines.append(Polyline(name, _circle_world(T_wc1, s), color, 0.004))
            c = geo.transform_points(T_wc1, s.centre_cam[None])
            toward_camera = -(T_wc1[:3, :3] @ s.normal_cam)[None]  # as in the image
            arrows.append(ArrowSet(f"normal {i + 1}", c, toward_camera, color, 0.1))
    if key == Estimator.PLANE and len(e.ippe) > 1:
        other = T_wc1 @ e.ippe[1][0]
        lines.append(
            Polyline("IPPE's other solution", geo.transform_points(other, WIREFRAME), OTHER, 0.002)
        )
    if key == Estimator.EKF and e.points6 is not None:
        raw = T_wc1 @ e.points6.T_cam_obj
        lines.append(
            Polyline(
                "per-frame estimate (6+ points)", geo.transform_points(raw, WIREFRAME), OTHER, 0.002
            )
        )
    if key in STEREO and e.stereo is not None:
        est = e.stereo.points_a
        ok = np.all(np.isfinite(est), axis=1)
        points.append(PointSet("reconstructed points", est[ok], ESTIMATED_POSE, 0.012))
        lines.append(Polyline("rays", _rays(rig, est[ok]), STEREO_RAY, 0.0015))
    return frames, points, arrows, lines


# --- plots and the status line ------------------------------------------------------------------
def _plots(rows: list[dict], estimator: Estimator, run: PlateRun) -> list[Plot]:
    rows = rows[-PLOT_ROWS:]

    def col(name: str) -> np.ndarray:
        return np.array([r[name] for r in rows], dtype=float)

    key, label = estimator, estimator.label
    t = col("t")
    pos_label, rot_label = ERROR_LABELS.get(key, ("position [mm]", "rotation [deg]"))
    pos = [(f"{label}: {pos_label}", col(f"{key}_mm"), ESTIMATED_POSE)]
    rot = [(f"{label}: {rot_label}", col(f"{key}_deg"), ESTIMATED_POSE)] if rot_label else []
    if key == Estimator.EKF:
        pos.append(("per-frame (6+ points) [mm]", col("points6_mm"), OTHER))
        rot.append(("per-frame (6+ points) [deg]", col("points6_deg"), OTHER))
    plots = [Plot("estimation error: position", t, tuple(pos))]
    if rot:
        plots.append(Plot("estimation error: rotation", t, tuple(rot)))
    if key != Estimator.EKF:
        return plots
    depth = col("true_z_mm")
    plots.append(
        Plot(
            "depth error in camera 1, estimate - truth [mm]",
            t,
            (
                ("per-frame (6+ points)", col("points6_z_mm") - depth, OTHER),
                ("EKF", col("ekf_z_mm") - depth, ESTIMATED_POSE),
            ),
        )
    )
    curve = tradeoff(run)
    raw = np.full(len(curve["lag_ms"]), curve["raw_jitter_mm"])
    plots.append(
        Plot(
            "EKF: jitter vs lag, process noise from 4x down to 1/64x",
            curve["lag_ms"],
            (
                ("EKF jitter [mm]", curve["jitter_mm"], ESTIMATED_POSE),
                ("per-frame jitter [mm]", raw, OTHER),
            ),
            x_label="lag [ms]",
        )
    )
    return plots


def _metric(e: Estimates, estimator: Estimator) -> str:
    if estimator not in e.errors:
        return f"{estimator.label}: no estimate"
    mm, deg = e.errors[estimator]
    text = f"{estimator.label}: error {mm:.2f} mm"
    if np.isfinite(deg):
        text += f", {deg:.2f}°"
    return text


# --- the whole view -----------------------------------------------------------------------------
def estimation_view(
    e: Estimates, rig: StereoRig, rows: list[dict], run: PlateRun, estimator: Estimator
) -> View:
    """The view of sample ``e`` (``rows``: the record so far) with ``estimator`` chosen."""
    note = e.notes.get(estimator, "")
    message = f"{estimator.label}: no estimate, {note}" if note else ""
    cams = (0, 1) if estimator in STEREO else (0,)
    images = [
        camera_image(rig[i], e, i, estimator, message) if i in cams else None for i in range(2)
    ]
    frusta, panels = rig_views(rig, images, CAPTIONS)
    Tw = e.T_world_target
    truth_points = geo.transform_points(Tw, POINTS)
    frames = [Frame("world", np.eye(4), 0.1, "0"), Frame("target", Tw, 0.08, "t")]
    frames += [Frame(c.name, c.T_world_cam, 0.06, f"c{i + 1}") for i, c in enumerate(rig.cameras)]
    points = [PointSet("target points", truth_points, TRUE_TARGET, 0.014)]
    lines = [
        Polyline(f"post {i + 1}", geo.transform_points(Tw, np.array([b, q])), PLATE_POST, 0.006)
        for i, (b, q) in enumerate(zip(POST_BASES, POSTS, strict=True))
    ]
    more_frames, more_points, arrows, more_lines = _estimate_lines(e, rig, estimator)
    lines += more_lines
    lines += _trails(rows, rig[0].T_world_cam, estimator)
    return View(
        frames=frames + more_frames,
        cameras=frusta,
        points=points + more_points,
        arrows=arrows,
        lines=lines,
        planes=[TexturedPlane("plate", Tw, _texture_rgb(), PLATE_SIDE_M)],
        images=panels,
        plots=_plots(rows, estimator, run),
        readout=readout(e, rig, rows, run, estimator),
        metric=_metric(e, estimator),
    )
