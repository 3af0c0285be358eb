"""Where lessons 6a-6d take their camera images from: the rendered scene, or the video the
server was started with (``vservo serve --video PATH``).

The path is chosen **on the command line only**: :func:`set_video` is called once by
``vservo serve --video PATH`` (and by tests), before any tab opens. A lesson's parameter
:data:`IMAGES_PARAM` (``images``) has exactly two values, ``rendered`` and ``video``, so nothing
a student types in the browser (or passes with ``--set``) names a file or a device: it only
picks between the rendered scene and *the* video the server's owner chose.

PATH is whatever :func:`app.tracking.frames.open_frames` takes: a video file, an image
directory, a printf pattern (``seq/img.%04d.png``), a glob, or a camera index (``0``). Each
loop opens its own :class:`Feed` (a video is read sequentially, so two tabs never share a
read position; a camera is opened once and shared by every loop, see
:class:`~app.tracking.frames.CameraFrames`), and frame ``k`` of a loop is the feed's
``frame(k)``: ``k mod count`` for files (a looping video, whatever its own frame rate: one
frame per tick; :meth:`Feed.restarts` says where it begins again), the latest frame for a
camera.

How a lesson uses it (its loop's ``build`` and ``advance``)::

    PARAMS = (..., IMAGES_PARAM)                   # content.py: the "images" dropdown
    feed = open_feed(params)                       # build: None for the rendered scene
    loop.state["feed"] = feed                      #   (kept in the state: see "closing")
    image = feed.frame(loop.k) if feed else render(loop)       # advance: the next frame
    ends = auto_init.edge_segment(image)           # where the tracker starts (no truth)

With ``images = video`` there is no truth: a lesson shows the tracker's result and its
windows, and records no error against the truth (NaN), and its checks stay on the rendered
scene (a check never depends on the server's video). ``open_feed`` raises
:class:`~app.course.lesson.ParamError` (one line) when ``images = video`` and the server has no
video, or the video no longer opens: the runner then keeps the old run and shows the message.

**Closing.** A :class:`Feed` closes its source when it is garbage (``weakref.finalize`` on the
feed) or on :meth:`Feed.close`. Keep the feed in the loop's state (``loop.state``, or an object
there), never as a closure the loop's functions share: the runner discards a loop by dropping
it (Reset, a parameter that starts a new run, a lesson switch, a closed tab), and
``RunState.reset`` swaps the loop's whole ``__dict__`` for a fresh build's, so what the old
state held is dropped with it. A finalizer on the *loop* would be wrong there: the fresh build
is a temporary whose finalizer would close the feed the reset loop now uses.
"""

from __future__ import annotations

import contextlib
import threading
import weakref
from collections.abc import Mapping
from typing import Any

import cv2
import numpy as np

from app.core.choice import Choice
from app.course.lesson import Param, ParamError
from app.tracking.frames import FrameSource, open_frames

__all__ = [
    "DEFAULT_MAX_SIDE_PX",
    "IMAGES_PARAM",
    "Feed",
    "Images",
    "open_feed",
    "set_video",
    "video_spec",
]

DEFAULT_MAX_SIDE_PX = 960  # [px] a feed's frames are shrunk to at most this width or height
NO_VIDEO = (
    "images=video: this server has no video; start the browser course with `vservo serve "
    "--video PATH` (a video file, an image folder or pattern, or a camera number such as 0); "
    "headless runs and checks use the rendered scene"
)

_spec: str | None = None
_spec_lock = threading.Lock()


class Images(Choice):
    """Where a tracking lesson's camera images come from."""

    RENDERED = "rendered", "rendered scene"
    VIDEO = "video", "your video (serve --video)"


IMAGES_PARAM = Param.choice(
    "images",
    Images.RENDERED,
    help="the camera images: the rendered scene (with its truth), or the video, folder or "
    "camera the server was started with (`vservo serve --video PATH`; no truth)",
    live=False,
)


def set_video(spec: str | None, check: bool = True) -> str | None:
    """The video every loop with ``images = video`` reads from now on (None: none). With
    ``check``, ``spec`` is opened and closed first (:func:`open_frames`: a one-line
    ``ValueError`` if it names nothing readable, and the setting is unchanged); the
    description of what it holds ("video clip.mp4: 250 frames, 640x480 px colour, 25 fps"),
    or None for no video."""
    global _spec
    text = None if spec is None else str(spec).strip() or None
    described = None
    if text is not None and check:
        with open_frames(text) as source:
            described = source.describe()
    with _spec_lock:
        _spec = text
    return described


def video_spec() -> str | None:
    """What ``vservo serve --video`` was given (None: the server has no video)."""
    with _spec_lock:
        return _spec


def open_feed(params: Mapping[str, Any], max_side_px: int | None = DEFAULT_MAX_SIDE_PX):
    """The frames of a loop built with ``params``: None when ``params["images"]`` is
    ``rendered`` (or absent), else a new :class:`Feed` on the server's video, its frames
    shrunk to at most ``max_side_px`` (None: as they are). :class:`ParamError` (one line) if
    the server has no video or it does not open."""
    if Images(params.get("images", Images.RENDERED)) is not Images.VIDEO:
        return None
    spec = video_spec()
    if spec is None:
        raise ParamError(NO_VIDEO)
    try:
        source = open_frames(spec)
    except ValueError as err:
        raise ParamError(f"images=video: {err}") from None
    return Feed(source, max_side_px)


def _close_quietly(source: FrameSource) -> None:
    # a finalizer must not raise (a camera that died, a file gone)
    with contextlib.suppress(Exception):
        source.close()


class Feed(FrameSource):
    """One loop's view of a :class:`~app.tracking.frames.FrameSource`, closed with the loop.

    :meth:`frame` ``(k)`` is frame ``k`` as grey float64 on the 0-255 scale (``k mod count``
    for files, the latest frame for a camera), :meth:`raw` ``(k)`` as read (grey or BGR, for
    drawing), both shrunk by ``scale`` (``<= 1``: the image's pixel coordinates are the
    source's times ``scale``) so that neither side exceeds ``max_side_px``. ``size``
    (height, width) [px] is the shrunk size; ``count`` (None for a camera), ``colour``,
    ``kind`` and :meth:`describe` are the source's. :meth:`index` ``(k)`` is the source's
    frame given for ``k`` (a camera: the number of frames it has given, so a lesson can tell
    a new frame from the one it has already tracked).
    """

    def __init__(self, source: FrameSource, max_side_px: int | None = DEFAULT_MAX_SIDE_PX):
        super().__init__()
        self.source = source
        self.kind = source.kind
        self.colour = source.colour
        self.at_end = source.at_end
        h, w = source.size
        self.scale = 1.0
        if max_side_px is not None and max(h, w) > max_side_px:
            self.scale = float(max_side_px) / max(h, w)
        self.size = (max(1, round(h * self.scale)), max(1, round(w * self.scale)))
        self._finalizer = weakref.finalize(self, _close_quietly, source)

    @property
    def count(self) -> int | None:  # a video may find it ends sooner than counted
        return self.source.count

    @property
    def closed(self) -> bool:
        return not self._finalizer.alive

    def index(self, k: int) -> int:
        return self.source.index(k)

    def restarts(self, k: int) -> bool:
        """Whether frame ``k`` begins the file again (``k > 0`` and ``k mod count == 0``):
        the jump from the last frame to the first is no motion, so a lesson starts its tracker
        afresh there. Never for a camera."""
        count = self.source.count
        return count is not None and k > 0 and self.source.index(k) == 0

    def _read(self, i: int) -> np.ndarray:
        if self.closed:
            raise ValueError("frames: this feed is closed")
        image = self.source.raw(i)  # i = self.index(k): the source's own frame number
        if self.scale == 1.0:
            return image
        h, w = self.size
        return cv2.resize(image, (w, h), interpolation=cv2.INTER_AREA)

    def describe(self) -> str:
        shrunk = ""
        if self.scale != 1.0:
            shrunk = f", shown at {self.size[1]}x{self.size[0]} px (x{self.scale:.3g})"
        return self.source.describe() + shrunk

    def close(self) -> None:
        """Close the source now (also done when the feed is garbage; closing twice is
        harmless)."""
        with self._lock:
            self._cached = None
        self._finalizer()
