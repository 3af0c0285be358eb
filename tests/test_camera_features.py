"""Projection (eq 16), pixels, the image Jacobian (eqs 47, 48, 53), the pseudo-inverse (50, 52)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from app.control.ibvs import pseudo_inverse_solve
from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.core.fault import ServoFault
from app.core.features import jacobian_camera_motion, jacobian_point_motion, stack, unstack

LAM = 0.008  # the default focal length [m]


@pytest.fixture
def rng():
    return np.random.default_rng(47)


def points_in_front(rng, n=4):
    """Points well inside the default camera's view, 0.5-2 m away."""
    z = rng.uniform(0.5, 2.0, n)
    x = rng.uniform(-0.25, 0.25, n) * z
    y = rng.uniform(-0.2, 0.2, n) * z
    return np.c_[x, y, z]


def uv_of(P):
    """Eq (16) written out, with the default focal length."""
    return LAM * P[:, :2] / P[:, 2:3]


def eq_47(u, v, z, lam):
    """Eq (47) exactly as printed in the tutorial."""
    return np.array(
        [
            [lam / z, 0, -u / z, -u * v / lam, (lam**2 + u**2) / lam, -v],
            [0, lam / z, -v / z, (-(lam**2) - v**2) / lam, u * v / lam, u],
        ]
    )


# --- projection and pixels ---------------------------------------------------------------


def test_perspective_projection_eq_16_values():
    cam = Camera(Intrinsics())
    proj = cam.project([[0.1, -0.05, 2.0], [0.0, 0.0, 1.0]])
    assert_allclose(proj.uv, [[LAM * 0.05, -LAM * 0.025], [0.0, 0.0]], atol=1e-18)
    assert_allclose(proj.px, [[360.0, 220.0], [320.0, 240.0]], atol=1e-9)
    assert_allclose(proj.depth, [2.0, 1.0], atol=0)
    assert not proj.behind.any() and not proj.outside.any() and proj.ok


def test_projection_scales_with_focal_and_pixel_size():
    intr = Intrinsics(focal_m=0.004, pixel_size_m=(5e-6, 4e-6), principal_point_px=(100, 50))
    P = np.array([[0.2, 0.1, 1.0]])
    proj = Camera(intr).project(P)
    assert_allclose(proj.uv, [[0.0008, 0.0004]], atol=1e-18)
    assert_allclose(proj.px, [[100 + 0.0008 / 5e-6, 50 + 0.0004 / 4e-6]], atol=1e-9)
    # the same as OpenCV's camera matrix K applied to (x/z, y/z, 1)
    hom = intr.K @ np.r_[P[0, :2] / P[0, 2], 1.0]
    assert_allclose(proj.px[0], hom[:2], atol=1e-9)
    assert intr.focal_px == pytest.approx((800.0, 1000.0))


def test_pixels_image_plane_round_trip(rng):
    intr = Intrinsics(pixel_size_m=(7e-6, 9e-6), principal_point_px=(311.5, 247.25))
    uv = rng.uniform(-3e-3, 3e-3, (20, 2))
    px = intr.image_to_px(uv)
    assert_allclose(px, uv / [7e-6, 9e-6] + [311.5, 247.25], atol=1e-9)
    assert_allclose(intr.px_to_image(px), uv, atol=1e-17)
    assert_allclose(intr.image_to_px(intr.px_to_image(px)), px, atol=1e-10)


def test_points_behind_the_camera_are_nan_and_flagged():
    cam = Camera(Intrinsics())
    P = np.array([[0.1, 0.1, -1.0], [0.0, 0.0, 0.0], [0.01, 0.0, 1e-7], [0.1, -0.05, 2.0]])
    proj = cam.project(P)
    assert proj.behind.tolist() == [True, True, True, False]
    assert np.isnan(proj.uv[:3]).all() and np.isnan(proj.px[:3]).all()
    assert not proj.outside.any()  # behind is not also "outside"
    assert_allclose(proj.depth, P[:, 2], atol=0)  # the true depths are still reported
    assert_allclose(proj.px[3], [360.0, 220.0], atol=1e-9)  # the others are projected
    assert not proj.ok


def test_outside_the_image_flag():
    cam = Camera(Intrinsics())
    # px = 320 + 800 x / z, py = 240 + 800 y / z; the sensor is [0, 640) x [0, 480)
    P = np.array(
        [
            [0.399, 0.0, 1.0],  # px 639.2: in
            [0.401, 0.0, 1.0],  # px 640.8: out
            [-0.401, 0.0, 1.0],  # px -0.8: out
            [0.0, 0.299, 1.0],  # py 479.2: in
            [0.0, -0.301, 1.0],  # py -0.8: out
            [0.0, 0.0, 1.0],
        ]
    )
    proj = cam.project(P)
    assert proj.outside.tolist() == [False, True, True, False, True, False]
    assert not proj.behind.any()
    assert np.isfinite(proj.px).all()  # outside points are still projected
    assert not proj.ok


def test_intrinsics_with_errors():
    intr = Intrinsics()
    est = intr.with_errors(0.2, 5.0)
    assert est.focal_m == pytest.approx(0.008 * 1.2)
    assert est.principal_point_px == (325.0, 245.0)
    assert est.pixel_size_m == intr.pixel_size_m and est.resolution_px == intr.resolution_px
    assert intr.focal_m == 0.008 and intr.principal_point_px == (320.0, 240.0)  # unchanged
    assert intr.with_errors() == intr
    assert intr.with_errors(-0.5).focal_m == pytest.approx(0.004)
    with pytest.raises(ValueError):
        intr.with_errors(-1.0)
    with pytest.raises(ValueError):
        Intrinsics(focal_m=0.0)
    with pytest.raises(ValueError):
        Intrinsics(pixel_size_m=(1e-5, 0.0))


def test_stack_unstack():
    uv = np.arange(8.0).reshape(4, 2)
    f = stack(uv)
    assert f.tolist() == [0, 1, 2, 3, 4, 5, 6, 7]
    assert_allclose(unstack(f), uv, atol=0)


# --- the image Jacobian ------------------------------------------------------------------


CAMERA = Camera(Intrinsics())


def features_of_moving_points(P, v, s):
    """Points carried by the screw v about the camera origin for s seconds, fixed camera."""
    return stack(CAMERA.project(geo.transform_points(geo.exp_screw(v, s), P)).uv)


def features_from_moving_camera(P, v, s):
    """Static points seen from a camera moved by exp_screw(v, s): P' = exp(v s)^-1 P."""
    return stack(CAMERA.project(geo.transform_points(geo.inverse(geo.exp_screw(v, s)), P)).uv)


def central_difference(features, P, v, h=1e-5):
    return (features(P, v, h) - features(P, v, -h)) / (2 * h)


def test_jacobian_point_motion_is_eq_47_and_stacks_as_eq_48(rng):
    P = points_in_front(rng, 5)
    uv = uv_of(P)
    J = jacobian_point_motion(uv, P[:, 2], LAM)
    assert J.shape == (10, 6)
    for i, (u, v) in enumerate(uv):
        assert_allclose(J[2 * i : 2 * i + 2], eq_47(u, v, P[i, 2], LAM), rtol=1e-14, atol=0)
        single = jacobian_point_motion(uv[i : i + 1], P[i : i + 1, 2], LAM)
        assert_allclose(J[2 * i : 2 * i + 2], single, atol=0)


@pytest.mark.parametrize(
    ("jacobian", "moved_features"),
    [
        # Points moving with the screw (T, Omega) relative to a fixed camera (eq 12).
        (jacobian_point_motion, features_of_moving_points),
        # Static points seen from a camera moving with body screw v.
        (jacobian_camera_motion, features_from_moving_camera),
    ],
    ids=["point-motion", "camera-motion"],
)
def test_jacobian_against_finite_difference(rng, jacobian, moved_features):
    for _ in range(10):
        P = points_in_front(rng, 4)
        v = rng.normal(size=6) * [0.2, 0.2, 0.2, 0.5, 0.5, 0.5]
        J = jacobian(CAMERA.project(P).uv, P[:, 2], LAM)
        fd = central_difference(moved_features, P, v)
        rel = np.linalg.norm(J @ v - fd) / np.linalg.norm(fd)
        assert rel < 1e-6, rel
        for c in range(6):  # column by column, too (each DOF on its own)
            fd_c = central_difference(moved_features, P, np.eye(6)[c])
            assert np.linalg.norm(J[:, c] - fd_c) <= 1e-6 * np.linalg.norm(fd_c)


def test_camera_motion_jacobian_is_minus_point_motion(rng):
    P = points_in_front(rng, 4)
    uv = uv_of(P)
    Jc = jacobian_camera_motion(uv, P[:, 2], LAM)
    Jp = jacobian_point_motion(uv, P[:, 2], LAM)
    assert_allclose(Jc, -Jp, atol=0)
    assert np.abs(Jc).max() > 0
    out = np.empty((8, 6))
    assert jacobian_camera_motion(uv, P[:, 2], LAM, out=out) is out
    assert_allclose(out, Jc, atol=0)


@pytest.mark.parametrize("layout", ["fortran", "column-slice"])
def test_jacobian_out_buffer_of_any_layout(rng, layout):
    P = points_in_front(rng, 4)
    uv = uv_of(P)
    ref = jacobian_point_motion(uv, P[:, 2], LAM)
    out = np.zeros((8, 6), order="F") if layout == "fortran" else np.zeros((8, 12))[:, :6]
    got = jacobian_point_motion(uv, P[:, 2], LAM, out=out)
    assert got is out
    assert_allclose(out, ref, atol=0)


def visp_interaction_matrix(x, y, Z):
    """vpFeaturePoint::interaction for normalised coordinates (x, y) and depth Z."""
    return np.array(
        [
            [-1 / Z, 0, x / Z, x * y, -(1 + x * x), y],
            [0, -1 / Z, y / Z, 1 + y * y, -x * y, -x],
        ]
    )


def test_visp_interaction_matrix_is_camera_jacobian_with_unit_focal(rng):
    P = points_in_front(rng, 4)
    xy = P[:, :2] / P[:, 2:3]
    L = np.vstack([visp_interaction_matrix(x, y, Z) for (x, y), Z in zip(xy, P[:, 2], strict=True)])
    assert_allclose(jacobian_camera_motion(xy, P[:, 2], 1.0), L, rtol=1e-14, atol=1e-15)
    # with focal lambda, u = lambda x: J(lambda x, z, lambda) = lambda L(x, z)
    assert_allclose(jacobian_camera_motion(LAM * xy, P[:, 2], LAM), LAM * L, rtol=1e-13)


def null_space_vectors_of_eq_53(u, v, z, lam):
    """The four vectors of eq (53) exactly as printed."""
    s = u * u + v * v + lam * lam
    return [
        np.array([u, v, lam, 0, 0, 0]),
        np.array([0, 0, 0, u, v, lam]),
        np.array([u * v * z, -(u * u + lam * lam) * z, lam * v * z, -(lam**2), 0, u * lam]),
        np.array(
            [
                lam * s * z,
                0,
                -u * s * z,
                u * v * lam,
                -(u * u + lam * lam) * z,
                u * lam**2,
            ]
        ),
    ]


def corrected_fourth_vector(u, v, z, lam):
    """The 4th vector with entry 5 ``-(u^2+lambda^2) lambda`` and entry 6 ``v lambda^2``."""
    s = u * u + v * v + lam * lam
    return np.array(
        [lam * s * z, 0, -u * s * z, u * v * lam, -(u * u + lam * lam) * lam, v * lam**2]
    )


def relative_residual(J, n):
    return np.linalg.norm(J @ n) / (np.linalg.norm(J) * np.linalg.norm(n))


def test_null_space_of_eq_53(rng):
    """Vectors 1-3 of eq (53) are exact; the printed 4th is not in the null space.

    The 4th vector as printed leaves u_dot = (lambda^2+u^2)^2 (1 - z/lambda) + lambda^2 v (v - u)
    (not zero unless z = lambda and u = v); with its 5th entry -(u^2+lambda^2) lambda and its
    6th v lambda^2 it is in the null space, and the four vectors span it (rank 4).
    """
    P = points_in_front(rng, 6)
    for (u, v), z in zip(uv_of(P), P[:, 2], strict=True):
        J = jacobian_point_motion([[u, v]], [z], LAM)
        n1, n2, n3, n4 = null_space_vectors_of_eq_53(u, v, z, LAM)
        for n in (n1, n2, n3):
            assert relative_residual(J, n) < 1e-14
        assert relative_residual(J, n4) > 1e-2  # the printed 4th vector: NOT in the null space
        expected_u_dot = (LAM**2 + u * u) ** 2 * (1 - z / LAM) + LAM**2 * v * (v - u)
        assert (J @ n4)[0] == pytest.approx(expected_u_dot, rel=1e-9)
        fixed = corrected_fourth_vector(u, v, z, LAM)
        assert relative_residual(J, fixed) < 1e-14
        # the camera-motion Jacobian has the same null space
        assert relative_residual(jacobian_camera_motion([[u, v]], [z], LAM), fixed) < 1e-14
        basis = np.array([n1 / np.linalg.norm(n1), n2 / np.linalg.norm(n2)])
        basis = np.vstack([basis, n3 / np.linalg.norm(n3), fixed / np.linalg.norm(fixed)])
        assert np.linalg.matrix_rank(basis, tol=1e-9) == 4


def test_printed_fourth_vector_only_vanishes_in_a_special_case():
    # at z = lambda and u = v the printed vector happens to be a null vector
    u = v = 0.001
    J = jacobian_point_motion([[u, v]], [LAM], LAM)
    n4 = null_space_vectors_of_eq_53(u, v, LAM, LAM)[3]
    assert relative_residual(J, n4) < 1e-14


# --- the pseudo-inverse ------------------------------------------------------------------


@pytest.mark.parametrize("shape", [(8, 6), (4, 6), (6, 6)])
def test_pseudo_inverse_solve_equals_numpy_pinv(rng, shape):
    for _ in range(10):
        J = rng.normal(size=shape)
        e = rng.normal(size=shape[0])
        x, cond = pseudo_inverse_solve(J, e)
        assert_allclose(x, np.linalg.pinv(J) @ e, rtol=1e-9, atol=1e-12)
        assert cond == pytest.approx(np.linalg.cond(J), rel=1e-8)
        if shape[0] <= shape[1]:  # (52): an exact, minimum-norm solution
            assert_allclose(J @ x, e, atol=1e-12)
        else:  # (50): the least-squares residual is orthogonal to the columns of J
            assert_allclose(J.T @ (J @ x - e), 0.0, atol=1e-12)


def test_pseudo_inverse_solve_on_a_real_image_jacobian(rng):
    P = points_in_front(rng, 4)
    J = jacobian_camera_motion(uv_of(P), P[:, 2], LAM)
    e = rng.normal(size=8) * 1e-4
    x, cond = pseudo_inverse_solve(J, e)
    assert_allclose(x, np.linalg.pinv(J) @ e, rtol=1e-8, atol=1e-14)
    assert cond == pytest.approx(np.linalg.cond(J), rel=1e-6)


def test_pseudo_inverse_solve_raises_on_singular_matrices(rng):
    A = rng.normal(size=(8, 5))
    tall = A @ rng.normal(size=(5, 6))  # rank 5 < 6
    with pytest.raises(ServoFault, match="singular"):
        pseudo_inverse_solve(tall, rng.normal(size=8))
    wide = rng.normal(size=(4, 6))
    wide[3] = wide[0] - 2 * wide[1]  # rank 3 < 4
    with pytest.raises(ServoFault, match="singular"):
        pseudo_inverse_solve(wide, rng.normal(size=4))
    # four images of one and the same point: rank 2
    same = jacobian_camera_motion(np.tile([[1e-3, -5e-4]], (4, 1)), np.ones(4), LAM)
    with pytest.raises(ServoFault, match="singular"):
        pseudo_inverse_solve(same, rng.normal(size=8))
    with pytest.raises(ServoFault):
        pseudo_inverse_solve(np.zeros((8, 6)), np.ones(8))


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_pseudo_inverse_solve_reports_a_non_finite_jacobian_as_servo_fault(rng, bad):
    J = rng.normal(size=(8, 6))
    J[2, 3] = bad
    with pytest.raises(ServoFault, match="not finite"):
        pseudo_inverse_solve(J, np.ones(8))


@pytest.mark.parametrize("n", [1, 4, 25])
def test_stacked_jacobian_equals_the_reference_functions(rng, n):
    from app.core.features import StackedJacobian

    P = points_in_front(rng, n)
    uv = uv_of(P)
    for sign, reference in ((1.0, jacobian_point_motion), (-1.0, jacobian_camera_motion)):
        fast = StackedJacobian(n, LAM, sign)
        assert_allclose(fast(uv, P[:, 2]), reference(uv, P[:, 2], LAM), rtol=1e-13, atol=1e-18)
