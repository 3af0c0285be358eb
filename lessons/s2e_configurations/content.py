"""Lesson 2e's content: its parameters, the tutorial's equations and the guided steps."""

from __future__ import annotations

import numpy as np

from app.calibration.choices import Distortion, HandEyeMethod, MotionSet, PnpIntrinsics
from app.calibration.workcell import DEFAULT_SETTING as D
from app.course.lesson import Equation, Param, Step
from app.course.scene_loop import SceneLoop
from lessons.s2e_configurations.choices import ArmMode, Configuration
from lessons.s2e_configurations.motion import (
    HOLD_S,
    MOVE_S,
    calibrations,
    head_turned_deg,
    moved_px,
)

ID = "2e-configurations"

G_CONF, G_INT, G_HE = "configuration", "intrinsic calibration", "hand-eye calibration"
PARAMS = (
    Param.choice("configuration", Configuration.EYE_IN_HAND,
                 help="which camera the task would use: on the hand, fixed in the cell, or on "
                 "a pan/tilt head (its chain of poses is drawn, Fig. 2)", group=G_CONF),
    Param.choice("arm", ArmMode.SWAY,
                 help="what the arm does: sway about its start, tour the intrinsic views or the "
                 "hand-eye stations (the hand camera then shows each measurement), or stay "
                 "still", group=G_CONF),
    Param.int("views", D["views"], low=2, high=30, step=1,
              help="views of the board used for the intrinsic calibration", group=G_INT),
    Param.float("noise_px", D["noise_px"], low=0.0, high=3.0, step=0.05, unit="px",
                help="std of the Gaussian noise added to each corner coordinate of the "
                "intrinsic views (and of the fixed camera's view)", group=G_INT),
    Param.choice("distortion", Distortion(D["distortion"]),
                 help="the lens distortion coefficients estimated with f and c (the true lens "
                 "has none)", group=G_INT),
    Param.int("motions", D["motions"], low=1, high=29, step=1,
              help="arm motions for the hand-eye calibration (stations - 1)", group=G_HE),
    Param.float("he_noise_px", D["he_noise_px"], low=0.0, high=3.0, step=0.05, unit="px",
                help="std of the Gaussian noise added to each corner coordinate at the "
                "hand-eye stations", group=G_HE),
    Param.choice("motion_set", MotionSet(D["motion_set"]),
                 help="the stations: varied views, or turns about the last joint only (one "
                 "rotation axis)", group=G_HE),
    Param.choice("he_method", HandEyeMethod(D["he_method"]),
                 help="the solver of AX = XB (cv2.calibrateHandEye)", group=G_HE),
    Param.choice("pnp_intrinsics", PnpIntrinsics(D["pnp_intrinsics"]),
                 help="the intrinsics solvePnP uses for the board's pose at each station: the "
                 "calibrated ones (as in practice) or the true ones", group=G_HE),
    Param.int("seed", D["seed"], low=0, high=2**31 - 1, step=1,
              help="seed of the corner noise"),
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


def _toured(loop: SceneLoop, mode: ArmMode, stations: int) -> bool:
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
        lambda loop, p: (
            p["configuration"] == Configuration.EYE_IN_HAND and moved_px(loop, "eye-in-hand") > 20
        ),
        setup={},
        tries={},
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
            p["configuration"] == Configuration.FIXED
            and moved_px(loop, "eye-in-hand") > 20
            and moved_px(loop, "fixed") < 1e-6
        ),
        setup={},
        tries={"configuration": "fixed"},
    ),
    Step(
        "An agile camera",
        "A variant: the camera is on another mount (here a pan/tilt head) that moves to keep "
        "the best view of the robot. Its pose ⁰x_c changes all the time and must be known at "
        "every instant, from the head's own joint angles.",
        "Set configuration = agile: the head turns so that the hand stays on the cross.",
        lambda loop, p: p["configuration"] == Configuration.AGILE and head_turned_deg(loop) > 2,
        setup={},
        tries={"configuration": "agile"},
    ),
    Step(
        "Intrinsic calibration",
        "Before any servoing the camera's intrinsics must be measured: the focal length in "
        "pixels f = λ/s and the principal point c (eq 16), plus lens distortion. The arm "
        "shows the board to the hand camera from several postures; the corners found in "
        "each image (green) fix the parameters that reproject them best (red).",
        "Set arm = intrinsic views, press Play and watch three views; read the table: each "
        "error is within a few σ (about a pixel or two here).",
        lambda loop, p: _toured(loop, ArmMode.INTRINSIC_VIEWS, 3) and _intrinsics_near(loop),
        setup={},
        tries={"arm": "intrinsic views"},
    ),
    Step(
        "Noise and the number of views",
        "The corners are measured with noise. The error of the estimate grows in proportion "
        "to the noise (second plot) and shrinks as views are added.",
        "Set noise_px = 1.0, then views = 25: compare the errors and the σ in the table.",
        lambda loop, p: (
            p["noise_px"] >= 1.0 and p["views"] >= 20 and calibrations(loop).intrinsic.ok
        ),
        setup={},
        tries={"noise_px": 1.0, "views": 25},
    ),
    Step(
        "Hand-eye calibration",
        "The mount ᵉx_c is the hand/eye calibration problem. At each station the arm's "
        "kinematics give ⁰x_e, the image gives the board's pose ᶜx_t (solvePnP). Two "
        "stations give A X = X B. The red rings are where the calibrated chain "
        "⁰x_e ᵉx_c ᶜx_t puts the board.",
        "Set arm = hand-eye stations, press Play and follow three stations; read the error "
        "of ᵉx_c.",
        lambda loop, p: _toured(loop, ArmMode.HAND_EYE_STATIONS, 3),
        setup={},
        tries={"arm": "hand-eye stations"},
    ),
    Step(
        "Motions about one axis",
        "Rotations about parallel axes leave ᵉx_c undetermined: a turn about an axis says "
        "nothing about a shift along it, nor about a rotation of the camera about it.",
        "Set motion_set = one axis: the spread of the rotation axes drops to 0° and the "
        "estimate fails or is far off. Then back to varied.",
        lambda loop, p: (
            p["motion_set"] == MotionSet.ONE_AXIS
            and calibrations(loop).hand_eye.axes_spread_deg < 1.0
            and _hand_eye_bad(loop)
        ),
        setup={},
        tries={"motion_set": "one axis"},
    ),
    Step(
        "Errors chain",
        "The board's pose at each station comes through the calibrated intrinsics: errors "
        "there pass into ᵉx_c, even with clean stations.",
        "Set he_noise_px = 0 and noise_px = 2: read the error of ᵉx_c, then set "
        "pnp_intrinsics = true and read it again.",
        lambda loop, p: (
            p["he_noise_px"] == 0
            and p["noise_px"] >= 2.0
            and p["pnp_intrinsics"] == PnpIntrinsics.TRUE
        ),
        setup={},
        tries={"he_noise_px": 0.0, "noise_px": 2.0, "pnp_intrinsics": "true"},
    ),
)


WITHIN_SIGMAS, WITHIN_PX = 3.0, 3.0  # step 4: "within a few σ (about a pixel or two)"


def _intrinsics_near(loop: SceneLoop) -> bool:
    """Step 4's claim: each of f_x, f_y, c_x, c_y is within WITHIN_SIGMAS of OpenCV's σ and
    WITHIN_PX pixels of the truth."""
    i = calibrations(loop).intrinsic
    if not i.ok or i.truth is None:
        return False
    estimated = np.r_[i.focal_px, i.principal_point_px]
    true = np.r_[i.truth.focal_px, i.truth.principal_point_px]
    error = np.abs(estimated - true)
    return bool(np.all(error <= WITHIN_SIGMAS * i.std_camera_px) and np.all(error <= WITHIN_PX))


def _hand_eye_bad(loop: SceneLoop) -> bool:
    he = calibrations(loop).hand_eye
    return (not he.ok) or he.errors[0] > 10.0 or he.errors[1] > 1.0
