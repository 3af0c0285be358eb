"""Lesson 6b's loop: one frame per tick (render, track, compare with the truth), recorded.

With ``images = video`` (``vservo serve --video PATH``, :mod:`app.course.frame_feed`) the
frames are the video's (:class:`~lessons.s6b_ssd_tracking.video.VideoTracking`): no truth, so
the errors are NaN, and a lost window ends the run with its reason (Reset starts a new run on
the video's first frame, a camera's latest).
"""

from __future__ import annotations

import math

import numpy as np

from app.course.feed_loop import position
from app.course.frame_feed import open_feed
from app.course.scene_loop import SceneLoop
from lessons.s6b_ssd_tracking.scene import PERIOD, Tracking
from lessons.s6b_ssd_tracking.video import VideoTracking
from lessons.s6b_ssd_tracking.view import draw

RUN_S = 6.0  # [s] a headless run: two periods of the default light
HISTORY = 2000  # frames kept for the plots and the steps


def build(params) -> SceneLoop:
    loop = SceneLoop(params, draw, advance, PERIOD, run_steps=int(round(RUN_S / PERIOD)),
                     metrics=metrics)  # fmt: skip
    feed = open_feed(params)  # None: the rendered scene; ParamError: the server has no video
    loop.state["feed"] = feed  # kept in the state (and in the tracking): closed with the loop
    loop.state["tracking"] = Tracking(params) if feed is None else VideoTracking(params, feed)
    loop.state["history"] = []
    if feed is None:
        loop.meta["truth"] = "the rendered texture's warp (lessons/s6b_ssd_tracking/scene.py)"
    else:
        loop.meta["truth"] = "none: " + feed.describe()
    return loop


def configure(loop: SceneLoop, params) -> None:
    """Live parameters act at the next frame (a tracker's change starts it on the truth; on a
    video, where the window is)."""
    loop.state["tracking"].configure(params)  # first: it may refuse them (ValueError)
    loop.params = dict(params)


def frame_row(f) -> dict:
    """What one frame records: the error against the truth (NaN when lost; always NaN on a
    video: no truth), the tracked centre (NaN when lost), the residual, the work done, the
    fraction of the window's pixels robust weights rejected (0 without them) and the light
    (NaN on a video)."""
    r = f.result
    truth = f.truth is not None
    err = r.centre - f.truth if r.ok and truth else np.full(2, math.nan)
    centre = r.centre if r.ok else np.full(2, math.nan)
    a, b = f.light[:2] if f.light is not None else (math.nan, math.nan)
    linear_error = math.nan
    if r.ok and truth:
        linear_error = float(np.abs(r.linear - f.truth_linear).max())
    return {
        "k": f.k,
        "error_px": (float(np.hypot(*err)) if truth else math.nan) if r.ok else math.inf,
        "error_x_px": float(err[0]),
        "error_y_px": float(err[1]),
        "linear_error": linear_error,
        "centre_x_px": float(centre[0]),
        "centre_y_px": float(centre[1]),
        "residual": float(r.residual),
        "lost": bool(not r.ok),
        "restarted": bool(not truth and f.reseeded),  # a video began again here
        "evaluated": int(r.evaluated),
        "iterations": int(r.iterations),
        "rejected": float(r.rejected),  # robust weights: the fraction of pixels rejected
        "contrast_a": a,
        "brightness_b": b,
    }


def advance(loop: SceneLoop, dt: float) -> None:
    """The next frame and its record row; on a video, a lost window ends the run."""
    tracking = loop.state["tracking"]
    f = tracking.step()
    row = frame_row(f)
    history = loop.state["history"]
    history.append(row)
    if len(history) > HISTORY:
        del history[: HISTORY // 4]
    loop.record(**{n: (math.nan if math.isinf(v) else v) for n, v in row.items() if n != "k"})
    if tracking.video and not f.result.ok:
        where = position_text(loop, f.k)
        loop.stop(f"the window was lost at {where} (t = {loop.t:.2f} s): {f.result.reason}")


def position_text(loop: SceneLoop, k: int) -> str:
    """Where tick ``k`` is: "frame 12 of 250" of a video, "frame 12" of the rendered scene."""
    feed = loop.state["feed"]
    return f"frame {k}" if feed is None else position(feed, k)


def metrics(loop: SceneLoop) -> dict:
    """What ``vservo run`` prints: the run's figures since the settings last changed (on a
    video, no error: no truth)."""
    tracking = loop.state["tracking"]
    rows = [r for r in loop.state["history"] if r["k"] > tracking.since]
    out = {"frames": tracking.k, "losses": tracking.losses}
    if tracking.video:
        out["restarts"] = tracking.restarts
    tracked = [r for r in rows if not r["lost"]]
    if tracked:
        if not tracking.video:
            errors = [r["error_px"] for r in tracked]
            out.update(mean_error_px=float(np.mean(errors)), max_error_px=float(np.max(errors)))
        out["mean_residual"] = float(np.mean([r["residual"] for r in tracked]))
    if rows:
        out.update(mean_evaluated=float(np.mean([r["evaluated"] for r in rows])),
                   mean_iterations=float(np.mean([r["iterations"] for r in rows])))  # fmt: skip
    return out
