"""The pose EKF (app/estimation/ekf.py): Jacobians by finite differences, ground truth."""

from __future__ import annotations

import numpy as np

from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.estimation import pnp
from app.estimation.ekf import EkfSettings, PoseEkf, left_jacobian_so3

INTR = Intrinsics(pixel_size_m=(10e-6, 11e-6), principal_point_px=(310.0, 252.0))
POINTS = np.array(
    [
        [-0.1, -0.1, 0],
        [0.1, -0.1, 0],
        [0.1, 0.1, 0],
        [-0.1, 0.1, 0],
        [0.1, 0, -0.04],
        [0, 0.1, -0.07],
        [-0.1, 0, -0.1],
        [0, -0.1, -0.13],
    ]
)
T0 = geo.pose_from_xyz_deg((0.05, 0.02, 0.9, 25.0, -20.0, 40.0))
V = np.array([0.02, -0.01, 0.03])  # [m/s]
W = np.radians([5.0, -3.0, 8.0])  # [rad/s]
DT = 0.04  # [s]


def truth(t: float) -> np.ndarray:
    """A constant-velocity motion: the origin on a line, the rotation at a constant rate."""
    return geo.make_pose(geo.angle_axis_to_rotation(W * t) @ T0[:3, :3], T0[:3, 3] + V * t)


def _perturbed(T: np.ndarray) -> np.ndarray:
    return geo.exp_screw(np.array([0.005, 0.003, -0.01, 0.02, 0.01, -0.02]), 1.0) @ T


def test_left_jacobian_of_so3_by_finite_differences() -> None:
    rng = np.random.default_rng(1)
    for phi in [rng.normal(size=3), 1e-8 * rng.normal(size=3), np.array([0.0, 0.0, 3.0])]:
        h = 1e-6
        J = np.column_stack(
            [
                geo.rotation_to_angle_axis(
                    geo.angle_axis_to_rotation(phi + h * e) @ geo.angle_axis_to_rotation(phi).T
                )
                / h
                for e in np.eye(3)
            ]
        )
        np.testing.assert_allclose(left_jacobian_so3(phi), J, atol=2e-6)


def test_measurement_jacobian_by_finite_differences() -> None:
    ekf = PoseEkf(T0, POINTS, INTR)
    ekf.v, ekf.w = V.copy(), W.copy()
    H = ekf.measurement_jacobian()
    h = 1e-7
    fd = np.zeros_like(H)
    for i in range(12):
        moved = []
        for sign in (1.0, -1.0):
            f = ekf.copy()
            d = np.zeros(12)
            d[i] = sign * h
            f.p = f.p + d[:3]
            f.R = geo.angle_axis_to_rotation(d[3:6]) @ f.R
            moved.append(f.predicted_px().reshape(-1))
        fd[:, i] = (moved[0] - moved[1]) / (2 * h)
    np.testing.assert_allclose(H, fd, atol=1e-5 * np.abs(H).max())
    assert np.all(H[:, 6:] == 0.0)  # the image does not see the velocities


def test_the_transition_is_the_first_order_propagation_of_the_error() -> None:
    """F = [[I, 0, dt I, 0], [0, exp(w dt), 0, dt J_l(w dt)], [0, 0, I, 0], [0, 0, 0, I]]:
    a small error state before predict() becomes F delta after it, and with no process
    noise the covariance becomes F P F^T."""
    base = PoseEkf(T0, POINTS, INTR, EkfSettings(accel_std=0.0, angular_accel_std=0.0))
    base.v, base.w = V.copy(), np.array([0.5, -1.0, 2.0])  # a fast turn: exp(w dt) != I
    phi = base.w * DT
    F = np.eye(12)
    F[0:3, 6:9] = DT * np.eye(3)
    F[3:6, 3:6] = geo.angle_axis_to_rotation(phi)
    F[3:6, 9:12] = DT * left_jacobian_so3(phi)
    delta = 1e-6 * np.array([1, -2, 3, 2, 1, -1, 4, 1, -2, 3, -1, 2], float)
    moved = base.copy()
    moved.p = moved.p + delta[:3]
    moved.R = geo.angle_axis_to_rotation(delta[3:6]) @ moved.R
    moved.v, moved.w = moved.v + delta[6:9], moved.w + delta[9:]
    P_before = base.P.copy()
    base.predict(DT)
    moved.predict(DT)
    after = np.concatenate(
        [
            moved.p - base.p,
            geo.rotation_to_angle_axis(moved.R @ base.R.T),
            moved.v - base.v,
            moved.w - base.w,
        ]
    )
    np.testing.assert_allclose(after, F @ delta, atol=1e-12)
    np.testing.assert_allclose(base.P, F @ P_before @ F.T, rtol=1e-12, atol=1e-18)


def test_converges_to_the_truth_on_exact_constant_velocity_data() -> None:
    ekf = PoseEkf(_perturbed(T0), POINTS, INTR, EkfSettings(noise_px=0.0))
    for k in range(300):
        if k:
            ekf.predict(DT)
        ekf.update(pnp.project_px(truth(k * DT), POINTS, INTR))
    assert np.abs(ekf.T - truth(299 * DT)).max() < 1e-9
    np.testing.assert_allclose(ekf.v, V, atol=1e-9)
    np.testing.assert_allclose(ekf.w, W, atol=1e-9)
    np.testing.assert_allclose(ekf.P, ekf.P.T, atol=1e-20)
    assert np.all(np.linalg.eigvalsh(ekf.P) > 0)


def test_with_noise_it_beats_the_per_frame_estimate() -> None:
    rng = np.random.default_rng(2)
    noise = 1.0
    ekf = None
    raw_err, ekf_err = [], []
    for k in range(200):
        T = truth(k * DT)
        px = pnp.project_px(T, POINTS, INTR) + rng.normal(0, noise, (len(POINTS), 2))
        raw = pnp.refine_pose(T, POINTS, px, INTR).T_cam_obj  # the best per-frame fit
        if ekf is None:
            ekf = PoseEkf(raw, POINTS, INTR, EkfSettings(accel_std=0.01, noise_px=noise))
        else:
            ekf.predict(DT)
            ekf.update(px)
        if k >= 50:
            raw_err.append(np.linalg.norm(raw[:3, 3] - T[:3, 3]))
            ekf_err.append(np.linalg.norm(ekf.p - T[:3, 3]))
    assert np.sqrt(np.mean(np.square(ekf_err))) < 0.3 * np.sqrt(np.mean(np.square(raw_err)))


def test_points_not_seen_are_left_out() -> None:
    ekf = PoseEkf(_perturbed(T0), POINTS, INTR, EkfSettings(noise_px=0.0))
    px = pnp.project_px(T0, POINTS, INTR)
    px[[1, 4, 6]] = np.nan
    assert ekf.update(px) == 5
    before = ekf.T.copy()
    assert ekf.update(np.full((len(POINTS), 2), np.nan)) == 0
    np.testing.assert_array_equal(ekf.T, before)
