"""Lesson 6d: the opening's images (exact truth), the four methods, the lesson's run and view."""

from __future__ import annotations

import numpy as np
import pytest

from app.core.feature_params import Ellipse
from app.course.lesson import get_lesson
from app.imaging.opening_scene import SIZE, OpeningConditions, OpeningScene, _coverage, opening_at
from app.tracking.opening_methods import Method, _distance_to, make_methods

LESSON = get_lesson("6d-choosing-a-tracker")


@pytest.mark.parametrize("t", [0.0, 1.3, 7.9])
def test_the_opening_covers_exactly_its_area(t) -> None:
    e = opening_at(t)
    cover, (rows, cols) = _coverage(e, SIZE)
    # 6 x 6 samples on each of ~200 boundary pixels: each off by up to 1/72 px^2
    assert abs(cover.sum() - np.pi * e.a * e.b) < 0.2
    assert cover.min() >= 0.0 and cover.max() <= 1.0
    y, x = np.mgrid[rows, cols]
    centroid = np.array([(x * cover).sum(), (y * cover).sum()]) / cover.sum()
    assert np.abs(centroid - e.centre).max() < 0.005


def test_the_conditions_change_what_they_say() -> None:
    scene = OpeningScene()
    steady = scene.image(1.0, OpeningConditions())
    lit = scene.image(1.0, OpeningConditions(light_swing=1.0))
    gain, offset = scene.light(1.0, OpeningConditions(light_swing=1.0))
    assert np.allclose(lit, np.clip(np.rint(gain * steady + offset), 0, 255), atol=1.0)
    cluttered = scene.image(1.0, OpeningConditions(clutter=0.5))
    inside = scene.truth(1.0, OpeningConditions()).centre.astype(int)
    assert cluttered[inside[1], inside[0]] == steady[inside[1], inside[0]]  # the opening
    assert cluttered[5:40, 5:40].std() > 5.0 and steady[5:40, 5:40].std() == 0.0
    barred = OpeningConditions(occluder_speed_px_s=100.0)
    assert scene.occluder_x(0.0, barred) < 0 < scene.occluder_x(2.0, barred)


def test_the_distance_to_an_ellipse_is_right_near_it() -> None:
    e = Ellipse(np.array([50.0, 40.0]), 30.0, 18.0, 0.4)
    on = e.boundary(12)
    normal_out = on - e.centre
    normal_out /= np.linalg.norm(normal_out, axis=1, keepdims=True)
    assert np.allclose(_distance_to(e, on), 0.0, atol=1e-12)
    near = _distance_to(e, on + 0.5 * normal_out)  # radial, not normal: within a few %
    assert np.all(near > 0.3) and np.all(near < 0.55)


def test_every_method_starts_and_a_bad_start_is_said() -> None:
    scene = OpeningScene()
    image = scene.image(0.0, OpeningConditions())
    methods = make_methods(image, scene.truth(0.0, OpeningConditions()))
    assert set(methods) == set(Method) and not any(isinstance(m, str) for m in methods.values())
    nowhere = Ellipse(np.array([20.0, 20.0]), 30.0, 20.0, 0.0)
    blank = make_methods(np.full((240, 320), 150.0), nowhere)
    assert isinstance(blank[Method.MOMENTS], str) and isinstance(blank[Method.EDGES_ELLIPSE], str)


def test_the_headless_run_reports_each_method() -> None:
    loop = LESSON.build(LESSON.resolve({"light_swing": 1.0}))
    for _ in range(40):
        loop.step()
    m = loop.metrics()
    assert m["frames"] == 40 and m["moments_max_error_px"] < 0.1
    assert m["ssd-first-image_lost_at_frame"] != ""
    view = loop.view()
    assert [p.name for p in view.images] == ["camera image: four trackers", "the centre magnified"]
    assert view.planes and len(view.plots[0].series) == 4
    assert "lost at frame" in view.readout and "tracking" in view.readout


def test_live_parameters_act_on_the_next_frame() -> None:
    loop = LESSON.build(LESSON.defaults())
    loop.step()
    LESSON.configure(loop, LESSON.resolve({"clutter": 0.5, "coast_samples": 7}))
    run = loop.state["run"]
    assert run.conditions.clutter == 0.5 and run.coast_samples == 7
    loop.step()
    assert loop.rows[-1]["t"] > loop.rows[0]["t"]


@pytest.fixture
def opening_video(tmp_path):
    """A folder of 12 frames of the rendered opening, and the server's --video set to it."""
    import cv2

    from app.course import frame_feed

    scene = OpeningScene()
    for k in range(12):
        image = scene.image(0.04 * k, OpeningConditions())
        cv2.imwrite(str(tmp_path / f"frame{k:03d}.png"), image.astype(np.uint8))
    frame_feed.set_video(str(tmp_path))
    yield scene
    frame_feed.set_video(None)


def test_the_four_methods_run_on_the_servers_video(opening_video) -> None:
    loop = LESSON.build(LESSON.resolve({"images": "video"}))
    for _ in range(8):
        loop.step()
    run = loop.state["run"]
    truth = opening_video.truth(0.04 * 8, OpeningConditions()).centre
    for method in (Method.MOMENTS, Method.SSD_NORMALISED, Method.EDGES_ELLIPSE):
        est = run.last.estimates[method]
        assert est.ok and np.abs(est.centre - truth).max() < 0.1, method
    assert np.isnan(run.errors[Method.MOMENTS]).all()  # no truth: no error recorded
    view = loop.view()
    assert "Your video: there is no truth" in view.readout and "tracking" in view.metric
    for _ in range(5):  # past the last frame: the video starts again, and so do the methods
        loop.step()
    assert run.last.estimates[Method.MOMENTS].ok and run.k == 13


def test_the_video_without_a_server_video_is_refused() -> None:
    from app.course import frame_feed
    from app.course.lesson import ParamError

    frame_feed.set_video(None)
    with pytest.raises(ParamError, match="--video"):
        LESSON.build(LESSON.resolve({"images": "video"}))
