"""How lesson 4a-point-to-line's run is drawn (tutorial IV-A, eqs 29-31): the line and the
rod in the fixed camera's image and in 3D, the arrows of the motions the task leaves free
(slide along the line, turn about it) and of a push across it, the distance plots against
``E0 exp(-k |S2 - S1|^2 t)``, and a readout of the law, the rank of the error Jacobian (the
constraint's degree) and its null space.
"""

from __future__ import annotations

import contextlib

import numpy as np

from app.control.endpoint import Endpoint
from app.core.fault import ServoFault
from app.course.runs.station import INTRINSICS
from app.course.view import ArrowSet, CameraView, Frame, ImagePanel, Plot, PointSet, Polyline, View
from app.course.views.station import (
    BELIEVED,
    FIXED_FRUSTUM_M,
    GOAL,
    TOOL,
    TRAIL_SAMPLES,
    arm_lines,
    camera_image,
    positive,
)
from app.imaging.palette import (
    CONSTRAINED_PUSH,
    FREE_MOTION,
    HAND_ROTATION,
    MID_GREY,
    ROD_ANGLE,
    SECOND_TOOL_POINT,
    TO_GOAL,
    TRUE_VALUE,
)
from app.imaging.render import CURRENT, DESIRED, ERROR, TRAIL
from app.sim.stages.station import rank_and_singular_values
from app.sim.station_loop import PointToLineLoop
from app.world.configurations import arm_skeleton_world

__all__ = ["draw_view"]


def _foot(P, S) -> np.ndarray:
    """The foot of the perpendicular from each point P (N,3) to the line through S[0], S[1]."""
    d = (S[1] - S[0]) / np.linalg.norm(S[1] - S[0])
    return S[0] + np.outer((P - S[0]) @ d, d)


def _line_points(S) -> np.ndarray:
    """The drawn line: from a little beyond S1 to well past S2, through the rod and hand."""
    d = (S[1] - S[0]) / np.linalg.norm(S[1] - S[0])
    return np.array([S[0] - 0.05 * d, S[1] + 0.35 * d])


def _image(run: PointToLineLoop, failed: str) -> np.ndarray:
    S = run.scene.S
    P = run.scene.tools_world()
    trail = run.tool_path(TRAIL_SAMPLES)
    lines = [
        *arm_lines(run.arm.true, P[1]),
        (_line_points(S), DESIRED, 2),
        (P, CURRENT, 5),
        (trail, TRAIL, 1),
    ]
    if run.endpoint == Endpoint.EOL and run.camera_error:
        with contextlib.suppress(ServoFault):  # a lost point is reported by the run
            lines.append((_line_points(run.believed()[1]), ERROR, 1))
    marks = [
        ("ring", S[0], DESIRED, "S1"),
        ("ring", S[1], DESIRED, "S2"),
        ("dot", P[0], CURRENT, "P1"),
    ]
    if run.two:
        marks.append(("dot", P[1], CURRENT, "P2"))
    return camera_image(
        run.scene.camera,
        run.scene.fixed.T_world_cam,
        marks,
        lines,
        "fixed camera: the line S1-S2 (green), the rod (orange)",
        failed,
    )


def _spin_arrows(axis_point, axis, radius=0.045, n=6, length=0.03):
    """Tangent arrows on a circle about ``axis`` through ``axis_point``: a turn about it."""
    a = axis / np.linalg.norm(axis)
    e1 = np.cross(a, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
    starts = axis_point + radius * (np.outer(np.cos(angles), e1) + np.outer(np.sin(angles), e2))
    tangents = np.cross(a, starts - axis_point)
    return starts, tangents / np.linalg.norm(tangents, axis=1, keepdims=True) * length


def _readout(run: PointToLineLoop, P_hat, S_hat) -> str:
    law, push_mm_s = run.law, run.task.push_mm_s
    S, P = run.scene.S, run.scene.tools_world()
    lines = []
    if run.two:
        lines.append("**two points**: Ω = −k1 k (30), T = −k2 E_pl(P1) − Ω × P1 (31)")
    else:
        lines.append("**one point**: u = −k A(P)⁺ E_pl (29)")
    seen = law.distances_mm(P_hat, S_hat)
    true = law.distances_mm(P, S)
    names = ("P1", "P2")
    lines.append(
        "distance to the line: "
        + ", ".join(
            f"{names[i]} {seen[i]:.3f} mm (true {true[i]:.3f} mm)" for i in range(len(seen))
        )
        + f"; the rod is {law.angle_deg(P, S):.2f}° off the line"
    )
    J = law.error_jacobian(P_hat, S_hat)
    rank, s = rank_and_singular_values(J)
    slide, spin, _ = law.free_screws(P_hat, S_hat)
    free = (
        "slide along the line and any turn about P1 (4 free)"
        if not run.two
        else ("slide along the line and turn about the rod's axis (2 free)")
    )
    lines.append(
        f"error Jacobian ∂E/∂u ({J.shape[0]}×6): singular values "
        + ", ".join(f"{v:.3g}" for v in s)
        + f" → **rank {rank}**, the degree of the "
        f"constraint; null space: {free}. ‖J·slide‖ = {np.linalg.norm(J @ slide):.1e}, "
        f"‖J·spin‖ = {np.linalg.norm(J @ spin):.1e}"
    )
    lines.append(f"the distance decays at k |S2 − S1|² = {run.rate():.2f} 1/s")
    if push_mm_s != 0 and run.rate() > 0:
        lines.append(
            f"a push of {push_mm_s:g} mm/s across the line holds P1 at "
            f"{abs(push_mm_s) / run.rate():.2f} mm from it (push / (k |S2 − "
            "S1|²)): a constrained direction"
        )
    if run.settled_at is not None:
        travel, turn = run.free_travel()
        lines.append(f"since reaching the line: {travel:+.1f} mm along it, {turn:+.1f}° about it")
    if run.limited:
        lines.append("**a joint reached its limit**")
    return "\n\n".join(lines)


def draw_view(run: PointToLineLoop) -> View:
    arm, S = run.arm, run.scene.S
    failed = run.stop_reason if run.stop_reason and run.stop_reason != "converged" else ""
    image = _image(run, failed)
    intr = INTRINSICS
    cameras = [
        CameraView(
            "fixed camera",
            run.scene.fixed.T_world_cam,
            intr.fov_y_rad,
            intr.aspect,
            TOOL,
            image,
            FIXED_FRUSTUM_M,
        )
    ]
    if run.camera_error:
        cameras.append(
            CameraView(
                "believed camera",
                run.calibration.T_world_cam_hat,
                intr.fov_y_rad,
                intr.aspect,
                BELIEVED,
                scale=FIXED_FRUSTUM_M,
            )
        )
    P = run.scene.tools_world()
    shown = P if run.two else P[:1]
    lines = [
        Polyline("the line S1-S2", _line_points(S), GOAL, 0.003),
        Polyline("rod", P, TOOL, 0.008),
        Polyline("tip path", np.vstack([run.tool_path(), P[:1]]), TOOL, 0.002, trail=True),
    ]
    if not arm.error.zero:
        lines.append(
            Polyline(
                "the arm the controller believes",
                arm_skeleton_world(arm.believed)[:-1],
                BELIEVED,
                0.006,
            )
        )
    points = [PointSet("S1, S2", S, GOAL, 0.02), PointSet("tool points", shown, TOOL, 0.016)]
    arrows = [ArrowSet("to the line", shown, _foot(shown, S) - shown, TO_GOAL)]
    readout = f"stopped: {run.stop_reason}" if failed else ""
    now = run.last("error_mm")  # [mm] as the controller sees
    now = float("nan") if now is None else now
    try:
        P_hat, S_hat = run.believed()
        if run.endpoint == Endpoint.EOL and run.camera_error:
            lines.append(Polyline("the line as believed", _line_points(S_hat), BELIEVED, 0.002))
        slide, spin, push = run.law.free_screws(P_hat, S_hat)
        d, axis = slide[:3], spin[3:]
        starts, tangents = _spin_arrows(P[0], axis)
        arrows += [
            ArrowSet(
                "free: slide along the line",
                np.array([P[0], P[0]]),
                np.array([0.07 * d, -0.07 * d]),
                FREE_MOTION,
            ),
            ArrowSet("free: turn about the line", starts, tangents, FREE_MOTION),
        ]
        if run.task.push_mm_s != 0:
            arrows.append(
                ArrowSet(
                    "push across (constrained)",
                    P[:1],
                    0.06 * np.sign(run.task.push_mm_s) * push[None, :3],
                    CONSTRAINED_PUSH,
                )
            )
        readout = "\n\n".join(filter(None, [readout, _readout(run, P_hat, S_hat)]))
        now = float(run.law.distances_mm(P_hat, S_hat).max())  # now, as the readout
    except ServoFault as fault:
        readout = readout or str(fault)
    t = run.column("t")
    series = [("P1 seen [mm]", positive(run.column("d1_mm")), TOOL)]
    if run.two:
        series.append(("P2 seen [mm]", positive(run.column("d2_mm")), SECOND_TOOL_POINT))
    series += [
        ("true, farthest [mm]", positive(run.column("d_true_mm")), TRUE_VALUE),
        ("E0 exp(−k|S2−S1|² t) [mm]", positive(run.column("reference_mm")), MID_GREY),
    ]
    plots = [
        Plot("distance to the line [mm] (log scale)", t, tuple(series), log_y=True),
        Plot(
            "angle rod-line and the hand's rotation [deg]",
            t,
            (
                ("rod to line [deg]", run.column("angle_deg"), ROD_ANGLE),
                ("hand rotation since the start [deg]", run.column("rotation_deg"), HAND_ROTATION),
            ),
        ),
    ]
    return View(
        frames=[Frame("world", np.eye(4), 0.2, "0"), Frame("hand", arm.T_world_ee(), 0.08, "e")],
        cameras=cameras,
        points=points,
        arrows=arrows,
        lines=lines,
        arm_q=arm.q.copy(),
        images=[ImagePanel("camera", image, "what the fixed camera sees")],
        plots=plots,
        readout=readout,
        metric=f"distance to the line {now:.2f} mm (controller), rod "
        f"{run.law.angle_deg(P, S):.1f}° off the line",
    )
