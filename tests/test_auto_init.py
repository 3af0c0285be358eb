"""Where a tracker starts on a frame with no truth and no click (app/tracking/auto_init.py):
each finder on synthetic images with a known answer, on a photograph (viser's warehouse
HDRI: the start tracked through a known sub-pixel shift, and known marks pasted on its floor),
and on a frame with nothing in it (one line of ValueError)."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from app.core.feature_params import angle_difference
from app.tracking import auto_init as ai
from app.tracking.edges import EdgeSegmentTracker
from app.tracking.ssd import SsdTracker

H, W = 240, 320
RNG_SEED = 3


def coverage(f, shape=(H, W), k: int = 4) -> np.ndarray:
    """The fraction of each pixel where ``f(x, y)`` holds (k x k samples per pixel)."""
    h, w = shape
    ys, xs = np.mgrid[0:h, 0:w].astype(float)
    acc = np.zeros((h, w))
    for i in range(k):
        for j in range(k):
            acc += f(xs + (i + 0.5) / k - 0.5, ys + (j + 0.5) / k - 0.5)
    return acc / (k * k)


def camera(image: np.ndarray, blur_px: float = 1.0, noise: float = 2.0) -> np.ndarray:
    rng = np.random.default_rng(RNG_SEED)
    return cv2.GaussianBlur(image, (0, 0), blur_px) + rng.normal(0.0, noise, image.shape)


def half_plane(centre, theta_deg: float):
    """``x cos(theta) + y sin(theta) > rho`` through ``centre``; (f, normal, rho)."""
    n = np.array([math.cos(math.radians(theta_deg)), math.sin(math.radians(theta_deg))])
    rho = float(np.asarray(centre) @ n)
    return (lambda x, y: x * n[0] + y * n[1] > rho), n, rho


def ellipse_f(centre, a: float, b: float, angle_rad: float):
    c, s = math.cos(angle_rad), math.sin(angle_rad)

    def inside(x, y):
        dx, dy = x - centre[0], y - centre[1]
        u, v = dx * c + dy * s, -dx * s + dy * c
        return (u / a) ** 2 + (v / b) ** 2 <= 1.0

    return inside


def disc_f(centre, r: float):
    return lambda x, y: (x - centre[0]) ** 2 + (y - centre[1]) ** 2 <= r * r


def uniform() -> np.ndarray:
    return camera(np.full((H, W), 128.0), blur_px=0.5)


def one_line(err) -> str:
    message = str(err.value)
    assert message and "\n" not in message
    return message


@pytest.fixture(scope="module")
def photo() -> np.ndarray:
    """A photograph installed on this machine (viser's HDRI of a warehouse, 1024x512), grey."""
    viser = pytest.importorskip("viser")
    path = Path(viser.__file__).parent / "_assets" / "hdri" / "empty_warehouse_01_1k.jpg"
    image = cv2.imread(str(path))
    if image is None:
        pytest.skip(f"no photograph at {path}")
    return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY).astype(np.float64)


def fourier_shift(image: np.ndarray, dx: float, dy: float) -> np.ndarray:
    """``image`` moved by (dx, dy) [px] by the Fourier shift theorem (the truth of the motion)."""
    h, w = image.shape
    phase = np.exp(
        -2j * np.pi * (np.fft.fftfreq(w)[None, :] * dx + np.fft.fftfreq(h)[:, None] * dy)
    )
    return np.real(np.fft.ifft2(np.fft.fft2(image) * phase))


SHIFT = (1.3, -0.7)  # [px] the photograph's known motion


# --- edges ---------------------------------------------------------------------------------
def test_an_edge_segment_lies_on_the_known_edge_and_is_as_long_as_asked() -> None:
    inside, n, rho = half_plane((170.4, 118.2), 110.0)
    image = camera(60.0 + 80.0 * coverage(inside))
    ends = np.array(ai.edge_segment(image))
    assert np.abs(ends @ n - rho).max() < 0.05  # on the line [px]
    assert np.hypot(*(ends[1] - ends[0])) == pytest.approx(80.0, abs=0.5)
    assert ends.min() >= 29.0 and ends[:, 0].max() <= W - 30 and ends[:, 1].max() <= H - 30
    contrast, agree = ai.edge_contrast(image, ends)
    assert abs(contrast) == pytest.approx(80.0, abs=3.0) and agree == 1.0


def test_of_two_equal_edges_the_one_near_the_centre_wins() -> None:
    near = coverage(lambda x, y: x > 170.0)  # 10 px right of the centre, vertical
    far = coverage(lambda x, y: (x < 130.0) & (y > 20.0) & (y < 40.0))  # a band near the top
    ends = np.array(ai.edge_segment(camera(100.0 + 60.0 * np.maximum(near, far))))
    assert np.abs(ends[:, 0] - 170.0).max() < 0.1


def test_the_edge_found_in_a_photograph_is_tracked_through_a_known_shift(photo) -> None:
    ends = ai.edge_segment(photo)
    contrast, _ = ai.edge_contrast(photo, ends)
    assert abs(contrast) >= 20.0 and np.hypot(*np.subtract(ends[1], ends[0])) >= 40.0
    tracker = EdgeSegmentTracker(photo, ends)
    first = tracker.update(photo)
    moved = tracker.update(fourier_shift(photo, *SHIFT))
    assert first.ok and moved.ok, (first.reason, moved.reason)
    normal = np.array([math.cos(first.theta_rad), math.sin(first.theta_rad)])
    assert moved.rho - first.rho == pytest.approx(normal @ SHIFT, abs=0.1)  # [px]
    assert abs(math.degrees(moved.theta_rad - first.theta_rad)) < 0.5


def test_no_edge_in_a_uniform_frame_is_one_line() -> None:
    with pytest.raises(ValueError) as err:
        ai.edge_segment(uniform())
    assert one_line(err) == (
        "no straight edge of at least 40 px with contrast above 20 grey levels in this frame"
    )


def test_an_edge_too_faint_is_refused() -> None:
    inside, _, _ = half_plane((160.0, 120.0), 30.0)
    with pytest.raises(ValueError, match="no straight edge"):
        ai.edge_segment(camera(100.0 + 12.0 * coverage(inside)))


# --- SSD windows ---------------------------------------------------------------------------
def textured_patch(image: np.ndarray, x: int, y: int, side: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    image[y : y + side, x : x + side] = cv2.GaussianBlur(
        rng.uniform(0, 255, (side, side)), (0, 0), 1.5
    )


def overlap(rect, patch) -> float:
    """The fraction of window ``rect`` inside ``patch`` (both x, y, w, h)."""
    (x, y, w, h), (px, py, pw, ph) = rect, patch
    dx = max(0, min(x + w, px + pw) - max(x, px))
    dy = max(0, min(y + h, py + ph) - max(y, py))
    return dx * dy / (w * h)


def test_the_ssd_window_is_on_texture_not_on_a_straight_edge() -> None:
    image = np.full((H, W), 120.0)
    image[:, :150] = 40.0  # a long straight edge through the centre: the aperture problem
    textured_patch(image, 190, 150, 40, seed=1)
    x, y, w, h = ai.ssd_window(camera(image, blur_px=0.5), 32)
    assert (w, h) == (32, 32)
    assert overlap((x, y, w, h), (190, 150, 40, 40)) > 0.9  # on the patch (its rim is texture)


def test_of_two_equal_textures_the_one_near_the_centre_wins() -> None:
    image = np.full((H, W), 120.0)
    textured_patch(image, 150, 110, 40, seed=2)  # at the centre
    textured_patch(image, 20, 20, 40, seed=2)  # the same, in a corner
    x, y, _, _ = ai.ssd_window(camera(image, blur_px=0.5), 32, margin_px=8)
    assert overlap((x, y, 32, 32), (150, 110, 40, 40)) > 0.9


def test_the_ssd_window_found_in_a_photograph_is_tracked_through_a_known_shift(photo) -> None:
    rect = ai.ssd_window(photo, 32)
    x, y, w, h = rect
    assert min(x, y) >= 16 and x + w <= photo.shape[1] - 16 and y + h <= photo.shape[0] - 16
    assert ai.min_eigenvalue_map(photo, 32)[y, x] >= 10.0
    tracker = SsdTracker(photo, rect)
    first = tracker.update(photo)
    moved = tracker.update(fourier_shift(photo, *SHIFT))
    assert first.ok and moved.ok, (first.reason, moved.reason)
    assert np.abs(moved.centre - first.centre - SHIFT).max() < 0.05  # [px]


def test_no_ssd_window_in_a_uniform_frame_is_one_line() -> None:
    with pytest.raises(ValueError) as err:
        ai.ssd_window(uniform(), 32)
    message = one_line(err)
    assert message.startswith("no 32x32 px window with texture in both directions in this frame")
    assert "below 10 (grey levels/px)^2" in message


# --- dark blobs ----------------------------------------------------------------------------
DOTS = np.array([[100.3, 80.6], [210.7, 70.2], [90.1, 170.9], [230.4, 160.5]])  # largest first
RADII = (9.0, 8.0, 7.0, 6.0)


def dots_image() -> np.ndarray:
    dark = np.zeros((H, W))
    for centre, r in zip(DOTS, RADII, strict=True):
        dark = np.maximum(dark, coverage(disc_f(centre, r), k=8))
    dark = np.maximum(
        dark, coverage(lambda x, y: (abs(x - 160) < 40) & (abs(y - 205) < 3))
    )  # a bar
    dark = np.maximum(dark, coverage(disc_f((160.0, 120.0), 1.2)))  # a speck
    dark = np.maximum(dark, coverage(disc_f((5.0, 120.0), 10.0)))  # cut by the border
    return camera(200.0 - 150.0 * dark)


def test_dark_blobs_are_the_largest_compact_dark_regions_largest_first() -> None:
    seeds = ai.dark_blobs(dots_image(), 4)
    assert seeds.shape == (4, 2)
    assert np.abs(seeds - DOTS).max() < 0.2  # [px] in that order: the bar, speck, cut one left out
    assert np.abs(ai.dark_blobs(dots_image(), 2) - DOTS[:2]).max() < 0.2


def test_fewer_blobs_than_asked_is_one_line() -> None:
    with pytest.raises(ValueError) as err:
        ai.dark_blobs(dots_image(), 5)
    assert one_line(err).startswith("found 4 of 5 compact dark regions")


def test_dark_marks_on_a_photograph_are_found(photo) -> None:
    truth = np.array([[300.4, 400.3], [450.6, 420.8], [600.2, 390.5], [750.7, 430.1]])
    dark = np.zeros(photo.shape)
    for centre, r in zip(truth, (16.0, 15.0, 14.0, 13.0), strict=True):
        dark = np.maximum(dark, coverage(disc_f(centre, r), photo.shape))
    seeds = ai.dark_blobs(photo * (1.0 - 0.75 * dark), 4)  # marks on the concrete floor
    assert np.abs(seeds - truth).max() < 0.3


def test_no_blobs_in_a_uniform_frame_is_one_line() -> None:
    with pytest.raises(ValueError) as err:
        ai.dark_blobs(uniform(), 4)
    assert one_line(err).startswith("found 0 of 4 compact dark regions (area >= 12 px")


# --- dark ellipse --------------------------------------------------------------------------
def test_the_dark_ellipse_is_the_opening_with_its_moments() -> None:
    centre, a, b, angle = (170.3, 120.7), 40.0, 25.0, math.radians(30.0)
    xs = np.arange(W)[None, :] * np.ones((H, 1))
    image = camera(150.0 + 0.2 * xs - 100.0 * coverage(ellipse_f(centre, a, b, angle)), 1.2)
    el = ai.dark_ellipse(image)
    assert np.abs(el.centre - centre).max() < 0.4  # [px] (the lit gradient shifts it a little)
    assert el.a == pytest.approx(a, abs=0.4) and el.b == pytest.approx(b, abs=0.4)
    assert math.degrees(angle_difference(el.phi, angle, math.pi)) == pytest.approx(0.0, abs=1.0)


def test_a_larger_dark_square_is_not_an_ellipse() -> None:
    square = coverage(lambda x, y: (abs(x - 80) <= 30) & (abs(y - 120) <= 30))  # 61x61 px
    opening = coverage(ellipse_f((230.0, 120.0), 30.0, 20.0, 0.3))
    el = ai.dark_ellipse(camera(200.0 - 150.0 * np.maximum(square, opening)))
    assert np.hypot(*(el.centre - (230.0, 120.0))) < 0.3 and el.a == pytest.approx(30.0, abs=0.5)


def test_a_dark_ellipse_on_a_photograph_is_found(photo) -> None:
    centre, a, b, angle = (520.3, 410.6), 45.0, 28.0, math.radians(-20.0)
    image = photo * (1.0 - 0.75 * coverage(ellipse_f(centre, a, b, angle), photo.shape))
    el = ai.dark_ellipse(image)
    assert np.abs(el.centre - centre).max() < 0.3
    assert el.a == pytest.approx(a, abs=0.5) and el.b == pytest.approx(b, abs=0.5)
    assert math.degrees(angle_difference(el.phi, angle, math.pi)) == pytest.approx(0.0, abs=1.0)


def test_no_ellipse_in_a_uniform_frame_or_the_bare_photograph_is_one_line(photo) -> None:
    for image in (uniform(), photo):
        with pytest.raises(ValueError) as err:
            ai.dark_ellipse(image)
        assert one_line(err).startswith("no dark elliptical region (area >= 50 px")


def test_a_colour_image_is_refused_in_one_line() -> None:
    for find in (ai.edge_segment, ai.ssd_window, ai.dark_ellipse, lambda i: ai.dark_blobs(i, 1)):
        with pytest.raises(ValueError, match=r"grey image \(2D\)"):
            find(np.zeros((H, W, 3)))
