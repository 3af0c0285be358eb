"""Lesson 3-architectures, its words: parameters, equations and guided steps (tutorial
Section III, Figs. 3-6; EOL and ECL with eqs 21 and 24)."""

from __future__ import annotations

import numpy as np

from app.control.endpoint import Endpoint
from app.course.lesson import Equation, Param, Step
from app.course.runs.architectures import JointStepLoop, Task
from app.course.views.architectures import Diagram
from app.sim.architectures import Structure

ID = "3-architectures"

PARAMS = (
    Param.choice(
        "task",
        Task.IBVS,
        help="ibvs: four dots seen by a camera on the hand, error in the image; point: the tool "
        "point P to a point S, both seen by a fixed camera, error in 3D; joint-step: the "
        "joint servo alone",
        live=False,
    ),
    Param.choice(
        "structure",
        Structure.LOOK_AND_MOVE,
        help="look-and-move: vision gives joint velocity set-points to a fast joint servo; "
        "direct: vision computes the joint torques itself, at the camera rate",
        live=False,
    ),
    Param.choice(
        "endpoint",
        Endpoint.EOL,
        help="point task: EOL, the tool is located through the kinematics and the believed "
        "camera pose; ECL, the camera sees the tool point too",
        live=False,
    ),
    Param.choice(
        "diagram",
        Diagram.CURRENT,
        help="which block diagram the panel shows: the run's own structure, or any of Figs. 3-6",
    ),
    Param.float(
        "gain", 1.0, low=0.0, high=10.0, step=0.1, unit="1/s",
        help="K of the visual law (eq 55, eqs 21/24)",
    ),
    Param.float(
        "camera_rate_hz", 25.0, low=2.0, high=500.0, step=1.0, unit="Hz",
        help="rate of the vision loop (rounded to a whole number of joint periods)",
    ),
    Param.float(
        "joint_rate_hz", 1000.0, low=100.0, high=10000.0, step=100.0, unit="Hz", live=False,
        help="rate of the joint servo and of the simulation's time step",
    ),
    Param.float(
        "joint_bandwidth_hz", 10.0, low=0.5, high=50.0, step=0.5, unit="Hz",
        help="natural frequency wn / 2 pi of every closed joint loop",
    ),
    Param.float(
        "joint_damping", 0.7, low=0.05, high=3.0, step=0.05,
        help="damping ratio zeta of every closed joint loop",
    ),
    Param.float(
        "direct_gain_scale", 1.0, low=0.01, high=2.0, step=0.01,
        help="direct structure: its velocity gain as a fraction of the joint servo's Kd "
        "(1 = the same gains)",
    ),
    Param.float(
        "hand_eye_error_mm", 0.0, low=0.0, high=100.0, step=1.0, unit="mm",
        help="translation error of the believed camera mount: on the hand (ibvs) or in the "
        "world (point task, the fixed camera's calibration)",
    ),
    Param.float(
        "hand_eye_error_deg", 0.0, low=0.0, high=10.0, step=0.1, unit="deg",
        help="rotation error of the believed camera mount (same axis as the translation)",
    ),
    Param.int(
        "step_joint", 1, low=1, high=7, step=1, live=False, help="joint-step: which joint steps"
    ),
    Param.float(
        "step_deg", 2.0, low=0.1, high=45.0, step=0.1, unit="deg", live=False,
        help="joint-step: size of the set-point step (above about 2.5 deg joint 1's torque "
        "saturates at its 87 N m limit)",
    ),
    Param.float(
        "tolerance_px", 0.5, low=0.01, high=20.0, step=0.01, unit="px",
        help="ibvs: converged below this image error",
    ),
    Param.float(
        "tolerance_mm", 0.1, low=0.01, high=20.0, step=0.01, unit="mm",
        help="point task: converged below this error",
    ),
    Param.float(
        "max_time_s", 20.0, low=1.0, high=120.0, step=1.0, unit="s",
        help="the run gives up after this",
    ),
)  # fmt: skip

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


def _stepped_overshoot(loop) -> float:
    if not isinstance(loop, JointStepLoop) or not loop.state["run"].logs:
        return 0.0
    return float(loop.state["run"].response()[1].max() - 1.0)


def formula_overshoot(zeta: float) -> float:
    """The overshoot of a second-order step response, exp(-pi zeta / sqrt(1 - zeta^2))."""
    return float(np.exp(-np.pi * zeta / np.sqrt(1.0 - zeta**2)))


LOOK_AND_MOVE_GAIN_2_S = 3.3  # [s] look-and-move's convergence at gain = 2 (step 6's text)
REBOUND = 1.2  # an error that grows to this multiple of its smallest value so far rebounded


def _error_rebounded(loop) -> bool:
    """The image error grew again after it had fallen (the arm overshot and came back)."""
    error = np.asarray(loop.rows.get("error", []), dtype=float)
    if isinstance(loop, JointStepLoop) or error.size < 2:
        return False
    return bool(np.any(error[1:] > REBOUND * np.minimum.accumulate(error)[:-1]))


def _true_error(loop) -> float:
    if isinstance(loop, JointStepLoop) or not loop.rows["true_error_mm"]:
        return float("nan")
    return loop.rows["true_error_mm"][-1]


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
        lambda loop, p: p["diagram"] != Diagram.CURRENT,
        setup={},
        tries={"diagram": "fig5"},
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
            p["task"] == Task.JOINT_STEP
            and p["joint_damping"] <= 0.4
            and abs(_stepped_overshoot(loop) - formula_overshoot(p["joint_damping"])) < 0.05
        ),
        setup={},
        tries={"task": "joint-step", "joint_damping": 0.3},
    ),
    Step(
        "Dynamic look-and-move (Fig. 4)",
        "Back to the four dots. Every 40 ms (a 25 Hz camera) the law u = K J+ e gives a "
        "camera velocity; the robot's resolved-rate interface turns it into joint "
        "velocities, and the joint servo tracks them at 1 kHz. To vision the arm looks like "
        "an ideal velocity source.",
        "Set task = ibvs, structure = look-and-move and play: the dots slide onto the rings.",
        lambda loop, p: (
            p["task"] == Task.IBVS and p["structure"] == Structure.LOOK_AND_MOVE and loop.converged
        ),
        setup={},
        tries={"task": "ibvs", "structure": "look-and-move"},
    ),
    Step(
        "Direct visual servo (Fig. 6)",
        "Now remove the joint servo. The vision loop computes the torques itself, "
        "tau = Kd J+ (u - v), with the *same* gains, and the arm's velocity v can only be "
        "seen in the difference of two images. Everything is closed at 25 Hz instead of "
        "1 kHz, and the arm's inertia does not wait: the torques swing to their limits and "
        "the dots leave the image within a third of a second.",
        "Set structure = direct and play. Watch the torques in the Plots tab.",
        lambda loop, p: (
            p["structure"] == Structure.DIRECT
            and "left the image" in (loop.stop_reason or "")
            and loop.t <= 1.0 / 3.0 + loop.settings.period
        ),
        setup={},
        tries={"structure": "direct"},
    ),
    Step(
        "How fast must the camera be?",
        "For the linearised direct loop the readout gives its largest pole and the longest "
        "camera period that keeps it stable: about 22 ms (45 Hz) with the joint servo's "
        "gains, so a 25 Hz camera is too slow. Watch the elbow too: the arm has 7 joints "
        "for 6 degrees of freedom, and its self-motion (the elbow swinging while the hand "
        "stays put) is invisible to the camera, so under direct control nothing damps it.",
        "Keep structure = direct, set camera_rate_hz = 100 and play: now it converges.",
        lambda loop, p: (
            p["structure"] == Structure.DIRECT and p["camera_rate_hz"] >= 50 and loop.converged
        ),
        setup={"structure": Structure.DIRECT},
        tries={"camera_rate_hz": 100.0},
    ),
    Step(
        "Stable but slow",
        "At 25 Hz the direct loop can be made stable by lowering its velocity gain, but it "
        "then cannot damp the arm well: it overshoots and settles late. Look-and-move at the "
        "same K does not have this problem.",
        "Set camera_rate_hz = 25, gain = 2, direct_gain_scale = 0.2 and play; compare with "
        "structure = look-and-move at gain = 2 (about 3.3 s).",
        lambda loop, p: (
            p["structure"] == Structure.DIRECT
            and p["camera_rate_hz"] <= 30
            and p["direct_gain_scale"] <= 0.3
            and loop.converged
            and loop.t > 1.5 * LOOK_AND_MOVE_GAIN_2_S
            and _error_rebounded(loop)
        ),
        setup={"structure": Structure.DIRECT},
        tries={"camera_rate_hz": 25.0, "gain": 2.0, "direct_gain_scale": 0.2},
    ),
    Step(
        "An error in 3D (Fig. 3)",
        "A fixed camera watches a stationing point S (green) and the tool point P between "
        "the fingers (orange). The error is a 3D vector, u3 = -k E: a position-based "
        "look-and-move loop. In **EOL** the controller locates the tool through the robot's "
        "kinematics, and S through the camera's believed pose (eq 21).",
        "Set task = point, structure = look-and-move, endpoint = EOL and play.",
        lambda loop, p: p["task"] == Task.POINT and loop.converged,
        setup={},
        tries={"task": "point", "structure": "look-and-move", "endpoint": "EOL"},
    ),
    Step(
        "EOL: an error nobody sees",
        "Give the camera calibration an error. The controller still drives its own error "
        "to zero, but it has moved S to where the wrong camera pose puts it (red cross): "
        "the tool stops off target, by exactly the calibration's displacement of S.",
        "Set hand_eye_error_mm = 20 and play: the tool ends about 20 mm from S.",
        lambda loop, p: (
            p["task"] == Task.POINT
            and p["endpoint"] == Endpoint.EOL
            and p["hand_eye_error_mm"] >= 10
            and loop.converged
            and abs(_true_error(loop) - p["hand_eye_error_mm"]) < 0.1 * p["hand_eye_error_mm"]
        ),
        setup={"task": Task.POINT, "endpoint": Endpoint.EOL},
        tries={"hand_eye_error_mm": 20.0},
    ),
    Step(
        "ECL: watch the tool",
        "In **ECL** the camera sees P and S in the same image, and the error is their "
        "difference (eq 24). The believed camera pose only rotates the correction: the tool "
        "ends on S whatever the calibration error.",
        "Keep hand_eye_error_mm = 20, set endpoint = ECL and play: ||P - S|| ends below 0.1 mm.",
        lambda loop, p: (
            p["task"] == Task.POINT
            and p["endpoint"] == Endpoint.ECL
            and p["hand_eye_error_mm"] >= 10
            and loop.converged
            and _true_error(loop) < p["tolerance_mm"]
        ),
        setup={"task": Task.POINT, "hand_eye_error_mm": 20.0},
        tries={"endpoint": "ECL"},
    ),
)
