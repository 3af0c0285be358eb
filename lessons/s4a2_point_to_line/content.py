"""Lesson 4a-point-to-line, its words: parameters, equations and guided steps (tutorial
IV-A, eqs 29-31)."""

from __future__ import annotations

import numpy as np

from app.control.endpoint import Endpoint
from app.course.lesson import Equation, Param, Step
from app.course.runs.point_to_line import Points
from app.course.runs.station import calibration_params

ID = "4a-point-to-line"
MOTION_GROUP = "added motions (free or not)"

PARAMS = (
    Param.choice(
        "points",
        Points.ONE,
        help="one point: the rod's tip to the line (29); two points: the whole rod onto the "
        "line (30)-(31)",
        live=False,
    ),
    Param.choice(
        "endpoint",
        Endpoint.EOL,
        help="EOL: the rod's points from the robot model; ECL: the fixed camera sees them too",
        live=False,
    ),
    Param.float(
        "gain", 10.0, low=0.0, high=60.0, step=0.5, unit="1/(m² s)",
        help="k (k2 in eq 31) on E_pl; the distance decays at the rate k |S2 - S1|^2 = 0.16 k",
    ),
    Param.float(
        "rotation_gain", 1.5, low=0.0, high=10.0, step=0.1, unit="1/s",
        help="k1 of the rotation (30), two points",
    ),
    Param.float(
        "slide_mm_s", 0.0, low=-50.0, high=50.0, step=1.0, unit="mm/s", group=MOTION_GROUP,
        help="added motion along the line (free)",
    ),
    Param.float(
        "spin_deg_s", 0.0, low=-60.0, high=60.0, step=1.0, unit="deg/s", group=MOTION_GROUP,
        help="added turn about the line through the tool point(s) (free)",
    ),
    Param.float(
        "push_mm_s", 0.0, low=-50.0, high=50.0, step=1.0, unit="mm/s", group=MOTION_GROUP,
        help="added motion across the line (constrained: the law resists it)",
    ),
    *calibration_params("fixed camera pose in the world"),
    Param.float(
        "tolerance_mm", 0.1, low=0.01, high=20.0, step=0.01, unit="mm",
        help="on the line when every tool point the controller sees is closer than this",
    ),
    Param.float(
        "max_time_s", 20.0, low=1.0, high=120.0, step=1.0, unit="s",
        help="the run gives up (or, with an added motion, ends) after this",
    ),
)  # fmt: skip

EQUATIONS = (
    Equation(
        "29",
        r"E_{pl}(x_e; S_1, S_2, {}^{e}P) = (S_2 - S_1) \times \left((x_e({}^{e}P) "
        r"- S_1) \times (S_2 - S_1)\right)",
        "the point-to-line error: |S2 − S1|² times the perpendicular from the line to P (degree 2)",
    ),
    Equation(
        "29, law",
        r"u = -k\, A(\hat x_e({}^{e}P))^{+}\, E_{pl}(\hat x_e; \hat S_1, "
        r"\hat S_2, {}^{e}P)",
        "one point: P moves along the perpendicular",
    ),
    Equation(
        "29, two points",
        r"E_{ppl} = \begin{bmatrix} E_{pl}(x_e; S_1, S_2, {}^{e}P_1) \\ "
        r"E_{pl}(x_e; S_1, S_2, {}^{e}P_2) \end{bmatrix}",
        "two points on the line: a constraint of degree 4",
    ),
    Equation(
        "30",
        r"k = \overline{(S_2 - S_1)} \times \overline{R_e({}^{e}P_2 - {}^{e}P_1)},"
        r" \qquad \Omega = -k_1 k",
        "turn the rod parallel to the line (the bar: a unit vector)",
    ),
    Equation(
        "31",
        r"T = -k_2\, E_{pl}(\hat x_e; S_1, S_2, {}^{e}P_1) - \Omega \times \hat "
        r"x_e({}^{e}P_1)",
        "take P1 to the line, cancelling what the rotation does to it (12)",
    ),
)


def _on_line(loop, p) -> bool:
    error_mm = loop.last("error_mm")
    return error_mm is not None and error_mm < p["tolerance_mm"]


def _stayed_on_line(loop, p) -> bool:
    """On the line now, and the error has stayed below the tolerance since it first got
    there (what a free motion along the line leaves)."""
    error = loop.column("error_mm")
    reached = np.flatnonzero(error < p["tolerance_mm"])
    return bool(reached.size and np.all(error[reached[0] :] < p["tolerance_mm"]))


def _held_by_push(loop, p) -> bool:
    """The tip's distance has settled within 5 % of push / (k L^2) (and is not ~0)."""
    if loop.samples < 10 or loop.rate() <= 0:
        return False
    expected = abs(p["push_mm_s"]) / loop.rate()  # [mm]: (mm/s) / (1/s)
    return expected > 0.5 and abs(loop.last("d1_mm") - expected) < 0.05 * expected


STEPS = (
    Step(
        "A point to a line (29)",
        "Now the goal is not a point but a **line** through two stationing points S1 and S2 "
        "(green). The error (29) is E_pl = (S2 − S1) × ((P − S1) × (S2 − S1)): the "
        "perpendicular from the line to P, times |S2 − S1|². Zero anywhere on the line. The "
        "law u = −k A(P)⁺ E_pl moves the rod's tip P1 straight down that perpendicular.",
        "Press Play: the tip goes to the line along the shortest path (black arrow).",
        lambda loop, p: p["points"] == Points.ONE and loop.converged,
        setup={},
        tries={},
    ),
    Step(
        "Degree 2: what the line leaves free",
        "E_pl is a 3-vector, but the readout shows its Jacobian has **rank 2**: moving "
        "along the line changes nothing, nor does any turn about P1. The blue arrows show "
        "the slide and one such turn. Add a slide to the command and the tip travels along "
        "the line with its error still zero.",
        "Set slide_mm_s = 20 and play: once on the line, the tip slides along it (the "
        "readout counts the millimetres) and the error stays below the tolerance.",
        lambda loop, p: (
            p["slide_mm_s"] != 0 and _stayed_on_line(loop, p) and abs(loop.free_travel()[0]) > 30.0
        ),
        setup={},
        tries={"slide_mm_s": 20.0},
    ),
    Step(
        "Two points: the rod onto the line (30)-(31)",
        "Put both ends of the rod on the line: E_ppl stacks two E_pl (degree 4). The "
        "tutorial splits the screw: the rotation Ω = −k1 k (30) turns the rod parallel to "
        "the line (k is the cross product of the two unit directions), and the translation "
        "(31) takes P1 to the line while cancelling the motion the rotation gives P1 "
        "(− Ω × P1).",
        "Set slide_mm_s = 0, points = two points and play: the rod turns and lands on the "
        "line; the angle plot goes to zero.",
        lambda loop, p: p["points"] == Points.TWO and loop.converged,
        setup={},
        tries={"slide_mm_s": 0.0, "points": "two"},
    ),
    Step(
        "Degree 4: slide along, turn about",
        "Two points on a line fix 4 of the 6 degrees of freedom: the Jacobian has rank 4. "
        "The rod can still slide along the line and turn about it, like a bead on a wire — "
        "the two blue motions.",
        "Set spin_deg_s = 30 (and slide_mm_s = 10 if you like) and play: on the line the "
        "hand keeps turning about the rod while the distances stay at zero.",
        lambda loop, p: (
            p["points"] == Points.TWO
            and p["spin_deg_s"] != 0
            and _stayed_on_line(loop, p)
            and abs(loop.free_travel()[1]) > 30.0
        ),
        setup={"points": Points.TWO},
        tries={"spin_deg_s": 30.0},
    ),
    Step(
        "A constrained direction resists",
        "Push across the line instead. The law fights the push: the tip settles where the "
        "correction −k E_pl balances it, at push / (k |S2 − S1|²) from the line (readout).",
        "Set spin_deg_s = 0, push_mm_s = 10 and play: the distance levels off near 6 mm at "
        "k = 10; double the gain and it halves.",
        lambda loop, p: p["push_mm_s"] != 0 and _held_by_push(loop, p),
        setup={"points": Points.TWO},
        tries={"spin_deg_s": 0.0, "push_mm_s": 10.0},
    ),
    Step(
        "EOL or ECL",
        "The stationing points come through the fixed camera's believed pose, the rod's "
        "points through the robot model (EOL). Give the camera a pose error: the line moves "
        "(red) and the rod lands on the wrong line. With ECL the camera sees the rod too: "
        "E_pl of points all seen by one camera is only rotated by its pose, so the rod lands "
        "on the true line.",
        "Set push_mm_s = 0, camera_error_mm = 20 and play (the true distance ends far from "
        "zero); then endpoint = ECL.",
        lambda loop, p: (
            p["endpoint"] == Endpoint.ECL
            and p["camera_error_mm"] >= 5
            and loop.converged
            and loop.last("true_mm") < 0.5
        ),
        setup={"points": Points.TWO},
        tries={"push_mm_s": 0.0, "camera_error_mm": 20.0, "endpoint": "ECL"},
    ),
)
