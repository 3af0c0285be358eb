"""Lesson 5d-resolved-rate: classic 4-point IBVS, eye-in-hand (tutorial V-D, eqs 54-55, VII).

The run (its parameters, the loop, the live configure) is :mod:`app.course.runs.ibvs`'s, which
lessons 4b and 5f build too.
"""

from __future__ import annotations

import numpy as np

from app.control.gain_schedule import VISP_TUTORIAL_GAIN, VISP_TUTORIAL_MU, GainSchedule
from app.control.ibvs import DepthIn, JacobianAt
from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.course.lesson import Check, CheckResult, Claim, Equation, Lesson, Step
from app.course.runs.ibvs import PARAMS, EstimatedCamera, build, configure
from app.course.runs.tracked_image import Features
from app.robot.devices import Robot
from app.sim.visp_reference import visp_ibvs_4pts
from app.world.scene import square_target

ID = "5d-resolved-rate"

EQUATIONS = (
    Equation(
        "16",
        r"\pi(x,y,z) = \begin{bmatrix} u \\ v \end{bmatrix} = "
        r"\frac{\lambda}{z}\begin{bmatrix} x \\ y \end{bmatrix}",
        "perspective projection",
    ),
    Equation(
        "47",
        r"\begin{bmatrix}\dot u\\ \dot v\end{bmatrix} = \begin{bmatrix}"
        r"\frac{\lambda}{z} & 0 & -\frac{u}{z} & -\frac{uv}{\lambda} & "
        r"\frac{\lambda^2+u^2}{\lambda} & -v \\ 0 & \frac{\lambda}{z} & -\frac{v}{z} & "
        r"\frac{-\lambda^2-v^2}{\lambda} & \frac{uv}{\lambda} & u \end{bmatrix}"
        r"\begin{bmatrix} T \\ \Omega \end{bmatrix}",
        "image Jacobian of a point moving relative to the camera; an eye-in-hand camera "
        "moving with v sees the points move with -v",
    ),
    Equation("50", r"J^{+} = (J^{T} J)^{-1} J^{T}", "pseudo-inverse for k > m (8 > 6 here)"),
    Equation("54", r"u = J^{-1}(r)\,\dot f", "resolved rate"),
    Equation("55", r"u = K\,J^{+}(r)\,e(f), \qquad e(f) = f_d - f", "the proportional law"),
    Equation(
        "ViSP",
        r"K = \lambda(x) = (\lambda_0 - \lambda_\infty)\, "
        r"e^{-\frac{\lambda'_0}{\lambda_0 - \lambda_\infty} x} + \lambda_\infty, \qquad "
        r"x = \| J^{+} e \|_\infty",
        "vpAdaptiveGain, evaluated on the velocity-space error J+ e (gain_schedule = adaptive)",
    ),
    Equation(
        "ViSP",
        r"u = \lambda\, J^{+} e - \lambda\, J^{+}_{0} e_0\, e^{-\mu t}",
        "vpServo's continuous start: J+_0 e_0 is J+ e at the first sample, t = k T "
        "(continuous_start_mu = mu)",
    ),
)


# --- guided steps ------------------------------------------------------------------------


STRAIGHT = 0.99  # image paths this straight (chord / length of the worst) count as straight
ADAPTIVE_SAMPLES = 200  # the adaptive gain converges within this (the constant 0.5: 327)
AT_GOAL_MM = 1.0  # step 5: the run ends this close to the goal pose [mm]


def _metrics(loop) -> dict:
    """The run's metrics so far (its trace's)."""
    return loop.trace().metrics()


def _error_rose(loop) -> bool:
    e = loop.recorder.latest("error_norm")
    return e.size > 3 and bool(np.any(np.diff(e[1:]) > 0.5))


STEPS = (
    Step(
        "Teach by showing",
        "The camera rides on the Panda's hand. Before this run the camera was placed at the "
        "**goal** and the image of the four dots was recorded: those are the *desired "
        "features* f_d (hollow rings). The task is only this: make the current image (filled "
        "dots) equal the recorded one. No pose of the target is ever computed.",
        "Press play and watch the dots slide onto the rings.",
        lambda loop, p: loop.converged,
        setup={},
        tries={},
    ),
    Step(
        "The image Jacobian needs depth",
        "How fast a dot moves when the camera moves is eq (47): the translation columns are "
        "divided by the depth z of the point. So the law needs z, which one image does not "
        "give. Here you can use the true depths, the depths at the goal, or one fixed guess.",
        "Set depth = fixed and depth_value = 2 m: the run still converges (here in as many "
        "samples), but the dots no longer travel straight lines: with z too large the "
        "translation columns are too small, and the law turns the camera more than it should.",
        lambda loop, p: (
            p["depth"] == DepthIn.FIXED
            and loop.converged
            and _metrics(loop)["image_straightness"] < STRAIGHT
        ),
        setup={},
        tries={"depth": "fixed", "depth_value": 2.0},
    ),
    Step(
        "The law (55) and the pseudo-inverse",
        "Four points give k = 8 feature coordinates for m = 6 camera velocities, so J is 8x6 "
        "and has no inverse. The least-squares pseudo-inverse (50) takes its place in "
        "u = K J+ e. Camera velocity is gain times a unit-free image error.",
        "Double the gain to 1.0 and compare the convergence time with the plot.",
        lambda loop, p: p["gain"] >= 1.0 and loop.converged,
        setup={},
        tries={"gain": 1.0},
    ),
    Step(
        "Straight lines in the image",
        "With J evaluated at the current features and true depths, the law makes "
        "e_dot = -K e: every dot travels a straight line to its ring, while the camera's 3D "
        "path is curved.",
        "Switch robot to ideal and play: the trails are as straight as with the Panda, whose "
        "resolved rate realises the commanded screw that closely.",
        lambda loop, p: (
            p["robot"] == Robot.IDEAL
            and loop.converged
            and _metrics(loop).get("image_straightness", 0.0) > STRAIGHT
        ),
        setup={},
        tries={"robot": "ideal"},
    ),
    Step(
        "Calibration errors do not matter at the goal",
        "The error is measured in the image, against an image taken with the same camera. A "
        "wrong focal length or principal point changes the path, not the end: when e = 0 the "
        "camera is at the goal.",
        "Set focal_error = 0.2 (20 %) and a hand-eye error of 10 mm and 5 deg: the path "
        "bends, and the run still ends at the goal, as close as the 0.5 px tolerance allows "
        "(`vservo run` prints the final pose error: under a millimetre with or without the "
        "errors). Or set estimated_camera = calibrated (2e): "
        "the controller then believes the camera that lesson 2e's calibrations recovered.",
        lambda loop, p: (
            (
                abs(p["focal_error"]) >= 0.15
                or p["estimated_camera"] != EstimatedCamera.ERROR_SLIDERS
            )
            and loop.converged
            and _metrics(loop)["final_position_error_mm"] < AT_GOAL_MM
            and (
                p["estimated_camera"] != EstimatedCamera.ERROR_SLIDERS
                or _metrics(loop)["image_straightness"] < STRAIGHT
            )
        ),
        setup={},
        tries={"focal_error": 0.2, "hand_eye_error_mm": 10.0, "hand_eye_error_deg": 5.0},
    ),
    Step(
        "Three Jacobians",
        "J can be evaluated at the current features (changes every sample), at the goal "
        "(constant, computed once), or as the mean of the two. All converge here; they take "
        "different paths.",
        "Try jacobian = desired, then mean, and compare the trails.",
        lambda loop, p: p["jacobian"] != JacobianAt.CURRENT and loop.converged,
        setup={},
        tries={"jacobian": "mean"},
    ),
    Step(
        "A half turn about the optical axis",
        "Rotate the start by 180 degrees about the optical axis. Each dot's straight path to "
        "its ring passes through the image centre: with the current Jacobian the camera does "
        "not turn, it **retreats** along its axis, and the target shrinks toward a point.",
        "Set robot = ideal, start = 0,0,0.75,0,0,180 and play; then set start = "
        "0,0,0.75,0,0,170 and try jacobian = mean: it turns in place. (At exactly 180 deg the "
        "mean of the two Jacobians is singular, and the run says so at once.)",
        lambda loop, p: (
            p["jacobian"] == JacobianAt.CURRENT
            and loop.recorder.latest("depth").size > 0
            and float(loop.recorder.latest("depth").max()) > 2.0 * geo.parse_pose(p["start"])[2, 3]
        ),
        setup={},
        tries={"robot": "ideal", "start": "0,0,0.75,0,0,180"},
    ),
    Step(
        "Features from the image",
        "So far the law was fed the true projections. A real loop first has to *find* the "
        "dots in each camera image (Section VI). With features = tracked in the image, each "
        "sample renders what the camera sees, and each dot is searched in a window (blue) "
        "centred on its last position: threshold, then the first moments of the dark region "
        "(VI-D's first method). The tracked centroids are within about 0.09 px of the true "
        "projections, and the run ends where the true-projection run ends.",
        "Set features = tracked in the image and play; then lower contrast to 0.5 and add "
        "sensor_noise = 5 while it runs: the dots stay found.",
        lambda loop, p: p["features"] == Features.TRACKED and loop.converged,
        setup={},
        tries={"features": "tracked"},
    ),
    Step(
        "When the tracker loses a dot",
        "A window only sees its own few pixels: if something covers the dot, or the dot moves "
        "further in one sample than the window allows, the tracker has nothing to measure, and "
        "the run stops with the tracker's reason, naming the dot.",
        "Set occluder_width_px = 30 and occluder_x_px = 380 and play: the top dot runs "
        "under the bar, and the run stops. (Put the bar on a dot before playing, and the "
        "tracker cannot even start.)",
        lambda loop, p: loop.stopped and "tracker lost" in (loop.stop_reason or ""),
        setup={"features": "tracked"},
        tries={"occluder_width_px": 30.0, "occluder_x_px": 380.0},
    ),
    Step(
        "An observer through the occlusion",
        "VI-D: an observer notes that a feature disappeared and keeps predicting it from its "
        "observed motion. Each dot gets an alpha-beta filter; while the dot is under the bar "
        "its predicted position stands in for the measurement and its window moves on with "
        "it, until the dot comes out and is measured again.",
        "Set coast_samples = 20 and play again: the top dot is predicted (its window keeps "
        "moving) for a few samples under the bar, and the run converges in as many samples as "
        "without the bar. With occluder_width_px = 40 the occlusion lasts longer than a "
        "constant-velocity guess holds, and the observer gives up.",
        lambda loop, p: (
            p["coast_samples"] > 0 and loop.converged and getattr(loop.extract, "coasted", 0) > 0
        ),
        setup={"features": "tracked", "occluder_width_px": 30.0, "occluder_x_px": 380.0},
        tries={"coast_samples": 20},
    ),
    Step(
        "Delay and gain",
        "The loop is a discrete-time system (Section VII): with d samples of delay the error "
        "obeys e[k+1] = e[k] - K T e[k-d]. Delay first makes the error overshoot and "
        "oscillate, and past a bound on K T (0.445 for d = 3, 0.285 for d = 5) it grows.",
        "Set delay_frames = 3 and raise the gain to 6: the error overshoots. With "
        "delay_frames = 5 and gain 9 the loop is unstable.",
        lambda loop, p: p["delay_frames"] >= 2 and _error_rose(loop),
        setup={},
        tries={"delay_frames": 3, "gain": 6.0},
    ),
    Step(
        "An adaptive gain, as ViSP's",
        "With a constant K the command is large when the error is large and tiny near the "
        "goal, so the last pixels take most of the run. ViSP's vpAdaptiveGain makes K a "
        "function of the error: lambda(x) = (l0 - linf) exp(-(l0' / (l0 - linf)) x) + linf, "
        "from linf far away up to l0 near the goal. Which error: vpServo evaluates it on "
        "x = ||J+ e||_inf, the camera displacement the law asks for, not on the image error. "
        "ViSP's tutorial uses (l0, linf, l0') = (4, 0.4, 30): from the default start the "
        "run then converges in 106 samples instead of 327 (the checks reproduce ViSP's own "
        "figures: 91 instead of 191). The first command still jumps from rest; ViSP's "
        "*continuous start* subtracts lambda J+_0 e_0 exp(-mu t), so the command starts at "
        "zero and tends to the plain law.",
        "Set gain_schedule = adaptive and play: the velocities stay large for longer, as the "
        "gain climbs toward 4 near the goal, and the run converges in about a third of the "
        "samples. Then set continuous_start_mu = 4 and "
        "play again: the velocities start from zero, for a few samples more (113).",
        lambda loop, p: (
            p["gain_schedule"] == GainSchedule.ADAPTIVE
            and loop.converged
            and loop.k < ADAPTIVE_SAMPLES
        ),
        setup={},
        tries={"gain_schedule": "adaptive"},
    ),
)


# --- checks ------------------------------------------------------------------------------

VISP_START_TRANSLATION = (0.15, -0.1, 1.0)  # [m]
VISP_START_THETA_U_DEG = (10.0, -10.0, 50.0)  # theta-u [deg], as vpHomogeneousMatrix takes it
VISP_ITERATIONS = 191  # documented in ViSP's tutorial-boost-vs ("Convergence in 191 iterations")
VISP_ADAPTIVE_ITERATIONS = 91  # tutorial-boost-vs: "Convergence in 91 iterations with an
# adaptive gain" (tutorial-ibvs-4pts-plotter-gain-adaptive.cpp, vpAdaptiveGain(4, 0.4, 30))
VISP_CONTINUOUS_ITERATIONS = 98  # tutorial-boost-vs: "Convergence in 98 iterations with an
# adaptive gain and continuous sequencing" (...-continuous-gain-adaptive.cpp, mu = 4, t = iter T)
SMOOTH_START = 0.2  # continuous start: its largest velocity step below this fraction of the
# adaptive law's jump from rest


def visp_start() -> str:
    """ViSP's start ``cMo`` as this lesson's pose string (theta-u converted to Rx Ry Rz)."""
    R = geo.angle_axis_to_rotation(np.radians(VISP_START_THETA_U_DEG))
    T = geo.make_pose(R, VISP_START_TRANSLATION)
    return ",".join(repr(float(v)) for v in geo.pose_to_xyz_deg(T))


def _visp_params(**over):
    base = dict(
        start=visp_start(),
        goal="0,0,0.75,0,0,0",
        side=0.2,
        gain=0.5,
        period=0.04,
        jacobian=JacobianAt.CURRENT,
        depth=DepthIn.TRUE,
    )
    base.update(over)
    return base


def _visp_adaptive(mu: float = 0.0) -> dict:
    """ViSP's tutorial's adaptive gain (4, 0.4, 30), with continuous start ``mu`` [1/s]."""
    l0, linf, slope = VISP_TUTORIAL_GAIN
    return dict(
        gain_schedule=GainSchedule.ADAPTIVE,
        gain_at_zero=l0,
        gain_at_infinity=linf,
        gain_slope_at_zero=slope,
        continuous_start_mu=mu,
    )


def normalised_sq_error(trace) -> np.ndarray:
    """``||s - s*||^2`` in normalised coordinates (ViSP's ``task.getError().sumSquare()``)."""
    intr = trace.meta["intrinsics_true"]
    f = np.asarray(intr["focal_m"]) / np.asarray(intr["pixel_size_m"])
    e = (trace.features_px - trace.features_desired_px).reshape(len(trace), -1, 2) / f
    return np.sum(e * e, axis=(1, 2))


def check_straight_paths() -> CheckResult:
    lesson = LESSON
    trace = lesson.run(robot=Robot.IDEAL)
    m = trace.metrics()
    return CheckResult.of(
        f"converged={m['converged']} in {m['samples_to_converge']} samples, "
        f"image straightness {m['image_straightness']:.4f} (> 0.99), camera 3D "
        f"straightness {m['path_3d_straightness']:.4f} (curved, < 0.99)",
        Claim.holds("converged", m["converged"]),
        Claim.above("image-straightness", m["image_straightness"], 0.99),
        Claim.below("camera-path-straightness", m["path_3d_straightness"], 0.99),
    )


def check_focal_error() -> CheckResult:
    trace = LESSON.run(robot=Robot.IDEAL, focal_error=0.2, tolerance_px=1e-4)
    m = trace.metrics()
    return CheckResult.of(
        f"20% focal error: converged={m['converged']}, final image error "
        f"{m['final_image_error_px']:.2e} px, pose error "
        f"{m['final_position_error_mm']:.2e} mm / "
        f"{m['final_rotation_error_deg']:.2e} deg",
        Claim.holds("converged", m["converged"]),
        Claim.below("position-error-mm", m["final_position_error_mm"], 1e-3),
        Claim.below("rotation-error-deg", m["final_rotation_error_deg"], 1e-4),
    )


def check_retreat() -> CheckResult:
    goal = "0,0,0.75,0,0,0"
    half = LESSON.run(robot=Robot.IDEAL, start="0,0,0.75,0,0,180", goal=goal)
    near = half.depth.max(axis=1) < 5.0  # before the features collapse onto the centre
    R0 = half.T_cam_target[0, :3, :3]
    rot = max(geo.rotation_angle(R0.T @ T[:3, :3]) for T in half.T_cam_target[near])
    rot = float(np.degrees(rot))
    backs_off = bool(np.all(half.velocity_cam[near, 2] < 0))
    depth_180 = half.metrics()["max_depth_m"]
    cur = LESSON.run(robot=Robot.IDEAL, start="0,0,0.75,0,0,170", goal=goal).metrics()
    mean = LESSON.run(
        robot=Robot.IDEAL, start="0,0,0.75,0,0,170", goal=goal, jacobian=JacobianAt.MEAN
    )
    mm = mean.metrics()
    return CheckResult.of(
        f"180 deg, current J: pure retreat (turned {rot:.1e} deg, Tz < 0: "
        f"{backs_off}) to depth {depth_180:.1f} m, then: {half.stop_reason}; "
        f"170 deg: current J backs off to {cur['max_depth_m']:.2f} m, mean J "
        f"turns in place (max depth {mm['max_depth_m']:.4f} m, "
        f"converged={mm['converged']})",
        Claim.above("180-retreat-depth-m", depth_180, 3 * 0.75),
        Claim.below("180-turned-deg", rot, 1e-6),
        Claim.holds("180-backs-off", backs_off),
        Claim.holds("170-current-converges", cur["converged"]),
        Claim.above("170-current-max-depth-m", cur["max_depth_m"], 3 * 0.75),
        Claim.holds("170-mean-converges", mm["converged"]),
        Claim.below("170-mean-max-depth-m", mm["max_depth_m"], 0.7508),
    )


def check_visp() -> CheckResult:
    trace = LESSON.run(robot=Robot.IDEAL, **_visp_params(), tolerance_px=1e-3, max_steps=400)
    sq = normalised_sq_error(trace)
    below = np.flatnonzero(sq < 1e-4)
    it = int(below[0]) if below.size else None
    return CheckResult.of(
        f"first sample with ||s - s*||^2 < 1e-4: {it} "
        f"(ViSP's tutorial-ibvs-4pts: {VISP_ITERATIONS})",
        Claim.equal("iterations", it, VISP_ITERATIONS),
    )


def check_reference() -> CheckResult:
    n = 250
    trace = LESSON.run(robot=Robot.IDEAL, **_visp_params(), tolerance_px=1e-6, max_steps=n)
    ref = visp_ibvs_4pts(
        geo.parse_pose(visp_start()),
        geo.parse_pose("0,0,0.75,0,0,0"),
        square_target(0.2),
        lam=0.5,
        dt=0.04,
        steps=n,
    )
    m = min(len(trace), n)  # a run that stops early is compared over its samples
    dpose = float(np.abs(trace.T_cam_target[:m] - ref["cMo"][:m]).max())
    dvel = float(np.abs(trace.velocity_cam[:m] - ref["v"][:m]).max())
    return CheckResult.of(
        f"{len(trace)} samples vs an independent ViSP-style loop: max pose "
        f"difference {dpose:.1e}, max velocity difference {dvel:.1e}",
        Claim.equal("samples", len(trace), n),
        Claim.below("pose-diff", dpose, 1e-9),
        Claim.below("velocity-diff", dvel, 1e-9),
    )


def first_below(trace, threshold: float = 1e-4) -> int | None:
    """ViSP's tutorial's iteration count: the first sample with ``||s - s*||^2 <
    threshold`` (normalised coordinates; its loop breaks after that sample's command)."""
    below = np.flatnonzero(normalised_sq_error(trace) < threshold)
    return int(below[0]) if below.size else None


def _visp_run(**over):
    return LESSON.run(robot=Robot.IDEAL, **_visp_params(**over), tolerance_px=1e-3, max_steps=400)


def check_visp_adaptive() -> CheckResult:
    it = first_below(_visp_run(**_visp_adaptive()))
    return CheckResult.of(
        f"adaptive gain (4, 0.4, 30) on ||J+ e||_inf: first sample with ||s - s*||^2 < 1e-4: "
        f"{it} (ViSP's tutorial-boost-vs: {VISP_ADAPTIVE_ITERATIONS}; the constant 0.5: "
        f"{VISP_ITERATIONS})",
        Claim.equal("iterations", it, VISP_ADAPTIVE_ITERATIONS),
    )


def check_visp_continuous() -> CheckResult:
    smooth = _visp_run(**_visp_adaptive(VISP_TUTORIAL_MU))
    jumpy = _visp_run(**_visp_adaptive())
    it = first_below(smooth)
    first = float(np.abs(smooth.velocity_cam[0]).max())
    steps = np.diff(np.vstack([np.zeros(6), smooth.velocity_cam]), axis=0)
    largest = float(np.abs(steps).max())
    jump = float(np.abs(jumpy.velocity_cam[0]).max())
    return CheckResult.of(
        f"adaptive gain and continuous start mu = 4 (t = k T): first sample with "
        f"||s - s*||^2 < 1e-4: {it} (ViSP's tutorial-boost-vs: "
        f"{VISP_CONTINUOUS_ITERATIONS}); first command {first:.1e}, largest change of a "
        f"velocity between samples {largest:.3f} vs the jump from rest without it {jump:.3f}",
        Claim.equal("iterations", it, VISP_CONTINUOUS_ITERATIONS),
        Claim.below("first-command", first, 1e-15),
        Claim.below("largest-velocity-step", largest, SMOOTH_START * jump),
    )


def check_reference_adaptive() -> CheckResult:
    n = 150
    claims, parts = [], []
    for name, mu in (("adaptive", None), ("continuous", VISP_TUTORIAL_MU)):
        trace = LESSON.run(
            robot=Robot.IDEAL,
            **_visp_params(**_visp_adaptive(mu or 0.0)),
            tolerance_px=1e-6,
            max_steps=n,
        )
        ref = visp_ibvs_4pts(
            geo.parse_pose(visp_start()),
            geo.parse_pose("0,0,0.75,0,0,0"),
            square_target(0.2),
            dt=0.04,
            steps=n,
            adaptive=VISP_TUTORIAL_GAIN,
            mu=mu,
        )
        m = min(len(trace), n)
        dpose = float(np.abs(trace.T_cam_target[:m] - ref["cMo"][:m]).max())
        dvel = float(np.abs(trace.velocity_cam[:m] - ref["v"][:m]).max())
        parts.append(
            f"{name}: {len(trace)} samples, max pose difference {dpose:.1e}, max velocity "
            f"difference {dvel:.1e}"
        )
        claims += [
            Claim.equal(f"{name}-samples", len(trace), n),
            Claim.below(f"{name}-pose-diff", dpose, 1e-9),
            Claim.below(f"{name}-velocity-diff", dvel, 1e-9),
        ]
    return CheckResult.of(
        "adaptive gain vs the independent ViSP-style loop: " + "; ".join(parts), *claims
    )


TRACKER_ACCURACY_PX = 0.2  # tracked centroids this close to the true projections [px]
TRACKED_END_PX = 0.1  # the tracked run ends this close to the true run's final error [px] ...


def true_pixels(trace) -> np.ndarray:
    """The true projections (N, k, 2) [px] of the target's points at every sample."""
    camera = Camera(Intrinsics())
    points = square_target(trace.meta["params"]["side"])
    pixels = [camera.project(geo.transform_points(T, points)).px for T in trace.T_cam_target]
    return np.array(pixels).reshape(len(trace), len(points), 2)


def check_tracked_features() -> CheckResult:
    claims, parts = [], []
    for robot in (Robot.IDEAL, Robot.PANDA):
        ideal = LESSON.run(robot=robot)
        tracked = LESSON.run(robot=robot, features=Features.TRACKED)
        truth = true_pixels(tracked)
        measured = tracked.features_px.reshape(truth.shape)
        if not len(tracked):  # it stopped before its first sample
            parts.append(f"{robot}: the tracked run stopped at once: {tracked.stop_reason}")
            claims.append(Claim.holds(f"{robot}-converges", False))
            continue
        accuracy = float(np.linalg.norm(measured - truth, axis=2).max())
        desired = tracked.features_desired_px[-1].reshape(-1, 2)
        end_tracked = float(np.linalg.norm(truth[-1] - desired))
        end_true = float(np.linalg.norm(true_pixels(ideal)[-1] - desired))
        parts.append(
            f"{robot}: tracked run {tracked.stop_reason} in {len(tracked)} samples (true "
            f"projections: {len(ideal)}), tracker within {accuracy:.3f} px of the truth, final "
            f"true error {end_tracked:.4f} px vs {end_true:.4f} px"
        )
        claims += [
            Claim.holds(f"{robot}-converges", tracked.stop_reason == "converged"),
            Claim.below(f"{robot}-tracker-accuracy-px", accuracy, TRACKER_ACCURACY_PX),
            Claim.below(
                f"{robot}-final-error-gap-px",
                abs(end_tracked - end_true),
                TRACKED_END_PX + accuracy,
            ),  # fmt: skip
        ]
    return CheckResult.of("; ".join(parts), *claims)


def check_panda() -> CheckResult:
    trace = LESSON.run(robot=Robot.PANDA, **_visp_params(), tolerance_px=0.01)
    m = trace.metrics()
    return CheckResult.of(
        f"Panda: converged={m['converged']} in {m['samples_to_converge']} "
        f"samples, pose error {m['final_position_error_mm']:.3f} mm / "
        f"{m['final_rotation_error_deg']:.4f} deg, joint limits hit: "
        f"{m['joint_limits_hit']}",
        Claim.holds("converged", m["converged"]),
        Claim.below("position-error-mm", m["final_position_error_mm"], 0.05),
        Claim.holds("no-joint-limit-hit", not m["joint_limits_hit"]),
    )


CHECKS = (
    Check(
        "straight-image-paths",
        "converges with image-point paths close to straight lines (and a curved 3D path)",
        check_straight_paths,
    ),
    Check(
        "focal-error-20pct",
        "zero final image and pose error despite a 20% focal-length error",
        check_focal_error,
    ),
    Check(
        "retreat-180deg",
        "a 180 degree rotation about the optical axis makes the current-J "
        "law retreat along the axis; the mean J turns instead",
        check_retreat,
    ),
    Check(
        "visp-191-iterations",
        "the ideal device reproduces ViSP's tutorial-ibvs-4pts: 191 "
        "iterations to ||s - s*||^2 < 1e-4",
        check_visp,
    ),
    Check(
        "reference-step-by-step",
        "matches an independent ViSP-style implementation step by step",
        check_reference,
    ),
    Check(
        "visp-adaptive-91",
        "with ViSP's adaptive gain (4, 0.4, 30) on ||J+ e||_inf the ideal device reproduces "
        "tutorial-boost-vs: 91 iterations to ||s - s*||^2 < 1e-4",
        check_visp_adaptive,
    ),
    Check(
        "visp-continuous-start-98",
        "with the continuous start mu = 4 in addition: 98 iterations, as tutorial-boost-vs "
        "says, the first command zero and no jump from rest",
        check_visp_continuous,
    ),
    Check(
        "reference-adaptive-step-by-step",
        "the adaptive gain and the continuous start match the independent ViSP-style "
        "implementation step by step",
        check_reference_adaptive,
    ),
    Check("panda-converges", "the same run on the Panda converges to the goal", check_panda),
    Check(
        "tracked-features-converge",
        "with the dots tracked in the rendered image (threshold and moments, VI-D) the run "
        "converges on the ideal device and the Panda and ends within 0.1 px plus the tracker's "
        "accuracy of the true-projection run",
        check_tracked_features,
    ),
)

LESSON = Lesson(
    id=ID,
    section="V-D",
    title="Resolved-rate IBVS with four points",
    summary="The classic image-based servo: four dots, their image Jacobian, and u = K J+ e "
    "with an eye-in-hand camera on a Panda.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
)
