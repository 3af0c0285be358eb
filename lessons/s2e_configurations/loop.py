"""Lesson 2e's loop: the workcell in time. The arm moves, every camera's image is recorded
(how far the board moved in it), and a calibration is recomputed when its parameters change
(at the next tick); the measurements and the calibrations are :mod:`app.calibration.workcell`'s.
"""

from __future__ import annotations

import numpy as np

from app.calibration.workcell import calibrate, calibration_key, renderers
from app.core import geometry as geo
from app.core.camera import Camera
from app.course.scene_loop import SceneLoop
from app.world.configurations import Workcell
from lessons.s2e_configurations.choices import Configuration
from lessons.s2e_configurations.motion import calibrations, head_turned_deg, moved_px, place_arm
from lessons.s2e_configurations.view import draw


def build(params) -> SceneLoop:
    """A new workcell at the start posture; calibrations for ``params``."""
    loop = SceneLoop(params, draw=draw, advance=advance, run_steps=100, metrics=metrics)
    cell = Workcell()
    loop.state.update(cell=cell, arm_t0=0.0, arm_mode=params["arm"], start_px={})
    loop.state["wide_renderer"] = renderers()[1]
    loop.state["hand_renderer"] = renderers()[0]
    texture, side = loop.state["hand_renderer"].texture_rgb_square()
    loop.state["texture"] = (texture, side)
    configure(loop, params)
    return loop


def configure(loop: SceneLoop, params) -> None:
    """Apply the parameters (all live): recalibrate when a calibration parameter changed."""
    loop.params = dict(params)
    if loop.state.get("arm_mode") != params["arm"]:
        loop.state["arm_mode"] = params["arm"]
        loop.state["arm_t0"] = loop.t  # a tour starts at its first station
    key = calibration_key(params)
    if loop.state.get("calibration_key") != key:
        loop.state["calibration_key"] = key
        loop.state["calibrations"] = calibrate(*key)
    place_arm(loop, loop.t)


def _board_centre_px(cell: Workcell) -> dict[str, np.ndarray]:
    out = {}
    for name, (T_world_cam, intrinsics) in cell.cameras().items():
        P = geo.transform_points(geo.inverse(T_world_cam), cell.T_world_board[:3, 3][None])
        out[name] = Camera(intrinsics).project(P).px[0]
    return out


def advance(loop: SceneLoop, dt: float) -> None:
    """Record where the board is in each image now, then move the arm to ``t + dt``."""
    cell: Workcell = loop.state["cell"]
    centres = _board_centre_px(cell)
    start = loop.state["start_px"]
    for name, p in centres.items():
        start.setdefault(name, p)
    pan, tilt = cell.head.aim(cell.arm.T_world_ee()[:3, 3])
    axis = cell.agile_T_world_cam()[:3, 2]
    first_axis = loop.state.setdefault("agile_axis", axis)
    loop.record(
        **{f"{n.replace('-', '_')}_moved_px": float(np.linalg.norm(p - start[n]))
           for n, p in centres.items()},
        head_pan_deg=np.degrees(pan),
        head_tilt_deg=np.degrees(tilt),
        agile_turned_deg=np.degrees(np.arccos(np.clip(axis @ first_axis, -1.0, 1.0))),
    )  # fmt: skip
    place_arm(loop, loop.t + dt)


def metrics(loop: SceneLoop) -> dict:
    """The calibrations' errors against the truth, and how far things moved in the images."""
    cal = calibrations(loop)
    i, he = cal.intrinsic, cal.hand_eye
    mm, deg = he.errors
    return {
        "intrinsic_ok": i.ok,
        "fx_error_px": float(i.focal_error_px[0]),
        "fy_error_px": float(i.focal_error_px[1]),
        "cx_error_px": float(i.principal_point_error_px[0]),
        "cy_error_px": float(i.principal_point_error_px[1]),
        "reprojection_rms_px": i.rms_px,
        "hand_eye_ok": he.ok,
        "hand_eye_error_mm": mm,
        "hand_eye_error_deg": deg,
        "eye_in_hand_moved_px": moved_px(loop, Configuration.EYE_IN_HAND),
        "fixed_moved_px": moved_px(loop, Configuration.FIXED),
        "agile_moved_px": moved_px(loop, Configuration.AGILE),
        "agile_turned_deg": head_turned_deg(loop),
    }
