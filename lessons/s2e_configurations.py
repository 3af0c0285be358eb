"""Lesson 2e-configurations: where the cameras are, and calibrating them (tutorial II-E).

The Panda carries a camera on its hand (eye-in-hand); a fixed camera stands in the workcell;
an agile camera on a pan/tilt head keeps the hand in view. A chessboard lies on the table.
The arm sways (every camera's image is shown, and how far the board moves in it), or it tours
the postures of a calibration: the hand camera's intrinsics are recovered from its views of the
board (``cv2.calibrateCamera``), its mount ``e_x_c`` from the arm's motions
(``cv2.calibrateHandEye``). Noise: Gaussian, added to every corner found in the (clean)
rendered images. A calibration is recomputed when its parameters change (at the next tick);
the measurements and the calibrations are :mod:`app.calibration.workcell`'s.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np

from app.calibration.calibrate import DISTORTION_MODELS, HAND_EYE_METHODS
from app.calibration.workcell import (
    DEFAULT_SETTING,
    Calibrations,
    CalibrationStation,
    calibrate,
    calibration_key,
    hand_eye_calibration,
    intrinsic_calibration,
    renderers,
    workcell,
)
from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.core.errors import pose_error
from app.course.lesson import Check, CheckResult, Equation, Lesson, Param, Step
from app.course.scene_loop import SceneLoop
from app.course.view import CameraView, Frame, ImagePanel, Plot, Polyline, TexturedPlane, View
from app.imaging.marks import draw_marks
from app.world.configurations import CONFIGURATIONS, Workcell, arm_skeleton_world, draw_polyline

ID = "2e-configurations"
ARM_MODES = ("sway", "intrinsic views", "hand-eye stations", "still")
MOTION_SETS = ("varied", "one axis")
PNP_INTRINSICS = ("calibrated", "true")
COLORS = {"eye-in-hand": (255, 140, 40), "fixed": (40, 120, 220), "agile": (170, 80, 200)}
MEASURED = (60, 200, 60)  # BGR green: corners as measured (with noise)
PREDICTED = (40, 40, 230)  # BGR red: corners as the calibration predicts them
MOVE_S, HOLD_S = 0.6, 0.8  # [s] a tour moves to a station, then holds it
SWAY_AMPLITUDE = np.radians([3.0, 2.0, 2.0, 3.0, 2.0, 3.0, 12.0])  # [rad] per joint
SWAY_PERIOD = np.array([5.0, 6.5, 7.0, 4.5, 5.5, 6.0, 4.0])  # [s]
NOISE_LEVELS = (0.0, 0.25, 0.5, 1.0, 2.0)  # [px] of the error-vs-noise plots
SWEEP_SEEDS = 3

G_CONF, G_INT, G_HE = "configuration", "intrinsic calibration", "hand-eye calibration"
D = DEFAULT_SETTING
PARAMS = (
    Param("configuration", "choice", "eye-in-hand",
          "which camera the task would use: on the hand, fixed in the cell, or on a pan/tilt "
          "head (its chain of poses is drawn, Fig. 2)", choices=CONFIGURATIONS, group=G_CONF),
    Param("arm", "choice", "sway",
          "what the arm does: sway about its start, tour the intrinsic views or the hand-eye "
          "stations (the hand camera then shows each measurement), or stay still",
          choices=ARM_MODES, group=G_CONF),
    Param("views", "int", D["views"], "views of the board used for the intrinsic calibration",
          "", 2, 30, 1, group=G_INT),
    Param("noise_px", "float", D["noise_px"],
          "std of the Gaussian noise added to each corner coordinate of the intrinsic views "
          "(and of the fixed camera's view)", "px", 0.0, 3.0, 0.05, group=G_INT),
    Param("distortion", "choice", D["distortion"],
          "the lens distortion coefficients estimated with f and c (the true lens has none)",
          choices=tuple(DISTORTION_MODELS), group=G_INT),
    Param("motions", "int", D["motions"], "arm motions for the hand-eye calibration "
          "(stations - 1)", "", 1, 29, 1, group=G_HE),
    Param("he_noise_px", "float", D["he_noise_px"],
          "std of the Gaussian noise added to each corner coordinate at the hand-eye stations",
          "px", 0.0, 3.0, 0.05, group=G_HE),
    Param("motion_set", "choice", D["motion_set"],
          "the stations: varied views, or turns about the last joint only (one rotation axis)",
          choices=MOTION_SETS, group=G_HE),
    Param("he_method", "choice", D["he_method"], "the solver of AX = XB (cv2.calibrateHandEye)",
          choices=tuple(HAND_EYE_METHODS), group=G_HE),
    Param("pnp_intrinsics", "choice", D["pnp_intrinsics"],
          "the intrinsics solvePnP uses for the board's pose at each station: the calibrated "
          "ones (as in practice) or the true ones", choices=PNP_INTRINSICS, group=G_HE),
    Param("seed", "int", D["seed"], "seed of the corner noise", "", 0, 2**31 - 1, 1),
)  # fmt: skip

EQUATIONS = (
    Equation(
        "7-8",
        r"{}^{0}x_{t} = {}^{0}x_{e}\;{}^{e}x_{c}\;{}^{c}x_{t}",
        "eye-in-hand (Fig. 2): the camera pose is the hand's composed with the constant mount "
        "e_x_c; c_x_t changes whenever the arm moves",
    ),
    Equation(
        "7-8",
        r"{}^{0}x_{t} = {}^{0}x_{c}\;{}^{c}x_{t}",
        "fixed camera: 0_x_c is constant, so a still target's image does not depend on the "
        "arm; agile camera: 0_x_c changes and is read from the head's angles",
    ),
    Equation(
        "16",
        r"\begin{bmatrix} p_x \\ p_y \end{bmatrix} = \begin{bmatrix} f_x\,x/z + c_x \\ "
        r"f_y\,y/z + c_y \end{bmatrix}, \quad f_x = \frac{\lambda}{s_x}, \quad "
        r"f_y = \frac{\lambda}{s_y}",
        "(16) in pixels: intrinsic calibration recovers the focal length over the pixel size "
        "and the principal point (c_x, c_y); only lambda / s is observable",
    ),
    Equation(
        "16",
        r"\min_{K,\,d,\,{}^{c_i}x_{t}} \sum_{i} \sum_{j} \left\| p_{ij} - "
        r"\pi_{K,d}\left({}^{c_i}x_{t}\, P_j\right) \right\|^{2}",
        "intrinsic calibration (Zhang's method, cv2.calibrateCamera): the corners p_ij of "
        "board points P_j in views i, reprojected through (16) and lens distortion d",
    ),
    Equation(
        "II-E",
        r"A X = X B, \quad A = ({}^{0}x_{e_j})^{-1}\,{}^{0}x_{e_i}, \quad "
        r"B = {}^{c_j}x_{t}\,({}^{c_i}x_{t})^{-1}, \quad X = {}^{e}x_{c}",
        "the hand/eye problem: the hand's motion A from the arm's kinematics, the camera's "
        "motion B from the board's pose in two images (cv2.solvePnP), the mount X unknown",
    ),
)


# --- the calibrations (app.calibration.workcell), and their errors against the noise ---------


@functools.lru_cache(maxsize=8)
def intrinsic_sweep(
    views: int, distortion: str, seeds: tuple[int, ...] = tuple(range(SWEEP_SEEDS)),
    levels: tuple[float, ...] = NOISE_LEVELS,
) -> dict[str, np.ndarray]:  # fmt: skip
    """Mean |error| of (fx, fy) and of (cx, cy) [px] over ``seeds`` at each noise level [px]."""
    f, c = [], []
    for level in levels:
        runs = [intrinsic_calibration(views, level, distortion, s)[0] for s in seeds]
        f.append(np.mean([np.mean(np.abs(r.focal_error_px)) for r in runs]))
        c.append(np.mean([np.mean(np.abs(r.principal_point_error_px)) for r in runs]))
    return {"noise_px": np.array(levels), "focal_px": np.array(f), "principal_px": np.array(c)}


@functools.lru_cache(maxsize=8)
def hand_eye_sweep(
    motions: int, motion_set: str, method: str, seeds: tuple[int, ...] = tuple(range(SWEEP_SEEDS)),
    levels: tuple[float, ...] = NOISE_LEVELS,
) -> dict[str, np.ndarray]:  # fmt: skip
    """Mean errors of e_x_c [mm, deg] over ``seeds`` at each noise level [px], with PnP
    through the true intrinsics (so that the error is the hand-eye stations' own)."""
    mm, deg = [], []
    for level in levels:
        errors = [
            hand_eye_calibration(motions, level, motion_set, method, None, s)[0].errors
            for s in seeds
        ]
        mm.append(np.mean([e[0] for e in errors]))
        deg.append(np.mean([e[1] for e in errors]))
    return {"noise_px": np.array(levels), "he_mm": np.array(mm), "he_deg": np.array(deg)}


def calibrations(loop: SceneLoop) -> Calibrations:
    """The calibrations of a running loop: ``.intrinsic.intrinsics`` is the estimated camera,
    ``.hand_eye.T_ee_cam`` the estimated mount (what a servo run would believe)."""
    return loop.state["calibrations"]


# --- the loop --------------------------------------------------------------------------------


def build(params) -> SceneLoop:
    """A new workcell at the start posture; calibrations for ``params``."""
    loop = SceneLoop(params, draw=draw, advance=advance, run_steps=100, metrics=metrics)
    cell = Workcell()
    loop.state.update(cell=cell, arm_t0=0.0, arm_mode=params["arm"], start_px={})
    loop.state["wide_renderer"] = renderers()[1]
    loop.state["hand_renderer"] = renderers()[0]
    texture, side = loop.state["hand_renderer"].texture_rgb_square()
    loop.state["texture"] = (texture, side)
    configure(loop, params)
    return loop


def configure(loop: SceneLoop, params) -> None:
    """Apply the parameters (all live): recalibrate when a calibration parameter changed."""
    loop.params = dict(params)
    if loop.state.get("arm_mode") != params["arm"]:
        loop.state["arm_mode"] = params["arm"]
        loop.state["arm_t0"] = loop.t  # a tour starts at its first station
    key = calibration_key(params)
    if loop.state.get("calibration_key") != key:
        loop.state["calibration_key"] = key
        loop.state["calibrations"] = calibrate(*key)
    _place_arm(loop, loop.t)


def _tour(loop: SceneLoop) -> tuple[CalibrationStation, ...]:
    cal = calibrations(loop)
    mode = loop.params["arm"]
    if mode == "intrinsic views":
        return cal.intrinsic_views
    if mode == "hand-eye stations":
        return cal.stations
    return ()


def tour_position(loop: SceneLoop, t: float) -> tuple[int, float] | None:
    """(station index, blend 0..1 from the previous station) at time ``t``; None: no tour."""
    tour = _tour(loop)
    if not tour:
        return None
    s = max(0.0, t - loop.state["arm_t0"])
    cycle = MOVE_S + HOLD_S
    i = int(s // cycle) % len(tour)
    blend = min(1.0, (s % cycle) / MOVE_S)
    return i, blend


def arm_q(loop: SceneLoop, t: float) -> np.ndarray:
    """The arm's joint positions [rad] at time ``t`` [s] (a pure function of the mode and t)."""
    cell: Workcell = loop.state["cell"]
    mode = loop.params["arm"]
    if mode == "sway":
        s = t - loop.state["arm_t0"]
        q = cell.q_start + SWAY_AMPLITUDE * np.sin(2 * np.pi * s / SWAY_PERIOD)
        return np.clip(q, cell.arm.lower, cell.arm.upper)
    where = tour_position(loop, t)
    if where is None:
        return cell.q_start.copy()
    tour = _tour(loop)
    i, blend = where
    if blend >= 1.0:
        return tour[i].q.copy()
    previous = tour[i - 1].q if i > 0 else cell.q_start
    smooth = blend * blend * (3.0 - 2.0 * blend)
    return previous + smooth * (tour[i].q - previous)


def _place_arm(loop: SceneLoop, t: float) -> None:
    cell: Workcell = loop.state["cell"]
    cell.arm.set_q(arm_q(loop, t))


def _board_centre_px(cell: Workcell) -> dict[str, np.ndarray]:
    out = {}
    for name, (T_world_cam, intrinsics) in cell.cameras().items():
        P = geo.transform_points(geo.inverse(T_world_cam), cell.T_world_board[:3, 3][None])
        out[name] = Camera(intrinsics).project(P).px[0]
    return out


def advance(loop: SceneLoop, dt: float) -> None:
    """Record where the board is in each image now, then move the arm to ``t + dt``."""
    cell: Workcell = loop.state["cell"]
    centres = _board_centre_px(cell)
    start = loop.state["start_px"]
    for name, p in centres.items():
        start.setdefault(name, p)
    pan, tilt = cell.head.aim(cell.arm.T_world_ee()[:3, 3])
    axis = cell.agile_T_world_cam()[:3, 2]
    first_axis = loop.state.setdefault("agile_axis", axis)
    loop.record(
        **{f"{n.replace('-', '_')}_moved_px": float(np.linalg.norm(p - start[n]))
           for n, p in centres.items()},
        head_pan_deg=np.degrees(pan),
        head_tilt_deg=np.degrees(tilt),
        agile_turned_deg=np.degrees(np.arccos(np.clip(axis @ first_axis, -1.0, 1.0))),
    )  # fmt: skip
    _place_arm(loop, loop.t + dt)


def moved_px(loop: SceneLoop, camera: str) -> float:
    """How far the board's centre has moved in ``camera``'s image during the run [px] (max)."""
    key = f"{camera.replace('-', '_')}_moved_px"
    return max((row[key] for row in loop.rows), default=0.0)


def metrics(loop: SceneLoop) -> dict:
    cal = calibrations(loop)
    i, he = cal.intrinsic, cal.hand_eye
    mm, deg = he.errors
    return {
        "intrinsic_ok": i.ok,
        "fx_error_px": float(i.focal_error_px[0]),
        "fy_error_px": float(i.focal_error_px[1]),
        "cx_error_px": float(i.principal_point_error_px[0]),
        "cy_error_px": float(i.principal_point_error_px[1]),
        "reprojection_rms_px": i.rms_px,
        "hand_eye_ok": he.ok,
        "hand_eye_error_mm": mm,
        "hand_eye_error_deg": deg,
        "eye_in_hand_moved_px": moved_px(loop, "eye-in-hand"),
        "fixed_moved_px": moved_px(loop, "fixed"),
        "agile_moved_px": moved_px(loop, "agile"),
        "agile_turned_deg": _head_turned_deg(loop),
    }


# --- drawing ---------------------------------------------------------------------------------


def _camera_image(loop: SceneLoop, name: str, T_world_cam, intrinsics) -> np.ndarray:
    """The camera's image (RGB): the board, the arm as a stick figure, and measurements."""
    cell: Workcell = loop.state["cell"]
    renderer = loop.state["hand_renderer" if name == "eye-in-hand" else "wide_renderer"]
    T_cam_world = geo.inverse(T_world_cam)
    grey = renderer.render(T_cam_world @ cell.T_world_board)
    image = cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
    if name != "eye-in-hand":
        draw_polyline(image, intrinsics, T_cam_world, arm_skeleton_world(cell.arm), (40, 90, 200))
    if name == "eye-in-hand":
        _draw_station(loop, image)
    elif name == "agile":
        w, h = intrinsics.resolution_px
        cx, cy = intrinsics.principal_point_px
        draw_marks(image, np.array([[cx, cy]]), (200, 80, 170), "cross", 12)
        cv2.putText(image, "the head keeps the hand here", (int(cx) + 16, int(cy) - 12),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.5, (200, 80, 170), 1, cv2.LINE_AA)  # fmt: skip
    elif name == "fixed":
        cal = calibrations(loop)
        if cal.T_world_fixed_est is not None:
            P = geo.transform_points(
                geo.inverse(cal.T_world_fixed_est) @ cell.T_world_board, cell.board.points_board
            )
            draw_marks(image, Camera(intrinsics).project(P).px, PREDICTED, "ring", 3)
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
    if loop.params["arm"] == "intrinsic views":
        measured = cal.intrinsic_corners[i]
        predicted = None
        if cal.intrinsic.ok:
            T = cal.intrinsic.T_cam_board[i]
            rvec = cv2.Rodrigues(T[:3, :3])[0]
            predicted = cv2.projectPoints(board, rvec, T[:3, 3], cal.intrinsic.K,
                                          cal.intrinsic.distortion)[0].reshape(-1, 2)  # fmt: skip
        label = f"view {i + 1} of {len(cal.intrinsic_views)}"
    else:
        measured = cal.station_corners[i]
        predicted = None
        if cal.hand_eye.ok and cal.T_world_board_est is not None:
            # Where the calibrated chain 0_x_e e_x_c says the board is, seen through (16).
            T_cam_board = geo.inverse(cal.stations[i].T_world_ee @ cal.hand_eye.T_ee_cam) @ (
                cal.T_world_board_est
            )
            predicted = (
                Camera(cell.hand_intrinsics).project(geo.transform_points(T_cam_board, board)).px
            )
        label = f"station {i + 1} of {len(cal.stations)}"
    draw_marks(image, measured, MEASURED, "dot", 2.5)
    if predicted is not None:
        draw_marks(image, predicted, PREDICTED, "ring", 4)
    cv2.putText(image, label + ": measured (green), predicted (red)", (10, 22),
                cv2.FONT_HERSHEY_SIMPLEX, 0.55, (20, 20, 20), 2, cv2.LINE_AA)  # fmt: skip


def _coverage_image(cal: Calibrations, intrinsics: Intrinsics) -> np.ndarray:
    """All views' corners on one sensor (where the calibration has data) and the residuals."""
    w, h = intrinsics.resolution_px
    image = np.full((h, w, 3), 250, np.uint8)
    palette = [(40, 140, 255), (60, 180, 60), (220, 120, 40), (200, 60, 200), (40, 200, 200)]
    for k, corners in enumerate(cal.intrinsic_corners):
        draw_marks(image, corners, palette[k % len(palette)], "dot", 1.8)
    if cal.intrinsic.ok:
        board = workcell().board.points_board
        for T, corners in zip(cal.intrinsic.T_cam_board, cal.intrinsic_corners, strict=True):
            rvec = cv2.Rodrigues(T[:3, :3])[0]
            p = cv2.projectPoints(board, rvec, T[:3, 3], cal.intrinsic.K,
                                  cal.intrinsic.distortion)[0].reshape(-1, 2)  # fmt: skip
            tips = p + 50.0 * (corners - p)
            for a, b in zip(np.round(p).astype(int), np.round(tips).astype(int), strict=True):
                cv2.line(image, tuple(a.tolist()), tuple(b.tolist()), (30, 30, 200), 1, cv2.LINE_AA)
    text = f"corners of {len(cal.intrinsic_corners)} views; red: residuals x50"
    font = cv2.FONT_HERSHEY_SIMPLEX
    cv2.putText(image, text, (10, h - 12), font, 0.5, (30, 30, 30), 1, cv2.LINE_AA)
    return image[:, :, ::-1].copy()


def _chain(loop: SceneLoop) -> list[np.ndarray]:
    """The Fig. 2 chain of the current configuration: origins 0 -> ... -> c -> t."""
    cell: Workcell = loop.state["cell"]
    cams = cell.cameras()
    t = cell.T_world_board[:3, 3]
    conf = loop.params["configuration"]
    if conf == "eye-in-hand":
        return [np.zeros(3), cell.arm.T_world_ee()[:3, 3], cams[conf][0][:3, 3], t]
    if conf == "fixed":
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
        loop.state["coverage"] = (cal, _coverage_image(cal, cell.hand_intrinsics))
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
            Polyline("head post", np.array([head * [1, 1, 0], head]), (120, 120, 120), 0.012),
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
    if conf == "eye-in-hand":
        return (
            "**Eye-in-hand**: ⁰x_c = ⁰x_e ∘ ᵉx_c. The mount ᵉx_c is constant "
            f"({_xyz_mm_deg(cell.T_ee_cam)}); the board moves in the image whenever the arm "
            f"moves (so far {moved_px(loop, 'eye-in-hand'):.1f} px)."
        )
    if conf == "fixed":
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


# --- guided steps ------------------------------------------------------------------------------


def _toured(loop: SceneLoop, mode: str, stations: int) -> bool:
    if loop.params["arm"] != mode:
        return False
    span = loop.t - loop.state["arm_t0"]
    return span >= stations * (MOVE_S + HOLD_S)


STEPS = (
    Step(
        "Eye-in-hand",
        "The camera rides on the Panda's hand: its pose is the hand's composed with the "
        "**mount** ᵉx_c (Fig. 2), a constant. So when the arm moves, the camera moves, and the "
        "board slides through its image: the first plot shows by how many pixels.",
        "Keep configuration = eye-in-hand and arm = sway, and press Play.",
        lambda loop, p: p["configuration"] == "eye-in-hand" and moved_px(loop, "eye-in-hand") > 20,
    ),
    Step(
        "A fixed camera",
        "A camera fixed in the workspace is tied to the robot's base by a constant ⁰x_c. Its "
        "image of a still target does **not** depend on the robot's motion: the arm moves "
        "through its image, the board does not. Its ⁰x_c must be measured once: here it is "
        "recovered from the camera's own view of the board (red rings).",
        "Set configuration = fixed and watch the 'fixed' line of the first plot (Plots tab) "
        "stay at 0 px while the arm sways.",
        lambda loop, p: (
            p["configuration"] == "fixed"
            and moved_px(loop, "eye-in-hand") > 20
            and moved_px(loop, "fixed") < 1e-6
        ),
    ),
    Step(
        "An agile camera",
        "A variant: the camera is on another mount (here a pan/tilt head) that moves to keep "
        "the best view of the robot. Its pose ⁰x_c changes all the time and must be known at "
        "every instant, from the head's own joint angles.",
        "Set configuration = agile: the head turns so that the hand stays on the cross.",
        lambda loop, p: p["configuration"] == "agile" and _head_turned_deg(loop) > 2,
    ),
    Step(
        "Intrinsic calibration",
        "Before any servoing the camera's intrinsics must be measured: the focal length in "
        "pixels f = λ/s and the principal point c (eq 16), plus lens distortion. The arm "
        "shows the board to the hand camera from several postures; the corners found in "
        "each image (green) fix the parameters that reproject them best (red).",
        "Set arm = intrinsic views, press Play and watch three views; read the table: each "
        "error is within a few σ (about a pixel or two here).",
        lambda loop, p: _toured(loop, "intrinsic views", 3),
    ),
    Step(
        "Noise and the number of views",
        "The corners are measured with noise. The error of the estimate grows in proportion "
        "to the noise (second plot) and shrinks as views are added.",
        "Set noise_px = 1.0, then views = 25: compare the errors and the σ in the table.",
        lambda loop, p: (
            p["noise_px"] >= 1.0 and p["views"] >= 20 and calibrations(loop).intrinsic.ok
        ),
    ),
    Step(
        "Hand-eye calibration",
        "The mount ᵉx_c is the hand/eye calibration problem. At each station the arm's "
        "kinematics give ⁰x_e, the image gives the board's pose ᶜx_t (solvePnP). Two "
        "stations give A X = X B. The red rings are where the calibrated chain "
        "⁰x_e ᵉx_c ᶜx_t puts the board.",
        "Set arm = hand-eye stations, press Play and follow three stations; read the error "
        "of ᵉx_c.",
        lambda loop, p: _toured(loop, "hand-eye stations", 3),
    ),
    Step(
        "Motions about one axis",
        "Rotations about parallel axes leave ᵉx_c undetermined: a turn about an axis says "
        "nothing about a shift along it, nor about a rotation of the camera about it.",
        "Set motion_set = one axis: the spread of the rotation axes drops to 0° and the "
        "estimate fails or is far off. Then back to varied.",
        lambda loop, p: p["motion_set"] == "one axis" and _hand_eye_bad(loop),
    ),
    Step(
        "Errors chain",
        "The board's pose at each station comes through the calibrated intrinsics: errors "
        "there pass into ᵉx_c, even with clean stations.",
        "Set he_noise_px = 0 and noise_px = 2: read the error of ᵉx_c, then set "
        "pnp_intrinsics = true and read it again.",
        lambda loop, p: (
            p["he_noise_px"] == 0 and p["noise_px"] >= 2.0 and p["pnp_intrinsics"] == "true"
        ),
    ),
)


def _head_turned_deg(loop: SceneLoop) -> float:
    """How far the agile camera's optical axis has turned during the run [deg] (max)."""
    return max((row["agile_turned_deg"] for row in loop.rows), default=0.0)


def _hand_eye_bad(loop: SceneLoop) -> bool:
    he = calibrations(loop).hand_eye
    return (not he.ok) or he.errors[0] > 10.0 or he.errors[1] > 1.0


# --- checks ----------------------------------------------------------------------------------

SEEDS = tuple(range(8))  # the checks hold for each of these seeds of the corner noise
SIGMA_FOCAL_MAX = 0.005  # [fraction] the calibration must be informative: sigma_f / f ...
SIGMA_PRINCIPAL_MAX_PX = 2.0  # ... and sigma_c below these, with the default noise
HAND_EYE_RMS_TOLERANCE = (5.0, 0.5)  # [mm, deg] RMS over SEEDS with the default noise
CLEAN_FOCAL_TOLERANCE = 0.0005  # [fraction] noise-free: limited by corner detection alone
CLEAN_PRINCIPAL_TOLERANCE_PX = 0.5
CLEAN_HAND_EYE_TOLERANCE = (1.0, 0.1)  # [mm, deg]


def _key(**over) -> tuple:
    return calibration_key({**LESSON.defaults(), **over})


def check_intrinsics() -> CheckResult:
    p = LESSON.defaults()
    runs = [calibrate(*_key(seed=s)).intrinsic for s in SEEDS]
    clean = calibrate(*_key(noise_px=0.0)).intrinsic
    if not (all(r.ok for r in runs) and clean.ok):
        return CheckResult(False, "a calibration failed: " + clean.message)
    z = np.array(
        [np.abs(np.concatenate([r.focal_error_px, r.principal_point_error_px])) / r.std_camera_px
         for r in runs]
    )  # fmt: skip
    sigma = np.mean([r.std_camera_px for r in runs], axis=0)
    rel_sigma_f = float(np.max(sigma[:2]) / np.max(clean.truth.focal_px))
    worst_f = max(float(np.max(np.abs(r.focal_error))) for r in runs)
    worst_c = max(float(np.max(np.abs(r.principal_point_error_px))) for r in runs)
    clean_f = float(np.max(np.abs(clean.focal_error)))
    clean_c = float(np.max(np.abs(clean.principal_point_error_px)))
    ok = (
        z.max() <= 3.0
        and rel_sigma_f < SIGMA_FOCAL_MAX
        and np.max(sigma[2:]) < SIGMA_PRINCIPAL_MAX_PX
        and clean_f < CLEAN_FOCAL_TOLERANCE
        and clean_c < CLEAN_PRINCIPAL_TOLERANCE_PX
    )
    return CheckResult(
        bool(ok),
        f"{runs[0].n_views} views, {p['noise_px']:g} px corner noise, {len(SEEDS)} seeds: "
        f"every error of fx, fy, cx, cy within {z.max():.2f} sigma (<= 3); sigma f "
        f"{100 * rel_sigma_f:.2f} % (< {100 * SIGMA_FOCAL_MAX:g} %), sigma c "
        f"{np.max(sigma[2:]):.2f} px (< {SIGMA_PRINCIPAL_MAX_PX:g} px); worst errors "
        f"f {100 * worst_f:.2f} %, c {worst_c:.2f} px. Noise-free: f {100 * clean_f:.4f} % "
        f"(< {100 * CLEAN_FOCAL_TOLERANCE:g} %), c {clean_c:.3f} px "
        f"(< {CLEAN_PRINCIPAL_TOLERANCE_PX:g} px), RMS reprojection {clean.rms_px:.3f} px",
    )


def check_hand_eye() -> CheckResult:
    p = LESSON.defaults()
    runs = [calibrate(*_key(seed=s)).hand_eye for s in SEEDS]
    clean = calibrate(*_key(noise_px=0.0, he_noise_px=0.0)).hand_eye
    if not (all(r.ok for r in runs) and clean.ok):
        return CheckResult(False, "a calibration failed: " + clean.message)
    e = np.array([r.errors for r in runs])
    rms_mm, rms_deg = np.sqrt(np.mean(e**2, axis=0))
    mm0, deg0 = clean.errors
    ok = (
        rms_mm < HAND_EYE_RMS_TOLERANCE[0]
        and rms_deg < HAND_EYE_RMS_TOLERANCE[1]
        and mm0 < CLEAN_HAND_EYE_TOLERANCE[0]
        and deg0 < CLEAN_HAND_EYE_TOLERANCE[1]
    )
    return CheckResult(
        bool(ok),
        f"{p['he_method']}, {runs[0].n_stations} stations, {p['he_noise_px']:g} px corner "
        f"noise, PnP through the intrinsics calibrated at {p['noise_px']:g} px, "
        f"{len(SEEDS)} seeds: RMS error of e_x_c {rms_mm:.2f} mm, {rms_deg:.3f} deg "
        f"(< {HAND_EYE_RMS_TOLERANCE[0]:g} mm, {HAND_EYE_RMS_TOLERANCE[1]:g} deg; worst "
        f"{e[:, 0].max():.2f} mm, {e[:, 1].max():.3f} deg). Noise-free: {mm0:.3f} mm, "
        f"{deg0:.4f} deg (< {CLEAN_HAND_EYE_TOLERANCE[0]:g} mm, "
        f"{CLEAN_HAND_EYE_TOLERANCE[1]:g} deg)",
    )


TREND_LEVELS = (0.25, 0.5, 1.0, 2.0)  # [px]
TREND_SEEDS = SEEDS


def check_error_grows_with_noise() -> CheckResult:
    p = LESSON.defaults()
    sweep = {
        **intrinsic_sweep(p["views"], p["distortion"], TREND_SEEDS, TREND_LEVELS),
        **hand_eye_sweep(p["motions"], p["motion_set"], p["he_method"], TREND_SEEDS, TREND_LEVELS),
    }
    names = {"focal_px": "|df| px", "principal_px": "|dc| px", "he_mm": "e_x_c mm",
             "he_deg": "e_x_c deg"}  # fmt: skip
    parts, ok = [], True
    span = TREND_LEVELS[-1] / TREND_LEVELS[0]
    for key, label in names.items():
        e = sweep[key]
        increasing = bool(np.all(np.diff(e) > 0))
        ratio = float(e[-1] / e[0])
        ok &= increasing and span / 2 < ratio < span * 1.5  # about proportional to the noise
        parts.append(f"{label}: " + ", ".join(f"{v:.3g}" for v in e) + f" (x{ratio:.1f})")
    return CheckResult(
        bool(ok),
        f"mean over {len(TREND_SEEDS)} seeds at noise "
        + ", ".join(f"{v:g}" for v in TREND_LEVELS)
        + f" px, each increasing and within x{span / 2:g}-x{span * 1.5:g} over the x{span:g} "
        "noise range: " + "; ".join(parts),
    )


def check_fixed_camera_still() -> CheckResult:
    loop = LESSON.build(LESSON.resolve({"arm": "sway"}))
    for _ in range(75):
        loop.step()
    eye, fixed = moved_px(loop, "eye-in-hand"), moved_px(loop, "fixed")
    cell: Workcell = loop.state["cell"]
    T_world_cam = cell.agile_T_world_cam()
    P = geo.transform_points(geo.inverse(T_world_cam), cell.arm.T_world_ee()[:3, 3][None])
    off = float(np.linalg.norm(
        Camera(cell.head.intrinsics).project(P).px[0] - cell.head.intrinsics.principal_point_px
    ))  # fmt: skip
    turned = _head_turned_deg(loop)
    ok = eye > 20 and fixed < 1e-9 and off < 1e-6 and turned > 1
    return CheckResult(
        bool(ok),
        f"arm swaying for {loop.t:.1f} s: the board moved {eye:.1f} px in the eye-in-hand "
        f"image, {fixed:.1e} px in the fixed camera's; the agile head turned {turned:.1f} deg "
        f"and keeps the hand {off:.1e} px from its image centre",
    )


CHECKS = (
    Check(
        "intrinsics-under-noise",
        "the hand camera's intrinsics are recovered within tolerance (and within 3 sigma) "
        "under pixel noise on the corners, and to detection accuracy without it",
        check_intrinsics,
    ),
    Check(
        "hand-eye-recovered",
        "hand-eye calibration recovers e_x_c within tolerance from the arm's motions",
        check_hand_eye,
    ),
    Check(
        "error-grows-with-noise",
        "intrinsic and hand-eye errors grow with the pixel noise, about in proportion",
        check_error_grows_with_noise,
    ),
    Check(
        "fixed-camera-image-still",
        "a fixed camera's image of a still target does not depend on the arm's motion; the "
        "eye-in-hand image does; the agile camera keeps the hand centred",
        check_fixed_camera_still,
    ),
)

LESSON = Lesson(
    id=ID,
    section="II-E",
    title="Camera configurations and calibration",
    summary="Eye-in-hand, fixed and agile cameras around a Panda; the hand camera's "
    "intrinsics from views of a chessboard, and its mount e_x_c from the arm's motions.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((0.5, -2.4, 1.5), (0.95, -0.35, 0.45)),  # the arm, the board, all 3 cameras
)
