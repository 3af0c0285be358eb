"""Lesson 4a-point-to-line's checks: one point (29) and two points (30)-(31) reach the line at
the rate ``k |S2 - S1|^2``, with error Jacobians of rank 2 and 4 (the constraints' degrees);
the free motions (slide along, turn about the line) leave the error alone, a push across it
is resisted."""

from __future__ import annotations

import numpy as np

from app.course.lesson import Check, CheckResult, Claim
from app.course.runs.point_to_line import Points
from app.course.runs.station import PERIOD_S
from lessons.s4a2_point_to_line.loop import run_headless

SLUG = {Points.ONE: "one-point", Points.TWO: "two-points"}  # in the claims' names
RANK = {Points.ONE: 2, Points.TWO: 4}  # the degree of each constraint


def check_converges() -> CheckResult:
    """Both tasks reach the line; the tip's distance shrinks by ``1 - k L^2 T`` per sample
    (the sampled exp(-k L^2 t)); the error Jacobians have rank 2 and 4 there."""
    converged, parts, claims, true_end = True, [], [], []
    tol = 0.01
    for points in Points:
        loop = run_headless(points=points, tolerance_mm=tol)
        m = loop.metrics()
        d1 = loop.column("d1_mm")
        ratio = d1[1:] / d1[:-1]
        expected = 1.0 - loop.rate() * PERIOD_S
        worst = float(np.max(np.abs(ratio - expected))) if ratio.size else np.inf
        converged &= loop.converged
        true_end.append(m["final_true_distance_mm"])
        claims += [
            Claim.equal(f"rank-{SLUG[points]}", m.get("error_jacobian_rank"), RANK[points]),
            Claim.below(f"per-sample-ratio-{SLUG[points]}", worst, 1e-3),
        ]
        if points == Points.TWO:
            claims.append(Claim.below("rod-angle-deg", m["final_angle_deg"], 0.05))
        parts.append(
            f"{points.label}: converged={loop.converged} in {m['time_s']:.2f} s, true "
            f"distance {m['final_true_distance_mm']:.4f} mm, rod {m['final_angle_deg']:.3f}"
            f" deg off the line, per-sample ratio of P1's distance within {worst:.1e} "
            f"of 1 - kL^2 T = {expected:.4f}, rank of dE/du = {m.get('error_jacobian_rank')}"
        )
    return CheckResult.of(
        "; ".join(parts),
        Claim.holds("all-converge", converged),
        Claim.below("true-distance-mm", max(true_end), tol),
        *claims,
    )


def check_free_motions() -> CheckResult:
    """Sliding along and turning about the line, added from the start, leave the distance
    history unchanged (within 1 % of the largest) and the run on the line, while the rod
    travels and turns; a push across settles at push / (k L^2) instead."""
    base = dict(points=Points.TWO, max_time_s=8.0)
    still = run_headless(**base)
    moved = run_headless(**base, slide_mm_s=15.0, spin_deg_s=25.0)
    n = still.samples
    a, b = still.column("error_mm"), moved.column("error_mm")[:n]
    gap = float(np.max(np.abs(a - b)) / a.max())
    travel, turn = moved.free_travel()
    on = moved.column("error_mm")[n:]
    largest, last = (float(on.max()), float(on[-1])) if on.size else (np.inf, np.inf)
    push = 10.0
    pushed = run_headless(points=Points.ONE, push_mm_s=push, max_time_s=6.0)
    expected = push / pushed.rate()
    end = float(pushed.column("d1_mm")[-1])
    return CheckResult.of(
        f"two points with slide 15 mm/s and spin 25 deg/s: distance history within "
        f"{100 * gap:.2f} % of the unmoved run; then on the line for {on.size} samples "
        f"(largest distance {largest:.4f} mm, last {last:.4f} mm) while the tip "
        f"travelled {travel:.1f} mm along it and the hand turned {turn:.1f} deg about "
        f"it; a push of {push:g} mm/s across ends at {end:.3f} mm (push / kL^2 = "
        f"{expected:.3f} mm)",
        Claim.equal("unmoved-run-stops", still.stop_reason, "converged"),
        Claim.below("history-gap", gap, 0.01),
        Claim.above("samples-on-line", on.size, 20),
        Claim.below("distance-on-line-mm", largest, moved.task.tolerance_mm),
        Claim.above("slide-travel-mm", travel, 40.0),
        Claim.above("spin-turn-deg", turn, 60.0),
        Claim.below("push-offset-mm", abs(end - expected), 0.01 * expected),
    )


CHECKS = (
    Check(
        "converges-to-the-line",
        "one point (29) and two points (30)-(31) reach the line, the distance decaying as "
        "exp(-k|S2-S1|^2 t); the error Jacobian has rank 2 and 4, the constraints' degrees",
        check_converges,
    ),
    Check(
        "free-motions-stay-free",
        "sliding along and turning about the line leave the error unchanged while the rod "
        "moves; a push across the line is resisted (settles at push / (k|S2-S1|^2))",
        check_free_motions,
    ),
)
