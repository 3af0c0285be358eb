"""Lesson 2b-velocity: the velocity screw and the velocity of points (tutorial II-B, eqs 9-15).

The student sets a screw [T; Omega] in the base frame or in the end-effector frame and plays:
the hand moves with it (the Panda by resolved rate, or the ideal device exactly) and arrows
show the velocity (12) of points rigidly attached to the hand. The readout shows A(P) (14)
for a chosen point and the same screw in both frames (the screw transform).
"""

from __future__ import annotations

import numpy as np

from app.core import geometry as geo
from app.course.lesson import Check, CheckResult, Choice, Claim, Equation, Lesson, Param, Step
from app.course.scene_loop import SceneLoop
from app.course.view import (
    SCREW_COLUMNS,
    ArrowSet,
    Frame,
    Plot,
    PointSet,
    Polyline,
    View,
    markdown_matrix,
)
from app.imaging import palette
from app.robot.devices import T_EE_CAM_DEFAULT, IdealDevice, PandaArm, panda_home_T_world_ee

ID = "2b-velocity"
TRAIL_SAMPLES = 400  # the chosen point's path drawn behind it
PLOT_SAMPLES = 300


class ScrewFrame(Choice):
    """The frame the sliders' screw is expressed in."""

    BASE = "base"  # rotation about the base origin
    END_EFFECTOR = "end-effector"  # rotation about the hand


class HandPoint(Choice):
    """The point whose A(P) the readout shows."""

    FINGERTIP = "fingertip"
    CAMERA = "camera"
    HAND_ORIGIN = "hand origin"


class Robot(Choice):
    """What moves the hand."""

    PANDA = "panda"  # resolved rate, with joint limits
    IDEAL = "ideal"  # the exact rigid motion


# Points rigidly attached to the hand, in end-effector coordinates [m].
RING = [(0.08 * np.cos(a), 0.08 * np.sin(a), 0.05) for a in np.linspace(0, 2 * np.pi, 7)[:-1]]
POINTS_E = {
    HandPoint.FINGERTIP: (0.0, 0.0, 0.105),
    HandPoint.CAMERA: tuple(T_EE_CAM_DEFAULT[:3, 3]),
    HandPoint.HAND_ORIGIN: (0.0, 0.0, 0.0),
}
ALL_POINTS_E = np.array(list(POINTS_E.values()) + RING)

SCREW = ("Tx", "Ty", "Tz", "wx", "wy", "wz")
_SCREW_GROUP = "velocity screw [T; Ω]"
PARAMS = (
    *(
        Param.float(name, 0.0, low=-0.2, high=0.2, step=0.01, unit="m/s",
                    help=f"translational velocity {name[1]}", group=_SCREW_GROUP)
        for name in SCREW[:3]
    ),
    *(
        Param.float(name, 0.0, low=-60.0, high=60.0, step=1.0, unit="deg/s",
                    help=f"angular velocity about {name[1]}", group=_SCREW_GROUP)
        for name in SCREW[3:]
    ),
    Param.choice("frame", ScrewFrame.BASE, help="the frame the screw is expressed in: the "
                 "base (rotation about the base origin) or the end-effector (about the hand)"),
    Param.choice("point", HandPoint.FINGERTIP, help="the point whose A(P) the readout shows"),
    Param.float("arrow_scale", 2.0, low=0.1, high=5.0, step=0.1, unit="s",
                help="drawn arrow length per unit velocity"),
    Param.choice("robot", Robot.PANDA, help="what moves the hand: the Panda (resolved rate, "
                 "with joint limits) or the ideal device (exact rigid motion)", live=False),
)  # fmt: skip

EQUATIONS = (
    Equation("9-11", r"\dot x = z\omega_y - y\omega_z + T_x,\quad \dot y = x\omega_z - z\omega_x"
             r" + T_y,\quad \dot z = y\omega_x - x\omega_y + T_z", "a point on the moving body"),
    Equation("12", r"\dot P = \Omega \times P + T", "the same, as vectors"),
    Equation("13", r"\dot P = -sk(P)\,\Omega + T, \quad sk(P) = \begin{bmatrix} 0 & -z & y \\ "
             r"z & 0 & -x \\ -y & x & 0 \end{bmatrix}", "the cross product as a matrix"),
    Equation("14", r"\dot P = A(P)\,\dot r, \quad A(P) = \begin{bmatrix} I_3 & -sk(P) "
             r"\end{bmatrix}, \quad \dot r = \begin{bmatrix} T \\ \Omega \end{bmatrix}",
             "the velocity screw acting on a point"),
    Equation("15", r"\dot P = A(x_e({}^{e}P))\,\dot r", "a point given in end-effector "
             "coordinates"),
    Equation("II-B", r"\dot r = \begin{bmatrix} R_e\,{}^{e}T - R_e\,{}^{e}\Omega \times t_e \\ "
             r"R_e\,{}^{e}\Omega \end{bmatrix}", "an end-effector screw in base coordinates"),
)  # fmt: skip


# --- the motion ------------------------------------------------------------------------------
def screw_from(params) -> np.ndarray:
    """The screw of the sliders [m/s, rad/s], in the frame ``params['frame']``."""
    v = np.array([params[n] for n in SCREW], dtype=float)
    v[3:] = np.radians(v[3:])
    return v


def base_screw(params, T_world_ee: np.ndarray) -> np.ndarray:
    """The sliders' screw in base coordinates (rotation about the base origin)."""
    screw = screw_from(params)
    return screw if params["frame"] == ScrewFrame.BASE else geo.screw_transform(T_world_ee, screw)


def point_velocities(screw_base: np.ndarray, P_world: np.ndarray) -> np.ndarray:
    """(12): the velocity [m/s] of points (N,3) [m] moving with the base-frame screw."""
    return np.cross(screw_base[3:], P_world) + screw_base[:3]


def _advance(loop: SceneLoop, dt: float) -> None:
    """Hold the screw for ``dt``: re-expressed in the hand's frame at every sub-step.

    (Applying the base-frame screw as ``T^-1 exp(xi dt) T`` with the current T instead would
    triple T's rounding error at every step: R R^T = I + d becomes I + 3d.)
    """
    device = loop.state["device"]
    limited = False
    n = 1 if isinstance(device, IdealDevice) else max(1, int(round(dt / device.joint_period)))
    for _ in range(n):  # the ideal device's exp is exact over dt: the base screw is constant
        T = device.T_world_ee()
        xi_e = geo.screw_transform(geo.inverse(T), base_screw(loop.params, T))
        limited |= device.apply(xi_e, np.eye(4), dt / n).limited
    loop.state["limited"] = limited
    P = geo.transform_points(device.T_world_ee(), np.array([POINTS_E[loop.params["point"]]]))[0]
    v = point_velocities(base_screw(loop.params, device.T_world_ee()), P[None])[0]
    loop.record(P_x=P[0], P_y=P[1], P_z=P[2], speed_predicted=np.linalg.norm(v))
    _stop_when_held(loop, limited, dt)


HELD_FRACTION = 0.05  # the point is held when it moves at under this share of (12)'s speed
HELD_SAMPLES = 10  # ... for this many samples in a row, at a joint limit


def _stop_when_held(loop: SceneLoop, limited: bool, dt: float) -> None:
    """End the run once the joint limits hold the hand: the point has all but stopped while
    the screw still asks it to move (the browser would otherwise say "running" for ever)."""
    held = loop.state.get("held", 0) + 1 if limited else 0
    rows = loop.rows[-2:]
    if held and len(rows) == 2:
        step = [rows[1][c] - rows[0][c] for c in ("P_x", "P_y", "P_z")]
        moving = float(np.linalg.norm(step)) / dt  # [m/s]
        asked = rows[1]["speed_predicted"]
        held = held if asked > 0 and moving < HELD_FRACTION * asked else 0
        if held >= HELD_SAMPLES:
            loop.stop(
                f"held by the joint limits: the {loop.params['point']} moves at "
                f"{1e3 * moving:.1f} mm/s of the {1e3 * asked:.0f} mm/s that (12) asks"
            )
    loop.state["held"] = held


# --- the view --------------------------------------------------------------------------------
def _draw(loop: SceneLoop) -> View:
    device = loop.state["device"]
    T = device.T_world_ee()
    P_world = geo.transform_points(T, ALL_POINTS_E)
    xi = base_screw(loop.params, T)
    v = point_velocities(xi, P_world)
    chosen = list(POINTS_E).index(loop.params["point"])
    A = geo.A_of_point(P_world[chosen])
    xi_e = geo.screw_transform(geo.inverse(T), xi)
    path = np.array([[r["P_x"], r["P_y"], r["P_z"]] for r in loop.rows[-TRAIL_SAMPLES:]])
    lines = []
    if len(path) > 1:
        lines.append(Polyline("path of the chosen point", path, palette.RAY, trail=True))
    speeds = [r["speed_predicted"] for r in loop.rows[-PLOT_SAMPLES:]]
    measured = _measured_speeds(loop.rows[-PLOT_SAMPLES - 1 :], loop.settings.period)
    t = np.array([r["t"] for r in loop.rows[-PLOT_SAMPLES:]])
    fmt = lambda x: " ".join(f"{c:+.3f}" for c in x)  # noqa: E731
    readout = (
        f"**A(P)** of the {loop.params['point']}, P = [{fmt(P_world[chosen])}] m in the base "
        f"(14):\n\n{markdown_matrix(A, 3, SCREW_COLUMNS)}\n\n"
        f"Ṗ = A(P) ṙ = [{fmt(A @ xi)}] m/s\n\n"
        f"**the screw in the base**: T = [{fmt(xi[:3])}] m/s, Ω = [{fmt(np.degrees(xi[3:]))}] "
        f"deg/s\n\n**in the end-effector**: T = [{fmt(xi_e[:3])}] m/s, Ω = "
        f"[{fmt(np.degrees(xi_e[3:]))}] deg/s"
    )
    state = " · joint limit reached" if loop.state.get("limited") else ""
    return View(
        frames=[Frame("base", np.eye(4), 0.2, "0"), Frame("hand", T, 0.1, "e")],
        points=[PointSet("points on the hand", P_world, palette.INK, 0.015)],
        arrows=[ArrowSet("point velocities", P_world, v, palette.ERROR,
                         loop.params["arrow_scale"])],
        lines=lines,
        arm_q=device.q.copy() if device.q.size else None,
        plots=[Plot(f"speed of the {loop.params['point']} [m/s]", t,
                    (("|A(P) ṙ| (14)", np.array(speeds)), ("|ΔP| / T", measured)),
                    y_range=(0.0, _speed_axis(speeds, measured)))],
        readout=readout,
        metric=f"|Ṗ| of the {loop.params['point']} = {np.linalg.norm(v[chosen]):.3f} m/s{state}",
    )  # fmt: skip


def _speed_axis(*series) -> float:
    """A y limit [m/s] above every value, rounded up to a round number (constant speeds are
    common here, and an axis fitted to a constant has no height)."""
    top = max([0.01, *(float(np.nanmax(s)) for s in series if np.any(np.isfinite(s)))])
    step = 10.0 ** np.floor(np.log10(top))
    return float(np.ceil(1.2 * top / step) * step)


def _measured_speeds(rows, period: float) -> np.ndarray:
    """|P[k] - P[k-1]| / T along the recorded path (nan for the first sample)."""
    P = np.array([[r["P_x"], r["P_y"], r["P_z"]] for r in rows]).reshape(-1, 3)
    if len(P) < 2:
        return np.full(len(P), np.nan)
    speeds = np.linalg.norm(np.diff(P, axis=0), axis=1) / period
    return speeds if len(rows) > PLOT_SAMPLES else np.concatenate([[np.nan], speeds])


def build(params) -> SceneLoop:
    device = PandaArm() if params["robot"] == Robot.PANDA else IdealDevice(panda_home_T_world_ee())
    loop = SceneLoop(params, _draw, _advance, run_steps=50)
    loop.state["device"] = device
    return loop


def configure(loop: SceneLoop, params) -> None:
    loop.params.update(params)


# --- guided steps ----------------------------------------------------------------------------
def _only(p, *names) -> bool:
    """The screw's non-zero components are exactly ``names``."""
    return {n for n in SCREW if p[n] != 0} == set(names)


def _rose(loop: SceneLoop) -> bool:
    """The chosen point is higher than at the start of the run."""
    return len(loop.rows) > 1 and loop.rows[-1]["P_z"] > loop.rows[0]["P_z"]


def _base_translation_m_s(loop: SceneLoop) -> float:
    """|T| of the sliders' screw expressed in the base, now [m/s]."""
    T = loop.state["device"].T_world_ee()
    return float(np.linalg.norm(base_screw(loop.params, T)[:3]))


PREDICTION_AGREES = 1e-3  # [fraction] the measured speed is within this of (14)'s


def _prediction_agrees(loop: SceneLoop) -> bool:
    """Step 5's claim: the last measured speed lies on the predicted one."""
    if len(loop.rows) < 3:
        return False
    predicted = loop.rows[-1]["speed_predicted"]
    measured = _measured_speeds(loop.rows[-2:], loop.settings.period)[-1]
    return predicted > 0 and abs(measured - predicted) <= PREDICTION_AGREES * predicted


STEPS = (
    Step(
        "A pure translation",
        "A velocity screw has a translation T [m/s] and a rotation Ω [rad/s]. With Ω = 0 "
        "every point of the hand moves alike: all arrows are the same.",
        "Set Tz = 0.05 (m/s) and press Play: the hand rises and every arrow points up, "
        "equally long.",
        lambda loop, p: _only(p, "Tz") and loop.k > 5 and _rose(loop),
        setup={},
        tries={"Tz": 0.05},
    ),
    Step(
        "A rotation about the base origin, (9)-(12)",
        "In base coordinates the rotation acts about the base origin: Ṗ = Ω × P + T. A point "
        "far from the rotation axis moves faster; one on it does not move.",
        "Set Tz back to 0 and wz = 20 (deg/s), frame = base, and play: the hand circles "
        "the base's z axis; the arrows are tangent to the circle and grow with the radius.",
        lambda loop, p: _only(p, "wz") and p["frame"] == ScrewFrame.BASE and loop.k > 5,
        setup={},
        tries={"Tz": 0.0, "wz": 20.0, "frame": "base"},
    ),
    Step(
        "The matrix A(P), (13)-(14)",
        "The cross product is a matrix: Ω × P = −sk(P) Ω. So Ṗ = A(P) ṙ with "
        "A(P) = [I | −sk(P)], a 3×6 matrix that depends only on where the point is. The "
        "readout shows it for the chosen point and multiplies it by the screw.",
        "Set point = camera and compare its A(P) with the fingertip's: the left half is the "
        "same identity, the right half is the point's own skew matrix.",
        lambda loop, p: p["point"] != HandPoint.FINGERTIP,
        setup={},
        tries={"point": "camera"},
    ),
    Step(
        "The same screw in another frame",
        "A screw is always *in a frame*. In end-effector coordinates, a rotation about z spins "
        "the hand about its own axis. Expressed in the base, that motion is a rotation plus a "
        "translation: T = R ᵉT − R ᵉΩ × t (the screw transform of II-B).",
        "Set frame = end-effector with only wz = 20: the hand spins in place, and the readout "
        "shows a base-frame T that is not zero.",
        lambda loop, p: (
            p["frame"] == ScrewFrame.END_EFFECTOR
            and _only(p, "wz")
            and _base_translation_m_s(loop) > 1e-3
        ),
        setup={},
        tries={"frame": "end-effector", "wz": 20.0},
    ),
    Step(
        "Predicted against measured",
        "The Plots tab compares the chosen point's speed predicted by (14) with the distance it "
        "actually moved per sample, divided by T. On the ideal device they agree to the "
        "curvature of the path; the Panda adds what its joint loop and limits do.",
        "Set robot = ideal, a screw with both T and Ω (Tx = 0.05 and wy = 10, say), and watch "
        "the two curves lie on top of each other.",
        lambda loop, p: (
            p["robot"] == Robot.IDEAL
            and loop.k > 10
            and any(p[n] != 0 for n in SCREW[:3])
            and any(p[n] != 0 for n in SCREW[3:])
            and _prediction_agrees(loop)
        ),
        setup={},
        tries={"robot": "ideal", "Tx": 0.05, "wy": 10.0},
    ),
)


# --- checks --------------------------------------------------------------------------------
def _random_screws(rng, n):
    return [
        np.concatenate([rng.uniform(-0.3, 0.3, 3), rng.uniform(-1.0, 1.0, 3)]) for _ in range(n)
    ]


def check_point_velocity() -> CheckResult:
    """(9)-(14) against a central difference of the exact motion exp(xi t) applied to P."""
    rng = np.random.default_rng(11)
    h = 1e-5  # [s]
    worst = dict.fromkeys(("eqs-9-11", "eq-12", "eq-13", "eq-14"), 0.0)  # [m/s]
    for xi in _random_screws(rng, 200):
        P = rng.uniform(-1.0, 1.0, 3)
        moved = [geo.transform_points(geo.exp_screw(xi, s), P[None])[0] for s in (h, -h)]
        fd = (moved[0] - moved[1]) / (2 * h)
        (x, y, z), (Tx, Ty, Tz), (wx, wy, wz) = P, xi[:3], xi[3:]
        eq9_11 = np.array([z * wy - y * wz + Tx, x * wz - z * wx + Ty, y * wx - x * wy + Tz])
        eq12 = np.cross(xi[3:], P) + xi[:3]
        eq13 = -geo.skew(P) @ xi[3:] + xi[:3]
        eq14 = geo.A_of_point(P) @ xi
        for name, e in zip(worst, (eq9_11, eq12, eq13, eq14), strict=True):
            worst[name] = max(worst[name], np.abs(e - fd).max())
    return CheckResult.of(
        f"200 screws: (9)-(14) vs central difference {max(worst.values()):.1e} m/s",
        *(Claim.below(name, w, 1e-8) for name, w in worst.items()),
    )


def check_screw_transform() -> CheckResult:
    """The base-frame screw of II-B against the finite difference of the composed motion."""
    rng = np.random.default_rng(12)
    h = 1e-5
    worst_formula = worst_function = worst_point = 0.0
    for xi_e in _random_screws(rng, 200):
        T = geo.make_pose(geo.angle_axis_to_rotation(rng.normal(size=3)), rng.uniform(-1, 1, 3))
        R, t = T[:3, :3], T[:3, 3]
        formula = np.concatenate([R @ xi_e[:3] - np.cross(R @ xi_e[3:], t), R @ xi_e[3:]])
        # The hand moves as T(s) = T exp(xi_e s); its base-frame screw is log(T(s) T^-1) / s.
        moved = [T @ geo.exp_screw(xi_e, s) @ geo.inverse(T) for s in (h, -h)]
        fd = (geo.log_pose(moved[0]) - geo.log_pose(moved[1])) / (2 * h)
        worst_formula = max(worst_formula, np.abs(formula - fd).max())
        worst_function = max(worst_function, np.abs(geo.screw_transform(T, xi_e) - fd).max())
        P_e = rng.uniform(-0.2, 0.2, 3)  # (15): a point given in end-effector coordinates
        P = [geo.transform_points(T @ geo.exp_screw(xi_e, s), P_e[None])[0] for s in (h, -h)]
        eq15 = geo.A_of_point(geo.transform_points(T, P_e[None])[0]) @ formula
        worst_point = max(worst_point, np.abs(eq15 - (P[0] - P[1]) / (2 * h)).max())
    worst_screw = max(worst_formula, worst_function)
    return CheckResult.of(
        f"200 poses and screws: screw {worst_screw:.1e}, point (15) {worst_point:.1e}",
        Claim.below("formula-ii-b", worst_formula, 1e-8),
        Claim.below("screw-transform", worst_function, 1e-8),
        Claim.below("point-15", worst_point, 1e-8),
    )


def check_lesson_arrows() -> CheckResult:
    """On the ideal device, the drawn arrows are the points' velocities: the chord over one
    sample equals arrow * T to second order (and the screw in the end-effector frame too)."""
    worst = 0.0
    for frame in ScrewFrame:
        params = LESSON.resolve({"robot": Robot.IDEAL, "frame": frame, "Tx": 0.05, "wz": 20.0,
                                 "wx": -10.0})  # fmt: skip
        loop = build(params)
        loop.params["arrow_scale"] = 1.0
        before = loop.view().arrows[0]
        loop.step()
        after_points = loop.view().points[0].points_world
        chord = (after_points - before.starts_world) / loop.settings.period
        rel = np.abs(chord - before.vectors_world).max() / np.abs(before.vectors_world).max()
        worst = max(worst, rel)
    # |chord/T - v| / |v| is of order |Omega| T / 2 = 0.39 rad/s * 0.04 s / 2 = 0.008
    return CheckResult.of(
        f"chord / T vs arrows over one 40 ms sample: {worst:.2%}",
        Claim.below("chord-vs-arrow", worst, 0.02),
    )


CHECKS = (
    Check("point-velocity-12-14", "(9)-(14) match a finite difference of the moved point",
          check_point_velocity),
    Check("screw-transform", "the screw transform matches the finite difference of the "
          "composed motion", check_screw_transform),
    Check("arrows-are-velocities", "the lesson's arrows are the velocities of its points",
          check_lesson_arrows),
)  # fmt: skip

LESSON = Lesson(
    id=ID,
    section="II-B",
    title="The velocity of a rigid object",
    summary="A velocity screw moves the hand; arrows show the velocity of its points, A(P) "
    "turns the screw into a point's velocity, and the screw changes with the frame.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((1.1, -1.1, 1.3), (0.3, 0.0, 0.75)),
)
