"""What lesson 2e shows: every camera with its image, the workcell in 3D with the Fig. 2 chain
of the chosen configuration, the calibrations' table and plots (the drawing on the images is
:mod:`app.calibration.workcell_images`' and :mod:`app.imaging.annotate`'s)."""

from __future__ import annotations

import numpy as np

from app.calibration.noise_sweep import SWEEP_SEEDS, hand_eye_sweep, intrinsic_sweep
from app.calibration.workcell import Calibrations
from app.calibration.workcell_images import (
    coverage_image,
    draw_corners,
    predicted_station_corners,
    predicted_view_corners,
)
from app.core import geometry as geo
from app.core.camera import Camera
from app.core.errors import pose_error
from app.course.scene_loop import SceneLoop
from app.course.view import CameraView, Frame, ImagePanel, Plot, Polyline, TexturedPlane, View
from app.imaging import annotate, palette
from app.imaging.marks import draw_marks
from app.world.configurations import CONFIGURATIONS, Workcell, arm_skeleton_world, draw_polyline
from lessons.s2e_configurations.choices import ArmMode, Configuration
from lessons.s2e_configurations.motion import calibrations, moved_px, tour_position

COLORS = {  # each camera's frustum, chain and plot line
    Configuration.EYE_IN_HAND: palette.CURRENT,
    Configuration.FIXED: palette.SECOND_CAMERA,
    Configuration.AGILE: palette.AGILE_CAMERA,
}


def _camera_image(loop: SceneLoop, name: str, T_world_cam, intrinsics) -> np.ndarray:
    """The camera's image (RGB): the board, the arm as a stick figure, and measurements."""
    cell: Workcell = loop.state["cell"]
    renderer = loop.state["hand_renderer" if name == Configuration.EYE_IN_HAND else "wide_renderer"]
    T_cam_world = geo.inverse(T_world_cam)
    image = annotate.gray_to_bgr(renderer.render(T_cam_world @ cell.T_world_board))
    if name != Configuration.EYE_IN_HAND:
        skeleton = arm_skeleton_world(cell.arm)
        draw_polyline(image, intrinsics, T_cam_world, skeleton, palette.bgr(palette.ARM_SKELETON))
    if name == Configuration.EYE_IN_HAND:
        _draw_station(loop, image)
    elif name == Configuration.AGILE:
        cx, cy = intrinsics.principal_point_px
        agile = palette.bgr(palette.AGILE_CAMERA)
        draw_marks(image, np.array([[cx, cy]]), agile, "cross", 12)
        annotate.draw_text(image, "the head keeps the hand here", (int(cx) + 16, int(cy) - 12),
                           agile, 0.5, 1)  # fmt: skip
    elif name == Configuration.FIXED:
        cal = calibrations(loop)
        if cal.T_world_fixed_est is not None:
            P = geo.transform_points(
                geo.inverse(cal.T_world_fixed_est) @ cell.T_world_board, cell.board.points_board
            )
            predicted = palette.bgr(palette.PREDICTED_CORNER)
            draw_marks(image, Camera(intrinsics).project(P).px, predicted, "ring", 3)
    return image[:, :, ::-1].copy()


def _draw_station(loop: SceneLoop, image: np.ndarray) -> None:
    """At a tour's station: the measured corners (green) and those the calibration predicts."""
    where = tour_position(loop, loop.t)
    if where is None or where[1] < 1.0:
        return
    i = where[0]
    cal = calibrations(loop)
    cell: Workcell = loop.state["cell"]
    board = cell.board.points_board
    if loop.params["arm"] == ArmMode.INTRINSIC_VIEWS:
        measured = cal.intrinsic_corners[i]
        predicted = predicted_view_corners(cal, i, board)
        label = f"view {i + 1} of {len(cal.intrinsic_views)}"
    else:
        measured = cal.station_corners[i]
        predicted = predicted_station_corners(cal, i, board, cell.hand_intrinsics)
        label = f"station {i + 1} of {len(cal.stations)}"
    draw_corners(image, measured, predicted, label)


def _chain(loop: SceneLoop) -> list[np.ndarray]:
    """The Fig. 2 chain of the current configuration: origins 0 -> ... -> c -> t."""
    cell: Workcell = loop.state["cell"]
    cams = cell.cameras()
    t = cell.T_world_board[:3, 3]
    conf = loop.params["configuration"]
    if conf == Configuration.EYE_IN_HAND:
        return [np.zeros(3), cell.arm.T_world_ee()[:3, 3], cams[conf][0][:3, 3], t]
    if conf == Configuration.FIXED:
        return [np.zeros(3), cams[conf][0][:3, 3], t]
    head = np.array(cell.head.position_world)
    return [np.zeros(3), head * [1, 1, 0], head, t]


def draw(loop: SceneLoop) -> View:
    cell: Workcell = loop.state["cell"]
    conf = loop.params["configuration"]
    cal = calibrations(loop)
    cameras, images = [], []
    for name, (T_world_cam, intrinsics) in cell.cameras().items():
        image = _camera_image(loop, name, T_world_cam, intrinsics)
        active = name == conf
        cameras.append(CameraView(name, T_world_cam, intrinsics.fov_y_rad, intrinsics.aspect,
                                  COLORS[name], image, 0.16 if active else 0.1))  # fmt: skip
        images.append(ImagePanel(f"{name} image", image, f"{name} camera"))
    if "coverage" not in loop.state or loop.state["coverage"][0] is not cal:
        loop.state["coverage"] = (
            cal,
            coverage_image(cal, cell.hand_intrinsics, cell.board.points_board),
        )
    images.append(ImagePanel("coverage", loop.state["coverage"][1],
                             "intrinsic calibration: the corners of every view"))  # fmt: skip
    head = np.array(cell.head.position_world)
    texture, side = loop.state["texture"]
    frames = [
        Frame("world", np.eye(4), 0.2, label="0"),
        Frame("hand", cell.arm.T_world_ee(), 0.08, label="e"),
        Frame("hand camera", cell.arm.T_world_cam(), 0.06, label="c"),
        Frame("board", cell.T_world_board, 0.08, label="t"),
        Frame("fixed camera", cell.fixed.T_world_cam, 0.08, label="c (fixed)"),
        Frame("agile camera", cell.agile_T_world_cam(), 0.08, label="c (agile)"),
    ]
    return View(
        frames=frames,
        cameras=cameras,
        lines=[
            Polyline("fig 2 chain", np.array(_chain(loop)), COLORS[conf], 0.006),
            Polyline("head post", np.array([head * [1, 1, 0], head]), palette.CAMERA_POST, 0.012),
        ],
        planes=[TexturedPlane("board", cell.T_world_board, texture, side)],
        arm_q=cell.arm.q.copy(),
        images=images,
        plots=_plots(loop),
        readout=readout(loop),
        metric=_metric(cal),
    )


def _plots(loop: SceneLoop) -> list[Plot]:
    cal = calibrations(loop)
    t = np.array([row["t"] for row in loop.rows])
    moved = tuple(
        (
            f"{n} [px]",
            np.array([row[f"{n.replace('-', '_')}_moved_px"] for row in loop.rows]),
            COLORS[n],  # as the camera's frustum
        )
        for n in CONFIGURATIONS
    )
    p = loop.params  # the sweeps are cached: made at the first view after a change
    sweep = {
        **intrinsic_sweep(p["views"], p["distortion"]),
        **hand_eye_sweep(p["motions"], p["motion_set"], p["he_method"]),
    }
    plots = [
        Plot("how far the board has moved in each image [px]", t, moved),
        Plot(
            f"intrinsic error vs corner noise ({SWEEP_SEEDS} seeds)",
            sweep["noise_px"],
            (("|Δf| [px]", sweep["focal_px"]), ("|Δc| [px]", sweep["principal_px"])),
            x_label="noise [px]",
        ),
        Plot(
            f"hand-eye error vs corner noise ({SWEEP_SEEDS} seeds, true intrinsics)",
            sweep["noise_px"],
            (("translation [mm]", sweep["he_mm"]), ("rotation [0.1 deg]", 10 * sweep["he_deg"])),
            x_label="noise [px]",
        ),
    ]
    if cal.intrinsic.ok:
        n = len(cal.intrinsic.per_view_rms_px)
        plots.append(
            Plot(
                "reprojection error of each view [px]",
                np.arange(1, n + 1, dtype=float),
                (("RMS [px]", cal.intrinsic.per_view_rms_px),),
                x_label="view",
            )  # fmt: skip
        )
    return plots


def _metric(cal: Calibrations) -> str:
    parts = []
    if cal.intrinsic.ok:
        parts.append(f"f error {100 * np.max(np.abs(cal.intrinsic.focal_error)):.2f} %")
    else:
        parts.append("intrinsics: not calibrated")
    if cal.hand_eye.ok:
        mm, deg = cal.hand_eye.errors
        parts.append(f"e_x_c error {mm:.1f} mm / {deg:.2f}°")
    else:
        parts.append("e_x_c: not calibrated")
    return " · ".join(parts)


def _xyz_mm_deg(T: np.ndarray) -> str:
    v = geo.pose_to_xyz_deg(T)
    return (f"{1e3 * v[0]:.1f}, {1e3 * v[1]:.1f}, {1e3 * v[2]:.1f} mm; "
            f"{v[3]:.2f}, {v[4]:.2f}, {v[5]:.2f}°")  # fmt: skip


def _configuration_text(loop: SceneLoop) -> str:
    cell: Workcell = loop.state["cell"]
    conf = loop.params["configuration"]
    cal = calibrations(loop)
    if conf == Configuration.EYE_IN_HAND:
        return (
            "**Eye-in-hand**: ⁰x_c = ⁰x_e ∘ ᵉx_c. The mount ᵉx_c is constant "
            f"({_xyz_mm_deg(cell.T_ee_cam)}); the board moves in the image whenever the arm "
            f"moves (so far {moved_px(loop, 'eye-in-hand'):.1f} px)."
        )
    if conf == Configuration.FIXED:
        text = (
            "**Fixed camera**: ⁰x_c is constant; its image of the still board does not depend "
            f"on the arm (moved {moved_px(loop, 'fixed'):.2g} px so far)."
        )
        if cal.T_world_fixed_est is not None:
            mm, deg = pose_error(cell.fixed.T_world_cam, cal.T_world_fixed_est)
            text += (
                f" ⁰x_c from its own view of the board (solvePnP, {loop.params['noise_px']:g} px "
                f"noise): error {mm:.1f} mm, {deg:.2f}° (red rings)."
            )
        return text
    pan, tilt = cell.head.aim(cell.arm.T_world_ee()[:3, 3])
    return (
        "**Agile camera**: the pan/tilt head turns to keep the hand at the image centre "
        f"(pan {np.degrees(pan):.1f}°, tilt {np.degrees(tilt):.1f}°): ⁰x_c changes, and is "
        "known from the head's angles."
    )


def _signed(v: float, digits: int = 2) -> str:
    return f"{v:+.{digits}f}"


def readout(loop: SceneLoop) -> str:
    """The markdown under the images (numbers and literal text only)."""
    cal = calibrations(loop)
    p = loop.params
    lines = [_configuration_text(loop), ""]
    i = cal.intrinsic
    lines.append(
        f"**Intrinsics** ({len(cal.intrinsic_views)} views, corner noise {p['noise_px']:g} px, "
        f"distortion {p['distortion']}):"
    )
    if i.ok and i.truth is not None:
        fx0, fy0 = i.truth.focal_px
        cx0, cy0 = i.truth.principal_point_px
        rows = [
            ("f_x [px]", fx0, i.focal_px[0], i.std_camera_px[0]),
            ("f_y [px]", fy0, i.focal_px[1], i.std_camera_px[1]),
            ("c_x [px]", cx0, i.principal_point_px[0], i.std_camera_px[2]),
            ("c_y [px]", cy0, i.principal_point_px[1], i.std_camera_px[3]),
        ]
        lines += ["", "| | true | estimated ± σ | error |", "|---|---|---|---|"]
        for label, true, est, std in rows:
            lines.append(
                f"| {label} | {true:.2f} | {est:.2f} ± {std:.2f} | {_signed(est - true)} |"
            )
        for k, name in enumerate(("k1", "k2", "p1", "p2", "k3")):
            std = i.std_distortion[k]
            if std > 0:
                lines.append(f"| {name} | 0 | {i.distortion[k]:+.4f} ± {std:.4f} | |")
        lines += ["", f"RMS reprojection error {i.rms_px:.3f} px."]
    else:
        lines.append(f"not calibrated: {i.message}.")
    he = cal.hand_eye
    lines += [
        "",
        f"**Hand-eye ᵉx_c** ({p['he_method']}, {he.n_stations} stations, corner noise "
        f"{p['he_noise_px']:g} px, solvePnP with the {p['pnp_intrinsics']} intrinsics):",
        "",
    ]
    if he.ok and he.truth is not None:
        mm, deg = he.errors
        lines += [
            f"true: {_xyz_mm_deg(he.truth)}  ",
            f"estimated: {_xyz_mm_deg(he.T_ee_cam)}  ",
            f"error **{mm:.2f} mm, {deg:.3f}°**; rotation axes of the motions spread "
            f"{he.axes_spread_deg:.0f}° (0° = all parallel: ᵉx_c undetermined).",
        ]
    else:
        lines.append(f"not calibrated: {he.message}.")
    return "\n".join(lines)
