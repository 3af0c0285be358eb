"""Slides of a run: the plots drawn by OpenCV as the browser draws them, the frame layout, the
.mp4 of a headless run (frames, size, content) and that recording it leaves the run as it is."""

from __future__ import annotations

import json
import time

import cv2
import numpy as np
import pytest

from app import cli
from app.course import video as course_video
from app.course.lesson import get_lesson
from app.course.scene_loop import SceneLoop
from app.course.video import RunVideo, frame_stride, plots_frame, status_line, view_frame
from app.course.video_worker import VideoWorker
from app.course.view import ImagePanel, Plot, View
from app.imaging import plot_image, unicode_text
from app.imaging.plot_image import draw_plot
from app.imaging.slide import plots_layout, slide_layout
from app.imaging.video_file import CODECS, VideoError, VideoFile, mp4_codec
from app.ui import plots as browser_plots

RED, GREEN = (220, 30, 30), (30, 160, 30)


def _mask(image: np.ndarray, color, tolerance: int = 40) -> np.ndarray:
    return np.all(np.abs(image.astype(int) - np.array(color)) < tolerance, axis=2)


def _drawn(plot: Plot, size=(640, 320)) -> tuple[np.ndarray, object]:
    image = np.full((size[1], size[0], 3), 255, np.uint8)
    axes = draw_plot(image, plot)
    return image, axes


# --- the plots ---------------------------------------------------------------------------
def test_each_series_is_drawn_in_its_colour_where_its_data_is_with_y_up() -> None:
    x = np.linspace(0.0, 10.0, 200)
    plot = Plot("rising and falling", x, (("up", x, RED), ("down", 10.0 - x, GREEN)))
    image, axes = _drawn(plot)
    box = image[axes.top : axes.bottom + 1, axes.left : axes.right + 1]
    red, green = _mask(box, RED), _mask(box, GREEN)
    assert red.sum() > 300 and green.sum() > 300, "both series are drawn"
    rows = np.arange(box.shape[0])[:, None]
    third = box.shape[1] // 3
    mean_row = lambda m: float((rows * m).sum() / m.sum())  # noqa: E731
    # y grows upwards: the rising series is high (small rows) on the right, low on the left
    assert mean_row(red[:, -third:]) < box.shape[0] * 0.3 < mean_row(red[:, :third])
    assert mean_row(green[:, :third]) < box.shape[0] * 0.3 < mean_row(green[:, -third:])
    cols, rows_px = axes.to_px(x[::20], x[::20])  # where the data is, the red line is
    for c, r in zip(cols, rows_px, strict=True):
        patch = image[int(r) - 2 : int(r) + 3, int(c) - 2 : int(c) + 3]
        assert _mask(patch, RED).any(), f"no red at data point ({c:.0f}, {r:.0f})"


def test_a_log_plot_draws_an_exponential_as_a_straight_line() -> None:
    t = np.linspace(0.0, 10.0, 300)
    plot = Plot("e(t)", t, (("e", 300.0 * np.exp(-0.7 * t), RED),), log_y=True)
    image, axes = _drawn(plot)
    assert axes.y_limits == (1e-1, 1e3), "decades around the data, as uPlot"
    box = _mask(image[axes.top : axes.bottom + 1, axes.left : axes.right + 1], RED)
    columns = np.arange(10, box.shape[1] - 10, 25)
    centres = np.array([np.flatnonzero(box[:, c]).mean() for c in columns])
    slope, offset = np.polyfit(columns, centres, 1)
    assert slope > 0, "decaying: the line goes down the image"
    assert np.max(np.abs(centres - (slope * columns + offset))) < 1.5, "a straight line [px]"


def test_missing_values_break_the_line_and_flat_data_is_said() -> None:
    x = np.arange(10.0)
    y = np.where((x > 3) & (x < 7), np.nan, x)
    image, axes = _drawn(Plot("gap", x, (("y", y, RED),)))
    cols, _ = axes.to_px(np.array([5.0]), np.array([0.0]))
    gap = _mask(image[axes.top : axes.bottom + 1, int(cols[0]) - 2 : int(cols[0]) + 3], RED)
    assert not gap.any(), "no line across the missing samples"
    _, flat_axes = _drawn(Plot("flat", x, (("zero", np.zeros(10)),)))
    assert flat_axes.y_limits == (-1.0, 1.0), "a range around the one value, as the browser"


def test_a_previous_run_is_drawn_faded_and_dashed_under_the_series() -> None:
    x = np.linspace(0.0, 10.0, 200)
    now = Plot("with ghost", x, (("e", x, RED),))
    ghost = Plot("with ghost", x, (("e", x, RED),), ghost_series=(("e", 10.0 - x, RED),))
    faded = tuple(round(c + plot_image.GHOST_FADE * (255 - c)) for c in RED)

    def top_left(plot):  # x < 4, y > 6: where only the ghost (y = 10 - x) passes
        image, axes = _drawn(plot)
        (c0, c1), (r0, r1) = axes.to_px(np.array([0.0, 4.0]), np.array([10.0, 6.0]))
        return image[int(r0) : int(r1), int(c0) + 3 : int(c1)].astype(int)

    pink = lambda im: (im[..., 0] - im[..., 1] > 30) & (im[..., 0] - im[..., 2] > 30)  # noqa: E731
    assert not pink(top_left(now)).any(), "without a ghost, nothing red there"
    region = top_left(ghost)
    assert pink(region).sum() > 100, "the ghost is drawn there"
    darkest = region[pink(region)].min(axis=0)
    assert np.all(np.abs(darkest - faded) < 12), "in its series' colour faded toward white"
    assert 0.3 < pink(region).any(axis=0).mean() < 0.9, "dashed: gaps along the ghost's line"


def test_the_colours_are_the_browsers() -> None:
    assert plot_image.SERIES_COLORS == browser_plots.COLORS
    assert plot_image.GHOST_FADE == browser_plots.GHOST_FADE
    assert plot_image.GHOST_DASH == browser_plots.GHOST_DASH
    assert plot_image.GHOST_LABEL == browser_plots.GHOST_LABEL
    plot = Plot("p", np.arange(3.0), (("a", np.zeros(3)), ("b", np.ones(3), (1, 2, 3))))
    assert plot_image.series_colors(plot.series) == [(214, 39, 40), (1, 2, 3)]


def _forget_the_font() -> None:
    for cached in (unicode_text.font, unicode_text._has_glyph, unicode_text._drawable):
        cached.cache_clear()
    unicode_text.text_width.cache_clear()


def test_symbols_are_drawn_and_written_in_ascii_without_a_font_that_has_them(monkeypatch):
    def drawn(text):
        image = np.zeros((40, 80), np.uint8)
        unicode_text.draw_text(image, text, (4, 30), 255, 24)
        return image

    assert not np.array_equal(drawn("‖ω‖"), drawn("???")), "this machine's font has them"
    monkeypatch.setattr(unicode_text, "FONT_FILES", ())
    _forget_the_font()
    try:
        assert unicode_text._drawable("‖f‖ ω µm") == "||f|| w µm", "OpenCV's own font: ASCII"
    finally:
        monkeypatch.undo()
        _forget_the_font()


def test_wrap_keeps_lines_in_the_width() -> None:
    text = "the six columns of J as image velocity fields (top: T, bottom: Ω); arrows: motion"
    lines = unicode_text.wrap(text, 300, 15, max_lines=2)
    assert len(lines) == 2 and lines[-1].endswith("…")
    assert all(unicode_text.text_width(line, 15) <= 300 for line in lines)


# --- the frame ---------------------------------------------------------------------------
def test_the_layout_has_a_box_per_image_and_plot_in_codec_friendly_sizes() -> None:
    one = slide_layout(1, 3)
    four = slide_layout(4, 4)
    alone = plots_layout(3)
    for layout in (one, four, alone, slide_layout(0, 1)):
        w, h = layout.size_px
        assert w % 16 == 0 and h % 16 == 0
        for x, y, bw, bh in layout.image_boxes + layout.plot_boxes:
            assert x >= 0 and y >= 0 and x + bw <= w and y + bh <= h
    assert len(one.image_boxes) == 1 and len(one.plot_boxes) == 3
    assert len({(x, y) for x, y, *_ in four.image_boxes}) == 4, "four images, none overlapping"
    assert not alone.image_boxes and len(alone.plot_boxes) == 3


def test_a_frame_shows_the_views_images_and_plots() -> None:
    x = np.linspace(0.0, 1.0, 50)
    image = np.zeros((480, 640, 3), np.uint8)
    image[:] = (10, 200, 240)
    view = View(
        plots=[Plot("p", x, (("a", x, RED),))],
        images=[ImagePanel("cam", image)],
    )
    layout = slide_layout(1, 1)
    frame = view_frame(view, layout, "title", "status")
    assert frame.shape == (layout.size_px[1], layout.size_px[0], 3)
    x0, y0, *_ = layout.image_boxes[0]
    assert tuple(frame[y0 + 240, x0 + 320]) == (10, 200, 240), "the image, unscaled, in its box"
    px, py, pw, ph = layout.plot_boxes[0]
    assert _mask(frame[py : py + ph, px : px + pw], RED).sum() > 100, "the plot in its box"
    with pytest.raises(ValueError, match="no plots"):
        plots_frame(View(), "t", "s")


# --- the video ---------------------------------------------------------------------------
def test_the_codec_is_found_and_a_bad_path_or_frame_is_refused(tmp_path) -> None:
    assert mp4_codec() in CODECS
    with pytest.raises(VideoError, match="cannot write"):
        VideoFile(tmp_path / "missing" / "v.mp4", (64, 48), 10)
    with VideoFile(tmp_path / "v.mp4", (64, 48), 10) as video, pytest.raises(ValueError):
        video.write(np.zeros((10, 10, 3), np.uint8))


def _read_all(path) -> tuple[int, list[np.ndarray], tuple[int, int]]:
    capture = cv2.VideoCapture(str(path))
    assert capture.isOpened()
    count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
    size = (int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)), int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT)))
    frames = []
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        frames.append(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))
    capture.release()
    return count, frames, size


@pytest.mark.parametrize(
    ("lesson_id", "values", "every"),
    [
        ("5d-resolved-rate", {"robot": "ideal"}, 40),  # 328 samples: the end comes after 320
        ("2b-velocity", {}, 1),  # ended "done" after its last step: the end replaces it
    ],
)
def test_a_run_video_has_the_start_a_frame_per_stride_and_the_end(
    tmp_path, lesson_id, values, every
) -> None:
    lesson = get_lesson(lesson_id)
    params = lesson.resolve(values)
    loop = lesson.start(params)
    path = tmp_path / "run.mp4"
    recording = RunVideo(loop, path, "title", every=every)
    with recording.watching(loop):
        loop.run()
    summary = recording.finish(loop)
    n = loop.k
    expected = n // every + 1 + (1 if n % every else 0)  # k = 0, every, ...; then the end
    assert summary.frames == expected
    count, frames, size = _read_all(path)
    assert count == len(frames) == expected
    assert size == summary.size_px == recording.slides.layout.size_px
    end = view_frame(loop.view(), recording.slides.layout, "title", status_line(loop, loop.view()))
    assert np.abs(frames[-1].astype(int) - end).mean() < 6, "the last frame is the end"
    assert np.abs(frames[0].astype(int) - end).mean() > np.abs(frames[-1].astype(int) - end).mean()


def test_recording_a_run_leaves_its_numbers_as_they_are(tmp_path) -> None:
    for lesson_id in ("5d-resolved-rate", "5f-ibvs-vs-pbvs"):  # two kinds of loop
        lesson = get_lesson(lesson_id)
        params = lesson.resolve()
        plain = lesson.start(params)
        plain.run()
        watched = lesson.start(params)
        recording = RunVideo(watched, tmp_path / f"{lesson_id}.mp4", "t", every=100)
        with recording.watching(watched):
            watched.run()
        recording.finish(watched)
        same = json.dumps(plain.metrics(), default=str)
        assert same == json.dumps(watched.metrics(), default=str)
        a, b = plain.trace(), watched.trace()
        assert a.t.tolist() == b.t.tolist()
        for name in a.columns:
            np.testing.assert_array_equal(a.columns[name], b.columns[name])
        assert "step" not in vars(watched), "the step is the loop's own again"


def test_a_sweep_takes_a_frame_per_point_that_arrives(tmp_path) -> None:
    """A loop that reports ``progress`` (a sweep): a frame when a point arrives, not per step."""

    def advance(loop, dt):
        loop.progress = ((loop.k + 1) // 3, 3)  # a point every third step

    def draw(loop):
        done = loop.progress[0]
        return View(plots=[Plot("points", np.arange(done + 2.0), (("p", np.arange(done + 2.0)),))])

    loop = SceneLoop({}, draw, advance, run_steps=9)
    loop.progress = (0, 3)
    recording = RunVideo(loop, tmp_path / "sweep.mp4", "sweep")
    with recording.watching(loop):
        loop.run()
    summary = recording.finish(loop)
    assert summary.frames == 4, "the start and three points (the last one is the end)"
    assert summary.fps == course_video.SWEEP_FPS and "point of the sweep" in summary.taken
    assert _read_all(tmp_path / "sweep.mp4")[0] == 4


def test_a_long_run_takes_a_frame_every_few_samples(monkeypatch) -> None:
    lesson = get_lesson("5d-resolved-rate")
    params = lesson.resolve({"robot": "ideal"})
    loop = lesson.start(params)
    assert frame_stride(lesson, params, loop) == 1, "328 samples: one frame each"
    monkeypatch.setattr(course_video, "MAX_FRAMES", 50)
    assert frame_stride(lesson, params, loop) == 7, "counted: 328 samples in at most 50 frames"
    assert loop.k == 0, "the count is another run's"


def test_the_cli_knows_the_frame_limit() -> None:
    assert cli.MAX_FRAMES == course_video.MAX_FRAMES


def test_the_video_process_writes_what_it_is_sent_and_says_what_failed(tmp_path) -> None:
    x = np.linspace(0.0, 1.0, 20)
    views = [View(plots=[Plot("p", x, (("a", x * k),))]) for k in (1.0, 2.0, 3.0)]
    worker = VideoWorker(tmp_path / "w.mp4", 10.0)
    for view in views:
        deadline = time.monotonic() + 60
        while not worker.idle(0.05) and time.monotonic() < deadline:
            pass
        worker.send(view, "status", "title")
    worker.close()
    assert worker.error == "" and worker.frames == 3
    assert worker.size_px == slide_layout(0, 1).size_px and worker.codec == mp4_codec()
    count, _, size = _read_all(tmp_path / "w.mp4")
    assert count == 3 and size == worker.size_px

    broken = VideoWorker(tmp_path / "missing" / "w.mp4", 10.0)
    for view in views[:2]:  # the file is opened with the second frame (the layout's)
        deadline = time.monotonic() + 60
        while not broken.idle(0.05) and not broken.error and time.monotonic() < deadline:
            pass
        if not broken.error:
            broken.send(view, "status", "title")
    broken.close()
    assert "cannot write a video" in broken.error
