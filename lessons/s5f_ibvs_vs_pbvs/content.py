"""Lesson 5f's text: its parameters (most borrowed from lesson 5d's and 4b's runs), the
equations it covers and its guided steps."""

from __future__ import annotations

from app.control.ibvs import DepthIn
from app.course.lesson import Choice, Equation, Param, Step, borrow_param
from app.course.runs import ibvs as ibvs_run
from app.course.runs import pbvs as pbvs_run
from app.course.runs.pbvs import CAL
from app.course.runs.tracked_image import IMAGE_PARAMS
from app.sim.pose_loop import chord_deviation
from lessons.s5f_ibvs_vs_pbvs.measure import (
    GOAL_MM,
    final_distances_mm,
    hand_paths,
    ibvs_home_pbvs_off,
    image_straightness,
)

ID = "5f-ibvs-vs-pbvs"
LABELS = ("IBVS", "PBVS")


class Robot(Choice):
    """What moves the two cameras."""

    IDEAL = "ideal"  # ideal Cartesian devices
    PANDA = "panda"  # two Panda arms


class Reference(Choice):
    """IBVS's f_d: the goal image from the start, or a feature-space trajectory to it."""

    GOAL_IMAGE = "goal image"
    INTERPOLATED = "interpolated"


def _as_in(run, name: str, **changes) -> Param:
    """The parameter of that name in ``run.PARAMS`` (same range, unit, meaning), with
    ``changes``."""
    return borrow_param(run.PARAMS, name, **changes)


PARAMS = (
    Param.choice(
        "robot",
        Robot.IDEAL,
        help="what moves the two cameras: ideal Cartesian devices (no arm drawn), or two Panda "
        "arms (the IBVS one is drawn)",
        live=False,
    ),
    _as_in(ibvs_run, "start", help="pose of the target in the camera frame at the start, for both "
           "runs: x,y,z [m], rx,ry,rz [deg], R = Rx Ry Rz"),
    _as_in(ibvs_run, "side"),
    Param.float("gain", 0.5, low=0.0, high=10.0, step=0.05, unit="1/s",
                help="K of IBVS (55) and k1 = k2 of PBVS (33)-(34)"),
    _as_in(ibvs_run, "period"),
    _as_in(ibvs_run, "depth", help="IBVS: the depths z in J: the true ones, those at the goal, or "
           "one fixed value (PBVS estimates the whole pose instead)"),
    _as_in(ibvs_run, "depth_value"),
    _as_in(ibvs_run, "jacobian"),
    Param.choice(
        "reference",
        Reference.GOAL_IMAGE,
        help="IBVS's f_d: the goal image from the start, or a feature-space trajectory "
        "(Feddema and Jang): f_d moves on straight lines from the first image to the goal "
        "image in reference_time_s",
        live=False,
    ),
    Param.float("reference_time_s", 8.0, low=0.5, high=60.0, step=0.5, unit="s",
                help="how long the interpolated f_d takes to reach the goal image", live=False),
    _as_in(ibvs_run, "noise_px"),
    _as_in(ibvs_run, "focal_error", help="relative error of the focal length both laws believe",
           group=CAL),
    _as_in(ibvs_run, "hand_eye_error_mm", help="translation error of the believed camera mount "
           "e_x_c (both laws)", group=CAL),
    _as_in(ibvs_run, "hand_eye_error_deg", help="rotation error of the believed camera mount e_x_c "
           "(both laws)", group=CAL),
    _as_in(ibvs_run, "tolerance_px", help="IBVS has converged when ||f_d - f|| is below this"),
    _as_in(pbvs_run, "tolerance_mm", help="PBVS has converged when its estimated position error is "
           "below this (and the rotation error below 0.05 deg)"),
    _as_in(pbvs_run, "max_steps"),
    _as_in(ibvs_run, "seed"),
    *IMAGE_PARAMS,
)  # fmt: skip

EQUATIONS = (
    Equation(
        "55", r"u = K\,J^{+}(r)\,e(f), \qquad e(f) = f_d - f", "IBVS: the error is in the image"
    ),
    Equation(
        "32, hand",
        r"{}^{e}\hat x_{e^*} = {}^{e}\hat x_c \circ {}^{c}\hat x_t \circ {}^{t}x_{e^*}",
        "PBVS: the error is a pose, computed through the believed mount and camera",
    ),
    Equation(
        "33",
        r"{}^{e}\Omega = k_1\,\theta\,k, \qquad {}^{e}T = k_2\,t",
        "PBVS: turn about k, move the hand's origin straight at e*",
    ),
    Equation(
        "IV-D",
        r"{}^{e}x_{e^*} = {}^{e}x_c \circ ({}^{e}\hat x_c)^{-1} \neq I",
        "PBVS EOL ends where its estimated error is zero: off e* by the mount error",
    ),
)  # fmt: skip


def _straight_where_said(pair) -> bool:
    """Step 2's claim: IBVS's image paths are straighter than PBVS's, PBVS's hand path is
    straighter than IBVS's."""
    ibvs_hand, pbvs_hand = hand_paths(pair)
    images_ibvs_straighter = image_straightness(pair.first) > image_straightness(pair.second)
    hand_pbvs_straighter = chord_deviation(pbvs_hand) < chord_deviation(ibvs_hand)
    return images_ibvs_straighter and hand_pbvs_straighter


STEPS = (
    Step(
        "One start, two laws",
        "Two cameras start at the same pose in front of the same target, with the same goal "
        "image. The **orange** camera runs IBVS (lesson 5d): its error is the image error "
        "f_d − f. The **purple** ghost runs PBVS (lesson 4b): it estimates the target's pose "
        "from the same four dots and drives the pose error to zero. Both are drawn in one "
        "camera image: orange dots and trails for IBVS, purple for PBVS.",
        "Press play and watch both sets of dots reach the green rings.",
        lambda pair, p: pair.converged,  # both runs: every dot on its ring
        setup={},
        tries={},
    ),
    Step(
        "Straight in the image, or straight in space",
        "IBVS makes every dot move on a straight line to its ring; the camera's path in "
        "space curves. PBVS moves the hand's origin on a straight line to its goal; the dots "
        "curve in the image. The readout measures both: how far each hand path strays from "
        "its chord, and chord over length of the worst image path.",
        "Play to the end (both converge) and compare the two rows of the readout.",
        lambda pair, p: pair.converged and _straight_where_said(pair),
        setup={},
        tries={},
    ),
    Step(
        "A wrong camera mount",
        "Both laws believe a mount e_x_c of the camera on the hand. IBVS only uses it to turn "
        "the camera screw into a hand motion: a wrong mount bends the path, but the run stops "
        "only when the image matches the goal image. PBVS computes its *error* through the "
        "mount (32): it stops where the believed error is zero, off the goal by the mount "
        "error.",
        "Set hand_eye_error_mm = 10 and hand_eye_error_deg = 2, and play to the end: IBVS "
        "ends at its goal, PBVS about 10 mm away.",
        lambda pair, p: (
            p["hand_eye_error_deg"] >= 1.0
            and ibvs_home_pbvs_off(pair)
            and abs(final_distances_mm(pair)[1] - p["hand_eye_error_mm"])
            < 0.3 * p["hand_eye_error_mm"]
        ),
        setup={},
        tries={"hand_eye_error_mm": 10.0, "hand_eye_error_deg": 2.0},
    ),
    Step(
        "A wrong focal length",
        "A focal length that is 20 % too long makes the pose estimate put the target 20 % "
        "farther away: PBVS stops short. IBVS compares the image with an image taken by the "
        "same camera: the focal error changes its path, not its end.",
        "Reset the mount errors to 0 and set focal_error = 0.2; play to the end.",
        lambda pair, p: abs(p["focal_error"]) >= 0.1 and ibvs_home_pbvs_off(pair),
        setup={},
        tries={"hand_eye_error_mm": 0.0, "hand_eye_error_deg": 0.0, "focal_error": 0.2},
    ),
    Step(
        "What IBVS must guess: depth",
        "IBVS does not estimate a pose, but its Jacobian (47) needs the depth z of each dot. "
        "Guessing it changes IBVS's speed and path, not where it ends. PBVS gets its depths "
        "from the pose estimate and is not affected.",
        "Set depth = fixed and depth_value = 2 m, and play to the end.",
        lambda pair, p: (
            p["depth"] == DepthIn.FIXED
            and pair.first.converged
            and final_distances_mm(pair)[0] < GOAL_MM
        ),
        setup={},
        tries={"depth": "fixed", "depth_value": 2.0},
    ),
    Step(
        "A feature-space trajectory",
        "IBVS's first command is its largest: the whole image error at once. Feddema and "
        "Jang instead move the reference: f_d(t) slides on straight lines from the first "
        "image to the goal image (the green rings move), and the law tracks it. The image "
        "paths stay straight, the camera starts gently, and the run may end only once f_d "
        "has arrived.",
        "Set depth = true, reference = interpolated and reference_time_s = 8, play to the "
        "end, and compare IBVS's peak camera speed in the readout with the one before.",
        lambda pair, p: (
            p["reference"] == Reference.INTERPOLATED
            and pair.first.converged
            and pair.first.t >= p["reference_time_s"]
        ),
        setup={},
        tries={"depth": "true", "reference": "interpolated", "reference_time_s": 8.0},
    ),
)
