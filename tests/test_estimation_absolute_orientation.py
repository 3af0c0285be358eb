"""Absolute orientation by the SVD (app/estimation/absolute_orientation.py)."""

from __future__ import annotations

import numpy as np
import pytest

from app.core import geometry as geo
from app.estimation.absolute_orientation import absolute_orientation


def _random_pose(rng) -> np.ndarray:
    return geo.make_pose(geo.angle_axis_to_rotation(rng.normal(size=3)), rng.uniform(-1, 1, 3))


def _cost(T: np.ndarray, P: np.ndarray, Q: np.ndarray) -> float:
    return float(np.sum((geo.transform_points(T, P) - Q) ** 2))


def _horn(P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Horn's closed form with unit quaternions (1987): an independent reference."""
    p, q = P - P.mean(0), Q - Q.mean(0)
    S = p.T @ q
    (xx, xy, xz), (yx, yy, yz), (zx, zy, zz) = S
    N = np.array(
        [
            [xx + yy + zz, yz - zy, zx - xz, xy - yx],
            [yz - zy, xx - yy - zz, xy + yx, zx + xz],
            [zx - xz, xy + yx, -xx + yy - zz, yz + zy],
            [xy - yx, zx + xz, yz + zy, -xx - yy + zz],
        ]
    )
    w, x, y, z = np.linalg.eigh(N)[1][:, -1]
    R = np.array(
        [
            [w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z],
        ]
    )
    return geo.make_pose(R, Q.mean(0) - R @ P.mean(0))


def test_exact_points_give_the_pose() -> None:
    rng = np.random.default_rng(1)
    for coplanar in (False, True):
        for _ in range(50):
            P = rng.uniform(-0.2, 0.2, (8, 3))
            if coplanar:
                P[:, 2] = 0.0
            T = _random_pose(rng)
            out = absolute_orientation(P, geo.transform_points(T, P))
            assert np.abs(out.T_a_obj - T).max() < 1e-12 and out.rms_m < 1e-12


def test_noisy_points_match_horns_quaternion_solution() -> None:
    rng = np.random.default_rng(2)
    for _ in range(50):
        P = rng.uniform(-0.2, 0.2, (6, 3))
        Q = geo.transform_points(_random_pose(rng), P) + rng.normal(0, 0.01, P.shape)
        ours, horn = absolute_orientation(P, Q).T_a_obj, _horn(P, Q)
        assert np.abs(ours - horn).max() < 1e-9
        assert _cost(ours, P, Q) <= _cost(horn, P, Q) + 1e-15


def test_a_mirror_image_gives_the_best_rotation_not_a_reflection() -> None:
    """V U^T of mirrored data is a reflection (det -1): the sign correction turns it into the
    best proper rotation, which Horn's method (always a rotation) confirms."""
    rng = np.random.default_rng(3)
    P = rng.uniform(-0.2, 0.2, (10, 3))
    mirror = np.diag([1.0, 1.0, -1.0])
    Q = P @ mirror.T + [0.3, -0.1, 0.8]
    p, q = P - P.mean(0), Q - Q.mean(0)
    U, _, Vt = np.linalg.svd(p.T @ q)
    assert np.linalg.det(Vt.T @ U.T) < 0  # the naive answer is the reflection
    out = absolute_orientation(P, Q)
    R = out.T_a_obj[:3, :3]
    assert out.reflection_corrected
    assert np.linalg.det(R) == pytest.approx(1.0) and np.allclose(R @ R.T, np.eye(3))
    assert _cost(out.T_a_obj, P, Q) == pytest.approx(_cost(_horn(P, Q), P, Q), rel=1e-9)


def test_no_small_rotation_or_shift_fits_better() -> None:
    rng = np.random.default_rng(4)
    P = rng.uniform(-0.2, 0.2, (8, 3))
    Q = geo.transform_points(_random_pose(rng), P) + rng.normal(0, 0.02, P.shape)
    best = absolute_orientation(P, Q).T_a_obj
    for i in range(6):
        for h in (1e-4, -1e-4):
            d = np.zeros(6)
            d[i] = h
            assert _cost(geo.exp_screw(d, 1.0) @ best, P, Q) > _cost(best, P, Q)


def test_weights_and_missing_points() -> None:
    rng = np.random.default_rng(5)
    P = rng.uniform(-0.2, 0.2, (6, 3))
    T = _random_pose(rng)
    Q = geo.transform_points(T, P)
    Q[2] = np.nan  # not measured
    Q[4] += 1.0  # an outlier, weighted out
    out = absolute_orientation(P, Q, weights=[1, 1, 1, 1, 0, 1])
    assert np.abs(out.T_a_obj - T).max() < 1e-12


def test_degenerate_sets_give_none() -> None:
    line = np.array([[x, 0.0, 0.0] for x in (0.0, 0.1, 0.2, 0.3)])
    assert absolute_orientation(line, line + 1.0) is None
    assert absolute_orientation(line[:2], line[:2]) is None
    with pytest.raises(ValueError):
        absolute_orientation(line, line[:3])
