"""What lesson 6b shows: the camera image with the tracked and the true window, the template
beside the current window and their residual, plots of the error against the truth, of the
residual and of the work per frame, and a readout of the run's figures.

On a video (``images = video``) the same images and plots, without the truth: the first plot
shows the window's motion instead of its error, and the readout says there is no truth,
which parameters the video ignores, and where in the video the frame is."""

from __future__ import annotations

import numpy as np

from app.course.feed_loop import NO_TRUTH, display_scale, ignored_note, position
from app.course.scene_loop import SceneLoop
from app.course.view import ImagePanel, Plot, View, inert
from app.course.views.screen import screen
from app.course.views.ssd_tracking import camera_image, window_strip
from app.imaging import palette
from app.tracking.ssd import Robust, Search
from lessons.s6b_ssd_tracking.video import SCENE_KEYS

PLOT_FRAMES = 300  # the plots show the last 12 s
FLOOR_PX = 1e-3  # the error plot's floor (log scale): an exact answer is drawn there


def _how(p) -> str:
    if p["search"] == Search.DISCRETE:
        how = f"discrete {p['measure'].value}, D = ±{p['range_px']} px"
        if p["accept"] > 0:
            how += f", accept {p['accept']:g}"
    else:
        how = f"continuous (64), {p['model'].value}, {p['iterations']} it/level"
        if p["robust"] != Robust.NONE:
            how += f", {p['robust'].value}"
    return f"{how}, {p['levels']} level{'s' if p['levels'] > 1 else ''}, {p['normalise'].value}"


def _titles(loop: SceneLoop, f) -> list[str]:
    p = loop.params
    if f.light is None:  # a video
        return [_how(p), f"your video: {position(loop.state['feed'], f.k)} ({NO_TRUTH})"]
    a, b, _ = f.light
    scene_line = (f"{p['speed']:g} px/frame, light a = {a:.2f}, b = {b:+.0f}, "
                  f"noise {p['noise']:g}")  # fmt: skip
    if p["cover_fraction"] > 0:
        scene_line += f", {100 * p['cover_fraction']:.0f} % covered"
    return [_how(p), scene_line]


def _recent(loop: SceneLoop) -> list[dict]:
    since = loop.state["tracking"].since
    return [r for r in loop.state["history"] if r["k"] > since]


def _work(p, rows: list[dict]) -> list[str]:
    if not rows:
        return []
    if p["search"] == Search.DISCRETE:
        full = (2 * p["range_px"] + 1) ** 2
        n = np.mean([r["evaluated"] for r in rows])
        return [f"Candidates scored per frame: {n:.1f} (a complete search at one level: "
                f"{full})."]  # fmt: skip
    n = np.mean([r["iterations"] for r in rows])
    return [f"Gauss-Newton iterations per frame: {n:.1f} over {p['levels']} "
            f"level{'s' if p['levels'] > 1 else ''}."]  # fmt: skip


def _video_readout(loop: SceneLoop) -> str:
    """The readout on a video: where the frame is, the window (no error: no truth), what
    the video ignores."""
    p = loop.params
    tracking = loop.state["tracking"]
    feed = loop.state["feed"]
    f = tracking.last
    r = f.result
    n = int(p["window"])
    lines = [f"Your video ({inert(feed.describe())}), {position(feed, f.k)}: {NO_TRUTH}, so no "
             "error against it is measured or plotted (the rendered scene has one)."]  # fmt: skip
    if r is None:
        c = tracking.tracker.centre
        lines.append(
            f"The first frame: the window starts on the most trackable {n} x {n} px patch "
            f"near its centre, at ({c[0]:.1f}, {c[1]:.1f}) px: the smallest eigenvalue of its "
            f"structure tensor, {tracking.min_eig:.0f} (grey levels/px)², is the largest "
            "near the centre, so the matrix of (64) is best conditioned there. Its contents "
            "are the **template**. Press Play."
        )
    elif r.ok:
        d = r.centre - tracking.origin
        lines.append(f"Now: window centre **({r.centre[0]:.2f}, {r.centre[1]:.2f}) px**, "
                     f"({d[0]:+.2f}, {d[1]:+.2f}) px from where it started; residual "
                     f"{r.residual:.3f} (RMS / template sd; lost above "
                     f"{p['max_residual']:g}).")  # fmt: skip
    else:
        lines.append(f"**Lost** at {position(feed, f.k)}: {r.reason}. The run has stopped "
                     "(there is no truth to put the window back on): Reset starts a new run "
                     "on the video's first frame (a camera's: the one it sees then).")  # fmt: skip
    if tracking.template_k:
        lines.append(f"The template is the window in the frame of tick {tracking.template_k}: "
                     "the settings changed there, and a new tracker started where the window "
                     "was.")  # fmt: skip
    if tracking.restarts:
        lines.append(f"The video began again {tracking.restarts} time"
                     f"{'s' if tracking.restarts > 1 else ''}: the tracker started afresh on "
                     "its first frame (the jump from the last frame is no motion).")  # fmt: skip
    lines += _work(p, _recent(loop))
    lines.append(ignored_note(SCENE_KEYS))
    return "\n\n".join(lines)


def _robust_lines(p, held: list[dict]) -> list[str]:
    """What the robust weights did since the last change (and what the cover is)."""
    cover = p["cover_fraction"]
    lines = []
    if p["robust"] != Robust.NONE and p["search"] == Search.CONTINUOUS and held:
        rejected = float(np.mean([r["rejected"] for r in held]))
        text = (f"Robust weights, {p['robust'].label}: **{100 * rejected:.1f} %** of the "
                "window's pixels rejected (weight ≤ 0.5) on average")  # fmt: skip
        if cover > 0:
            text += f", where the patch covers {100 * cover:.0f} % of it"
        lines.append(text + ".")
    elif cover > 0 and p["robust"] == Robust.NONE:
        lines.append(
            f"A flat patch (grey {p['cover_grey']:.0f}) covers {100 * cover:.0f} % "
            "of the window: plain SSD counts every covered pixel's difference."
        )
    return lines


def readout(loop: SceneLoop) -> str:
    if loop.state["tracking"].video:
        return _video_readout(loop)
    p = loop.params
    tracking = loop.state["tracking"]
    f = tracking.last
    rows = _recent(loop)
    held = [r for r in rows if not r["lost"]]
    lines = []
    if f.result is None:
        lines.append("The first image: its window is the **template**. Press Play.")
    else:
        r = f.result
        if r.ok:
            err = r.centre - f.truth
            lines.append(
                f"Now: error **({err[0]:+.3f}, {err[1]:+.3f}) px**, residual "
                f"{r.residual:.3f} (RMS / template sd"
                f"{', over the inliers' if p['robust'] != Robust.NONE else ''})."
            )
        else:
            lines.append(f"Now: **lost**: {r.reason}. The lesson puts the window back on "
                         "the truth.")  # fmt: skip
    if held:
        e = np.array([r["error_px"] for r in held])
        lines.append(f"Since the last change ({len(rows)} frames): mean error "
                     f"**{e.mean():.3f} px**, largest **{e.max():.3f} px**; "
                     f"{len(rows) - len(held)} lost.")  # fmt: skip
    lines += _work(p, rows)
    lines += _robust_lines(p, held)
    a, b, _ = f.light
    if (a != 1.0 or b != 0.0) and p["search"] == Search.CONTINUOUS:
        bias = tracking.tracker.light_bias(a, b)
        if bias is not None:
            lines.append(
                f"This light (a = {a:.2f}, b = {b:+.1f}) moves the answer, to first order, by "
                f"**({bias[0]:+.3f}, {bias[1]:+.3f}) px** (plain SSD: −[Σ g gᵀ]⁻¹ Σ g ((a − 1) "
                "T + b); mean removed: the (a − 1) T part; ZNCC: 0)."
            )
    lines.append(f"Windows lost in the run: {tracking.losses}.")
    return "\n\n".join(lines)


def _symmetric(values: np.ndarray, floor: float) -> tuple[float, float]:
    """A fixed y range holding the finite values, at least ± floor (a fixed range: the
    browser's auto range is blanked by a leading NaN, as a lost first frame gives)."""
    finite = np.abs(values[np.isfinite(values)])
    top = max(floor, 1.15 * float(finite.max())) if finite.size else floor
    return -top, top


def _first_plot(loop: SceneLoop, t: np.ndarray, column) -> Plot:
    """The error against the truth (log); on a video, which has none, the window's motion."""
    tracking = loop.state["tracking"]
    if tracking.video:
        dx = column("centre_x_px") - tracking.origin[0]
        dy = column("centre_y_px") - tracking.origin[1]
        return Plot(
            f"no error against the truth ({NO_TRUTH}): the window's motion from its start [px]",
            t,
            (("x − x₀", dx, palette.CURRENT), ("y − y₀", dy, palette.ESTIMATE)),
            y_range=_symmetric(np.concatenate([dx, dy]), 2.0),
        )
    error = np.maximum(np.hypot(column("error_x_px"), column("error_y_px")), FLOOR_PX)
    error = np.where(np.isfinite(error), error, np.nan)
    lost = np.where(column("lost") > 0, 1.0, np.nan)  # drawn at 1 px when lost
    return Plot(
        "tracking error against the truth [px] (log; an exact answer sits at 0.001)",
        t,
        (
            ("|tracked − true centre|", error, palette.CURRENT),
            ("0.05 px", np.full(len(t), 0.05), palette.GOAL),
            ("lost", lost, palette.ERROR),
        ),
        log_y=True,
    )


def _residual_plot(loop: SceneLoop, t: np.ndarray, column) -> Plot:
    p = loop.params
    residual = column("residual")
    top = float(np.nanmax([p["max_residual"] * 1.3, *residual[np.isfinite(residual)]],
                          initial=0.1))  # fmt: skip
    series = [
        ("residual", residual, palette.CURRENT),
        ("lost above", np.full(len(t), p["max_residual"]), palette.ERROR),
        ("fraction rejected (robust)", column("rejected"), palette.ESTIMATE),
    ]
    if loop.state["tracking"].video:  # its light is unknown
        return Plot("residual (RMS difference / template sd)", t, tuple(series),
                    y_range=(0.0, min(top, 3.0)))  # fmt: skip
    light = column("contrast_a") - 1 + column("brightness_b") / 32.0
    series.append(("light: a − 1 + b / 32", light, palette.MID_GREY))
    low = min(-0.5, float(np.nanmin(light, initial=0.0)))
    return Plot("residual (RMS difference / template sd) and the light", t, tuple(series),
                y_range=(low, min(top, 3.0)))  # fmt: skip


def _metric(loop: SceneLoop) -> str:
    tracking = loop.state["tracking"]
    recent = _recent(loop)
    if tracking.video:
        r = tracking.last.result
        if r is None:
            return f"template taken ({NO_TRUTH})"
        if not r.ok:
            return f"lost: {r.reason}"
        return (f"centre ({r.centre[0]:.1f}, {r.centre[1]:.1f}) px, residual "
                f"{r.residual:.3f} ({NO_TRUTH})")  # fmt: skip
    held = [row["error_px"] for row in recent if not row["lost"]]
    metric = (f"error {held[-1]:.3f} px" if held and not recent[-1]["lost"] else
              "lost" if recent else "template taken")  # fmt: skip
    return f"{metric}; {tracking.losses} lost"


def draw(loop: SceneLoop) -> View:
    p = loop.params
    tracking = loop.state["tracking"]
    f = tracking.last
    r = f.result
    n = int(p["window"])
    if r is None:
        centre, linear, ok, start = tracking.tracker.centre, tracking.tracker.linear, True, None
        window, residual = tracking.tracker.template, np.zeros((n, n))
    else:
        centre, linear, ok, start = r.centre, r.linear, r.ok, r.predicted
        window, residual = r.window, r.residual_image
    camera = camera_image(f.image, (n, n), f.truth, f.truth_linear, centre, linear, ok, start,
                          _titles(loop, f), scale=display_scale(f.image.shape))  # fmt: skip
    robust = p["robust"] != Robust.NONE and p["search"] == Search.CONTINUOUS
    footer = ["residual: red brighter, blue darker than the template (±1 sd)"]
    weights = None
    if robust:
        footer.append("weights: white 1, black 0 (rejected)")
        weights = np.ones((n, n)) if r is None else r.weights
    strip = window_strip(tracking.tracker.template, window, residual, footer=footer,
                         weights=weights, show_weights=robust)  # fmt: skip
    rows = loop.rows[-PLOT_FRAMES:]
    t = np.array([row["t"] for row in rows])

    def column(name):
        return np.array([row.get(name, np.nan) for row in rows], dtype=float)

    plots = [
        _first_plot(loop, t, column),
        _residual_plot(loop, t, column),
        Plot(
            "work per frame: candidates scored (discrete) or iterations (continuous)",
            t,
            (
                ("candidates", column("evaluated"), palette.ESTIMATE),
                ("iterations", column("iterations"), palette.SECOND_CAMERA),
            ),  # fmt: skip
        ),
    ]
    truth = "green: the true one" if not tracking.video else f"no green: {NO_TRUTH}"
    return View(
        planes=[screen(camera)],
        images=[
            ImagePanel(
                "camera image",
                camera,
                f"orange: the tracked window · {truth} · violet ×: where the update started",
            ),
            ImagePanel("template, window, residual", strip, f"{n} x {n} px, magnified"),
        ],
        plots=plots,
        readout=readout(loop),
        metric=_metric(loop),
    )
