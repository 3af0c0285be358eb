"""Lesson 5c-inverse-and-null-space: inverting the image Jacobian (tutorial V-C, eqs 49-53).

The student picks 1 to 4 points (k = 2, 4, 6, 8 features against m = 6 degrees of freedom),
asks for an image velocity f_dot and sees the camera screw r_dot that (49) gives, with the
free vector b, the pseudo-inverse (50) or (52), the singular values and the condition number.
For one point the camera can move along a null-space vector (53) (an ideal device: the exact
SE(3) motion ``T_world_cam0 exp(s n)``) while the point's image stands still.

The camera here moves among static points, so J is the camera-motion Jacobian
(``-`` eq (47), see :mod:`app.core.features`); its null space is that of (47).
"""

from __future__ import annotations

import cv2
import numpy as np

from app.control.ibvs import ServoFault
from app.control.null_space import (
    condition_number,
    general_solution,
    image_acceleration,
    normalised_motion,
    null_space_vectors,
    printed_fourth_vector,
    pseudo_inverse,
    singular_values,
)
from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.core.features import jacobian_camera_motion, jacobian_point_motion
from app.course.lesson import Check, CheckResult, Equation, Lesson, Param, Step
from app.course.scene_loop import SceneLoop
from app.course.view import CameraView, Frame, ImagePanel, Plot, PointSet, Polyline, View

ID = "5c-inverse-and-null-space"
CAMERA = Intrinsics()  # lambda = 8 mm, 10 um pixels, 640 x 480
M_DOF = 6
ARROW_S = 3.0  # [s] image arrows show this long a motion at f_dot and at J r_dot
MOTION_PERIOD_S = 4.0  # one back-and-forth along the chosen null-space vector
# The camera at the start: optical axis along world +x, image x along world -y, y down.
T_WORLD_CAM0 = geo.make_pose(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]),
                             [0.0, 0.0, 0.6])  # fmt: skip
# Where the points sit in the image, in units of ``spread`` (normalised coordinates u / lambda).
LAYOUT = np.array([[1.0, 0.7], [-1.0, 0.7], [-1.0, -0.7], [1.0, -0.7]])
VECTORS = ("none", "n1", "n2", "n3", "n4", "n4 printed", "n1 + n3", "(I - J+J) b")
B_NAMES = ("b1", "b2", "b3", "b4", "b5", "b6")

PARAMS = (
    Param("n_points", "int", 1, "how many points are seen: k = 2 n_points features against "
          "m = 6", "", 1, 4, 1, group="features"),
    Param("spread", "float", 0.2, "how far the points sit from the image centre (normalised "
          "image coordinates u / lambda)", "", 0.02, 0.35, 0.01, group="features"),
    Param("depth_m", "float", 1.0, "depth z of the points", "m", 0.3, 3.0, 0.1,
          group="features"),
    Param("fdot_u_px", "float", 20.0, "requested image velocity of every point, u",
          "px/s", -50.0, 50.0, 1.0, group="image velocity f_dot"),
    Param("fdot_v_px", "float", 0.0, "requested image velocity of every point, v",
          "px/s", -50.0, 50.0, 1.0, group="image velocity f_dot"),
    Param("fdot_noise_px", "float", 0.0, "a fixed random disagreement added to each feature "
          "velocity (inconsistent equations)", "px/s", 0.0, 20.0, 1.0,
          group="image velocity f_dot"),
    *(Param(name, "float", 0.0, f"component {i + 1} of the free vector b of (49) (a screw: "
            "m/s for b1-b3, rad/s for b4-b6)", "", -1.0, 1.0, 0.05, group="free vector b")
      for i, name in enumerate(B_NAMES)),
    Param("vector", "choice", "none", "move the camera along this null-space direction of the "
          "first point (exact rigid motion, back and forth)", choices=VECTORS,
          group="null-space motion"),
    Param("amount", "float", 0.5, "how far the camera moves: |[T / z, Ω]| at the turning points",
          "rad", 0.0, 1.0, 0.05, group="null-space motion"),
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


# --- the numbers -----------------------------------------------------------------------------
def points_cam0(params) -> np.ndarray:
    """The points (N,3) [m] in the start camera frame."""
    xy = params["spread"] * LAYOUT[: params["n_points"]]
    return params["depth_m"] * np.column_stack([xy, np.ones(len(xy))])


def _image(P_cam: np.ndarray) -> np.ndarray:
    """Perspective projection (16): image-plane (u, v) [m] of points (N,3) in the camera."""
    return CAMERA.focal_m * P_cam[:, :2] / P_cam[:, 2:3]


def free_vector(params) -> np.ndarray:
    return np.array([params[n] for n in B_NAMES], dtype=float)


def requested_fdot(params, n_points: int) -> np.ndarray:
    """f_dot [m/s] in the image plane: the same (u, v) velocity for every point, plus a fixed
    random disagreement per feature (seed 5), converted from px/s."""
    px = np.tile([params["fdot_u_px"], params["fdot_v_px"]], (n_points, 1))
    px = px + params["fdot_noise_px"] * np.random.default_rng(5).standard_normal((4, 2))[:n_points]
    return (px * np.array(CAMERA.pixel_size_m)).reshape(-1)


def solve(params) -> dict:
    """J (at the start pose), f_dot, r_dot by (49) and what the readout reports."""
    P = points_cam0(params)
    uv = _image(P)
    J = jacobian_camera_motion(uv, P[:, 2], CAMERA.focal_m)
    f_dot = requested_fdot(params, len(P))
    out = {"J": J, "uv": uv, "P": P, "f_dot": f_dot, "sv": singular_values(J),
           "cond": condition_number(J), "k": J.shape[0]}  # fmt: skip
    try:
        out["J_plus"] = pseudo_inverse(J)
        out["r_dot"] = general_solution(J, f_dot, free_vector(params))
        out["projector_b"] = (np.eye(M_DOF) - out["J_plus"] @ J) @ free_vector(params)
    except ServoFault as fault:
        out["fault"] = str(fault)
    return out


def motion_screw(params) -> np.ndarray | None:
    """The chosen null-space direction of the first point, normalised, or None."""
    name = params["vector"]
    if name == "none":
        return None
    P = points_cam0(params)
    (u, v), z = _image(P[:1])[0], P[0, 2]
    N = null_space_vectors(u, v, z, CAMERA.focal_m)
    if name == "n4 printed":
        n = printed_fourth_vector(u, v, z, CAMERA.focal_m)
    elif name == "n1 + n3":
        n = normalised_motion(N[0], z) + normalised_motion(N[2], z)
    elif name == "(I - J+J) b":
        n = solve(params).get("projector_b", np.zeros(M_DOF))
        if np.linalg.norm(n) <= 1e-9 * np.linalg.norm(free_vector(params)) or not n.any():
            return None  # k >= m (or b = 0): no null space to move along, only rounding
    else:
        n = N[int(name[1]) - 1]
    return normalised_motion(n, z)


def _settings_key(params) -> tuple:
    return tuple(params[p.name] for p in PARAMS if p.name not in ("fdot_u_px", "fdot_v_px"))


def _advance(loop: SceneLoop, dt: float) -> None:
    """Move the camera to ``T_world_cam0 exp(s n)``, ``s = amount sin(2 pi t / 4 s)``."""
    p = loop.params
    if loop.state.get("key") != _settings_key(p):  # a new motion starts from the start pose
        loop.state.update(key=_settings_key(p), t0=loop.t, drift_px=0.0, trail=[])
    n = motion_screw(p)
    s = 0.0
    if n is not None:
        s = p["amount"] * np.sin(2 * np.pi * (loop.t + dt - loop.state["t0"]) / MOTION_PERIOD_S)
    T = T_WORLD_CAM0 @ geo.exp_screw(n if n is not None else np.zeros(6), s)
    loop.state["T_world_cam"] = T
    P_world = geo.transform_points(T_WORLD_CAM0, points_cam0(p))
    uv = _image(geo.transform_points(geo.inverse(T), P_world))
    drift_px = float(np.linalg.norm((uv[0] - _image(points_cam0(p))[0]) / CAMERA.pixel_size_m))
    loop.state["drift_px"] = max(loop.state["drift_px"], drift_px)
    loop.state["s"] = s
    loop.state["trail"] = [*loop.state["trail"][-200:], T[:3, 3].copy()]
    loop.record(s=s, drift_px=drift_px)


def predicted_drift_px(params) -> float:
    """The second-order drift [px] of the first point at the turning point ``s = amount``:
    ``amount^2 / 2 * |d^2 uv / ds^2|`` (:func:`app.control.null_space.image_acceleration`)."""
    n = motion_screw(params)
    if n is None:
        return 0.0
    a = image_acceleration(n, points_cam0(params)[0], CAMERA.focal_m)
    return float(0.5 * params["amount"] ** 2 * np.linalg.norm(a / CAMERA.pixel_size_m))


# --- the view --------------------------------------------------------------------------------
def _vec(x, fmt="+.3g") -> str:
    """Numbers in brackets; those below 1e-12 of the largest shown as 0 (rounding)."""
    x = np.asarray(x, dtype=float)
    tiny = 1e-12 * np.abs(x).max() if x.size and np.isfinite(x).all() else 0.0
    return "[" + ", ".join(f"{(c if abs(c) > tiny else 0.0):{fmt}}" for c in x) + "]"


def _case(k: int) -> str:
    if k == M_DOF:
        return "k = m = 6: J is square, J⁺ = J⁻¹ (Feddema)"
    if k > M_DOF:
        return f"k = {k} > m = 6: least squares (50), I − J⁺J = 0"
    return f"k = {k} < m = 6: minimum norm (52), a {M_DOF - k}-dimensional null space"


def _readout(loop: SceneLoop, sol: dict) -> str:
    p = loop.params
    lines = [f"**{_case(sol['k'])}**", "", "J: the camera-motion Jacobian, −(47) per point "
             "(the camera moves, the points are static); its null space is that of (47).", "",
             f"singular values of J (mixed units: m of image per m and per rad of camera "
             f"motion): {_vec(sol['sv'], '.4g')} · condition number "
             f"**{sol['cond']:.4g}**", ""]  # fmt: skip
    if "fault" in sol:
        lines += [f"J⁺ cannot be formed: {sol['fault']}"]
    else:
        r, J, f = sol["r_dot"], sol["J"], sol["f_dot"]
        residual_px = np.linalg.norm((J @ r - f).reshape(-1, 2) / CAMERA.pixel_size_m, axis=1)
        lines += [
            f"ṙ (49) = T {_vec(r[:3])} m/s, Ω {_vec(np.degrees(r[3:]))} deg/s · |ṙ| = "
            f"{np.linalg.norm(r):.4g} (mixed units, as in (52))",
            "",
            f"(I − J⁺J) b = {_vec(sol['projector_b'])} (zero when k ≥ m)",
            "",
            f"residual |f_dot − J ṙ| per point: {_vec(residual_px, '.3g')} px/s",
        ]
    if p["n_points"] >= 1:
        (u, v), z = sol["uv"][0], sol["P"][0, 2]
        J1 = jacobian_point_motion(sol["uv"][:1], [z], CAMERA.focal_m)
        N = [
            *null_space_vectors(u, v, z, CAMERA.focal_m),
            printed_fourth_vector(u, v, z, CAMERA.focal_m),
        ]
        rel = [np.abs(J1 @ n).max() / (np.abs(J1).max() * np.abs(n).max()) for n in N]
        lines += ["", "**null space (53) of the first point**: |J n| / (|J| |n|) = "
                  + ", ".join(f"n{i + 1} {x:.1e}" for i, x in enumerate(rel[:4]))
                  + f" · n4 as printed {rel[4]:.1e} (a misprint)"]  # fmt: skip
    if p["vector"] != "none" and motion_screw(p) is None:
        lines += ["", "(I − J⁺J) b is zero here (k ≥ m, or b = 0): no null space, the camera "
                  "stays"]  # fmt: skip
    elif p["vector"] != "none":
        moving = (f"moving along **{p['vector']}**: s = {loop.state.get('s', 0.0):+.3f} rad · "
                  f"the first point's largest image drift so far "
                  f"**{loop.state.get('drift_px', 0.0):.3g} px**")  # fmt: skip
        if p["vector"] == "n4 printed":  # not in the null space: the drift is first order
            moving += " (J n ≠ 0: the point moves at first order, with the camera)"
        else:
            moving += f" (second-order prediction at s = amount: {predicted_drift_px(p):.3g} px)"
        lines += ["", moving]
    return "\n".join(lines)


def _camera_image(loop: SceneLoop, sol: dict) -> np.ndarray:
    """The moving camera's view: start positions (rings), current points (dots), f_dot (green)
    and the achieved J r_dot (red), both drawn as ``ARROW_S`` of motion."""
    w, h = CAMERA.resolution_px
    img = np.full((h, w, 3), 235, np.uint8)
    c = tuple(int(x) for x in CAMERA.principal_point_px)
    cv2.line(img, (c[0] - 10, c[1]), (c[0] + 10, c[1]), (150, 150, 150), 1)
    cv2.line(img, (c[0], c[1] - 10), (c[0], c[1] + 10), (150, 150, 150), 1)
    T = loop.state.get("T_world_cam", T_WORLD_CAM0)
    P_world = geo.transform_points(T_WORLD_CAM0, sol["P"])
    P_now = geo.transform_points(geo.inverse(T), P_world)
    start = CAMERA.image_to_px(sol["uv"])
    achieved = sol["J"] @ sol["r_dot"] if "r_dot" in sol else np.zeros_like(sol["f_dot"])
    for vel, color, width in ((sol["f_dot"], (40, 160, 40), 6), (achieved, (210, 40, 40), 2)):
        ends = CAMERA.image_to_px(sol["uv"] + ARROW_S * vel.reshape(-1, 2))
        for a, b in zip(start, ends, strict=True):
            cv2.arrowedLine(img, _int(a), _int(b), color, width, cv2.LINE_AA, tipLength=0.2)
    for q in start:
        cv2.circle(img, _int(q), 9, (60, 60, 60), 1, cv2.LINE_AA)
    for q, P in zip(CAMERA.image_to_px(_image(P_now)), P_now, strict=True):
        if P[2] > 0 and np.all(np.isfinite(q)):
            cv2.circle(img, _int(q), 5, (30, 60, 200), -1, cv2.LINE_AA)
    return img


def _int(p) -> tuple[int, int]:
    return int(round(float(np.clip(p[0], -1e4, 1e4)))), int(round(float(np.clip(p[1], -1e4, 1e4))))


def _draw(loop: SceneLoop) -> View:
    sol = solve(loop.params)
    T = loop.state.get("T_world_cam", T_WORLD_CAM0)
    P_world = geo.transform_points(T_WORLD_CAM0, sol["P"])
    image = _camera_image(loop, sol)
    rays = [Polyline(f"ray {i + 1}", np.array([T[:3, 3], P]), (120, 120, 220), 0.002)
            for i, P in enumerate(P_world)]  # fmt: skip
    trail = loop.state.get("trail", [])
    if len(trail) > 1:
        rays.append(Polyline("camera path", np.array(trail), (255, 140, 40)))
    rows = loop.rows[-200:]
    plots = []
    if rows:
        plots = [Plot("first point's image drift [px]", np.array([r["t"] for r in rows]),
                      (("drift", np.array([r["drift_px"] for r in rows])),))]  # fmt: skip
    return View(
        frames=[Frame("start", T_WORLD_CAM0, 0.06, "camera at start"), Frame("world", np.eye(4),
                                                                             0.15, "0")],
        cameras=[CameraView("camera", T, CAMERA.fov_y_rad, CAMERA.aspect, image_rgb=image)],
        points=[PointSet("points", P_world, (30, 60, 200), 0.02)],
        lines=rays,
        images=[ImagePanel("camera image", image, "rings: where the points started · green: "
                           "f_dot · red: J ṙ (3 s of motion)")],
        plots=plots,
        readout=_readout(loop, sol),
        metric=f"cond(J) = {sol['cond']:.4g} · k = {sol['k']}, m = 6"
        + (f" · drift {loop.state.get('drift_px', 0.0):.2g} px" if loop.params["vector"] != "none"
           else ""),
    )  # fmt: skip


def build(params) -> SceneLoop:
    loop = SceneLoop(params, _draw, _advance, run_steps=int(MOTION_PERIOD_S / 0.04))
    loop.state.update(key=_settings_key(params), t0=0.0, drift_px=0.0, trail=[],
                      T_world_cam=T_WORLD_CAM0)  # fmt: skip
    return loop


def configure(loop: SceneLoop, params) -> None:
    loop.params.update(params)


# --- guided steps ----------------------------------------------------------------------------
def _moved(loop) -> bool:
    return loop.k - round(loop.state.get("t0", 0.0) / loop.settings.period) > 25


STEPS = (
    Step(
        "One point: k = 2 < m = 6",
        "One image point gives k = 2 features, the camera has m = 6 degrees of freedom. The "
        "equations f_dot = J ṙ have many solutions; (52) picks the **smallest** ṙ. The readout "
        "shows J's two singular values and the ṙ for the requested image velocity (green "
        "arrow); the red arrow, J ṙ, lies exactly on it.",
        "Set fdot_u_px = 40 and read ṙ: the residual stays 0.",
        lambda loop, p: p["n_points"] == 1 and p["fdot_u_px"] >= 40,
    ),
    Step(
        "The free vector b, (49)",
        "Any ṙ + (I − J⁺J) b also solves the equations: I − J⁺J projects b onto the null space. "
        "It changes ṙ but not the image velocity.",
        "Set b1 = 0.5: ṙ changes, |ṙ| grows, the residual stays 0.",
        lambda loop, p: p["n_points"] <= 2 and any(p[n] != 0 for n in B_NAMES),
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
            p["n_points"] == 1 and p["vector"] in ("n1", "n2", "n3", "n4") and _moved(loop)
        ),
    ),
    Step(
        "A misprint in the tutorial",
        "The tutorial's fourth vector (53) has two wrong entries: -(u² + λ²) z where "
        "-(u² + λ²) λ belongs, and u λ² where v λ² belongs. The readout shows |J n| for both.",
        "Set vector = n4 printed and play: the point leaves its ring by many pixels. Then "
        "vector = n4: it stays.",
        lambda loop, p: p["vector"] == "n4 printed" and _moved(loop),
    ),
    Step(
        "Still only to first order",
        "J n = 0 says the image does not move *at first order*. n1 to n4 alone keep the point "
        "exactly still, but a mix of a translation along the ray and a rotation drifts at "
        "second order: the drift grows with amount², as the readout predicts.",
        "Set vector = n1 + n3, play, then halve amount: the predicted drift falls to a "
        "quarter, the measured one to about a fifth (the third-order terms shrink faster).",
        lambda loop, p: p["vector"] == "n1 + n3" and _moved(loop),
    ),
    Step(
        "k = m: three points",
        "Three points give k = 6 = m: J is square and, away from singular configurations, "
        "J⁻¹ exists. Now b has no effect and there is no null space to move along.",
        "Set n_points = 3 and vector = none.",
        lambda loop, p: p["n_points"] == 3,
    ),
    Step(
        "k > m: least squares, (50)",
        "Four points give k = 8 > 6 features: with noisy measurements the equations disagree. "
        "(50) gives the ṙ that minimises |f_dot − J ṙ|: the red arrows no longer match the "
        "green ones.",
        "Set n_points = 4 and fdot_noise_px = 10: the residual becomes non-zero, b does nothing.",
        lambda loop, p: p["n_points"] == 4 and p["fdot_noise_px"] > 0,
    ),
    Step(
        "Feddema: choose well-conditioned features",
        "The condition number says how much noise in f_dot is amplified in ṙ. Feddema chose "
        "the features that minimise it. Points close together make J nearly singular.",
        "With n_points = 3 set spread = 0.05 (condition number large), then spread = 0.3: it "
        "drops several times.",
        lambda loop, p: p["n_points"] == 3 and p["spread"] >= 0.3,
    ),
)


# --- checks ----------------------------------------------------------------------------------
def check_null_vectors() -> CheckResult:
    """J n = 0 for the four vectors (53) at 1000 random points; the printed n4 fails."""
    rng = np.random.default_rng(53)
    worst, printed_best = 0.0, np.inf
    for _ in range(1000):
        u, v = rng.uniform(-0.0032, 0.0032), rng.uniform(-0.0024, 0.0024)
        z = rng.uniform(0.3, 3.0)
        J = jacobian_point_motion(np.array([[u, v]]), [z], CAMERA.focal_m)
        for n in null_space_vectors(u, v, z, CAMERA.focal_m):
            worst = max(worst, np.abs(J @ n).max() / (np.abs(J).max() * np.abs(n).max()))
        n = printed_fourth_vector(u, v, z, CAMERA.focal_m)
        printed_best = min(printed_best, np.abs(J @ n).max() / (np.abs(J).max() * np.abs(n).max()))
    ok = worst < 1e-12 and printed_best > 1e-6
    return CheckResult(ok, f"1000 points: max |J n| / (|J| |n|) = {worst:.1e} (n1-n4); the "
                           f"printed n4 gives at least {printed_best:.1e}")  # fmt: skip


def check_least_squares() -> CheckResult:
    """(50): the normal equations J^T (J r - f) = 0 and b has no effect; (52): J r = f and r is
    the smallest solution (orthogonal to the null space); on the lesson's own numbers."""
    base = LESSON.resolve({"fdot_noise_px": 10.0, "fdot_v_px": -15.0, "b1": 0.4, "b5": -0.3})
    details, ok = [], True
    for n in (1, 2, 3, 4):
        p = {**base, "n_points": n}
        sol = solve(p)
        J, f, r = sol["J"], sol["f_dot"], sol["r_dot"]
        r0 = general_solution(J, f, np.zeros(M_DOF))
        if J.shape[0] >= M_DOF:
            normal = np.abs(J.T @ (J @ r - f)).max() / (np.abs(J).max() ** 2 * np.abs(r).max())
            # J+ J comes from the Gram matrix J^T J: its rounding is ~ cond(J)^2 eps
            b_effect = np.linalg.norm(r - r0) / np.linalg.norm(free_vector(p))
            bound = 10 * sol["cond"] ** 2 * np.finfo(float).eps
            ok &= normal < 1e-12 and b_effect < bound
            details.append(
                f"k={J.shape[0]}: normal eqs {normal:.1e}, |(I-J+J) b| / |b| "
                f"{b_effect:.1e} (rounding bound 10 cond^2 eps = {bound:.1e})"
            )
        else:
            exact = np.abs(J @ r0 - f).max() / np.abs(f).max()
            ortho = max(abs(x @ r0) / (np.linalg.norm(x) * np.linalg.norm(r0))
                        for x in (np.eye(M_DOF) - sol["J_plus"] @ J))  # fmt: skip
            grows = np.linalg.norm(r) > np.linalg.norm(r0)
            ok &= exact < 1e-12 and ortho < 1e-9 and grows
            details.append(
                f"k={J.shape[0]}: |Jr-f| {exact:.1e}, r.null {ortho:.1e}, |r(b)| "
                f"{np.linalg.norm(r):.3g} > |r(0)| {np.linalg.norm(r0):.3g}"
            )
    return CheckResult(bool(ok), "; ".join(details))


def _max_drift(**over) -> float:
    loop = build(LESSON.resolve(over)).run()
    return loop.state["drift_px"]


def check_image_still() -> CheckResult:
    """The lesson's exact camera motion along n1-n4 leaves the first point's pixel still to
    1e-9 px; a mix (n1 + n3) drifts at second order, as predicted; the printed n4 does not
    stay still."""
    still = max(_max_drift(vector=v) for v in ("n1", "n2", "n3", "n4"))
    amounts = (0.02, 0.01)
    mix = [_max_drift(vector="n1 + n3", amount=a) for a in amounts]
    pred = [predicted_drift_px(LESSON.resolve({"vector": "n1 + n3", "amount": a}))
            for a in amounts]  # fmt: skip
    ratio = mix[0] / mix[1]
    rel = abs(mix[1] - pred[1]) / pred[1]
    printed = _max_drift(vector="n4 printed", amount=0.02)
    ok = still < 1e-9 and abs(ratio - 4.0) < 0.1 and rel < 0.05 and printed > 100 * mix[0]
    return CheckResult(
        ok,
        f"n1-n4 over a full swing of 0.5 rad: max drift {still:.1e} px; "
        f"n1 + n3: {mix[0]:.3g} px at 0.02 rad, {mix[1]:.3g} px at 0.01 "
        f"(ratio {ratio:.2f}, second-order prediction {pred[1]:.3g} px, "
        f"{rel:.1%} off); printed n4 at 0.02 rad: {printed:.3g} px",
    )


def check_feddema() -> CheckResult:
    """For three points the condition number falls as they spread out over the image."""
    spreads = (0.05, 0.1, 0.2, 0.3)
    conds = [solve(LESSON.resolve({"n_points": 3, "spread": s}))["cond"] for s in spreads]
    ok = all(a > b for a, b in zip(conds, conds[1:], strict=False)) and conds[0] > 4 * conds[-1]
    return CheckResult(ok, "cond(J), 3 points, spread " + ", ".join(
        f"{s:g}: {c:.4g}" for s, c in zip(spreads, conds, strict=True)))  # fmt: skip


CHECKS = (
    Check("null-space-53", "J n = 0 for the vectors (53) (n4 corrected; the printed n4 fails)",
          check_null_vectors),
    Check("least-squares-50-52", "(50) solves the normal equations, (52) is the minimum-norm "
          "exact solution, b acts only when k < m", check_least_squares),
    Check("image-still-in-null-space", "moving the camera along the null space leaves the "
          "image still (a mix drifts at second order)", check_image_still),
    Check("feddema-condition", "spreading the features lowers the condition number",
          check_feddema),
)  # fmt: skip

LESSON = Lesson(
    id=ID,
    section="V-C",
    title="Inverting the image Jacobian: pseudo-inverses and the null space",
    summary="k = m, k > m, k < m by the number of points; the pseudo-inverses (50) and (52), "
    "the general solution (49) with a free vector b; moving the camera along the null space "
    "(53) of one point leaves its image still.",
    equations=EQUATIONS,
    params=PARAMS,
    steps=STEPS,
    build=build,
    configure=configure,
    checks=CHECKS,
    viewpoint=((-0.6, -1.4, 1.2), (0.5, 0.0, 0.6)),
)
