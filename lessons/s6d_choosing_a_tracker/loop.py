"""Lesson 6d's loop: one frame per tick, the four methods on it (app.course.runs.opening)."""

from __future__ import annotations

import math

import numpy as np

from app.course.frame_feed import open_feed
from app.course.runs.opening import OpeningRun
from app.course.scene_loop import SceneLoop
from app.course.views.opening_trackers import draw_opening_run
from app.imaging.opening_scene import OpeningConditions
from app.tracking.opening_methods import Method

PERIOD = 0.04  # [s] 25 frames a second
RUN_FRAMES = 250  # a headless run: 10 s


def conditions(params) -> OpeningConditions:
    return OpeningConditions(
        light_swing=params["light_swing"],
        clutter=params["clutter"],
        contrast=params["contrast"],
        noise=params["noise"],
        occluder_speed_px_s=params["occluder_speed_px_s"],
        speed=params["speed"],
    )


def new_run(params, methods=tuple(Method), feed=None) -> OpeningRun:
    return OpeningRun(conditions(params), params["selection_offset_px"], params["coast_samples"],
                      PERIOD, methods, params["seed"], feed)  # fmt: skip


def build(params) -> SceneLoop:
    loop = SceneLoop(params, draw, advance, PERIOD, run_steps=RUN_FRAMES, metrics=metrics)
    feed = open_feed(params)  # None: the rendered scene
    loop.state["feed"] = feed  # kept in the state: dropped (and closed) with the loop
    loop.state["run"] = new_run(params, feed=feed)
    return loop


def configure(loop: SceneLoop, params) -> None:
    """Live: the conditions and the observer act on the next frame."""
    loop.params = dict(params)
    run: OpeningRun = loop.state["run"]
    run.conditions = conditions(params)
    run.coast_samples = int(params["coast_samples"])


def advance(loop: SceneLoop, dt: float) -> None:
    run: OpeningRun = loop.state["run"]
    frame = run.step()
    row = {f"error_{m.value}_px": run.errors[m][-1] for m in run.methods}
    gain, _ = run.scene.light(frame.t, run.conditions)
    loop.record(**row, light_gain=gain, predicted=float(frame.coasting))


def metrics(loop: SceneLoop) -> dict:
    run: OpeningRun = loop.state["run"]
    out = {"frames": run.k}
    for m in run.methods:
        s = run.error_summary(m)
        out[f"{m.value}_max_error_px"] = s["max_px"]
        out[f"{m.value}_lost_at_frame"] = s["lost_at"] if s["lost_at"] is not None else ""
    out["observer_predicted_frames"] = run.coasted
    out["observer_reacquired"] = run.reacquired
    return out


def draw(loop: SceneLoop):
    run: OpeningRun = loop.state["run"]
    t = np.array([row["t"] for row in loop.rows]) if loop.rows else np.zeros(0)
    return draw_opening_run(run, t, readout(run))


def readout(run: OpeningRun) -> str:
    """A table: each method's error now, its worst, and whether (and why) it lost the opening."""
    if run.feed is not None:
        return video_readout(run)
    lines = ["| method | error now | worst | status |", "|---|---|---|---|"]
    for m in run.methods:
        s = run.error_summary(m)
        now = run.errors[m][-1] if run.errors[m] else math.nan
        status = "tracking" if s["lost_at"] is None else f"lost at frame {s['lost_at']}"
        lines.append(f"| {m.label} | {_px(now)} | {_px(s['max_px'])} | {status} |")
    if run.coast_samples > 0:
        lines.append(f"\nobserver (method 1): {run.coasted} frames predicted, "
                     f"{run.reacquired} re-acquisitions")  # fmt: skip
    return "\n".join(lines)


def video_readout(run: OpeningRun) -> str:
    """On the server's video: each method's centre, and whether it still has the opening."""
    lines = [
        "Your video: there is no truth, so each method's centre is shown instead of its "
        "error. light_swing, clutter, contrast, noise, speed and the occluder act on the "
        "rendered scene only.",
        "",
        "| method | centre [px] | status |",
        "|---|---|---|",
    ]
    f = run.last
    for m in run.methods:
        est = f.estimates[m] if f is not None else None
        centre = f"({est.centre[0]:.2f}, {est.centre[1]:.2f})" if est and est.ok else "–"
        lost = run.lost.get(m)
        status = "tracking" if lost is None else f"lost at frame {lost[0]}"
        lines.append(f"| {m.label} | {centre} | {status} |")
    return "\n".join(lines)


def _px(value: float) -> str:
    return f"{value:.3f} px" if np.isfinite(value) else "–"
