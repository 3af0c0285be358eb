"""The synthetic image shows the target where the camera model projects it."""

from __future__ import annotations

import cv2
import numpy as np

from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.imaging.render import WARNING, Overlay, TargetRenderer
from app.world.scene import square_target


def _dark_blob_centroids(image: np.ndarray) -> np.ndarray:
    grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    _, mask = cv2.threshold(grey, 60, 255, cv2.THRESH_BINARY_INV)
    n, _, stats, centroids = cv2.connectedComponentsWithStats(mask)
    keep = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] > 20]
    return centroids[keep]


def test_dots_are_rendered_at_their_projections() -> None:
    points = square_target(0.2)
    camera = Camera(Intrinsics())
    renderer = TargetRenderer(camera.intrinsics, points)
    T = geo.pose_from_xyz_deg([0.05, -0.03, 0.9, 15, -10, 30])
    image = renderer.render(T)
    assert image.shape == (480, 640, 3) and image.dtype == np.uint8
    expected = camera.project(geo.transform_points(T, points)).px
    found = _dark_blob_centroids(image)
    assert len(found) == 4
    for p in expected:
        # A projected circle's centroid is not the projected centre (< 0.1 px at this range),
        # plus the texture's bilinear sampling; dots placed to the texel were 0.54 px off.
        assert np.min(np.linalg.norm(found - p, axis=1)) < 0.25


def test_overlays_and_bad_states_do_not_crash() -> None:
    points = square_target(0.2)
    renderer = TargetRenderer(Intrinsics(), points)
    behind = geo.pose_from_xyz_deg([0, 0, -1, 0, 0, 0])
    overlay = Overlay(
        features_px=np.array([[100.0, 100.0], [np.nan, 5.0], [1e9, 0.0], [320.0, 240.0]]),
        desired_px=np.array([[110.0, 90.0], [200.0, 200.0], [300.0, 300.0], [330.0, 250.0]]),
        trails_px=np.random.default_rng(0).uniform(0, 640, (10, 4, 2)),
    )
    image = renderer.render(behind, overlay)
    assert image.shape == (480, 640, 3)
    plain = renderer.render(behind)
    assert np.any(image != plain), "the overlays must be drawn"


def test_sensor_noise_is_seeded() -> None:
    renderer = TargetRenderer(Intrinsics(), square_target(0.2))
    T = geo.pose_from_xyz_deg([0, 0, 1, 0, 0, 0])
    a = renderer.render(T, sensor_noise=5, rng=np.random.default_rng(1))
    b = renderer.render(T, sensor_noise=5, rng=np.random.default_rng(1))
    c = renderer.render(T)
    np.testing.assert_array_equal(a, b)
    assert 2 < np.std(a.astype(float) - c) < 8


def test_a_feature_outside_the_image_gets_an_arrow_at_the_border_toward_it() -> None:
    renderer = TargetRenderer(Intrinsics(), square_target(0.2))
    T = geo.pose_from_xyz_deg([0.0, 0.0, 0.75, 0, 0, 0])
    inside = np.array([[320.0, 240.0]])
    outside = np.array([[900.0, 240.0]])  # right of the image, at mid height
    red = np.array(WARNING)

    def red_mask(features):
        image = renderer.render(T, Overlay(features_px=features))
        return np.all(image == red, axis=2)

    assert not red_mask(inside).any()
    ys, xs = np.nonzero(red_mask(outside))
    assert len(xs) > 30, "no arrow drawn"
    assert xs.min() > 640 - 40 and abs(np.median(ys) - 240) < 5, "arrow not at the right border"


def test_the_stop_message_sits_on_a_dark_box_and_is_legible_at_the_panel_size() -> None:
    from app.imaging.marks import MESSAGE_LINES, WARNING_ON_BOX

    renderer = TargetRenderer(Intrinsics(), square_target(0.2))
    T = geo.pose_from_xyz_deg([0.0, 0.0, 0.75, 0, 0, 0])
    plain = renderer.render(T)
    short = renderer.render(T, Overlay(message="feature 3 left the image"))
    text = np.all(short == np.array(WARNING_ON_BOX), axis=2)
    rows = np.nonzero(text.any(axis=1))[0]
    assert rows.size, "the message is drawn"
    # Shown 330 px wide (x0.52), letters at least 10 px tall on screen: >= 19 px here.
    assert rows.max() - rows.min() >= 19 and rows.max() < 60, "one line of large text"
    box = short[rows.max() + 4, 5:-5].astype(float)  # under the text, inside the box
    assert box.mean() < plain[rows.max() + 4, 5:-5].astype(float).mean() - 30, "a dark box"
    np.testing.assert_array_equal(short[120:], plain[120:])  # the rest of the image is untouched
    long_reason = "the lesson failed: ValueError: " + "a long reason " * 30
    long = renderer.render(T, Overlay(message=long_reason))
    lines = np.all(long == np.array(WARNING_ON_BOX), axis=2).any(axis=1)
    starts = np.count_nonzero(lines[1:] & ~lines[:-1])
    assert starts == MESSAGE_LINES, "a long reason is cut to a few lines"
