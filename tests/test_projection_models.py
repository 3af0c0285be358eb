"""Scaled orthographic (17) and affine (18) projection, the Taylor expansion of (16), the fit."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from app.core.camera import (
    PERSPECTIVE,
    AffineProjection,
    Camera,
    Intrinsics,
    ScaledOrthographicProjection,
    fit_affine,
    perspective_linearization,
)

LAM = 0.008  # the default focal length [m]


@pytest.fixture
def rng():
    return np.random.default_rng(18)


def cube(centre, side, n=3):
    """An n x n x n grid of points (n^3, 3) of the given side [m], symmetric about ``centre``."""
    s = np.linspace(-side / 2, side / 2, n)
    grid = np.array([(a, b, c) for a in s for b in s for c in s])
    return np.asarray(centre, dtype=float) + grid


# --- scaled orthographic (17) ------------------------------------------------------------


def test_scaled_orthographic_eq_17_values():
    model = ScaledOrthographicProjection(reference_depth_m=2.0)
    cam = Camera(Intrinsics(), model)
    proj = cam.project([[0.1, -0.05, 3.0], [0.1, -0.05, 0.5], [0.0, 0.0, 1.0]])
    # s = 0.008 / 2 = 0.004 whatever the depth of the point
    assert model.scale(LAM) == pytest.approx(0.004, rel=1e-15)
    assert_allclose(proj.uv, [[4e-4, -2e-4], [4e-4, -2e-4], [0.0, 0.0]], atol=1e-18)
    assert_allclose(proj.px, [[360.0, 220.0], [360.0, 220.0], [320.0, 240.0]], atol=1e-9)
    assert model.name == "scaled-orthographic"


def test_scaled_orthographic_is_perspective_at_the_reference_depth(rng):
    P = np.c_[rng.uniform(-0.3, 0.3, (10, 2)), np.full(10, 1.7)]
    ortho = Camera(Intrinsics(), ScaledOrthographicProjection(1.7)).project(P)
    persp = Camera(Intrinsics()).project(P)
    assert_allclose(ortho.uv, persp.uv, rtol=1e-14, atol=1e-20)


def test_reference_depth_about_the_centroid_is_the_mean_depth():
    P = np.array([[0.0, 0.0, 1.0], [0.1, 0.0, 2.0], [0.0, 0.2, 1.5], [0.3, 0.1, 3.5]])
    model = ScaledOrthographicProjection.about_centroid(P)
    assert model.reference_depth_m == pytest.approx(2.0, rel=1e-15)


def test_scaled_orthographic_is_an_affine_camera(rng):
    model = ScaledOrthographicProjection(1.25)
    affine = model.as_affine(LAM)
    assert_allclose(affine.A, [[LAM / 1.25, 0, 0], [0, LAM / 1.25, 0]], rtol=1e-15)
    assert_allclose(affine.c, [0.0, 0.0], atol=0)
    P = rng.uniform([-0.5, -0.5, 0.5], [0.5, 0.5, 3.0], (20, 3))
    assert_allclose(affine.project_uv(P, LAM), model.project_uv(P, LAM), rtol=1e-14, atol=1e-20)


@pytest.mark.parametrize("depth", [0.0, -1.0, float("nan"), float("inf")])
def test_scaled_orthographic_refuses_a_bad_reference_depth(depth):
    with pytest.raises(ValueError, match="reference depth must be a positive distance"):
        ScaledOrthographicProjection(depth)


def test_points_behind_are_flagged_by_every_model():
    P = np.array([[0.1, 0.1, -1.0], [0.1, -0.05, 2.0]])
    models = (
        ScaledOrthographicProjection(2.0),
        AffineProjection(np.eye(2, 3) * 1e-3, np.zeros(2)),
    )
    for model in models:
        proj = Camera(Intrinsics(), model).project(P)
        assert proj.behind.tolist() == [True, False]
        assert np.isnan(proj.uv[0]).all() and np.isfinite(proj.uv[1]).all()


# --- affine (18) -------------------------------------------------------------------------


def test_affine_eq_18_values():
    A = 1e-3 * np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    model = AffineProjection(A, [1e-4, -1e-4])
    uv = model.project_uv(np.array([[0.1, 0.2, 1.0]]), focal_m=123.0)  # focal is not used
    # u = 1e-3 (0.1 + 0.4 + 3.0) + 1e-4, v = 1e-3 (0.4 + 1.0 + 6.0) - 1e-4
    assert_allclose(uv, [[3.6e-3, 7.3e-3]], rtol=1e-14)
    px = Camera(Intrinsics(), model).project([[0.1, 0.2, 1.0]]).px
    assert_allclose(px, [[320 + 360.0, 240 + 730.0]], atol=1e-9)


def test_affine_model_is_immutable_and_checked():
    model = AffineProjection(np.zeros((2, 3)), np.zeros(2))
    with pytest.raises(ValueError):
        model.A[0, 0] = 1.0
    with pytest.raises(ValueError, match="A 2x3 and c 2x1"):
        AffineProjection(np.zeros((3, 3)), np.zeros(2))
    with pytest.raises(ValueError, match="finite"):
        AffineProjection(np.full((2, 3), np.nan), np.zeros(2))


# --- the Taylor expansion of (16) --------------------------------------------------------


def test_linearization_hand_values():
    model = perspective_linearization([0.15, 0.1, 1.0], LAM)
    # A = lambda / z0 [[1, 0, -x0/z0], [0, 1, -y0/z0]], c = pi(P0)
    assert_allclose(model.A, [[0.008, 0.0, -0.0012], [0.0, 0.008, -0.0008]], rtol=1e-14)
    assert_allclose(model.c, [0.0012, 0.0008], rtol=1e-14)


def test_linearization_is_the_derivative_of_perspective(rng):
    for _ in range(5):
        P0 = rng.uniform([-0.5, -0.4, 0.5], [0.5, 0.4, 3.0])
        model = perspective_linearization(P0, LAM)
        h = 1e-6
        J = np.column_stack(
            [
                (PERSPECTIVE.project_uv((P0 + h * e)[None], LAM)[0]
                 - PERSPECTIVE.project_uv((P0 - h * e)[None], LAM)[0]) / (2 * h)
                for e in np.eye(3)
            ]
        )  # fmt: skip
        assert_allclose(model.A, J, rtol=1e-7, atol=1e-14)
        assert_allclose(model.project_uv(P0[None]), PERSPECTIVE.project_uv(P0[None], LAM))
        assert_allclose(model.A @ P0, [0.0, 0.0], atol=1e-17)  # constant along the ray


def test_linearization_error_is_second_order():
    P0 = np.array([0.2, -0.1, 1.2])
    model = perspective_linearization(P0, LAM)
    d = np.array([0.3, 0.5, 0.8]) / np.linalg.norm([0.3, 0.5, 0.8])
    errors = []
    for h in (0.04, 0.02, 0.01, 0.005):
        P = (P0 + h * d)[None]
        errors.append(np.linalg.norm(model.project_uv(P) - PERSPECTIVE.project_uv(P, LAM)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 1.9) & (orders < 2.1)), orders


def test_linearization_refuses_a_point_behind():
    with pytest.raises(ValueError, match="behind the camera"):
        perspective_linearization([0.0, 0.0, -0.5], LAM)


# --- fitting (18) by least squares -------------------------------------------------------


def test_fit_is_exact_on_affine_data(rng):
    for _ in range(5):
        A = rng.normal(0, 5e-3, (2, 3))
        c = rng.normal(0, 1e-3, 2)
        P = rng.uniform([-0.5, -0.5, 0.5], [0.5, 0.5, 3.0], (12, 3))
        uv = P @ A.T + c
        fit = fit_affine(P, uv)
        scale = np.abs(uv).max()
        assert fit.unique and fit.rank == 4
        assert fit.rms_m < 1e-12 * scale and fit.max_m < 1e-12 * scale
        assert_allclose(fit.model.A, A, rtol=0, atol=1e-12 * np.abs(A).max())
        assert_allclose(fit.model.c, c, rtol=0, atol=1e-12 * np.abs(c).max())


def test_fit_stays_exact_for_a_small_cloud_far_away(rng):
    """1 mm of spread at 3 m: centring and scaling keep the regression well conditioned."""
    A = np.array([[2.7e-3, 1e-5, -4e-4], [0.0, 2.7e-3, 2e-4]])
    c = np.array([5e-4, -3e-4])
    P = cube([0.2, -0.1, 3.0], 1e-3)
    fit = fit_affine(P, P @ A.T + c)
    assert_allclose(fit.model.A, A, rtol=0, atol=1e-10 * np.abs(A).max())
    assert_allclose(fit.model.c, c, rtol=0, atol=1e-10 * np.abs(c).max())


def test_fit_recovers_scaled_orthography():
    model = ScaledOrthographicProjection(1.5)
    P = cube([0.1, 0.05, 1.5], 0.4)
    fit = fit_affine(P, model.project_uv(P, LAM))
    expected = model.as_affine(LAM)
    assert_allclose(fit.model.A, expected.A, rtol=0, atol=1e-15)
    assert_allclose(fit.model.c, expected.c, rtol=0, atol=1e-16)


def test_fit_on_perspective_data_is_least_squares(rng):
    """The residual is orthogonal to every column of the design matrix [P 1] (normal eqs)."""
    P = rng.uniform([-0.3, -0.3, 0.6], [0.3, 0.3, 1.5], (30, 3))
    uv = PERSPECTIVE.project_uv(P, LAM)
    fit = fit_affine(P, uv)
    assert fit.rms_m > 1e-5  # perspective is not affine over such a volume
    design = np.c_[P, np.ones(len(P))]
    assert_allclose(design.T @ fit.residuals_m, 0.0, atol=1e-15)
    # and any other affine camera does worse
    cost = np.sum(fit.residuals_m**2)
    for _ in range(20):
        other = AffineProjection(
            fit.model.A + rng.normal(0, 1e-5, (2, 3)), fit.model.c + rng.normal(0, 1e-5, 2)
        )
        assert np.sum((uv - other.project_uv(P)) ** 2) > cost


def test_fit_on_perspective_data_tends_to_the_taylor_expansion():
    """A symmetric calibration cube of side h around P0: |A - A0| and the residual are O(h^2)."""
    P0 = np.array([0.15, 0.1, 1.0])
    tangent = perspective_linearization(P0, LAM)
    gaps, residuals = [], []
    for h in (0.2, 0.1, 0.05, 0.025, 0.0125):
        P = cube(P0, h)
        fit = fit_affine(P, PERSPECTIVE.project_uv(P, LAM))
        gaps.append(np.linalg.norm(fit.model.A - tangent.A) / np.linalg.norm(tangent.A))
        residuals.append(fit.rms_m)
    for values in (gaps, residuals):
        orders = np.log2(np.array(values[:-1]) / np.array(values[1:]))
        assert np.all((orders > 1.9) & (orders < 2.1)), orders
    assert gaps[-1] < 1e-4


def test_fit_with_weights_ignores_points_of_weight_zero(rng):
    P = rng.uniform([-0.3, -0.3, 0.6], [0.3, 0.3, 1.5], (15, 3))
    uv = PERSPECTIVE.project_uv(P, LAM)
    w = np.r_[np.ones(10), np.zeros(5)]
    weighted = fit_affine(P, uv, weights=w)
    subset = fit_affine(P[:10], uv[:10])
    assert_allclose(weighted.model.A, subset.model.A, rtol=1e-12)
    assert_allclose(weighted.model.c, subset.model.c, rtol=1e-12, atol=1e-18)


def test_fit_on_coplanar_points_reports_rank_3_and_stays_exact_on_the_plane(rng):
    A = rng.normal(0, 5e-3, (2, 3))
    c = rng.normal(0, 1e-3, 2)
    P = np.c_[rng.uniform(-0.3, 0.3, (8, 2)), np.full(8, 1.0)]  # all on z = 1
    fit = fit_affine(P, P @ A.T + c)
    assert fit.rank == 3 and not fit.unique
    assert fit.max_m < 1e-12 * 5e-3
    Q = np.c_[rng.uniform(-0.3, 0.3, (5, 2)), np.full(5, 1.0)]
    assert_allclose(fit.model.project_uv(Q), Q @ A.T + c, atol=1e-15)


@pytest.mark.parametrize(
    ("P", "uv", "weights", "message"),
    [
        (np.zeros((4, 2)), np.zeros((4, 2)), None, "N 3D points"),
        (np.zeros((4, 3)), np.zeros((3, 2)), None, "N 3D points"),
        (np.zeros((0, 3)), np.zeros((0, 2)), None, "N 3D points"),
        (np.full((4, 3), np.nan), np.zeros((4, 2)), None, "finite"),
        (np.ones((4, 3)), np.zeros((4, 2)), [1, 1, -1, 1], "weights"),
        (np.ones((4, 3)), np.zeros((4, 2)), [0, 0, 0, 0], "weights"),
    ],
)
def test_fit_refuses_bad_input_with_a_message(P, uv, weights, message):
    with pytest.raises(ValueError, match=message):
        fit_affine(P, uv, weights)
