"""Dots by threshold and moments, ellipses by moments and by a fit (app/tracking/blobs.py),
against discs and ellipses rendered with exact pixel coverage."""

from __future__ import annotations

import numpy as np
import pytest

from app.tracking.blobs import (
    DotSettings,
    DotTracker,
    Ellipse,
    Weighting,
    ellipse_from_moments,
    find_blob,
    fit_ellipse,
    moments_centroid,
)


def ellipse_image(shape, centre, a, b, angle=0.0, dark=30.0, bright=220.0, ss=8):
    """An ellipse (semi-axes a, b [px], major axis at ``angle``) with each pixel's grey level
    the covered fraction of it (``ss`` x ``ss`` samples per pixel)."""
    h, w = shape
    ys = (np.arange(h * ss) + 0.5) / ss - 0.5
    xs = (np.arange(w * ss) + 0.5) / ss - 0.5
    X, Y = np.meshgrid(xs - centre[0], ys - centre[1])
    c, s = np.cos(angle), np.sin(angle)
    u, v = c * X + s * Y, -s * X + c * Y
    cover = ((u / a) ** 2 + (v / b) ** 2 < 1.0).reshape(h, ss, w, ss).mean(axis=(1, 3))
    return bright - (bright - dark) * cover


def test_moments_of_a_point_and_a_bar() -> None:
    w = np.zeros((5, 7))
    w[3, 2] = 2.0
    c, m00, second = moments_centroid(w)
    assert m00 == 2.0 and np.allclose(c, [2, 3]) and np.allclose(second, 0)
    bar = np.zeros((5, 7))
    bar[1, :] = 1.0
    c, m00, second = moments_centroid(bar)
    assert np.allclose(c, [3, 1]) and np.isclose(second[0, 0], np.var(np.arange(7)))
    assert np.isclose(second[1, 1], 0) and np.isclose(second[0, 1], 0)


def test_coverage_centroid_of_a_disc_is_exact_to_a_hundredth_of_a_pixel() -> None:
    rng = np.random.default_rng(1)
    errors = []
    for _ in range(40):
        centre = np.array([60.0, 50.0]) + rng.uniform(-1, 1, 2)
        image = ellipse_image((100, 120), centre, 9.3, 9.3)
        tracker = DotTracker(image, [centre + rng.uniform(-3, 3, 2)])
        errors.append(np.abs(tracker.centres[0] - centre).max())
    assert max(errors) < 0.01, max(errors)


def test_binary_moments_are_the_coarser_textbook_ones() -> None:
    rng = np.random.default_rng(2)
    binary, coverage = [], []
    for _ in range(20):
        centre = np.array([60.0, 50.0]) + rng.uniform(-1, 1, 2)
        image = ellipse_image((100, 120), centre, 6.2, 6.2)
        for kind, out in ((Weighting.BINARY, binary), (Weighting.COVERAGE, coverage)):
            blob = DotTracker(image, [centre], DotSettings(weighting=kind))
            out.append(np.abs(blob.centres[0] - centre).max())
    assert max(coverage) < 0.01 < max(binary) < 0.2


def test_ellipse_of_inertia_gives_axes_and_angle() -> None:
    image = ellipse_image((80, 80), (40.3, 39.6), 14.0, 6.0, angle=0.5)
    blob = find_blob(image, DotSettings(window_px=80))
    e = blob.ellipse
    assert np.allclose(blob.centre, (40.3, 39.6), atol=0.01)
    assert abs(e.a - 14.0) < 0.05 and abs(e.b - 6.0) < 0.05 and abs(e.phi - 0.5) < 2e-3
    assert ellipse_from_moments(np.zeros(2), np.full((2, 2), np.nan)) is None


@pytest.mark.parametrize("angle", [-1.4, -0.3, 0.0, 0.7, 1.5])
def test_fit_ellipse_recovers_the_ellipse_through_its_points(angle) -> None:
    truth = Ellipse(np.array([130.0, 85.0]), 40.0, 16.0, angle)
    rng = np.random.default_rng(3)
    points = truth.boundary(30) + rng.normal(0.0, 0.02, (30, 2))
    fitted = fit_ellipse(points)
    assert np.allclose(fitted.centre, truth.centre, atol=0.02)
    assert abs(fitted.a - 40.0) < 0.03 and abs(fitted.b - 16.0) < 0.03
    assert abs(np.sin(fitted.phi - angle)) < 2e-3


def test_fit_ellipse_on_an_arc_and_on_too_few_or_degenerate_points() -> None:
    truth = Ellipse(np.array([50.0, 50.0]), 30.0, 20.0, 0.2)
    arc = truth.boundary(120)[:50]  # 150 degrees of it
    fitted = fit_ellipse(arc)
    assert np.allclose(fitted.centre, truth.centre, atol=1e-6)
    assert fit_ellipse(arc[:4]) is None
    line = np.column_stack([np.arange(10.0), 2 * np.arange(10.0)])
    assert fit_ellipse(line) is None


def test_tracker_follows_a_moving_dot_and_reports_a_lost_one() -> None:
    start = np.array([40.0, 40.0])
    tracker = DotTracker(ellipse_image((90, 130), start, 8.0, 8.0), [start + (2.0, -2.0)])
    for k in range(1, 6):
        centre = start + (5.3 * k, 1.1 * k)
        result = tracker.update(ellipse_image((90, 130), centre, 8.0, 8.0))
        assert result.ok and np.abs(result.centres[0] - centre).max() < 0.01
    far = tracker.update(ellipse_image((90, 130), centre + (21.0, 0.0), 8.0, 8.0))
    assert not far.ok and far.lost == (0,) and "touches the edge" in far.reason
    assert np.isnan(far.centres[0]).all()
    blank = tracker.update(np.full((90, 130), 200.0))
    assert not blank.ok and "no contrast" in blank.reason
    predicted = tracker.update(ellipse_image((90, 130), centre + (21.0, 0.0), 8.0, 8.0),
                               predicted=[centre + (20.0, 0.5)])  # fmt: skip
    assert predicted.ok and np.abs(predicted.centres[0] - centre - (21.0, 0.0)).max() < 0.01


def test_bad_seeds_are_one_line_errors() -> None:
    image = ellipse_image((60, 60), (30, 30), 6.0, 6.0)
    with pytest.raises(ValueError, match="outside the 60x60 image"):
        DotTracker(image, [[70.0, 10.0]])
    with pytest.raises(ValueError, match="in the first image"):
        DotTracker(np.full((60, 60), 100.0), [[30.0, 30.0]], DotSettings(window_px=21))
    with pytest.raises(ValueError, match="at least one seed"):
        DotTracker(image, np.zeros((0, 2)))
    with pytest.raises(ValueError, match="window_px"):
        DotSettings(window_px=3)
