"""A lesson's run as slides: an .mp4 of what the browser shows, and its plots as a PNG.

A frame (:func:`view_frame`) is a :class:`~app.course.view.View` as the page shows it: the
lesson's images with their captions, its plots beside them (drawn as the browser draws them),
the lesson's title and the status line on top. :class:`RunVideo` records a headless run:
it looks at the loop only between two of its steps (as the browser's runner does), so a
recorded run has the same numbers as one that is not. Its frames are the start, one after
every ``every`` samples (a sweep: one per point that arrives), and the end, which shows why
the run stopped. A run longer than :data:`MAX_FRAMES` samples takes one frame every
:func:`frame_stride` samples.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from app.course.lesson import Lesson
from app.course.view import View
from app.imaging.slide import SlideLayout, draw_slide, plots_layout, slide_layout
from app.imaging.video_file import VideoFile, mp4_codec

__all__ = [
    "MAX_FRAMES",
    "SWEEP_FPS",
    "RunVideo",
    "SlideVideo",
    "VideoSummary",
    "default_fps",
    "frame_stride",
    "plots_frame",
    "run_title",
    "status_line",
    "view_frame",
    "watching_steps",
]

MAX_FRAMES = 3000  # frames of one video at most (2 minutes at 25 fps): longer runs skip samples
SWEEP_FPS = 4.0  # a sweep's video: a frame per point that arrives, a quarter second each


def default_fps(period: float) -> float:
    """Frames a second that play a run at real time, one frame per sample of ``period`` [s]."""
    return float(min(60, max(1, round(1.0 / period))))


def run_title(lesson: Lesson, params: Mapping[str, Any]) -> str:
    """The lesson's section and title, and the parameters that differ from its defaults."""
    changed = [
        f"{name} = {value:g}" if isinstance(value, float) else f"{name} = {value}"
        for name, value in params.items()
        if name in lesson.defaults() and value != lesson.defaults()[name]
    ]
    title = f"{lesson.section} · {lesson.id} · {lesson.title}"
    return f"{title}  ({', '.join(changed)})" if changed else title


def status_line(loop, view: View) -> str:
    """What the page's status line says of ``loop`` (as :meth:`Snapshot.status`), for a run
    with nobody pressing Pause: time, sample, the view's metric, running / the stop reason."""
    if not getattr(loop, "animated", True):
        return view.metric
    if loop.stop_reason is None:
        state = "running"
    elif loop.converged:
        state = "converged"
    else:
        state = f"stopped: {loop.stop_reason}"
    metric = f"{view.metric} · " if view.metric else ""
    return f"t = {loop.t:.2f} s · sample {loop.k} · {metric}{state}"


def view_frame(view: View, layout: SlideLayout, title: str, status: str) -> np.ndarray:
    """``view`` as one (h, w, 3) RGB frame of ``layout``."""
    images = [(panel.image_rgb, panel.caption or panel.name) for panel in view.images]
    return draw_slide(layout, title, status, images, view.plots)


def plots_frame(view: View, title: str, status: str) -> np.ndarray:
    """``view``'s plots alone as an RGB image (the "plots as PNG"); ValueError if none."""
    if not view.plots:
        raise ValueError("this view has no plots")
    return draw_slide(plots_layout(len(view.plots)), title, status, (), view.plots)


def frame_stride(lesson: Lesson, params: Mapping[str, Any], loop) -> int:
    """Samples per frame of a headless run of ``loop``: 1 unless the run may be longer than
    :data:`MAX_FRAMES` samples; then a first headless run of the same parameters counts
    them (a run is a function of its parameters, so both take the same samples)."""
    bound = min(loop.settings.max_steps, getattr(loop, "run_steps", math.inf))
    if hasattr(loop, "progress") or bound < MAX_FRAMES:
        return 1
    counted = lesson.start(params)
    counted.run()
    return max(1, math.ceil(counted.k / (MAX_FRAMES - 1)))


@contextlib.contextmanager
def watching_steps(loop, after_step: Callable[[Any], None]) -> Iterator[None]:
    """Inside, every ``loop.step()`` (whoever calls it: the loop's own ``run``, the CLI) is
    followed by ``after_step(loop)``; the step itself is untouched."""
    step = loop.step

    def watched_step() -> bool:
        going = step()
        after_step(loop)
        return going

    loop.step = watched_step
    try:
        yield
    finally:
        if vars(loop).get("step") is watched_step:
            del loop.step


@dataclass(frozen=True)
class VideoSummary:
    """What was written: the file, its frames, their size (w, h), rate and codec, and how
    the frames were taken (for the user)."""

    path: Path
    frames: int
    size_px: tuple[int, int]
    fps: float
    codec: str
    taken: str

    def describe(self) -> str:
        w, h = self.size_px
        return (
            f"{self.path} ({self.frames} frames, {w}x{h} at {self.fps:g} fps, {self.codec}; "
            f"{self.taken})"
        )


class SlideVideo:
    """Views as the frames of an .mp4 at ``path``, ``fps`` frames a second, under ``title``.

    The frame's layout has room for what the first :data:`LAYOUT_VIEWS` views show (a lesson
    may show its plots only from its first sample on): those views wait until then. A view
    is data that later steps do not change, so a waiting view is drawn as it was.
    :class:`~app.imaging.video_file.VideoError` if no codec works or the file cannot be
    written.
    """

    LAYOUT_VIEWS = 2

    def __init__(self, path: str | Path, title: str, fps: float):
        self.path = Path(path)
        self.title = title
        self.fps = float(fps)
        self.codec = mp4_codec()  # fails here, before the run, if none works
        self.layout: SlideLayout | None = None
        self._video: VideoFile | None = None
        self._waiting: list[tuple[View, str, str]] = []

    @property
    def frames(self) -> int:
        """Frames written so far (those waiting for the layout not counted)."""
        return self._video.frames if self._video else 0

    def add(self, view: View, status: str, title: str | None = None) -> None:
        """One frame: ``view`` under ``title`` (default: the video's) and ``status``."""
        title = self.title if title is None else title
        if self._video is None:
            self._waiting.append((view, status, title))
            if len(self._waiting) >= self.LAYOUT_VIEWS:
                self._open()
            return
        self._video.write(view_frame(view, self.layout, title, status))

    def _open(self) -> None:
        views = [view for view, *_ in self._waiting]
        self.layout = slide_layout(
            max(len(v.images) for v in views), max(len(v.plots) for v in views)
        )
        self._video = VideoFile(self.path, self.layout.size_px, self.fps)
        waiting, self._waiting = self._waiting, []
        for view, status, title in waiting:
            self._video.write(view_frame(view, self.layout, title, status))

    def close(self) -> None:
        """Write what waits and complete the file (an .mp4 is playable only then)."""
        if self._video is None and self._waiting:
            self._open()
        if self._video is not None:
            self._video.close()

    def summary(self, taken: str) -> VideoSummary:
        size = self.layout.size_px if self.layout else (0, 0)
        return VideoSummary(self.path, self.frames, size, self.fps, self.codec, taken)


class RunVideo:
    """An .mp4 at ``path`` of the headless run of ``loop`` (see the module docstring):
    made before the run (it takes the start), fed by :meth:`watching` while the run goes,
    completed by :meth:`finish`. :class:`~app.imaging.video_file.VideoError` if the file
    cannot be written. ``on_frame(frames)``, if given, is called after each frame written."""

    def __init__(
        self,
        loop,
        path: str | Path,
        title: str,
        fps: float | None = None,
        every: int = 1,
        on_frame: Callable[[int], None] | None = None,
    ):
        self.every = max(1, int(every))
        self.on_frame = on_frame
        self.by_progress = hasattr(loop, "progress")
        fps = fps or (SWEEP_FPS if self.by_progress else default_fps(loop.settings.period))
        self.slides = SlideVideo(path, title, fps)
        self._pending: tuple[int, View, str] | None = None  # (sample, view, status) to write
        self._key = self._key_of(loop)
        self._take(loop)

    def _key_of(self, loop):
        """What changes when a frame is due: the sweep's progress, or the sample's stride."""
        return tuple(loop.progress) if self.by_progress else loop.k // self.every

    def _take(self, loop) -> None:
        """The state now becomes the pending frame; the one before it is written."""
        view = loop.view()
        if self._pending is not None:
            self._write(*self._pending[1:])
        self._pending = (loop.k, view, status_line(loop, view))

    def _write(self, view: View, status: str) -> None:
        self.slides.add(view, status)
        if self.on_frame is not None:
            self.on_frame(self.slides.frames)

    def _after_step(self, loop) -> None:
        key = self._key_of(loop)
        if key != self._key:
            self._key = key
            self._take(loop)

    def watching(self, loop):
        """A context inside which ``loop``'s steps are recorded (see :func:`watching_steps`)."""
        return watching_steps(loop, self._after_step)

    def finish(self, loop) -> VideoSummary:
        """The end frame (it replaces a last frame of the same sample: the status says why
        the run stopped), and the file completed."""
        if self._pending is not None and self._pending[0] == loop.k:
            self._pending = None
        self._take(loop)
        self._write(*self._pending[1:])
        self._pending = None
        self.slides.close()
        if self.by_progress:
            taken = "one frame per point of the sweep as it arrives"
        elif self.every == 1:
            taken = "one frame per sample"
        else:
            taken = f"one frame every {self.every} samples of {loop.k}"
        return self.slides.summary(taken)
