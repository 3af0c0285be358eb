"""Lesson 5e-stereo-point: two fixed cameras servo a point to a point (tutorial V-E-1, eq 56).

A point on the tool, moved by an ideal Cartesian motion (its velocity in the base frame), is
seen by a verging stereo rig. Each camera's point Jacobian (47), carried into the base frame
by the screw transformation of that camera, stacks into the 4x6 Jacobian of the error (56),
e_pp = f - f_d: rank 3, since a point has three degrees of freedom. The law
u = -K J^+ e_pp = K J^+ (f_d - f) drives the point to its goal with all four coordinates or
with three (one v dropped): the fourth is redundant, tied to the others by the epipolar
constraint.

Image-plane coordinates (u, v) are metres (focal ``lambda``); pixels only in the images.
"""

from __future__ import annotations

import numpy as np

from app.core import geometry as geo
from app.course.lesson import (
    Check,
    CheckResult,
    Choice,
    Claim,
    Equation,
    Lesson,
    Param,
    ParamError,
    Step,
)
from app.course.scene_loop import SceneLoop
from app.course.view import SCREW_COLUMNS, Frame, Plot, PointSet, Polyline, View, markdown_matrix
from app.course.views.stereo import rig_views
from app.course.views.stereo_images import point_goal_image
from app.imaging import palette
from app.sim.stereo_point_loop import (
    StereoPointServo,
    epipolar_residual,
    image_points,
    stacked_jacobian,
)
from app.world.stereo_rig import StereoRig

ID = "5e-stereo-point"
RIG_CENTRE = (1.3, 0.0, 0.8)  # [m] world
LOOKS_AT = (0.5, 0.0, 0.45)  # [m]
BASELINE_M = 0.4
START = np.array([0.42, 0.12, 0.55])  # [m] the tool point's start
TOLERANCE_M = 1e-4  # converged when the 3D error is below 0.1 mm
TRAIL = 300


class Features(Choice):
    """The image coordinates the law uses."""

    ALL_4 = "all 4"
    DROP_ONE_V = "drop one v"


FEATURE_ROWS = {Features.ALL_4: [0, 1, 2, 3], Features.DROP_ONE_V: [0, 1, 2]}  # of [u1, v1, u2, v2]

PARAMS = (
    Param.choice("features", Features.ALL_4, help="the image coordinates the law uses: u1, v1, "
                 "u2, v2 or only u1, v1, u2 (camera 2's v dropped)"),
    Param.float("gain", 2.0, low=0.1, high=10.0, step=0.1, unit="1/s",
                help="the gain K of u = K J^+ (f_d - f)"),
    *(Param.float(f"goal_{a}", d, low=lo, high=hi, step=0.01, unit="m",
                  help=f"the goal point's {a} in the base", live=False, group="goal point")
      for a, d, lo, hi in (("x", 0.55, 0.3, 0.8), ("y", -0.08, -0.3, 0.3),
                           ("z", 0.38, 0.2, 0.7))),
)  # fmt: skip

EQUATIONS = (
    Equation("47", r"\dot f_i = J_i \begin{bmatrix} T \\ \Omega \end{bmatrix}", "camera i's "
             "point Jacobian, screw in camera i's frame"),
    Equation("56", r"e_{pp}(f) = f - f_d, \quad f = \begin{bmatrix} u^l & v^l & u^r & v^r "
             r"\end{bmatrix}^T", "the stacked error: camera 1 is the left (l), camera 2 the "
             "right (r)"),
    Equation("V-E-1", r"J = \begin{bmatrix} J_1 M_1 \\ J_2 M_2 \end{bmatrix}", "(47) stacked "
             "in the base frame: M_i, the screw transformation base to camera i; 4x6 of rank 3"),
    Equation("V-E", r"u = -K J^{+} e_{pp}(f)", "the resolved-rate law on the stacked features"),
    Equation("epipolar", r"x_r^T E x_l = 0, \quad E = sk(t) R", "R, t: camera 1 in camera 2; "
             "x = [u/λ, v/λ, 1]"),
)  # fmt: skip


# --- the scene and the loop ------------------------------------------------------------------
def make_rig() -> StereoRig:
    return StereoRig.verging(RIG_CENTRE, LOOKS_AT, BASELINE_M)


def _goal(params) -> np.ndarray:
    return np.array([params["goal_x"], params["goal_y"], params["goal_z"]], dtype=float)


def _advance(loop: SceneLoop, dt: float) -> None:
    row, stop = loop.state["servo"].step(dt, loop.params["gain"],
                                         FEATURE_ROWS[loop.params["features"]])  # fmt: skip
    if row is not None:
        loop.record(**row)
    if stop is not None:
        loop.stop(stop)


def _draw(loop: SceneLoop) -> View:
    servo = loop.state["servo"]
    rig, P, goal = servo.rig, servo.P, servo.goal
    f, f_goal = image_points(rig, P), servo.f_goal
    trail = np.array([[r["x"], r["y"], r["z"]] for r in loop.rows[-TRAIL:]]).reshape(-1, 3)
    trail = np.vstack([servo.start[None], trail])
    images = [point_goal_image(rig, i, f, f_goal, trail) for i in range(2)]
    frusta, panels = rig_views(
        rig,
        images,
        [
            "camera 1: goal (red ring), point (green)",
            "camera 2: with camera 1's epipolar line (blue)",
        ],
    )
    err = float(np.linalg.norm(P - goal))
    if np.all(np.isfinite(f)):
        J6 = stacked_jacobian(rig, P)
        s6 = np.linalg.svd(J6, compute_uv=False)
        s3 = np.linalg.svd(J6[:, :3][FEATURE_ROWS[loop.params["features"]]], compute_uv=False)
        fmt = lambda s: ", ".join(f"{x:.3e}" for x in s)  # noqa: E731
        readout = (
            f"**the stacked Jacobian** (47 stacked), 4x6, base frame [u, v in m]:\n\n"
            f"{markdown_matrix(J6, 4, SCREW_COLUMNS)}\n\n"
            f"singular values: {fmt(s6)} — rank {int(np.sum(s6 > 1e-9 * s6[0]))}\n\n"
            f"the law's {'4' if loop.params['features'] == Features.ALL_4 else '3'}x3 translation "
            f"block: singular values {fmt(s3)}\n\n"
            f"**epipolar residual** x2ᵀ E x1 of the measured pair: "
            f"{epipolar_residual(rig, f):+.2e}\n\n"
            f"image error |f_d − f| = {np.linalg.norm(f_goal - f) * 1e6:.1f} µm, "
            f"3D error = {err * 1e3:.3f} mm"
        )
    else:
        readout = "**the point is outside a camera's image**: the stacked Jacobian is undefined."
    t = np.array([r["t"] for r in loop.rows])
    plots = [
        Plot(
            "3D error [mm] (log)",
            t,
            (("|P − P_goal|", np.array([max(r["error_3d_m"] * 1e3, 1e-9) for r in loop.rows])),),
            log_y=True,
        )
    ]
    return View(
        frames=[Frame("base", np.eye(4), 0.2, "0")],
        cameras=frusta,
        points=[PointSet("tool point", P[None], palette.TOOL_POINTS[0], 0.02),
                PointSet("goal point", goal[None], palette.TOOL_GOAL, 0.02)],
        lines=[Polyline("trail", trail, palette.TOOL_POINTS[0])] if len(trail) > 1 else [],
        images=panels,
        plots=plots,
        readout=readout,
        metric=f"3D error {err * 1e3:.3f} mm · features {loop.params['features']}",
    )  # fmt: skip


def build(params) -> SceneLoop:
    servo = StereoPointServo(make_rig(), START, _goal(params), TOLERANCE_M)
    if not np.all(np.isfinite(servo.f_goal)):
        raise ParamError(f"the goal point {servo.goal.tolist()} m is outside a camera's image")
    loop = SceneLoop(params, _draw, _advance, run_steps=300)
    loop.state["servo"] = servo
    return loop


def configure(loop: SceneLoop, params) -> None:
    loop.params.update(params)


# --- guided steps ----------------------------------------------------------------------------
STEPS = (
    Step(
        "Four numbers for three",
        "Two cameras each see the point at (u, v): four image coordinates for a point that "
        "has only three degrees of freedom. The readout shows the stacked 4x6 Jacobian of "
        "the error (56), e = f − f_d: three of its four singular values are non-zero, the "
        "fourth is at rounding level — **rank 3**.",
        "Press Play with features = all 4 and watch the point reach the red ring in both "
        "images (the 3D error falls below 0.1 mm).",
        lambda loop, p: p["features"] == Features.ALL_4 and loop.converged,
    ),
    Step(
        "The epipolar line",
        "The fourth coordinate is not free: camera 2 must see the point on the **epipolar "
        "line** of camera 1's measurement (blue). x2ᵀ E x1 = 0, and the readout shows it "
        "stays at rounding level all the way.",
        "Set goal_z = 0.5 (m) and play (speed x0.25 to watch it): in camera 2 the green dot "
        "rides the blue line, which "
        "turns as the point moves; when the point arrives, the red ring sits on it too.",
        lambda loop, p: abs(p["goal_z"] - 0.38) > 1e-9 and loop.k > 10,
    ),
    Step(
        "Drop one v",
        "Since v2 follows from u1, v1, u2, a 3x3 law on those three alone is square and "
        "invertible, and drives the point to the same goal.",
        "Set features = drop one v and play: the point converges as before.",
        lambda loop, p: p["features"] == Features.DROP_ONE_V and loop.converged,
    ),
)


# --- checks ----------------------------------------------------------------------------------
def check_rank() -> CheckResult:
    """The 4x6 stacked Jacobian has rank 3, its 4x3 translation block rank 3, and J6 matches a
    finite difference of the projections of the moved point."""
    rig, rng = make_rig(), np.random.default_rng(5)
    worst_ratio, worst_fd, min_s3 = 0.0, 0.0, np.inf
    h = 1e-6
    for _ in range(20):
        P = START + rng.uniform(-0.1, 0.1, 3)
        J6 = stacked_jacobian(rig, P)
        s = np.linalg.svd(J6, compute_uv=False)
        worst_ratio = max(worst_ratio, s[3] / s[2])
        min_s3 = min(min_s3, np.linalg.svd(J6[:, :3], compute_uv=False)[2] / s[0])
        xi = np.concatenate([rng.normal(size=3) * 0.1, rng.normal(size=3)])
        moved = [geo.transform_points(geo.exp_screw(xi, d), P[None])[0] for d in (h, -h)]
        fd = (image_points(rig, moved[0]) - image_points(rig, moved[1])) / (2 * h)
        worst_fd = max(worst_fd, np.abs(J6 @ xi - fd).max() / np.abs(fd).max())
    return CheckResult.of(
        f"20 points: s4/s3 <= {worst_ratio:.1e}, 4x3 block s3/s1 >= {min_s3:.1e}, J6 vs finite "
        f"difference {worst_fd:.1e}",
        Claim.below("rank-3", worst_ratio, 1e-10),
        Claim.above("translation-block-rank-3", min_s3, 1e-3),
        Claim.below("finite-difference", worst_fd, 1e-6),
    )


def check_epipolar() -> CheckResult:
    """True projections satisfy x2^T E x1 = 0; a point moved along camera 2's v does not;
    the servoed pair stays on the epipolar manifold."""
    rig, rng = make_rig(), np.random.default_rng(6)
    worst = max(abs(epipolar_residual(rig, image_points(rig, START + rng.uniform(-0.1, 0.1, 3))))
                for _ in range(50))  # fmt: skip
    off = image_points(rig, START) + np.array([0.0, 0.0, 0.0, 1e-4])  # 10 px off in v2
    off_res = abs(epipolar_residual(rig, off))
    runs = [build(LESSON.resolve({"features": k})).run() for k in Features]
    run = max(abs(r["epipolar"]) for loop in runs for r in loop.rows)
    return CheckResult.of(
        f"50 true pairs |x2ᵀEx1| <= {worst:.1e}, along both runs <= {run:.1e}; 10 px off in "
        f"v2: {off_res:.1e}",
        Claim.below("true-pairs", worst, 1e-12),
        Claim.below("along-the-runs", run, 1e-12),
        Claim.above("off-the-line", off_res, 1e-3),
    )


def check_converges() -> CheckResult:
    parts, claims = [], []
    for features in Features:
        loop = build(LESSON.resolve({"features": features})).run()
        err = loop.rows[-1]["error_3d_m"]
        key = features.value.replace(" ", "-")
        claims += [
            Claim.holds(f"{key}-converged", loop.converged),
            Claim.below(f"{key}-error-m", err, TOLERANCE_M),
        ]
        parts.append(f"{features}: {err * 1e3:.4f} mm at t = {loop.t:.2f} s")
    return CheckResult.of("; ".join(parts), *claims)


CHECKS = (
    Check("stacked-rank-3", "the stacked 4x6 Jacobian has rank 3 (its fourth singular value at "
          "rounding level), its 4x3 translation block rank 3", check_rank),
    Check("epipolar", "true projections and the servoed pair satisfy the epipolar constraint",
          check_epipolar),
    Check("reduced-converges", "the full and the reduced (drop one v) controllers converge to "
          "below 0.1 mm", check_converges),
)  # fmt: skip

LESSON = Lesson(
    id=ID,
    section="V-E-1",
    title="Stereo point to point",
    summary="Two fixed cameras see a point on the tool: the stacked 4x6 Jacobian has rank 3, "
    "the epipolar constraint ties the four coordinates, and three of them suffice.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((1.9, -1.3, 1.4), (0.6, 0.0, 0.5)),
)
