"""Lesson 5c's text: its parameters, the equations it covers and its guided steps."""

from __future__ import annotations

import numpy as np

from app.course.lesson import Equation, Param, Step
from lessons.s5c_inverse_and_null_space.model import (
    B_NAMES,
    CAMERA,
    Vector,
    predicted_drift_px,
    solve,
)

PARAMS = (
    Param.int("n_points", 1, low=1, high=4, step=1, help="how many points are seen: k = "
              "2 n_points features against m = 6", group="features"),
    Param.float("spread", 0.2, low=0.02, high=0.35, step=0.01, help="how far the points sit "
                "from the image centre (normalised image coordinates u / lambda)",
                group="features"),
    Param.float("depth_m", 1.0, low=0.3, high=3.0, step=0.1, unit="m",
                help="depth z of the points", group="features"),
    Param.float("fdot_u_px", 20.0, low=-50.0, high=50.0, step=1.0, unit="px/s",
                help="requested image velocity of every point, u", group="image velocity f_dot"),
    Param.float("fdot_v_px", 0.0, low=-50.0, high=50.0, step=1.0, unit="px/s",
                help="requested image velocity of every point, v", group="image velocity f_dot"),
    Param.float("fdot_noise_px", 0.0, low=0.0, high=20.0, step=1.0, unit="px/s",
                help="a fixed random disagreement added to each feature velocity "
                "(inconsistent equations)", group="image velocity f_dot"),
    *(Param.float(name, 0.0, low=-1.0, high=1.0, step=0.05, help=f"component {i + 1} of the "
                  "free vector b of (49) (a screw: m/s for b1-b3, rad/s for b4-b6)",
                  group="free vector b")
      for i, name in enumerate(B_NAMES)),
    Param.choice("vector", Vector.NONE, help="move the camera along this null-space direction "
                 "of the first point (exact rigid motion, back and forth)",
                 group="null-space motion"),
    Param.float("amount", 0.5, low=0.0, high=1.0, step=0.05, unit="rad", help="how far the "
                "camera moves: |[T / z, Ω]| at the turning points", group="null-space motion"),
)  # fmt: skip

EQUATIONS = (
    Equation("47", r"\dot f = J_v \dot r, \quad J_v = \begin{bmatrix} \frac{\lambda}{z} & 0 & "
             r"-\frac{u}{z} & -\frac{uv}{\lambda} & \frac{\lambda^2 + u^2}{\lambda} & -v \\ 0 & "
             r"\frac{\lambda}{z} & -\frac{v}{z} & \frac{-\lambda^2 - v^2}{\lambda} & "
             r"\frac{uv}{\lambda} & u \end{bmatrix}", "one point (k/2 points stack, (48))"),
    Equation("49", r"\dot r = J_v^+ \dot f + (I - J_v^+ J_v)\, b",
             "the general least-squares solution, b free"),
    Equation("50", r"J_v^+ = (J_v^T J_v)^{-1} J_v^T", "k > m: least squares"),
    Equation("51", r"\dot r = J_v^+ \dot f", "k >= m: I - J+J = 0, b has no effect"),
    Equation("52", r"J_v^+ = J_v^T (J_v J_v^T)^{-1}", "k < m: the minimum-norm solution"),
    Equation("53", r"n_1 = \begin{bmatrix} u \\ v \\ \lambda \\ 0 \\ 0 \\ 0 \end{bmatrix}, "
             r"n_2 = \begin{bmatrix} 0 \\ 0 \\ 0 \\ u \\ v \\ \lambda \end{bmatrix}, "
             r"n_3 = \begin{bmatrix} uvz \\ -(u^2 + \lambda^2) z \\ \lambda v z \\ -\lambda^2 "
             r"\\ 0 \\ u \lambda \end{bmatrix}, "
             r"n_4 = \begin{bmatrix} \lambda s z \\ 0 \\ -u s z \\ uv\lambda \\ -(u^2 + "
             r"\lambda^2) \lambda \\ v \lambda^2 \end{bmatrix}, s = u^2 + v^2 + \lambda^2",
             "the null space of (47); n4 corrected: the tutorial prints -(u^2 + lambda^2) z "
             "and u lambda^2 for its last two entries, and J n4 is then not zero"),
)  # fmt: skip


def _moved(loop) -> bool:
    return loop.k - round(loop.state.get("t0", 0.0) / loop.settings.period) > 25


EXACT, NOT_EXACT = 1e-9, 1e-3  # [px/s] a residual |f_dot - J r_dot| that is zero, or is not
STILL_PX, LEFT_PX = 1e-9, 10.0  # [px] an image drift that is rounding, or leaves the ring
SEVERAL = 3.0  # step 8: the condition number drops at least this many times


def residual_px_s(p) -> float:
    """The largest per-point |f_dot - J r_dot| [px/s] of the readout (inf: no solution)."""
    out = solve(p)
    if "r_dot" not in out:
        return float("inf")
    residual = (out["f_dot"] - out["J"] @ out["r_dot"]).reshape(-1, 2)
    return float(np.linalg.norm(residual / np.asarray(CAMERA.pixel_size_m), axis=1).max())


def _speed(p) -> float:
    """|r_dot| of (49) (mixed units, as the readout)."""
    return float(np.linalg.norm(solve(p).get("r_dot", np.nan)))


def _drift_as_predicted(loop, p) -> bool:
    """Step 5's claim: the measured drift is the second-order prediction's size (within a
    factor 2: the third-order terms)."""
    predicted = predicted_drift_px(p)
    return predicted > 0 and 0.5 < loop.state["drift_px"] / predicted < 2.0


STEPS = (
    Step(
        "One point: k = 2 < m = 6",
        "One image point gives k = 2 features, the camera has m = 6 degrees of freedom. The "
        "equations f_dot = J ṙ have many solutions; (52) picks the **smallest** ṙ. The readout "
        "shows J's two singular values and the ṙ for the requested image velocity (green "
        "arrow); the red arrow, J ṙ, lies exactly on it.",
        "Set fdot_u_px = 40 and read ṙ: the residual stays 0.",
        lambda loop, p: p["n_points"] == 1 and p["fdot_u_px"] >= 40 and residual_px_s(p) < EXACT,
        setup={},
        tries={"fdot_u_px": 40.0},
    ),
    Step(
        "The free vector b, (49)",
        "Any ṙ + (I − J⁺J) b also solves the equations: I − J⁺J projects b onto the null space. "
        "It changes ṙ but not the image velocity.",
        "Set b1 = 0.5: ṙ changes, |ṙ| grows, the residual stays 0.",
        lambda loop, p: (
            p["n_points"] <= 2
            and any(p[n] != 0 for n in B_NAMES)
            and residual_px_s(p) < EXACT
            and _speed(p) > _speed({**p, **dict.fromkeys(B_NAMES, 0.0)})
        ),
        setup={},
        tries={"b1": 0.5},
    ),
    Step(
        "Moving along the null space, (53)",
        "For one point the null space is spanned by four vectors: n1 moves the camera along "
        "the projection ray, n2 turns it about the ray, n3 and n4 turn it about axes through "
        "the point. The camera moves exactly (an ideal device), the point's dot stays in its "
        "ring.",
        "Set vector = n3 and press Play: the camera swings round the point, the image point "
        "does not move (drift ~1e-12 px).",
        lambda loop, p: (
            p["n_points"] == 1
            and p["vector"] in (Vector.N1, Vector.N2, Vector.N3, Vector.N4)
            and _moved(loop)
            and loop.state["drift_px"] < STILL_PX
        ),
        setup={},
        tries={"vector": "n3"},
    ),
    Step(
        "A misprint in the tutorial",
        "The tutorial's fourth vector (53) has two wrong entries: -(u² + λ²) z where "
        "-(u² + λ²) λ belongs, and u λ² where v λ² belongs. The readout shows |J n| for both.",
        "Set vector = n4 printed and play: the point leaves its ring by many pixels. Then "
        "vector = n4: it stays.",
        lambda loop, p: (
            p["vector"] == Vector.N4_PRINTED and _moved(loop) and loop.state["drift_px"] > LEFT_PX
        ),
        setup={},
        tries={"vector": "n4 printed"},
    ),
    Step(
        "Still only to first order",
        "J n = 0 says the image does not move *at first order*. n1 to n4 alone keep the point "
        "exactly still, but a mix of a translation along the ray and a rotation drifts at "
        "second order: the drift grows with amount², as the readout predicts.",
        "Set vector = n1 + n3, play, then halve amount: the predicted drift falls to a "
        "quarter, the measured one to about a fifth (the third-order terms shrink faster).",
        lambda loop, p: (
            p["vector"] == Vector.N1_PLUS_N3 and _moved(loop) and _drift_as_predicted(loop, p)
        ),
        setup={},
        tries={"vector": "n1 + n3", "amount": 0.25},
    ),
    Step(
        "k = m: three points",
        "Three points give k = 6 = m: J is square and, away from singular configurations, "
        "J⁻¹ exists. Now b has no effect and there is no null space to move along.",
        "Set n_points = 3 and vector = none.",
        lambda loop, p: p["n_points"] == 3 and p["vector"] == Vector.NONE,
        setup={},
        tries={"n_points": 3, "vector": "none"},
    ),
    Step(
        "k > m: least squares, (50)",
        "Four points give k = 8 > 6 features: with noisy measurements the equations disagree. "
        "(50) gives the ṙ that minimises |f_dot − J ṙ|: the red arrows no longer match the "
        "green ones.",
        "Set n_points = 4 and fdot_noise_px = 10: the residual becomes non-zero, b does nothing.",
        lambda loop, p: (
            p["n_points"] == 4 and p["fdot_noise_px"] > 0 and residual_px_s(p) > NOT_EXACT
        ),
        setup={},
        tries={"n_points": 4, "fdot_noise_px": 10.0},
    ),
    Step(
        "Feddema: choose well-conditioned features",
        "The condition number says how much noise in f_dot is amplified in ṙ. Feddema chose "
        "the features that minimise it. Points close together make J nearly singular.",
        "With n_points = 3 set spread = 0.05 (condition number large), then spread = 0.3: it "
        "drops several times.",
        lambda loop, p: (
            p["n_points"] == 3
            and p["spread"] >= 0.3
            and solve({**p, "spread": 0.05})["cond"] > SEVERAL * solve(p)["cond"]
        ),
        setup={"n_points": 3},
        tries={"spread": 0.3},
    ),
)
