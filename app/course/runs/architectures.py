"""Lesson 3's run: Sanderson and Weiss's structures on a Panda with joint dynamics (tutorial
Section III, Figs. 3-6; eqs 21, 24, 55).

:func:`architecture_loop` builds from the lesson's parameters the eye-in-hand four-dot image
task (eq 55) or the fixed-camera point task (EOL eq 21, ECL eq 24), under dynamic
look-and-move or direct visual servo, as the pipeline
:class:`~app.sim.architectures.ArchitectureRun` (its record, one ``architecture`` trace, is the
lesson's CSV); or the joint servo alone stepping one joint, a :class:`JointStepLoop` (rows
per joint period). :func:`configure` applies the live parameters at the next camera sample;
:func:`metrics` is what a headless run reports.
"""

from __future__ import annotations

import numpy as np

from app.control.endpoint import Endpoint
from app.control.ibvs import ResolvedRateIbvs
from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.core.choice import Choice
from app.core.errors import hand_eye_estimate
from app.course.lesson import ParamError
from app.course.scene_loop import SceneLoop
from app.robot.joint_servo import PdGains, design_pd, panda_joint_plant
from app.sim.architectures import (
    ArchitectureRun,
    DynamicPanda,
    ImageTask,
    JointStepRun,
    PointTask,
    RunSettings,
)
from app.world.scene import EyeInHandScene, square_target

__all__ = [
    "JointStepLoop",
    "Task",
    "architecture_loop",
    "configure",
    "metrics",
    "params_of",
]


class Task(Choice):
    """What is servoed: the error in the image, in 3D, or no vision at all."""

    IBVS = "ibvs"  # four dots seen by a camera on the hand (eq 55)
    POINT = "point"  # the tool point P to S, both seen by a fixed camera (eqs 21, 24)
    JOINT_STEP = "joint-step"  # the joint servo alone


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
FOREVER = 10_000_000  # [ticks] headless runs go until the run stops (it has its own limit)


class JointStepLoop(SceneLoop):
    """The joint step as a scene in time; ``state["run"]`` is the :class:`JointStepRun`."""

    @property
    def t(self) -> float:
        return float(self.state["run"].t)


def params_of(loop) -> dict:
    """The lesson's parameter values a loop of this module was built or configured with."""
    return loop.params if isinstance(loop, SceneLoop) else loop.meta["params"]


def joint_steps(params) -> tuple[float, int]:
    """The joint period h [s] and the camera period in joint periods (at least one)."""
    h = 1.0 / params["joint_rate_hz"]
    return h, max(1, int(round(params["joint_rate_hz"] / params["camera_rate_hz"])))


def joint_gains(plant, params) -> PdGains:
    """The PD gains of ``joint_bandwidth_hz`` and ``joint_damping``; a damping below what
    friction alone gives is a :class:`ParamError` that says so."""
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
    return PointTask(S_WORLD, camera, T_world_cam, T_world_cam, Endpoint(params["endpoint"]))


def architecture_loop(params, draw) -> ArchitectureRun | JointStepLoop:
    """The arm with its joint dynamics, the chosen task and structure, as a runnable loop
    drawn by ``draw(loop) -> View``."""
    arm = DynamicPanda()
    plant = panda_joint_plant(arm.model, arm.q)
    camera = Camera(Intrinsics())
    h, steps = joint_steps(params)
    joint_gains(plant, params)  # a damping friction alone exceeds is refused here, with its reason
    if params["task"] == Task.JOINT_STEP:
        step_rad = float(np.radians(params["step_deg"]))
        run = JointStepRun(arm, plant, joint_gains(plant, params), params["step_joint"] - 1,
                           step_rad, h, JOINT_STEP_TIME_S)  # fmt: skip
        loop = JointStepLoop(params, draw, _advance_joint_step, VIEW_PERIOD_JOINT_STEP,
                             FOREVER, FOREVER, metrics)  # fmt: skip
        loop.state["run"] = run
    else:
        task = (
            _image_task(arm, camera) if params["task"] == Task.IBVS else _point_task(params, camera)
        )
        settings = RunSettings(joint_period=h, period=steps * h)
        loop = ArchitectureRun(arm, plant, task, settings, params["structure"], draw=draw)
    configure(loop, params)
    return loop


def configure(loop: ArchitectureRun | JointStepLoop, params) -> None:
    """Apply the live parameters (at the next camera sample)."""
    if isinstance(loop, JointStepLoop):
        run = loop.state["run"]
        run.gains = joint_gains(run.plant, params)
        loop.params = dict(params)
        return
    run = loop
    joint_gains(run.plant, params)  # refuse an impossible damping before any change
    run.meta["params"] = dict(params)
    s = run.settings
    s.gain = params["gain"]
    s.camera_steps = joint_steps(params)[1]
    s.joint_bandwidth_hz = params["joint_bandwidth_hz"]
    s.joint_zeta = params["joint_damping"]
    s.direct_gain_scale = params["direct_gain_scale"]
    s.max_time_s = params["max_time_s"]
    mm, deg = params["hand_eye_error_mm"], params["hand_eye_error_deg"]
    task = run.task
    if isinstance(task, ImageTask):
        s.tolerance = params["tolerance_px"]
        task.T_ee_cam_estimated = hand_eye_estimate(run.arm.T_ee_cam, mm, deg)
    else:
        s.tolerance = params["tolerance_mm"]
        task.T_world_cam_estimated = hand_eye_estimate(task.T_world_cam, mm, deg)


def _advance_joint_step(loop: JointStepLoop, dt: float) -> None:
    """``dt`` of the joint step; every joint period joins the rows (the stepped joint)."""
    run: JointStepRun = loop.state["run"]
    run.step(dt)
    log, j = run.logs[-1], run.joint
    for t, q, tau in zip(log.t, log.q[:, j] - run.q0[j], log.tau[:, j], strict=True):
        loop.rows.append({"t": float(t), "q_step": float(q), "tau_step": float(tau)})
    if run.stopped:
        loop.stop(run.stop_reason)


def metrics(loop: ArchitectureRun | JointStepLoop) -> dict:
    """What the run achieved (:func:`~app.sim.architectures.architecture_metrics`, with the
    point task's ``eol_offset_mm``; the joint step's against its formulas)."""
    if isinstance(loop, JointStepLoop):
        return loop.state["run"].metrics()
    return loop.metrics()
