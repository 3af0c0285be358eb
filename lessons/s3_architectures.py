"""Lesson 3-architectures: Sanderson and Weiss's taxonomy on a Panda with joint dynamics
(tutorial Section III, Figs. 3-6; EOL and ECL with eqs 21 and 24)."""

from __future__ import annotations

import functools
from pathlib import Path

import cv2
import numpy as np

from app.control.ibvs import ResolvedRateIbvs, ServoFault
from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.core.errors import hand_eye_estimate
from app.course.lesson import Check, CheckResult, Equation, Lesson, Param, ParamError, Step
from app.course.scene_loop import SceneLoop
from app.course.view import (
    CameraView,
    Frame,
    ImagePanel,
    Plot,
    PointSet,
    Polyline,
    TexturedPlane,
    View,
)
from app.imaging.marks import draw_message
from app.imaging.render import Overlay, TargetRenderer
from app.robot.joint_servo import (
    design_pd,
    overshoot,
    panda_joint_plant,
    sampled_equivalent,
    step_response,
)
from app.sim.architectures import (
    ArchitectureRun,
    DynamicPanda,
    ImageTask,
    JointStepRun,
    PointTask,
    RunSettings,
    direct_period_limit,
    direct_spectral_radius,
)
from app.world.scene import EyeInHandScene, square_target

ID = "3-architectures"
ASSETS = Path(__file__).resolve().parents[1] / "assets"
DIAGRAMS = {  # drawn by tools/diagrams.py
    "fig3": "fig3_pb_look_and_move.png",  # dynamic position-based look-and-move
    "fig4": "fig4_ib_look_and_move.png",  # dynamic image-based look-and-move
    "fig5": "fig5_pbvs_direct.png",  # position-based visual servo (Weiss)
    "fig6": "fig6_ibvs_direct.png",  # image-based visual servo (Weiss)
    "joint-loop": "fig4_joint_loop.png",  # inside Figs. 3-4: the joint loop
}

# Panel captions stay the same for every run (the browser sets a caption once); the images
# say what they show.
CAPTIONS = {
    "structure": "the run's block diagram (Sanderson-Weiss)",
    "camera": "what the camera sees",
}

# The image task: the target placed from the home camera, and the taught goal (as in 5d).
IBVS_START = "0.15,-0.1,1.0,10,-10,50"  # target in the camera frame at the start
IBVS_GOAL = "0,0,0.75,0,0,0"  # ... and at the goal, where the desired image is taught
IBVS_SIDE_M = 0.2
# The point task: the stationing point S and a fixed camera watching it and the tool.
S_WORLD = np.array([0.55, 0.15, 0.65])  # [m]
FIXED_CAMERA_EYE = (0.8, -0.3, 0.9)  # [m], about 0.5 m from the work
FIXED_CAMERA_LOOK_AT = (0.49, 0.075, 0.715)  # [m], between the tool's start and S
JOINT_STEP_TIME_S = 1.0  # [s] how long a joint step is watched
VIEW_PERIOD_JOINT_STEP = 0.01  # [s] one tick of the joint-step run
PLOT_POINTS = 1500  # joint-rate plots are decimated to about this many points

TASKS = ("ibvs", "point", "joint-step")
STRUCTURES = ("look-and-move", "direct")

PARAMS = (
    Param(
        "task",
        "choice",
        "ibvs",
        "ibvs: four dots seen by a camera on the hand, error in the image; point: the tool "
        "point P to a point S, both seen by a fixed camera, error in 3D; joint-step: the "
        "joint servo alone",
        choices=TASKS,
        live=False,
    ),
    Param(
        "structure",
        "choice",
        "look-and-move",
        "look-and-move: vision gives joint velocity set-points to a fast joint servo; "
        "direct: vision computes the joint torques itself, at the camera rate",
        choices=STRUCTURES,
        live=False,
    ),
    Param(
        "endpoint",
        "choice",
        "EOL",
        "point task: EOL, the tool is located through the kinematics and the believed camera "
        "pose; ECL, the camera sees the tool point too",
        choices=("EOL", "ECL"),
        live=False,
    ),
    Param(
        "diagram",
        "choice",
        "current",
        "which block diagram the panel shows: the run's own structure, or any of Figs. 3-6",
        choices=("current", *DIAGRAMS),
    ),
    Param("gain", "float", 1.0, "K of the visual law (eq 55, eqs 21/24)", "1/s", 0.0, 10.0, 0.1),
    Param(
        "camera_rate_hz",
        "float",
        25.0,
        "rate of the vision loop (rounded to a whole number of joint periods)",
        "Hz",
        2.0,
        500.0,
        1.0,
    ),
    Param(
        "joint_rate_hz",
        "float",
        1000.0,
        "rate of the joint servo and of the simulation's time step",
        "Hz",
        100.0,
        10000.0,
        100.0,
        live=False,
    ),
    Param(
        "joint_bandwidth_hz",
        "float",
        10.0,
        "natural frequency wn / 2 pi of every closed joint loop",
        "Hz",
        0.5,
        50.0,
        0.5,
    ),
    Param(
        "joint_damping",
        "float",
        0.7,
        "damping ratio zeta of every closed joint loop",
        "",
        0.05,
        3.0,
        0.05,
    ),
    Param(
        "direct_gain_scale",
        "float",
        1.0,
        "direct structure: its velocity gain as a fraction of the joint servo's Kd "
        "(1 = the same gains)",
        "",
        0.01,
        2.0,
        0.01,
    ),
    Param(
        "hand_eye_error_mm",
        "float",
        0.0,
        "translation error of the believed camera mount: on the hand (ibvs) or in the "
        "world (point task, the fixed camera's calibration)",
        "mm",
        0.0,
        100.0,
        1.0,
    ),
    Param(
        "hand_eye_error_deg",
        "float",
        0.0,
        "rotation error of the believed camera mount (same axis as the translation)",
        "deg",
        0.0,
        10.0,
        0.1,
    ),
    Param("step_joint", "int", 1, "joint-step: which joint steps", "", 1, 7, 1, live=False),
    Param(
        "step_deg",
        "float",
        2.0,
        "joint-step: size of the set-point step (above about 2.5 deg joint 1's torque "
        "saturates at its 87 N m limit)",
        "deg",
        0.1,
        45.0,
        0.1,
        live=False,
    ),
    Param(
        "tolerance_px",
        "float",
        0.5,
        "ibvs: converged below this image error",
        "px",
        0.01,
        20.0,
        0.01,
    ),
    Param(
        "tolerance_mm",
        "float",
        0.1,
        "point task: converged below this error",
        "mm",
        0.01,
        20.0,
        0.01,
    ),
    Param("max_time_s", "float", 20.0, "the run gives up after this", "s", 1.0, 120.0, 1.0),
)

EQUATIONS = (
    Equation(
        "Fig. 4, robot",
        r"I_j \ddot q_j + b_j \dot q_j = \tau_j",
        "each joint: inertia I_j (the diagonal of the Panda's M(q) at home), viscous "
        "friction b_j; the torque is held over each joint period h",
    ),
    Equation(
        "Fig. 4, joint controllers",
        r"\tau = K_p (q_r - q) + K_d (\dot q_r - \dot q), \qquad "
        r"\omega_n = \sqrt{\frac{K_p}{I}}, \quad \zeta = \frac{b + K_d}{2 \sqrt{K_p I}}",
        "the PD joint servo at the joint rate, and the second-order loop it makes",
    ),
    Equation(
        "Fig. 4, step",
        r"M_p = e^{-\pi \zeta / \sqrt{1 - \zeta^2}}, \qquad "
        r"t_p = \frac{\pi}{\omega_n \sqrt{1 - \zeta^2}}",
        "overshoot and peak time of the closed joint loop's step response",
    ),
    Equation(
        "55",
        r"u = K\,J^{+}(r)\,e(f), \qquad \dot q_r = J_q^{+}\,u",
        "look-and-move: the visual law's screw becomes the joint servo's velocity set-point",
    ),
    Equation(
        "Fig. 6",
        r"\tau = s K_d\, J_q^{+} (u - \hat v), \qquad "
        r"\hat v = J^{+} \frac{f_k - f_{k-1}}{T}",
        "direct: vision computes the torques, held for the camera period T; the velocity "
        "is seen in two images",
    ),
    Equation(
        "21",
        r"u_3 = -k \left(\hat x_e({}^{e}P) - \hat x_c({}^{c}\hat S)\right)",
        "EOL: the tool point P from the kinematics, S through the believed camera pose",
    ),
    Equation(
        "24",
        r"u_3 = -k\, \hat x_c({}^{c}\hat P - {}^{c}\hat S)",
        "ECL: both points seen by the camera",
    ),
)


# --- the loop ------------------------------------------------------------------------------


class ArchitectureLoop(SceneLoop):
    """A :class:`SceneLoop` whose clock is the simulation's (the camera period may change)."""

    @property
    def t(self) -> float:
        return float(self.state["run"].t)


def _joint_steps(params) -> tuple[float, int]:
    """The joint period h [s] and the camera period in joint periods."""
    h = 1.0 / params["joint_rate_hz"]
    return h, max(1, int(round(params["joint_rate_hz"] / params["camera_rate_hz"])))


def _gains(plant, params):
    try:
        return design_pd(plant, params["joint_bandwidth_hz"], params["joint_damping"])
    except ValueError as err:
        raise ParamError(f"joint_damping: {err}") from None


def _image_task(arm: DynamicPanda, camera: Camera) -> ImageTask:
    start, goal = geo.parse_pose(IBVS_START), geo.parse_pose(IBVS_GOAL)
    points = square_target(IBVS_SIDE_M)
    goal_view = camera.project(geo.transform_points(goal, points))
    scene = EyeInHandScene(arm, camera, arm.T_world_cam() @ start, points, goal)
    controller = ResolvedRateIbvs(goal_view.px, goal_view.depth, camera.intrinsics)
    return ImageTask(scene, controller, arm.T_ee_cam)


def _point_task(params, camera: Camera) -> PointTask:
    T_world_cam = geo.look_at(FIXED_CAMERA_EYE, FIXED_CAMERA_LOOK_AT)
    return PointTask(S_WORLD, camera, T_world_cam, T_world_cam, params["endpoint"])


def build(params) -> ArchitectureLoop:
    """The arm with its joint dynamics, the chosen task and structure, as a runnable loop."""
    arm = DynamicPanda()
    plant = panda_joint_plant(arm.model, arm.q)
    camera = Camera(Intrinsics())
    h, steps = _joint_steps(params)
    _gains(plant, params)  # a damping friction alone exceeds is refused here, with its reason
    if params["task"] == "joint-step":
        step_rad = float(np.radians(params["step_deg"]))
        run = JointStepRun(arm, plant, _gains(plant, params), params["step_joint"] - 1,
                           step_rad, h, JOINT_STEP_TIME_S)  # fmt: skip
        advance, period = _advance_joint_step, VIEW_PERIOD_JOINT_STEP
    else:
        task = _image_task(arm, camera) if params["task"] == "ibvs" else _point_task(params, camera)
        settings = RunSettings(structure=params["structure"], joint_period=h, camera_steps=steps)
        run = ArchitectureRun(arm, plant, task, settings)
        advance, period = _advance, steps * h
    forever = 10_000_000  # headless: until the run stops (it has its own time limit)
    loop = ArchitectureLoop(params, draw_view, advance, period, forever, forever, _metrics)
    loop.state["run"] = run
    configure(loop, params)
    return loop


def configure(loop: ArchitectureLoop, params) -> None:
    """Apply the live parameters (at the next camera sample)."""
    run = loop.state["run"]
    gains = _gains(run.plant, params)  # refuse an impossible damping before changing anything
    loop.params = dict(params)
    if isinstance(run, JointStepRun):
        run.gains = gains
        return
    h, steps = _joint_steps(params)
    s = run.settings
    s.gain = params["gain"]
    s.camera_steps = steps
    s.joint_bandwidth_hz = params["joint_bandwidth_hz"]
    s.joint_zeta = params["joint_damping"]
    s.direct_gain_scale = params["direct_gain_scale"]
    s.max_time_s = params["max_time_s"]
    loop.settings.period = steps * h
    mm, deg = params["hand_eye_error_mm"], params["hand_eye_error_deg"]
    task = run.task
    if isinstance(task, ImageTask):
        s.tolerance = params["tolerance_px"]
        task.T_ee_cam_estimated = hand_eye_estimate(run.arm.T_ee_cam, mm, deg)
    else:
        s.tolerance = params["tolerance_mm"]
        task.T_world_cam_estimated = hand_eye_estimate(task.T_world_cam, mm, deg)


def _advance(loop: ArchitectureLoop, dt: float) -> None:
    run: ArchitectureRun = loop.state["run"]
    before = len(run.record.t)
    run.step()
    rec = run.record
    if len(rec.t) > before:
        row = {"t": rec.t[-1], "error": rec.error[-1], "true_error_mm": rec.true_error_mm[-1]}
        row.update({f"q{j + 1}": float(v) for j, v in enumerate(rec.q[-1])})
        name = "dq_ref" if run.settings.structure == "look-and-move" else "tau"
        row.update({f"{name}{j + 1}": float(v) for j, v in enumerate(rec.command[-1])})
        loop.rows.append(row)
    if run.stopped:
        loop.stop(run.stop_reason)


def _advance_joint_step(loop: ArchitectureLoop, dt: float) -> None:
    run: JointStepRun = loop.state["run"]
    run.step(dt)
    log, j = run.logs[-1], run.joint
    for t, q, tau in zip(log.t, log.q[:, j] - run.q0[j], log.tau[:, j], strict=True):
        loop.rows.append({"t": float(t), "q_step": float(q), "tau_step": float(tau)})
    if run.stopped:
        loop.stop(run.stop_reason)


def _metrics(loop: ArchitectureLoop) -> dict:
    run = loop.state["run"]
    out = run.metrics()
    if isinstance(run, ArchitectureRun) and isinstance(run.task, PointTask):
        out["eol_offset_mm"] = eol_offset_mm(run.task)
    return out


def eol_offset_mm(task: PointTask) -> float:
    """Where EOL must end, analytically: ``||x_c_hat(^cS) - S||`` [mm] (eq 21 at E = 0)."""
    return 1e3 * float(np.linalg.norm(task.S_believed_world - task.S_world))


# --- the view ------------------------------------------------------------------------------


@functools.cache
def diagram_rgb(key: str) -> np.ndarray:
    """A diagram of ``assets/`` as RGB (or, if the file is missing, an image that says so)."""
    image = cv2.imread(str(ASSETS / DIAGRAMS[key]), cv2.IMREAD_COLOR)
    if image is None:
        image = np.full((420, 960, 3), 255, np.uint8)
        cv2.putText(image, f"missing: assets/{DIAGRAMS[key]}", (20, 200),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.9, (0, 0, 200), 2, cv2.LINE_AA)  # fmt: skip
        cv2.putText(image, "draw it with: python -m tools.diagrams", (20, 250),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.8, (60, 60, 60), 2, cv2.LINE_AA)  # fmt: skip
    return np.ascontiguousarray(image[:, :, ::-1])


def current_diagram(params) -> str:
    """The figure of the run's structure: Figs. 3-6, or the joint loop for joint-step."""
    if params["diagram"] != "current":
        return params["diagram"]
    if params["task"] == "joint-step":
        return "joint-loop"
    position_based = params["task"] == "point"
    if params["structure"] == "look-and-move":
        return "fig3" if position_based else "fig4"
    return "fig5" if position_based else "fig6"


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


def draw_view(loop: ArchitectureLoop) -> View:
    run = loop.state["run"]
    params = loop.params
    key = current_diagram(params)
    panels = [ImagePanel("structure", diagram_rgb(key), CAPTIONS["structure"])]
    arm = run.arm
    arm.set_q(run.sim.q)
    frames = [Frame("world", np.eye(4), 0.2), Frame("hand", arm.T_world_ee())]
    if isinstance(run, JointStepRun):
        return _joint_step_view(loop, run, panels, frames)
    if isinstance(run.task, ImageTask):
        return _ibvs_view(loop, run, panels, frames)
    return _point_view(loop, run, panels, frames)


def _joint_step_view(loop, run: JointStepRun, panels, frames) -> View:
    a = run.analytic()
    t, y = run.response()
    hist = run.history()
    sl = _decimate(len(t))
    step_deg = np.degrees(run.step_rad)
    blank = np.full((240, 320, 3), 245, np.uint8)
    cv2.putText(blank, "no camera in this task", (40, 110), cv2.FONT_HERSHEY_SIMPLEX, 0.6,
                (60, 60, 60), 1, cv2.LINE_AA)  # fmt: skip
    cv2.putText(blank, "(the Plots tab has the step)", (30, 140), cv2.FONT_HERSHEY_SIMPLEX,
                0.5, (90, 90, 90), 1, cv2.LINE_AA)  # fmt: skip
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
    s = run.settings
    gains = run.gains
    m = run.metrics()
    rate = 1.0 / s.camera_period
    inner = (
        f"joint servo at {1.0 / s.joint_period:.0f} Hz"
        if s.structure == "look-and-move"
        else f"no joint servo (torques held for T; simulated at {1.0 / s.joint_period:.0f} Hz)"
    )
    lines = [
        f"**{s.structure}**, camera at {rate:.1f} Hz (T = {1e3 * s.camera_period:.0f} ms), "
        f"{inner}, K = {s.gain:g} 1/s",
    ]
    if s.structure == "direct":
        rho = direct_spectral_radius(run.plant, gains, s.direct_gain_scale, s.gain, s.camera_period)
        limit = direct_period_limit(run.plant, gains, s.direct_gain_scale, s.gain)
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
    rec = run.record
    if rec.error:
        return rec.error[-1], rec.true_error_mm[-1]
    try:
        sense = run.task.sense(run.arm)
    except ServoFault:
        return float("nan"), float("nan")
    return sense.norm, sense.true_error_mm


def _ibvs_view(loop, run: ArchitectureRun, panels, frames) -> View:
    task: ImageTask = run.task
    scene = task.scene
    arm = run.arm
    cam = scene.camera.intrinsics
    renderer = loop.state.get("renderer")
    if renderer is None:
        renderer = loop.state["renderer"] = TargetRenderer(cam, scene.points_target)
    rec = run.record
    obs = scene.observe()
    desired = task.controller.desired_px
    failed = run.stopped and not run.converged
    trails = np.array([f for f in rec.features_px[-200:] if f is not None]).reshape(-1, 4, 2)
    overlay = Overlay(obs.projection.px, desired, trails, run.stop_reason if failed else "")
    bgr = renderer.render(obs.T_cam_target, overlay)
    cv2.putText(bgr, "hand camera (eye-in-hand)", (10, bgr.shape[0] - 14),
                cv2.FONT_HERSHEY_SIMPLEX, 0.55, (230, 230, 230), 1, cv2.LINE_AA)  # fmt: skip
    image = bgr[:, :, ::-1]
    panels.append(ImagePanel("camera", np.ascontiguousarray(image), CAPTIONS["camera"]))
    T_world_cam = arm.T_world_cam()
    goal = scene.T_world_cam_goal()
    texture = np.ascontiguousarray(renderer.texture[:, :, ::-1])
    path = np.array(rec.cam_world + [T_world_cam[:3, 3]])
    hist = run.joint_history()
    t = np.asarray(rec.t)
    err = np.asarray(rec.error)
    now, _ = _now(run)
    return View(
        frames=[*frames, Frame("target", scene.T_world_target)],
        cameras=[
            CameraView("camera", T_world_cam, cam.fov_y_rad, cam.aspect, (255, 140, 40), image),
            CameraView("goal camera", goal, cam.fov_y_rad, cam.aspect, (60, 190, 60)),
        ],
        points=[
            PointSet(
                "target points", geo.transform_points(scene.T_world_target, scene.points_target)
            )
        ],
        lines=[Polyline("camera path", path, (255, 140, 40))],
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


def _fixed_camera_image(run: ArchitectureRun) -> np.ndarray:
    """What the fixed camera sees: the arm as a stick figure, S (green ring), the tool point
    P (orange dot) and its trail, and S where the controller believes it is (red cross)."""
    task: PointTask = run.task
    intr = task.camera.intrinsics
    w, h = intr.resolution_px
    img = np.full((h, w, 3), (70, 64, 58), np.uint8)  # BGR
    T_cam_world = geo.inverse(task.T_world_cam)

    def px(points_world):
        proj = task.camera.project(geo.transform_points(T_cam_world, np.atleast_2d(points_world)))
        return proj.px, proj.behind | proj.outside, proj.behind

    def pt(p):
        return (int(round(p[0] * 16)), int(round(p[1] * 16)))

    stick, _, behind = px(run.arm.joint_origins_world())
    for a, b, ba, bb in zip(stick[:-1], stick[1:], behind[:-1], behind[1:], strict=True):
        if not (ba or bb):  # OpenCV clips what leaves the image
            cv2.line(img, pt(a), pt(b), (200, 200, 200), 6, cv2.LINE_AA, 4)
    trail = np.array(run.record.tool_world[-300:]).reshape(-1, 3)
    if len(trail) > 1:
        tpx, tbad, _ = px(trail)
        poly = np.round(tpx[~tbad] * 16).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(img, [poly], False, (40, 120, 200), 1, cv2.LINE_AA, 4)
    (s_px,), (s_bad,), _ = px(task.S_world)
    if not s_bad:
        cv2.circle(img, pt(s_px), 11 * 16, (90, 220, 90), 2, cv2.LINE_AA, 4)
        cv2.putText(img, "S", (int(s_px[0]) - 28, int(s_px[1]) - 12), cv2.FONT_HERSHEY_SIMPLEX,
                    0.6, (90, 220, 90), 2, cv2.LINE_AA)  # fmt: skip
    if task.endpoint == "EOL":
        (b_px,), (b_bad,), _ = px(task.S_believed_world)
        if not b_bad and np.linalg.norm(b_px - s_px) > 0.5:
            c = pt(b_px)
            r = 8 * 16
            cv2.line(img, (c[0] - r, c[1] - r), (c[0] + r, c[1] + r), (60, 60, 230), 2,
                     cv2.LINE_AA, 4)  # fmt: skip
            cv2.line(img, (c[0] - r, c[1] + r), (c[0] + r, c[1] - r), (60, 60, 230), 2,
                     cv2.LINE_AA, 4)  # fmt: skip
    (p_px,), (p_bad,), _ = px(run.arm.P_world())
    if not p_bad:
        cv2.circle(img, pt(p_px), 6 * 16, (40, 170, 255), -1, cv2.LINE_AA, 4)
    legend = [("S: green ring", (90, 220, 90)), ("tool point P: orange", (40, 170, 255))]
    if task.endpoint == "EOL":
        legend.append(("S as the EOL controller believes: red x", (60, 60, 230)))
    legend.append(("fixed camera", (230, 230, 230)))
    for i, (label, color) in enumerate(reversed(legend)):
        cv2.putText(img, label, (10, h - 14 - 22 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.55, color,
                    1, cv2.LINE_AA)  # fmt: skip
    if run.stopped and not run.converged:
        draw_message(img, run.stop_reason)
    return np.ascontiguousarray(img[:, :, ::-1])


def _point_view(loop, run: ArchitectureRun, panels, frames) -> View:
    task: PointTask = run.task
    arm = run.arm
    intr = task.camera.intrinsics
    image = _fixed_camera_image(run)
    panels.append(ImagePanel("camera", image, CAPTIONS["camera"]))
    rec = run.record
    t = np.asarray(rec.t)
    err = np.asarray(rec.error)
    true = np.asarray(rec.true_error_mm)
    cameras = [
        CameraView("fixed camera", task.T_world_cam, intr.fov_y_rad, intr.aspect,
                   (255, 140, 40), image),
    ]  # fmt: skip
    points = [
        PointSet("S", task.S_world[None], (60, 190, 60), 0.025),
        PointSet("tool point P", arm.P_world()[None], (255, 140, 40), 0.02),
    ]
    offset = eol_offset_mm(task)
    if offset > 1e-6:
        cameras.append(
            CameraView("believed camera", task.T_world_cam_estimated, intr.fov_y_rad,
                       intr.aspect, (220, 40, 40))
        )  # fmt: skip
        if task.endpoint == "EOL":
            points.append(PointSet("S as believed", task.S_believed_world[None], (220, 40, 40)))
    path = np.array(rec.tool_world + [arm.P_world()])
    hist = run.joint_history()
    now, true_now = _now(run)
    readout = _common_readout(run) + (
        f"\n\n**{task.endpoint}**: error the controller sees {now:.3f} mm; true "
        f"||P - S|| = {true_now:.3f} mm"
    )
    if task.endpoint == "EOL" and offset > 0.005:
        readout += f"; EOL must end {offset:.2f} mm from S (the calibration error moves S)"
    return View(
        frames=frames,
        cameras=cameras,
        points=points,
        lines=[Polyline("tool path", path, (255, 140, 40))],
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


# --- guided steps --------------------------------------------------------------------------


def _run(loop):
    return loop.state["run"]


def _stepped_overshoot(loop) -> float:
    run = _run(loop)
    if not isinstance(run, JointStepRun) or not run.logs:
        return 0.0
    return float(run.response()[1].max() - 1.0)


def _true_error(loop) -> float:
    rec = _run(loop).record
    return rec.true_error_mm[-1] if rec.true_error_mm else float("nan")


STEPS = (
    Step(
        "Two questions, four structures",
        "Sanderson and Weiss sort every visual servo by two questions:\n\n"
        "1. **Hierarchical or direct?** Does vision give set-points to the robot's own joint "
        "controllers (*dynamic look-and-move*), or does it compute the joint torques itself "
        "(*direct visual servo*)?\n"
        "2. **Error in 3D or in the image?** Is the error a pose (*position-based*) or image "
        "features (*image-based*)?\n\n"
        "The panel shows the block diagram of the run you are looking at: now Fig. 4, an "
        "image-based look-and-move loop on the Panda.",
        "Set diagram = fig5 (then fig3, fig6) and compare: where does the joint loop go?",
        lambda loop, p: p["diagram"] != "current",
    ),
    Step(
        "The joint servo",
        "Look-and-move needs a fast inner loop. Each Panda joint here is an inertia with a "
        "little friction, **I q'' + b q' = tau**, driven by a PD servo at 1 kHz. Closed, "
        "each joint is a second-order system with natural frequency wn and damping ratio "
        "zeta: at zeta = 0.7 a step overshoots by 4.6 % at t_p = pi / (wn sqrt(1 - zeta^2)). "
        "The plot compares the simulated step with the formula.",
        "Set task = joint-step and play; then set joint_damping = 0.3 and press Play again: "
        "the formula says 37 % overshoot, the 1 kHz loop gives 39 % (the readout says why).",
        lambda loop, p: (
            p["task"] == "joint-step"
            and p["joint_damping"] <= 0.4
            and _stepped_overshoot(loop) > 0.2
        ),
    ),
    Step(
        "Dynamic look-and-move (Fig. 4)",
        "Back to the four dots. Every 40 ms (a 25 Hz camera) the law u = K J+ e gives a "
        "camera velocity; the robot's resolved-rate interface turns it into joint "
        "velocities, and the joint servo tracks them at 1 kHz. To vision the arm looks like "
        "an ideal velocity source.",
        "Set task = ibvs, structure = look-and-move and play: the dots slide onto the rings.",
        lambda loop, p: (
            p["task"] == "ibvs" and p["structure"] == "look-and-move" and loop.converged
        ),
    ),
    Step(
        "Direct visual servo (Fig. 6)",
        "Now remove the joint servo. The vision loop computes the torques itself, "
        "tau = Kd J+ (u - v), with the *same* gains, and the arm's velocity v can only be "
        "seen in the difference of two images. Everything is closed at 25 Hz instead of "
        "1 kHz, and the arm's inertia does not wait: the torques swing to their limits and "
        "the dots leave the image within a third of a second.",
        "Set structure = direct and play. Watch the torques in the Plots tab.",
        lambda loop, p: p["structure"] == "direct" and loop.stopped and not loop.converged,
    ),
    Step(
        "How fast must the camera be?",
        "For the linearised direct loop the readout gives its largest pole and the longest "
        "camera period that keeps it stable: about 22 ms (45 Hz) with the joint servo's "
        "gains, so a 25 Hz camera is too slow. Watch the elbow too: the arm has 7 joints "
        "for 6 degrees of freedom, and its self-motion (the elbow swinging while the hand "
        "stays put) is invisible to the camera, so under direct control nothing damps it.",
        "Keep structure = direct, set camera_rate_hz = 100 and play: now it converges.",
        lambda loop, p: p["structure"] == "direct" and p["camera_rate_hz"] >= 50 and loop.converged,
    ),
    Step(
        "Stable but slow",
        "At 25 Hz the direct loop can be made stable by lowering its velocity gain, but it "
        "then cannot damp the arm well: it overshoots and settles late. Look-and-move at the "
        "same K does not have this problem.",
        "Set camera_rate_hz = 25, gain = 2, direct_gain_scale = 0.2 and play; compare with "
        "structure = look-and-move at gain = 2 (about 3.3 s).",
        lambda loop, p: (
            p["structure"] == "direct"
            and p["camera_rate_hz"] <= 30
            and p["direct_gain_scale"] <= 0.3
            and loop.converged
        ),
    ),
    Step(
        "An error in 3D (Fig. 3)",
        "A fixed camera watches a stationing point S (green) and the tool point P between "
        "the fingers (orange). The error is a 3D vector, u3 = -k E: a position-based "
        "look-and-move loop. In **EOL** the controller locates the tool through the robot's "
        "kinematics, and S through the camera's believed pose (eq 21).",
        "Set task = point, structure = look-and-move, endpoint = EOL and play.",
        lambda loop, p: p["task"] == "point" and loop.converged,
    ),
    Step(
        "EOL: an error nobody sees",
        "Give the camera calibration an error. The controller still drives its own error "
        "to zero, but it has moved S to where the wrong camera pose puts it (red cross): "
        "the tool stops off target, by exactly the calibration's displacement of S.",
        "Set hand_eye_error_mm = 20 and play: the tool ends about 20 mm from S.",
        lambda loop, p: (
            p["task"] == "point"
            and p["endpoint"] == "EOL"
            and p["hand_eye_error_mm"] >= 10
            and loop.converged
            and _true_error(loop) > 5.0
        ),
    ),
    Step(
        "ECL: watch the tool",
        "In **ECL** the camera sees P and S in the same image, and the error is their "
        "difference (eq 24). The believed camera pose only rotates the correction: the tool "
        "ends on S whatever the calibration error.",
        "Keep hand_eye_error_mm = 20, set endpoint = ECL and play: ||P - S|| ends below 0.1 mm.",
        lambda loop, p: (
            p["task"] == "point"
            and p["endpoint"] == "ECL"
            and p["hand_eye_error_mm"] >= 10
            and loop.converged
            and _true_error(loop) < p["tolerance_mm"]
        ),
    ),
)


# --- checks --------------------------------------------------------------------------------


def run_headless(**over) -> ArchitectureLoop:
    """Build with the defaults overridden by ``over`` and run until the run stops."""
    loop = LESSON.build(LESSON.resolve(over))
    loop.run()
    return loop


def _summary(loop) -> str:
    m = _metrics(loop)
    unit = m.get("error_unit", "")
    low = float(np.min(loop.state["run"].record.error))
    return (
        f"{m['stop_reason']} at t = {m['time_s']:.2f} s, error {m['first_error']:.1f} -> "
        f"lowest {low:.3g} -> last {m['final_error']:.3g} {unit}, {m['error_rises']} rises"
    )


def check_look_and_move_vs_direct() -> CheckResult:
    lam = run_headless(task="ibvs", structure="look-and-move")
    direct = run_headless(task="ibvs", structure="direct")
    d = _metrics(direct)
    run = direct.state["run"]
    rho = direct_spectral_radius(run.plant, run.gains, 1.0, 1.0, run.settings.camera_period)
    ok = lam.converged and not direct.converged and d["error_rises"] > 0 and rho > 1.0
    ok = ok and ("left the image" in d["stop_reason"] or d["max_error_ratio"] > 1.0)
    return CheckResult(
        ok,
        f"25 Hz camera, K = 1 1/s, same gains: look-and-move {_summary(lam)}; "
        f"direct {_summary(direct)}, torques saturated: {d['torque_saturated']}; "
        f"its linearised loop has a pole of modulus {rho:.3f} (> 1)",
    )


def check_direct_slower() -> CheckResult:
    common = dict(task="ibvs", gain=2.0, camera_rate_hz=25.0)
    lam = run_headless(**common, structure="look-and-move")
    direct = run_headless(**common, structure="direct", direct_gain_scale=0.2)
    t_lam, t_dir = _metrics(lam)["time_s"], _metrics(direct)["time_s"]
    ok = lam.converged and direct.converged and t_dir > 1.5 * t_lam
    ok = ok and _metrics(direct)["error_rises"] > _metrics(lam)["error_rises"]
    return CheckResult(
        ok,
        f"K = 2 1/s at 25 Hz, direct velocity gain 0.2 Kd (stable): look-and-move "
        f"{_summary(lam)}; direct {_summary(direct)}; {t_dir / t_lam:.2f}x slower",
    )


def check_direct_bound() -> CheckResult:
    probe = LESSON.build(LESSON.resolve({"task": "ibvs", "structure": "direct"}))
    run = probe.state["run"]
    limit = direct_period_limit(run.plant, run.gains, 1.0, 1.0)
    h = run.settings.joint_period
    n_stable = int(np.floor(0.9 * limit / h))
    n_unstable = int(np.ceil(1.1 * limit / h))
    stable = run_headless(task="ibvs", structure="direct", camera_rate_hz=1.0 / (n_stable * h))
    unstable = run_headless(task="ibvs", structure="direct", camera_rate_hz=1.0 / (n_unstable * h))
    ok = stable.converged and not unstable.converged and _metrics(unstable)["error_rises"] > 0
    return CheckResult(
        ok,
        f"sampled-model bound T* = {1e3 * limit:.2f} ms; T = {n_stable} ms: "
        f"{_summary(stable)}; T = {n_unstable} ms: {_summary(unstable)}",
    )


def check_eol_ecl() -> CheckResult:
    """EOL's error is ``E = P - S_hat`` (eq 21), so at the end ``| ||P - S|| - ||S_hat - S|| |``
    is at most the residual ``||E||`` (triangle inequality); ECL's ``||E|| = ||P - S||``."""
    errors_mm = (0.0, 10.0, 20.0, 40.0)
    tol = LESSON.param("tolerance_mm").default
    eol, ecl, predicted, residual = [], [], [], []
    converged = True
    for e in errors_mm:
        for endpoint in ("EOL", "ECL"):
            loop = run_headless(task="point", endpoint=endpoint, hand_eye_error_mm=e,
                                hand_eye_error_deg=e / 20.0)  # fmt: skip
            m = _metrics(loop)
            converged &= loop.converged
            if endpoint == "EOL":
                eol.append(m["final_true_error_mm"])
                predicted.append(m["eol_offset_mm"])
                residual.append(m["final_error"])
            else:
                ecl.append(m["final_true_error_mm"])
    eol, ecl, predicted, residual = map(np.array, (eol, ecl, predicted, residual))
    ok = (
        converged
        and bool(np.all(np.diff(eol) > 0))
        and bool(np.all(np.abs(eol - predicted) <= residual + 1e-9))
        and bool(np.all(ecl < tol))
    )
    fmt = ", ".join
    return CheckResult(
        ok,
        f"camera calibration error {fmt(f'{e:g} mm/{e / 20:g} deg' for e in errors_mm)}: "
        f"EOL ends at {fmt(f'{v:.2f}' for v in eol)} mm from S (predicted "
        f"{fmt(f'{v:.2f}' for v in predicted)} mm, each within its residual < {tol:g} mm); "
        f"ECL at {fmt(f'{v:.3f}' for v in ecl)} mm (< {tol:g} mm)",
    )


def check_joint_step() -> CheckResult:
    """The default step against the continuous formulas; at zeta = 0.3 the sampled loop's
    overshoot against the half-period-delay estimate (``sampled_equivalent``)."""
    loop = run_headless(task="joint-step")
    m = _metrics(loop)
    run = loop.state["run"]
    wn_h = m["wn_rad_s"] * run.sim.h
    ok = (
        loop.converged
        and not m["torque_saturated"]
        and abs(m["overshoot_measured_pct"] - m["overshoot_formula_pct"]) < 0.05
        and abs(m["peak_time_measured_s"] - m["peak_time_formula_s"]) <= 3 * run.sim.h
        and m["max_deviation_from_formula"] < 0.5 * wn_h
    )
    low = _metrics(run_headless(task="joint-step", joint_damping=0.3))
    _, zeta_s = sampled_equivalent(low["wn_rad_s"], low["zeta"], run.sim.h)
    sampled_pct = 100 * overshoot(zeta_s)
    ok = ok and abs(low["overshoot_measured_pct"] - sampled_pct) < 0.1
    ok = ok and abs(low["overshoot_measured_pct"] - low["overshoot_formula_pct"]) > 1.0
    return CheckResult(
        ok,
        f"joint 1, 2 deg at 1 kHz: overshoot {m['overshoot_measured_pct']:.3f} % vs "
        f"{m['overshoot_formula_pct']:.3f} % (formula), peak at "
        f"{1e3 * m['peak_time_measured_s']:.0f} ms vs {1e3 * m['peak_time_formula_s']:.2f} ms, "
        f"largest deviation {m['max_deviation_from_formula']:.4f} of the step "
        f"(< wn h / 2 = {0.5 * wn_h:.4f}), peak torque {m['max_torque_nm']:.1f} N m; "
        f"zeta = 0.3: {low['overshoot_measured_pct']:.2f} % simulated, "
        f"{low['overshoot_formula_pct']:.2f} % continuous formula, {sampled_pct:.2f} % with "
        f"the sampling's half-period delay (zeta' = {zeta_s:.4f})",
    )


CHECKS = (
    Check(
        "look-and-move-vs-direct",
        "with the same gains and a 25 Hz camera, look-and-move reaches the goal and direct "
        "visual servo oscillates and diverges",
        check_look_and_move_vs_direct,
    ),
    Check(
        "direct-stable-but-slower",
        "made stable at 25 Hz by a lower velocity gain, direct visual servo is slower than "
        "look-and-move at the same K, and overshoots",
        check_direct_slower,
    ),
    Check(
        "direct-camera-rate-bound",
        "the direct loop converges just below the camera period bound of its sampled model "
        "and diverges just above it",
        check_direct_bound,
    ),
    Check(
        "eol-grows-ecl-zero",
        "with a camera calibration error the EOL run ends off target by the predicted "
        "amount, growing with the error; the ECL run ends at the target",
        check_eol_ecl,
    ),
    Check(
        "joint-servo-second-order",
        "the 1 kHz joint loop's step matches the second-order formulas (overshoot, peak time)",
        check_joint_step,
    ),
)

LESSON = Lesson(
    id=ID,
    section="III",
    title="Servoing architectures: look-and-move, direct, EOL and ECL",
    summary="Sanderson and Weiss's taxonomy on a Panda with joint dynamics: a fast joint "
    "servo under vision, vision alone, and what observing the tool buys.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
)
