"""What lesson 6c shows: the camera image with the search windows centred on the
predictions, dot 0's window magnified, the tracking error against the truth, the estimated
against the true velocity, and a readout of the run's figures. On the server's video
(``images = video``) there is no truth: the same images, the innovation (measured - predicted)
where the error against the truth would be, the estimated velocity alone, and a readout that
says so and names the parameters the video ignores."""

from __future__ import annotations

import numpy as np

from app.course.scene_loop import SceneLoop
from app.course.view import ImagePanel, Plot, View
from app.course.views.prediction import tracking_image, window_zoom
from app.course.views.screen import screen
from app.imaging import palette
from app.tracking.predict import alpha_beta_lag, kalata_gains
from lessons.s6c_prediction.scene import PERIOD, RADIUS_PX, Prediction
from lessons.s6c_prediction.video import IGNORED, innovation_px

PLOT_FRAMES = 400  # the plots show the last 16 s


def _titles(p, f) -> list[str]:
    pred = p["predictor"]
    return [
        f"{p['motion']} · {p['speed_px']:g} px/frame peak · window {p['window_px']} px",
        f"prediction: {Prediction(pred).label} · t = {f.t:.2f} s",
    ]


def _gains(loop) -> tuple[float, float] | None:
    """The alpha-beta gains in force (the Kalman filter's current ones), or None."""
    p = loop.params
    if p["predictor"] in (Prediction.ALPHA_BETA, Prediction.ALPHA_BETA_GAMMA):
        return p["alpha"], p["beta"]
    if p["predictor"] == Prediction.KALMAN:
        K = getattr(loop.state["tracking"].observers[0].predictor, "gain", None)
        if K is not None:
            return float(K[0, 0]), float(K[0, 1] * PERIOD)
    return None


def readout(loop: SceneLoop) -> str:
    p = loop.params
    s = loop.state["stats"]
    tracking = loop.state["tracking"]
    f = tracking.last
    slack = (p["window_px"] - 1) / 2.0 - RADIUS_PX
    lines = [
        f"Search window {p['window_px']} px: a dot of radius {RADIUS_PX:g} px stays inside "
        f"while the prediction misses it by less than (w − 1)/2 − r = **{slack:.1f} px**.",
        "",
        "| dot | state | miss (prediction − truth) | measured − truth | v̂ / v [px/frame] |",
        "|---|---|---|---|---|",
    ]
    d = tracking.scene.unit_direction
    v_true = float(f.true_velocity @ d) * PERIOD
    for i, state in enumerate(f.states):
        miss = float(np.linalg.norm(f.predicted[i] - f.truth[i]))
        m = f.measured[i]
        meas = f"{np.linalg.norm(m - f.truth[i]):.3f} px" if np.all(np.isfinite(m)) else "—"
        v_hat = float(f.velocity[i] @ d) * PERIOD
        lines.append(f"| {i} | {state.value} | {miss:.2f} px | {meas} | {v_hat:.2f} / "
                     f"{v_true:.2f} |")  # fmt: skip
    lines.append("")
    held = "held so far" if s.held else f"**lost** at frame {s.first_loss[0]}: {s.first_loss[1]}"
    if s.first_loss is None and s.mistracks:
        held = f"**{s.mistracks} mistracked measurements** (> 0.5 px from the truth)"
    lines.append(f"Frames: {s.frames}; {held}; worst miss {s.worst_prediction_px:.2f} px.")
    gains = _gains(loop)
    a, lag, lag_update, n = s.steady_lag()
    if gains is not None:
        alpha, beta = gains
        text = f"Gains α = {alpha:.3f}, β = {beta:.3f}"
        if p["predictor"] == Prediction.KALMAN:
            ka, kb = kalata_gains(p["kalman_index"])
            text += f" (Kalata's for λ = {p['kalman_index']:g}: α = {ka:.3f}, β = {kb:.3f})"
        lines.append(text + ".")
        if n and p["predictor"] != Prediction.ALPHA_BETA_GAMMA:
            want = alpha_beta_lag(alpha, beta, PERIOD, a)
            lines.append(
                f"Steady lag under |a| = {a:.0f} px/s² ({n} frames): measured "
                f"**{lag:.3f} px**, a T²/β = **{want['predict']:.3f} px**; after the update "
                f"{lag_update:.3f} px, (1 − α) a T²/β = {want['update']:.3f} px."
            )
    elif n:
        lines.append(f"Steady miss under |a| = {a:.0f} px/s²: {lag:.3f} px.")
    if s.events:
        lines += ["", "Events:"] + [f"- frame {k}: {e}" for k, e in s.events[-6:]]
    return "\n".join(lines)


def _images(loop: SceneLoop, titles) -> tuple[np.ndarray, np.ndarray]:
    """The camera image with its windows and dot 0's window magnified (the rendered scene's
    frame or the video's: the same drawing)."""
    tracking, f = loop.state["tracking"], loop.state["tracking"].last
    window = loop.params["window_px"]
    states = [s.value for s in f.states]
    image = tracking_image(tracking.image, f.truth, f.predicted, f.measured, window, states,
                           titles)  # fmt: skip
    zoom = window_zoom(tracking.image, f.predicted[0], f.measured[0], f.truth[0], window,
                       states[0])  # fmt: skip
    return image, zoom


def draw(loop: SceneLoop) -> View:
    if loop.state["feed"] is not None:
        return draw_video(loop)
    p = loop.params
    tracking = loop.state["tracking"]
    f = tracking.last
    image, zoom = _images(loop, _titles(p, f))
    rows = loop.rows[-PLOT_FRAMES:]
    t = np.array([r["t"] for r in rows])
    miss = np.array([r["prediction_error_px"] for r in rows])
    meas = np.array([r["measurement_error_px"] for r in rows])
    slack = (p["window_px"] - 1) / 2.0 - RADIUS_PX
    top = float(max([slack * 1.2, *miss[np.isfinite(miss)]], default=slack * 1.2))
    top = min(top, 4.0 * slack)
    s = loop.state["stats"]
    status = "held" if s.held else "lost"
    return View(
        planes=[screen(image)],
        images=[
            ImagePanel(
                "camera image",
                image,
                "blue: search windows, centred on the "
                "predictions (violet ×) · orange: measured · green: true centre",
            ),
            ImagePanel(
                "dot 0's window, magnified 8x",
                zoom,
                "violet ×: the prediction "
                "(the window's centre) · orange: measured centroid · green: truth",
            ),
        ],  # fmt: skip
        plots=[
            Plot(
                "tracking error against the truth [px] (worst dot)",
                t,
                (
                    ("prediction − truth (the window's miss)", miss, palette.ESTIMATE),
                    ("measured − truth", meas, palette.CURRENT),
                    ("window margin (w − 1)/2 − r", np.full(len(t), slack), palette.ERROR),
                ),
                y_range=(0.0, float(top)),
            ),
            Plot(
                "velocity along the path [px/frame] (dot 0)",
                t,
                (
                    ("true", np.array([r["speed_px"] for r in rows]), palette.GOAL),
                    (
                        "estimated",
                        np.array([r["estimated_speed_px"] for r in rows]),
                        palette.ESTIMATE,
                    ),
                ),  # fmt: skip
            ),
        ],
        readout=readout(loop),
        metric=f"{status}; miss {float(miss[-1]) if len(miss) else 0.0:.2f} px of "
        f"{slack:.1f} px margin",
    )


# --- the server's video: no truth ------------------------------------------------------------
def _video_titles(loop, f) -> list[str]:
    p, feed = loop.params, loop.state["feed"]
    pred = Prediction(p["predictor"])
    frame = f"frame {f.k}" if feed.count is None else f"frame {feed.index(f.k)} of {feed.count}"
    held = " (holds: no command)" if pred == Prediction.COMMANDED else ""
    return [
        f"your video · {frame} · window {p['window_px']} px",
        f"prediction: {pred.label}{held} · t = {f.t:.2f} s · no truth",
    ]


def _restarts(n: int) -> str:
    if n == 0:
        return "the video has not started again yet"
    times = {1: "once", 2: "twice"}.get(n, f"{n} times")
    return f"the video started again {times} (the dots seeded afresh on its first frame)"


def _ignored(p) -> str:
    text = (
        "Ignored with the video (they move and cover the rendered card only): "
        + ", ".join(IGNORED)
        + "."
    )
    if p["predictor"] == Prediction.COMMANDED:
        text += (
            " predictor = commanded: the video's motion is not commanded, so there is no "
            "u for f + τ J u; its windows stay at the last position, as with none."
        )
    return text


def video_readout(loop: SceneLoop) -> str:
    p = loop.params
    s = loop.state["stats"]
    tracking = loop.state["tracking"]
    feed = loop.state["feed"]
    f = tracking.last
    r = tracking.radius_px
    slack = (p["window_px"] - 1) / 2.0 - r
    h, w = feed.size
    what = "camera" if feed.count is None else f"{feed.count} frames, looping"
    lines = [
        f"**Your video** ({what}, {w}×{h} px): **no truth**, so no error against it is "
        "recorded; the error plot shows the innovation, measured − prediction, the miss the "
        "tracker sees of its own window.",
        "",
        f"Search window {p['window_px']} px: a dot of radius ≈ {r:.1f} px (from its area) "
        f"stays inside while the prediction misses it by less than (w − 1)/2 − r = "
        f"**{slack:.1f} px**.",
        "",
        "| dot | state | measured − prediction | v̂ (x, y) [px/frame] |",
        "|---|---|---|---|",
    ]
    innov = innovation_px(f)
    for i, state in enumerate(f.states):
        miss = f"{innov[i]:.2f} px" if np.isfinite(innov[i]) else "—"
        vx, vy = f.velocity[i] * PERIOD
        lines.append(f"| {i} | {state.value} | {miss} | ({vx:+.2f}, {vy:+.2f}) |")
    lines += [
        "",
        f"Frames: {s.frames}; dot-frames measured {s.measured}, unmeasured {s.unmeasured}; "
        f"worst innovation {s.worst_innovation_px:.2f} px; {_restarts(s.restarts)}.",
    ]
    gains = _gains(loop)
    if gains is not None:
        lines.append(f"Gains α = {gains[0]:.3f}, β = {gains[1]:.3f}.")
    lines += ["", _ignored(p)]
    if s.events:
        lines += ["", "Events:"] + [f"- frame {k}: {e}" for k, e in s.events[-6:]]
    return "\n".join(lines)


def draw_video(loop: SceneLoop) -> View:
    p = loop.params
    tracking = loop.state["tracking"]
    f = tracking.last
    states = [s.value for s in f.states]
    image, zoom = _images(loop, _video_titles(loop, f))
    rows = loop.rows[-PLOT_FRAMES:]
    t = np.array([r["t"] for r in rows])
    innov = np.array([r["innovation_px"] for r in rows])
    slack = (p["window_px"] - 1) / 2.0 - tracking.radius_px
    finite = innov[np.isfinite(innov)]
    top = min(float(max([slack * 1.2, *finite], default=slack * 1.2)), 4.0 * max(slack, 1.0))
    tracked = sum(s == "tracking" for s in states)
    return View(
        planes=[screen(image)],
        images=[
            ImagePanel(
                "camera image",
                image,
                "your video (no truth) · blue: search windows, centred on the predictions "
                "(violet ×) · orange: measured",
            ),
            ImagePanel(
                "dot 0's window, magnified 8x",
                zoom,
                "violet ×: the prediction (the window's centre) · orange: measured centroid",
            ),
        ],
        plots=[
            Plot(
                "tracking error against the truth [px]: none, a video has no truth",
                t,
                (
                    ("measured − prediction (the innovation, worst dot)", innov, palette.ESTIMATE),
                    ("window margin (w − 1)/2 − r", np.full(len(t), slack), palette.ERROR),
                ),  # fmt: skip
                y_range=(0.0, max(float(top), 1.0)),
            ),
            Plot(
                "estimated velocity [px/frame] (dot 0; a video has no true velocity)",
                t,
                (
                    ("v̂ x", np.array([r["estimated_vx_px"] for r in rows]), palette.ESTIMATE),
                    ("v̂ y", np.array([r["estimated_vy_px"] for r in rows]), palette.CURRENT),
                ),
            ),
        ],
        readout=video_readout(loop),
        metric=f"video: {tracked}/{len(states)} dots tracked · no truth",
    )
