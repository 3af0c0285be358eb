"""What lesson 6a shows: the camera image with its windows, the middle window magnified with
its row response and aggregate curves, the errors against the truth, and the numbers of the
tutorial's update for that window."""

from __future__ import annotations

import math

import numpy as np

from app.course.scene_loop import SceneLoop
from app.course.view import ImagePanel, Plot, View
from app.course.views.edge_tracking import camera_image, curves_plot, window_panel
from app.course.views.screen import screen
from app.imaging import palette
from app.tracking.edges import SiteResult
from lessons.s6a_edge_tracking.scene import errors, middle, segment_ends, segment_px

PLOT_ROWS = 500  # the plots show the last 20 s
OFFSET_BOUND_PX, ANGLE_BOUND_DEG = 0.1, 1.0  # what the lesson claims on a clean edge


def _series(loop: SceneLoop, name: str) -> np.ndarray:
    return np.array([r.get(name, math.nan) for r in loop.rows[-PLOT_ROWS:]], dtype=float)


def _symmetric_range(values: np.ndarray, floor: float) -> tuple[float, float]:
    """A fixed, symmetric y range holding the finite values (at least +/- 2 floor): fixed,
    because a lost frame is NaN and the browser's auto range is blanked by a leading NaN."""
    finite = np.abs(values[np.isfinite(values)])
    top = max(2.0 * floor, 1.15 * float(finite.max())) if finite.size else 2.0 * floor
    return -top, top


def _error_plot(loop, t, name, key, bound, unit) -> Plot:
    err = _series(loop, key)
    ones = np.ones_like(t)
    return Plot(
        name,
        t,
        (
            ("tracked - true", err, palette.CURRENT),
            (f"+{bound:g} {unit}", bound * ones, palette.MID_GREY),
            (f"-{bound:g} {unit}", -bound * ones, palette.MID_GREY),
        ),
        y_range=_symmetric_range(err, bound),
    )


def _window_readout(site: SiteResult, settings) -> str:
    f = site.fit
    if not f.ok:
        return f"Window {site.index}: {site.reason or f.reason}."
    a = settings.alpha_deg
    phi = -math.degrees(f.dtheta_rad)
    mm, m0, mp = f.peaks
    pm, p0, pp = f.positions
    theta_minus = math.degrees(f.window_theta_rad)
    h = (settings.mask_size_px - 1) // 2
    return "\n".join([
        f"**Window {site.index}** ({settings.window_length_px} rows x "
        f"{site.shape[1]} columns), acquired at θ⁻ = {theta_minus:.2f}°:",
        "",
        "| curve | peak M | at k [px] |",
        "|---|---|---|",
        f"| −α = −{a:g}° | {mm:.0f} | {pm:+.3f} |",
        f"| 0 (column sums) | {m0:.0f} | {p0:+.3f} |",
        f"| +α = +{a:g}° | {mp:.0f} | {pp:+.3f} |",
        "",
        f"φ = α (M₋ − M₊) / (2 (M₋ − 2M₀ + M₊)) = **{phi:+.3f}°**, so δθ = −φ = "
        f"{-phi:+.3f}° and δo = p cos φ = **{f.offset_px:+.3f} px**; "
        f"θ⁺ = {math.degrees(f.theta_rad):.2f}°. Contrast M / (rows h) = "
        f"{max(f.peaks):.0f} / ({settings.window_length_px} × {h}) = "
        f"**{f.contrast:.1f}** grey levels (the bar's edge: 90).",
    ])  # fmt: skip


def draw(loop: SceneLoop) -> View:
    image, bar, result = loop.state["frame"]
    tracker = loop.state["tracker"]
    settings = loop.state["settings"]
    true_ends = None if bar is None else segment_ends(bar, segment_px(loop.params) + 40.0)
    if result is None:  # before the first frame: the windows where they start
        tracked = tracker.ends
        windows: tuple[SiteResult, ...] = ()
    else:
        tracked = result.ends
        windows = result.windows
    cam = camera_image(image, true_ends, windows, result, tracked)
    truth = (
        "The bar's top edge (green: the truth), the"
        if bar is not None
        else ("The video (no truth): the")
    )
    images = [
        ImagePanel(
            "camera image",
            cam,
            f"{truth} windows (blue; red: rejected by the fit or lost), their edge points "
            "(x) and the tracked segment (orange).",
        )
    ]
    rows = loop.rows[-PLOT_ROWS:]
    t = np.array([r["t"] for r in rows], dtype=float)
    plots = [
        _error_plot(loop, t, "edge offset error [px]", "offset_err_px", OFFSET_BOUND_PX, "px"),
        _error_plot(loop, t, "orientation error [deg]", "angle_err_deg", ANGLE_BOUND_DEG, "°"),
    ]
    readout = [
        "Frame at t = {:.2f} s. ".format(rows[-1]["t"]) if rows else "Press Play. ",
    ]
    metric = "no frame tracked yet"
    if result is not None:
        site = result.windows[middle(result)]
        if site.fit.curves is not None:
            images.append(
                ImagePanel(
                    "window contents",
                    window_panel(tracker.window, site),
                    f"Window {site.index} magnified: W (the edge vertical in it), below it "
                    "W1 = W * e (light: positive), the search range (dashed) and the edge "
                    "found (orange); then its three aggregate curves.",
                )
            )
            plots.append(curves_plot(tracker.window, site.fit.curves))
        offset, angle, _ = errors(result, bar)
        if result.ok and bar is None:
            readout.append(
                f"Tracked line: ρ = {result.rho:.2f} px, θ = {math.degrees(result.theta_rad):.2f}°"
                f"; {result.sites} of {len(result.windows)} sites used by the "
                f"{settings.fit.label} fit (scale {result.scale_px:.2f} px). A video has no "
                "truth: no errors are recorded."
            )
            restarts = loop.state.get("restarts", 0)
            if restarts:
                readout.append(
                    f" The video started again {restarts} times: each time the tracker "
                    "started afresh on its first frame (the jump back is no motion)."
                )
            metric = f"{result.sites}/{len(result.windows)} sites (a video: no truth)"
        elif result.ok:
            readout.append(
                f"Tracked line: ρ = {result.rho:.2f} px, θ = {math.degrees(result.theta_rad):.2f}°"
                f" (truth {bar.edge_rho_px:.2f} px, {math.degrees(bar.edge_theta_rad):.2f}°): "
                f"offset error **{offset:+.3f} px**, angle error **{angle:+.3f}°**; "
                f"{result.sites} of {len(result.windows)} sites used by the "
                f"{settings.fit.label} fit (scale {result.scale_px:.2f} px)."
            )
            metric = (f"offset error {offset:+.3f} px · angle error {angle:+.2f}° · "
                      f"{result.sites}/{len(result.windows)} sites")  # fmt: skip
        else:
            readout.append(f"**Lost**: {result.reason}.")
            metric = "the edge is lost"  # the reason: in the readout, and in the stop reason
        readout.append("\n\n" + _window_readout(site, settings))
    planes = [screen(images[0].image_rgb)] if images else []
    return View(planes=planes, images=images, plots=plots, readout="".join(readout),
                metric=metric)  # fmt: skip
