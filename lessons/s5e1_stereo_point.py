"""Lesson 5e-stereo-point: two fixed cameras servo a point to a point (tutorial V-E-1, eq 56).

A point on the tool is seen by a verging stereo rig. Each camera's point Jacobian (47), carried
into the base frame by the screw transformation of that camera, stacks into the 4x6 Jacobian
of the error (56), e_pp = f - f_d: rank 3, since a point has three degrees of freedom. The law
u = -K J^+ e_pp = K J^+ (f_d - f) drives the point to its goal with all four coordinates or
with three (one v dropped): the fourth is redundant, tied to the others by the epipolar
constraint. f_d is taught by showing (the pixels of the stationing point S), so calibration
errors bend the path but do not move the end; latency makes the sampled loop oscillate.

The loop is :class:`app.sim.stereo_point_loop.StereoPointServo` (the pipeline's stereo
stages), on the ideal device (a point moved exactly) or the Panda holding the point at its
fingertips. Image-plane coordinates (u, v) are metres (focal ``lambda``); pixels only in the
images.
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
    borrow_param,
)
from app.course.runs.ibvs import PARAMS as IBVS_PARAMS
from app.course.runs.stereo import (
    CALIBRATION_PARAMS,
    MEASUREMENT_PARAMS,
    believed_rig,
    calibration_off,
)
from app.course.views.stereo import PointServoView
from app.estimation.stereo import triangulate_rig
from app.robot.devices import IdealDevice, PandaArm, Robot
from app.sim.pipeline import LoopSettings
from app.sim.stages.stereo import StereoCell, panda_holding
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
HAND_DOWN = np.diag([1.0, -1.0, -1.0])  # the Panda's hand pointing down (its z along -z)
TOLERANCE_M = 1e-4  # converged when the 3D error is below 0.1 mm
PERIOD_S = 0.04  # [s] a 25 Hz camera
RUN_STEPS = 300  # what a headless run (`vservo run`) takes at most
MAX_STEPS = 100_000  # the browser's run goes on until it stops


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
    borrow_param(IBVS_PARAMS, "robot", default=Robot.IDEAL,
                 help="what holds the tool point: an ideal device that moves it exactly, or "
                 "the Panda, between its fingertips (resolved rate, joint limits)"),
    borrow_param(IBVS_PARAMS, "delay_frames", group="the loop"),
    *MEASUREMENT_PARAMS,
    *CALIBRATION_PARAMS,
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


def make_cell(params) -> StereoCell:
    """The true world: the rig, and the device holding the tool point at START."""
    if params["robot"] == Robot.PANDA:
        tcp = PandaArm().point_in_hand("panda_hand_tcp")
        return StereoCell(panda_holding(tcp, START, HAND_DOWN), make_rig(), tcp[None])
    return StereoCell(IdealDevice(geo.make_pose(None, START)), make_rig(), np.zeros((1, 3)))


def build(params) -> StereoPointServo:
    cell = make_cell(params)
    settings = LoopSettings(period=PERIOD_S, max_steps=MAX_STEPS)
    loop = StereoPointServo(cell, believed_rig(cell.rig, params), _goal(params), params["gain"],
                            FEATURE_ROWS[params["features"]], TOLERANCE_M, settings, RUN_STEPS,
                            params["seed"], {"params": dict(params)}, PointServoView())  # fmt: skip
    if not all(np.all(np.isfinite(q)) for q in loop.goal_px):
        raise ParamError(f"the goal point {loop.goal.tolist()} m is outside a camera's image")
    configure(loop, params)
    return loop


def configure(loop: StereoPointServo, params) -> None:
    loop.law.gain, loop.law.rows = params["gain"], FEATURE_ROWS[params["features"]]
    loop.settings.take(params)  # delay_frames, noise_px
    loop.believed = believed_rig(loop.rig, params)
    loop.meta["params"] = dict(params)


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
        lambda loop, p: (
            p["features"] == Features.ALL_4 and loop.converged and _error_3d_m(loop) < TOLERANCE_M
        ),
        setup={},
        tries={"features": "all 4"},
    ),
    Step(
        "The epipolar line",
        "The fourth coordinate is not free: camera 2 must see the point on the **epipolar "
        "line** of camera 1's measurement (blue). x2ᵀ E x1 = 0, and the readout shows it "
        "stays at rounding level all the way.",
        "Set goal_z = 0.5 (m) and play (speed x0.25 to watch it): in camera 2 the green dot "
        "rides the blue line, which "
        "turns as the point moves; when the point arrives, the red ring sits on it too.",
        lambda loop, p: (
            abs(p["goal_z"] - 0.38) > 1e-9
            and loop.converged
            and np.abs(loop.recorder.rows["epipolar"]).max() < EPIPOLAR_ROUNDING
        ),
        setup={},
        tries={"goal_z": 0.5},
    ),
    Step(
        "Drop one v",
        "Since v2 follows from u1, v1, u2, a 3x3 law on those three alone is square and "
        "invertible, and drives the point to the same goal.",
        "Set features = drop one v and play: the point converges as before.",
        lambda loop, p: (
            p["features"] == Features.DROP_ONE_V
            and loop.converged
            and _error_3d_m(loop) < TOLERANCE_M
        ),
        setup={},
        tries={"features": "drop one v"},
    ),
    Step(
        "An arm holds the point",
        "The law asks for a velocity of the point, a screw [u; 0] about it in base axes. The "
        "ideal device moves the point exactly by it; the Panda holds the point between its "
        "fingertips and resolves the screw into joint velocities at its own rate (Fig. 4's "
        "look-and-move).",
        "Set robot = panda (it resets the run) and play: the arm carries the point to the "
        "goal as the ideal device did.",
        lambda loop, p: p["robot"] == Robot.PANDA and loop.converged,
        setup={},
        tries={"robot": "panda"},
    ),
    Step(
        "Believed cameras",
        "The law sees the cameras through their calibration: image coordinates through the "
        "believed intrinsics, depths from the point triangulated (36) through the believed "
        "poses. Calibration errors enter J, not the goal: f_d is the image of S itself, "
        "measured. When f = f_d the point is at S, whatever the believed cameras think; the "
        "readout shows how far from the point they triangulate it.",
        "Open the calibration errors folder, set a 10 % focal error and a 3° camera rotation, "
        "then Reset and Play: the point still ends on S, while the triangulation is "
        "centimetres off.",
        lambda loop, p: (
            calibration_off(p)
            and loop.converged
            and _error_3d_m(loop) < TOLERANCE_M
            and _triangulated_off_m(loop) > CENTIMETRES_M
        ),
        setup={},
        tries={"focal_error_pct": 10.0, "camera_rotation_error_deg": 3.0},
    ),
    Step(
        "Delay and gain",
        "With d samples of latency the sampled loop is e[k+1] = e[k] − K T e[k−d] (Section "
        "VII): the point keeps moving on commands computed from old images. Past a bound on "
        "K T (0.285 for d = 5, K = 7.1 1/s at T = 40 ms) the error swings with growing "
        "amplitude; below it, the swings die.",
        "Set delay_frames = 5 and gain = 4: the point overshoots the ring and swings back "
        "before it settles (the 3D error plot dips and rises). At gain = 8, past the bound, "
        "the first swing already throws the point out of the images.",
        lambda loop, p: p["delay_frames"] >= 2 and _error_rose(loop) and loop.converged,
        setup={},
        tries={"delay_frames": 5, "gain": 4.0},
    ),
)


EPIPOLAR_ROUNDING = 1e-12  # step 2: x2^T E x1 stays at rounding level along the run
CENTIMETRES_M = 0.01  # step 5: the believed cameras triangulate the point this far off [m]


def _error_3d_m(loop) -> float:
    """|P - S| now [m]."""
    return float(np.linalg.norm(loop.P - loop.goal))


def _triangulated_off_m(loop) -> float:
    """How far the believed cameras triangulate the point (36) from where it is [m]."""
    px = [cam.measure(loop.P[None], 0.0, None) for cam in loop.rig.cameras]
    return float(np.linalg.norm(triangulate_rig(loop.believed, px).points_a[0] - loop.P))


def _error_rose(loop) -> bool:
    """The 3D error grew by more than 0.1 mm from one sample to the next."""
    e = np.asarray(loop.recorder.rows["error_3d_m"], dtype=float)
    return e.size > 2 and bool(np.any(np.diff(e) > 1e-4))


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
    run = max(float(np.max(np.abs(trace.epipolar))) for trace in runs)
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
        loop = build(LESSON.resolve({"features": features}))
        err = loop.run().error_3d_m[-1]
        key = features.value.replace(" ", "-")
        claims += [
            Claim.holds(f"{key}-converged", loop.converged),
            Claim.below(f"{key}-error-m", err, TOLERANCE_M),
        ]
        parts.append(f"{features}: {err * 1e3:.4f} mm at t = {loop.t:.2f} s")
    return CheckResult.of("; ".join(parts), *claims)


ERRORS_SET = dict(focal_error_pct=10.0, principal_point_error_px=15.0,
                  camera_rotation_error_deg=3.0, camera_position_error_mm=30.0)  # fmt: skip


def check_calibration() -> CheckResult:
    """With wrong focal lengths, principal points and camera poses the point still reaches S:
    f_d is S's measured image, so f = f_d only at S. The believed cameras triangulate S
    centimetres off, and at the end they triangulate the point exactly there: the error the
    believed cameras predict is in their reconstruction, not in the servo's end."""
    loop = build(LESSON.resolve(ERRORS_SET))
    trace = loop.run()
    S_hat = triangulate_rig(loop.believed, loop.goal_px).points_a[0]
    P_hat = triangulate_rig(loop.believed, [c.measure(loop.P[None]) for c in loop.rig.cameras])
    off_mm = 1e3 * float(np.linalg.norm(S_hat - loop.goal))
    end_mm = 1e3 * float(np.linalg.norm(P_hat.points_a[0] - S_hat))
    err, image = float(trace.error_3d_m[-1]), float(trace.error_image_m[-1])
    return CheckResult.of(
        f"10 % focal, 15 px, 3°, 30 mm: {err * 1e3:.4f} mm from S at t = {loop.t:.2f} s, image "
        f"error {image * 1e6:.2f} µm; the believed cameras put S {off_mm:.1f} mm off, and the "
        f"point at the end {end_mm:.3f} mm from there",
        Claim.holds("converged", loop.converged),
        Claim.below("error-m", err, TOLERANCE_M),
        Claim.below("image-error-m", image, 1e-5),
        Claim.above("triangulated-S-off-mm", off_mm, 10.0),
        Claim.below("triangulated-end-at-S-hat-mm", end_mm, 0.5),
    )


DELAY_FRAMES = 5  # the check's latency [samples]
NEAR_GOAL = {"goal_x": 0.43, "goal_y": 0.12, "goal_z": 0.55}  # 1 cm from START: linear regime


def dominant_root(gain_T: float, delay: int) -> complex:
    """The root of largest modulus of z^(d+1) - z^d + K T = 0: the sampled loop
    e[k+1] = e[k] - K T e[k-d] of a point moved by its velocity command, d samples late."""
    coefficients = np.zeros(delay + 2)
    coefficients[:2], coefficients[-1] = (1.0, -1.0), gain_T
    r = np.roots(coefficients)
    return complex(r[np.argmax(np.abs(r))])


def gain_T_bound(delay: int) -> float:
    """The largest K T for which every root of :func:`dominant_root`'s polynomial is inside
    the unit circle (bisection)."""
    low, high = 0.0, 2.0
    for _ in range(60):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if abs(dominant_root(mid, delay)) < 1.0 else (low, mid)
    return low


def _swings(gain: float) -> tuple[float, float]:
    """(growth of the 3D error's swings per sample, their period [samples]) of a run with
    DELAY_FRAMES of latency to the near goal, not stopped at a zero crossing."""
    params = LESSON.resolve({**NEAR_GOAL, "delay_frames": DELAY_FRAMES, "gain": gain})
    loop = build(params)
    loop.settings.stop_on_convergence = False
    e = loop.run().error_3d_m
    peaks = [i for i in range(20, len(e) - 1) if e[i - 1] <= e[i] >= e[i + 1]]
    if len(peaks) < 3:
        return float("nan"), float("nan")
    slope = np.polyfit(peaks, np.log(e[peaks]), 1)[0]
    return float(np.exp(slope)), float(2.0 * np.mean(np.diff(peaks)))  # |e| peaks twice a period


def check_delay() -> CheckResult:
    """d samples of latency: the error's swings grow or die by the modulus of the dominant root
    of z^(d+1) - z^d + K T, with its period, just below and just above the bound on K T."""
    bound = gain_T_bound(DELAY_FRAMES)
    parts = [f"d = {DELAY_FRAMES}: K T < {bound:.4f} (K < {bound / PERIOD_S:.2f} 1/s)"]
    claims = []
    for key, fraction in (("below", 0.9), ("above", 1.1)):
        gain = fraction * bound / PERIOD_S
        z = dominant_root(gain * PERIOD_S, DELAY_FRAMES)
        period = 2.0 * np.pi / abs(np.angle(z))
        growth, measured = _swings(gain)
        parts.append(f"{fraction:g} of it: swings x{growth:.4f} per sample every {measured:.1f} "
                     f"(root: x{abs(z):.4f}, every {period:.1f})")  # fmt: skip
        claims += [
            Claim.below("below-decays", growth, 1.0)
            if key == "below"
            else Claim.above("above-grows", growth, 1.0),
            Claim.within(f"{key}-growth", growth, abs(z), 0.002),
            Claim.within(f"{key}-period-samples", measured, period, 1.0),
        ]
    return CheckResult.of("; ".join(parts), *claims)


CHECKS = (
    Check("stacked-rank-3", "the stacked 4x6 Jacobian has rank 3 (its fourth singular value at "
          "rounding level), its 4x3 translation block rank 3", check_rank),
    Check("epipolar", "true projections and the servoed pair satisfy the epipolar constraint",
          check_epipolar),
    Check("reduced-converges", "the full and the reduced (drop one v) controllers converge to "
          "below 0.1 mm", check_converges),
    Check("calibration-free-goal", "with calibration errors the point still reaches S, while "
          "the believed cameras triangulate it where they put S, centimetres off",
          check_calibration),
    Check("delay-gain-bound", "with d samples of latency the error swings die or grow by the "
          "dominant root of z^(d+1) - z^d + K T, below and above its bound on K T",
          check_delay),
)  # fmt: skip

LESSON = Lesson(
    id=ID,
    section="V-E-1",
    title="Stereo point to point",
    summary="Two fixed cameras see a point on the tool: the stacked 4x6 Jacobian has rank 3, "
    "the epipolar constraint ties the four coordinates, and three of them suffice; the goal "
    "survives calibration errors, and latency bounds the gain.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((1.9, -1.3, 1.4), (0.6, 0.0, 0.5)),
)
