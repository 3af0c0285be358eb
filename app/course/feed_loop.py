"""What the loop of a tracking lesson (6a-6d) does with the server's video, the same in each:
start a tracker on the first frame, take frame ``k`` at tick ``k`` (and notice where the video
begins again), and say in the readout what a video lacks (:mod:`app.course.frame_feed` opens
the :class:`~app.course.frame_feed.Feed`; keep it in ``loop.state``).

- :func:`start_frame`: frame 0 of a feed and where a tracker starts on it (an
  :mod:`app.tracking.auto_init` function), a failure as one line of
  :class:`~app.course.lesson.ParamError` (the runner keeps the old run and shows it);
- :func:`next_frame`: frame ``k`` and whether the video begins again there
  (:meth:`~app.course.frame_feed.Feed.restarts`: the jump from its last frame to its first is
  no motion, so the lesson starts its tracker afresh on that frame);
- :func:`position`: where in the video frame ``k`` is, for titles and readouts;
- :data:`NO_TRUTH` and :func:`ignored_note`: what a readout says instead of errors, and which
  of the lesson's parameters (those that shape the rendered scene) a video ignores;
- :func:`display_scale`: the whole enlargement that shows a frame about as wide as the
  rendered scene's.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from app.course.frame_feed import Feed
from app.course.lesson import ParamError

__all__ = [
    "DISPLAY_WIDTH_PX",
    "NO_TRUTH",
    "display_scale",
    "ignored_note",
    "next_frame",
    "position",
    "start_frame",
]

NO_TRUTH = "a video has no truth"
DISPLAY_WIDTH_PX = 640  # [px] display_scale's aim: the width the rendered lessons show at


def start_frame(feed: Feed, locate: Callable[[np.ndarray], Any]) -> tuple[np.ndarray, Any]:
    """Frame 0 of ``feed`` (grey float64) and ``locate(frame)``, where the tracker starts on
    it. A ``ValueError`` of ``locate`` (nothing to track in the frame) becomes a one-line
    :class:`ParamError` ``"images=video: ..."``; the feed is closed then."""
    image = feed.frame(0)
    try:
        return image, locate(image)
    except ValueError as err:
        feed.close()
        raise ParamError(f"images=video: {err}") from None


def next_frame(feed: Feed, k: int) -> tuple[np.ndarray, bool]:
    """Frame ``k`` of ``feed`` (grey float64; a camera's latest) and whether the video begins
    again there (``k > 0`` and ``k mod count == 0``; never for a camera)."""
    return feed.frame(k), feed.restarts(k)


def position(feed: Feed, k: int) -> str:
    """Where tick ``k`` is in the video: ``"frame 12 of 250"`` (the file's own frame number,
    from 0), or ``"camera frame 1234"`` (the frames the camera has given)."""
    i = feed.index(k)
    if feed.count is None:
        return f"camera frame {i}"
    return f"frame {i} of {feed.count}"


def ignored_note(names: Sequence[str]) -> str:
    """The readout's sentence naming the parameters a video ignores (they shape the
    rendered scene), e.g. ``"With the video, speed, noise are ignored: ..."``."""
    if not names:
        return ""
    listed = ", ".join(f"`{n}`" for n in names)
    verb = "is" if len(names) == 1 else "are"
    return f"With the video, {listed} {verb} ignored: they shape the rendered scene."


def display_scale(shape: tuple[int, int], width_px: int = DISPLAY_WIDTH_PX) -> int:
    """The whole factor (at least 1) that enlarges a frame of ``shape = (h, w)`` to at most
    ``width_px`` wide: 2 for the rendered scenes' 256 or 320 px, 1 for a 640 px video."""
    return max(1, int(width_px) // max(1, int(shape[1])))
