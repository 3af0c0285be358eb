"""Lesson 5f's checks: a calibration error leaves IBVS at its goal and PBVS off it (IV-D), and
from one start PBVS has the straighter 3D path, IBVS the straighter image paths."""

from __future__ import annotations

import numpy as np

from app.core import geometry as geo
from app.course.lesson import Check, CheckResult, Claim, resolve_params
from app.sim.pose_loop import chord_deviation
from app.sim.side_by_side import SideBySide
from lessons.s5f_ibvs_vs_pbvs.content import ID, PARAMS
from lessons.s5f_ibvs_vs_pbvs.measure import (
    GOAL_MM,
    final_distances_mm,
    hand_paths,
    image_straightness,
)
from lessons.s5f_ibvs_vs_pbvs.view import build

MOUNT_ERRORS = ((0.0, 0.0), (5.0, 1.0), (10.0, 2.0))  # (mm, deg) of the believed mount
FOCAL_ERROR = 0.2
TIGHT = dict(tolerance_px=1e-3, tolerance_mm=1e-3, max_steps=3000)


def _run(**over) -> SideBySide:
    pair = build(resolve_params(PARAMS, ID, over))
    pair.run()
    return pair


def predicted_pbvs_miss_mm(pair: SideBySide) -> float:
    """Where PBVS EOL ends (IV-D; perfect intrinsics, no noise): the camera in the goal
    camera's frame is ``X^-1 X-hat`` (X = e_x_c true, X-hat believed); its distance [mm]."""
    scene = pair.second.scene
    D = geo.inverse(scene.device.T_ee_cam) @ pair.second.T_mount_believed()
    return 1e3 * float(np.linalg.norm(D[:3, 3]))


def check_calibration() -> CheckResult:
    ends, mismatch = [], 0.0
    for mm, deg in MOUNT_ERRORS:
        pair = _run(**TIGHT, hand_eye_error_mm=mm, hand_eye_error_deg=deg)
        ends.append(final_distances_mm(pair))
        mismatch = max(mismatch, abs(ends[-1][1] - predicted_pbvs_miss_mm(pair)))
    focal = final_distances_mm(_run(**TIGHT, focal_error=FOCAL_ERROR))
    ibvs = [e[0] for e in ends] + [focal[0]]
    pbvs = [e[1] for e in ends]
    text = ", ".join(f"({mm:g} mm, {deg:g} deg): IBVS {i:.4f} mm, PBVS {p:.3f} mm"
                     for (mm, deg), (i, p) in zip(MOUNT_ERRORS, ends, strict=True))  # fmt: skip
    return CheckResult.of(
        f"final camera distance from the goal, mount error {text} (PBVS as IV-D predicts, to "
        f"{mismatch:.1e} mm); focal error {FOCAL_ERROR:g}: IBVS {focal[0]:.4f} mm, PBVS "
        f"{focal[1]:.1f} mm",
        Claim.below("ibvs-at-goal-mm", max(ibvs), 0.01),
        Claim.below("pbvs-exact-mount-at-goal-mm", pbvs[0], 0.01),
        Claim.holds("pbvs-miss-grows", bool(np.all(np.diff(pbvs) > 0))),
        Claim.above("pbvs-misses-mm", pbvs[1], 2 * GOAL_MM),
        Claim.below("pbvs-as-iv-d-predicts-mm", mismatch, 0.01),
        Claim.above("pbvs-focal-miss-mm", focal[1], 10 * GOAL_MM),
    )


def check_straightness() -> CheckResult:
    pair = _run()
    i_path, p_path = hand_paths(pair)
    i_dev, p_dev = 1e3 * chord_deviation(i_path), 1e3 * chord_deviation(p_path)
    i_img, p_img = image_straightness(pair.first), image_straightness(pair.second)
    return CheckResult.of(
        f"both converged: {pair.converged}; hand path farthest from its chord: PBVS "
        f"{p_dev:.4f} mm < IBVS {i_dev:.1f} mm; worst image path chord/length: IBVS "
        f"{i_img:.4f} > PBVS {p_img:.4f}",
        Claim.holds("both-converged", pair.converged),
        Claim.below("pbvs-hand-path-straighter-mm", p_dev, i_dev),
        Claim.above("ibvs-image-paths-straighter", i_img, p_img),
    )


CHECKS = (
    Check(
        "calibration-ibvs-reaches-pbvs-misses",
        "with the same mount or focal error IBVS ends at the goal and PBVS EOL does not (its "
        "miss grows with the error)",
        check_calibration,
    ),
    Check(
        "straight-3d-vs-straight-image",
        "from the same start PBVS has the straighter 3D path, IBVS the straighter image path",
        check_straightness,
    ),
)
