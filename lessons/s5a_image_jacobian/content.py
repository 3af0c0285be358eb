"""Lesson 5a's text: its parameters, the equations it covers and its guided steps."""

from __future__ import annotations

from app.course.lesson import Equation, Param, Step
from lessons.s5a_image_jacobian.model import EXTRA_OFFSETS, INTRINSICS, Column, Motion, measure

PARAMS = (
    Param.float(
        "u_px",
        400.0,
        low=0.0,
        high=float(INTRINSICS.resolution_px[0] - 1),
        step=1.0,
        unit="px",
        help="the point's image column (pixels from the left)",
    ),
    Param.float(
        "v_px",
        200.0,
        low=0.0,
        high=float(INTRINSICS.resolution_px[1] - 1),
        step=1.0,
        unit="px",
        help="the point's image row (pixels from the top)",
    ),
    Param.float(
        "z_m",
        1.0,
        low=0.2,
        high=5.0,
        step=0.05,
        unit="m",
        help="the point's depth z in the camera frame (along the optical axis); the fields are "
        "drawn for a plane of points at this depth; the image point stays where it is",
    ),
    Param.choice(
        "motion",
        Motion.POINT,
        help="who moves: the point with screw (T, Omega) before a fixed camera (47), or the "
        "camera with screw v among static points (the negative of (47))",
    ),
    Param.choice(
        "column",
        Column.ALL,
        help="which column of the Jacobian to draw as a velocity field (all six: a 2 x 3 mosaic)",
    ),
    Param.int(
        "n_points",
        1,
        low=1,
        high=1 + len(EXTRA_OFFSETS),
        step=1,
        help="how many points k/2 are stacked into the Jacobian (48)",
    ),
)

EQUATIONS = (
    Equation(
        "37",
        r"\dot{f} = J_v(r)\,\dot{r}",
        "the image Jacobian maps the velocity of the task (a screw) to the feature velocity",
    ),
    Equation(
        "38",
        r"J_v(r) = \frac{\partial f}{\partial r}",
        "a k x m matrix: k features, m degrees of freedom of the task",
    ),
    Equation(
        "39",
        r"\dot{P} = \Omega \times P + T",
        "the velocity of a point P moving with screw (T, Omega), in the camera frame",
    ),
    Equation(
        "16",
        r"u = \frac{\lambda x}{z}, \qquad v = \frac{\lambda y}{z}",
        "perspective projection (u, v on the image plane, in metres)",
    ),
    Equation(
        "43",
        r"\dot{u} = \lambda \frac{z \dot{x} - x \dot{z}}{z^2}",
        "the quotient rule; with (40)-(42) it gives (44) and (46)",
    ),
    Equation(
        "47",
        r"\begin{bmatrix} \dot{u} \\ \dot{v} \end{bmatrix} = \begin{bmatrix} "
        r"\frac{\lambda}{z} & 0 & -\frac{u}{z} & -\frac{u v}{\lambda} & "
        r"\frac{\lambda^2 + u^2}{\lambda} & -v \\ 0 & \frac{\lambda}{z} & -\frac{v}{z} & "
        r"\frac{-\lambda^2 - v^2}{\lambda} & \frac{u v}{\lambda} & u \end{bmatrix}"
        r"\begin{bmatrix} T \\ \Omega \end{bmatrix}",
        "the Jacobian of one point moving with screw (T, Omega) before a fixed camera; a camera "
        "moving with screw v among static points: (T, Omega) = -v",
    ),
    Equation(
        "48",
        r"\begin{bmatrix} \dot{u}_1 \\ \dot{v}_1 \\ \vdots \\ \dot{u}_{k/2} \\ \dot{v}_{k/2} "
        r"\end{bmatrix} = \begin{bmatrix} J_1 \\ \vdots \\ J_{k/2} \end{bmatrix}"
        r"\begin{bmatrix} T \\ \Omega \end{bmatrix}",
        "k/2 points: stack their 2 x 6 Jacobians (47), each with its own depth z_i",
    ),
)

STEPS = (
    Step(
        "One point, twelve numbers",
        "The red dot is the image of the point P = (x, y, z). If P moves with a screw "
        "(T, Ω) — T in m/s, Ω in rad/s, in the camera frame — its image moves with "
        "(u̇, v̇) = J (T, Ω): **J is the 2 x 6 image Jacobian (47)**, shown in the readout. "
        "Its entries depend on where the point is in the image (u, v) and on its depth z.",
        "Set u_px = 560: the point is 240 px right of the centre, u = 2.4 mm; the Tz and "
        "rotation columns change, λ/z does not.",
        lambda loop, p: p["u_px"] >= 560 and measure(loop)["u_mm"] >= 2.4 - 1e-9,
        setup={},
        tries={"u_px": 560.0},
    ),
    Step(
        "Each column is a flow over the image",
        "Column j of J is what a unit motion along one degree of freedom does to an image "
        "point. Drawn at every point of the image, it is a **velocity field**. Tx and Ty "
        "shift the whole image; Tz contracts it toward the centre (the point moves away); "
        "wx and wy shift it with a bend at the edges; wz turns it about the centre.",
        "Set column = Tz and look at the field: arrows point to the image centre, longest at "
        "the edges (-u/z, -v/z).",
        lambda loop, p: p["column"] == Column.TZ,
        setup={},
        tries={"column": "Tz"},
    ),
    Step(
        "Translation needs depth",
        "The translation columns carry 1/z: the same 1 m/s moves a far point's image less. "
        "The rotation columns have no z at all. This is why IBVS needs an estimate of the "
        "depth of each point (Section V-F).",
        "Set column = all six and z_m = 2: the top row (T) of arrows halves, the bottom row "
        "(Ω) stays; J[u, Tx] = λ/z reads +4.000 mm per m and the rotation columns of J keep "
        "their values.",
        lambda loop, p: (
            p["column"] == Column.ALL
            and p["z_m"] >= 2.0
            and abs(measure(loop)["lambda_over_z"]) <= 0.004 + 1e-12
        ),
        setup={},
        tries={"column": "all six", "z_m": 2.0},
    ),
    Step(
        "Who moves? The sign",
        "Eq (47) is a **point moving** with screw (T, Ω) before a **fixed** camera. An "
        "eye-in-hand camera moving with screw v among static points sees each point move "
        "with (T, Ω) = -v: its Jacobian is **-(47)**. Use the wrong one as a camera "
        "velocity and the servo moves the wrong way.",
        "Set motion = camera: every arrow flips and every number of J changes sign.",
        lambda loop, p: p["motion"] == Motion.CAMERA and measure(loop)["lambda_over_z"] < 0.0,
        setup={},
        tries={"motion": "camera"},
    ),
    Step(
        "Stacking points (48)",
        "k/2 points give k equations: stack their 2 x 6 Jacobians, each with its own depth. "
        "One point gives rank 2 (four motions leave it still), two give rank 4, three "
        "points in general position give rank 6: every camera motion changes the image.",
        "Set n_points = 3: the readout's stack line says J is 6 x 6 with rank 6 (the "
        "matrix above stays the first point's 2 x 6).",
        lambda loop, p: p["n_points"] == 3 and measure(loop)["rank"] == 6,
        setup={},
        tries={"n_points": 3},
    ),
)
