"""What lesson 5c shows, and its loop: the camera moved exactly along the chosen direction,
back and forth (``T_world_cam0 exp(s n)``, ``s = amount sin(2 pi t / 4 s)``)."""

from __future__ import annotations

import numpy as np

from app.control.null_space import null_space_vectors, printed_fourth_vector
from app.core import geometry as geo
from app.core.features import jacobian_point_motion
from app.course.scene_loop import SceneLoop
from app.course.view import CameraView, Frame, ImagePanel, Plot, PointSet, Polyline, View
from app.imaging import palette
from app.imaging.image_velocity import velocity_request_image
from lessons.s5c_inverse_and_null_space.content import PARAMS
from lessons.s5c_inverse_and_null_space.model import (
    ARROW_S,
    CAMERA,
    M_DOF,
    MOTION_PERIOD_S,
    T_WORLD_CAM0,
    Vector,
    image_of,
    motion_screw,
    points_cam0,
    predicted_drift_px,
    solve,
)


# --- the loop --------------------------------------------------------------------------------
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
    uv = image_of(geo.transform_points(geo.inverse(T), P_world))
    drift_px = float(np.linalg.norm((uv[0] - image_of(points_cam0(p))[0]) / CAMERA.pixel_size_m))
    loop.state["drift_px"] = max(loop.state["drift_px"], drift_px)
    loop.state["s"] = s
    loop.state["trail"] = [*loop.state["trail"][-200:], T[:3, 3].copy()]
    loop.record(s=s, drift_px=drift_px)


def build(params) -> SceneLoop:
    loop = SceneLoop(params, _draw, _advance, run_steps=int(MOTION_PERIOD_S / 0.04))
    loop.state.update(key=_settings_key(params), t0=0.0, drift_px=0.0, trail=[],
                      T_world_cam=T_WORLD_CAM0)  # fmt: skip
    return loop


def configure(loop: SceneLoop, params) -> None:
    loop.params.update(params)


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
    if p["vector"] != Vector.NONE and motion_screw(p) is None:
        lines += ["", "(I − J⁺J) b is zero here (k ≥ m, or b = 0): no null space, the camera "
                  "stays"]  # fmt: skip
    elif p["vector"] != Vector.NONE:
        moving = (f"moving along **{p['vector']}**: s = {loop.state.get('s', 0.0):+.3f} rad · "
                  f"the first point's largest image drift so far "
                  f"**{loop.state.get('drift_px', 0.0):.3g} px**")  # fmt: skip
        if p["vector"] == Vector.N4_PRINTED:  # not in the null space: the drift is first order
            moving += " (J n ≠ 0: the point moves at first order, with the camera)"
        else:
            moving += f" (second-order prediction at s = amount: {predicted_drift_px(p):.3g} px)"
        lines += ["", moving]
    return "\n".join(lines)


def _camera_image(loop: SceneLoop, sol: dict) -> np.ndarray:
    """The moving camera's view: start positions (rings), current points (dots), f_dot (green)
    and the achieved J r_dot (red), both drawn as ``ARROW_S`` of motion."""
    T = loop.state.get("T_world_cam", T_WORLD_CAM0)
    P_world = geo.transform_points(T_WORLD_CAM0, sol["P"])
    P_now = geo.transform_points(geo.inverse(T), P_world)
    achieved = sol["J"] @ sol["r_dot"] if "r_dot" in sol else np.zeros_like(sol["f_dot"])
    return velocity_request_image(
        CAMERA, sol["uv"], sol["f_dot"], achieved, image_of(P_now), P_now[:, 2] > 0, ARROW_S
    )


def _draw(loop: SceneLoop) -> View:
    sol = solve(loop.params)
    T = loop.state.get("T_world_cam", T_WORLD_CAM0)
    P_world = geo.transform_points(T_WORLD_CAM0, sol["P"])
    image = _camera_image(loop, sol)
    rays = [Polyline(f"ray {i + 1}", np.array([T[:3, 3], P]), palette.SIGHT_LINE, 0.002)
            for i, P in enumerate(P_world)]  # fmt: skip
    trail = loop.state.get("trail", [])
    if len(trail) > 1:
        rays.append(Polyline("camera path", np.array(trail), palette.CURRENT, trail=True))
    rows = loop.rows[-200:]
    plots = []
    if rows:
        plots = [Plot("first point's image drift [px]", np.array([r["t"] for r in rows]),
                      (("drift", np.array([r["drift_px"] for r in rows])),))]  # fmt: skip
    return View(
        frames=[Frame("start", T_WORLD_CAM0, 0.06, "camera at start"), Frame("world", np.eye(4),
                                                                             0.15, "0")],
        cameras=[CameraView("camera", T, CAMERA.fov_y_rad, CAMERA.aspect, image_rgb=image)],
        points=[PointSet("points", P_world, palette.SCENE_POINT, 0.02)],
        lines=rays,
        images=[ImagePanel("camera image", image, "rings: where the points started · green: "
                           "f_dot · red: J ṙ (3 s of motion)")],
        plots=plots,
        readout=_readout(loop, sol),
        metric=f"cond(J) = {sol['cond']:.4g} · k = {sol['k']}, m = 6"
        + (f" · drift {loop.state.get('drift_px', 0.0):.2g} px"
           if loop.params["vector"] != Vector.NONE else ""),
    )  # fmt: skip
