"""Depth and plane orientation from the ellipse of a circle (app/estimation/ellipse_pose.py)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.core import feature_params as fp
from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.estimation.ellipse_pose import circle_poses, cone_of_ellipse

INTR = Intrinsics(pixel_size_m=(10e-6, 11e-6), principal_point_px=(310.0, 252.0))
RADIUS = 0.05  # [m]
CENTRE = np.array([0.02, -0.03])  # [m] on the target plane


def _random_poses(n: int, seed: int = 3):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        xyz = (*rng.uniform(-0.15, 0.15, 2), rng.uniform(0.4, 2.5))
        yield geo.pose_from_xyz_deg((*xyz, *rng.uniform(-60.0, 60.0, 3)))


def _conic(T_cam_target: np.ndarray, intr: Intrinsics = INTR) -> np.ndarray:
    return fp.conic_image(fp.homography(T_cam_target, intr.K), fp.circle_conic(CENTRE, RADIUS))


def _truth(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return geo.transform_points(T, np.array([[*CENTRE, 0.0]]))[0], T[:3, 2]


def test_one_of_the_two_solutions_is_the_truth() -> None:
    worst = 0.0
    for T in _random_poses(200):
        c, n = _truth(T)
        sols = circle_poses(_conic(T), INTR, RADIUS)
        assert len(sols) == 2
        worst = max(
            worst,
            min(np.abs(s.centre_cam - c).max() + np.abs(s.normal_cam - n).max() for s in sols),
        )
    assert worst < 1e-9


def test_both_solutions_make_the_same_image_at_the_same_plane_distance() -> None:
    """The ambiguity is real: the circle of the other solution projects to the same conic."""
    for T in _random_poses(50, seed=4):
        C = _conic(T)
        a, b = circle_poses(C, INTR, RADIUS)
        assert a.plane_distance_m == pytest.approx(b.plane_distance_m, rel=1e-12)
        for s in (a, b):
            assert s.normal_cam @ s.centre_cam == pytest.approx(s.plane_distance_m, rel=1e-9)
            C_s = fp.conic_image(fp.homography(s.frame(), INTR.K), fp.circle_conic((0, 0), RADIUS))
            np.testing.assert_allclose(
                C_s / np.abs(C_s).max() * np.sign(C_s[2, 2]),
                C / np.abs(C).max() * np.sign(C[2, 2]),
                atol=1e-9,
            )


def test_a_circle_facing_the_camera_has_one_solution() -> None:
    T = geo.make_pose(None, [-0.02, 0.03, 0.8])
    a, b = circle_poses(_conic(T), INTR, RADIUS)
    c, n = _truth(T)
    for s in (a, b):
        np.testing.assert_allclose(s.centre_cam, c, atol=1e-9)
        np.testing.assert_allclose(s.normal_cam, n, atol=1e-7)


def test_the_distance_scales_with_the_known_diameter() -> None:
    T = geo.pose_from_xyz_deg((0.05, 0.0, 1.0, 30.0, 10.0, 0.0))
    a = circle_poses(_conic(T), INTR, RADIUS)
    b = circle_poses(_conic(T), INTR, 1.1 * RADIUS)
    for s, t in zip(a, b, strict=True):
        np.testing.assert_allclose(t.centre_cam, 1.1 * s.centre_cam, rtol=1e-12)
        np.testing.assert_allclose(t.normal_cam, s.normal_cam, atol=1e-12)


def test_from_opencvs_fit_of_exact_edge_points_to_float_precision() -> None:
    """cv2.fitEllipse on 64 exact edge points (float32): the circle to a micrometre."""
    for T in _random_poses(20, seed=5):
        exact = fp.ellipse_from_conic(_conic(T))
        fitted = fp.ellipse_from_fit(cv2.fitEllipse(exact.boundary(64).astype(np.float32)))
        c, n = _truth(T)
        best = min(
            circle_poses(fitted, INTR, RADIUS), key=lambda s: np.linalg.norm(s.normal_cam - n)
        )
        assert np.linalg.norm(best.centre_cam - c) < 1e-6  # [m]
        assert np.degrees(np.arccos(min(1.0, best.normal_cam @ n))) < 1e-3


def test_not_a_circle_image_gives_no_solution() -> None:
    hyperbola = np.diag([1.0, -1.0, -1.0])
    assert circle_poses(hyperbola, INTR, RADIUS) == ()
    # A circle that crosses the camera's plane z = 0 images to a hyperbola.
    crossing = geo.pose_from_xyz_deg((0.0, 0.0, 0.02, 80.0, 0.0, 0.0))
    assert circle_poses(_conic(crossing), INTR, RADIUS) == ()
    assert circle_poses(np.full((3, 3), np.nan), INTR, RADIUS) == ()
    with pytest.raises(ValueError, match="radius"):
        circle_poses(np.eye(3), INTR, 0.0)


def test_the_cone_contains_the_rays_of_the_circle() -> None:
    T = geo.pose_from_xyz_deg((0.05, -0.02, 0.9, 40.0, -20.0, 5.0))
    Q = cone_of_ellipse(_conic(T), INTR)
    a = np.linspace(0, 2 * np.pi, 12)
    rim = np.column_stack([CENTRE[0] + RADIUS * np.cos(a), CENTRE[1] + RADIUS * np.sin(a), 0 * a])
    X = geo.transform_points(T, rim)
    np.testing.assert_allclose(np.einsum("ni,ij,nj->n", X, Q, X), 0.0, atol=1e-12)
