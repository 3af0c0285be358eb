"""The images of lessons 6a-6d from ``vservo serve --video`` (app/course/frame_feed.py): the
process-wide choice, a loop's feed on a video file, an image folder, a pattern and a (fake)
camera, frame k with wrap-around, the one-line errors, the feed closed when its loop is
discarded (dropped, reset, replaced by the runner), and no parameter that can name a path."""

from __future__ import annotations

import gc
import time

import cv2
import numpy as np
import pytest

from app.course import frame_feed
from app.course.frame_feed import IMAGES_PARAM, Feed, Images, open_feed, set_video, video_spec
from app.course.lesson import KINDS, Lesson, ParamError, all_lessons
from app.course.runner import LessonRunner
from app.course.scene_loop import SceneLoop
from app.tracking import frames as frames_mod
from app.tracking.frames import FrameSource, VideoFrames

SIZE = (24, 32)  # (h, w) [px]
N = 6  # frames written


@pytest.fixture(autouse=True)
def no_video():
    """Every test starts and ends with a server that has no video."""
    set_video(None)
    yield
    set_video(None)


def numbered(k: int, size=SIZE) -> np.ndarray:
    """A uint8 grey frame whose value is 20 k + 10."""
    return np.full(size, 20 * k + 10, np.uint8)


def write_video(path, n: int = N, size=SIZE) -> None:
    h, w = size
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), 25.0, (w, h), True)
    assert writer.isOpened(), "this OpenCV writes no FFV1 into .avi"
    for k in range(n):
        writer.write(cv2.cvtColor(numbered(k, size), cv2.COLOR_GRAY2BGR))
    writer.release()


def write_folder(folder, n: int = N, size=SIZE, start: int = 1) -> None:
    folder.mkdir(exist_ok=True)
    for k in range(n):
        cv2.imwrite(str(folder / f"img.{k + start:04d}.png"), numbered(k, size))


VIDEO = {"images": Images.VIDEO}


def values(feed: Feed, frames: range) -> list[float]:
    return [float(feed.frame(k)[0, 0]) for k in frames]


# --- the choice ----------------------------------------------------------------------------
def test_the_images_parameter_is_a_choice_of_exactly_two_values_and_takes_no_path() -> None:
    assert IMAGES_PARAM.kind == "choice" and not IMAGES_PARAM.live
    assert IMAGES_PARAM.choice_values == ("rendered", "video")
    assert IMAGES_PARAM.default == Images.RENDERED
    assert IMAGES_PARAM.parse("video") == Images.VIDEO
    assert IMAGES_PARAM.choice_from_label("your video (serve --video)") == Images.VIDEO
    for text in ("/etc/passwd", "0", "clip.mp4", "seq/img.%04d.png"):
        with pytest.raises(ParamError):
            IMAGES_PARAM.parse(text)
        with pytest.raises(ParamError):
            IMAGES_PARAM.validate(text)


def test_no_lesson_parameter_can_carry_a_path() -> None:
    """Nothing typed in the browser opens a file or a device: a lesson's parameters are
    numbers, booleans, poses (numbers) and choices; the only choice about images is this
    one, with its two values."""
    for lesson in all_lessons().values():
        for param in lesson.params:
            assert param.kind in KINDS and param.kind != "text", (lesson.id, param.name)
            if param.name == "images":
                assert param.choice_values == ("rendered", "video"), lesson.id


def test_rendered_needs_no_video_and_video_needs_one_said_in_one_line() -> None:
    assert open_feed({}) is None and open_feed({"images": "rendered"}) is None
    assert video_spec() is None
    with pytest.raises(ParamError) as err:
        open_feed(VIDEO)
    message = str(err.value)
    assert "\n" not in message and "vservo serve --video PATH" in message


def test_set_video_checks_the_path_and_a_bad_one_changes_nothing(tmp_path) -> None:
    write_video(tmp_path / "clip.avi")
    described = set_video(str(tmp_path / "clip.avi"))
    assert described.startswith("video ") and f"{N} frames" in described
    assert video_spec() == str(tmp_path / "clip.avi")
    with pytest.raises(ValueError, match="no such file or directory") as err:
        set_video(str(tmp_path / "missing.mp4"))
    assert "\n" not in str(err.value)
    assert video_spec() == str(tmp_path / "clip.avi")  # unchanged
    assert set_video("  ") is None and video_spec() is None  # blank: no video


def test_a_video_that_went_away_is_a_param_error(tmp_path) -> None:
    write_folder(tmp_path / "seq")
    set_video(str(tmp_path / "seq"))
    for p in (tmp_path / "seq").iterdir():
        p.unlink()
    with pytest.raises(ParamError, match="images=video: frames: no image files") as err:
        open_feed(VIDEO)
    assert "\n" not in str(err.value)


# --- the frames ----------------------------------------------------------------------------
def test_a_video_file_gives_frame_k_mod_count(tmp_path) -> None:
    write_video(tmp_path / "clip.avi")
    set_video(str(tmp_path / "clip.avi"))
    feed = open_feed(VIDEO)
    assert isinstance(feed, Feed) and isinstance(feed, FrameSource)
    assert feed.kind == "video" and feed.count == N and feed.size == SIZE and feed.scale == 1.0
    expected = [20.0 * (k % N) + 10.0 for k in range(2 * N + 3)]
    assert values(feed, range(2 * N + 3)) == expected  # FFV1 is lossless: exact
    assert feed.frame(0).dtype == np.float64 and feed.raw(1).shape == (*SIZE, 3)
    assert feed.index(N + 2) == 2
    assert [k for k in range(3 * N) if feed.restarts(k)] == [N, 2 * N]
    feed.close()


def test_an_image_folder_and_a_pattern_give_their_frames_in_order_and_wrap(tmp_path) -> None:
    write_folder(tmp_path / "seq")
    expected = [20.0 * (k % N) + 10.0 for k in range(N + 4)]
    for spec in (tmp_path / "seq", tmp_path / "seq" / "img.%04d.png"):
        set_video(str(spec))
        feed = open_feed(VIDEO)
        assert feed.kind == "images" and feed.count == N
        assert values(feed, range(N + 4)) == expected
        feed.close()


def test_each_loop_opens_its_own_feed_on_a_video(tmp_path) -> None:
    """Two tabs read the same file at their own pace (a video is read sequentially)."""
    write_video(tmp_path / "clip.avi")
    set_video(str(tmp_path / "clip.avi"))
    one, two = open_feed(VIDEO), open_feed(VIDEO)
    assert one.source is not two.source
    assert values(one, range(4)) == [10.0, 30.0, 50.0, 70.0]
    assert values(two, [1]) == [30.0] and values(one, [4]) == [90.0]
    one.close(), two.close()


def test_large_frames_are_shrunk_to_the_largest_side_asked(tmp_path) -> None:
    write_folder(tmp_path / "big", n=2, size=(400, 1200))
    set_video(str(tmp_path / "big"))
    feed = open_feed(VIDEO)  # DEFAULT_MAX_SIDE_PX = 960
    assert feed.scale == pytest.approx(0.8) and feed.size == (320, 960)
    assert feed.frame(1).shape == (320, 960) and feed.frame(1)[5, 5] == 30.0
    assert "shown at 960x320 px" in feed.describe()
    whole = open_feed(VIDEO, max_side_px=None)
    assert whole.size == (400, 1200) and whole.frame(0).shape == (400, 1200)
    feed.close(), whole.close()


class _FakeCamera:
    """A camera that gives a frame every 2 ms, its value the frame's number."""

    def __init__(self, device):
        self.device, self.n, self.released = device, 0, False

    def isOpened(self):
        return True

    def read(self):
        time.sleep(0.002)
        self.n += 1
        return True, np.full((*SIZE, 3), self.n % 256, np.uint8)

    def release(self):
        self.released = True


def test_a_camera_gives_its_latest_frame_and_is_released_with_its_last_feed(monkeypatch):
    monkeypatch.setattr(frames_mod.cv2, "VideoCapture", _FakeCamera)
    assert set_video("0").startswith("camera 0")  # opened and closed to check it
    one, two = open_feed(VIDEO), open_feed(VIDEO)
    assert one.source is two.source and one.count is None and one.kind == "camera"
    first = float(one.frame(0)[0, 0])
    time.sleep(0.05)
    assert float(one.frame(0)[0, 0]) > first  # the same k: the latest frame
    assert one.index(0) > 0 and not one.restarts(1000)  # the frames the camera has given
    camera = one.source
    del one
    gc.collect()
    assert not camera._capture.released and two.frame(3).shape == SIZE
    del two
    gc.collect()
    assert camera._capture.released and not camera._thread.is_alive()


# --- closing -------------------------------------------------------------------------------
class _Counted(FrameSource):
    """A source that counts its closes (every one it made: ``made``)."""

    made: list[_Counted] = []
    kind = "images"

    def __init__(self):
        super().__init__()
        self.count, self.size, self.colour, self.closes = 3, SIZE, False, 0
        _Counted.made.append(self)

    def _read(self, i: int) -> np.ndarray:
        return numbered(i)

    def describe(self) -> str:
        return "3 counted frames"

    def close(self) -> None:
        self.closes += 1
        super().close()


@pytest.fixture
def counted(monkeypatch):
    _Counted.made = []
    monkeypatch.setattr(frame_feed, "open_frames", lambda spec: _Counted())
    set_video("counted", check=False)
    return _Counted.made


def _build(params) -> SceneLoop:
    """A lesson's loop as 6a-6d build it: the feed in the state, a frame per tick."""

    def advance(loop: SceneLoop, dt: float) -> None:
        feed = loop.state["feed"]
        loop.record(grey=float(feed.frame(loop.k)[0, 0]) if feed else 0.0)

    loop = SceneLoop(params, lambda loop: None, advance, 0.04)
    loop.state["feed"] = open_feed(params)
    return loop


LESSON = Lesson(
    id="0-feed",
    section="VI",
    title="a feed",
    summary="",
    equations=(),
    params=(IMAGES_PARAM,),
    steps=(),
    build=_build,
    configure=lambda loop, params: None,
)


def test_a_real_video_is_released_when_its_loop_is_dropped(tmp_path) -> None:
    write_video(tmp_path / "clip.avi")
    set_video(str(tmp_path / "clip.avi"))
    loop = LESSON.start(VIDEO)
    for _ in range(3):
        loop.step()
    source = loop.state["feed"].source
    assert isinstance(source, VideoFrames) and source._capture is not None  # reading
    del loop
    gc.collect()
    assert source._capture is None and source._cached is None


def test_a_feed_is_closed_once_when_dropped_or_closed(counted) -> None:
    feed = open_feed(VIDEO)
    feed.close()
    feed.close()
    assert counted[0].closes == 1 and feed.closed
    with pytest.raises(ValueError, match="closed"):
        feed.frame(1)
    open_feed(VIDEO)  # dropped at once
    gc.collect()
    assert [s.closes for s in counted] == [1, 1]


def test_a_reset_loop_closes_the_old_feed_and_keeps_the_new_one(counted) -> None:
    """``RunState.reset`` swaps the loop's state for a fresh build's: the old feed goes with
    the old state, the fresh build's temporary object must not take the new feed with it."""
    loop = LESSON.start(VIDEO)
    loop.step()
    loop.reset()
    gc.collect()
    assert [s.closes for s in counted] == [1, 0]
    assert loop.state["feed"].source is counted[1]
    loop.step()
    loop.step()
    assert loop.rows[-1]["grey"] == 30.0  # frame 1 of the new feed: it still reads
    del loop
    gc.collect()
    assert [s.closes for s in counted] == [1, 1]


def test_the_runner_needs_no_change_reset_rebuild_and_close_free_every_feed(counted) -> None:
    """Reset, a parameter that starts a new run, and a closed tab (runner closed and
    dropped): every feed but the running one is closed, and none is left open at the end."""
    runner = LessonRunner(LESSON, VIDEO)
    runner.step_once()
    runner.reset()
    runner.set_param("images", "rendered")
    runner.set_param("images", "video")  # coalesced or not: the run ends up on the video
    deadline = time.monotonic() + 5.0
    while runner.latest("images") != Images.VIDEO and time.monotonic() < deadline:
        time.sleep(0.01)
    runner.reset()
    runner.step_once()
    time.sleep(0.2)
    with runner.lock:
        live = runner.loop.state["feed"]
    gc.collect()
    open_now = [s for s in counted if s.closes == 0]
    assert len(counted) >= 2 and open_now == [live.source]
    runner.close()
    assert not runner.alive
    del runner, live
    gc.collect()
    assert all(s.closes == 1 for s in counted), [s.closes for s in counted]
