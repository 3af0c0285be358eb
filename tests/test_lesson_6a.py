"""Lesson 6a-edge-tracking: the scene's truth, the loop, live changes, what the view shows."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from app.course.lesson import get_lesson
from app.imaging.edge_images import HalfPlane, region_coverage
from lessons.s6a_edge_tracking import scene
from lessons.s6a_edge_tracking.loop import column

LESSON = get_lesson("6a-edge-tracking")


def test_the_truth_is_the_rendered_bars_top_edge() -> None:
    """The edge's line (rho, theta) is the boundary the renderer draws: the image's grey
    level crosses the middle between bar and background there, and the normal points from
    the bar (dark) to the background (light)."""
    for phase in (0.0, 2.3, 7.1):
        bar = scene.pose(phase)
        n, rho = bar.normal(), bar.edge_rho_px
        mid = bar.edge_midpoint()
        assert abs(n @ mid - rho) < 1e-9
        cover = region_coverage(scene.SHAPE, [HalfPlane(rho, bar.edge_theta_rad)])
        image = scene.render(bar, noise=0.0, blur_px=0.0, rng=np.random.default_rng(0))
        x, y = np.round(mid + 5 * n).astype(int)  # 5 px out: background
        assert image[y, x] == scene.BACKGROUND_GREY and cover[y, x] == 1.0
        x, y = np.round(mid - 5 * n).astype(int)  # 5 px in: the bar
        assert image[y, x] == scene.BAR_GREY


def test_the_default_run_tracks_and_records_against_the_truth() -> None:
    loop = LESSON.build(LESSON.defaults())
    view = loop.view()  # before any frame: the camera image and the plots, no window yet
    assert view.images[0].image_rgb.shape == (480, 640, 3) and len(view.plots) == 2
    for _ in range(30):
        assert loop.step()
    off, ang = column(loop, "offset_err_px"), column(loop, "angle_err_deg")
    assert len(off) == 30 and np.abs(off).max() < 0.1 and np.abs(ang).max() < 1.0
    view = loop.view()
    assert [p.name for p in view.plots] == [
        "edge offset error [px]", "orientation error [deg]", "aggregate curves",
    ]  # fmt: skip
    window = view.images[1].image_rgb
    assert window.dtype == np.uint8 and window.shape[1] == 43 * (480 // 43)
    assert "offset error" in view.metric and "φ = α" in view.readout
    curves = view.plots[2]
    assert len(curves.x) == 23 and all(np.all(np.isfinite(v)) for _, v, _ in curves.series)
    m = loop.metrics()
    assert m["frames_tracked"] == 30 and m["offset_err_px_max"] < 0.1
    trace = loop.trace()
    assert trace.meta["params"]["sites"] == 1


def test_a_window_setting_changed_live_remakes_the_tracker_where_it_is() -> None:
    loop = LESSON.build(LESSON.defaults())
    for _ in range(10):
        loop.step()
    centre = loop.state["tracker"].centre.copy()
    LESSON.configure(loop, {**loop.params, "sites": 5, "mask_size_px": 9})
    tracker = loop.state["tracker"]
    assert tracker.n_sites == 5 and tracker.window.h == 4
    np.testing.assert_allclose(tracker.centre, centre)
    assert tracker.length_px == pytest.approx(100.0)
    for _ in range(10):
        assert loop.step()
    assert np.abs(column(loop, "offset_err_px", 10)).max() < 0.1
    assert np.all(column(loop, "sites_used", 10) == 5)
    with pytest.raises(ValueError, match="odd"):
        LESSON.configure(loop, {**loop.params, "mask_size_px": 8})
    assert loop.params["mask_size_px"] == 9  # the old value stays


def test_a_lost_edge_ends_the_run_and_says_why() -> None:
    loop = LESSON.start(LESSON.resolve({"range_px": 2, "speed": 4.0}))
    while loop.step():
        assert loop.k < 200, "the edge should escape a 2 px range at 3 px per frame"
    assert loop.stop_reason.startswith("the edge was lost at t = ")
    assert "beyond the +/-2 px search range" in loop.stop_reason
    assert "lost" in loop.view().metric
    assert math.isnan(column(loop, "offset_err_px")[-1])


def test_the_headless_run_reports_its_errors() -> None:
    loop = LESSON.start(LESSON.resolve({"sites": 6}))
    loop.run_steps = 40
    m = loop.run().metrics()
    assert m["frames"] == 40 and m["offset_err_px_max"] < 0.1 and m["angle_err_deg_max"] < 0.2
    assert m["stop_reason"].startswith("done")


@pytest.fixture
def bar_folder(tmp_path):
    """A folder of 12 rendered frames of the moving bar (PNG), as a student's video would
    be; the server's video is reset afterwards."""
    from app.course.frame_feed import set_video

    rng = np.random.default_rng(3)
    for k in range(12):
        image = scene.render(scene.pose(0.1 * k), noise=2.0, blur_px=0.5, rng=rng)
        cv2.imwrite(str(tmp_path / f"frame{k:03d}.png"), image)
    set_video(str(tmp_path))
    yield tmp_path
    set_video(None)


def test_the_video_of_the_server_is_tracked_without_a_truth(bar_folder) -> None:
    """images = video: the tracker starts on the strongest straight edge near the centre of
    the first frame and follows it; the errors are NaN (no truth) and the view says so."""
    loop = LESSON.start(LESSON.resolve({"images": "video", "sites": 4}))
    for _ in range(12):
        assert loop.step(), loop.stop_reason
    assert np.all(column(loop, "ok") == 1.0) and np.all(np.isnan(column(loop, "offset_err_px")))
    assert np.all(column(loop, "sites_used") == 4)
    view = loop.view()
    assert "no truth" in view.metric and view.images[0].image_rgb.shape == (480, 640, 3)
    assert all(not np.isfinite(v).any() for _, v, _ in view.plots[0].series[:1])


def test_video_without_a_video_is_refused_in_one_line() -> None:
    from app.course.frame_feed import set_video
    from app.course.lesson import ParamError

    set_video(None)
    with pytest.raises(ParamError, match="this server has no video"):
        LESSON.build(LESSON.resolve({"images": "video"}))


JUMP_PX = 8.0  # [px] the bar's step across its edge per frame of the looping folder


@pytest.fixture
def looping_folder(tmp_path):
    """3 frames of the bar stepping 8 px across its edge: when the folder starts again the
    edge jumps back 16 px, beyond the +/-10 px search range. The setting is reset after."""
    from app.course.frame_feed import set_video

    rng = np.random.default_rng(5)
    bar0 = scene.pose(0.0)
    for k in range(3):
        bar = scene.BarPose(bar0.centre + JUMP_PX * k * bar0.normal(), bar0.angle_rad)
        image = scene.render(bar, noise=2.0, blur_px=0.5, rng=rng)
        cv2.imwrite(str(tmp_path / f"loop{k}.png"), image)
    set_video(str(tmp_path))
    yield tmp_path
    set_video(None)


def _lines(loop, ticks: int) -> list:
    out = []
    for _ in range(ticks):
        if not loop.step():
            break
        out.append(loop.state["frame"][2].ends.copy())
    return out


def test_a_looping_video_starts_the_tracker_afresh_where_it_begins_again(
    looping_folder, monkeypatch
) -> None:
    """Frames 3, 6 and 9 are the folder's frame 0 again: the tracker starts afresh on each
    (recorded as restarted), so its line there is frame 0's, not a track across the 16 px
    jump back. Tracked across it instead, the line is lost or lands elsewhere."""
    loop = LESSON.start(LESSON.resolve({"images": "video", "sites": 4}))
    lines = _lines(loop, 10)
    assert len(lines) == 10 and not loop.stopped, loop.stop_reason
    assert list(column(loop, "restarted")) == [0, 0, 0, 1, 0, 0, 1, 0, 0, 1]
    assert loop.state["restarts"] == 3 and np.all(column(loop, "ok") == 1.0)
    for k in (3, 6, 9):  # the same start on the same frame: the same line, and after it
        np.testing.assert_allclose(lines[k], lines[0], atol=1e-9)
    np.testing.assert_allclose(lines[4], lines[1], atol=1e-9)
    assert "started again 3 times" in loop.view().readout

    from app.course.frame_feed import Feed

    monkeypatch.setattr(Feed, "restarts", lambda self, k: False)
    loop = LESSON.start(LESSON.resolve({"images": "video", "sites": 4}))
    across = _lines(loop, 4)
    moved = len(across) < 4 or float(np.abs(across[3] - lines[0]).max()) > 1.0
    assert moved, "tracked across the jump, the line should not be frame 0's"
