"""Feature parameters from geometry and from images (app.core.feature_params,
app.imaging.render_features).

Every formula is checked against numbers obtained another way: brute-force sums over a fine
grid, a least-squares conic through projected points, OpenCV on synthetic point sets, and
closed forms for a target that faces the camera.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.core import feature_params as fp
from app.core import geometry as geo
from app.core.camera import Intrinsics
from app.imaging.render_features import FeatureRenderer, draw_overlay, edge_bound_px

TARGET = fp.FeatureTarget()
INTR = Intrinsics()
K = INTR.K


def _H(pose) -> np.ndarray:
    return fp.homography(geo.pose_from_xyz_deg(pose), K)


def _grid_moments(inside, lo, hi, n=1200):
    """Raw moments by a midpoint sum over an n x n grid of [lo, hi]^2."""
    t = lo + (np.arange(n) + 0.5) * (hi - lo) / n
    x, y = np.meshgrid(t, t)
    w = inside(x, y) * ((hi - lo) / n) ** 2
    return np.array([w.sum(), (w * x).sum(), (w * y).sum(), (w * x * x).sum(),
                     (w * x * y).sum(), (w * y * y).sum()])  # fmt: skip


# --- geometry ----------------------------------------------------------------------------


def _second(area, a, b) -> float:
    """int a b dA over a triangle with vertex coordinates a, b (3,)."""
    return area / 12 * (np.dot(a, b) + a.sum() * b.sum())


def test_polygon_moments_match_a_fan_of_triangles_and_do_not_depend_on_vertex_order() -> None:
    """Independent closed forms per triangle: int x dA = A (x1 + x2 + x3) / 3,
    int x y dA = A / 12 (2 (x1 y1 + x2 y2 + x3 y3) + x1 y2 + x2 y1 + x1 y3 + x3 y1 + x2 y3 + x3 y2).
    """
    v = np.array([[1.0, 1.0], [6.0, 2.0], [7.0, 6.0], [3.0, 8.0], [0.5, 5.0]])
    total = np.zeros(6)
    for p, q in zip(v[1:-1], v[2:], strict=True):
        tri = np.array([v[0], p, q])
        (x1, y1), (x2, y2), (x3, y3) = tri
        area = abs((x2 - x1) * (y3 - y1) - (x3 - x1) * (y2 - y1)) / 2
        sx, sy = tri.sum(axis=0)
        x, y = tri[:, 0], tri[:, 1]
        total += [area, area * sx / 3, area * sy / 3, _second(area, x, x),
                  _second(area, x, y), _second(area, y, y)]  # fmt: skip
    m = fp.polygon_moments(v)
    np.testing.assert_allclose(m, total, rtol=1e-13)
    np.testing.assert_allclose(fp.polygon_moments(v[::-1]), m, rtol=1e-13)


def test_central_moments_of_a_rotated_rectangle() -> None:
    """A w x h rectangle has variances w^2/12 and h^2/12 along its sides."""
    w, h, angle = 6.0, 2.0, np.radians(30.0)
    R = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    corners = np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) / 2 @ R.T + [10.0, -3.0]
    area, centroid, mu = fp.central_moments(fp.polygon_moments(corners))
    cov = R @ np.diag([w * w / 12, h * h / 12]) @ R.T
    assert area == pytest.approx(w * h)
    np.testing.assert_allclose(centroid, [10.0, -3.0], atol=1e-12)
    np.testing.assert_allclose(mu, [cov[0, 0], cov[0, 1], cov[1, 1]], atol=1e-12)
    e = fp.ellipse_from_moments(centroid, mu)
    assert e.phi == pytest.approx(angle) and e.a == pytest.approx(w / np.sqrt(3))


def test_ellipse_and_conic_round_trip_at_any_scale_and_sign() -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        a, b = sorted(rng.uniform(1.0, 50.0, 2), reverse=True)
        e = fp.Ellipse(rng.uniform(-100, 100, 2), a, b, rng.uniform(0.0, np.pi))
        for scale in (1.0, -3.7, 1e-6):
            back = fp.ellipse_from_conic(scale * e.conic())
            np.testing.assert_allclose(back.centre, e.centre, atol=1e-9)
            assert back.a == pytest.approx(a) and back.b == pytest.approx(b)
            assert abs(fp.angle_difference(back.phi, e.phi, np.pi)) < 1e-9
        pts = e.boundary(36)
        h = np.column_stack([pts, np.ones(36)])
        np.testing.assert_allclose(np.einsum("ni,ij,nj->n", h, e.conic(), h), 0.0, atol=1e-9)


def test_a_hyperbola_is_not_an_ellipse() -> None:
    assert fp.ellipse_from_conic(np.diag([1.0, -1.0, -1.0])) is None
    assert fp.ellipse_from_conic(np.diag([1.0, 1.0, 1.0])) is None  # no real points


def test_circle_facing_the_camera_images_as_a_circle_about_its_centre_image() -> None:
    z = 0.8
    H = _H((0.03, -0.02, z, 0, 0, 0))
    a = fp.project_features(TARGET, H)
    f = INTR.focal_px[0]
    assert a.ellipse.a == pytest.approx(f * TARGET.circle_radius_m / z, rel=1e-12)
    assert a.ellipse.b == pytest.approx(a.ellipse.a, rel=1e-12)
    np.testing.assert_allclose(a.ellipse.centre, a.circle_centre_image, atol=1e-9)
    X, Y = TARGET.circle_centre_m
    np.testing.assert_allclose(a.circle_centre_image, K[:2, :2] @ [X + 0.03, Y - 0.02] / z
                               + K[:2, 2], atol=1e-9)  # fmt: skip
    biases = fp.method_biases(TARGET, H)
    assert max(biases.values()) < 1e-9


def test_tilted_circle_image_matches_a_conic_fitted_to_projected_points() -> None:
    """Independent: project 3D circle points, fit the conic by SVD, compare the ellipse."""
    pose = (0.02, 0.01, 0.5, 50.0, -20.0, 30.0)
    H = _H(pose)
    c = np.array(TARGET.circle_centre_m)
    t = np.linspace(0, 2 * np.pi, 50, endpoint=False)
    xy, _ = fp.project_plane_points(H, c + TARGET.circle_radius_m * np.column_stack(
        [np.cos(t), np.sin(t)]))  # fmt: skip
    x, y = (xy - xy.mean(axis=0)).T  # centred for conditioning
    A = np.column_stack([x * x, x * y, y * y, x, y, np.ones_like(x)])
    p = np.linalg.svd(A)[2][-1]
    C = np.array([[p[0], p[1] / 2, p[3] / 2], [p[1] / 2, p[2], p[4] / 2],
                  [p[3] / 2, p[4] / 2, p[5]]])  # fmt: skip
    fitted = fp.ellipse_from_conic(C)
    a = fp.project_features(TARGET, H)
    np.testing.assert_allclose(a.ellipse.centre, fitted.centre + xy.mean(axis=0), atol=1e-7)
    assert a.ellipse.a == pytest.approx(fitted.a, rel=1e-9)
    assert a.ellipse.b == pytest.approx(fitted.b, rel=1e-9)
    shift = np.linalg.norm(a.ellipse.centre - a.circle_centre_image)
    assert shift > 2.0, "the ellipse's centre is not the image of the circle's centre"


def test_point_features_are_eq_16_and_the_image_plane_version_scales() -> None:
    T = geo.pose_from_xyz_deg((0.05, -0.04, 0.7, 25.0, -10.0, 40.0))
    P = geo.transform_points(T, np.array([[*TARGET.p1_m, 0.0], [*TARGET.p2_m, 0.0]]))
    lam = INTR.focal_m
    uv = lam * P[:, :2] / P[:, 2:3]  # eq (16) [m]
    metres = fp.project_features(TARGET, fp.homography(T, np.diag([lam, lam, 1.0])))
    np.testing.assert_allclose([metres.p1, metres.p2], uv, atol=1e-15)
    pixels = fp.project_features(TARGET, fp.homography(T, K))
    np.testing.assert_allclose([pixels.p1, pixels.p2], INTR.image_to_px(uv), atol=1e-9)
    s = INTR.pixel_size_m[0]
    assert pixels.distance * s == pytest.approx(metres.distance, rel=1e-12)
    assert pixels.area * s * s == pytest.approx(metres.area, rel=1e-12)
    assert pixels.orientation == pytest.approx(metres.orientation, abs=1e-12)
    f = pixels.vector()
    assert f.shape == (len(fp.FEATURE_NAMES),) and np.all(np.isfinite(f))


def test_area_scales_with_inverse_depth_squared_facing_the_camera() -> None:
    a1 = fp.project_features(TARGET, _H((0, 0, 0.5, 0, 0, 0)))
    a2 = fp.project_features(TARGET, _H((0, 0, 1.0, 0, 0, 0)))
    assert a1.area / a2.area == pytest.approx(4.0, rel=1e-12)
    plane_area = fp.polygon_moments(TARGET.polygon())[0]
    assert a1.area == pytest.approx(plane_area * (INTR.focal_px[0] / 0.5) ** 2, rel=1e-12)


def test_line_normal_form_conventions() -> None:
    horizontal = fp.Line.through(np.array([0.0, 5.0]), np.array([10.0, 5.0]))
    assert horizontal.theta == pytest.approx(np.pi / 2) and horizontal.rho == pytest.approx(5)
    vertical = fp.Line.through(np.array([-3.0, 0.0]), np.array([-3.0, 1.0]))
    assert vertical.theta == pytest.approx(0.0) and vertical.rho == pytest.approx(-3.0)
    rng = np.random.default_rng(2)
    for _ in range(50):
        p, q = rng.uniform(-100, 100, (2, 2))
        line = fp.Line.through(p, q)
        assert 0.0 <= line.theta < np.pi
        np.testing.assert_allclose(line.distance(np.array([p, q])), 0.0, atol=1e-9)
        assert line == fp.Line.through(q, p) or np.allclose(
            [line.rho, line.theta], [fp.Line.through(q, p).rho, fp.Line.through(q, p).theta]
        )
    assert fp.Line.from_homogeneous([0.0, 0.0, 1.0]) is None


def test_angle_difference_wraps() -> None:
    assert fp.angle_difference(np.radians(179), np.radians(-179)) == pytest.approx(np.radians(-2))
    assert fp.angle_difference(np.radians(1), np.radians(179), np.pi) == pytest.approx(
        np.radians(2)
    )


@pytest.mark.parametrize("phi_deg", [0, 10, 30, 45, 80, 90, 100, 135, 170, 179.5])
def test_fit_ellipse_convention_is_normalised(phi_deg) -> None:
    """STACK.md: cv2.fitEllipse returns (minor, major) with the minor axis's angle."""
    e = fp.Ellipse(np.array([200.0, 150.0]), 60.0, 30.0, np.radians(phi_deg))
    box = cv2.fitEllipse(e.boundary(400).astype(np.float32))
    back = fp.ellipse_from_fit(box)
    np.testing.assert_allclose(back.centre, e.centre, atol=1e-3)
    assert back.a == pytest.approx(60.0, abs=1e-3) and back.b == pytest.approx(30.0, abs=1e-3)
    assert abs(fp.angle_difference(back.phi, e.phi, np.pi)) < 1e-4


def test_ellipse_from_moments_of_a_filled_ellipse_is_the_ellipse() -> None:
    e = fp.Ellipse(np.array([4.5, 5.0]), 3.0, 1.5, np.radians(65.0))
    C = e.conic()

    def inside(x, y):
        h = np.stack([x, y, np.ones_like(x)], axis=-1)
        return np.einsum("...i,ij,...j->...", h, C, h) <= 0

    _, centroid, mu = fp.central_moments(_grid_moments(inside, 0.0, 10.0))
    back = fp.ellipse_from_moments(centroid, mu)
    np.testing.assert_allclose(back.centre, e.centre, atol=1e-4)
    assert back.a == pytest.approx(3.0, abs=1e-3) and back.b == pytest.approx(1.5, abs=1e-3)
    assert back.phi == pytest.approx(e.phi, abs=1e-4)


def test_discrepancies_are_displacements() -> None:
    a = fp.project_features(TARGET, _H((0, 0, 0.6, 10, 20, 30)))
    assert max(fp.discrepancies(a, a).values()) < 1e-9
    shifted = fp.Features(p1=a.p1 + [3.0, 4.0], p2=a.p2 + [3.0, 4.0])
    d = fp.discrepancies(a, shifted)
    assert d["p1"] == pytest.approx(5.0) and d["distance"] == pytest.approx(0.0, abs=1e-9)
    assert d["orientation"] == pytest.approx(0.0, abs=1e-9) and "area" not in d
    turned = fp.Features(ellipse=fp.Ellipse(a.ellipse.centre, a.ellipse.a, a.ellipse.b,
                                             a.ellipse.phi + 0.01))  # fmt: skip
    d = fp.discrepancies(a, turned)
    assert d["ellipse_orientation"] == pytest.approx(0.01 * (a.ellipse.a - a.ellipse.b))


def test_degenerate_poses_are_reported_not_raised() -> None:
    edge_on = geo.pose_from_xyz_deg((0.0, 0.0, 0.0, 90.0, 0.0, 0.0))  # plane through the centre
    H = fp.homography(edge_on, K)
    a = fp.project_features(TARGET, H)
    assert "all" in a.notes and a.p1 is None and np.all(np.isnan(a.vector()))
    assert np.all(np.isnan(list(fp.method_biases(TARGET, H).values())))
    image = FeatureRenderer(TARGET, INTR).render(edge_on)
    assert fp.discrepancies(a, fp.measure_features(image, TARGET)) == {}
    crossing = geo.pose_from_xyz_deg((0.0, 0.0, 0.05, 80.0, 0.0, 0.0))  # plate crosses z = 0
    a = fp.project_features(TARGET, fp.homography(crossing, K))
    assert "circle" in a.notes or "polygon" in a.notes
    image = FeatureRenderer(TARGET, INTR).render(crossing)
    m = fp.measure_features(image, TARGET)
    assert isinstance(m.notes, dict)
    blank = np.full((480, 640, 3), 255, np.uint8)
    m = fp.measure_features(blank, TARGET)
    assert set(m.notes) >= {"p1", "p2", "polygon", "circle", "line"}
    assert all(v == "not in the image" for v in m.notes.values())


# --- rendering and measurement --------------------------------------------------------------


def test_rendered_coverage_integrates_to_the_exact_area() -> None:
    """Facing the camera: the ink coverage sums to the projected area within the edge bound."""
    T = geo.pose_from_xyz_deg((0.0, 0.0, 0.6, 0.0, 0.0, 7.0))
    image = FeatureRenderer(TARGET, INTR).render(T, supersample=4)
    shapes = fp.find_shapes(image, TARGET)
    a = fp.project_features(TARGET, fp.homography(T, K))
    circle = a.ellipse
    covered = shapes["circle"].moments["m00"]
    exact = np.pi * circle.a * circle.b
    assert abs(covered - exact) < 2 * np.pi * circle.a * edge_bound_px(4) / 4
    assert abs(shapes["polygon"].moments["m00"] - a.area) < a.perimeter * edge_bound_px(4) / 4


def test_edge_bound_shrinks_with_supersampling() -> None:
    assert edge_bound_px(1) == pytest.approx(1 / np.sqrt(2), abs=0.005)
    assert edge_bound_px(4) < edge_bound_px(2) < edge_bound_px(1)


@pytest.mark.parametrize(
    "pose", [(0.0, 0.0, 0.6, 20.0, -25.0, 10.0), (0.04, 0.03, 0.9, -40.0, 35.0, -120.0)]
)
def test_measured_features_agree_with_geometry(pose) -> None:
    T = geo.pose_from_xyz_deg(pose)
    H = fp.homography(T, K)
    image = FeatureRenderer(TARGET, INTR).render(T, supersample=4)
    a, m = fp.project_features(TARGET, H), fp.measure_features(image, TARGET)
    d = fp.discrepancies(a, m)
    tol = fp.tolerances(a, fp.method_biases(TARGET, H), edge_bound_px(4, TARGET))
    assert len(d) == 12, m.notes
    for key, value in d.items():
        assert value <= tol[key], f"{key}: {value:.4f} px > {tol[key]:.4f} px"


def test_measurement_detects_a_wrong_model() -> None:
    """The comparison can fail: a target printed 2 % larger than believed is caught."""
    T = geo.pose_from_xyz_deg((0.0, 0.0, 0.6, 20.0, -25.0, 10.0))
    H = fp.homography(T, K)
    big = fp.FeatureTarget(circle_radius_m=TARGET.circle_radius_m * 1.02)
    image = FeatureRenderer(big, INTR).render(T)
    a, m = fp.project_features(TARGET, H), fp.measure_features(image, TARGET)
    d = fp.discrepancies(a, m)
    tol = fp.tolerances(a, fp.method_biases(TARGET, H), edge_bound_px(4))
    assert d["ellipse_axes"] > 5 * tol["ellipse_axes"]


def test_cut_and_noisy_shapes() -> None:
    renderer = FeatureRenderer(TARGET, INTR)
    near = geo.pose_from_xyz_deg((0.03, 0.0, 0.3, 0.0, 0.0, 0.0))  # circle across the edge
    m = fp.measure_features(renderer.render(near), TARGET)
    assert m.notes.get("circle") == "cut by the image border" and m.ellipse is None
    T = geo.pose_from_xyz_deg((0.0, 0.0, 0.6, 20.0, -25.0, 10.0))
    noisy = renderer.render(T, noise=6.0, rng=np.random.default_rng(3))
    clean = renderer.render(T)
    assert not np.array_equal(noisy, clean)
    m = fp.measure_features(noisy, TARGET)
    a = fp.project_features(TARGET, fp.homography(T, K))
    d = fp.discrepancies(a, m)
    assert len(d) >= 11 and max(d.values()) < 2.0


def test_texture_and_overlay() -> None:
    renderer = FeatureRenderer(TARGET, INTR)
    tex = renderer.texture(256)
    assert tex.shape == (256, 256, 3)
    # Row index runs along +Y: the circle (Y < 0, X > 0) is in the upper right quarter, red.
    cx, cy = ((np.array(TARGET.circle_centre_m) / TARGET.plate_side_m + 0.5) * 256).astype(int)
    assert cy < 128 < cx and tuple(tex[cy, cx]) == tuple(TARGET.inks["circle"][::-1])
    T = geo.pose_from_xyz_deg((0.0, 0.0, 0.6, 20.0, -25.0, 10.0))
    image = renderer.render(T)
    a = fp.project_features(TARGET, fp.homography(T, K))
    out = draw_overlay(image, fp.measure_features(image, TARGET), a, "a message")
    assert out.shape == image.shape and not np.array_equal(out, image)
    assert np.array_equal(draw_overlay(image, fp.Features(), fp.Features()), image)
