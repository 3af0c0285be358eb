"""How lesson 4a-point-to-point's run is drawn (tutorial IV-A, eqs 20-28): the camera in use
and its image (S, P and, for EOL, where the error sends them), the true and the believed arm,
P's velocity (eq 12), the error plots against ``E0 exp(-k t)``, and a readout of the law and
of where it must end.
"""

from __future__ import annotations

import numpy as np

from app.control.endpoint import Endpoint
from app.core import geometry as geo
from app.core.fault import ServoFault
from app.course.runs.station import INTRINSICS
from app.course.view import ArrowSet, CameraView, Frame, ImagePanel, Plot, PointSet, Polyline, View
from app.course.views.station import (
    BELIEVED,
    FIXED_FRUSTUM_M,
    GOAL,
    HAND_FRUSTUM_M,
    TOOL,
    TRAIL_SAMPLES,
    arm_lines,
    camera_image,
    positive,
)
from app.imaging.palette import HAND_ROTATION, MID_GREY, TO_GOAL, TRUE_VALUE
from app.imaging.render import CURRENT, DESIRED, ERROR, TRAIL
from app.sim.stages.station import CameraMount, Screw
from app.sim.station_loop import PointToPointLoop, StationLoop
from app.world.configurations import arm_skeleton_world

__all__ = ["LAWS", "draw_view", "error_plots"]

LAWS = {  # (camera, endpoint): the law, as the readout writes it
    (CameraMount.FIXED, Endpoint.EOL): "u3 = −k (x̂_e(ᵉP) − x̂_c(ᶜŜ)), eq (21)",
    (CameraMount.FIXED, Endpoint.ECL): "u3 = −k x̂_c(ᶜP̂ − ᶜŜ), eq (24)",
    (CameraMount.EYE_IN_HAND, Endpoint.EOL): "ᵉu3 = −k (ᵉP − ᵉx̂_c(ᶜŜ)), eq (23)",
    (CameraMount.EYE_IN_HAND, Endpoint.ECL): "ᵉu3 = −k ᵉx̂_c(ᶜP̂ − ᶜŜ), eq (25)",
}


def _image(run: PointToPointLoop, failed: str) -> np.ndarray:
    """What the camera in use sees (RGB)."""
    scene = run.scene
    P, S = scene.tool_world(), scene.S[0]
    trail = run.tool_path(TRAIL_SAMPLES)
    marks = [("ring", S, DESIRED, "S"), ("dot", P, CURRENT, "")]
    if run.fixed_camera:
        lines = [*arm_lines(run.arm.true, P), (trail, TRAIL, 1)]
        if run.endpoint == Endpoint.EOL and np.linalg.norm(run.S_believed() - S) > 1e-4:
            marks.append(("cross", run.S_believed(), ERROR, "S as believed"))
        caption = "fixed camera"
    else:
        lines = []
        if run.endpoint == Endpoint.EOL:  # where (23) brings S here: ^cS = ^c x_e_hat(^eP)
            T_cam_ee_hat = geo.inverse(run.calibration.T_ee_cam_hat)
            S_cam_goal = geo.transform_points(T_cam_ee_hat, scene.P_ee)
            goal_world = geo.transform_points(run.T_world_cam(), S_cam_goal)[0]
            if np.linalg.norm(goal_world - P) > 1e-4:
                marks.append(("cross", goal_world, ERROR, "EOL brings S here"))
        caption = "hand camera (eye-in-hand): the fingertip stays put, S moves"
    return camera_image(scene.camera, run.T_world_cam(), marks, lines, caption, failed)


def error_plots(run: StationLoop, title: str) -> list[Plot]:
    """The error seen and the true one against ``E0 exp(-k t)`` (log scale), and the hand's
    rotation since the start."""
    t = run.column("t")
    return [
        Plot(
            f"{title} [mm] (log scale)",
            t,
            (
                ("seen by the controller [mm]", positive(run.column("error_mm")), TOOL),
                ("true [mm]", positive(run.column("true_mm")), TRUE_VALUE),
                ("E0 exp(−k t) [mm]", positive(run.column("reference_mm")), MID_GREY),
            ),
            log_y=True,
        ),
        Plot(
            "the hand's rotation since the start [deg]",
            t,
            (("rotation [deg]", run.column("rotation_deg"), HAND_ROTATION),),
        ),
    ]


def _readout(run: PointToPointLoop, now_err: float | None, now_true: float) -> str:
    camera, endpoint, screw = run.mount, run.endpoint, run.screw
    full = screw != Screw.THREE_DOF
    lines_md = [
        f"**{camera} camera, {endpoint}, {screw}**: {LAWS[(camera, endpoint)]}"
        + ("; then u = A(P)⁺ u3, eq (27)" if full and camera == CameraMount.FIXED else "")
        + ("; then ᵉu = A(ᵉP)⁺ ᵉu3, eq (28)" if full and camera != CameraMount.FIXED else ""),
        (f"error the controller sees ‖E‖ = {now_err:.3f} mm; " if now_err is not None else "")
        + f"true ‖P − S‖ = {now_true:.3f} mm",
    ]
    if endpoint == Endpoint.EOL:
        if camera == CameraMount.FIXED:
            lines_md.append(
                f"EOL ends where x̂_e(ᵉP) = x̂_c(ᶜS): the camera error moves S by "
                f"{1e3 * np.linalg.norm(run.S_believed() - run.scene.S[0]):.2f} mm, the kinematic "
                f"model misplaces P by {run.kinematic_offset_mm():.2f} mm (now)"
            )
        else:
            lines_md.append(
                f"eq (23) ends {run.hand_eol_end_mm():.2f} mm from S: the hand-eye error alone; "
                f"the kinematic model (off by {run.kinematic_offset_mm():.2f} mm at the tool) "
                "does not enter"
            )
    else:
        lines_md.append("ECL: the error vanishes only when the camera sees P on S")
    k, T = run.task.gain, run.settings.period
    e = run.column("error_mm")
    if len(e) > 2 and e[-2] > 0:
        lines_md.append(
            f"per sample the error shrinks by {e[-1] / e[-2]:.4f} (1 − kT = "
            f"{1 - k * T:.4f}; exp(−kT) = {np.exp(-k * T):.4f})"
        )
    lines_md.append(
        f"hand turned {run.rotation_deg():.2f}° since the start"
        + (" · **a joint reached its limit**" if run.limited else "")
    )
    return "\n\n".join(lines_md)


def draw_view(run: PointToPointLoop) -> View:
    """The lesson's view of its loop."""
    endpoint = run.endpoint
    arm = run.arm
    failed = run.stop_reason if run.stop_reason and run.stop_reason != "converged" else ""
    image = _image(run, failed)
    T_world_cam = run.T_world_cam()
    intr = INTRINSICS
    fixed = run.fixed_camera
    cam_name = "fixed camera" if fixed else "hand camera"
    size = FIXED_FRUSTUM_M if fixed else HAND_FRUSTUM_M
    cameras = [CameraView(cam_name, T_world_cam, intr.fov_y_rad, intr.aspect, TOOL, image, size)]
    if run.camera_error:
        hats = run.calibration
        believed = hats.T_world_cam_hat if fixed else (arm.T_world_ee() @ hats.T_ee_cam_hat)
        cameras.append(
            CameraView(
                "believed camera", believed, intr.fov_y_rad, intr.aspect, BELIEVED, scale=size
            )
        )
    P, S = run.scene.tool_world(), run.scene.S[0]
    points = [PointSet("S", S[None], GOAL, 0.022), PointSet("tool point P", P[None], TOOL)]
    lines = [Polyline("tool path", np.vstack([run.tool_path(), P[None]]), TOOL, trail=True)]
    if not arm.error.zero:
        lines.append(
            Polyline(
                "the arm the controller believes",
                arm_skeleton_world(arm.believed)[:-1],
                BELIEVED,
                0.006,
            )
        )
        if endpoint == Endpoint.EOL and fixed:
            points.append(PointSet("P as believed", run.tool_believed()[None], BELIEVED, 0.014))
    if fixed and endpoint == Endpoint.EOL and run.camera_error:
        points.append(PointSet("S as believed", run.S_believed()[None], BELIEVED, 0.016))
    velocity = np.zeros(3)
    if not run.stop_reason:
        try:
            s = run.preview()
            v_world = geo.screw_transform(arm.T_world_ee() @ s.T_ee_frame, s.screw)
            velocity = v_world[:3] + np.cross(v_world[3:], P)  # (12): the velocity of P
        except ServoFault:
            pass
    arrows = [
        ArrowSet("P to S", P[None], (S - P)[None], TO_GOAL),
        ArrowSet("velocity of P x 0.5 s", P[None], velocity[None], TOOL, 0.5),
    ]
    now_err, now_true = run.last("error_mm"), run.last("true_mm")
    if now_true is None:
        now_true = 1e3 * float(np.linalg.norm(P - S))
    return View(
        frames=[Frame("world", np.eye(4), 0.2, "0"), Frame("hand", arm.T_world_ee(), 0.08, "e")],
        cameras=cameras,
        points=points,
        arrows=arrows,
        lines=lines,
        arm_q=arm.q.copy(),
        images=[ImagePanel("camera", image, "what the camera in use sees")],
        plots=error_plots(run, "‖E‖ and ‖P − S‖"),
        readout=_readout(run, now_err, now_true),
        metric=f"‖P − S‖ = {now_true:.2f} mm"
        + (f" (controller sees {now_err:.2f} mm)" if now_err is not None else " (press Play)"),
    )
