"""Lesson 6c-prediction: the scene's commanded motion, the loop headless and in the runner's
face, its live parameters, and what the browser is shown."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.course.lesson import LessonLoop, ParamError, get_lesson
from app.imaging.moving_dots import Motion
from app.tracking.observer import TrackState
from app.tracking.predict import CommandedMotion
from lessons.s6c_prediction import scene
from lessons.s6c_prediction.scene import PERIOD, Prediction, Tracking

LESSON = get_lesson("6c-prediction")


def test_the_lesson_is_declared_for_section_VI_C() -> None:
    assert LESSON.section == "VI-C"
    assert 5 <= len(LESSON.steps) <= 8
    assert {c.name for c in LESSON.checks} == {
        "prediction-holds-a-faster-target",
        "velocity-estimates-converge",
        "alpha-beta-lag-is-aT2-over-beta",
        "observer-coasts-through-occlusion",
    }
    assert any("J_{v}" in eq.latex for eq in LESSON.equations)


def test_the_commanded_screw_through_J_v_is_the_image_velocity() -> None:
    """u_t = [T; 0] with T = -Z v pixel / lambda, and J_v (47 negated, in px) maps it back to
    the dots' image velocity, at every dot: a camera moving right sees the card move left."""
    params = LESSON.resolve({"speed_px": 10.0})
    dots = scene.dots_scene(params)
    for t in (0.3, 1.0, 2.2):
        u = scene.commanded_screw(dots, t)
        J = scene.image_jacobian_px(dots.centres(t))
        np.testing.assert_allclose((J @ u).reshape(-1, 2), np.tile(dots.velocity(t), (3, 1)),
                                   rtol=1e-12, atol=1e-9)  # fmt: skip
    u = scene.commanded_screw(dots, 1.0)
    assert dots.velocity(1.0)[0] > 0 > u[0]


def test_a_headless_run_is_one_cycle_and_holds_at_the_default_speed() -> None:
    loop = LESSON.start(LESSON.resolve({"predictor": "alpha-beta"}))
    assert isinstance(loop, LessonLoop)
    cycle = Tracking.period_of(loop.params)
    assert loop.run_steps == math.ceil(cycle / PERIOD)
    loop.run()
    m = loop.metrics()
    assert m["held"] and m["frames"] == loop.run_steps and m["stop_reason"].startswith("done")
    assert m["worst_prediction_error_px"] < 3.0
    trace = loop.trace()
    assert len(trace.t) == loop.run_steps
    assert np.all(trace.columns["tracking"] == 3)


def test_the_view_shows_the_windows_the_zoom_and_plots_the_browser_can_draw() -> None:
    loop = LESSON.start(LESSON.resolve({"predictor": "alpha-beta", "speed_px": 12.0}))
    for _ in range(40):
        loop.step()
    view = loop.view()
    assert [p.name for p in view.images] == ["camera image", "dot 0's window, magnified 8x"]
    assert view.images[0].image_rgb.shape == (480, 640, 3)
    assert view.images[1].image_rgb.shape == (39 * 8, 39 * 8, 3)
    assert len(view.plots) == 2
    for plot in view.plots:
        for _, values, *_ in plot.series:
            assert len(values) == len(plot.x) and np.isfinite(values[0])
    assert "a T²/β" in view.readout and "held so far" in view.readout
    assert view.metric.startswith("held")
    # the window outline is drawn around the prediction: blue pixels near dot 0
    img = view.images[0].image_rgb
    f = loop.state["tracking"].last
    x, y = np.round(f.predicted[0]).astype(int)
    ring = img[y - 16 : y + 17, x - 16 : x + 17].astype(int)
    assert np.any(np.abs(ring - (40, 170, 255)).sum(axis=-1) < 30)


def test_live_parameters_act_on_the_running_loop() -> None:
    loop = LESSON.start(LESSON.resolve({"predictor": "alpha-beta"}))
    for _ in range(5):
        loop.step()
    params = LESSON.resolve({**loop.params, "window_px": 41, "noise": 4.0, "occluder": True,
                             "max_coast": 3})  # fmt: skip
    LESSON.configure(loop, params)
    tracking = loop.state["tracking"]
    assert tracking.tracker.settings.window_px == 41
    assert tracking.scene.noise_std == 4.0 and tracking.scene.occluder is not None
    assert all(o.max_coast == 3 for o in tracking.observers)
    f = tracking.step()
    assert f.windows[0, 2] == 41


def test_unstable_gains_are_refused_with_the_reason() -> None:
    with pytest.raises(ValueError, match="unstable"):
        LESSON.start(LESSON.resolve({"predictor": "alpha-beta", "alpha": 1.5, "beta": 1.2}))
    with pytest.raises(ParamError):
        LESSON.resolve({"window_px": 7})


def test_the_commanded_predictor_needs_no_learning_and_coasts_on_the_command() -> None:
    """f + tau J u misses by the acceleration's a tau^2 / 2 only (here in the turns, a = v^2 /
    (2 turn)), and coasts exactly through an occlusion in the cruise."""
    tracking = Tracking(LESSON.resolve({"predictor": "commanded", "speed_px": 30.0}))
    assert isinstance(tracking.observers[0].predictor, CommandedMotion)
    worst = 0.0
    for _ in range(60):
        f = tracking.step()
        assert all(s == TrackState.TRACKING for s in f.states)
        worst = max(worst, float(np.max(np.linalg.norm(f.predicted - f.truth, axis=1))))
    a = (30.0 / PERIOD) ** 2 / (2 * scene.TURN_PX)
    assert 0.5 * a * PERIOD**2 - 0.05 <= worst <= 0.5 * a * PERIOD**2 + 0.05
    tracking = Tracking(LESSON.resolve({"predictor": "commanded", "occluder": True}))
    coasted, worst = 0, 0.0
    for _ in range(60):
        f = tracking.step()
        for i, s in enumerate(f.states):
            if s == TrackState.COASTING:
                coasted += 1
                worst = max(worst, float(np.linalg.norm(f.predicted[i] - f.truth[i])))
    assert coasted == 15 and worst < 0.01  # three dots, five frames, on the cruise


def test_the_accelerating_motion_gives_the_lag_of_the_readout() -> None:
    loop = LESSON.start(LESSON.resolve({"motion": Motion.ACCELERATING, "speed_px": 16.0,
                                        "predictor": "alpha-beta"}))  # fmt: skip
    for _ in range(60):
        loop.step()
    a, lag, _, n = loop.state["stats"].steady_lag()
    assert a == pytest.approx(400.0) and n > 20
    assert lag == pytest.approx(400.0 * PERIOD**2 / 0.3, rel=0.01)
    assert f"measured **{lag:.3f} px**" in loop.view().readout


def test_every_prediction_choice_builds_and_runs() -> None:
    for kind in Prediction:
        loop = LESSON.start(LESSON.resolve({"predictor": kind, "motion": Motion.SINUSOID}))
        for _ in range(10):
            assert loop.step()
        assert loop.metrics()["held"], kind


# --- images = video (vservo serve --video PATH): the same tracker on frames with no truth ---
DOTS_AT = np.array([[30.0, 30.0], [75.0, 30.0], [52.0, 70.0]])  # [px] in frame 0
MOTION_PX = np.array([2.0, 0.75])  # [px/frame] the dots' known motion
VIDEO_FRAMES = 16
COVERED = (10, 11)  # dot 2 is gone from these frames (an occlusion in the video itself)


def dots_frame(k: int, covered: tuple[int, ...] = COVERED, shape=(120, 160)) -> np.ndarray:
    """8-bit frame k: three dark discs (r = 6 px, exact coverage, 160 grey levels darker)
    at ``DOTS_AT + k MOTION_PX``, dot 2 missing in the ``covered`` frames."""
    from app.imaging.moving_dots import disc_coverage

    img = np.full(shape, 200.0)
    for i, c in enumerate(DOTS_AT + k * MOTION_PX):
        if i == 2 and k in covered:
            continue
        img -= 160.0 * disc_coverage(c, 6.0, (0, 0, shape[1], shape[0]))
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


@pytest.fixture
def served():
    """``set_video(spec)`` as ``vservo serve --video`` does; the setting is reset after."""
    from app.course import frame_feed

    yield lambda spec: frame_feed.set_video(str(spec))
    frame_feed.set_video(None)


@pytest.fixture
def dots_folder(tmp_path):
    import cv2

    for k in range(VIDEO_FRAMES):
        cv2.imwrite(str(tmp_path / f"dots{k:03d}.png"), dots_frame(k))
    return tmp_path


def _by_truth(points: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """The index of the nearest tracked dot to each true one (the seeds come largest first)."""
    return np.array([int(np.argmin(np.linalg.norm(points - t, axis=1))) for t in truth])


def test_the_video_dots_are_tracked_coasted_and_seeded_afresh_where_it_loops(
    served, dots_folder
) -> None:
    """On a folder of 16 frames of three dots moving (2, 0.75) px per frame: the seeds are the
    dots, every measured step is the known motion, alpha-beta learns it, dot 2 is coasted on
    its prediction through the two frames it is gone and re-acquired, and where the folder
    starts again the dots are seeded afresh on frame 0 with fresh filters (the jump is no
    motion). No truth: the errors are NaN, and the view says so."""
    served(dots_folder)
    loop = LESSON.start(LESSON.resolve({"images": "video", "predictor": "alpha-beta"}))
    assert loop.run_steps == VIDEO_FRAMES
    tracking = loop.state["tracking"]
    order = _by_truth(tracking.tracker.centres, DOTS_AT)
    assert sorted(order) == [0, 1, 2]
    np.testing.assert_allclose(tracking.tracker.centres[order], DOTS_AT, atol=0.02)
    previous = tracking.last.measured[order]
    for _ in range(VIDEO_FRAMES - 1):
        assert loop.step()
        f = tracking.last
        truth = DOTS_AT + f.k * MOTION_PX
        m = f.measured[order]
        states = [f.states[i] for i in order]
        if f.k in COVERED:
            assert states[2] == TrackState.COASTING and np.all(np.isnan(m[2]))
            assert np.linalg.norm(f.predicted[order[2]] - truth[2]) < 0.1  # the prediction
        else:
            assert all(s == TrackState.TRACKING for s in states), (f.k, f.reasons)
            np.testing.assert_allclose(m, truth, atol=0.02)
            step = m - previous
            ok = np.all(np.isfinite(step), axis=1)
            np.testing.assert_allclose(step[ok], np.tile(MOTION_PX, (ok.sum(), 1)), atol=0.02)
        previous = m
    np.testing.assert_allclose(f.velocity[order[0]] * PERIOD, MOTION_PX, atol=0.02)
    stats = loop.state["stats"]
    assert stats.reacquired == 1 and stats.gave_up == 0 and stats.restarts == 0
    assert loop.step()  # frame 16 is the folder's frame 0 again
    f = tracking.last
    assert any(e.startswith("the video started again") for e in f.events)
    np.testing.assert_allclose(f.measured[_by_truth(f.measured, DOTS_AT)], DOTS_AT, atol=0.02)
    assert np.all(f.velocity == 0.0)  # the filters start again: the jump is not a velocity
    assert loop.step()
    np.testing.assert_allclose(tracking.last.measured[order], DOTS_AT + MOTION_PX, atol=0.02)
    restarted = [r["restarted"] for r in loop.rows]
    assert restarted == [0.0] * (VIDEO_FRAMES - 1) + [1.0, 0.0]
    assert all(np.isnan(r["prediction_error_px"]) for r in loop.rows)
    m = loop.metrics()
    assert m["truth"] == "none (a video)" and m["restarts"] == 1 and m["dots"] == 3
    view = loop.view()
    assert view.metric == "video: 3/3 dots tracked · no truth"
    assert view.images[0].image_rgb.shape == (120, 160, 3)
    assert "no truth" in view.plots[0].name and view.plots[0].y_range is not None
    assert "no true velocity" in view.plots[1].name
    assert all(np.isfinite(values[0]) for _, values, _ in view.plots[1].series)
    assert "**no truth**" in view.readout and "started again once" in view.readout
    assert "Ignored with the video" in view.readout and "speed_px" in view.readout


def test_the_video_takes_the_live_window_and_commanded_holds_and_says_why(
    served, dots_folder
) -> None:
    served(dots_folder)
    loop = LESSON.start(LESSON.resolve({"images": "video", "predictor": "commanded"}))
    tracking = loop.state["tracking"]
    for _ in range(3):
        last = tracking.last.measured.copy()
        assert loop.step()
        np.testing.assert_allclose(tracking.last.predicted, last)  # no command: it holds
    LESSON.configure(loop, {**loop.params, "window_px": 21, "max_coast": 1})
    assert loop.step()
    assert tracking.last.windows[0, 2] == 21 and tracking.observers[0].max_coast == 1
    assert "no u for f + τ J u" in loop.view().readout
    # the guided steps teach on the rendered scene: none holds (nor raises) on the video
    assert not any(step.done(loop, loop.params) for step in LESSON.steps if step.done)


def test_a_video_file_is_tracked_too(served, tmp_path) -> None:
    """An .mp4 (mp4v) of the same dots, read by OpenCV: all three tracked through it, each
    frame's step the known motion within the codec's 0.15 px."""
    import cv2

    path = tmp_path / "dots.mp4"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 25.0, (160, 120))
    assert writer.isOpened(), "this OpenCV writes no mp4v"
    for k in range(10):
        writer.write(cv2.cvtColor(dots_frame(k, covered=()), cv2.COLOR_GRAY2BGR))
    writer.release()
    served(path)
    loop = LESSON.start(LESSON.resolve({"images": "video", "predictor": "kalman"}))
    tracking = loop.state["tracking"]
    order = _by_truth(tracking.tracker.centres, DOTS_AT)
    for _ in range(9):
        previous = tracking.last.measured[order]
        assert loop.step()
        f = tracking.last
        assert all(s == TrackState.TRACKING for s in f.states), f.reasons
        step = f.measured[order] - previous
        np.testing.assert_allclose(step, np.tile(MOTION_PX, (3, 1)), atol=0.15)
        np.testing.assert_allclose(f.measured[order], DOTS_AT + f.k * MOTION_PX, atol=0.3)


def test_video_without_a_video_or_without_dots_is_refused_in_one_line(served, tmp_path) -> None:
    import cv2

    from app.course.frame_feed import set_video

    set_video(None)
    with pytest.raises(ParamError, match="this server has no video"):
        LESSON.build(LESSON.resolve({"images": "video"}))
    cv2.imwrite(str(tmp_path / "blank.png"), np.full((120, 160), 200, np.uint8))
    served(tmp_path)
    with pytest.raises(ParamError, match=r"^images=video: found 0 of 1 compact dark") as err:
        LESSON.build(LESSON.resolve({"images": "video"}))
    assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="unstable"):  # the gains are checked as on the scene
        LESSON.build(LESSON.resolve({"images": "video", "predictor": "alpha-beta",
                                     "alpha": 1.5, "beta": 1.2}))  # fmt: skip
