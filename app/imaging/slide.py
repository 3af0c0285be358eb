"""One frame of a slide video: a title and status line, the lesson's images with their
captions, and its plots beside them (OpenCV, RGB).

:func:`slide_layout` places the parts once for a video (every frame of a video has one size,
a multiple of 16 pixels for the codecs); :func:`draw_slide` fills one frame. Images keep their
aspect inside cells of 640x480 px, two to a row; plots are drawn by
:func:`app.imaging.plot_image.draw_plot` in a column to the right (or, with no image, in a
grid of their own: :func:`plots_layout`, the "plots as PNG").
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from app.imaging import palette
from app.imaging.plot_image import draw_plot
from app.imaging.unicode_text import draw_text, ellipsize, wrap

__all__ = ["SlideLayout", "draw_slide", "plots_layout", "png_bytes", "save_png", "slide_layout"]

MARGIN = 8  # [px] around and between the parts
HEADER_H = 62  # [px] the title and status lines
TITLE_PX, STATUS_PX, CAPTION_PX = 22, 16, 15  # [px] font sizes
IMAGE_BOX = (640, 480)  # [px] (w, h) an image is fitted into
CAPTION_H = 2 * (CAPTION_PX + 5) + 6  # [px] two caption lines
PLOT_W = 640  # [px] the plot column beside the images
MIN_PLOT_H = 250  # [px]
GRID_PLOT = (800, 400)  # [px] (w, h) of a plot when there is no image
BACKGROUND = (243, 243, 240)
Box = tuple[int, int, int, int]  # x, y, w, h [px]


@dataclass(frozen=True)
class SlideLayout:
    """Where each part of a frame goes: ``size_px`` (w, h) and (x, y, w, h) boxes."""

    size_px: tuple[int, int]
    image_boxes: tuple[Box, ...]  # each: the image, its caption under it
    plot_boxes: tuple[Box, ...]


def _round16(n: int) -> int:
    return 16 * math.ceil(n / 16)


def slide_layout(image_count: int, plot_count: int) -> SlideLayout:
    """The frame for ``image_count`` images (two to a row) and ``plot_count`` plots (a column
    beside them, each at least :data:`MIN_PLOT_H` high)."""
    if image_count == 0:
        return plots_layout(plot_count)
    columns = 1 if image_count == 1 else 2
    rows = math.ceil(image_count / columns)
    cell_w, cell_h = IMAGE_BOX[0], IMAGE_BOX[1] + CAPTION_H
    images = tuple(
        (MARGIN + col * (cell_w + MARGIN), HEADER_H + row * (cell_h + MARGIN), cell_w, cell_h)
        for row, col in (divmod(i, columns) for i in range(image_count))
    )
    images_h = rows * (cell_h + MARGIN) - MARGIN
    plots_x = MARGIN + columns * (cell_w + MARGIN)
    plot_h = max(MIN_PLOT_H, (images_h + MARGIN) // plot_count - MARGIN) if plot_count else 0
    plots = tuple(
        (plots_x, HEADER_H + i * (plot_h + MARGIN), PLOT_W, plot_h) for i in range(plot_count)
    )
    width = plots_x + (PLOT_W + MARGIN if plot_count else 0)
    height = HEADER_H + max(images_h, plot_count * (plot_h + MARGIN) - MARGIN) + MARGIN
    return SlideLayout((_round16(width), _round16(height)), images, plots)


def plots_layout(plot_count: int) -> SlideLayout:
    """The frame of plots alone: one column of up to two, else two columns."""
    columns = 1 if plot_count <= 2 else 2
    rows = max(1, math.ceil(plot_count / columns))
    w, h = GRID_PLOT
    plots = tuple(
        (MARGIN + (i % columns) * (w + MARGIN), HEADER_H + (i // columns) * (h + MARGIN), w, h)
        for i in range(plot_count)
    )
    width = MARGIN + columns * (w + MARGIN)
    height = HEADER_H + rows * (h + MARGIN)
    return SlideLayout((_round16(width), _round16(height)), (), plots)


def draw_slide(
    layout: SlideLayout,
    title: str,
    status: str,
    images: Sequence[tuple[np.ndarray, str]] = (),
    plots: Sequence = (),
) -> np.ndarray:
    """One (h, w, 3) RGB frame: ``title`` and ``status`` on top, ``images`` as (RGB image,
    caption) in the layout's image boxes, ``plots`` (see :mod:`app.imaging.plot_image`) in
    its plot boxes; parts beyond the layout's boxes are left out."""
    w, h = layout.size_px
    frame = _background(layout).copy()
    title = ellipsize(title, w - 2 * MARGIN, TITLE_PX)
    draw_text(frame, title, (MARGIN + 4, 28), palette.INK, TITLE_PX)
    status = ellipsize(status, w - 2 * MARGIN, STATUS_PX)
    draw_text(frame, status, (MARGIN + 4, 52), palette.DARK_GREY, STATUS_PX)
    for (image, caption), box in zip(images, layout.image_boxes, strict=False):
        _draw_image(frame, image, caption, box)
    for plot, (x, y, pw, ph) in zip(plots, layout.plot_boxes, strict=False):
        draw_plot(frame[y : y + ph, x : x + pw], plot)
    return frame


@functools.lru_cache(maxsize=8)
def _background(layout: SlideLayout) -> np.ndarray:
    """An empty frame of ``layout``: its background, the plot boxes white (copied per frame:
    much faster than filling it again)."""
    w, h = layout.size_px
    frame = np.empty((h, w, 3), np.uint8)
    frame[:] = BACKGROUND
    for x, y, pw, ph in layout.plot_boxes:
        frame[y : y + ph, x : x + pw] = palette.WHITE
    frame.flags.writeable = False
    return frame


def _draw_image(frame: np.ndarray, image: np.ndarray, caption: str, box: Box) -> None:
    """``image`` fitted into the top of ``box`` (aspect kept, centred), ``caption`` under it."""
    x, y, bw, _ = box
    ih, iw = image.shape[:2]
    scale = min(IMAGE_BOX[0] / iw, IMAGE_BOX[1] / ih)
    size = (max(1, round(iw * scale)), max(1, round(ih * scale)))
    if size != (iw, ih):
        shrink = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR
        image = cv2.resize(image, size, interpolation=shrink)
    if image.ndim == 2:
        image = cv2.cvtColor(image, cv2.COLOR_GRAY2RGB)
    left = x + (bw - size[0]) // 2
    frame[y : y + size[1], left : left + size[0]] = image[..., :3]
    base = y + size[1] + 4 + CAPTION_PX
    for i, line in enumerate(wrap(caption, bw, CAPTION_PX, max_lines=2)):
        draw_text(frame, line, (x, base + i * (CAPTION_PX + 5)), palette.INK, CAPTION_PX)


def png_bytes(frame_rgb: np.ndarray) -> bytes:
    """An RGB frame encoded as a PNG file's bytes."""
    ok, data = cv2.imencode(".png", cv2.cvtColor(frame_rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise ValueError(f"cannot encode a PNG of an array of shape {frame_rgb.shape}")
    return data.tobytes()


def save_png(path: str | Path, frame_rgb: np.ndarray) -> Path:
    """Write an RGB frame as a PNG; OSError if it cannot be written."""
    path = Path(path)
    path.write_bytes(png_bytes(frame_rgb))
    return path
