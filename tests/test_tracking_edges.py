"""The edge tracker of Section VI-A against rendered edges whose truth is exact.

Masks (zero sum, antisymmetry at every angle), the window (its fast path equals the literal
steps and window.acquire), one window's accuracy over sub-pixel offsets and angles, the
tutorial's update, distractors, the robust line fit, and the segment tracker (lock-on,
polarity, a moving edge, outlier sites, lost frames). The stated noise: sigma 2 grey levels
on a contrast of 100, quantised to 8 bits.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.imaging.edge_images import (
    Antialias,
    Distractor,
    HalfPlane,
    pixel_coverage,
    region_coverage,
    step_edge_image,
)
from app.tracking.edge_masks import (
    aggregate_curves,
    bracket_masks,
    oriented_mask,
    row_mask,
    row_response,
)
from app.tracking.edges import EdgeSegmentTracker, EdgeSettings, EdgeWindow, window_corners
from app.tracking.line_fit import (
    LineLoss,
    least_median_line,
    line_residuals,
    robust_line_fit,
    total_least_squares_line,
)
from app.tracking.window import acquire, rotation

NOISE = 2.0  # [grey levels] the stated noise, on CONTRAST
CONTRAST = 100.0
ANGLES_DEG = np.arange(0.0, 360.0, 7.2)  # oblique ones included, every quadrant
ODD_ANGLES_DEG = (1.0, 13.0, 22.5, 29.0, 37.0, 44.0, 45.0, 53.0, 67.5, 81.0, 135.0, 202.0)


def _normal(theta):
    return np.array([math.cos(theta), math.sin(theta)])


def _edge_through(centre, theta, offset_px, shape=(64, 64), **kw):
    """An edge with normal angle theta, offset_px along its normal from ``centre``; rho."""
    rho = float(_normal(theta) @ centre + offset_px)
    return step_edge_image(shape, rho, theta, contrast=CONTRAST, **kw), rho


# --- images ---------------------------------------------------------------------------------


def test_pixel_coverage_is_the_exact_area_on_the_bright_side() -> None:
    for theta in np.radians(ODD_ANGLES_DEG + (0.0, 90.0)):
        d = np.linspace(-1.2, 1.2, 49)
        f = pixel_coverage(d, theta)
        np.testing.assert_allclose(f + pixel_coverage(-d, theta), 1.0, atol=1e-15)
        assert np.all(np.diff(f) >= 0) and f[0] == 0.0 and f[-1] == 1.0
        # against a fine supersampling of the same half-plane
        exact = region_coverage((9, 9), [HalfPlane(4.0 + 0.31, theta)])
        fine = region_coverage((9, 9), [HalfPlane(4.0 + 0.31, theta)], Antialias.SUPERSAMPLE, 200)
        assert np.abs(exact - fine).max() < 6e-3  # 1/200 of a pixel's side


def test_a_step_edge_image_has_its_edge_where_it_is_said() -> None:
    """Row sums of an axis-aligned area-exact edge give its position exactly."""
    img = step_edge_image((10, 40), 17.3, 0.0, dark=80.0, contrast=100.0)
    bright = (img[0] - 80.0).sum() / 100.0  # = 40 - 1 - 17.3 + 0.5 px of bright
    assert abs(bright - (40 - 0.5 - 17.3)) < 1e-12
    q = step_edge_image((10, 40), 17.3, 0.0, noise_sigma=2.0, seed=3, quantise=True)
    assert q.dtype == np.uint8
    again = step_edge_image((10, 40), 17.3, 0.0, noise_sigma=2.0, seed=3, quantise=True)
    assert np.array_equal(q, again)  # seeded


# --- masks ----------------------------------------------------------------------------------


def test_the_row_mask_is_prewitt_like() -> None:
    assert row_mask(3).tolist() == [-1.0, 0.0, 1.0]
    e = row_mask(15)
    assert e.tolist() == [-1.0] * 7 + [0.0] + [1.0] * 7
    for bad in (1, 2, 4, 14, 3.5):
        with pytest.raises(ValueError, match="odd"):
            row_mask(bad)


@pytest.mark.parametrize("size", [3, 5, 7, 15])
def test_oriented_masks_sum_to_zero_and_are_antisymmetric_at_every_angle(size) -> None:
    """Every whole degree and a set of oblique ones: sum 0, M(-x) = -M(x) exactly."""
    rng = np.random.default_rng(size)
    angles = np.concatenate([np.arange(0.0, 360.0, 1.0), ODD_ANGLES_DEG, rng.uniform(0, 360, 50)])
    for deg in angles:
        M = oriented_mask(size, math.radians(deg))
        assert abs(M.sum()) < 1e-12, (size, deg, M.sum())
        assert np.array_equal(M, -M[::-1, ::-1]), (size, deg)
        assert np.abs(M).max() <= 1.0 and M[size // 2, size // 2] == 0.0
        positive = M[M > 0].sum()
        assert positive > size * (size // 2) * 0.5  # a real detector, not zeros
        np.testing.assert_allclose(oriented_mask(size, math.radians(deg + 180.0)), -M,
                                   atol=1e-12)  # fmt: skip


def test_oriented_masks_are_prewitt_at_0_and_90_degrees_and_detect_their_edge() -> None:
    prewitt = np.tile(np.array([-1.0, -1.0, 0.0, 1.0, 1.0]), (5, 1))
    np.testing.assert_allclose(oriented_mask(5, 0.0), prewitt, atol=1e-15)
    np.testing.assert_allclose(oriented_mask(5, math.pi / 2), prewitt.T, atol=1e-15)
    # an edge through the centre: its own angle responds most (a 5 x 5 mask resolves 15 deg,
    # a 15 x 15 one 5 deg)
    for size, turns in ((5, (-30.0, -15.0, 0.0, 15.0, 30.0)), (15, (-15.0, -5.0, 0.0, 5.0))):
        half = (size - 1) / 2
        for deg in ODD_ANGLES_DEG:
            theta = math.radians(deg)
            img = step_edge_image((size, size), _normal(theta) @ (half, half), theta)
            scores = [np.sum(oriented_mask(size, math.radians(deg + t)) * img) for t in turns]
            assert turns[int(np.argmax(scores))] == 0.0, (size, deg, scores)


@pytest.mark.parametrize("alpha_deg", [0.5, 5.0, 15.0, 22.5, 30.0, 37.0, 45.0])
def test_bracket_masks_sum_to_zero_and_are_antisymmetric(alpha_deg) -> None:
    """The 2D masks the column and diagonal sums amount to, at every bracket angle."""
    a = math.radians(alpha_deg)
    for rows in (2, 7, 20):
        masks = bracket_masks(rows, 15, (-a, 0.0, a))
        for M in masks:
            assert abs(M.sum()) < 1e-9
            np.testing.assert_allclose(M, -M[::-1, ::-1], atol=1e-12)
        # -alpha is +alpha mirrored top to bottom; the column-sum mask is e on every row
        np.testing.assert_allclose(masks[0], masks[2][::-1], atol=1e-12)
        centre = masks[1]
        pad = (centre.shape[1] - 15) // 2
        np.testing.assert_allclose(centre[:, pad:-pad], np.tile(row_mask(15), (rows, 1)))


@pytest.mark.parametrize(
    "setting", [(20, 15, 10, 15.0), (6, 3, 1, 1.0), (7, 5, 3, 45.0), (40, 31, 20, 30.0)]
)
def test_the_window_operator_is_the_literal_steps(setting) -> None:
    """The one matrix equals row correlation + column and diagonal sums, at any setting
    (tan 45 deg rounds below 1: the window is still wide enough)."""
    win = EdgeWindow(*setting)
    px = np.random.default_rng(0).uniform(0, 255, win.shape)
    literal = aggregate_curves(row_response(px, win.mask), win.offsets, win.alphas_rad)
    np.testing.assert_allclose(win.fast_curves(px), literal, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(win.curves(px), literal, rtol=0, atol=0)


def test_the_window_curves_ignore_brightness_and_ramps_along_the_edge() -> None:
    win = EdgeWindow()
    # a constant, or a ramp along the edge, gives nothing; a ramp across it a flat curve
    np.testing.assert_allclose(win.fast_curves(np.full(win.shape, 137.0)), 0.0, atol=1e-9)
    u = np.arange(win.shape[1]) - (win.shape[1] - 1) / 2
    v = np.arange(win.shape[0]) - (win.shape[0] - 1) / 2
    np.testing.assert_allclose(win.fast_curves(np.tile(v[:, None], (1, len(u)))), 0, atol=1e-9)
    flat = win.fast_curves(np.tile(u, (len(v), 1)))
    np.testing.assert_allclose(flat, win.rows * win.h * (win.h + 1), rtol=1e-12)


def test_the_window_samples_as_window_acquire_does() -> None:
    win = EdgeWindow()
    rng = np.random.default_rng(1)
    img = rng.uniform(0, 255, (90, 120))
    img8 = img.astype(np.uint8)
    for _ in range(60):
        c, theta = rng.uniform([20, 20], [100, 70]), rng.uniform(-np.pi, np.pi)
        ref = acquire(img, c, win.shape, rotation(theta))
        mine = win.acquire(img, c, theta)
        assert (mine is not None) == bool(ref.inside.all()) or mine is None
        if mine is not None:
            np.testing.assert_allclose(mine, ref.pixels, rtol=0, atol=1e-10)
            ref8 = acquire(img8, c, win.shape, rotation(theta)).pixels
            np.testing.assert_allclose(win.acquire(img8, c, theta), ref8, atol=1e-10)
    assert win.acquire(img, (5.0, 45.0), 0.0) is None  # 21 px half-width: out on the left
    assert win.locate(img, (5.0, 45.0), 0.0).reason == "the window left the image"


def test_window_corners_enclose_the_window() -> None:
    corners = window_corners((10.0, 20.0), 0.0, (20, 43))
    np.testing.assert_allclose(corners, [[-11.5, 10], [31.5, 10], [31.5, 30], [-11.5, 30]])


# --- one window against the truth -----------------------------------------------------------


def _window_errors(tilts_deg, offsets, noise, iterations=1, blur=0.0):
    """Errors (position [px] of c+ from the true line, angle [deg]) over ANGLES_DEG x
    offsets, the window's prior turned by each tilt from the truth."""
    win = EdgeWindow()
    centre = np.array([32.0, 32.0])
    pos, ang = [], []
    k = 0
    for deg in ANGLES_DEG:
        for d in offsets:
            for tilt in tilts_deg:
                k += 1
                truth = math.radians(deg + tilt)
                img, rho = _edge_through(centre, truth, d, noise_sigma=noise, seed=k,
                                         quantise=noise > 0, blur_sigma_px=blur)  # fmt: skip
                c, theta = centre, math.radians(deg)
                for _ in range(iterations):
                    fit = win.locate(img, c, theta)
                    c, theta = fit.centre, fit.theta_rad
                pos.append(float(_normal(truth) @ c - rho))
                ang.append(math.degrees(math.remainder(theta - truth, 2 * math.pi)))
    return np.abs(pos), np.abs(ang)


def test_one_window_on_its_edge_is_within_a_twentieth_of_a_pixel() -> None:
    """Prior angle right, 50 angles x 14 sub-pixel offsets in +/- 5 px, clean."""
    pos, ang = _window_errors((0.0,), np.arange(-5.0, 5.0, 0.73), noise=0.0)
    assert pos.max() < 0.05 and ang.max() < 0.15, (pos.max(), ang.max())


def test_one_window_meets_the_stated_accuracy_at_the_stated_noise() -> None:
    """sigma 2 on 100, 8 bits, 50 angles x 12 offsets: 0.1 px and 1 deg, one pass."""
    pos, ang = _window_errors((0.0,), np.arange(-4.5, 4.6, 0.83), noise=NOISE)
    assert pos.max() < 0.1 and ang.max() < 1.0, (pos.max(), ang.max())
    blurred, _ = _window_errors((0.0,), (-2.2, 0.4, 3.7), noise=NOISE, blur=1.0)
    assert blurred.max() < 0.1


def test_one_pass_recovers_part_of_a_tilt_and_passes_converge() -> None:
    """The quadratic interpolation over +/-15 deg brackets of a tent-shaped peak (the row
    responses are triangles): one pass leaves about a third of a small tilt, passes shrink it
    geometrically; the position stays within 0.1 px throughout."""
    for tilt in (2.0, 5.0, 10.0):
        pos, ang = _window_errors((tilt, -tilt), (-1.3, 2.6), noise=0.0)
        assert pos.max() < 0.1
        assert ang.max() < 0.36 * tilt + 0.15, (tilt, ang.max())
    pos, ang = _window_errors((10.0, -10.0), (-1.3, 2.6), noise=NOISE, iterations=4)
    assert pos.max() < 0.1 and ang.max() < 1.0, (pos.max(), ang.max())


def test_the_update_is_the_tutorials_with_theta_the_normal() -> None:
    """c+ = c- + do (cos theta+, sin theta+), theta+ = theta- + dtheta: c+ is the foot of the
    perpendicular from c- to the edge (it lies on it, moved along its normal only)."""
    win = EdgeWindow()
    c = np.array([32.0, 32.0])
    for deg, tilt, d in ((20.0, 4.0, 3.3), (200.0, -6.0, -2.1), (-75.0, 8.0, 7.9)):
        truth = math.radians(deg + tilt)
        img, rho = _edge_through(c, truth, d)
        fit = win.locate(img, c, math.radians(deg))
        move = fit.centre - c
        n_plus = _normal(fit.theta_rad)
        assert math.isclose(fit.theta_rad, math.radians(deg) + fit.dtheta_rad)
        np.testing.assert_allclose(move, fit.offset_px * n_plus, atol=1e-12)
        assert math.copysign(1, fit.dtheta_rad) == math.copysign(1, tilt)  # turned the right way
        assert abs(_normal(truth) @ fit.centre - rho) < 0.05  # on the edge
        assert abs(fit.contrast - CONTRAST) < 0.15 * CONTRAST


def test_brightness_and_contrast_do_not_move_the_estimate() -> None:
    """The masks sum to zero: I' = a I + b gives the same edge to rounding."""
    win = EdgeWindow()
    c = np.array([32.0, 32.0])
    img, _ = _edge_through(c, math.radians(33.0), 1.7, noise_sigma=NOISE, seed=5)
    ref = win.locate(img, c, math.radians(30.0))
    for a, b in ((0.3, 0.0), (1.0, 120.0), (2.5, -60.0)):
        fit = win.locate(a * img + b, c, math.radians(30.0))
        np.testing.assert_allclose(fit.centre, ref.centre, atol=1e-9)
        assert math.isclose(fit.theta_rad, ref.theta_rad, abs_tol=1e-12)
        assert math.isclose(fit.contrast, a * ref.contrast, rel_tol=1e-9)


def test_the_search_range_bounds_what_one_window_finds() -> None:
    win = EdgeWindow(range_px=10)
    c = np.array([60.0, 60.0])
    for d in (-9.6, 9.8):
        img, rho = _edge_through(c, 0.4, d, shape=(120, 120))
        assert abs(_normal(0.4) @ win.locate(img, c, 0.4).centre - rho) < 0.05
    img, rho = _edge_through(c, 0.4, 14.0, shape=(120, 120))  # beyond the range
    fit = win.locate(img, c, 0.4)
    assert not fit.ok and fit.reason == "the edge is beyond the +/-10 px search range"


def test_a_distracting_edge_inside_the_window_captures_it() -> None:
    """A parallel edge of the same polarity and twice the contrast, 6 px away, inside the
    +/-10 px range: one window jumps to it (about 6 px off). Beyond the range (14 px) it is
    not seen. A weaker one, or one of the opposite polarity, does not capture the window (the
    peak of the signed response stays on the edge) but, closer than the mask's half-width
    (7 px), the two triangular responses overlap and the peak is pulled."""
    win = EdgeWindow()
    c = np.array([32.0, 32.0])
    theta = math.radians(30.0)

    def error(offset, contrast):
        img, rho = _edge_through(c, theta, 0.4, distractor=Distractor(offset, contrast),
                                 noise_sigma=NOISE, seed=2)  # fmt: skip
        return float(_normal(theta) @ win.locate(img, c, theta).centre - rho)

    img, rho = _edge_through(c, theta, 0.4, noise_sigma=NOISE, seed=2)
    assert abs(_normal(theta) @ win.locate(img, c, theta).centre - rho) < 0.1
    assert 5.0 < error(6.0, 2 * CONTRAST) < 6.2  # mistracked
    assert -6.2 < error(-6.0, 2 * CONTRAST) < -5.0
    assert abs(error(14.0, 2 * CONTRAST)) < 0.1  # beyond the search range
    assert 0.1 < error(6.0, 0.5 * CONTRAST) < 1.0  # weaker: kept, but pulled toward it
    assert -2.0 < error(6.0, -2 * CONTRAST) < -0.1  # other polarity: kept, pushed away
    for offset in (9.0, -9.0):  # beyond the mask's reach, neither matters
        assert abs(error(offset, 0.5 * CONTRAST)) < 0.1
        assert abs(error(offset, -2 * CONTRAST)) < 0.1


# --- the robust line fit --------------------------------------------------------------------


def _line_points(n, rho, theta, noise, rng, span=100.0):
    t = np.linspace(-span / 2, span / 2, n)
    foot = rho * _normal(theta)
    along = np.array([-math.sin(theta), math.cos(theta)])
    return foot + t[:, None] * along + rng.normal(0, noise, n)[:, None] * _normal(theta)


def test_total_least_squares_and_the_normal_sign() -> None:
    rng = np.random.default_rng(0)
    for theta in np.radians([-170.0, -45.0, 0.0, 10.0, 89.9, 135.0]):
        p = _line_points(9, 40.0, theta, 0.0, rng)
        rho, th = total_least_squares_line(p, theta_hint=theta)
        assert abs(rho - 40.0) < 1e-9 and abs(math.remainder(th - theta, 2 * math.pi)) < 1e-12
        rho2, th2 = total_least_squares_line(p)  # no hint: theta in [0, pi)
        assert 0 <= th2 < math.pi and np.allclose(line_residuals(p, rho2, th2), 0, atol=1e-9)
    with pytest.raises(ValueError):
        total_least_squares_line(np.array([[1.0, 2.0], [1.0, 2.0]]))


def test_the_robust_fit_rejects_outlier_sites_and_least_squares_does_not() -> None:
    rng = np.random.default_rng(4)
    theta = math.radians(25.0)
    p = _line_points(12, 60.0, theta, 0.03, rng)
    bad = [2, 3, 9]
    p[bad] += 6.0 * _normal(theta)  # three sites on a distractor 6 px away
    tukey = robust_line_fit(p, LineLoss.TUKEY, theta_hint=theta)
    assert set(np.flatnonzero(~tukey.inliers)) == set(bad) and tukey.used == 9
    assert abs(tukey.rho - 60.0) < 0.03 and abs(math.degrees(tukey.theta - theta)) < 0.05
    huber = robust_line_fit(p, LineLoss.HUBER, theta_hint=theta)
    ls = robust_line_fit(p, LineLoss.LEAST_SQUARES, theta_hint=theta)
    assert abs(ls.rho - 60.0) > 1.0  # pulled about 3 * 6 / 12 px
    assert abs(tukey.rho - 60.0) < abs(huber.rho - 60.0) < abs(ls.rho - 60.0)
    assert ls.used == 12 and np.all(huber.weights[bad] < 0.1)
    # LMedS alone survives 5 of 12 outliers
    p = _line_points(12, 60.0, theta, 0.03, rng)
    p[[0, 5, 6, 7, 11]] -= rng.uniform(4.0, 12.0, (5, 1)) * _normal(theta)
    rho, th = least_median_line(p, theta)
    assert abs(rho - 60.0) < 0.2


# --- the segment tracker --------------------------------------------------------------------


def _segment_image(rho, theta, shape=(160, 200), **kw):
    return step_edge_image(shape, rho, theta, contrast=CONTRAST, noise_sigma=NOISE, seed=kw.pop(
        "seed", 0), quantise=True, **kw)  # fmt: skip


def _segment_on(rho, theta, centre, length, shift=0.0, turn=0.0):
    """Ends of a segment of ``length`` on the line (centred at the foot nearest ``centre``),
    moved ``shift`` px along the normal and turned by ``turn`` [rad]."""
    n = _normal(theta)
    foot = centre - (n @ centre - rho) * n + shift * n
    t = np.array([-math.sin(theta + turn), math.cos(theta + turn)])
    return (foot - t * length / 2, foot + t * length / 2)


def _line_error(result, rho, theta):
    """(max distance of the ends from the true line [px], angle error [deg])."""
    d = np.abs(result.ends @ _normal(theta) - rho).max()
    dth = math.degrees(math.remainder(result.theta_rad - theta, math.pi))
    return float(d), abs(dth)


def test_settings_and_arguments_are_checked() -> None:
    img = _segment_image(100.0, 0.2)
    with pytest.raises(ValueError, match="mask_size_px"):
        EdgeSettings(mask_size_px=14)
    with pytest.raises(ValueError, match="alpha_deg"):
        EdgeSettings(alpha_deg=60.0)
    with pytest.raises(ValueError, match="apart"):
        EdgeSegmentTracker(img, ((50, 50), (50.5, 50)))
    with pytest.raises(ValueError, match="does not fit inside"):
        EdgeSegmentTracker(img, ((5, 20), (5, 120)))
    with pytest.raises(ValueError, match="grey image"):
        EdgeSegmentTracker(np.zeros((50, 50, 3)), ((20, 20), (20, 30)))
    assert EdgeSettings(fit="huber").fit == LineLoss.HUBER


def test_the_tracker_locks_on_from_a_rough_segment() -> None:
    """A segment 4 px off and 3 deg askew: after the first update, within 0.1 px, 0.1 deg."""
    rho, theta = 100.0, math.radians(20.0)
    img = _segment_image(rho, theta)
    ends = _segment_on(rho, theta, np.array([100.0, 80.0]), 100.0, shift=4.0,
                       turn=math.radians(3.0))  # fmt: skip
    tracker = EdgeSegmentTracker(img, ends)
    assert tracker.n_sites == 5  # 100 px / 20 px windows
    tracker.update(img)
    result = tracker.update(img)
    assert result.ok and result.sites == 5, result.reason
    d, dth = _line_error(result, rho, theta)
    assert d < 0.1 and dth < 0.1, (d, dth)
    on_line = result.ends @ _normal(result.theta_rad) - result.rho
    np.testing.assert_allclose(on_line, 0.0, atol=1e-9)
    assert np.linalg.norm(result.ends[1] - result.ends[0]) == pytest.approx(100.0)


def test_the_polarity_is_taken_from_the_first_image_and_the_ends_keep_their_order() -> None:
    rho, theta = 100.0, math.radians(20.0)
    img = _segment_image(rho, theta)
    ends = _segment_on(rho, theta, np.array([100.0, 80.0]), 80.0)
    for given in (ends, ends[::-1]):
        result = EdgeSegmentTracker(img, given).update(img)
        assert result.ok
        assert math.cos(result.theta_rad - theta) > 0.99  # the normal points to the bright side
        assert np.linalg.norm(result.ends[0] - given[0]) < 0.5


def test_a_moving_edge_is_tracked_within_the_stated_accuracy() -> None:
    """60 frames: 0.6 px/frame along the normal, 0.25 deg/frame of turn, sigma 2 on 100."""
    theta0, rho0 = math.radians(-30.0), 60.0
    centre = np.array([100.0, 80.0])
    start = _segment_on(rho0, theta0, centre, 100.0, shift=1.5)
    tracker = None
    worst = (0.0, 0.0)
    for k in range(60):
        theta = theta0 + math.radians(0.25 * k)
        rho = float(_normal(theta) @ centre) - 20.0 + 0.6 * k  # the line sweeps past centre
        img = _segment_image(rho, theta, seed=k)
        tracker = tracker or EdgeSegmentTracker(img, _segment_on(
            rho, theta, centre, 100.0, shift=1.5))  # fmt: skip
        result = tracker.update(img)
        assert result.ok, (k, result.reason)
        d, dth = _line_error(result, rho, theta)
        worst = (max(worst[0], d), max(worst[1], dth))
    assert start is not None and worst[0] < 0.1 and worst[1] < 0.2, worst


def test_one_site_is_the_tutorials_window() -> None:
    """sites = 1: the segment's centre and angle are the window's c+ and theta+."""
    rho, theta = 90.0, math.radians(60.0)
    img = _segment_image(rho, theta)
    ends = _segment_on(rho, theta, np.array([100.0, 80.0]), 20.0, shift=2.0,
                       turn=math.radians(4.0))  # fmt: skip
    tracker = EdgeSegmentTracker(img, ends, EdgeSettings(sites=1, min_sites=1))
    c0, th0 = tracker.centre.copy(), tracker.theta_rad
    result = tracker.update(img)
    fit = EdgeWindow().locate(img, c0, th0)
    np.testing.assert_allclose(result.centre, fit.centre, atol=1e-9)
    assert math.isclose(result.theta_rad, math.remainder(fit.theta_rad, 2 * math.pi))
    assert result.sites == 1


def test_the_robust_fit_over_sites_rejects_a_short_distractor() -> None:
    """A stronger parallel edge 6 px away beside 2 of the 8 sites: those windows jump to it;
    Tukey rejects them and the line stays within 0.1 px; least squares is pulled by about
    2 * 6 / 8 px and turns."""
    rho, theta = 100.0, math.radians(10.0)
    centre = np.array([110.0, 100.0])
    ends = _segment_on(rho, theta, centre, 160.0)
    foot = np.mean(ends, axis=0)
    t = -foot[0] * math.sin(theta) + foot[1] * math.cos(theta)  # along-edge coordinate
    distractor = Distractor(6.0, 1.3 * CONTRAST, span_px=(t + 40.0, t + 80.0))
    img = _segment_image(rho, theta, shape=(200, 220), distractor=distractor, dark=15.0)
    assert img.max() < 255  # not clipped: the distractor is 30 % stronger than the edge
    out = {}
    for loss in LineLoss:
        tracker = EdgeSegmentTracker(img, ends, EdgeSettings(fit=loss))
        out[loss] = tracker.update(img)
    tukey, ls = out[LineLoss.TUKEY], out[LineLoss.LEAST_SQUARES]
    assert tukey.ok and tukey.sites == 6, tukey.reason
    assert np.flatnonzero(~tukey.inliers).tolist() == [6, 7]
    caught = np.abs(tukey.site_points[[6, 7]] @ _normal(theta) - rho)
    assert np.all((caught > 4.0) & (caught < 6.2))  # those windows mistracked to it
    assert _line_error(tukey, rho, theta)[0] < 0.1
    assert _line_error(ls, rho, theta)[0] > 1.0 and _line_error(ls, rho, theta)[1] > 0.5


def test_lost_frames_say_why_and_keep_the_state() -> None:
    rho, theta = 100.0, math.radians(20.0)
    img = _segment_image(rho, theta)
    tracker = EdgeSegmentTracker(img, _segment_on(rho, theta, np.array([100.0, 80.0]), 100.0))
    assert tracker.update(img).ok
    before = tracker.ends.copy()
    flat = np.full(img.shape, 120.0)
    lost = tracker.update(flat)
    assert not lost.ok and "below 10 grey levels" in lost.reason and lost.sites == 0
    assert np.isnan(lost.rho) and np.all(np.isnan(lost.ends))
    np.testing.assert_allclose(tracker.ends, before)
    assert tracker.update(img).ok  # back on the edge
    small = img[:, :100]  # the image shrinks under the windows at its right end
    cut = tracker.update(small)
    assert not cut.ok and "left the image" in cut.reason
