"""How lesson 3's runs are drawn (tutorial Section III, Figs. 3-6): the block diagram of the
run's structure, what the camera sees, the arm in 3D, the error and the joints' velocities
and torques at the joint rate, and a readout of the structure (its rates, and for direct
visual servo the largest pole of the linearised sampled loop and the camera-period bound).

An :class:`ArchitectureView` is the lesson's ``draw`` (one per run: it keeps the image task's
renderer); the panels' captions stay the same for every run (the browser sets a caption
once), the images say what they show.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from app.control.endpoint import Endpoint
from app.core import geometry as geo
from app.core.choice import Choice
from app.course.runs.architectures import JointStepLoop, Task, params_of
from app.course.view import (
    CameraView,
    Frame,
    ImagePanel,
    ImageTrail,
    Plot,
    PointSet,
    Polyline,
    TexturedPlane,
    View,
)
from app.course.views.architectures_camera import draw_fixed_camera, fixed_camera_marks
from app.course.views.trails import feature_trails, under_marks
from app.imaging.annotate import draw_text
from app.imaging.notices import image_file_rgb, notice_image
from app.imaging.palette import (
    CAPTION,
    CAPTION_ON_DARK,
    CURRENT,
    DARK_GREY,
    ERROR,
    GOAL,
    NOTICE_PAPER,
    bgr,
)
from app.imaging.render import TRAIL, Overlay
from app.imaging.target_layers import LayeredTargetRenderer, TargetLayer
from app.robot.joint_servo import overshoot, sampled_equivalent, step_response
from app.sim.architectures import (
    ArchitectureRun,
    ImageTask,
    JointStepRun,
    PointTask,
    Structure,
    direct_period_limit,
    direct_spectral_radius,
)

__all__ = [
    "ASSETS",
    "DIAGRAM_FILES",
    "ArchitectureView",
    "Diagram",
    "current_diagram",
    "diagram_rgb",
]

ASSETS = Path(__file__).resolve().parents[3] / "assets"


class Diagram(Choice):
    """Which block diagram the panel shows: the run's own, or one of the tutorial's."""

    CURRENT = "current"  # the run's structure
    FIG3 = "fig3"  # dynamic position-based look-and-move
    FIG4 = "fig4"  # dynamic image-based look-and-move
    FIG5 = "fig5"  # position-based visual servo (Weiss)
    FIG6 = "fig6"  # image-based visual servo (Weiss)
    JOINT_LOOP = "joint-loop"  # inside Figs. 3-4: the joint loop


DIAGRAM_FILES = {  # in assets/, drawn by tools/diagrams.py
    Diagram.FIG3: "fig3_pb_look_and_move.png",
    Diagram.FIG4: "fig4_ib_look_and_move.png",
    Diagram.FIG5: "fig5_pbvs_direct.png",
    Diagram.FIG6: "fig6_ibvs_direct.png",
    Diagram.JOINT_LOOP: "fig4_joint_loop.png",
}
CAPTIONS = {
    "structure": "the run's block diagram (Sanderson-Weiss)",
    "camera": "what the camera sees",
}
PLOT_POINTS = 1500  # joint-rate plots are decimated to about this many points
TRAIL_RGB = TRAIL[::-1]  # the trails in the camera images
HAND_CAMERA_SAMPLES = 200  # [camera samples] of the features' paths the hand camera draws
NO_CAMERA_PX = (320, 240)  # (w, h) of the camera panel of the joint-step task


_PERIOD_LIMITS: dict[tuple, float] = {}  # direct_period_limit's answers, by its inputs' values
_PERIOD_LIMITS_KEPT = 256  # answers kept (a slider storm makes a few hundred at most)


def _period_limit(plant, gains, scale: float, gain: float) -> float:
    """:func:`~app.sim.architectures.direct_period_limit`, remembered by the values it reads
    (the joints' inertia, damping and gains, the scale and K): the readout asks it at every
    view, and its bisection costs about 60 x 7 eigenvalue problems (40 ms)."""
    key = (
        np.asarray(plant.inertia, dtype=float).tobytes(),
        np.asarray(plant.damping, dtype=float).tobytes(),
        np.asarray(gains.kp, dtype=float).tobytes(),
        np.asarray(gains.kd, dtype=float).tobytes(),
        float(scale),
        float(gain),
    )
    limit = _PERIOD_LIMITS.get(key)
    if limit is None:
        if len(_PERIOD_LIMITS) >= _PERIOD_LIMITS_KEPT:
            _PERIOD_LIMITS.clear()
        limit = _PERIOD_LIMITS[key] = direct_period_limit(plant, gains, scale, gain)
    return limit


@functools.cache
def diagram_rgb(key: Diagram) -> np.ndarray:
    """A diagram of ``assets/`` as RGB (or, if the file is missing, an image that says so)."""
    name = DIAGRAM_FILES[key]
    return image_file_rgb(ASSETS / name, f"assets/{name}", "draw it with: python -m tools.diagrams")


def current_diagram(params) -> Diagram:
    """The figure of the run's structure: Figs. 3-6, or the joint loop for joint-step."""
    if params["diagram"] != Diagram.CURRENT:
        return Diagram(params["diagram"])
    if params["task"] == Task.JOINT_STEP:
        return Diagram.JOINT_LOOP
    position_based = params["task"] == Task.POINT
    if params["structure"] == Structure.LOOK_AND_MOVE:
        return Diagram.FIG3 if position_based else Diagram.FIG4
    return Diagram.FIG5 if position_based else Diagram.FIG6


def _decimate(n: int) -> slice:
    return slice(None, None, max(1, n // PLOT_POINTS))


def _joint_plots(t, qd, tau, task: str) -> list[Plot]:
    """Joint velocities and torques at the joint rate (decimated). Plot names carry the task:
    a task switch makes every chart anew, in this order."""
    sl = _decimate(len(t))
    return [
        Plot(
            f"joint velocities q' [rad/s], {task}",
            t[sl],
            tuple((f"q'{j + 1}", qd[sl, j]) for j in range(qd.shape[1])),
        ),
        Plot(
            f"joint torques tau [N m], {task}",
            t[sl],
            tuple((f"tau{j + 1}", tau[sl, j]) for j in range(tau.shape[1])),
        ),
    ]


class ArchitectureView:
    """The lesson's view of its loop, whichever run it is (``draw(loop) -> View``); it
    keeps the image task's renderer between two views."""

    def __init__(self):
        self.renderer: LayeredTargetRenderer | None = None

    def __call__(self, loop: ArchitectureRun | JointStepLoop) -> View:
        key = current_diagram(params_of(loop))
        panels = [ImagePanel("structure", diagram_rgb(key), CAPTIONS["structure"])]
        run = loop.state["run"] if isinstance(loop, JointStepLoop) else loop
        arm = run.arm
        arm.set_q(run.sim.q)
        frames = [Frame("world", np.eye(4), 0.2), Frame("hand", arm.T_world_ee())]
        if isinstance(run, JointStepRun):
            return _joint_step_view(run, panels, frames)
        if isinstance(run.task, ImageTask):
            if self.renderer is None:
                cam = run.task.scene.camera.intrinsics
                self.renderer = LayeredTargetRenderer(cam, run.task.scene.points_target)
            return _ibvs_view(self.renderer, run, panels, frames)
        return _point_view(run, panels, frames)


def _joint_step_view(run: JointStepRun, panels, frames) -> View:
    a = run.analytic()
    t, y = run.response()
    hist = run.history()
    sl = _decimate(len(t))
    step_deg = np.degrees(run.step_rad)
    blank = notice_image(NO_CAMERA_PX, NOTICE_PAPER, [
        ("no camera in this task", (40, 110), DARK_GREY, 0.6, 1),
        ("(the Plots tab has the step)", (30, 140), CAPTION, 0.5, 1),
    ])  # fmt: skip
    panels.append(ImagePanel("camera", blank, CAPTIONS["camera"]))
    m = run.metrics()
    _, zeta_s = sampled_equivalent(a["wn"], a["zeta"], run.sim.h)
    j = run.joint + 1
    measured = (
        f"{m['overshoot_measured_pct']:.2f} % at {1e3 * m['peak_time_measured_s']:.0f} ms"
        if "overshoot_measured_pct" in m
        else "(press play)"
    )
    readout = (
        f"**Joint {j} steps by {step_deg:.2f} deg**, PD servo at "
        f"{1.0 / run.sim.h:.0f} Hz\n\n"
        f"overshoot and peak time: formula {100 * a['overshoot']:.2f} % at "
        f"{1e3 * a['tp']:.0f} ms; simulated {measured}\n\n"
        f"sampling at h = {1e3 * run.sim.h:g} ms holds each torque for h, a delay of about "
        f"h/2 that takes damping away: the loop acts like zeta' = {zeta_s:.3f}, "
        f"overshoot {100 * overshoot(zeta_s):.2f} %\n\n"
        f"wn = {a['wn']:.1f} rad/s, zeta = {a['zeta']:.3f}, Kp = {run.gains.kp[run.joint]:.1f} "
        f"N m/rad, Kd = {run.gains.kd[run.joint]:.2f} N m s/rad, I = "
        f"{run.plant.inertia[run.joint]:.4f} kg m^2"
    )
    if m.get("torque_saturated"):
        readout += "\n\n**The torque hit its limit**: the formulas assume it does not."
    plots = [
        Plot(
            f"joint {j}: (q - q0) [deg] and the second-order formula, joint-step",
            t[sl],
            (
                ("simulated [deg]", step_deg * y[sl]),
                ("formula [deg]", step_deg * step_response(t[sl], a["wn"], a["zeta"])),
            ),
        ),
        *_joint_plots(hist.t, hist.qd, hist.tau, "joint-step"),
    ]
    return View(
        frames=frames,
        arm_q=run.arm.q.copy(),
        images=panels,
        plots=plots,
        readout=readout,
        metric=f"joint {j}: {step_deg * (y[-1] if y.size else 0.0):.3f} of {step_deg:.2f} deg",
    )


def _common_readout(run: ArchitectureRun) -> str:
    """The structure, its rates and gain; for direct, the linearised loop's largest pole
    (:func:`~app.sim.architectures.direct_spectral_radius`) and its camera-period bound."""
    s = run.settings
    gains = run.gains
    m = run.world.summary()
    rate = 1.0 / s.period
    inner = (
        f"joint servo at {1.0 / s.joint_period:.0f} Hz"
        if run.structure == Structure.LOOK_AND_MOVE
        else f"no joint servo (torques held for T; simulated at {1.0 / s.joint_period:.0f} Hz)"
    )
    lines = [
        f"**{run.structure}**, camera at {rate:.1f} Hz (T = {1e3 * s.period:.0f} ms), "
        f"{inner}, K = {s.gain:g} 1/s",
    ]
    if run.structure == Structure.DIRECT:
        rho = direct_spectral_radius(run.plant, gains, s.direct_gain_scale, s.gain, s.period)
        limit = _period_limit(run.plant, gains, s.direct_gain_scale, s.gain)
        verdict = "stable" if rho < 1.0 else "**unstable**"
        bound = f"T < {1e3 * limit:.1f} ms ({1.0 / limit:.1f} Hz)" if limit > 0 else "none"
        lines.append(
            f"direct loop (linearised): largest |pole| = {rho:.3f}, {verdict}; stable for {bound}"
        )
    extra = []
    if m["torque_saturated"]:
        extra.append("torques saturated")
    if m["joints_at_limit"]:
        extra.append("joints at a hard stop: " + ", ".join(str(j) for j in m["joints_at_limit"]))
    if extra:
        lines.append("**" + "; ".join(extra) + "**")
    return "\n\n".join(lines)


def _now(run: ArchitectureRun) -> tuple[float, float]:
    """The error [task unit] and the true error [mm] of the latest sample, or of the current
    state before the first one (NaN if it cannot be sensed)."""
    rows = run.rows
    if rows["error"]:
        return rows["error"][-1], rows["true_error_mm"][-1]
    measured = run.measure_now()
    if measured is None:
        return float("nan"), float("nan")
    return measured.norm, measured.true_error_mm


def _hand_camera_image(
    renderer: LayeredTargetRenderer,
    layer: TargetLayer,
    overlay: Overlay,
    under: tuple[ImageTrail, ...],
) -> np.ndarray:
    """The hand camera's image (RGB): the target, ``under`` (a previous run's trails), the
    marks and the caption."""
    bgr_image = renderer.with_marks(layer, overlay, under_marks(under))
    draw_text(bgr_image, "hand camera (eye-in-hand)", (10, bgr_image.shape[0] - 14),
              bgr(CAPTION_ON_DARK), 0.55)  # fmt: skip
    return np.ascontiguousarray(bgr_image[:, :, ::-1])


def _fixed_camera_image(marks, under: tuple[ImageTrail, ...]) -> np.ndarray:
    return draw_fixed_camera(marks, under_marks(under))


def _ibvs_view(renderer: LayeredTargetRenderer, run: ArchitectureRun, panels, frames) -> View:
    task: ImageTask = run.task
    scene = task.scene
    arm = run.arm
    cam = scene.camera.intrinsics
    rows = run.rows
    obs = scene.observe()
    desired = task.controller.desired_px
    failed = run.stopped and not run.converged
    trails = np.array(rows["features_px"][-HAND_CAMERA_SAMPLES:]).reshape(-1, 4, 2)
    overlay = Overlay(obs.projection.px, desired, trails, run.stop_reason if failed else "")
    layer = renderer.target_layer(obs.T_cam_target)
    image = _hand_camera_image(renderer, layer, overlay, ())
    panels.append(
        ImagePanel(
            "camera",
            image,
            CAPTIONS["camera"],
            trails=feature_trails(trails, TRAIL_RGB),
            ghosted=functools.partial(_hand_camera_image, renderer, layer, overlay),
        )
    )
    T_world_cam = arm.T_world_cam()
    goal = scene.T_world_cam_goal()
    texture = np.ascontiguousarray(renderer.texture[:, :, ::-1])
    path = np.array(rows["cam_world"] + [T_world_cam[:3, 3]])
    hist = run.joint_history()
    t = np.asarray(rows["t"])
    err = np.asarray(rows["error"])
    now, _ = _now(run)
    return View(
        frames=[*frames, Frame("target", scene.T_world_target)],
        cameras=[
            CameraView("camera", T_world_cam, cam.fov_y_rad, cam.aspect, CURRENT, image),
            CameraView("goal camera", goal, cam.fov_y_rad, cam.aspect, GOAL),
        ],
        points=[
            PointSet(
                "target points", geo.transform_points(scene.T_world_target, scene.points_target)
            )
        ],
        lines=[Polyline("camera path", path, CURRENT, trail=True)],
        planes=[
            TexturedPlane("target plane", scene.T_world_target, texture, renderer.plane_side_m)
        ],
        arm_q=arm.q.copy(),
        images=panels,
        plots=[
            Plot(
                "image error ||f_d - f|| [px] (log scale, camera rate), ibvs",
                t,
                (("||f_d - f|| [px]", np.where(err > 0, err, np.nan)),),
                log_y=True,
            ),
            *_joint_plots(hist.t, hist.qd, hist.tau, "ibvs"),
        ],
        readout=_common_readout(run)
        + f"\n\nimage error now {now:.2f} px (tolerance {run.settings.tolerance:g} px)",
        metric=f"||e|| = {now:.2f} px",
    )


def _point_view(run: ArchitectureRun, panels, frames) -> View:
    task: PointTask = run.task
    arm = run.arm
    intr = task.camera.intrinsics
    marks = fixed_camera_marks(run)
    image = draw_fixed_camera(marks)
    panels.append(
        ImagePanel(
            "camera",
            image,
            CAPTIONS["camera"],
            trails=(ImageTrail(marks.trail_px, TRAIL_RGB),) if len(marks.trail_px) > 1 else (),
            ghosted=functools.partial(_fixed_camera_image, marks),
        )
    )
    rows = run.rows
    t = np.asarray(rows["t"])
    err = np.asarray(rows["error"])
    true = np.asarray(rows["true_error_mm"])
    cameras = [
        CameraView("fixed camera", task.T_world_cam, intr.fov_y_rad, intr.aspect, CURRENT, image),
    ]
    points = [
        PointSet("S", task.S_world[None], GOAL, 0.025),
        PointSet("tool point P", arm.P_world()[None], CURRENT, 0.02),
    ]
    offset = task.eol_offset_mm
    if offset > 1e-6:
        cameras.append(
            CameraView("believed camera", task.T_world_cam_estimated, intr.fov_y_rad,
                       intr.aspect, ERROR)
        )  # fmt: skip
        if task.endpoint == Endpoint.EOL:
            points.append(PointSet("S as believed", task.S_believed_world[None], ERROR))
    path = np.array(rows["tool_world"] + [arm.P_world()])
    hist = run.joint_history()
    now, true_now = _now(run)
    readout = _common_readout(run) + (
        f"\n\n**{task.endpoint}**: error the controller sees {now:.3f} mm; true "
        f"||P - S|| = {true_now:.3f} mm"
    )
    if task.endpoint == Endpoint.EOL and offset > 0.005:
        readout += f"; EOL must end {offset:.2f} mm from S (the calibration error moves S)"
    return View(
        frames=frames,
        cameras=cameras,
        points=points,
        lines=[Polyline("tool path", path, CURRENT, trail=True)],
        arm_q=arm.q.copy(),
        images=panels,
        plots=[
            Plot(
                "error [mm] (log scale, camera rate), point",
                t,
                (
                    ("seen by the controller [mm]", np.where(err > 0, err, np.nan)),
                    ("true ||P - S|| [mm]", np.where(true > 0, true, np.nan)),
                ),
                log_y=True,
            ),
            *_joint_plots(hist.t, hist.qd, hist.tau, "point"),
        ],
        readout=readout,
        metric=f"||P - S|| = {true_now:.2f} mm (controller sees {now:.2f} mm)",
    )
