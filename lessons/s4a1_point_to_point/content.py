"""Lesson 4a-point-to-point, its words: parameters, equations and guided steps (tutorial
IV-A, eqs 20-28)."""

from __future__ import annotations

import numpy as np

from app.control.endpoint import Endpoint
from app.course.lesson import Equation, Param, Step
from app.course.runs.point_to_point import CameraMount, Screw
from app.course.runs.station import calibration_params

ID = "4a-point-to-point"

PARAMS = (
    Param.choice(
        "camera",
        CameraMount.FIXED,
        help="fixed: a camera standing in the workspace (eqs 21, 24); eye-in-hand: a camera "
        "on the hand that also sees the fingertip (eqs 23, 25)",
        live=False,
    ),
    Param.choice(
        "endpoint",
        Endpoint.EOL,
        help="EOL: the tool point comes from the robot model; ECL: the camera sees the tool "
        "point too",
        live=False,
    ),
    Param.choice(
        "screw",
        Screw.THREE_DOF,
        help="3-DOF: P translates, the hand keeps its orientation; full screw: the "
        "minimum-norm screw A(P)+ u3 (eqs 27, 28)",
        live=False,
    ),
    Param.float(
        "gain", 1.5, low=0.0, high=10.0, step=0.1, unit="1/s",
        help="k of the proportional law u3 = -k E",
    ),
    *calibration_params("camera pose (fixed: in the world; eye-in-hand: on the hand)"),
    Param.float(
        "tolerance_mm", 0.1, low=0.01, high=20.0, step=0.01, unit="mm",
        help="converged when the error the controller sees is below this",
    ),
    Param.float(
        "max_time_s", 20.0, low=1.0, high=120.0, step=1.0, unit="s",
        help="the run gives up after this",
    ),
)  # fmt: skip

EQUATIONS = (
    Equation(
        "20",
        r"E_{pp}(x_e; S, {}^{e}P) = x_e({}^{e}P) - S",
        "the kinematic error: the tool point minus the stationing point (base frame)",
    ),
    Equation(
        "21",
        r"u_3 = -k \left(\hat x_e({}^{e}P) - \hat x_c({}^{c}\hat S)\right)",
        "fixed camera, EOL: P from the robot's kinematics, S through the camera's pose",
    ),
    Equation(
        "22", r"{}^{e}E_{pp} = {}^{e}P - {}^{e}x_0(S)", "the same error in end-effector coordinates"
    ),
    Equation(
        "23",
        r"{}^{e}u_3 = -k \left({}^{e}P - {}^{e}\hat x_c({}^{c}\hat S)\right)",
        "eye-in-hand, EOL: the robot's kinematics have dropped out",
    ),
    Equation(
        "24",
        r"u_3 = -k\, \hat x_c({}^{c}\hat P - {}^{c}\hat S)",
        "fixed camera, ECL: both points seen, only the camera's rotation acts",
    ),
    Equation(
        "25",
        r"{}^{e}u_3 = -k\, {}^{e}\hat x_c({}^{c}\hat P - {}^{c}\hat S)",
        "eye-in-hand, ECL (the second line of the paper's 24)",
    ),
    Equation(
        "26",
        r"\dot P = u_3 = A(P)\, u, \qquad A(P) = \begin{bmatrix} I_3 & -sk(P) "
        r"\end{bmatrix}",
        "the screw u gives P the velocity u3",
    ),
    Equation(
        "27",
        r"u = A(P)^{+} u_3, \qquad M^{+} = M^{T} (M M^{T})^{-1}",
        "fixed camera: the minimum-norm screw, base frame",
    ),
    Equation(
        "28",
        r"{}^{e}u = A({}^{e}P)^{+}\, {}^{e}u_3",
        "eye-in-hand: the same in end-effector coordinates",
    ),
)


def _true(loop) -> float:
    true_mm = loop.last("true_mm")
    return float("nan") if true_mm is None else true_mm


STRAIGHT_MM = 0.1  # step 1: the fingertip's path strays less than this from its chord [mm]
NEAR_MM = 0.5  # steps 3, 4, 6: P ends within this of where the readout predicts [mm]


def path_deviation_mm(loop) -> float:
    """The largest distance of the fingertip's true path from the chord of its ends [mm]."""
    P = loop.tool_path()
    if len(P) < 2 or np.linalg.norm(P[-1] - P[0]) == 0:
        return float("nan")
    chord = (P[-1] - P[0]) / np.linalg.norm(P[-1] - P[0])
    d = P - P[0]
    return float(1e3 * np.linalg.norm(d - np.outer(d @ chord, chord), axis=1).max())


def _shrinks_by_one_minus_kT(loop) -> bool:
    """Step 2's claim: the last samples' error ratio is 1 - kT (within 0.005)."""
    e = loop.column("error_mm")
    if len(e) < 3 or e[-2] <= 0:
        return False
    return abs(e[-1] / e[-2] - (1.0 - loop.task.gain * loop.settings.period)) < 0.005


def _ends_near(loop, predicted_mm: float) -> bool:
    """The true ||P - S|| at the end is within NEAR_MM of the readout's prediction, and off S."""
    return predicted_mm > 3.0 and abs(_true(loop) - predicted_mm) < NEAR_MM


def _kin(p) -> bool:
    return abs(p["link_error_mm"]) >= 5 or abs(p["joint_offset_deg"]) >= 0.5


def _cam(p) -> bool:
    return p["camera_error_mm"] >= 5 or p["camera_error_deg"] >= 0.5


def _is(p, camera, endpoint, screw=Screw.THREE_DOF) -> bool:
    return (p["camera"], p["endpoint"], p["screw"]) == (camera, endpoint, screw)


STEPS = (
    Step(
        "A point to a point (20)",
        "The task: bring the fingertip **P** (orange) to the stationing point **S** (green). "
        "Its kinematic error is a 3-vector, **E = x_e(ᵉP) − S** (20): zero means done. It "
        "fixes 3 of the hand's 6 degrees of freedom (a *spherical joint* between P and S). "
        "A fixed camera measures S; the controller locates P through the robot's kinematics "
        "and commands P's velocity **u3 = −k E** (21): P heads straight for S.",
        "Press Play and watch P slide onto S along a straight line.",
        lambda loop, p: (
            _is(p, CameraMount.FIXED, Endpoint.EOL)
            and loop.converged
            and path_deviation_mm(loop) < STRAIGHT_MM
        ),
        setup={},
        tries={},
    ),
    Step(
        "The error decays as exp(−kt)",
        "With u3 = −k E the error obeys Ė = −k E: it shrinks by the same factor every "
        "second, a straight line on the log plot (Plots tab, grey: E0 exp(−kt)). Sampled at "
        "T = 40 ms it shrinks by 1 − kT per sample (the readout compares).",
        "Set gain = 4 and play: the line is steeper, the run 2.7x shorter.",
        lambda loop, p: (
            _is(p, CameraMount.FIXED, Endpoint.EOL)
            and p["gain"] >= 3.5
            and loop.converged
            and _shrinks_by_one_minus_kT(loop)
        ),
        setup={},
        tries={"gain": 4.0},
    ),
    Step(
        "EOL and the camera's pose",
        "The camera measures S in *its* frame; the controller needs S in the base, so it "
        "uses the camera's pose from an off-line calibration, Ŝ = x̂_c(ᶜŜ). If that pose is "
        "wrong, Ŝ is not S (red), and the controller, blind to the tool, drives P to Ŝ "
        "with a perfectly zero error.",
        "Set camera_error_mm = 20 and play: the run converges and P stops about 20 mm from "
        "S. Try 40 mm: twice as far.",
        lambda loop, p: (
            _is(p, CameraMount.FIXED, Endpoint.EOL)
            and _cam(p)
            and loop.converged
            and _ends_near(loop, loop.predicted_end_mm())
        ),
        setup={},
        tries={"camera_error_mm": 20.0},
    ),
    Step(
        "EOL and the robot's kinematics",
        "The controller also believes a kinematic model of the arm (red stick figure): "
        "x̂_e(ᵉP), where it thinks the fingertip is. The real Panda's links are never exactly "
        "as modelled. A few millimetres of link length or a fraction of a degree at the "
        "shoulder, and the fixed-camera EOL run ends off target again.",
        "Set camera_error_mm = 0, link_error_mm = 10 and play: P ends about 10 mm from S.",
        lambda loop, p: (
            _is(p, CameraMount.FIXED, Endpoint.EOL)
            and _kin(p)
            and not _cam(p)
            and loop.converged
            and _ends_near(loop, loop.kinematic_offset_mm())
        ),
        setup={},
        tries={"camera_error_mm": 0.0, "link_error_mm": 10.0},
    ),
    Step(
        "Eye-in-hand: the kinematics drop out (23)",
        "Put the camera on the hand. It measures S relative to the hand directly, and "
        "(23) needs only the hand-eye pose: ᵉu3 = −k(ᵉP − ᵉx̂_c(ᶜŜ)). The robot's model "
        "no longer enters the equilibrium — *a fundamental benefit of visual servoing*.",
        "Keep link_error_mm = 10, set camera = eye-in-hand and play: P ends on S.",
        lambda loop, p: (
            _is(p, CameraMount.EYE_IN_HAND, Endpoint.EOL)
            and _kin(p)
            and not _cam(p)
            and loop.converged
            and _true(loop) < 0.5
        ),
        setup={"link_error_mm": 10.0},
        tries={"camera": "eye-in-hand"},
    ),
    Step(
        "…but the hand-eye pose still counts",
        "Eye-in-hand EOL still trusts where the camera sits on the hand. In the image, S "
        "(green ring) is driven to the red cross, where the controller expects the "
        "fingertip, not onto the fingertip itself.",
        "Set camera_error_mm = 10 and play: P ends off S by the amount the readout predicts, "
        "with or without the kinematic error.",
        lambda loop, p: (
            _is(p, CameraMount.EYE_IN_HAND, Endpoint.EOL)
            and _cam(p)
            and loop.converged
            and _ends_near(loop, loop.hand_eol_end_mm())
        ),
        setup={"link_error_mm": 10.0, "camera": CameraMount.EYE_IN_HAND},
        tries={"camera_error_mm": 10.0},
    ),
    Step(
        "ECL: watch the tool (24), (25)",
        "Let the camera see P as well. The error is then the difference of two points seen "
        "by the same camera, u3 = −k x̂_c(ᶜP̂ − ᶜŜ): the calibration only rotates the "
        "correction, and the robot's model does not enter. Zero error means P on S, "
        "whatever the calibration.",
        "Keep the errors (camera_error_mm = 10, link_error_mm = 10), set endpoint = ECL and "
        "play, with either camera: ‖P − S‖ ends below 0.1 mm.",
        lambda loop, p: (
            p["endpoint"] == Endpoint.ECL
            and _cam(p)
            and _kin(p)
            and loop.converged
            and _true(loop) < 0.1
        ),
        setup={"camera_error_mm": 10.0, "link_error_mm": 10.0, "camera": CameraMount.EYE_IN_HAND},
        tries={"endpoint": "ECL"},
    ),
    Step(
        "The full screw (27), (28)",
        "A 3-DOF command leaves the hand's orientation alone. To command all six degrees "
        "we need u with A(P) u = u3 (26): A is 3x6, so take the minimum-norm solution "
        "u = A(P)⁺ u3 with the right inverse M⁺ = Mᵀ(MMᵀ)⁻¹ (27). P moves exactly as before "
        "— the same exp(−kt) — but the screw also turns the hand: rotation about the base "
        "origin is 'cheap' in the norm of u. With the hand camera, (28) works in the hand's "
        "frame, where P is 10 cm away: it hardly turns.",
        "Set screw = full screw, camera = fixed, and play; compare the rotation plot with "
        "screw = 3-DOF.",
        lambda loop, p: p["screw"] == Screw.FULL and loop.converged and loop.rotation_deg() > 1.0,
        setup={},
        tries={"screw": "full screw", "camera": "fixed"},
    ),
)
