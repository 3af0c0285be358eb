"""The view of lesson 6d's run (:class:`~app.course.runs.opening.OpeningRun`): the camera image
with each method's outline and centre in its colour and the true centre; beside it the
opening magnified (the four answers at sub-pixel scale); plots of each method's error."""

from __future__ import annotations

import cv2
import numpy as np

from app.course.runs.opening import OpeningRun
from app.course.view import ImagePanel, Plot, View
from app.course.views.screen import screen
from app.imaging import palette
from app.imaging.palette import bgr
from app.tracking.opening_methods import Method

__all__ = ["COLOURS", "draw_opening_run"]

COLOURS = {
    Method.MOMENTS: palette.TRACKER_MOMENTS,
    Method.SSD_NORMALISED: palette.TRACKER_SSD_NORMALISED,
    Method.SSD_FIRST: palette.TRACKER_SSD_FIRST,
    Method.EDGES_ELLIPSE: palette.TRACKER_EDGES,
}
SCALE = 2  # the camera image is shown at twice its 320 x 240
ZOOM = 20  # the magnified opening: this many screen pixels per image pixel
ZOOM_HALF_PX = 8.0  # half the magnified region's side [image px]
SHIFT = 4
SUB = 1 << SHIFT
LEGEND_LINE_PX = 30  # the legend's line height (the image is shown at about half its size)


def _pts(points: np.ndarray, scale: float, origin=(0.0, 0.0)) -> np.ndarray:
    p = (np.asarray(points, float) - np.asarray(origin)) * scale + (scale - 1) / 2.0
    return np.round(p * SUB).astype(np.int32).reshape(-1, 1, 2)


def _cross(image, centre, scale, colour, origin=(0.0, 0.0), arm=6) -> None:
    c = _pts(centre, scale, origin).reshape(2)
    a = arm * SUB
    for d in ((a, 0), (0, a)):
        p, q = (int(c[0] - d[0]), int(c[1] - d[1])), (int(c[0] + d[0]), int(c[1] + d[1]))
        cv2.line(image, p, q, bgr(colour), 1, cv2.LINE_AA, SHIFT)


def camera_image(run: OpeningRun) -> np.ndarray:
    """The frame (grey) at twice its size, with the methods' outlines and centres (BGR)."""
    f = run.last
    grey = np.clip(f.image, 0, 255).astype(np.uint8)
    big = cv2.resize(grey, None, fx=SCALE, fy=SCALE, interpolation=cv2.INTER_NEAREST)
    image = cv2.cvtColor(big, cv2.COLOR_GRAY2BGR)
    for method, est in f.estimates.items():
        colour = bgr(COLOURS[method])
        if est.outline is not None and np.all(np.isfinite(est.outline)):
            cv2.polylines(image, [_pts(est.outline, SCALE)], True, colour, 1, cv2.LINE_AA, SHIFT)
        if est.sites is not None:
            for p, inlier in zip(est.sites, est.inliers, strict=True):
                if np.all(np.isfinite(p)):
                    c = tuple(int(v) for v in _pts(p, SCALE).reshape(2))
                    cv2.circle(image, c, 3 * SUB, colour if inlier else bgr(palette.ERROR),
                               1, cv2.LINE_AA, SHIFT)  # fmt: skip
        if est.ok:
            _cross(image, est.centre, SCALE, COLOURS[method])
    if f.truth is not None:
        _cross(image, f.truth.centre, SCALE, palette.TRUTH, arm=3)
    legend = image[: 12 + LEGEND_LINE_PX * len(run.methods), :]
    legend[:] = (legend * 0.3).astype(np.uint8)  # a dark band under the legend
    y = 30
    for method in run.methods:
        est = f.estimates[method]
        err = run.errors[method][-1]
        if not est.ok:
            text = f"{method.label}: lost"
        elif f.truth is None:  # the server's video: no truth, the centre found
            text = f"{method.label}: ({est.centre[0]:.2f}, {est.centre[1]:.2f})"
        else:
            text = f"{method.label}: {err:.3f} px"
        if est.ok and "coasting" in est.reason:
            text += " (predicted)"
        cv2.putText(image, text, (10, y), cv2.FONT_HERSHEY_SIMPLEX, 0.75,
                    bgr(COLOURS[method]), 2, cv2.LINE_AA)  # fmt: skip
        y += LEGEND_LINE_PX
    return image


def zoom_image(run: OpeningRun) -> np.ndarray:
    """The true centre's neighbourhood magnified ``ZOOM`` times, each method's centre in it
    (on the server's video, around the median of the centres found)."""
    f = run.last
    centre = f.truth.centre if f.truth is not None else _found_centre(f)
    origin = centre - ZOOM_HALF_PX
    side = int(2 * ZOOM_HALF_PX * ZOOM)
    M = np.array([[ZOOM, 0.0, -ZOOM * origin[0]], [0.0, ZOOM, -ZOOM * origin[1]]])
    grey = np.clip(f.image, 0, 255).astype(np.uint8)
    big = cv2.warpAffine(grey, M, (side, side), flags=cv2.INTER_NEAREST)
    image = cv2.cvtColor(big, cv2.COLOR_GRAY2BGR)
    for method, est in f.estimates.items():
        if est.ok:
            _cross(image, est.centre, ZOOM, COLOURS[method], origin, arm=10)
    if f.truth is not None:
        _cross(image, centre, ZOOM, palette.TRUTH, origin, arm=5)
    cv2.putText(image, f"1 px = {ZOOM} px here", (6, side - 8), cv2.FONT_HERSHEY_SIMPLEX,
                0.4, (255, 255, 255), 1, cv2.LINE_AA)  # fmt: skip
    return image


def _metric(run: OpeningRun) -> str:
    """The status line: each method's error (on the video: whether it still has the opening)."""
    f = run.last
    parts = []
    for m in run.methods:
        if not f.estimates[m].ok:
            parts.append(f"{m.value}: lost")
        elif f.truth is None:
            parts.append(f"{m.value}: tracking")
        else:
            parts.append(f"{m.value}: {run.errors[m][-1]:.2f} px")
    return " · ".join(parts)


def _found_centre(f) -> np.ndarray:
    """The median of the centres the methods found (the image's centre if none did)."""
    found = [e.centre for e in f.estimates.values() if e.ok]
    if not found:
        h, w = f.image.shape
        return np.array([(w - 1) / 2.0, (h - 1) / 2.0])
    return np.median(np.array(found), axis=0)


def draw_opening_run(run: OpeningRun, t: np.ndarray, readout: str = "") -> View:
    """The whole view: the two images and the error plot over the recorded times ``t``."""
    if run.last is None:
        return View(readout=readout, metric="press play: the four methods start")
    errors = tuple(
        (f"{m.label} [px]", np.asarray(run.errors[m][-len(t):], float), COLOURS[m])
        for m in run.methods
    )  # fmt: skip
    rgb = camera_image(run)[:, :, ::-1].copy()
    return View(
        planes=[screen(rgb)],
        images=[
            ImagePanel(
                "camera image: four trackers",
                camera_image(run)[:, :, ::-1].copy(),
                "each method's outline and centre in its colour; white: the truth",
            ),
            ImagePanel(
                "the centre magnified",
                zoom_image(run)[:, :, ::-1].copy(),
                f"{2 * ZOOM_HALF_PX:g} x {2 * ZOOM_HALF_PX:g} image pixels around the "
                + ("true centre (white)" if run.last.truth is not None else "centres found"),
            ),
        ],  # fmt: skip
        plots=[Plot("centre error of each method [px] (log scale)", t, errors, log_y=True)],
        readout=readout,
        metric=_metric(run),
    )
