"""What lesson 6a draws (OpenCV): the camera image with the edge windows, and one window's
contents magnified with its row response and its three aggregate curves (tutorial VI-A).

Colours (app.imaging.palette): the true edge green (GOAL), the tracked segment orange
(CURRENT), the windows light blue (HIGHLIGHT), a window the fit rejected or that lost the edge
red (ERROR); in the window panel, the curves at -alpha, 0, +alpha violet, orange, blue.
Images are RGB uint8.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from app.course.view import Plot
from app.imaging import palette
from app.imaging.annotate import draw_path, draw_segments, draw_text
from app.imaging.plot_image import plot_image
from app.tracking.edges import EdgeWindow, SegmentResult, SiteResult, window_corners

__all__ = ["CURVE_COLORS", "camera_image", "curves_plot", "window_panel"]

CURVE_COLORS = (palette.ESTIMATE, palette.CURRENT, palette.SECOND_CAMERA)  # -alpha, 0, +alpha
SHIFT = 4


def _grey_rgb(image: np.ndarray) -> np.ndarray:
    g = np.clip(np.asarray(image, dtype=float), 0, 255).astype(np.uint8)
    return cv2.cvtColor(g, cv2.COLOR_GRAY2RGB)


def camera_image(
    image: np.ndarray,
    true_ends: np.ndarray | None,
    windows: tuple[SiteResult, ...],
    result: SegmentResult | None,
    tracked_ends: np.ndarray,
    scale: int = 2,
) -> np.ndarray:
    """The frame, magnified ``scale`` times (nearest), with the true edge (green; None: no
    truth), each
    window's outline (blue; red if it lost the edge or the fit rejected it) and its edge point,
    and the tracked segment (orange)."""
    out = cv2.resize(_grey_rgb(image), None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)

    def px(p):  # image coordinates to the magnified image's (pixel centres stay centres)
        return (np.asarray(p, dtype=float) + 0.5) * scale - 0.5

    if true_ends is not None:
        draw_segments(out, px(true_ends[:1]), px(true_ends[1:]), palette.GOAL, 1)
    for site in windows:
        bad = not site.found or (result is not None and not site.inlier)
        colour = palette.ERROR if bad else palette.HIGHLIGHT
        corners = window_corners(site.centre, site.theta_rad, site.shape)
        draw_path(out, px(np.vstack([corners, corners[:1]])), colour, 1)
        if site.found:
            p = px(site.fit.centre)
            cv2.drawMarker(out, (int(round(p[0])), int(round(p[1]))), colour,
                           cv2.MARKER_TILTED_CROSS, 9, 1, cv2.LINE_AA)  # fmt: skip
    if np.all(np.isfinite(tracked_ends)):
        draw_segments(out, px(tracked_ends[:1]), px(tracked_ends[1:]), palette.CURRENT, 2)
    return out


def curves_plot(window: EdgeWindow, curves: np.ndarray, name: str = "aggregate curves") -> Plot:
    """The three aggregate response curves of a window against the offset k [px]."""
    labels = [f"{a:+.0f}°" if a else "0° (column sums)" for a in np.degrees(window.alphas_rad)]
    series = tuple(
        (f"θ {label}", np.asarray(c, dtype=float), colour)
        for label, c, colour in zip(labels, curves, CURVE_COLORS, strict=True)
    )
    return Plot(name, window.offsets.copy(), series, x_label="offset k along the normal [px]")


def window_panel(window: EdgeWindow, site: SiteResult, width_px: int = 480) -> np.ndarray:
    """One window magnified (by a whole factor, to about ``width_px`` wide): its pixels W
    (the edge vertical in it), the row response
    W1 = W * e below (mid-grey 0, light positive), the search range (dashed), the edge found
    (``u = p + v tan(phi)``, orange) and its peak; then the three aggregate curves with their
    sub-pixel peaks. RGB."""
    fit = site.fit
    rows, cols = window.shape
    scale = max(2, width_px // cols)
    width = cols * scale
    if fit.pixels is None:
        out = np.full((rows * scale * 2 + 180, width, 3), 250, np.uint8)
        draw_text(out, f"window {site.index}: {site.reason or fit.reason}", (8, 30),
                  palette.ERROR, 0.5)  # fmt: skip
        return out
    pixels = fit.pixels
    lo, hi = float(pixels.min()), float(pixels.max())
    span = max(hi - lo, 1e-9)
    w_img = _grey_rgb((pixels - lo) / span * 255.0)
    w1 = window.response(pixels)
    big = max(float(np.abs(w1).max()), 1e-9)
    pad = window.h
    w1_full = np.zeros_like(pixels)
    w1_full[:, pad : pad + w1.shape[1]] = w1
    r_img = _grey_rgb(127.5 + 127.5 * w1_full / big)
    r_img[:, :pad] = r_img[:, cols - pad :] = palette.LIGHT_GREY  # where the mask does not fit
    top = np.vstack([w_img, np.full((2, cols, 3), 255, np.uint8), r_img])
    top = cv2.resize(top, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)

    def u_to_col(u):
        return ((u + (cols - 1) / 2.0) + 0.5) * scale - 0.5

    def v_to_row(v, block):
        return ((v + (rows - 1) / 2.0) + 0.5) * scale - 0.5 + block * (rows + 2) * scale

    phi = -fit.dtheta_rad
    p = fit.offset_px / math.cos(phi)  # the edge crosses the middle row at u = p
    for block in (0, 1):
        for u in (-window.range_px, window.range_px):
            x = u_to_col(u)
            ends = np.array([[x, v_to_row(-rows / 2, block)], [x, v_to_row(rows / 2, block)]])
            draw_path(top, ends, palette.HIGHLIGHT, 1, dash_px=6.0)
        v = np.array([-(rows - 1) / 2.0, (rows - 1) / 2.0])
        edge = np.column_stack([u_to_col(p + v * math.tan(phi)), v_to_row(v, block)])
        draw_path(top, edge, palette.CURRENT, 2)
    plot = plot_image(curves_plot(window, fit.curves, "aggregate curves S(k)"), (width, 230))
    k = np.array(fit.positions)
    note = (f"peaks at k = {k[0]:+.2f}, {k[1]:+.2f}, {k[2]:+.2f} px; "
            f"phi = {math.degrees(phi):+.2f} deg")  # fmt: skip
    caption = np.full((24, width, 3), 255, np.uint8)
    draw_text(caption, note, (6, 16), palette.INK, 0.45)
    return np.vstack([top, caption, plot])
