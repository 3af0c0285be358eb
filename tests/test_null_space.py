"""app.control.null_space: the null-space vectors (53), the pseudo-inverses (50), (52) and (49)."""

from __future__ import annotations

import numpy as np
import pytest

from app.control.null_space import (
    condition_number,
    general_solution,
    null_space_vectors,
    printed_fourth_vector,
    pseudo_inverse,
    singular_values,
)
from app.core import geometry as geo
from app.core.fault import ServoFault
from app.core.features import jacobian_camera_motion, jacobian_point_motion

FOCAL = 0.008  # [m]


def _points(rng, n):
    uv = rng.uniform(-0.003, 0.003, (n, 2))  # [m], inside a 640x480 image of 10 um pixels
    return uv, rng.uniform(0.3, 3.0, n)


def test_the_four_vectors_span_the_null_space_of_both_signs() -> None:
    rng = np.random.default_rng(1)
    for _ in range(200):
        (uv,), (z,) = (x for x in _points(rng, 1))
        N = null_space_vectors(uv[0], uv[1], z, FOCAL)
        for J in (
            jacobian_point_motion(uv[None], [z], FOCAL),
            jacobian_camera_motion(uv[None], [z], FOCAL),
        ):
            rel = np.abs(J @ N.T).max() / (np.abs(J).max() * np.abs(N).max())
            assert rel < 1e-12
        # four independent directions: the null space of a rank-2 2x6 matrix has dimension 4
        Nn = N / np.linalg.norm(N, axis=1, keepdims=True)
        assert np.linalg.svd(Nn, compute_uv=False)[-1] > 1e-4


def test_the_printed_fourth_vector_is_not_in_the_null_space() -> None:
    u, v, z = 0.002, -0.001, 1.0
    J = jacobian_point_motion(np.array([[u, v]]), [z], FOCAL)
    n = printed_fourth_vector(u, v, z, FOCAL)
    assert np.abs(J @ n).max() / (np.abs(J).max() * np.abs(n).max()) > 1e-3


def test_the_null_vectors_are_finite_differences_of_a_still_image() -> None:
    """Moving the camera along n leaves the projection still to first order (central diff)."""
    rng = np.random.default_rng(2)
    for _ in range(50):
        (uv,), (z,) = (x for x in _points(rng, 1))
        P = z * np.array([uv[0] / FOCAL, uv[1] / FOCAL, 1.0])
        for n in null_space_vectors(uv[0], uv[1], z, FOCAL):
            n = n / np.linalg.norm(n)
            h = 1e-6
            proj = []
            for s in (h, -h):
                Q = geo.transform_points(geo.inverse(geo.exp_screw(n, s)), P[None])[0]
                proj.append(FOCAL * Q[:2] / Q[2])
            assert np.abs(proj[0] - proj[1]).max() / (2 * h) < 1e-9  # [m/unit] vs ~1e-2


def test_pseudo_inverses_are_least_squares_and_minimum_norm() -> None:
    rng = np.random.default_rng(3)
    for n_points in (1, 2, 3, 4):
        uv, z = _points(rng, n_points)
        J = jacobian_camera_motion(uv, z, FOCAL)
        f = rng.normal(size=2 * n_points) * 1e-3
        Jp = pseudo_inverse(J)
        np.testing.assert_allclose(Jp, np.linalg.pinv(J), rtol=1e-8, atol=1e-8 * np.abs(Jp).max())
        r = general_solution(J, f, np.zeros(6))
        if 2 * n_points >= 6:  # (50): the normal equations, and (I - J^+ J) = 0
            assert (
                np.abs(J.T @ (J @ r - f)).max()
                < 1e-12 * np.abs(J).max() ** 2 * np.abs(r).max() * 10
            )
            np.testing.assert_allclose(
                general_solution(J, f, rng.normal(size=6)), r, atol=1e-12 * np.abs(r).max()
            )
        else:  # (52): exact, and the smallest of all solutions (49)
            np.testing.assert_allclose(J @ r, f, atol=1e-12 * np.abs(f).max())
            other = general_solution(J, f, rng.normal(size=6))
            np.testing.assert_allclose(J @ other, f, atol=1e-12 * np.abs(f).max())
            assert np.linalg.norm(other) > np.linalg.norm(r)


def test_condition_number_and_singular_values() -> None:
    J = np.diag([4.0, 2.0, 1.0])
    np.testing.assert_allclose(singular_values(J), [4.0, 2.0, 1.0])
    assert condition_number(J) == pytest.approx(4.0)
    assert condition_number(np.zeros((2, 6))) == float("inf")


def test_a_singular_jacobian_is_refused_clearly() -> None:
    J = np.zeros((2, 6))
    with pytest.raises(ServoFault, match="singular"):
        pseudo_inverse(J)
