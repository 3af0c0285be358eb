"""Points from two or more cameras by eq (36) (app/estimation/stereo.py), against OpenCV."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.core import geometry as geo
from app.estimation.stereo import point_equations, triangulate

FOCAL = (0.008, 0.006)  # [m]
CAMERAS = (
    geo.look_at((0.0, 0.2, 0.5), (1.0, 0.0, 0.5)),
    geo.look_at((0.0, -0.2, 0.5), (1.0, 0.0, 0.5)),
)


def _uv(T_a_cam: np.ndarray, focal: float, P_a: np.ndarray) -> np.ndarray:
    X = geo.transform_points(geo.inverse(T_a_cam), P_a)
    return focal * X[:, :2] / X[:, 2:3]  # (16)


def _points(n: int, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack(
        [rng.uniform(0.7, 1.4, n), rng.uniform(-0.2, 0.2, n), rng.uniform(0.3, 0.7, n)]
    )


def test_eq_36_holds_for_the_true_point() -> None:
    P = _points(20)
    for T, f in zip(CAMERAS, FOCAL, strict=True):
        uv = _uv(T, f, P)
        for j in range(len(P)):
            A, b = point_equations(uv[j], f, geo.inverse(T))
            np.testing.assert_allclose(A @ P[j], b, atol=1e-15)


def test_two_and_three_cameras_recover_the_points_exactly() -> None:
    P = _points(50)
    uv = [_uv(T, f, P) for T, f in zip(CAMERAS, FOCAL, strict=True)]
    out = triangulate(uv, FOCAL, CAMERAS)
    np.testing.assert_allclose(out.points_a, P, atol=1e-12)
    assert np.all(out.residual_m < 1e-12)
    third = geo.look_at((0.2, 0.0, 1.2), (1.0, 0.0, 0.5))
    out3 = triangulate([*uv, _uv(third, 0.01, P)], (*FOCAL, 0.01), (*CAMERAS, third))
    np.testing.assert_allclose(out3.points_a, P, atol=1e-12)


def _opencv(uv: list[np.ndarray]) -> np.ndarray:
    """cv2.triangulatePoints with projection matrices diag(f, f, 1) [R | t] (image-plane m)."""
    Ps = [np.diag([f, f, 1.0]) @ geo.inverse(T)[:3] for T, f in zip(CAMERAS, FOCAL, strict=True)]
    X = cv2.triangulatePoints(Ps[0], Ps[1], uv[0].T.copy(), uv[1].T.copy())
    return (X[:3] / X[3]).T


def test_agrees_with_opencvs_triangulation() -> None:
    """Exact data: the same points to 1e-9 m. With 1 px noise the two least-squares problems
    weigh their rows differently; their answers differ by far less than either's error."""
    P = _points(200, seed=2)
    uv = [_uv(T, f, P) for T, f in zip(CAMERAS, FOCAL, strict=True)]
    np.testing.assert_allclose(triangulate(uv, FOCAL, CAMERAS).points_a, _opencv(uv), atol=1e-9)
    rng = np.random.default_rng(3)
    noisy = [q + rng.normal(0.0, 10e-6, q.shape) for q in uv]  # 1 px of 10 um
    ours = triangulate(noisy, FOCAL, CAMERAS).points_a
    theirs = _opencv(noisy)
    error = np.linalg.norm(ours - P, axis=1).mean()
    assert 1e-4 < error < 1e-2  # [m]
    assert np.linalg.norm(ours - theirs, axis=1).mean() < 0.05 * error


def test_a_point_seen_by_one_camera_is_not_reconstructed() -> None:
    P = _points(3)
    uv = [_uv(T, f, P) for T, f in zip(CAMERAS, FOCAL, strict=True)]
    uv[1][1] = np.nan
    out = triangulate(uv, FOCAL, CAMERAS)
    assert np.all(np.isnan(out.points_a[1])) and np.isinf(out.condition[1])
    np.testing.assert_allclose(out.points_a[[0, 2]], P[[0, 2]], atol=1e-12)


def test_a_short_baseline_is_ill_conditioned() -> None:
    P = _points(5)
    near = (CAMERAS[0], geo.look_at((0.0, 0.199, 0.5), (1.0, 0.0, 0.5)))
    wide = triangulate([_uv(T, f, P) for T, f in zip(CAMERAS, FOCAL, strict=True)], FOCAL, CAMERAS)
    short = triangulate([_uv(T, f, P) for T, f in zip(near, FOCAL, strict=True)], FOCAL, near)
    assert np.all(short.condition > 50 * wide.condition)


def test_bad_input_is_refused() -> None:
    with pytest.raises(ValueError, match="2\\+ cameras"):
        triangulate([np.zeros((1, 2))], (0.008,), CAMERAS[:1])
    with pytest.raises(ValueError, match="same N points"):
        triangulate([np.zeros((1, 2)), np.zeros((2, 2))], FOCAL, CAMERAS)
