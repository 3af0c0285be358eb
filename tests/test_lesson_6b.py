"""Lesson 6b (area-based tracking, VI-B): its scene (path, light, exact truth), its loop and
view, a tracker's change and a lost window, as the browser and a headless run see them; and
the same on the server's video (``images = video``: a folder of frames and an .mp4 made
here, of a texture shifted by known amounts)."""

from __future__ import annotations

import functools
import gc
import math
import weakref

import cv2
import numpy as np
import pytest

from app.course import feed_loop, frame_feed
from app.course.lesson import ParamError, get_lesson
from app.course.views.ssd_tracking import (
    residual_colours,
    weight_image,
    window_corners,
    window_strip,
)
from app.imaging import palette
from app.imaging.texture_images import Texture
from lessons.s6b_ssd_tracking import scene
from tests.walk_steps import uplot_draws_nothing

LESSON = get_lesson("6b-ssd-tracking")


def test_the_path_moves_by_exactly_the_speed_and_closes_its_square() -> None:
    path = scene.Path()
    points = [path.advance(2.0).copy() for _ in range(4 * 24)]
    steps = np.diff([np.zeros(2), *points], axis=0)
    assert np.allclose(np.hypot(*steps.T), 2.0) and np.allclose(points[-1], 0.0)
    assert np.allclose(points[23], (48.0, 0.0)) and np.allclose(points[47], (48.0, 48.0))


def test_the_light_starts_as_the_template_saw_it_and_peaks_at_half_its_period() -> None:
    p = LESSON.resolve({"brightness": 20.0, "contrast": 1.3, "light_period_s": 2.0})
    assert scene.light(0.0, p) == (1.0, 0.0, 0.0)
    a, b, s = scene.light(1.0, p)
    assert math.isclose(a, 1.3) and math.isclose(b, 20.0) and math.isclose(s, 1.0)


def test_frames_are_the_texture_at_the_true_warp() -> None:
    p = LESSON.resolve({"noise": 0.0, "motion": "turn"})
    c, A = scene.warp((3.0, -2.0), 1.3, p["motion"])
    img = scene.render(7, c, A, p).astype(float)
    offset = c - A @ scene.start_centre()
    x, y = np.meshgrid(np.arange(0, 256, 9), np.arange(0, 192, 7))
    exact = scene.texture().at(x, y, offset, A)
    assert np.abs(img[y, x] - exact).max() <= 0.5 + 1e-3  # 8-bit rounding only
    # the texture point at the start centre in frame 0 is at c in this frame
    assert math.isclose(
        scene.texture().at(*c, offset, A), scene.texture().at(*scene.start_centre())
    )


def test_the_loop_tracks_shows_and_records() -> None:
    loop = LESSON.build(LESSON.defaults())
    view = loop.view()  # before any frame: the template
    assert [panel.name for panel in view.images] == ["camera image", "template, window, residual"]
    for _ in range(12):
        assert loop.step()
    view = loop.view()
    camera, strip = (panel.image_rgb for panel in view.images)
    assert camera.dtype == np.uint8 and camera.shape[2] == 3 and camera.shape[1] == 512
    assert strip.dtype == np.uint8 and strip.shape[2] == 3
    assert len(view.plots) == 3 and all(len(p.x) == 12 for p in view.plots)
    assert "mean error" in view.readout and view.metric.startswith("error")
    m = loop.metrics()
    assert m["frames"] == 12 and m["losses"] == 0 and m["max_error_px"] < 0.05
    trace = loop.trace()
    assert {"error_px", "residual", "evaluated", "iterations", "lost"} <= set(trace.columns)


def test_a_change_of_the_trackers_settings_starts_it_on_the_truth() -> None:
    loop = LESSON.build(LESSON.defaults())
    for _ in range(5):
        loop.step()
    LESSON.configure(loop, LESSON.resolve({"search": "discrete", "subpixel": False,
                                           "speed": 2.0}))  # fmt: skip
    tracking = loop.state["tracking"]
    assert tracking.since == 5 and np.allclose(tracking.tracker.centre, tracking.truth[0])
    for _ in range(8):
        loop.step()
    rows = loop.state["history"][-8:]
    assert all(r["error_px"] == 0.0 and r["evaluated"] == 289 for r in rows)


def test_a_lost_window_is_shown_counted_and_put_back_on_the_truth() -> None:
    loop = LESSON.build(LESSON.resolve({"iterations": 1, "speed": 3.0}))
    for _ in range(20):
        loop.step()
    tracking = loop.state["tracking"]
    assert tracking.losses > 0
    lost = [r for r in loop.state["history"] if r["lost"]]
    assert lost and all(math.isinf(r["error_px"]) for r in lost)
    for _ in range(40):  # on to a frame where it was lost
        if not tracking.last.result.ok:
            break
        loop.step()
    view = loop.view()
    assert "lost" in view.readout and "lost" in view.metric
    assert np.allclose(tracking.tracker.centre, tracking.truth[0])


def test_a_headless_run_takes_two_light_periods() -> None:
    loop = LESSON.run(brightness=10.0, normalise="zncc")
    assert loop.k == 150 and loop.stop_reason.startswith("done")
    assert loop.metrics()["max_error_px"] < 0.05


def test_the_drawings() -> None:
    corners = window_corners((10.0, 20.0), np.eye(2), (4, 6))
    assert np.allclose(corners[0], (7.0, 18.0)) and np.allclose(corners[2], (13.0, 22.0))
    rgb = residual_colours(np.array([[0.0, 1.0, -1.0, 3.0]]))
    assert rgb[0].tolist() == [[255, 255, 255], [255, 0, 0], [0, 0, 255], [255, 0, 0]]
    strip = window_strip(np.zeros((32, 32)), None, None)
    assert strip.shape[0] > 128 and strip.shape[1] > 3 * 128


@pytest.mark.parametrize("name", ["search", "levels", "normalise", "speed", "brightness"])
def test_the_parameters_the_brief_asks_for_are_live(name) -> None:
    assert LESSON.param(name).live


def test_settings_the_tracker_refuses_change_nothing() -> None:
    loop = LESSON.build(LESSON.defaults())
    loop.step()
    bad = LESSON.resolve({"search": "discrete", "model": "affine"})
    with pytest.raises(ValueError, match="translations only"):
        LESSON.configure(loop, bad)
    assert loop.params["model"] == "translation" and loop.state["tracking"].params["search"] == (
        "continuous"
    )
    assert loop.step()


def test_the_cover_is_a_flat_patch_moving_with_the_window() -> None:
    p = LESSON.resolve({"noise": 0.0, "cover_fraction": 0.25, "cover_grey": 40.0})
    c, A = scene.warp((3.0, 2.0), 0.5, p["motion"])
    img = scene.render(5, c, A, p)
    x0, y0 = int(round(c[0] - 16.0)), int(round(c[1] - 16.0))
    assert np.all(img[y0 : y0 + 32, x0 : x0 + 8] == 40)  # the left quarter of the window
    assert not np.any(img[y0 : y0 + 32, x0 + 9 : x0 + 32] == 40)
    stripe = LESSON.resolve({**p, "cover_at": "stripe"})
    x, y, w, h = scene.cover_rect(c, stripe)
    assert np.isclose(x + w / 2.0, c[0]) and (w, h) == (8.0, 32.0)
    first = scene.render(0, c, A, p)  # never on the template's image
    assert not np.all(first[y0 : y0 + 32, x0 : x0 + 8] == 40)
    assert scene.cover_rect(c, LESSON.defaults()) is None


def test_robust_weights_are_shown_recorded_and_live() -> None:
    loop = LESSON.build(LESSON.resolve({"cover_fraction": 0.3}))
    for _ in range(4):
        loop.step()
    assert all(r["lost"] for r in loop.state["history"])  # plain SSD: lost at every frame
    assert "covers 30 %" in loop.view().readout
    LESSON.configure(loop, LESSON.resolve({"cover_fraction": 0.3, "robust": "tukey"}))
    assert loop.state["tracking"].tracker.settings.robust == "tukey"
    for _ in range(10):
        loop.step()
    rows = loop.state["history"][-10:]
    assert not any(r["lost"] for r in rows) and max(r["error_px"] for r in rows) < 0.05
    assert all(abs(r["rejected"] - 0.3) < 0.05 for r in rows)
    view = loop.view()
    assert "of the window's pixels rejected" in view.readout and "Tukey" in view.readout
    strip = view.images[1].image_rgb
    plain = window_strip(np.zeros((32, 32)), np.zeros((32, 32)), np.zeros((32, 32)))
    assert strip.shape[1] > plain.shape[1]  # a fourth panel: the weights
    assert "fraction rejected (robust)" in [s[0] for s in view.plots[1].series]
    assert "rejected" in loop.trace().columns
    for name in ("robust", "cover_fraction", "cover_at", "cover_grey"):
        assert LESSON.param(name).live
    with pytest.raises(ValueError, match="weights the continuous fit"):
        LESSON.configure(loop, LESSON.resolve({"robust": "tukey", "search": "discrete"}))


def test_the_weights_panel() -> None:
    w = np.ones((31, 31))
    w[:, :10] = 0.0  # the 2 x 2 masks' cells: one row and column fewer than the pixels
    grey = weight_image(w, (32, 32))
    assert grey.shape == (32, 32) and grey[0, 0] == 0.0 and grey[-1, -1] == 255.0
    strip = window_strip(np.zeros((32, 32)), None, None, show_weights=True)
    assert strip.shape[1] > window_strip(np.zeros((32, 32)), None, None).shape[1]


# --- on the server's video (images = video) -------------------------------------------------
VIDEO_SHAPE = (120, 160)  # (h, w) [px] of the frames made here
SHIFT_PX = np.array([0.7, 0.4])  # the texture moves by this much each frame (x, y) [px]
FRAMES = 10
VIDEO = {"images": "video"}


@functools.cache
def shifted(k: int, seed: int = scene.SEED) -> np.ndarray:
    """Frame k: the lesson's texture (or the one of ``seed``) moved by k SHIFT_PX, 8 bits."""
    texture = scene.texture() if seed == scene.SEED else Texture.random(seed)
    return scene.quantise(texture.render(VIDEO_SHAPE, k * SHIFT_PX))


@pytest.fixture(autouse=True)
def no_video():
    """Every test starts and ends with a server that has no video (a process-wide setting)."""
    frame_feed.set_video(None)
    yield
    frame_feed.set_video(None)


@pytest.fixture
def folder(tmp_path):
    """The server's video: a folder of FRAMES PNGs of the shifted texture."""
    for k in range(FRAMES):
        cv2.imwrite(str(tmp_path / f"frame{k:03d}.png"), shifted(k))
    frame_feed.set_video(str(tmp_path))
    return tmp_path


def motion(loop) -> np.ndarray:
    """The tracked window's centre from where it started [px]."""
    tracking = loop.state["tracking"]
    return tracking.last.result.centre - tracking.origin


def test_a_folder_of_frames_is_tracked_without_a_truth(folder) -> None:
    loop = LESSON.start(LESSON.resolve({**VIDEO, "speed": 5.0, "noise": 9.0}))
    first = loop.view()
    assert first.metric.startswith("template taken") and "no truth" in first.metric
    assert "most trackable 32 x 32 px patch" in first.readout
    for name in ("`speed`", "`noise`", "`brightness`", "`contrast`", "`light_period_s`",
                 "`cover_fraction`"):  # fmt: skip
        assert name in first.readout  # said to be ignored
    for k in range(1, FRAMES):
        assert loop.step(), loop.stop_reason
        assert np.abs(motion(loop) - k * SHIFT_PX).max() < 0.03  # 8-bit frames, no noise
    trace = loop.trace()
    assert np.all(np.isnan(trace.columns["error_px"]))  # no truth, no error
    assert np.all(np.isfinite(trace.columns["centre_x_px"])) and not trace.columns["lost"].any()
    view = loop.view()
    camera, strip = (panel.image_rgb for panel in view.images)
    assert camera.shape[1] == 640 and strip.dtype == np.uint8  # 160 px shown 4 times
    assert not np.all(camera == palette.GOAL, axis=2).any()  # no true window drawn
    assert "no truth" in view.metric and "frame 9 of 10" in view.readout
    moved, residual, _ = view.plots
    assert "no error against the truth" in moved.name and "light" not in residual.name
    assert np.allclose(moved.series[0][1][-1], 9 * SHIFT_PX[0], atol=0.03)
    assert not any(uplot_draws_nothing(p) for p in view.plots)
    m = loop.metrics()
    assert m["frames"] == 9 and m["losses"] == 0 and "max_error_px" not in m
    assert not any(step.done(loop, loop.params) for step in LESSON.steps)  # they need a truth


def test_where_the_video_begins_again_the_tracker_starts_afresh(folder) -> None:
    loop = LESSON.start(LESSON.resolve(VIDEO))
    for _ in range(FRAMES + 3):
        assert loop.step(), loop.stop_reason
        if loop.k == FRAMES:  # the first frame again: a new start, not a jump of 6 px
            assert np.array_equal(motion(loop), (0.0, 0.0))
    tracking = loop.state["tracking"]
    assert tracking.restarts == 1 and tracking.losses == 0
    assert np.abs(motion(loop) - 3 * SHIFT_PX).max() < 0.03
    assert loop.trace().columns["restarted"].tolist().index(1.0) == FRAMES - 1
    assert "began again 1 time" in loop.view().readout


def test_a_video_file_is_tracked(tmp_path) -> None:
    path = tmp_path / "clip.mp4"
    h, w = VIDEO_SHAPE
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 25.0, (w, h), True)
    assert writer.isOpened(), "this OpenCV writes no mp4v"
    for k in range(FRAMES):
        writer.write(cv2.cvtColor(shifted(k), cv2.COLOR_GRAY2BGR))
    writer.release()
    frame_feed.set_video(str(path))
    loop = LESSON.start(LESSON.resolve({**VIDEO, "levels": 2}))
    for k in range(1, FRAMES):
        assert loop.step(), loop.stop_reason
        assert np.abs(motion(loop) - k * SHIFT_PX).max() < 0.2  # mp4v's losses: about 0.1 px
    assert "video " in loop.view().readout and "clip.mp4" in loop.meta["truth"]


def test_a_lost_window_stops_the_run_and_reset_starts_again(tmp_path) -> None:
    for k in range(6):  # frame 4 shows another texture: nothing matches there
        cv2.imwrite(str(tmp_path / f"f{k}.png"), shifted(k, 11 if k == 4 else scene.SEED))
    frame_feed.set_video(str(tmp_path))
    loop = LESSON.start(LESSON.resolve(VIDEO))
    while loop.step():
        pass
    assert loop.k == 4 and loop.stop_reason.startswith("the window was lost at frame 4 of 6")
    assert "residual" in loop.stop_reason
    view = loop.view()
    assert "**Lost**" in view.readout and view.metric.startswith("lost: residual")
    assert not any(uplot_draws_nothing(p) for p in view.plots)  # a lost last frame is NaN
    loop.reset()  # a new run, on the first frame
    assert loop.k == 0 and not loop.stopped and loop.state["tracking"].losses == 0
    assert loop.step() and np.abs(motion(loop) - SHIFT_PX).max() < 0.03


def test_a_tracker_change_on_a_video_starts_where_the_window_is(folder) -> None:
    loop = LESSON.start(LESSON.resolve(VIDEO))
    for _ in range(4):
        loop.step()
    tracking = loop.state["tracking"]
    with pytest.raises(ValueError, match="translations only"):
        LESSON.configure(loop, LESSON.resolve({**VIDEO, "search": "discrete", "model": "affine"}))
    assert tracking.template_k == 0 and loop.params["search"] == "continuous"
    centre = tracking.tracker.centre.copy()
    LESSON.configure(loop, LESSON.resolve({**VIDEO, "window": 24, "search": "discrete"}))
    assert tracking.template_k == 4 and np.array_equal(tracking.tracker.centre, centre)
    assert tracking.tracker.shape == (24, 24)
    for k in range(5, FRAMES):
        assert loop.step(), loop.stop_reason
        assert np.abs(motion(loop) - k * SHIFT_PX).max() < 0.1  # discrete, sub-pixel
    assert "settings changed there" in loop.view().readout


def test_video_without_a_video_is_refused_in_one_line() -> None:
    with pytest.raises(ParamError, match="this server has no video"):
        LESSON.build(LESSON.resolve(VIDEO))


def test_a_video_with_nothing_to_track_is_refused_in_one_line(tmp_path) -> None:
    for k in range(2):
        cv2.imwrite(str(tmp_path / f"f{k}.png"), np.full(VIDEO_SHAPE, 90, np.uint8))
    frame_feed.set_video(str(tmp_path))
    with pytest.raises(ParamError, match="images=video: no 32x32 px window with texture"):
        LESSON.build(LESSON.resolve(VIDEO))


def test_the_feed_closes_with_its_loop_and_checks_stay_on_the_rendered_scene(folder) -> None:
    loop = LESSON.start(LESSON.resolve(VIDEO))
    assert loop.state["tracking"].feed is loop.state["feed"]
    feed = weakref.ref(loop.state["feed"])  # nothing but the loop's state holds it
    loop.step()
    loop.view()
    del loop
    gc.collect()
    assert feed() is None  # dropped with the loop, and so closed (its finalizer)
    assert not LESSON.build(LESSON.defaults()).state["tracking"].video  # what checks build


def test_the_feed_loop_helpers(folder) -> None:
    feed = frame_feed.open_feed(VIDEO)
    assert feed_loop.position(feed, 13) == "frame 3 of 10"
    assert feed_loop.next_frame(feed, 10)[1] and not feed_loop.next_frame(feed, 9)[1]
    assert feed_loop.display_scale((192, 256)) == 2 and feed_loop.display_scale((540, 960)) == 1
    assert feed_loop.ignored_note(["noise"]) == (
        "With the video, `noise` is ignored: they shape the rendered scene."
    )
    with pytest.raises(ParamError, match="images=video: nothing here"):
        feed_loop.start_frame(feed, lambda image: (_ for _ in ()).throw(ValueError("nothing here")))
    assert feed.closed
