"""Lesson 6a's loop: each tick renders the next frame of the moving bar, tracks its top edge
in it, and records the tracker's error against the exact truth. With ``images = video``
(``vservo serve --video PATH``, :mod:`app.course.frame_feed`) the frames are the video's
instead, the tracker starts on the strongest straight edge near the centre of the first one
(:func:`app.tracking.auto_init.edge_segment`), and there is no truth (the errors are NaN).
Where a file starts again (:meth:`app.course.frame_feed.Feed.restarts`) the jump from its
last frame to its first is no motion: the tracker starts afresh on that frame, as on the
first one (recorded as ``restarted``; ``restarts`` in the state counts them).

State: ``frame`` (the last tracked image, the bar then, the tracker's result; at the start
the first image and no result), ``next`` (the image and bar to track at the next tick),
``tracker``, ``phase`` [s] of the motion (it runs at ``speed`` times the clock), ``rng`` (the
seeded image noise). Changing a window or fit setting re-makes the tracker where it is
(its centre and angle, on the last image); changing the image's settings re-renders the next
frame. A lost edge ends the run and says why.
"""

from __future__ import annotations

import math

import numpy as np

from app.course.frame_feed import open_feed
from app.course.lesson import ParamError
from app.course.scene_loop import SceneLoop
from app.tracking.auto_init import edge_segment
from app.tracking.edges import EdgeSegmentTracker, EdgeSettings
from lessons.s6a_edge_tracking import scene
from lessons.s6a_edge_tracking.scene import errors, middle, segment_px
from lessons.s6a_edge_tracking.view import draw

RUN_STEPS = 250  # a headless run: 10 s of frames
IMAGE_KEYS = ("noise", "blur_px", "distractor", "distractor_offset_px", "distractor_length_px")


def settings(params) -> EdgeSettings:
    """The tracker's settings from the lesson's parameters (ValueError if not allowed)."""
    return EdgeSettings(
        window_length_px=int(params["window_length_px"]),
        mask_size_px=int(params["mask_size_px"]),
        range_px=int(params["range_px"]),
        alpha_deg=float(params["alpha_deg"]),
        sites=int(params["sites"]),
        fit=params["fit"],
        min_sites=min(3, int(params["sites"])),
    )


def _render(loop: SceneLoop, bar: scene.BarPose) -> np.ndarray:
    p = loop.params
    strip = None
    if p["distractor"]:
        strip = (p["distractor_offset_px"], p["distractor_length_px"], segment_px(p))
    return scene.render(bar, noise=p["noise"], blur_px=p["blur_px"], rng=loop.state["rng"],
                        distractor=strip)  # fmt: skip


def _start_on_video(image: np.ndarray, params) -> EdgeSegmentTracker:
    """The tracker on the strongest straight edge near the centre of a video's frame;
    :class:`ParamError` (one line) if there is none."""
    length = segment_px(params)
    try:
        ends = edge_segment(image, length_px=length, min_length_px=min(40.0, length),
                            settings=settings(params))  # fmt: skip
        return EdgeSegmentTracker(image, ends, settings(params))
    except ValueError as err:
        raise ParamError(f"images=video: {err}") from None


def build(params) -> SceneLoop:
    loop = SceneLoop(params, draw, advance, scene.PERIOD, run_steps=RUN_STEPS, metrics=metrics)
    loop.state.update(phase=0.0, rng=np.random.default_rng(int(params["seed"])), restarts=0)
    feed = open_feed(params)  # None: the rendered scene; ParamError: no video
    loop.state["feed"] = feed  # kept in the state: it closes with the loop
    if feed is None:
        bar = scene.pose(0.0)
        image = _render(loop, bar)
        ends = scene.segment_ends(bar, segment_px(params))
        loop.state["tracker"] = EdgeSegmentTracker(image, ends, settings(params))
    else:
        bar, image = None, feed.frame(0)
        loop.state["tracker"] = _start_on_video(image, params)
    loop.state["next"] = (image, bar)
    loop.state["frame"] = (image, bar, None)
    loop.state["settings"] = settings(params)
    loop.meta["truth"] = "the top edge of the rendered bar (lessons/s6a_edge_tracking/scene.py)"
    return loop


def configure(loop: SceneLoop, params) -> None:
    """Live: a new window or fit setting re-makes the tracker where it is; a new image
    setting re-renders the next frame."""
    old = dict(loop.params)
    new_settings = settings(params)  # ValueError: the runner keeps the old values
    loop.params = dict(params)
    if new_settings != loop.state["settings"]:
        tracker: EdgeSegmentTracker = loop.state["tracker"]
        image = loop.state["frame"][0]
        length = segment_px(params)
        t = tracker.direction  # keeps the ends' order (left to right)
        ends = np.array([tracker.centre - 0.5 * length * t, tracker.centre + 0.5 * length * t])
        try:
            loop.state["tracker"] = EdgeSegmentTracker(image, ends, new_settings)
        except ValueError:
            loop.params = old
            raise
        loop.state["settings"] = new_settings
    video = loop.state["feed"] is not None
    if not video and any(old.get(k) != params[k] for k in (*IMAGE_KEYS, "sites",
                                                            "window_length_px")):  # fmt: skip
        bar = loop.state["next"][1]
        loop.state["next"] = (_render(loop, bar), bar)


def advance(loop: SceneLoop, dt: float) -> None:
    """Track the pending frame, record, then move the bar on and render the next frame (on
    a video: read it; where the video starts again, start the tracker afresh on it)."""
    image, bar = loop.state["next"]
    feed = loop.state["feed"]
    restarted = feed is not None and feed.restarts(loop.k)
    if restarted:
        try:
            loop.state["tracker"] = _start_on_video(image, loop.params)
            loop.state["restarts"] += 1
        except ParamError:  # the first frame had an edge when the run began: not expected
            restarted = False  # tracked on across the jump
    result = loop.state["tracker"].update(image)
    loop.state["frame"] = (image, bar, result)
    offset, angle, ends = errors(result, bar)
    site = result.windows[middle(result)]
    fit = site.fit
    rejected = sum(1 for w in result.windows if w.found and not w.inlier)
    missing = sum(1 for w in result.windows if not w.found)
    loop.record(
        offset_err_px=offset,
        angle_err_deg=angle,
        end_err_px=ends,
        sites_used=result.sites,
        sites_rejected=rejected,
        sites_missing=missing,
        ok=float(result.ok),
        window_m_minus=fit.peaks[0],
        window_m0=fit.peaks[1],
        window_m_plus=fit.peaks[2],
        window_offset_px=fit.offset_px,
        window_dtheta_deg=math.degrees(fit.dtheta_rad),
        window_contrast=fit.contrast,
        noise=loop.params["noise"],
        speed=loop.params["speed"],
        restarted=float(restarted),
    )
    if not result.ok:
        loop.stop(f"the edge was lost at t = {loop.t:.2f} s: {result.reason}")
        return
    if feed is not None:
        loop.state["next"] = (feed.frame(loop.k + 1), None)
        return
    loop.state["phase"] += loop.params["speed"] * dt
    bar = scene.pose(loop.state["phase"])
    loop.state["next"] = (_render(loop, bar), bar)


def column(loop: SceneLoop, name: str, last: int | None = None) -> np.ndarray:
    """A recorded column (the last ``last`` rows), NaN where a row lacks it."""
    rows = loop.rows if last is None else loop.rows[-last:]
    return np.array([r.get(name, math.nan) for r in rows], dtype=float)


def metrics(loop: SceneLoop) -> dict:
    """The run's errors against the truth: worst and rms offset [px] and angle [deg]."""
    off, ang = column(loop, "offset_err_px"), column(loop, "angle_err_deg")
    ok = np.isfinite(off)
    out = {"frames": len(loop.rows), "frames_tracked": int(ok.sum())}
    if ok.any():
        out.update(
            offset_err_px_max=float(np.abs(off[ok]).max()),
            offset_err_px_rms=float(np.sqrt(np.mean(off[ok] ** 2))),
            angle_err_deg_max=float(np.abs(ang[ok]).max()),
            angle_err_deg_rms=float(np.sqrt(np.mean(ang[ok] ** 2))),
        )
    return out
