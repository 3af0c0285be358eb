"""Lesson 4b-pose-based: position-based servoing on the estimated target pose (tutorial IV-B,
eqs 32-34; the single-camera pose estimate of IV-C).

Each sample the target's four dots give its pose ``c_x_t`` (``cv2.solvePnP`` on the noisy
pixels, with the camera the controller believes); the error ``e_x_e*`` (32) against the
stationing pose ``t_x_e*`` is turned into a screw by the angle-axis laws (33)-(34). Three
setups: a camera on the hand (EOL), a standing camera that does not look at the hand (EOL),
and the same standing camera watching a marker on the hand (ECL). The run is
:mod:`app.course.runs.pbvs`'s (lesson 5f builds it too), drawn by
:class:`app.course.views.pose.PoseView`;
the checks compare it with lesson 5d's IBVS run (:mod:`app.course.runs.ibvs`).
"""

from __future__ import annotations

import numpy as np

from app.core import geometry as geo
from app.course.lesson import Check, CheckResult, Claim, Equation, Lesson, Step, resolve_params
from app.course.runs import ibvs as ibvs_run
from app.course.runs.pbvs import PARAMS, STARTS, build, configure
from app.course.views.pose import PoseView
from app.robot.devices import Robot
from app.sim.pose_loop import PoseScene, Setup, chord_deviation

ID = "4b-pose-based"

EQUATIONS = (
    Equation(
        "32",
        r"E_{rp} = {}^{e}x_{e^*} = {}^{e}x_0 \circ x_t \circ {}^{t}x_{e^*}, \qquad "
        r"\hat x_t = \hat x_c \circ {}^{c}\hat x_t",
        "the pose error: where the stationing pose e* is, seen from the end-effector "
        "(identity at the goal); fixed camera, EOL",
    ),
    Equation(
        "32, hand",
        r"{}^{e}\hat x_{e^*} = {}^{e}\hat x_c \circ {}^{c}\hat x_t \circ {}^{t}x_{e^*}",
        "camera on the hand: the kinematics drop out, the believed mount stays (as in 23)",
    ),
    Equation(
        "32, ECL",
        r"{}^{e}\hat x_{e^*} = ({}^{c}\hat x_e)^{-1} \circ {}^{c}\hat x_t \circ {}^{t}x_{e^*}",
        "the end-effector observed too: the kinematics and the camera's pose drop out",
    ),
    Equation(
        "33",
        r"\Omega = k_1\,\theta\,R_e\,k, \qquad {}^{e}\Omega = k_1\,\theta\,k",
        "theta k: the angle-axis of the rotation of e* in e (in base / in e coordinates)",
    ),
    Equation(
        "34",
        r"T = k_2\,R_e\,t - \Omega \times t_e, \qquad {}^{e}T = k_2\,t",
        "t: e*'s origin in e; the origin of e moves straight at it. The tutorial prints "
        "t_e x Omega; eq (12) needs Omega x t_e subtracted (as in 31)",
    ),
    Equation(
        "IV-C",
        r"\min_{{}^{c}x_t} \sum_{i=1}^{4} \| p_i - \pi(\hat K, {}^{c}x_t({}^{t}P_i)) \|^2",
        "the target pose from 4 coplanar dots (unique): the pose that best reprojects the "
        "measured pixels p_i through the believed camera K-hat is the estimate",
    ),
)


# --- guided steps ----------------------------------------------------------------------------


def _true_mm(loop) -> float:
    return 1e3 * float(np.linalg.norm(loop.true_error()[:3, 3]))


def _estimated(loop) -> tuple[float, float]:
    est = loop.recorder.rows["error_estimated"]
    if not est:
        return float("inf"), float("inf")
    w = np.asarray(est[-1])
    return 1e3 * float(np.linalg.norm(w[:3])), float(np.degrees(np.linalg.norm(w[3:])))


def _ee_deviation_mm(loop) -> float:
    return 1e3 * chord_deviation(PoseView.ee_path(loop))


STILL_MM = 1.0  # step 2: with k2 = 0 the hand's origin stays within this of its start [mm]
AT_BELIEVED_GOAL_MM = 1.0  # step 5: the hand ends this close to the believed goal ê* [mm]
RESIDUAL_MM = 10.0  # step 7: the residual ECL leaves at a 10 % focal error is above this [mm]


def _origin_moved_mm(loop) -> float:
    """How far the end-effector's origin has gone from where the run started [mm]."""
    path = PoseView.ee_path(loop)
    return 1e3 * float(np.linalg.norm(path - path[0], axis=1).max())


STEPS = (
    Step(
        "The target's pose from one image",
        "The camera rides on the Panda's hand and sees four dots of a known square. Four "
        "coplanar points fix the target's pose uniquely (IV-C): at every sample "
        "`solvePnP` turns the measured pixels into **ᶜx̂_t**, the target in the camera frame. "
        "The purple outline **t̂** is that estimate placed in the world; with a perfect "
        "camera it lies on the true target.",
        "Press play and read the estimated target pose in the readout.",
        lambda loop, p: loop.k > 10,
        setup={},
        tries={},
    ),
    Step(
        "The stationing pose and the error (32)",
        "The task is a pose, not an image: the hand should end at **ᵗxₑ\\*** (the green frame "
        "**e\\***), 0.77 m in front of the target. The error (32) is where e\\* is seen from "
        "the hand, ᵉxₑ\\*: a rotation by **θ about the axis k** and a translation t. The laws "
        "(33)-(34) turn about k at k1 θ and move the hand's origin toward e\\* at k2 ‖t‖.",
        "Set k2 = 0: the hand turns in place about k until θ = 0, its origin does not move "
        "and ‖t‖ stays. (With k1 = 0 instead it would slide to e\\* without turning, and the "
        "target would leave the image on the way.)",
        lambda loop, p: (
            p["k2"] == 0.0
            and loop.k > 20
            and _estimated(loop)[1] < 0.1
            and _origin_moved_mm(loop) < STILL_MM
        ),
        setup={},
        tries={"k2": 0.0},
    ),
    Step(
        "A straight line in 3D",
        "With both gains on, e's origin always heads for e\\*'s: its path (orange) is the "
        "thin green line to e\\*, whatever the rotation does. The dots in the image are not "
        "asked to do anything, and their trails **curve**. (Lesson 5d's IBVS, from this same "
        "start, draws straight image trails and a curved 3D path.)",
        "Reset with k1 = k2 = 1 and play to the end: the readout says how far the path "
        "strays from its chord: about 0.2 mm on the Panda (its joint loop integrates joint "
        "rates every 2 ms), micrometres with robot = ideal.",
        lambda loop, p: loop.converged and p["k1"] > 0 and _ee_deviation_mm(loop) < 0.5,
        setup={},
        tries={"k1": 1.0, "k2": 1.0},
    ),
    Step(
        "The image is not controlled",
        "Nothing keeps the dots in view. From a start turned 150° about the optical axis "
        "and tilted 30°, the straight path and the steady turn sweep a dot out of the image "
        "and the pose can no longer be measured: the run stops. IBVS (lesson 5d) keeps all "
        "four dots in view from there (it retreats along the axis instead).",
        "Set start = a feature leaves the image and play.",
        lambda loop, p: "left the image" in (loop.stop_reason or ""),
        setup={},
        tries={"start": "a feature leaves the image"},
    ),
    Step(
        "Calibration errors move the end (EOL)",
        "The error (32) is computed through what the controller believes. With a camera on "
        "the hand, the believed mount ᵉx̂_c sits inside it: a wrong mount moves the purple "
        "estimated target, and the hand stops at the believed e\\* (**ê\\***) instead of e\\*. The "
        "controller's error goes to zero; the true error does not.",
        "Set hand_eye_error_deg = 2 and hand_eye_error_mm = 5, and play to the end.",
        lambda loop, p: (
            p["setup"] != Setup.FIXED_ECL
            and p["hand_eye_error_deg"] >= 1.0
            and loop.converged
            and _true_mm(loop) > 1.0
            and abs(_true_mm(loop) - loop.goal_bias_mm()) < AT_BELIEVED_GOAL_MM
        ),
        setup={},
        tries={"hand_eye_error_deg": 2.0, "hand_eye_error_mm": 5.0},
    ),
    Step(
        "Observe the end-effector (ECL)",
        "A standing camera that also sees a marker on the hand estimates ᶜx̂ₑ from the same "
        "image as ᶜx̂_t. The error becomes (ᶜx̂ₑ)⁻¹ ∘ ᶜx̂_t ∘ ᵗxₑ\\*: the camera's pose in the "
        "world and the robot's kinematics have dropped out. First try fixed EOL with a "
        "camera-pose error (the hand ends centimetres off: the camera is far away), then "
        "ECL with the same error.",
        "Set setup = fixed ECL, hand_eye_error_deg = 2, and play: the true error ends at zero.",
        lambda loop, p: (
            p["setup"] == Setup.FIXED_ECL
            and p["hand_eye_error_deg"] >= 1.0
            and loop.converged
            and _true_mm(loop) < 0.6
        ),
        setup={},
        tries={"setup": "fixed ECL", "hand_eye_error_deg": 2.0},
    ),
    Step(
        "What ECL does not remove",
        "ECL cancels errors in *where the camera is*, not in *how it projects*. A wrong "
        "focal length scales the depths of both estimated poses, and the target (2.0 m away) "
        "and the marker (1.3 m) are scaled by different amounts: a residual stays, here about "
        "a third of fixed EOL's (60 mm against 190 mm at 10 %: the readout's distance of the "
        "goal ê\\* from e\\*). It would vanish only if the marker at e\\* coincided with the "
        "target's dots, as the points of (24) do. (On the Panda, fixed EOL does not even get "
        "to its wrong goal: the way there passes near a singular posture, the arm stalls and "
        "the run stops, saying so.)",
        "With setup = fixed ECL, set focal_error = 0.1 and compare the true error with "
        "fixed EOL at the same focal error.",
        lambda loop, p: (
            p["setup"] == Setup.FIXED_ECL
            and abs(p["focal_error"]) >= 0.05
            and loop.converged
            and _true_mm(loop) > RESIDUAL_MM
        ),
        setup={"setup": Setup.FIXED_ECL},
        tries={"focal_error": 0.1},
    ),
    Step(
        "Noise in the pose estimate",
        "Pixel noise makes the estimated pose jitter from sample to sample, most *across* "
        "the line of sight: a small error in the target's tilt, times the 0.77 m from the "
        "target to e\\*. The hand shakes with it (lesson 4c smooths the estimate with a "
        "Kalman filter), and the tolerance can no longer be met. pnp = ITERATIVE refines the "
        "previous pose; IPPE_SQUARE solves afresh and picks the better of two poses, which "
        "swap near a fronto-parallel view: the hand shakes about three times as much.",
        "Set noise_px = 0.5 and watch the error plots level off; then try pnp = IPPE_SQUARE.",
        lambda loop, p: p["noise_px"] >= 0.2 and loop.k > 100 and not loop.converged,
        setup={},
        tries={"noise_px": 0.5},
    ),
)


# --- checks ----------------------------------------------------------------------------------

CONVERGED_MM = 0.5  # the true position error at the end of a converged run
STRAIGHT_MM = 0.01  # PBVS: the end-effector's path within 10 micrometres of its chord
PANDA_STRAIGHT_MM = 0.5  # ... on the Panda (its joint loop integrates joint rates every 2 ms)
CURVED_MM = 10.0  # IBVS's end-effector path strays farther than this from its chord


def _ibvs(**over):
    params = resolve_params(ibvs_run.PARAMS, ibvs_run.LESSON_ID, {"robot": Robot.IDEAL, **over})
    loop = ibvs_run.build(params)
    T_world_target = loop.scene.T_world_target.copy()
    return loop.run(), T_world_target, loop.scene.device.T_ee_cam


def check_straight() -> CheckResult:
    pbvs = LESSON.run(robot=Robot.IDEAL)
    m = pbvs.metrics()
    trace, T_world_target, T_ee_cam = _ibvs(start=STARTS["image path curves"])
    ibvs_dev = 1e3 * chord_deviation(ibvs_run.ibvs_ee_path(trace, T_world_target, T_ee_cam))
    ibvs = trace.metrics()
    ibvs_image = ibvs["image_straightness"]
    return CheckResult.of(
        f"PBVS converged={m['converged']} in {m['samples_to_converge']} samples to "
        f"{m['final_position_error_mm']:.3f} mm / {m['final_rotation_error_deg']:.4f} deg; its "
        f"end-effector path strays {m['ee_path_deviation_mm']:.2e} mm from the chord "
        f"(< {STRAIGHT_MM} mm), IBVS's (5d, same start) {ibvs_dev:.1f} mm (> {CURVED_MM} mm); "
        f"image straightness PBVS {m['image_straightness']:.3f} < IBVS {ibvs_image:.4f}",
        Claim.holds("pbvs-converged", m["converged"]),
        Claim.below("pbvs-final-error-mm", m["final_position_error_mm"], CONVERGED_MM),
        Claim.below("pbvs-path-off-chord-mm", m["ee_path_deviation_mm"], STRAIGHT_MM),
        Claim.holds("ibvs-converged", ibvs["converged"]),
        Claim.above("ibvs-path-off-chord-mm", ibvs_dev, CURVED_MM),
        Claim.below("pbvs-image-straightness", m["image_straightness"], ibvs_image),
    )


def check_panda() -> CheckResult:
    m = LESSON.run(robot=Robot.PANDA).metrics()
    return CheckResult.of(
        f"Panda: converged={m['converged']} in {m['samples_to_converge']} samples, true error "
        f"{m['final_position_error_mm']:.3f} mm / {m['final_rotation_error_deg']:.4f} deg, "
        f"path {m['ee_path_deviation_mm']:.3f} mm off its chord (< 0.5 mm), joint limits hit: "
        f"{m['joint_limits_hit']}",
        Claim.holds("converged", m["converged"]),
        Claim.below("final-error-mm", m["final_position_error_mm"], CONVERGED_MM),
        Claim.below("path-off-chord-mm", m["ee_path_deviation_mm"], PANDA_STRAIGHT_MM),
        Claim.equal("joint-limits-hit", m["joint_limits_hit"], False),
    )


def check_leaves_image() -> CheckResult:
    start = "a feature leaves the image"
    pbvs = LESSON.run(robot=Robot.IDEAL, start=start)
    trace, _, _ = _ibvs(start=STARTS[start])
    ibvs = trace.metrics()
    return CheckResult.of(
        f"PBVS from {STARTS[start]}: after {len(pbvs)} samples, {pbvs.stop_reason!r}; IBVS "
        f"(5d): {trace.stop_reason} (retreating to {ibvs['max_depth_m']:.2f} m)",
        Claim.holds("pbvs-leaves-image", "left the image" in pbvs.stop_reason, pbvs.stop_reason),
        Claim.above("pbvs-samples", len(pbvs), 10),
        Claim.holds("ibvs-converged", ibvs["converged"], trace.stop_reason),
    )


def predicted_eol_error(setup: Setup, scene: PoseScene, T_mount_hat: np.ndarray) -> np.ndarray:
    """Where EOL ends, analytically (perfect intrinsics, no noise, E-hat = I): the true
    ``e_x_e*``. Hand camera: ``X X-hat^-1`` (X = e_x_c); standing camera:
    ``(x_e*)^-1 X X-hat^-1 x_e*`` (X = 0_x_c)."""
    X = scene.T_mount()
    D = X @ geo.inverse(T_mount_hat)
    if setup == Setup.EYE_IN_HAND_EOL:
        return D
    x_star = scene.T_world_ee_star()
    return geo.inverse(x_star) @ D @ x_star


ANALYTIC_MM = 0.01  # EOL ends where (32) predicts, to this
ECL_MM = 1e-3  # ECL ends at the goal, to this


def check_calibration() -> CheckResult:
    tight = dict(robot=Robot.IDEAL, tolerance_mm=1e-4, tolerance_deg=1e-5, max_steps=3000)
    levels = (1.0, 2.0, 4.0)  # error = (2 mm, 0.5 deg) times the level
    eol: dict[Setup, list[float]] = {Setup.EYE_IN_HAND_EOL: [], Setup.FIXED_EOL: []}
    mismatch = 0.0
    for setup in eol:
        for s in levels:
            params = LESSON.resolve(
                {**tight, "setup": setup, "hand_eye_error_mm": 2 * s, "hand_eye_error_deg": 0.5 * s}
            )
            loop = LESSON.build(params)
            m = loop.run().metrics()
            E = predicted_eol_error(setup, loop.scene, loop.T_mount_believed())
            predicted = 1e3 * float(np.linalg.norm(E[:3, 3]))
            mismatch = max(mismatch, abs(m["final_position_error_mm"] - predicted))
            eol[setup].append(m["final_position_error_mm"] if m["converged"] else float("nan"))
    ecl = []
    for s in levels:
        m = LESSON.run(**tight, setup=Setup.FIXED_ECL, hand_eye_error_mm=2 * s,
                       hand_eye_error_deg=0.5 * s).metrics()  # fmt: skip
        ecl.append(m["final_position_error_mm"] if m["converged"] else float("nan"))
    fmt = ", ".join

    def rise(values: list[float]) -> float:
        """The smallest step from one error level to the next."""
        return float(np.min(np.diff(values)))

    return CheckResult.of(
        "mount error (2 mm, 0.5 deg) x "
        + fmt(f"{s:g}" for s in levels)
        + ": final true error [mm] eye-in-hand EOL "
        + fmt(f"{v:.3f}" for v in eol[Setup.EYE_IN_HAND_EOL])
        + "; fixed EOL "
        + fmt(f"{v:.2f}" for v in eol[Setup.FIXED_EOL])
        + f" (analytic to {mismatch:.1e} mm); fixed ECL "
        + fmt(f"{v:.1e}" for v in ecl)
        + " (< 1e-3 mm)",
        Claim.above("hand-eol-grows", rise(eol[Setup.EYE_IN_HAND_EOL]), 0),
        Claim.above("fixed-eol-grows", rise(eol[Setup.FIXED_EOL]), 0),
        Claim.below("eol-analytic-mismatch-mm", mismatch, ANALYTIC_MM),
        Claim.below("ecl-mm", max(ecl), ECL_MM),
    )


CHECKS = (
    Check(
        "straight-3d-path",
        "converges, with the end-effector on a straight line in 3D (IBVS's path from the same "
        "start is curved, its image path straighter)",
        check_straight,
    ),
    Check(
        "panda-converges", "the same run on the Panda converges on a straight line", check_panda
    ),  # fmt: skip
    Check(
        "leaves-the-image",
        "from a start turned 150 deg the PBVS image path leaves the field of view; IBVS "
        "keeps the features in view",
        check_leaves_image,
    ),
    Check(
        "eol-grows-ecl-zero",
        "the EOL residual grows with the camera-mount error (as predicted by (32)); the ECL "
        "residual is zero",
        check_calibration,
    ),
)

LESSON = Lesson(
    id=ID,
    section="IV-B",
    title="Pose-based motion: servoing on the estimated target pose",
    summary="The target's pose from four dots, the stationing pose ᵗxₑ*, the angle-axis laws "
    "(33)-(34): a straight path in 3D, an image path that may leave the view, and EOL vs ECL "
    "under calibration errors.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((0.2, -1.9, 1.5), (0.6, 0.0, 0.9)),
)
