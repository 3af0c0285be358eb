"""The images of lesson 6b (tutorial VI-B): the camera image with the SSD window, and the
template, the current window and their residual side by side, magnified.

Marks on the camera image: the tracked window (orange; red and dashed where a lost search
ended), the true window (green; none on a video, which has no truth) and where the update
started (violet cross). With robust weights a fourth panel shows them (white 1, black 0: the
pixels rejected). Images are RGB
uint8; pixel coordinates as the trackers' (the centre of the top-left pixel at (0, 0)),
mapped to the enlarged image as ``x' = s x + (s - 1) / 2``.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from app.imaging import palette
from app.imaging.annotate import draw_path, draw_text
from app.imaging.marks import draw_marks

__all__ = [
    "camera_image",
    "residual_colours",
    "weight_image",
    "window_corners",
    "window_strip",
]

BANNER_PX = 22  # [px] of the enlarged image per title line


def window_corners(centre, linear, shape) -> np.ndarray:
    """The closed outline (5, 2) [px] of a window of ``shape = (h, w)`` with warp
    ``c + A x``, half a pixel outside its outer pixels' centres (around the pixels)."""
    h, w = shape
    hu, hv = w / 2.0, h / 2.0
    x = np.array([[-hu, -hv], [hu, -hv], [hu, hv], [-hu, hv], [-hu, -hv]])
    return np.asarray(centre, dtype=float) + x @ np.asarray(linear, dtype=float).T


def _grey_rgb(image: np.ndarray) -> np.ndarray:
    g = np.clip(np.rint(np.asarray(image, dtype=float)), 0, 255).astype(np.uint8)
    return cv2.cvtColor(g, cv2.COLOR_GRAY2RGB)


def _enlarge(rgb: np.ndarray, scale: int) -> np.ndarray:
    h, w = rgb.shape[:2]
    if scale == 1:
        return rgb.copy()
    return cv2.resize(rgb, (w * scale, h * scale), interpolation=cv2.INTER_NEAREST)


def _text_width(text: str, scale: float = 0.5) -> int:
    return cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)[0][0]


def _banner(img: np.ndarray, lines: Sequence[str], top: bool = True) -> np.ndarray:
    """``img`` with a paper band holding ``lines`` above (or below) it."""
    if not lines:
        return img
    band = np.empty((BANNER_PX * len(lines) + 6, img.shape[1], 3), np.uint8)
    band[:] = palette.PAPER
    for i, line in enumerate(lines):
        draw_text(band, line, (6, BANNER_PX * (i + 1) - 5), palette.INK, 0.5, 1)
    return np.vstack([band, img] if top else [img, band])


def camera_image(
    image: np.ndarray,
    shape: tuple[int, int],
    truth_centre,
    truth_linear,
    centre,
    linear,
    ok: bool,
    start=None,
    titles: Sequence[str] = (),
    scale: int = 2,
) -> np.ndarray:
    """The grey ``image`` as RGB, enlarged ``scale`` times, with the true window (green; not
    drawn if ``truth_centre`` is None: a video), the tracked one (orange; red dashed if lost)
    and the update's start, titles above."""
    img = _enlarge(_grey_rgb(image), scale)

    def px(p):
        return np.asarray(p, dtype=float) * scale + (scale - 1) / 2.0

    if truth_centre is not None:
        truth = window_corners(truth_centre, np.eye(2) if truth_linear is None else truth_linear,
                               shape)  # fmt: skip
        draw_path(img, px(truth), palette.GOAL, 1)
    outline = px(window_corners(centre, linear, shape))
    if ok:
        draw_path(img, outline, palette.CURRENT, 2)
    else:
        draw_path(img, outline, palette.ERROR, 2, dash_px=8.0)
    if truth_centre is not None:
        draw_marks(img, px(truth_centre), palette.GOAL, "dot", 2.0)
    draw_marks(img, px(centre), palette.CURRENT if ok else palette.ERROR, "ring", 5.0)
    if start is not None:
        draw_marks(img, px(start), palette.ESTIMATE, "cross", 4.0)
    return _banner(img, titles)


def residual_colours(residual: np.ndarray, full_scale: float = 1.0) -> np.ndarray:
    """A residual image as RGB: white at 0, red where the window is brighter than the
    template, blue where darker, saturated at ``full_scale`` (template sds)."""
    r = np.clip(np.asarray(residual, dtype=float) / full_scale, -1.0, 1.0)
    out = np.empty(r.shape + (3,), np.float64)
    pos, neg = np.clip(r, 0, 1), np.clip(-r, 0, 1)
    out[..., 0] = 255.0 * (1.0 - neg)  # red stays where positive
    out[..., 1] = 255.0 * (1.0 - pos - neg)
    out[..., 2] = 255.0 * (1.0 - pos)
    return np.rint(out).astype(np.uint8)


def weight_image(weights: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Robust weights in [0, 1] as grey (white 1, black 0), on a ``shape = (h, w)`` grid: the
    residual's points are the pixels (central differences) or the (h-1, w-1) cells between
    them (the 2 x 2 masks), which are padded by repeating the last row and column."""
    wts = np.clip(np.asarray(weights, dtype=float), 0.0, 1.0)
    h, w = shape
    if wts.shape != (h, w):
        wts = np.pad(wts, ((0, h - wts.shape[0]), (0, w - wts.shape[1])), mode="edge")
    return 255.0 * wts


def window_strip(
    template: np.ndarray,
    window: np.ndarray | None,
    residual: np.ndarray | None,
    labels: Sequence[str] = ("template", "window", "residual"),
    footer: Sequence[str] = (),
    width_px: int = 128,
    weights: np.ndarray | None = None,
    show_weights: bool = False,
) -> np.ndarray:
    """The template, the current window and the residual side by side, each enlarged to
    about ``width_px`` (nearest pixel), labelled; a lost window's panels say so. With
    ``show_weights`` a fourth panel, "weights": the robust ``weights`` at the residual's
    points (white 1, black 0; None: lost)."""
    h, w = template.shape
    m = max(1, width_px // max(h, w))
    gap = 10

    def panel(rgb: np.ndarray | None, label: str) -> np.ndarray:
        if rgb is None:
            big = np.empty((h * m, w * m, 3), np.uint8)
            big[:] = palette.LIGHT_GREY
            draw_text(big, "lost", (8, h * m // 2), palette.ERROR, 0.6, 2)
        else:
            big = _enlarge(rgb, m)
        return _banner(big, [label], top=False)

    panels = [
        panel(_grey_rgb(template), labels[0]),
        panel(None if window is None else _grey_rgb(window), labels[1]),
        panel(None if residual is None else residual_colours(residual), labels[2]),
    ]
    labels = list(labels[:3])
    if show_weights:
        shown = None if weights is None else _grey_rgb(weight_image(weights, (h, w)))
        panels.append(panel(shown, "weights"))
        labels.append("weights")
    height = max(p.shape[0] for p in panels)
    widths = [max(p.shape[1], _text_width(label) + 12) for p, label in zip(panels, labels,
                                                                          strict=True)]  # fmt: skip
    strip = np.empty((height, sum(widths) + gap * (len(panels) + 1), 3), np.uint8)
    strip[:] = palette.PAPER
    x = gap
    for p, wd in zip(panels, widths, strict=True):
        strip[: p.shape[0], x : x + p.shape[1]] = p
        x += wd + gap
    return _banner(strip, footer, top=False)
