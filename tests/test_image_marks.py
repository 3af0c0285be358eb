"""Marks on synthetic images: a whole image line lands on its pixels, or is refused."""

from __future__ import annotations

import numpy as np

from app.imaging.marks import draw_image_line


def test_a_line_is_drawn_across_the_whole_image_through_its_pixels() -> None:
    img = np.zeros((48, 64, 3), np.uint8)
    a, b = np.array([5.0, 40.0, 1.0]), np.array([60.0, 2.0, 1.0])
    assert draw_image_line(img, np.cross(a, b), (255, 255, 255))
    ys, xs = np.nonzero(img[:, :, 0] > 128)
    line = np.cross(a, b) / np.hypot(*np.cross(a, b)[:2])
    assert np.abs(line @ np.stack([xs, ys, np.ones_like(xs)])).max() < 1.0  # within a pixel
    assert xs.min() <= 1 and ys.min() <= 1  # it runs to the image's edges, not between a, b


def test_a_line_that_misses_the_image_or_is_undefined_draws_nothing() -> None:
    img = np.zeros((48, 64, 3), np.uint8)
    assert not draw_image_line(img, (0.0, 1.0, 100.0), (255, 255, 255))  # y = -100
    assert not draw_image_line(img, (0.0, 0.0, 1.0), (255, 255, 255))  # the line at infinity
    assert not draw_image_line(img, (np.nan, 1.0, 0.0), (255, 255, 255))
    assert not img.any()


def test_a_message_is_boxed_wrapped_and_cut_to_its_lines() -> None:
    from app.imaging.marks import draw_message

    img = np.full((480, 640, 3), 200, np.uint8)
    draw_message(img, "short", color=(255, 80, 80))  # RGB
    red = np.all(img == (255, 80, 80), axis=2)
    assert red.any() and not red[120:].any()
    assert img[5, 600].mean() < 100  # the dark box spans the width
    img = np.full((480, 640, 3), 200, np.uint8)
    draw_message(img, "word " * 200, color=(255, 80, 80), max_lines=6)
    rows = np.all(img == (255, 80, 80), axis=2).any(axis=1)
    assert np.count_nonzero(rows[1:] & ~rows[:-1]) == 6
