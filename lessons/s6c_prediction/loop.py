"""Lesson 6c's loop: one frame per tick (render, predict, track, observe), recorded.

With ``images = video`` (``vservo serve --video PATH``, :mod:`app.course.frame_feed`) the
frames are the server's video instead (:mod:`.video`): the dots are seeded on its first frame,
tracked with the chosen predictor and window, and seeded afresh where a file starts again;
there is no truth, so the errors against it are recorded as NaN and the innovation (measured
- predicted) is recorded instead. The feed is kept in ``loop.state["feed"]`` (and in the
tracking there), so that it closes with the loop.
"""

from __future__ import annotations

import math

import numpy as np

from app.course.frame_feed import open_feed
from app.course.scene_loop import SceneLoop
from lessons.s6c_prediction.scene import PERIOD, Stats, Tracking
from lessons.s6c_prediction.video import (
    CAMERA_RUN_STEPS,
    FeedStats,
    VideoTracking,
    innovation_px,
)
from lessons.s6c_prediction.view import draw


def _run_steps(params) -> int:
    """A headless run: one whole cycle of the motion (there and back)."""
    tracking_period = Tracking.period_of(params)
    return int(math.ceil(tracking_period / PERIOD))


def build(params) -> SceneLoop:
    feed = open_feed(params)  # None: the rendered scene; ParamError: no video
    steps = _run_steps(params) if feed is None else (feed.count or CAMERA_RUN_STEPS)
    loop = SceneLoop(params, draw, advance, PERIOD, run_steps=steps, metrics=metrics)
    loop.state["feed"] = feed  # kept in the state: it closes with the loop
    if feed is None:
        loop.state["tracking"] = Tracking(params)
        loop.state["stats"] = Stats()
    else:
        loop.state["tracking"] = VideoTracking(params, feed)  # ParamError: no dots in it
        loop.state["stats"] = FeedStats()
        loop.meta["truth"] = "none: the server's video"
    loop.state["history"] = []  # the frames, for the plots
    return loop


def configure(loop: SceneLoop, params) -> None:
    """Live parameters act at the next frame."""
    loop.params = dict(params)
    loop.state["tracking"].configure(params)


def advance(loop: SceneLoop, dt: float) -> None:
    """The next frame, its statistics and its record row."""
    tracking = loop.state["tracking"]
    f = tracking.step()
    history = loop.state["history"]
    history.append(f)
    if len(history) > 2000:
        del history[:500]
    if loop.state["feed"] is not None:
        loop.state["stats"].add(f)
        innov = innovation_px(f)
        loop.record(
            prediction_error_px=math.nan,  # no truth
            measurement_error_px=math.nan,
            innovation_px=float(np.nanmax(innov)) if np.isfinite(innov).any() else math.nan,
            estimated_vx_px=float(f.velocity[0, 0]) * PERIOD,
            estimated_vy_px=float(f.velocity[0, 1]) * PERIOD,
            tracking=float(sum(s.value == "tracking" for s in f.states)),
            restarted=float(any(e.startswith("the video started again") for e in f.events)),
        )
        return
    d = tracking.scene.unit_direction
    loop.state["stats"].add(f, d)
    miss = np.linalg.norm(f.predicted - f.truth, axis=1)
    meas = np.linalg.norm(f.measured - f.truth, axis=1)
    loop.record(
        prediction_error_px=float(np.max(miss)),
        measurement_error_px=float(np.nanmax(meas)) if np.isfinite(meas).any() else math.nan,
        speed_px=float(f.true_velocity @ d) * PERIOD,
        estimated_speed_px=float(f.velocity[0] @ d) * PERIOD,
        tracking=float(sum(s.value == "tracking" for s in f.states)),
        occluded=float(f.occluded.any()),
    )


def metrics(loop: SceneLoop) -> dict:
    """What ``vservo run`` prints."""
    if loop.state["feed"] is not None:
        v: FeedStats = loop.state["stats"]
        return {
            "frames": v.frames,
            "dots": len(loop.state["tracking"].observers),
            "truth": "none (a video)",
            "dot_frames_measured": v.measured,
            "dot_frames_unmeasured": v.unmeasured,
            "worst_innovation_px": v.worst_innovation_px,
            "restarts": v.restarts,
            "reacquired": v.reacquired,
            "gave_up": v.gave_up,
        }
    s: Stats = loop.state["stats"]
    a, lag, lag_update, n = s.steady_lag()
    out = {
        "frames": s.frames,
        "held": s.held,
        "first_loss": s.first_loss[1] if s.first_loss else "",
        "worst_prediction_error_px": s.worst_prediction_px,
        "reacquired": s.reacquired,
        "gave_up": s.gave_up,
    }
    if n:
        out.update(steady_accel_px_s2=a, steady_lag_px=lag, steady_update_lag_px=lag_update)
    if s.cruise_velocity_px:
        out["cruise_velocity_error_px_per_frame"] = s.cruise_velocity_px[-1]
    return out
