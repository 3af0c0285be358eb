"""What lesson 5e-stereo-line shows (the rig, the tool on the arm, the lines, both images, the
errors (58) and the Jacobian (59) in the readout) and its loop: the point-to-line servo of
:class:`app.sim.stereo_line_loop.StereoLineServo` on the Panda, one sample per camera period."""

from __future__ import annotations

import numpy as np

from app.control import stereo as sv
from app.course.lesson import ParamError
from app.course.view import SCREW_COLUMNS, Frame, Plot, PointSet, Polyline, View, markdown_matrix
from app.course.views.stereo import rig_views
from app.course.views.stereo_images import line_task_image
from app.imaging import palette
from app.robot.devices import PandaArm
from app.sim.pipeline import LoopSettings
from app.sim.stages.stereo import StereoCell
from app.sim.stereo_line_loop import Sight, StereoLineServo, to_line_m
from lessons.s5e2_stereo_line.scene import (
    PERIOD_S,
    PIVOT,
    RANK_TOL_SEEN,
    SINGULAR_DEG,
    TASKS,
    TOLERANCE_PX,
    TRAIL,
    make_rig,
    stationing_points,
    tool_points_ee,
)

RUN_STEPS = 500  # what a headless run (`vservo run`) takes at most
MAX_STEPS = 100_000  # the browser's run goes on until it stops


# --- the loop ----------------------------------------------------------------------------------
def build(params) -> StereoLineServo:
    rig = make_rig()  # the truth: it makes the images
    arm = PandaArm()
    P_ee = tool_points_ee(arm)
    S = stationing_points(rig, params["line_tilt_deg"], P_ee)
    for cam in rig.cameras:
        if not np.all(np.isfinite(cam.measure(S))):
            raise ParamError(f"a stationing point is outside {cam.name}'s image")
    settings = LoopSettings(period=PERIOD_S, noise_px=params["noise_px"], max_steps=MAX_STEPS)
    return StereoLineServo(StereoCell(arm, rig, P_ee, S), make_rig(params),
                           TASKS[params["task"]], params["gain"], TOLERANCE_PX, settings,
                           RUN_STEPS, params["seed"], {"params": dict(params)},
                           LineView())  # fmt: skip


def configure(loop: StereoLineServo, params) -> None:
    tasks = TASKS[params["task"]]
    task_changed = tasks != loop.tasks
    loop.tasks, loop.law.gain = tasks, params["gain"]
    loop.settings.noise_px = params["noise_px"]
    loop.believed = make_rig(params)
    loop.meta["params"] = dict(params)
    if task_changed and loop.converged:
        loop.stop_reason = None  # converged on the old task: Play goes on with the new one


# --- the view ----------------------------------------------------------------------------------
def _readout(loop: StereoLineServo, sight: Sight, P: np.ndarray) -> str:
    rig, S, tasks = loop.rig, loop.S, loop.tasks
    J, e = sight.jacobian(tasks)
    lam3 = np.tile([f**3 for f in sight.focals], len(tasks))  # per row of (58)
    s = np.linalg.svd(J, compute_uv=False)
    rank = int(np.sum(s > RANK_TOL_SEEN * s[0]))
    dist = sight.distances_px(tasks)
    rows = "\n".join(
        f"| P{t.point + 1} to {'L' if t.line == (0, 1) else 'M'} | {c + 1} | "
        f"{e[2 * j + c] / lam3[2 * j + c]:+.1e} | {dist[2 * j + c]:.3f} | "
        f"{1e3 * to_line_m(S, P, t.point):.3f} |"
        for j, t in enumerate(tasks)
        for c in range(2)
    )
    angle = np.degrees(sv.plane_angle(rig[0].centre_world, rig[1].centre_world, S[0], S[1]))
    text = (
        f"**the errors (58)**, one triple product (57) per task and camera:\n\n"
        f"| task | cam | e / λ³ | image [px] | 3D [mm] |\n"
        f"|---|---|---|---|---|\n{rows}\n\n"
        f"**the Jacobian (59)** / λ³, {J.shape[0]}x6, for the tool screw "
        f"[Tx Ty Tz ωx ωy ωz] about the tip in base axes:\n\n"
        f"{markdown_matrix(J / lam3[:, None], 3, SCREW_COLUMNS)}\n\n"
        f"(rotations about the tip do not move it: P1's rows have no rotation part)\n\n"
        f"singular values / λ³: {', '.join(f'{x / lam3[0]:.2e}' for x in s)} — "
        f"**rank {rank}** of {J.shape[0]} (below 1e-6 of the largest counts as zero)\n\n"
        f"angle between the planes (C1, S1, S2) and (C2, S1, S2): **{angle:.2f}°**"
    )
    if angle < SINGULAR_DEG:
        text += (
            "\n\n**singular configuration**: S1, S2 and both optical centres lie in one plane. "
            "Both cameras measure only the distance to that plane: a point can sit on the "
            "image line in both images and still be off L. In that plane J has rank 1 (σ_min "
            f"/ σ_max = {s[-1] / s[0]:.1e} here; at rounding level with exact calibration, "
            "larger when the believed cameras' planes do not quite coincide)."
        )
    if loop.limited is not None:
        text += "\n\nThe arm reached a joint or velocity limit on the way."
    return text


class LineView:
    """What the browser shows of a run (``LineView()(loop)``): the images measure the tool
    now, with the run's pixel noise drawn from the view's own generator."""

    def __init__(self):
        self.rng = np.random.default_rng()

    def __call__(self, loop: StereoLineServo) -> View:
        return _draw(loop, self.rng)


def _draw(loop: StereoLineServo, rng: np.random.Generator) -> View:
    rig, S, tasks = loop.rig, loop.S, loop.tasks
    P = loop.tool_world()
    sight = Sight.measured(loop.believed, P, S, loop.settings.noise_px, rng)
    six = len(tasks) == 3
    d = (S[0] - S[1]) / np.linalg.norm(S[0] - S[1])
    A, B = PIVOT - 0.45 * d, PIVOT + 0.35 * d
    fans = [
        Polyline(f"plane of {cam.name}", np.array([cam.centre_world, A, B, cam.centre_world]),
                 cam.color, 0.002)
        for cam in rig.cameras
    ]  # fmt: skip
    lines = [
        Polyline("line L", np.array([A, B]), palette.TOOL_GOAL, 0.005),
        *fans,
        Polyline("rod", P[:2], palette.TOOL_BODY, 0.008),
        Polyline("crossbar", np.array([(P[0] + P[1]) / 2.0, P[2]]), palette.TOOL_BODY, 0.006),
    ]
    if six:
        m = (S[3] - S[2]) / np.linalg.norm(S[3] - S[2])
        M_ends = np.array([S[2] - 0.1 * m, S[3] + 0.08 * m])
        lines.append(Polyline("line M", M_ends, palette.SECOND_LINE, 0.004))
    trail = loop.trail(TRAIL)
    if len(trail) > 1:
        lines.append(Polyline("trail of P1", trail, palette.TOOL_TRAIL, 0.002, trail=True))
    if sight.seen:
        images = [line_task_image(rig, sight, i, tasks, rig[i].measure(trail)) for i in range(2)]
        readout = _readout(loop, sight, P)
    else:
        images = [None, None]
        readout = "**a point is outside a camera's image**: the errors (58) are undefined."
    captions = [
        f"camera {i + 1}: L (red), the error (magenta), camera {2 - i}'s epipolar line of P1 (blue)"
        for i in range(2)
    ]
    frusta, panels = rig_views(rig, images, captions)
    rows = loop.recorder.rows
    t = np.array(rows["t"])
    pos = lambda key: np.array([max(v, 1e-9) for v in rows[key]])  # noqa: E731
    constrained = sorted({task.point for task in tasks})
    plots = [
        Plot("image distance to the line [px] (log)", t, (("max over rows", pos("image_px")),),
             log_y=True),
        Plot("3D distance to the line [mm] (log)", t,
             tuple((f"P{i + 1}", pos(f"P{i + 1}_to_line_mm"), palette.TOOL_POINTS[i])
                   for i in constrained), log_y=True),
        Plot("σ_min / σ_max of J (log)", t, (("J", pos("sigma_ratio")),), log_y=True),
    ]  # fmt: skip
    names = ", ".join(f"P{i + 1}" for i in constrained)
    if len(loop.recorder):
        worst = max(rows[f"P{i + 1}_to_line_mm"][-1] for i in constrained)
        metric = f"image {rows['image_px'][-1]:.3f} px · 3D {worst:.3f} mm (worst of {names})"
    else:
        metric = "press Play"
    return View(
        frames=[Frame("base", np.eye(4), 0.15, "0")],
        cameras=frusta,
        points=[PointSet(f"P{i + 1}", P[i][None], palette.TOOL_POINTS[i], 0.014) for i in range(3)]
        + [PointSet("S1, S2", S[:2], palette.TOOL_GOAL, 0.016)]
        + ([PointSet("S3, S4", S[2:], palette.SECOND_LINE, 0.016)] if six else []),
        lines=lines,
        arm_q=loop.arm.q.copy(),
        images=panels,
        plots=plots,
        readout=readout,
        metric=metric,
    )
