"""Lesson 5a's checks: (47) against finite differences of the exact motion, the sign for a
moving camera, and the stack (48) with its depths."""

from __future__ import annotations

import numpy as np

from app.core import geometry as geo
from app.core.features import StackedJacobian, jacobian_camera_motion, jacobian_point_motion
from app.course.lesson import Check, CheckResult, Claim, resolve_params
from lessons.s5a_image_jacobian.content import PARAMS
from lessons.s5a_image_jacobian.model import ID, INTRINSICS, Analysis, Motion

FD_STEP_S = 1e-4  # central difference step [s] of unit screws
CHECK_POINTS_M = np.array(
    [[0.1, -0.05, 1.0], [-0.3, 0.2, 0.5], [0.4, 0.3, 2.5], [0.0, 0.0, 0.3], [-0.6, -0.4, 4.0]]
)


def _resolve(**values) -> dict:
    """The lesson's parameter values: its defaults, overridden by ``values``."""
    return resolve_params(PARAMS, ID, values)


def _project(P: np.ndarray) -> np.ndarray:
    return INTRINSICS.focal_m * P[:2] / P[2]


def moving_point_velocity_fd(P: np.ndarray, screw: np.ndarray, h: float = FD_STEP_S) -> np.ndarray:
    """Image velocity [m/s] of point P moving rigidly with ``screw`` (T, Omega) in the camera
    frame (the exact motion exp(t screw) about the camera origin), by central difference."""
    fwd = geo.transform_points(geo.exp_screw(screw, h), P[None])[0]
    bwd = geo.transform_points(geo.exp_screw(screw, -h), P[None])[0]
    return (_project(fwd) - _project(bwd)) / (2.0 * h)


def moving_camera_velocity_fd(
    T_world_cam: np.ndarray, P_world: np.ndarray, v: np.ndarray, h: float = FD_STEP_S
) -> np.ndarray:
    """Image velocity [m/s] of a static world point seen by a camera moving with screw ``v``
    in its own frame (T_world_cam(t) = T_world_cam exp(t v), exact), by central difference."""

    def uv(t: float) -> np.ndarray:
        T = T_world_cam @ geo.exp_screw(v, t)
        return _project(geo.transform_points(geo.inverse(T), P_world[None])[0])

    return (uv(h) - uv(-h)) / (2.0 * h)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def check_finite_difference() -> CheckResult:
    lam = INTRINSICS.focal_m
    worst_point, worst_camera = 0.0, 0.0
    T_world_cam = geo.make_pose(geo.rotation_xyz(0.3, -0.2, 0.5), [0.2, -0.1, 0.4])
    for P in CHECK_POINTS_M:
        uv = _project(P)[None]
        J = jacobian_point_motion(uv, P[2:], lam)
        J_fd = np.column_stack([moving_point_velocity_fd(P, e) for e in np.eye(6)])
        worst_point = max(worst_point, _rel(J_fd, J))
        Jc = jacobian_camera_motion(uv, P[2:], lam)
        P_world = geo.transform_points(T_world_cam, P[None])[0]
        Jc_fd = np.column_stack(
            [moving_camera_velocity_fd(T_world_cam, P_world, e) for e in np.eye(6)]
        )
        worst_camera = max(worst_camera, _rel(Jc_fd, Jc))
    depths = ", ".join(f"{z:g}" for z in CHECK_POINTS_M[:, 2])
    return CheckResult.of(
        f"{len(CHECK_POINTS_M)} points at depths {depths} m, all 6 columns by central "
        f"difference (h = {FD_STEP_S:g} s) of the exact motion: moving point vs (47) "
        f"{worst_point:.1e}, moving camera vs -(47) {worst_camera:.1e} relative (limit 1e-6)",
        Claim.below("moving-point-vs-47", worst_point, 1e-6),
        Claim.below("moving-camera-vs-minus-47", worst_camera, 1e-6),
    )


def check_sign() -> CheckResult:
    lam = INTRINSICS.focal_m
    rng = np.random.default_rng(5)
    T_world_cam = geo.make_pose(geo.rotation_xyz(-0.4, 0.1, 0.2), [0.3, 0.2, 0.5])
    worst_minus, worst_plus_gap = 0.0, np.inf
    for P in CHECK_POINTS_M:
        uv = _project(P)[None]
        J = jacobian_point_motion(uv, P[2:], lam)
        P_world = geo.transform_points(T_world_cam, P[None])[0]
        for _ in range(4):
            v = rng.normal(size=6) * np.array([0.1, 0.1, 0.1, 0.3, 0.3, 0.3])
            seen = moving_camera_velocity_fd(T_world_cam, P_world, v)
            worst_minus = max(worst_minus, _rel(J @ -v, seen))
            worst_plus_gap = min(worst_plus_gap, _rel(J @ v, seen))
    # the lesson's own numbers flip with the choice
    a_point = Analysis(_resolve())
    a_cam = Analysis(_resolve(motion=Motion.CAMERA))
    flipped = float(np.abs(a_point.J + a_cam.J).max())
    return CheckResult.of(
        f"a camera moving with 20 random screws v among {len(CHECK_POINTS_M)} static points: "
        f"the image velocity equals J_point (-v) to {worst_minus:.1e} relative, and differs "
        f"from J_point (v) by at least {worst_plus_gap:.2f} times its size (the wrong sign); the "
        f"lesson's 'camera' Jacobian is -(47) exactly (max |sum| {flipped:g})",
        Claim.below("camera-sees-minus-v", worst_minus, 1e-6),
        Claim.above("plus-v-differs", worst_plus_gap, 1.0),
        Claim.equal("lesson-camera-is-minus-47", flipped, 0.0),
    )


def check_stack_and_depth() -> CheckResult:
    lam = INTRINSICS.focal_m
    ranks = [Analysis(_resolve(n_points=n)).rank for n in range(1, 5)]
    a = Analysis(_resolve(n_points=4))
    blocks = np.vstack(
        [jacobian_point_motion(a.uv[i : i + 1], a.points[i, 2:], lam) for i in range(4)]
    )
    stack_err = float(np.abs(a.stacked - blocks).max())
    fast_err = float(np.abs(StackedJacobian(4, lam, 1.0)(a.uv, a.points[:, 2]) - blocks).max())
    uv = _project(CHECK_POINTS_M[0])[None]
    J1 = jacobian_point_motion(uv, np.array([1.0]), lam)
    J3 = jacobian_point_motion(uv, np.array([3.0]), lam)
    trans = float(np.abs(3.0 * J3[:, :3] - J1[:, :3]).max() / np.abs(J1[:, :3]).max())
    rot = float(np.abs(J3[:, 3:] - J1[:, 3:]).max())
    return CheckResult.of(
        f"ranks of the stack (48) for 1-4 points: {ranks} (expected [2, 4, 6, 6]); stack = the "
        f"row pairs (47) exactly (max diff {stack_err:g}), StackedJacobian agrees to "
        f"{fast_err:.0e}; at depth 3 m vs 1 m the translation columns are 1/3 to {trans:.0e} "
        f"relative, the rotation columns unchanged (diff {rot:g})",
        Claim.equal("ranks", ranks, [2, 4, 6, 6]),
        Claim.equal("stack-is-row-pairs", stack_err, 0.0),
        Claim.below("stacked-jacobian-agrees", fast_err, 1e-15),
        Claim.below("translation-over-z", trans, 1e-14),
        Claim.equal("rotation-free-of-z", rot, 0.0),
    )


CHECKS = (
    Check(
        "jacobian-equals-finite-difference",
        "the analytic Jacobian (47) equals a finite difference of the projection of the exact "
        "motion to 1e-6 relative, for moving points and (negated) for a moving camera, several "
        "points and depths",
        check_finite_difference,
    ),
    Check(
        "moving-camera-sign",
        "a camera moving with screw v sees a static point's image move with J_point (-v), not "
        "J_point (v)",
        check_sign,
    ),
    Check(
        "stacking-and-depth",
        "the stack (48) is the row pairs of (47), of rank min(k, 6) for points in general "
        "position; translation columns scale with 1/z, rotation columns do not depend on z",
        check_stack_and_depth,
    ),
)
