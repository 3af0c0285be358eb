"""The lesson template: a minimal servo lesson on the pipeline (tutorial V-D, eq 55, and VII).

Copy it to start a lesson; the leading underscore is all that hides this file from the course.

1. ``cp lessons/_template.py lessons/sN_name.py``: N the tutorial's section (``s7_dynamics``);
   lessons of one section sort by file name (``s4a1_...`` before ``s4a2_...``).
2. Set ``ID`` to the lesson's id in the catalogue (LESSONS.md; ``CATALOGUE`` in
   tests/test_lessons.py refuses any other), then ``section``, ``title`` and ``summary``.
3. Keep what you need of the stages in :func:`build`: a new capability is a new stage in
   app/sim/stages/, never a new loop. Machinery (a law, an estimator, drawing) goes to app/;
   no cv2 and no viser here. Past ~400 lines the lesson becomes a package: ``__init__.py``
   (LESSON), ``content.py``, ``checks.py``, ``view.py``.
4. Give every guided step its ``setup`` (the values its text assumes; ``{}``: the defaults)
   and its ``tries`` (the values its "try this" sets): tests/test_walk_steps*.py walk every
   lesson's steps in order through the runner, set-up then tries, and each must tick.
5. Give each check a test that breaks what it relies on and asserts that it FAILS, in
   tests/test_check_failures_<section>.py: ``check_fails(LESSON, "check-name", "sub-claim")``
   (tests/test_checks_can_fail.py holds every check to one).
6. ``vservo run ID --out run.npz``, ``vservo check ID``, ``vservo serve --lesson ID``.
"""

from __future__ import annotations

import math

import numpy as np

from app.control.ibvs import IbvsSettings, JacobianAt, ResolvedRateIbvs
from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.course.lesson import Check, CheckResult, Claim, Equation, Lesson, Param, Step
from app.course.views.servo import ServoView
from app.robot.devices import IdealDevice, panda_home_T_world_ee
from app.sim.pipeline import LoopSettings, NoEstimate, Pipeline
from app.sim.stages.act import ResolvedRate
from app.sim.stages.extract import ProjectionWithNoise
from app.sim.stages.laws import ImageLaw
from app.sim.stages.sense import EyeInHandPoints
from app.sim.trace import servo_columns
from app.world.scene import EyeInHandScene, square_target

ID = "template-ibvs"  # yours: the catalogue's id, e.g. "7-dynamics"
PERIOD = 0.04  # T [s]: the 40 ms of CCIR video (tutorial VII)
GOAL = geo.parse_pose("0,0,0.75,0,0,0")  # target in the camera where f_d is taught [m, deg]
SIDE_M = 0.2  # the square target's side [m]
SEED = 0  # of the pixel noise: a run is a pure function of (lesson, parameters, seed)


# The inputs: sliders, dropdowns and `--set` keys. Live ones act on the running loop at its next
# tick; live=False ones define the start (a change restarts the run).
PARAMS = (
    Param.float("gain", 0.5, low=0.0, high=10.0, step=0.05, unit="1/s",
                help="K in u = K J+ e (55)"),
    Param.float("noise_px", 0.0, low=0.0, high=5.0, step=0.1, unit="px",
                help="std of the Gaussian noise on each measured pixel coordinate"),
    Param.int("delay_frames", 0, low=0, high=10, unit="samples",
              help="samples of latency between the image and the command that acts on it"),
    # A choice is a Choice enum (app/core/choice.py): the member's value is compared and typed
    # in --set, its label is shown (see EstimatedCamera in app/course/runs/ibvs.py).
    Param.choice("jacobian", JacobianAt.CURRENT, help="where J of (55) is evaluated"),
    Param.pose("start", "0.15,-0.1,1.0,10,-10,50", live=False,
               help="the target in the camera at the start: x,y,z [m], rx,ry,rz [deg]"),
)  # fmt: skip

EQUATIONS = (
    Equation("47", r"\dot f = -J(f, z)\,u", "J of (47) is for a point moving before a still "
             "camera; a camera moving with u sees still points move with -u"),
    Equation("50", r"J^{+} = (J^{T} J)^{-1} J^{T}", "four points: k = 8 > m = 6"),
    Equation("55", r"u = K\,J^{+}(r)\,e(f), \qquad e(f) = f_d - f", "the proportional law"),
    Equation("VII", r"e_{k+1} = (1 - K T)\, e_k \;\Rightarrow\; \|e_k\| = (1 - K T)^k\, "
             r"\|e_0\|", "sampled at T = 40 ms, to first order in K T"),
)  # fmt: skip


def build(params) -> Pipeline:
    """The world, the five stages of one tick (app/sim/pipeline.py), the record, the view."""
    camera = Camera(Intrinsics())
    points = square_target(SIDE_M)
    taught = camera.project(geo.transform_points(GOAL, points))  # teach by showing: f_d
    device = IdealDevice(panda_home_T_world_ee())  # applies the screw exactly
    T_world_target = device.T_world_cam() @ geo.parse_pose(params["start"])
    world = EyeInHandScene(device, camera, T_world_target, points, GOAL)
    controller = ResolvedRateIbvs(taught.px, taught.depth, camera.intrinsics)
    loop = Pipeline(
        world,
        sense=EyeInHandPoints(),  # 1. the true projections of the target's points
        extract=ProjectionWithNoise(),  # 2. + noise_px of seeded Gaussian noise
        estimate=NoEstimate(),  # 3. IBVS believes nothing beyond the features
        law=ImageLaw(controller, len(points)),  # 4. u = K J+ e (55), in the camera frame
        act=ResolvedRate(device.T_ee_cam),  # 5. after the latency line, u held in the camera
        settings=LoopSettings(period=PERIOD),
        columns=servo_columns(len(points), device.q.size),
        seed=SEED,
        meta={"goal_T_cam_target": GOAL.tolist()},  # the goal of the final pose error metrics
        draw=ServoView(),
    )
    configure(loop, params)
    return loop


def configure(loop: Pipeline, params) -> None:
    """Apply the live parameters (the runner calls this between two ticks)."""
    loop.law.controller.settings = IbvsSettings(gain=params["gain"], jacobian=params["jacobian"])
    loop.settings.take(params)  # noise_px and delay_frames are the loop's own knobs
    loop.recorder.meta["params"] = dict(params)


def _delay_overshoots(loop, p) -> bool:
    """Step 2's condition, on the running loop's record (the runner evaluates it)."""
    e = loop.recorder.latest("error_norm")
    return p["delay_frames"] >= 2 and bool(np.any(np.diff(e) > 0.5))


STEPS = (
    Step(
        "One sample, one factor",
        "The law (55) asks for e_dot = -K e. Sampled every T = 40 ms, each sample multiplies "
        "the error by 1 - K T, so ||e_k|| = (1 - K T)^k ||e_0||: a straight line on the "
        "log-scale error plot.",
        "Press Play and let the run converge; then double the gain and play again.",
        lambda loop, p: loop.converged,
        setup={},
        tries={},
    ),
    Step(
        "Delay bends the line",
        "With d samples of latency the command acts on an old image: e_{k+1} = e_k - K T "
        "e_{k-d}. The error no longer falls by one factor; it overshoots.",
        "Set delay_frames = 3 and gain = 6 (K T = 0.24) and play: the error rises on the way.",
        _delay_overshoots,
        setup={},
        tries={"delay_frames": 3, "gain": 6.0},
    ),
)


def check_decay() -> CheckResult:
    """Eq VII on the ideal device, no noise, no delay, at two gains. Each sub-claim names its
    figure and bound (a failure says which broke); tests/test_template_lesson.py breaks the
    law and sees it fail, as tests/test_check_failures_*.py does for every lesson's check."""
    claims, parts = [], []
    for gain in (0.5, 2.0):
        trace = LESSON.run(gain=gain, noise_px=0.0, delay_frames=0, jacobian=JacobianAt.CURRENT)
        e, KT = trace.error_norm, gain * PERIOD
        ratio = e[1:] / e[:-1]  # what one sample did to ||e||
        worst = float(np.max(np.abs(ratio - (1.0 - KT)))) if ratio.size else math.inf
        predicted = math.ceil(math.log(trace.meta["tolerance_px"] / e[0]) / math.log(1.0 - KT))
        samples = trace.metrics()["samples_to_converge"]
        claims += [
            Claim.below(f"K{gain:g}-ratio", worst, KT**2),  # exact to first order in K T
            Claim.within(f"K{gain:g}-samples", -1 if samples is None else samples, predicted, 2),
        ]
        parts.append(f"K = {gain:g}: ||e_k+1|| / ||e_k|| = {1 - KT:g} to {worst:.1e}, "
                     f"converged in {samples} samples ((1 - K T)^k: {predicted})")  # fmt: skip
    return CheckResult.of("; ".join(parts), *claims)


CHECKS = (
    Check(
        "error-decays-as-1-minus-KT",
        "on the ideal device the error shrinks by 1 - K T each sample: (1 - K T)^k",
        check_decay,
    ),
)

LESSON = Lesson(
    id=ID,
    section="V-D",
    title="Template: IBVS on the pipeline",
    summary="Four dots, u = K J+ e, and the error that falls by 1 - K T each sample.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
)
