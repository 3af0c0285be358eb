"""Lesson 5e-stereo-line's checks: (59) is the derivative of (58), the goal is calibration
free, and the Jacobian's rank falls when L is coplanar with both optical centres."""

from __future__ import annotations

import numpy as np

from app.control import stereo as sv
from app.core import geometry as geo
from app.course.lesson import Check, CheckResult, Claim, resolve_params
from app.robot.devices import PandaArm
from app.sim.stereo_line_loop import Sight
from app.world.stereo_rig import StereoRig
from lessons.s5e2_stereo_line.content import PARAMS
from lessons.s5e2_stereo_line.scene import (
    ID,
    RANK_TOL,
    TASKS,
    Task,
    goal_pose,
    line_direction,
    make_rig,
    stationing_points,
    tool_points_ee,
)
from lessons.s5e2_stereo_line.view import build

DEFAULTS = {p.name: p.default for p in PARAMS}
ERRORS_SET = dict(focal_error_pct=10.0, principal_point_error_px=15.0,
                  camera_rotation_error_deg=3.0, camera_position_error_mm=30.0)  # fmt: skip


def _resolve(**values) -> dict:
    """The lesson's parameter values: its defaults, overridden by ``values``."""
    return resolve_params(PARAMS, ID, values)


def _goal_points(rig: StereoRig, tilt_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """(tool points at the rigid goal, stationing points) for the line tilted ``tilt_deg``."""
    P_ee = tool_points_ee(PandaArm())
    S = stationing_points(rig, tilt_deg, P_ee)
    return geo.transform_points(goal_pose(line_direction(rig, tilt_deg), P_ee), P_ee), S


def check_jacobian() -> CheckResult:
    """(59) stacked for 2, 4 and 6 DOF against a central difference of (58) under the tool's
    screw about the tip, at 10 random tool poses near the start, for 3 random screws each."""
    rig, rng, h = make_rig(), np.random.default_rng(7), 1e-6
    P_goal, S = _goal_points(rig, DEFAULTS["line_tilt_deg"])
    worst = 0.0
    for _ in range(10):
        xi = np.concatenate([rng.uniform(-0.05, 0.05, 3), rng.uniform(-0.2, 0.2, 3)])
        P = geo.transform_points(geo.exp_screw(xi, 1.0), P_goal)
        for tasks in TASKS.values():
            J, _ = Sight.measured(rig, P, S, 0.0, rng).jacobian(tasks)
            for _ in range(3):
                u = rng.normal(size=6) * [0.1, 0.1, 0.1, 1.0, 1.0, 1.0]
                moved = [
                    P[0] + geo.transform_points(geo.exp_screw(u, s), P - P[0]) for s in (h, -h)
                ]
                e = [Sight.measured(rig, M, S, 0.0, rng).jacobian(tasks)[1] for M in moved]
                fd = (e[0] - e[1]) / (2 * h)
                worst = max(worst, float(np.abs(J @ u - fd).max() / np.abs(fd).max()))
    return CheckResult.of(
        f"10 poses x 3 tasks x 3 screws: |J u - finite difference| <= {worst:.1e} of the "
        "largest rate",
        Claim.below("finite-difference", worst, 1e-6),
    )


def check_calibration_free() -> CheckResult:
    """With wrong focal lengths, principal points and camera poses, (57) from the pixels still
    vanishes on L (to rounding) and not 1 mm off it; and every task servoes to its lines."""
    rig, rng = make_rig(ERRORS_SET), np.random.default_rng(8)
    _, S = _goal_points(rig, DEFAULTS["line_tilt_deg"])
    on, off = [], []
    for s in rng.uniform(-0.2, 0.3, 20):
        P = np.tile(S[1] + s * (S[0] - S[1]), (3, 1))
        n = np.cross(S[0] - S[1], rng.normal(size=3))
        for X, out in ((P, on), (P + 1e-3 * n / np.linalg.norm(n), off)):
            out.append(
                np.abs(Sight.measured(rig, X, S, 0.0, rng).jacobian(TASKS[Task.TWO_DOF])[1]).max()
            )
    ratio = max(on) / min(off)
    parts = [f"|e| on L / |e| 1 mm off L <= {ratio:.1e}"]
    claims = [Claim.below("zero-on-line", ratio, 1e-9)]
    for task, tasks in TASKS.items():
        loop = build(_resolve(task=task, **ERRORS_SET))
        trace = loop.run()
        dist = max(trace.columns[f"P{t.point + 1}_to_line_mm"][-1] for t in tasks)
        key = task.value.lower()
        claims += [
            Claim.holds(f"{key}-converged", loop.converged),
            Claim.below(f"{key}-on-lines-mm", dist, 0.01),
        ]
        parts.append(f"{task}: {dist * 1e3:.1f} µm at t = {loop.t:.2f} s")
    return CheckResult.of("; ".join(parts), *claims)


def _ranks(tilt_deg: float) -> tuple[list[int], list[float]]:
    rig = make_rig()
    P, S = _goal_points(rig, tilt_deg)
    ranks, ratios = [], []
    for tasks in TASKS.values():
        J, _ = Sight.measured(rig, P, S).jacobian(tasks)
        s = np.linalg.svd(J, compute_uv=False)
        ranks.append(int(np.sum(s > RANK_TOL * s[0])))
        ratios.append(float(s[-1] / s[0]))
    return ranks, ratios


def check_singular_rank() -> CheckResult:
    """At the goal, J has full rank 2, 4, 6; with L in a plane with both optical centres it has
    rank 1, 2, 4, and a motion of P1 in that plane, across L, is not seen (J's null space);
    sigma_min / sigma_max of the 2-DOF J falls steadily as L turns into that plane."""
    rig = make_rig()
    full, _ = _ranks(DEFAULTS["line_tilt_deg"])
    singular, _ = _ranks(0.0)
    tilts = (20.0, 10.0, 5.0, 2.0, 1.0, 0.5)
    ratios = [_ranks(a)[1][0] for a in tilts]
    P, S = _goal_points(rig, 0.0)
    J, _ = Sight.measured(rig, P, S).jacobian(TASKS[Task.TWO_DOF])
    C1, C2 = rig[0].centre_world, rig[1].centre_world
    d = (S[0] - S[1]) / np.linalg.norm(S[0] - S[1])
    n = np.cross(C2 - C1, S[0] - C1)
    n /= np.linalg.norm(n)
    across = np.cross(n, d)  # in the plane, across L
    unseen = np.linalg.norm(J[:, :3] @ across) / np.linalg.norm(J[:, :3] @ n)
    angle = sv.plane_angle(C1, C2, S[0], S[1])
    falls = all(a > b for a, b in zip(ratios[:-1], ratios[1:], strict=True))
    return CheckResult.of(
        f"ranks {full} at {DEFAULTS['line_tilt_deg']:.0f}°, {singular} at 0°; across L in the "
        f"plane: {unseen:.1e} of a push out of it; planes {np.degrees(angle):.1e}°; 2-DOF σ "
        f"ratio at {tilts}°: " + ", ".join(f"{r:.1e}" for r in ratios),
        Claim.equal("full-ranks", full, [2, 4, 6]),
        Claim.equal("singular-ranks", singular, [1, 2, 4]),
        Claim.below("across-L-unseen", unseen, 1e-9),
        Claim.below("planes-coincide-rad", angle, 1e-12),
        Claim.holds("sigma-ratio-falls", falls),
    )


def check_singular_run() -> CheckResult:
    """At the singular configuration the images are satisfied with P1 off L; 2° away, not."""
    singular = build(_resolve(line_tilt_deg=0.0))
    near = build(_resolve(line_tilt_deg=2.0))
    last = [loop.run().columns for loop in (singular, near)]
    d0, d2 = (columns["P1_to_line_mm"][-1] for columns in last)
    return CheckResult.of(
        f"tilt 0°: image {last[0]['image_px'][-1]:.1e} px, P1 {d0:.1f} mm from L; "
        f"tilt 2°: {d2 * 1e3:.1f} µm",
        Claim.holds("singular-converged", singular.converged),
        Claim.above("singular-P1-off-L-mm", d0, 10.0),
        Claim.holds("near-converged", near.converged),
        Claim.below("near-P1-on-L-mm", d2, 0.01),
    )


CHECKS = (
    Check("jacobian-59", "(59) stacked for 2, 4 and 6 DOF is the derivative of (58)",
          check_jacobian),
    Check("calibration-free", "with camera calibration errors the errors vanish on the line "
          "and every task converges onto its lines (image error zero, 3D below 0.01 mm)",
          check_calibration_free),
    Check("singular-rank", "the Jacobian loses rank when L is coplanar with both optical "
          "centres; the motion across L in that plane is unobserved", check_singular_rank),
    Check("singular-run", "at the singular configuration zero image error leaves P1 off L",
          check_singular_run),
)  # fmt: skip
