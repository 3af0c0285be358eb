"""Calibration (II-E) against ground truth: rendering, corners, intrinsics, hand-eye, mounts."""

from __future__ import annotations

import numpy as np
import pytest

from app.calibration.calibrate import (
    DISTORTION_MODELS,
    HAND_EYE_METHODS,
    board_pose,
    calibrate_hand_eye,
    calibrate_intrinsics,
    detect_corners,
    noisy_corners,
)
from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.core.errors import hand_eye_estimate, pose_error
from app.imaging.chessboard import Chessboard, GridRenderer
from app.robot.devices import T_EE_CAM_DEFAULT, PandaArm
from app.world.configurations import PanTiltHead, Workcell, reach

BOARD = Chessboard()
TRUE = Intrinsics(principal_point_px=(324.5, 236.25), pixel_size_m=(10e-6, 10.2e-6))


def _project(intrinsics: Intrinsics, T_cam_board: np.ndarray) -> np.ndarray:
    P = geo.transform_points(T_cam_board, BOARD.points_board)
    return Camera(intrinsics).project(P).px


def _view(rx_deg, ry_deg, rz_deg, x=0.0, y=0.0, z=0.55) -> np.ndarray:
    return geo.pose_from_xyz_deg([x, y, z, rx_deg, ry_deg, rz_deg])


VIEWS = [
    _view(0, 0, 0), _view(30, 0, 10, 0.03), _view(-30, 10, -15, -0.02, 0.02),
    _view(10, 35, 25, 0.0, -0.03, 0.6), _view(-15, -35, 40, 0.02, 0.0, 0.5),
    _view(25, 25, -30, -0.03, 0.02, 0.62), _view(-25, -20, 170, 0.0, 0.0, 0.58),
    _view(5, -30, 90, 0.0, 0.02, 0.7),
]  # fmt: skip


def test_board_geometry_and_order() -> None:
    P = BOARD.points_board
    assert P.shape == (54, 3)
    np.testing.assert_allclose(P.mean(axis=0), 0.0, atol=1e-15)  # origin at the centre
    np.testing.assert_allclose(P[1] - P[0], [BOARD.square_m, 0, 0])  # x fastest
    np.testing.assert_allclose(P[BOARD.cols] - P[0], [0, BOARD.square_m, 0])
    assert BOARD.size_m == pytest.approx((12 * 0.025, 9 * 0.025))
    assert BOARD.is_dark(1, 1) and not BOARD.is_dark(2, 1)
    assert not BOARD.is_dark(BOARD.cols - 1, BOARD.rows - 1)  # a half turn swaps colours


def test_texture_maps_onto_the_projected_corners_exactly() -> None:
    """The homography sends the texel boundary of each inner corner onto its projection (16)."""
    r = GridRenderer(TRUE, BOARD, texels_per_square=32)
    T = VIEWS[3]
    H = r.homography(T)
    m, p = BOARD.margin_squares, 32
    i, j = np.meshgrid(np.arange(BOARD.cols), np.arange(BOARD.rows))
    texels = np.column_stack([(i.ravel() + 1 + m) * p - 0.5, (j.ravel() + 1 + m) * p - 0.5])
    h = np.column_stack([texels, np.ones(len(texels))]) @ H.T
    np.testing.assert_allclose(h[:, :2] / h[:, 2:], _project(TRUE, T), atol=1e-9)


def test_detected_corners_match_the_true_projections() -> None:
    """Rendered and detected: within 0.1 px of (16) at worst, 0.05 px RMS, in board order."""
    r = GridRenderer(TRUE, BOARD)
    errors = []
    for T in VIEWS:
        found = detect_corners(r.render(T), BOARD)
        assert found is not None
        errors.append(found - _project(TRUE, T))
    e = np.concatenate(errors)
    assert np.abs(e).max() < 0.1
    assert np.sqrt(np.mean(e**2)) < 0.05
    assert np.abs(e.mean(axis=0)).max() < 0.01  # unbiased


@pytest.mark.parametrize("roll_deg", [0, 90, 180, 270, 135])
def test_corner_order_follows_the_board_whatever_its_turn(roll_deg) -> None:
    """OpenCV may number from another corner; the order is put right from the image alone."""
    r = GridRenderer(TRUE, BOARD)
    T = _view(15, -10, roll_deg, z=0.6)
    found = detect_corners(r.render(T), BOARD)
    assert found is not None
    np.testing.assert_allclose(found, _project(TRUE, T), atol=0.15)


def test_no_board_in_view_gives_none() -> None:
    r = GridRenderer(TRUE, BOARD)
    assert detect_corners(r.render(_view(0, 0, 0, x=2.0)), BOARD) is None
    assert detect_corners(r.render(_view(0, 0, 0, z=-0.55)), BOARD) is None  # behind the camera
    back = r.render(_view(180, 0, 0))  # the sheet seen from behind: blank, not mirrored squares
    assert back.min() >= 80 and (back > 200).any()  # no dark squares, the sheet is there
    assert detect_corners(back, BOARD) is None


def test_noisy_corners_have_the_stated_spread() -> None:
    rng = np.random.default_rng(1)
    base = np.zeros((20000, 2))
    noisy = noisy_corners(base, 0.7, rng)
    assert np.std(noisy) == pytest.approx(0.7, rel=0.02)
    np.testing.assert_array_equal(noisy_corners(base, 0.0, rng), base)


def test_intrinsics_from_exact_corners_are_exact() -> None:
    """Ideal projections (no rendering): K recovered to 1e-6 px, distortion to 1e-8."""
    corners = [_project(TRUE, T) for T in VIEWS]
    for model in DISTORTION_MODELS:
        cal = calibrate_intrinsics(corners, BOARD, TRUE.resolution_px, model, truth=TRUE)
        assert cal.ok, cal.message
        np.testing.assert_allclose(cal.K, TRUE.K, atol=1e-6)
        assert np.abs(cal.distortion).max() < 1e-8
        assert cal.rms_px < 1e-6
        for T_est, T in zip(cal.T_cam_board, VIEWS, strict=True):
            assert pose_error(T, T_est)[0] < 1e-6
    est = cal.intrinsics
    np.testing.assert_allclose(est.K, cal.K, rtol=1e-12)  # the estimated camera, as Intrinsics
    assert est.pixel_size_m[0] == TRUE.pixel_size_m[0]  # only lambda / s is observable
    np.testing.assert_allclose(cal.focal_error_px, 0.0, atol=1e-6)


def test_intrinsics_error_is_noise_sized_and_sigma_is_honest() -> None:
    """With 0.5 px noise on exact corners, 20 seeds: errors within 3 sigma, sigma ~ spread."""
    base = [_project(TRUE, T) for T in VIEWS]
    errors, sigmas = [], []
    for seed in range(20):
        rng = np.random.default_rng(seed)
        cal = calibrate_intrinsics([noisy_corners(c, 0.5, rng) for c in base], BOARD,
                                   TRUE.resolution_px, "none", truth=TRUE)  # fmt: skip
        errors.append(np.concatenate([cal.focal_error_px, cal.principal_point_error_px]))
        sigmas.append(cal.std_camera_px)
        assert cal.rms_px == pytest.approx(0.5 * np.sqrt(2), rel=0.1)  # 2D distances
    errors, sigmas = np.array(errors), np.array(sigmas)
    assert np.all(np.abs(errors) <= 3.5 * sigmas)
    spread = np.sqrt(np.mean(errors**2, axis=0))
    np.testing.assert_allclose(spread, sigmas.mean(axis=0), rtol=0.5)


def test_too_few_views_are_reported_not_raised() -> None:
    cal = calibrate_intrinsics([_project(TRUE, VIEWS[0])], BOARD, TRUE.resolution_px, truth=TRUE)
    assert not cal.ok and "at least 2 views" in cal.message
    assert cal.intrinsics is None and np.isnan(cal.focal_error_px).all()
    with pytest.raises(ValueError, match="distortion model"):
        calibrate_intrinsics([], BOARD, TRUE.resolution_px, "fisheye")


def test_board_pose_from_exact_corners() -> None:
    for T in VIEWS:
        T_est = board_pose(_project(TRUE, T), BOARD, TRUE.K)
        mm, deg = pose_error(T, T_est)
        assert mm < 1e-7 and deg < 1e-7


def _stations(n: int, seed: int = 3):
    """Random hand poses and the board poses a camera on mount X sees from them."""
    rng = np.random.default_rng(seed)
    X = geo.pose_from_xyz_deg([0.05, -0.02, 0.03, 10, -20, 95])
    T_base_board = geo.pose_from_xyz_deg([0.5, 0.1, 0.0, 180, 0, 30])
    T_base_ee, T_cam_board = [], []
    for _ in range(n):
        T = geo.pose_from_xyz_deg([*rng.uniform(-0.1, 0.1, 2) + [0.45, 0.1], 0.5,
                                   *rng.uniform(-30, 30, 3) + [180, 0, 0]])  # fmt: skip
        T_base_ee.append(T)
        T_cam_board.append(geo.inverse(T @ X) @ T_base_board)
    return X, T_base_ee, T_cam_board


@pytest.mark.parametrize("method", list(HAND_EYE_METHODS))
def test_hand_eye_from_exact_poses_is_exact(method) -> None:
    X, A, B = _stations(6)
    he = calibrate_hand_eye(A, B, method, truth=X)
    assert he.ok, he.message
    mm, deg = he.errors
    assert mm < 1e-6 and deg < 1e-6
    # A X = X B for a pair of stations (the relation the solver uses).
    Aij = geo.inverse(A[1]) @ A[0]
    Bij = B[1] @ geo.inverse(B[0])
    np.testing.assert_allclose(Aij @ he.T_ee_cam, he.T_ee_cam @ Bij, atol=1e-9)
    assert he.axes_spread_deg > 30


def test_hand_eye_about_one_axis_is_undetermined() -> None:
    """Motions all about parallel axes: the spread is 0 and e_x_c is not recovered."""
    X = T_EE_CAM_DEFAULT
    T_base_board = geo.pose_from_xyz_deg([0.5, 0.0, 0.0, 180, 0, 0])
    A, B = [], []
    for a in np.radians([-40, -20, 0, 20, 40]):
        T = geo.make_pose(geo.rotation_xyz(np.pi, 0, a), [0.5, 0.0, 0.5])
        A.append(T)
        B.append(geo.inverse(T @ X) @ T_base_board)
    he = calibrate_hand_eye(A, B, "Tsai", truth=X)
    assert he.axes_spread_deg < 1e-6
    assert not he.ok or he.errors[0] > 1.0 or he.errors[1] > 1.0


def test_hand_eye_needs_three_stations() -> None:
    X, A, B = _stations(2)
    he = calibrate_hand_eye(A, B, truth=X)
    assert not he.ok and "at least 3" in he.message and np.isnan(he.errors[0])
    with pytest.raises(ValueError, match="board poses"):
        calibrate_hand_eye(A, B[:1])


def test_pose_error_and_hand_eye_estimate() -> None:
    T = geo.pose_from_xyz_deg([0.1, 0.2, 0.3, 10, 20, 30])
    est = hand_eye_estimate(T, 3.0, 2.0)
    mm, deg = pose_error(T, est)
    assert mm == pytest.approx(3.0, abs=1e-12) and deg == pytest.approx(2.0, abs=1e-9)


# --- configurations ------------------------------------------------------------------------


def test_look_at_gives_opencv_axes() -> None:
    T = geo.look_at([1.0, -1.0, 1.5], [0.2, 0.3, 0.1])
    R = T[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    sight = np.array([0.2, 0.3, 0.1]) - [1.0, -1.0, 1.5]
    np.testing.assert_allclose(R[:, 2], sight / np.linalg.norm(sight), atol=1e-12)
    assert R[:, 1] @ [0, 0, -1] > 0  # image y points down the world
    with pytest.raises(ValueError, match="along the line of sight"):
        geo.look_at([0, 0, 1], [0, 0, 0])


def test_pan_tilt_head_puts_the_aimed_point_at_the_principal_point() -> None:
    head = PanTiltHead((0.8, 0.6, 0.7), Intrinsics(focal_m=0.006))
    T0 = head.T_world_cam(0.0, 0.0)
    np.testing.assert_allclose(T0[:3, 2], [1, 0, 0], atol=1e-15)  # looks along world +x
    np.testing.assert_allclose(T0[:3, 1], [0, 0, -1], atol=1e-15)  # upright
    rng = np.random.default_rng(4)
    for _ in range(20):
        point = rng.uniform([-0.5, -0.5, 0.0], [0.5, 0.5, 1.2])
        T = head.T_world_cam(*head.aim(point))
        px = Camera(head.intrinsics).project(geo.transform_points(geo.inverse(T), point[None])).px
        np.testing.assert_allclose(px[0], head.intrinsics.principal_point_px, atol=1e-9)


def test_reach_finds_a_reachable_pose_within_the_limits() -> None:
    arm = PandaArm()
    rng = np.random.default_rng(5)
    for _ in range(5):
        q_goal = arm.home + rng.uniform(-0.3, 0.3, 7)
        goal_arm = PandaArm(q=q_goal)
        q, residual = reach(arm.model, arm.ee_id, goal_arm.T_world_ee(), arm.home)
        assert residual < 1e-9
        assert np.all(q >= arm.lower) and np.all(q <= arm.upper)
        np.testing.assert_allclose(PandaArm(q=q).T_world_ee(), goal_arm.T_world_ee(), atol=1e-9)
    _, far = reach(arm.model, arm.ee_id, geo.make_pose(None, [3.0, 0, 0.5]), arm.home)
    assert far > 0.1  # out of reach: said, not hidden


def test_workcell_views_see_the_whole_board() -> None:
    cell = Workcell()
    views = cell.board_views(8)
    assert all(np.array_equal(a, b) for a, b in zip(views[:5], cell.board_views(5), strict=True))
    camera = Camera(cell.hand_intrinsics)
    w, h = cell.hand_intrinsics.resolution_px
    for q in views:
        arm = PandaArm(q=q, T_ee_cam=cell.T_ee_cam)
        T_cam_board = geo.inverse(arm.T_world_cam()) @ cell.T_world_board
        px = camera.project(geo.transform_points(T_cam_board, cell.board.outline_board)).px
        assert np.all((px > 0) & (px < [w, h]))
    start = PandaArm(q=views[0], T_ee_cam=cell.T_ee_cam).T_world_cam()
    np.testing.assert_allclose(start[:3, 2], [0, 0, -1], atol=1e-9)  # straight down at first
    one = cell.board_views(5, "one axis")
    assert all(np.array_equal(q[:6], cell.q_start[:6]) for q in one)
    with pytest.raises(ValueError, match="one axis"):
        cell.board_views(3, "spiral")


def test_fixed_camera_image_does_not_depend_on_the_arm() -> None:
    cell = Workcell()
    before = cell.cameras()
    cell.arm.set_q(cell.board_views(3)[2])
    after = cell.cameras()
    np.testing.assert_array_equal(before["fixed"][0], after["fixed"][0])
    assert pose_error(before["eye-in-hand"][0], after["eye-in-hand"][0])[0] > 10.0
    assert pose_error(before["agile"][0], after["agile"][0])[1] > 0.5
