"""Lesson 5e-stereo-line's text: its parameters, the equations it covers and its guided steps."""

from __future__ import annotations

from app.course.lesson import Equation, Param, Step
from app.course.runs.stereo import CALIBRATION_PARAMS, MEASUREMENT_PARAMS, calibration_off
from lessons.s5e2_stereo_line.scene import TASKS, Task

PARAMS = (
    Param.choice("task", Task.TWO_DOF, help="the point-to-line tasks stacked in (58): 2-DOF, P1 "
                 "to L; 4-DOF, P1 and P2 to L; 6-DOF, P3 to M as well"),
    Param.float("gain", 2.0, low=0.1, high=5.0, step=0.1, unit="1/s",
                help="the gain K of u = -K J^+ e"),
    Param.float("line_tilt_deg", 35.0, low=0.0, high=60.0, step=0.5, unit="deg",
                help="the angle of L out of the plane through both optical centres and the "
                "pivot; 0: the singular configuration", live=False, group="the line"),
    *CALIBRATION_PARAMS,
    *MEASUREMENT_PARAMS,
)  # fmt: skip

EQUATIONS = (
    Equation("57", r"e_{pl}^l = \left( \begin{bmatrix} u_1^l \\ v_1^l \\ \lambda "
             r"\end{bmatrix} \times \begin{bmatrix} u_2^l \\ v_2^l \\ \lambda \end{bmatrix} "
             r"\right) \cdot \begin{bmatrix} u^l \\ v^l \\ \lambda \end{bmatrix}",
             "zero exactly when the images of S1, S2 and P are colinear (left camera)"),
    Equation("58", r"e(f) = \begin{bmatrix} e_{pl}^l \\ e_{pl}^r \end{bmatrix}", "one "
             "point-to-line task in both cameras; tasks stack for 4 and 6 DOF"),
    Equation("59", r"J_{pl}^l = \left( \begin{bmatrix} u_1^l \\ v_1^l \\ \lambda "
             r"\end{bmatrix} \times \begin{bmatrix} u_2^l \\ v_2^l \\ \lambda \end{bmatrix} "
             r"\right)^T \begin{bmatrix} J_p^l(P) \\ 0 \end{bmatrix}", "J_p: (47) of P, "
             "carried to the tool's screw by the camera's screw transformation"),
    Equation("V-E", r"u = -K J^{+} e", "the resolved-rate law on the stacked errors"),
)  # fmt: skip


def _done(loop, p, task: Task) -> bool:
    """Converged on ``task`` itself (the last sample was taken with its rows)."""
    rows = loop.recorder.rows["rows"]
    return (p["task"] == task and loop.converged
            and bool(rows) and rows[-1] == 2 * len(TASKS[task]))  # fmt: skip


ON_LINE_MM = 0.01  # steps 1-4: a tool point this close to its line is on it [mm]
SINGULAR = 1e-6  # step 5: sigma_min / sigma_max of J in the singular configuration
OFF_LINE_MM = 10.0  # step 5: P1 stops centimetres from L [mm]


def _on_their_lines(loop, points: int) -> bool:
    """The first ``points`` tool points end within ON_LINE_MM of their lines."""
    rows = loop.recorder.rows
    return all(
        bool(rows[f"P{i}_to_line_mm"]) and rows[f"P{i}_to_line_mm"][-1] < ON_LINE_MM
        for i in range(1, points + 1)
    )


STEPS = (
    Step(
        "Colinear in both images",
        "The task is P1 (the rod's tip, green) on the line L through S1 and S2 (red). In each "
        "image it reads: the image of P1 on the image line through those of S1 and S2. Three "
        "image points are colinear when the vectors [u, v, λ] from the optical centre are "
        "coplanar, when their triple product (57) is zero. The magenta segment is the error "
        "each camera sees.",
        "Press Play (task = 2-DOF): both magenta segments shrink to nothing, and the 3D distance "
        "of P1 from L falls below 0.01 mm.",
        lambda loop, p: _done(loop, p, Task.TWO_DOF) and _on_their_lines(loop, 1),
        setup={},
        tries={},
    ),
    Step(
        "Two planes make a line",
        "Why both images? Each camera's centre and L span a plane (the thin triangles in the "
        "3D view, in the camera's colour): zero error in one image only puts P1 in that "
        "plane. Two planes meet in L. The errors are computed from pixels alone, and "
        "colinearity survives a wrong focal length or principal point: the goal does not "
        "depend on the calibration; only the path does (J uses it). The planes' angle (in "
        "the readout) says how sharply they meet: with noise_px > 0, P1 wanders off L by "
        "about the noise's size over the sine of that angle.",
        "Open the calibration errors folder, set e.g. a 10 % focal error and a 3° camera "
        "rotation, then Reset and Play: P1 still ends on L to a few µm.",
        lambda loop, p: calibration_off(p) and loop.converged and _on_their_lines(loop, 1),
        setup={},
        tries={"focal_error_pct": 10.0, "camera_rotation_error_deg": 3.0},
    ),
    Step(
        "Four degrees of freedom",
        "Stack a second task, P2 (teal) to the same L: four rows in (58), and J (59) has rank "
        "4. The rod lies along the line; sliding along it and turning about it stay free.",
        "Set task = 4-DOF and play: both tool points reach L.",
        lambda loop, p: _done(loop, p, Task.FOUR_DOF) and _on_their_lines(loop, 2),
        setup={},
        tries={"task": "4-DOF"},
    ),
    Step(
        "A rigid positioning",
        "A third task, P3 (the crossbar, orange) to a second line M through S3 and S4 (violet), "
        "fixes the slide and the turn: six rows, rank 6, one pose.",
        "Set task = 6-DOF and play: the tool comes to rest with all three points on their lines.",
        lambda loop, p: _done(loop, p, Task.SIX_DOF) and _on_their_lines(loop, 3),
        setup={},
        tries={"task": "6-DOF"},
    ),
    Step(
        "The singular configuration",
        "Turn L into a plane that holds both optical centres: then both cameras' planes are "
        "that one plane, and in each image L lies on the other camera's epipolar line of P1 "
        "(blue). The two rows of (58) measure the same thing: in that plane J has rank 1 "
        "(σ_min / σ_max in the readout and the plot falls to about 1e-7 with exact "
        "calibration; calibration errors blur it) and moving P1 within the plane is not "
        "observed.",
        "Set line_tilt_deg = 0 (the line folder) and play task 2-DOF: the image errors go to "
        "zero, yet P1 stops centimetres from L.",
        lambda loop, p: (
            p["line_tilt_deg"] == 0.0
            and _done(loop, p, Task.TWO_DOF)
            and loop.recorder.rows["sigma_ratio"][-1] < SINGULAR
            and loop.recorder.rows["P1_to_line_mm"][-1] > OFF_LINE_MM
        ),
        setup={},
        tries={"line_tilt_deg": 0.0, "task": "2-DOF"},
    ),
)
