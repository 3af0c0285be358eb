"""Object pose from one camera (app/estimation/pnp.py): ground truth and OpenCV."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.estimation import pnp

INTR = Intrinsics(pixel_size_m=(10e-6, 11e-6), principal_point_px=(310.0, 252.0))
PLANE = np.array([[-0.1, -0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0], [-0.1, 0.1, 0]], float)
POSTS = np.array([[0.1, 0, -0.04], [0, 0.1, -0.07], [-0.1, 0, -0.1], [0, -0.1, -0.13]])
POINTS = np.vstack([PLANE, POSTS])


def _poses(n: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        xyz = (*rng.uniform(-0.1, 0.1, 2), rng.uniform(0.5, 2.0))
        yield geo.pose_from_xyz_deg((*xyz, *rng.uniform(-50.0, 50.0, 3)))


def _pose_gap(A: np.ndarray, B: np.ndarray) -> float:
    return float(np.abs(A - B).max())


def test_four_coplanar_points_give_the_pose_uniquely() -> None:
    for T in _poses(100, 1):
        px = pnp.project_px(T, PLANE, INTR)
        assert _pose_gap(pnp.pose_from_plane(PLANE, px, INTR), T) < 1e-10


def test_ippe_best_is_the_truth_and_the_other_does_not_fit_exact_data() -> None:
    for T in _poses(50, 2):
        px = pnp.project_px(T, PLANE, INTR)
        (T1, r1), *rest = pnp.ippe_solutions(PLANE, px, INTR)
        assert _pose_gap(T1, T) < 1e-9 and r1 < 1e-8
        for _, r in rest:
            assert r > 1e-6  # a second pose that does not reproject exactly: unique


def test_collinear_points_are_refused_or_degenerate() -> None:
    line = np.array([[x, 0.0, 0.0] for x in (-0.1, 0.0, 0.05, 0.1)])
    T = geo.make_pose(None, [0.0, 0.0, 1.0])
    assert pnp.pose_from_plane(line, pnp.project_px(T, line, INTR), INTR) is None
    three = np.array([[-0.1, -0.1, 0], [0.0, 0.0, 0], [0.1, 0.1, 0], [0.1, -0.1, 0]])
    assert pnp.pose_from_plane(three, pnp.project_px(T, three, INTR), INTR) is None
    with pytest.raises(ValueError, match="z = 0"):
        pnp.pose_from_plane(POINTS, pnp.project_px(T, POINTS, INTR), INTR)


def test_dlt_recovers_the_camera_matrix_and_its_decomposition() -> None:
    for T in _poses(50, 3):
        px = pnp.project_px(T, POINTS, INTR)
        M, ratio = pnp.dlt(POINTS, px)
        assert ratio < 1e-6
        K, T_est = pnp.decompose_projection(M)
        np.testing.assert_allclose(K, INTR.K, atol=1e-6)
        assert _pose_gap(T_est, T) < 1e-9
        K2, T2 = pnp.decompose_projection(-3.0 * M)  # the same camera
        np.testing.assert_allclose(K2, K, atol=1e-9)
        assert _pose_gap(T2, T_est) < 1e-12


def test_dlt_needs_six_points_off_one_plane() -> None:
    T = next(_poses(1, 4))
    assert pnp.dlt(POINTS[:5], pnp.project_px(T, POINTS[:5], INTR)) is None
    flat = np.vstack([PLANE, 0.5 * PLANE])  # eight points on the z = 0 plane
    assert pnp.dlt(flat, pnp.project_px(T, flat, INTR)) is None


def test_refinement_matches_opencvs_levenberg_marquardt() -> None:
    rng = np.random.default_rng(5)
    for T in _poses(10, 6):
        px = pnp.project_px(T, POINTS, INTR) + rng.normal(0.0, 1.0, (len(POINTS), 2))
        T0 = geo.exp_screw(np.concatenate([rng.normal(0, 0.01, 3), rng.normal(0, 0.03, 3)]), 1) @ T
        ours = pnp.refine_pose(T0, POINTS, px, INTR)
        rvec, tvec = cv2.Rodrigues(T0[:3, :3])[0], T0[:3, 3].reshape(3, 1).copy()
        criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 200, 1e-16)
        cv2.solvePnPRefineLM(
            POINTS.reshape(-1, 1, 3), px.reshape(-1, 1, 2), INTR.K, None, rvec, tvec, criteria
        )  # refines rvec and tvec in place
        T_cv = geo.make_pose(cv2.Rodrigues(rvec)[0], tvec.ravel())
        assert ours.converged
        assert _pose_gap(ours.T_cam_obj, T_cv) < 1e-6
        assert ours.rms_px <= pnp.reprojection_rms_px(T_cv, POINTS, px, INTR) + 1e-9


def test_refinement_ends_at_a_minimum_of_the_reprojection_error() -> None:
    """No small screw in any of the 12 directions lowers the error (a finite-difference test
    of the eq (47) Jacobian the iterations use)."""
    rng = np.random.default_rng(7)
    T = next(_poses(1, 8))
    px = pnp.project_px(T, POINTS, INTR) + rng.normal(0.0, 0.5, (len(POINTS), 2))
    best = pnp.refine_pose(T, POINTS, px, INTR)
    cost = best.rms_px**2
    for i in range(6):
        for h in (1e-5, -1e-5):
            d = np.zeros(6)
            d[i] = h
            moved = geo.exp_screw(d, 1.0) @ best.T_cam_obj
            assert pnp.reprojection_rms_px(moved, POINTS, px, INTR) ** 2 >= cost - 1e-12


def test_refinement_from_afar_reaches_the_truth_on_exact_data() -> None:
    T = next(_poses(1, 9))
    px = pnp.project_px(T, POINTS, INTR)
    start = geo.exp_screw(np.array([0.03, -0.02, 0.1, 0.1, -0.15, 0.2]), 1.0) @ T
    r = pnp.refine_pose(start, POINTS, px, INTR)
    assert r.rms_start_px > 10 and r.rms_px < 1e-9 and _pose_gap(r.T_cam_obj, T) < 1e-10


def test_a_start_behind_the_camera_is_reported_not_raised() -> None:
    T = geo.make_pose(None, [0.0, 0.0, -1.0])
    r = pnp.refine_pose(T, POINTS, np.zeros((len(POINTS), 2)), INTR)
    assert not r.converged and r.iterations == 0 and np.isinf(r.rms_px)


def test_nearest_rotation_is_a_rotation() -> None:
    M = np.random.default_rng(10).normal(size=(3, 3))
    R = pnp.nearest_rotation(M)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
