"""Frame sources (app/tracking/frames.py): directories, printf patterns, globs, video files
written here with cv2.VideoWriter and read back, a camera (faked), and every error as one
line."""

from __future__ import annotations

import threading
import time

import cv2
import numpy as np
import pytest

from app.tracking import frames as frames_mod
from app.tracking.frames import CameraFrames, VideoFrames, natural_key, open_frames, to_grey

SIZE = (24, 32)  # (h, w) [px]


def numbered(k: int, size=SIZE) -> np.ndarray:
    """A uint8 frame whose pixels say its number: value 10 k + column // 8."""
    h, w = size
    return (10 * k + np.arange(w)[None, :] // 8 + np.zeros((h, 1))).astype(np.uint8)


def write_video(path, fourcc: str, n: int, size=SIZE, colour=True) -> list[np.ndarray]:
    """``n`` frames written with cv2.VideoWriter; the frames (BGR uint8)."""
    h, w = size
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), 25.0, (w, h), colour)
    assert writer.isOpened(), f"this OpenCV writes no {fourcc} into {path.suffix}"
    written = []
    for k in range(n):
        frame = cv2.cvtColor(numbered(k, size), cv2.COLOR_GRAY2BGR)
        frame[4:12, 4 + 2 * k : 12 + 2 * k] = (30, 200, 250)  # a moving colour square
        writer.write(frame)
        written.append(frame)
    writer.release()
    return written


def test_a_printf_pattern_starting_at_0001_is_frame_0_and_gaps_are_named(tmp_path) -> None:
    for n in (1, 2, 3, 5, 6):
        cv2.imwrite(str(tmp_path / f"image.{n:04d}.pgm"), numbered(n))
    cv2.imwrite(str(tmp_path / "image.12.pgm"), numbered(99))  # not %04d: not one of them
    (tmp_path / "notes.txt").write_text("not an image")
    source = open_frames(str(tmp_path / "image.%04d.pgm"))
    assert source.count == 5 and source.size == SIZE and not source.colour
    assert [source.frame(k)[0, 0] for k in range(5)] == [10, 20, 30, 50, 60]
    assert source.frame(0).dtype == np.float64
    assert "1 missing (4)" in source.describe()


def test_a_printf_pattern_starting_at_0000(tmp_path) -> None:
    for n in range(3):
        cv2.imwrite(str(tmp_path / f"f{n:03d}.png"), numbered(n))
    source = open_frames(str(tmp_path / "f%03d.png"))
    assert source.count == 3 and source.frame(0)[0, 0] == 0 and source.frame(2)[0, 0] == 20
    assert "missing" not in source.describe()


def test_a_directory_sorts_digits_as_numbers_and_skips_what_is_not_an_image(tmp_path) -> None:
    for n in (10, 2, 1):
        cv2.imwrite(str(tmp_path / f"img{n}.png"), numbered(n))
    (tmp_path / "readme.txt").write_text("x")
    (tmp_path / ".hidden.png").write_bytes(b"")
    source = open_frames(str(tmp_path))
    assert [source.frame(k)[0, 0] for k in range(3)] == [10, 20, 100]
    assert sorted(["a10", "a2", "a1"], key=natural_key) == ["a1", "a2", "a10"]
    glob = open_frames(str(tmp_path / "img*.png"))
    assert glob.count == 3 and glob.frame(2)[0, 0] == 100


def test_colour_and_16_bit_frames_become_grey_float_on_the_0_255_scale(tmp_path) -> None:
    bgr = np.zeros((*SIZE, 3), np.uint8)
    bgr[..., 0], bgr[..., 1], bgr[..., 2] = 10, 100, 200  # B, G, R
    cv2.imwrite(str(tmp_path / "c.png"), bgr)
    source = open_frames(str(tmp_path / "c.png"))
    assert source.colour and source.count == 1 and source.raw(0).shape == (*SIZE, 3)
    expected = 0.114 * 10 + 0.587 * 100 + 0.299 * 200  # BGR2GRAY, not rounded
    assert source.frame(0)[0, 0] == pytest.approx(expected, abs=1e-3)
    assert source.frame(0)[0, 0] != round(expected)
    deep = np.full(SIZE, 257 * 77 + 128, np.uint16)
    cv2.imwrite(str(tmp_path / "d.png"), deep)
    assert open_frames(str(tmp_path / "d.png")).frame(0)[0, 0] == pytest.approx(77.5, abs=0.01)
    assert to_grey(np.full((2, 2, 4), 50, np.uint8))[0, 0] == pytest.approx(50)


def test_past_the_end_files_wrap_around_or_hold_the_last_frame(tmp_path) -> None:
    for n in range(3):
        cv2.imwrite(str(tmp_path / f"{n}.png"), numbered(n))
    wrap = open_frames(str(tmp_path))
    hold = open_frames(str(tmp_path), at_end="hold")
    assert [wrap.frame(k)[0, 0] for k in (3, 4, 7)] == [0, 10, 10]
    assert [hold.frame(k)[0, 0] for k in (3, 4, 7)] == [20, 20, 20]
    with pytest.raises(ValueError, match="at_end"):
        open_frames(str(tmp_path), at_end="loop")


@pytest.mark.parametrize(("fourcc", "suffix", "lossless"), [
    ("FFV1", ".avi", True), ("MJPG", ".avi", False), ("mp4v", ".mp4", False),
])  # fmt: skip
def test_a_video_written_here_reads_back_with_the_count_opencv_reports(
    tmp_path, fourcc, suffix, lossless
) -> None:
    path = tmp_path / f"clip{suffix}"
    written = write_video(path, fourcc, 9)
    capture = cv2.VideoCapture(str(path))
    reported = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
    read = 0
    while capture.read()[0]:
        read += 1
    capture.release()
    assert reported == read == 9  # OpenCV's count against the frames actually read
    source = open_frames(str(path))
    assert isinstance(source, VideoFrames)
    assert source.count == source.reported == 9 and source.size == SIZE and source.colour
    assert source.fps == pytest.approx(25.0) and "9 frames" in source.describe()
    for k in (0, 1, 5, 8, 2, 9):  # forwards, back (reopens), past the end (wraps to 0)
        raw = source.raw(k).astype(float)
        error = np.abs(raw - written[k % 9]).mean()
        assert error == 0.0 if lossless else error < 6.0, (k, error)
        grey = source.frame(k)
        assert grey.shape == SIZE and grey.dtype == np.float64
    source.close()


class _Reporting:
    """A real capture that reports ``extra`` more frames than the file has."""

    def __init__(self, real, extra: int):
        self.real, self.extra = real, extra

    def get(self, prop):
        value = self.real.get(prop)
        return value + self.extra if prop == cv2.CAP_PROP_FRAME_COUNT else value

    def __getattr__(self, name):
        return getattr(self.real, name)


@pytest.mark.parametrize("counted", [True, False])
def test_a_video_that_reports_more_frames_than_it_has_gives_those_it_has(
    tmp_path, monkeypatch, counted
) -> None:
    path = tmp_path / "short.avi"
    write_video(path, "FFV1", 5)
    real = cv2.VideoCapture
    monkeypatch.setattr(frames_mod.cv2, "VideoCapture", lambda *a: _Reporting(real(*a), 3))
    if not counted:
        monkeypatch.setattr(frames_mod, "COUNT_PASS_MAX", 0)  # taken at its word
    source = open_frames(str(path))
    assert source.reported == 8
    if counted:
        assert source.count == 5 and "OpenCV reported 8" in source.describe()
    else:
        assert source.count == 8
        assert source.frame(6)[0, 0] == 10  # frame 5 is missing: the count shrinks, 6 wraps to 1
        assert source.count == 5 and "it ended sooner" in source.describe()


def test_frames_of_another_size_are_refused_when_read(tmp_path) -> None:
    cv2.imwrite(str(tmp_path / "a.png"), numbered(0))
    cv2.imwrite(str(tmp_path / "b.png"), numbered(1, (20, 32)))
    source = open_frames(str(tmp_path))
    with pytest.raises(ValueError, match=r"frame 1 \(b.png\) is 32x20 px, the first frame 32x24"):
        source.frame(1)


@pytest.mark.parametrize(
    ("make", "spec", "message"),
    [
        (None, "nothing-here", "no such file or directory"),
        ("empty", "empty", "no image files in the directory"),
        (None, "seq.%04d.png", "no files match the pattern"),
        (None, "seq.%d.%d.png", "one %d"),
        (None, "*.pgm", "no image files match"),
        ("text", "clip.mp4", "cannot read"),
        ("broken", "broken.png", "cannot read"),
    ],
)
def test_nothing_to_read_is_one_line_value_error(tmp_path, make, spec, message) -> None:
    if make == "empty":
        (tmp_path / "empty").mkdir()
    elif make == "text":
        (tmp_path / "clip.mp4").write_text("not a video")
    elif make == "broken":
        (tmp_path / "broken.png").write_bytes(b"\x89PNG not really")
    with pytest.raises(ValueError, match=message) as err:
        open_frames(str(tmp_path / spec))
    assert "\n" not in str(err.value)


class _FakeCamera:
    """A camera that gives a frame every 2 ms, its value the frame's number; ``opens``."""

    opens = True

    def __init__(self, device):
        self.device, self.n, self.released = device, 0, False

    def isOpened(self):
        return self.opens

    def read(self):
        time.sleep(0.002)
        self.n += 1
        return True, np.full((*SIZE, 3), self.n % 256, np.uint8)

    def release(self):
        self.released = True


def test_a_camera_gives_its_latest_frame_and_has_no_count(monkeypatch) -> None:
    monkeypatch.setattr(frames_mod.cv2, "VideoCapture", _FakeCamera)
    with open_frames("0") as source:
        assert isinstance(source, CameraFrames) and source.count is None
        assert source.size == SIZE and source.device == 0
        first = source.frame(0)[0, 0]
        time.sleep(0.05)
        later = source.frame(0)[0, 0]  # the same k: the latest frame, not the first
        assert later > first
        assert "camera 0" in source.describe()
        results = []
        threads = [
            threading.Thread(target=lambda: results.append(source.frame(5))) for _ in range(4)
        ]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert len(results) == 4
    assert not source._thread.is_alive() and source._capture.released


def test_a_camera_opens_once_and_is_shared_until_its_last_user_closes(monkeypatch) -> None:
    monkeypatch.setattr(frames_mod.cv2, "VideoCapture", _FakeCamera)
    one, two = open_frames("1"), open_frames("1")
    assert one is two and one.users == 2
    one.close()
    assert not one._capture.released and two.frame(0).shape == SIZE
    two.close()
    assert one._capture.released and not one._thread.is_alive()
    three = open_frames("1")
    assert three is not one
    three.close()


def test_a_camera_that_does_not_open_is_one_line(monkeypatch) -> None:
    class Absent(_FakeCamera):
        opens = False

    monkeypatch.setattr(frames_mod.cv2, "VideoCapture", Absent)
    with pytest.raises(ValueError, match="camera 3 does not open"):
        open_frames("3")
