"""A :class:`~app.course.video.SlideVideo` drawn and encoded in a process of its own.

The browser's recordings use it: drawing a frame is Python work that would hold the
interpreter the servo loop and the server's threads need, so it happens in a child process
(``forkserver``: safe beside the server's threads; at a lower priority, :data:`NICENESS`).
One frame is in flight at a time: :meth:`VideoWorker.idle` says when the child has finished
the last one, and only then does :meth:`VideoWorker.send` hand over the next. What crosses
the pipe is a view's images and plots (numbers and arrays), never its callables.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import time
from pathlib import Path

from app.course.view import ImagePanel, View

__all__ = ["NICENESS", "VideoWorker"]

NICENESS = 5  # the child yields the CPU to the servo loop (a third of its share when busy)
CLOSE_TIMEOUT = 60.0  # [s] for the child to write what it holds and complete the file


def _context():
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


def _what_a_frame_needs(view: View) -> View:
    """``view``'s images (array, caption) and plots: all a frame draws, and picklable."""
    panels = [ImagePanel(p.name, p.image_rgb, p.caption) for p in view.images]
    return View(images=panels, plots=list(view.plots))


def _serve(conn, path: str, fps: float) -> None:
    """The child: frames from ``conn`` into the video at ``path`` until told to close.

    It answers each frame with ``("drawn", frames, seconds)`` and the close with ``("closed",
    frames, (w, h), codec)``; anything that fails is ``("error", message)``."""
    from app.course.video import SlideVideo  # the child's own imports (cv2 and all)
    from app.imaging.video_file import VideoError

    spent = 0.0  # [s] drawing and encoding
    try:
        video = SlideVideo(path, "", fps)
        while True:
            message = conn.recv()
            if message[0] == "close":
                video.close()
                size = video.layout.size_px if video.layout else (0, 0)
                conn.send(("closed", video.frames, size, video.codec))
                return
            _, view, status, title = message
            start = time.perf_counter()
            video.add(view, status, title)
            spent += time.perf_counter() - start
            conn.send(("drawn", video.frames, spent))
    except EOFError:  # the parent has gone
        pass
    except VideoError as err:
        conn.send(("error", str(err)))
    except Exception as err:  # a frame that cannot be drawn ends the recording, said why
        conn.send(("error", f"{type(err).__name__}: {err}"))


class VideoWorker:
    """An .mp4 at ``path``, ``fps`` frames a second, drawn by a child process (see the module
    docstring). ``frames``, ``seconds`` (the child's drawing and encoding time), ``size_px``
    and ``codec`` are what the child has reported; ``error`` what went wrong, if anything."""

    def __init__(self, path: str | Path, fps: float):
        context = _context()
        self._conn, child = context.Pipe()
        self._process = context.Process(
            target=_serve, args=(child, str(path), float(fps)), name="vservo-video", daemon=True
        )
        self._process.start()
        with contextlib.suppress(OSError, AttributeError):  # from its start: imports and all
            os.setpriority(os.PRIO_PROCESS, self._process.pid, NICENESS)
        child.close()
        self.frames = 0
        self.seconds = 0.0
        self.size_px: tuple[int, int] | None = None
        self.codec = ""
        self.error = ""
        self._in_flight = False
        self._closed = False

    def _receive(self, timeout: float) -> None:
        """Take the child's answers (waiting up to ``timeout`` [s] for the first)."""
        try:
            while self._conn.poll(timeout):
                timeout = 0.0
                answer = self._conn.recv()
                if answer[0] == "drawn":
                    _, self.frames, self.seconds = answer
                    self._in_flight = False
                elif answer[0] == "closed":
                    _, self.frames, self.size_px, self.codec = answer
                    self._in_flight = False
                else:
                    self.error = answer[1]
                    self._in_flight = False
        except (EOFError, OSError):
            self.error = self.error or "the video process ended"
            self._in_flight = False

    def idle(self, timeout: float = 0.0) -> bool:
        """Whether the child is ready for a frame (waiting up to ``timeout`` [s])."""
        if self._in_flight:
            self._receive(timeout)
        return not self._in_flight and not self.error

    def send(self, view: View, status: str, title: str) -> None:
        """Hand one frame over (call when :meth:`idle`)."""
        if self._in_flight or self.error or self._closed:
            raise RuntimeError("the video process is busy, failed or closed")
        try:
            self._conn.send(("frame", _what_a_frame_needs(view), status, title))
        except (BrokenPipeError, EOFError, OSError):
            self.error = self.error or "the video process ended"
            return
        self._in_flight = True

    def abandon(self) -> None:
        """End the child now, the file unfinished (nobody wants it: e.g. the tab closed)."""
        if self._process.is_alive():
            self._process.kill()
        self._process.join()

    def close(self) -> None:
        """Let the child write the frame it holds and complete the file; then it ends."""
        if self._closed:
            return
        self._closed = True
        try:
            if not self.error and self._process.is_alive():
                self._conn.send(("close",))
                end = CLOSE_TIMEOUT
                while self.size_px is None and not self.error and end > 0:
                    self._receive(1.0)
                    end -= 1.0
        except (BrokenPipeError, OSError):
            self.error = self.error or "the video process ended"
        finally:
            self._process.join(5.0)
            if self._process.is_alive():
                self._process.kill()
                self._process.join()
            self._conn.close()
