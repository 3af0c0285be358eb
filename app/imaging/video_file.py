"""An .mp4 written frame by frame with OpenCV's ``VideoWriter`` (its FFmpeg back end).

:func:`mp4_codec` finds, once per process, the first of :data:`CODECS` this OpenCV build can
encode: H.264 (``avc1``) where FFmpeg has an H.264 encoder, else MPEG-4 part 2 (``mp4v``),
which every opencv-python-headless wheel has. (Measured with opencv-python-headless 5.1 on
Linux: ``avc1`` finds only the ``h264_v4l2m2m`` hardware encoder and fails without its
device, so ``mp4v`` it is; VLC, QuickTime, PowerPoint and Keynote play it, browsers do not.)
"""

from __future__ import annotations

import contextlib
import functools
import os
import sys
import tempfile
import threading
from pathlib import Path

import cv2
import numpy as np

__all__ = ["CODECS", "VideoError", "VideoFile", "mp4_codec", "quiet_stderr"]

CODECS = ("avc1", "mp4v")  # tried in this order
_PROBE_SIZE = (64, 48)  # [px] (w, h) of the frames the probe writes
_quiet_lock = threading.Lock()


class VideoError(OSError):
    """A video that cannot be written; the message says why, for the user."""


@contextlib.contextmanager
def quiet_stderr():
    """FFmpeg and OpenCV print their complaints straight to file descriptor 2: hidden while
    a codec is probed or a video or camera opened (a failed probe is expected, not news; an
    opening that fails says why in its own error). One at a time: fd 2 is the process's."""
    with _quiet_lock:
        try:
            sys.stderr.flush()
            saved = os.dup(2)
        except (OSError, ValueError):  # no real stderr (e.g. captured): nothing to hide
            yield
            return
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, 2)
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            os.close(devnull)


def _encodes(codec: str, folder: str) -> bool:
    """Whether ``codec`` writes an .mp4 that OpenCV reads back, frame count and all."""
    path = os.path.join(folder, f"probe-{codec}.mp4")
    frame = np.zeros((_PROBE_SIZE[1], _PROBE_SIZE[0], 3), np.uint8)
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*codec), 10.0, _PROBE_SIZE)
    if not writer.isOpened():
        return False
    for _ in range(2):
        writer.write(frame)
    writer.release()
    capture = cv2.VideoCapture(path)
    count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
    capture.release()
    return count == 2


@functools.cache
def mp4_codec() -> str:
    """The FourCC this process writes .mp4 files with (the first of :data:`CODECS` that
    works); :class:`VideoError` if none does."""
    with tempfile.TemporaryDirectory(prefix="vservo-codec-") as folder, quiet_stderr():
        for codec in CODECS:
            if _encodes(codec, folder):
                return codec
    raise VideoError(f"this OpenCV build encodes none of {', '.join(CODECS)} into .mp4")


class VideoFile:
    """An .mp4 at ``path`` of RGB frames of ``size_px`` (w, h), ``fps`` frames a second.

    :class:`VideoError` if the file cannot be opened for writing. Use as a context manager,
    or call :meth:`close` (the file is complete only then).
    """

    def __init__(self, path: str | Path, size_px: tuple[int, int], fps: float):
        self.path = Path(path)
        self.size_px = (int(size_px[0]), int(size_px[1]))
        self.fps = float(fps)
        self.codec = mp4_codec()
        self.frames = 0
        self._writer = cv2.VideoWriter(
            str(self.path), cv2.VideoWriter_fourcc(*self.codec), self.fps, self.size_px
        )
        if not self._writer.isOpened():
            raise VideoError(f"cannot write a video to {self.path}")

    def write(self, frame_rgb: np.ndarray) -> None:
        """Append one frame (an (h, w, 3) RGB uint8 image of the file's size)."""
        h, w = frame_rgb.shape[:2]
        if (w, h) != self.size_px:
            raise ValueError(f"a {w}x{h} frame in a {self.size_px[0]}x{self.size_px[1]} video")
        self._writer.write(cv2.cvtColor(frame_rgb, cv2.COLOR_RGB2BGR))
        self.frames += 1

    def close(self) -> None:
        self._writer.release()

    def __enter__(self) -> VideoFile:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
