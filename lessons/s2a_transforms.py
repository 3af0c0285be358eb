"""Lesson 2a-transforms: frames, poses and their composition (tutorial II-A, eqs 1-8).

The Panda's joints move the end-effector frame e (and the camera c riding on it); sliders place
the target t in the world and a point P on the target. P's coordinates are shown in all four
frames, the camera pose is composed by eqs (7)-(8), and the end-effector pose is written as
the vector r = [x, y, z, roll, pitch, yaw] and back.
"""

from __future__ import annotations

import math

import numpy as np

from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.course.lesson import Check, CheckResult, Claim, Equation, Lesson, Param, Step
from app.course.scene_loop import SceneLoop
from app.course.view import ArrowSet, CameraView, Frame, ImagePanel, PointSet, TexturedPlane, View
from app.imaging import palette
from app.imaging.render import Overlay, TargetRenderer
from app.robot.devices import PANDA_HOME_Q, PandaArm
from app.world.scene import square_target

ID = "2a-transforms"
JOINTS = tuple(f"q{i + 1}" for i in range(7))
X_0C, X_0E, X_EC = (f"<sup>{a}</sup>x<sub>{b}</sub>" for a, b in ("0c", "0e", "ec"))  # as HTML


# The lesson starts from the Panda's home with the flange turned 30 deg back (q7 = 15 deg):
# at home (q7 = 45) the hand is at pitch -90 deg, the case where r = [.., roll, pitch, yaw]
# is not unique, which step 4 shows on purpose (its set-up) and no earlier step explains.
START_DEG = {"q7": 15.0}
DEGENERATE_DEG = {"q7": 45.0}  # the home pose: the hand at pitch -90 deg


def _joint_params() -> tuple[Param, ...]:
    arm = PandaArm()
    out = []
    for i, name in enumerate(JOINTS):
        low = math.ceil(math.degrees(arm.lower[i]))  # whole degrees inside the limits
        high = math.floor(math.degrees(arm.upper[i]))
        home = START_DEG.get(name, round(math.degrees(PANDA_HOME_Q[i])))
        out.append(Param.float(name, float(home), low=low, high=high, step=1.0, unit="deg",
                               help=f"angle of joint {i + 1}",
                               group="arm joints (they move e and c)"))  # fmt: skip
    return tuple(out)


def _target_params() -> tuple[Param, ...]:
    group = "target t in the world"
    specs = (
        ("target_x", 1.15, "m", -1.0, 2.0, 0.01),
        ("target_y", 0.0, "m", -1.5, 1.5, 0.01),
        ("target_z", 0.85, "m", 0.0, 2.0, 0.01),
        ("target_roll", -90.0, "deg", -180.0, 180.0, 1.0),
        ("target_pitch", 0.0, "deg", -90.0, 90.0, 1.0),
        ("target_yaw", -90.0, "deg", -180.0, 180.0, 1.0),
    )
    return tuple(
        Param.float(name, default, low=low, high=high, step=step, unit=unit,
                    help=f"{name.split('_')[1]} of ^0 x_t", group=group)
        for name, default, unit, low, high, step in specs
    )  # fmt: skip


_POINT_GROUP = "point P on the target"
PARAMS = (
    *_joint_params(),
    *_target_params(),
    Param.float("P_x", 0.05, low=-0.3, high=0.3, step=0.01, unit="m",
                help="x of P in the target frame", group=_POINT_GROUP),
    Param.float("P_y", -0.05, low=-0.3, high=0.3, step=0.01, unit="m",
                help="y of P in the target frame", group=_POINT_GROUP),
    Param.float("P_z", 0.0, low=-0.3, high=0.3, step=0.01, unit="m",
                help="z of P in the target frame (0: on its face)", group=_POINT_GROUP),
)  # fmt: skip

EQUATIONS = (
    Equation("1-2", r"{}^{x}P = {}^{x}x_{y}({}^{y}P) = {}^{x}R_{y}\,{}^{y}P + {}^{x}t_{y}",
             "a pose as a change of coordinates"),
    Equation("5-6", r"{}^{x}P = ({}^{x}x_{y} \circ {}^{y}x_{z})({}^{z}P) = {}^{x}x_{z}({}^{z}P)",
             "composition"),
    Equation("7", r"{}^{x}R_{z} = {}^{x}R_{y}\,{}^{y}R_{z}", "rotation of the composition"),
    Equation("8", r"{}^{x}t_{z} = {}^{x}R_{y}\,{}^{y}t_{z} + {}^{x}t_{y}",
             "translation of the composition"),
    Equation("r", r"r = \begin{bmatrix} x & y & z & \phi & \theta & \psi \end{bmatrix}^{T}"
             r" \in \mathbb{R}^{6}, \quad R = R_{z}(\psi) R_{y}(\theta) R_{x}(\phi)",
             "a pose as six numbers: position and roll, pitch, yaw (local: fails at pitch 90°)"),
)  # fmt: skip


# --- the scene -----------------------------------------------------------------------------
def _poses(loop: SceneLoop) -> dict[str, np.ndarray]:
    """``^0 x_f`` for every frame f, from the current parameters."""
    p = loop.params
    arm: PandaArm = loop.state["arm"]
    arm.set_q(np.radians([p[j] for j in JOINTS]))
    return {"0": np.eye(4), "e": arm.T_world_ee().copy(), "c": arm.T_world_cam().copy(),
            "t": target_pose(p)}  # fmt: skip


def target_pose(p) -> np.ndarray:
    """^0x_t of the parameters ``p``."""
    rpy = np.radians([p["target_roll"], p["target_pitch"], p["target_yaw"]])
    return geo.make_pose(geo.rpy_to_rotation(*rpy), [p["target_x"], p["target_y"], p["target_z"]])


def _coordinates(poses: dict[str, np.ndarray], P_t: np.ndarray) -> dict[str, np.ndarray]:
    """^fP = (^0x_f)^-1 (^0x_t (^tP)) (eq 1) for every frame f of ``poses``."""
    P_0 = geo.transform_points(poses["t"], P_t[None])[0]
    return {f: geo.transform_points(geo.inverse(T), P_0[None])[0] for f, T in poses.items()}


def point_coordinates(loop: SceneLoop) -> dict[str, np.ndarray]:
    """P in every frame: ^tP from the sliders, then ^fP by (1)."""
    return _coordinates(_poses(loop), np.array([loop.params[n] for n in ("P_x", "P_y", "P_z")]))


def _fmt(v) -> str:
    return " ".join(f"{x:+.3f}" for x in v)


def composed_camera(poses) -> tuple[np.ndarray, np.ndarray, float]:
    """^0x_c by (7)-(8) from ^0x_e and ^ex_c: (R, t [m], its largest difference from the
    camera's pose by the arm's kinematics)."""
    T_e_c = geo.inverse(poses["e"]) @ poses["c"]
    R, t = geo.compose_rt(poses["e"][:3, :3], poses["e"][:3, 3], T_e_c[:3, :3], T_e_c[:3, 3])
    gap = max(np.abs(R - poses["c"][:3, :3]).max(), np.abs(t - poses["c"][:3, 3]).max())
    return R, t, float(gap)


def _readout(poses, coords) -> str:
    _, t, gap_78 = composed_camera(poses)
    r = geo.pose_to_vector(poses["e"])
    back = np.abs(geo.pose_from_vector(r) - poses["e"]).max()
    names = {"t": "t (target)", "c": "c (camera)", "e": "e (end-effector)", "0": "0 (base)"}
    rows = "\n".join(f"| {names[f]} | {_fmt(coords[f])} |" for f in ("t", "c", "e", "0"))
    return (
        "| frame | coordinates of P [m] |\n|---|---|\n"
        f"{rows}\n\n"
        f"**(7)-(8)**: {X_0C} = {X_0E} ∘ {X_EC}, t = [{_fmt(t)}] m; "
        f"largest difference from the camera's pose: {gap_78:.1e}\n\n"
        f"**r** of <sup>0</sup>x<sub>e</sub>: [{_fmt(r[:3])}] m, roll pitch yaw "
        f"[{_fmt(np.degrees(r[3:]))}] deg; pose(r) − {X_0E}: {back:.1e}"
    )


def _draw(loop: SceneLoop) -> View:
    poses = _poses(loop)
    coords = point_coordinates(loop)
    P_0 = coords["0"]
    labels = {"0": "0", "e": "e", "c": "c", "t": "t"}
    frames = [
        Frame(f"frame {f}", T, 0.15 if f == "0" else 0.1, labels[f]) for f, T in poses.items()
    ]
    starts = np.array([T[:3, 3] for T in poses.values()])
    camera: Camera = loop.state["camera"]
    renderer: TargetRenderer = loop.state["renderer"]
    T_c_t = geo.inverse(poses["c"]) @ poses["t"]
    seen = camera.project(geo.transform_points(T_c_t, np.array([[*coords["t"]]])))
    image = renderer.render(T_c_t, Overlay(features_px=seen.px))[:, :, ::-1]
    texture = loop.state["texture_rgb"]
    intr = camera.intrinsics
    return View(
        frames=frames,
        cameras=[CameraView("camera c", poses["c"], intr.fov_y_rad, intr.aspect, image_rgb=image)],
        points=[PointSet("P", P_0[None], palette.RAY, 0.03)],
        arrows=[ArrowSet("coordinate vectors of P", starts, P_0[None] - starts, palette.RAY)],
        planes=[TexturedPlane("target", poses["t"], texture, renderer.plane_side_m)],
        arm_q=loop.state["arm"].q.copy(),
        images=[ImagePanel("camera c sees P", image, "camera c: the target, P as the orange dot")],
        readout=_readout(poses, coords),
        metric=f"P in the base: [{_fmt(P_0)}] m",
    )


def build(params) -> SceneLoop:
    loop = SceneLoop(params, _draw)
    camera = Camera(Intrinsics())
    renderer = TargetRenderer(camera.intrinsics, square_target(0.2))
    loop.state.update(
        arm=PandaArm(),
        camera=camera,
        renderer=renderer,
        texture_rgb=np.ascontiguousarray(renderer.texture[:, :, ::-1]),
    )
    configure(loop, params)
    return loop


def configure(loop: SceneLoop, params) -> None:
    loop.params.update(params)
    coords = point_coordinates(loop)
    loop.record(**{f"P_{f}_{axis}": coords[f][i] for f in coords for i, axis in enumerate("xyz")})


# --- guided steps ----------------------------------------------------------------------------
def _moved(p, name: str) -> bool:
    return p[name] != _default(name)


def _default(name: str) -> float:
    return next(q.default for q in PARAMS if q.name == name)


def _locked_turn_is_still(p) -> bool:
    """Step 4's claim: at pitch 90 deg, roll and yaw raised alike (both moved) leave ^0R_t as
    it is with the default roll and yaw."""
    before = target_pose({**p, "target_roll": _default("target_roll"),
                          "target_yaw": _default("target_yaw")})  # fmt: skip
    return (
        p["target_pitch"] == 90.0
        and _moved(p, "target_roll")
        and np.abs(target_pose(p) - before).max() < 1e-9
    )


def _only_t_row_stays(loop: SceneLoop, p) -> bool:
    """Step 5's claim: with the target moved, ^tP is the sliders' P, and every other frame's
    coordinates of P differ from those with the target at its default place."""
    poses = _poses(loop)
    P_t = np.array([p["P_x"], p["P_y"], p["P_z"]])
    moved = _coordinates(poses, P_t)
    at_default = _coordinates(
        {**poses, "t": target_pose({**p, "target_x": _default("target_x")})}, P_t
    )
    return bool(
        np.abs(moved["t"] - P_t).max() < 1e-12
        and all(np.abs(moved[f] - at_default[f]).max() > 1e-3 for f in ("c", "e", "0"))
    )


STEPS = (
    Step(
        "Four frames",
        "Every frame is drawn as axes: **x red, y green, z blue**. **0** is the robot's base "
        "(the world here), **e** the end-effector, **c** the camera riding on it, **t** the "
        "target. A pose <sup>x</sup>x<sub>y</sub> says where frame y is in frame x: a rotation "
        "<sup>x</sup>R<sub>y</sub> and the origin <sup>x</sup>t<sub>y</sub>.",
        "In Parameters, move joint q1 (to 30, say): e and c swing together about the base; "
        "t stays.",
        lambda loop, p: _moved(p, "q1"),
        setup={},
        tries={"q1": 30.0},
    ),
    Step(
        "One point, four sets of coordinates",
        "P is one point. Its coordinates depend on the frame you express them in; eq (1)-(2) "
        "changes frame: <sup>x</sup>P = <sup>x</sup>R<sub>y</sub> <sup>y</sup>P + "
        "<sup>x</sup>t<sub>y</sub>. "
        "The table lists P in t, c, e and 0. The "
        "magenta arrows go from each frame's origin to P.",
        "Move P_x (to 0.12, say): <sup>t</sup>P changes by exactly that much along t's x; the "
        "others change, each along its own axes.",
        lambda loop, p: _moved(p, "P_x"),
        setup={},
        tries={"P_x": 0.12},
    ),
    Step(
        "Composition (7)-(8)",
        "The camera's pose in the base is the hand's pose composed with the camera's pose on "
        f"the hand: {X_0C} = {X_0E} ∘ {X_EC}. "
        "Written out, R<sub>0c</sub> = R<sub>0e</sub> R<sub>ec</sub> (7) and t<sub>0c</sub> = "
        "R<sub>0e</sub> t<sub>ec</sub> + t<sub>0e</sub> (8): the "
        "readout computes it that way and compares with the camera's pose from the arm's "
        "kinematics. The difference is at the level of rounding.",
        "Move q4 and q6 (to −120 and 160, say): the composed pose follows; the difference stays "
        "near 1e-16.",
        lambda loop, p: (
            _moved(p, "q4") and _moved(p, "q6") and composed_camera(_poses(loop))[2] < 1e-14
        ),
        setup={},
        tries={"q4": -120.0, "q6": 160.0},
    ),
    Step(
        "A pose as six numbers, r",
        "It is often convenient to write a pose as r = [x, y, z, roll, pitch, yaw]. This is a "
        "*local* parameterisation: at pitch = ±90° roll and yaw turn about the same axis and "
        "only their difference (or sum) is defined. r → pose always works; pose → r then picks "
        "one r among many. This step's set-up puts the hand there too: at the Panda's home "
        "(q7 = 45) the readout's r of e has pitch −90°, and its roll and yaw are one pair of "
        "all those with the same sum.",
        "Set target_pitch to 90, then raise target_roll and target_yaw by the same amount "
        "(both to −60, say): the target does not turn (only yaw − roll counts there).",
        lambda loop, p: _locked_turn_is_still(p),
        setup=DEGENERATE_DEG,
        tries={"target_pitch": 90.0, "target_roll": -60.0, "target_yaw": -60.0},
    ),
    Step(
        "Inverses",
        "Each pose has an inverse, <sup>y</sup>x<sub>x</sub> = "
        "(<sup>x</sup>x<sub>y</sub>)<sup>−1</sup>, "
        "with rotation R<sup>T</sup> and origin −R<sup>T</sup>t. "
        "A pose composed with its inverse is the identity; that is how the table gets "
        f"<sup>c</sup>P from <sup>0</sup>P: <sup>c</sup>P = ({X_0C})<sup>−1</sup>(<sup>0</sup>P).",
        "Move the target far away (target_x = 2): <sup>t</sup>P does not change, every other "
        "row does.",
        lambda loop, p: p["target_x"] >= 1.9 and _only_t_row_stays(loop, p),
        setup={},
        tries={"target_x": 2.0},
    ),
)


# --- checks --------------------------------------------------------------------------------
def _random_poses(rng, n):
    out = []
    for _ in range(n):
        R = geo.angle_axis_to_rotation(rng.normal(size=3))
        out.append(geo.make_pose(R, rng.uniform(-2.0, 2.0, 3)))
    return out


def check_composition() -> CheckResult:
    rng = np.random.default_rng(7)
    worst_R = worst_t = worst_P = 0.0
    for T_xy, T_yz in zip(_random_poses(rng, 500), _random_poses(rng, 500), strict=True):
        R, t = geo.compose_rt(T_xy[:3, :3], T_xy[:3, 3], T_yz[:3, :3], T_yz[:3, 3])
        T_xz = geo.compose(T_xy, T_yz)
        worst_R = max(worst_R, np.abs(R - T_xz[:3, :3]).max())
        worst_t = max(worst_t, np.abs(t - T_xz[:3, 3]).max())
        P_z = rng.uniform(-1, 1, (5, 3))
        chained = geo.transform_points(T_xy, geo.transform_points(T_yz, P_z))  # (4)
        worst_P = max(worst_P, np.abs(chained - geo.transform_points(T_xz, P_z)).max())  # (6)
    detail = (
        f"500 random pairs: |R(7) - R| {worst_R:.1e}, |t(8) - t| {worst_t:.1e} m, "
        f"|x_y(y_x_z(P)) - x_z(P)| {worst_P:.1e} m"
    )
    return CheckResult.of(
        detail,
        Claim.below("rotation-7", worst_R, 1e-13),
        Claim.below("translation-8", worst_t, 1e-13),
        Claim.below("chained-points-6", worst_P, 1e-13),
    )


def check_rpy_round_trip() -> CheckResult:
    rng = np.random.default_rng(8)
    worst_r = worst_pose = 0.0
    for _ in range(1000):
        r = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-np.pi, np.pi, 3)])
        r[4] = rng.uniform(-1.5, 1.5)  # pitch away from +/-90 deg
        worst_r = max(worst_r, np.abs(geo.pose_to_vector(geo.pose_from_vector(r)) - r).max())
    for T in _random_poses(rng, 500):
        worst_pose = max(worst_pose, np.abs(geo.pose_from_vector(geo.pose_to_vector(T)) - T).max())
    # At pitch 90 deg two different r give one pose: the parameterisation is only local.
    a = geo.pose_from_vector([0, 0, 0, 0.3, np.pi / 2, 0.5])
    b = geo.pose_from_vector([0, 0, 0, 0.5, np.pi / 2, 0.7])
    lock = np.abs(a - b).max()
    detail = (
        f"r -> pose -> r {worst_r:.1e}; pose -> r -> pose {worst_pose:.1e}; at pitch 90 deg "
        f"(roll, yaw) = (0.3, 0.5) and (0.5, 0.7) give one pose ({lock:.1e})"
    )
    return CheckResult.of(
        detail,
        Claim.below("r-pose-r", worst_r, 1e-12),
        Claim.below("pose-r-pose", worst_pose, 1e-12),
        Claim.below("gimbal-lock", lock, 1e-12),
    )


def check_inverse() -> CheckResult:
    rng = np.random.default_rng(9)
    worst = 0.0
    for T in _random_poses(rng, 500):
        worst = max(worst, np.abs(T @ geo.inverse(T) - np.eye(4)).max(),
                    np.abs(geo.inverse(T) @ T - np.eye(4)).max())  # fmt: skip
    loop = build(LESSON.defaults())
    poses = _poses(loop)
    coords = point_coordinates(loop)
    spread = max(np.abs(geo.transform_points(T, coords[f][None])[0] - coords["0"]).max()
                 for f, T in poses.items())  # fmt: skip
    return CheckResult.of(
        f"x o x^-1 = I to {worst:.1e}; the lesson's four ^fP map to one ^0P to {spread:.1e} m",
        Claim.below("pose-times-inverse", worst, 1e-14),
        Claim.below("frames-agree", spread, 1e-12),
    )


CHECKS = (
    Check("composition-7-8", "(7)-(8) equal the composed transform", check_composition),
    Check("rpy-round-trip", "r -> pose -> r round-trips (pitch off ±90°)", check_rpy_round_trip),
    Check("inverse-identity", "a pose composed with its inverse is the identity", check_inverse),
)

LESSON = Lesson(
    id=ID,
    section="II-A",
    title="Frames, poses and their composition",
    summary="Four frames on a real arm, one point in each of them, composition by (7)-(8), and "
    "a pose as six numbers.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
)
