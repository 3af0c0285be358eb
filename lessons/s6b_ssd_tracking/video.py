"""Lesson 6b on the server's video (``images = video``, ``vservo serve --video PATH``): the
same tracker, its window and its template, on frames that have no truth.

:class:`VideoTracking` has the face of :class:`~lessons.s6b_ssd_tracking.scene.Tracking`
(``params``, ``k``, ``losses``, ``since``, ``tracker``, ``last``, :meth:`~VideoTracking.step`,
:meth:`~VideoTracking.configure`), so the loop and the view take either. Frame ``k`` is the
feed's (:func:`app.course.feed_loop.next_frame`); the window starts on the most trackable
``window x window`` patch near the centre of the first frame
(:func:`app.tracking.auto_init.ssd_window`: the largest smallest eigenvalue of the structure
tensor, i.e. the best conditioned matrix of (64)), and its contents there are the template.
Where the video begins again the tracker starts afresh on that frame (the jump from the last
frame to the first is no motion). A lost window is not put back (there is no truth to put it
on): the loop stops the run with the reason. A change of the tracker's settings starts a new
tracker where the window is, on the last frame (its template is then that frame's window).
The parameters that shape the rendered scene (:data:`SCENE_KEYS`) are ignored.
"""

from __future__ import annotations

import math

import numpy as np

from app.course.feed_loop import next_frame, start_frame
from app.course.frame_feed import Feed
from app.tracking.auto_init import min_eigenvalue_map, ssd_window
from app.tracking.ssd import SsdResult, SsdTracker
from lessons.s6b_ssd_tracking.scene import TRACKER_KEYS, Frame, settings_of

SCENE_KEYS = ("speed", "motion", "noise", "brightness", "contrast", "light_period_s",
              "cover_fraction", "cover_at", "cover_grey")  # fmt: skip


def _rect_centred(centre, n: int) -> tuple[float, float, int, int]:
    return (float(centre[0]) - (n - 1) / 2.0, float(centre[1]) - (n - 1) / 2.0, n, n)


class VideoTracking:
    """The lesson's tracker on a :class:`~app.course.frame_feed.Feed` (kept here, and so in
    the loop's state: it closes with the loop)."""

    video = True  # no truth; the frames are the feed's

    def __init__(self, params, feed: Feed):
        self.params = dict(params)
        self.feed = feed
        self.k = 0
        self.losses = 0
        self.since = 0  # the frame the settings in force (and the tracker) started at
        self.restarts = 0  # times the video began again (the tracker restarted)
        self.template_k = 0  # the tick whose frame the template is from (0: the first frame's)
        n = int(self.params["window"])
        self.first, self.rect = start_frame(feed, lambda image: ssd_window(image, n))
        x, y = int(self.rect[0]), int(self.rect[1])
        # [(grey levels/px)^2] why this window: the smallest eigenvalue of its structure tensor
        self.min_eig = float(min_eigenvalue_map(self.first, n)[y, x])
        self.tracker = SsdTracker(self.first, self.rect, settings_of(self.params))
        self.origin = self.tracker.centre.copy()  # (2,) [px] where the window started
        self.last = Frame(0, self.first, None, None, None, True, None)

    def configure(self, params) -> None:
        """New parameters: a change of the tracker's starts a new one where the window is, on
        the last frame (a window that does not fit there, or settings the tracker refuses,
        raise ValueError and change nothing); the scene's parameters are ignored."""
        changed = [n for n in params if params[n] != self.params.get(n)]
        tracker = None
        if any(n in TRACKER_KEYS for n in changed):
            rect = _rect_centred(self.tracker.centre, int(params["window"]))
            tracker = SsdTracker(self.last.image, rect, settings_of(params))
        self.params = dict(params)
        if tracker is not None:
            self.tracker = tracker
            self.template_k = self.k
        if changed:
            self.since = self.k

    def _restart(self, image: np.ndarray) -> SsdResult | None:
        """A new tracker on ``image`` (the video's first frame again), at the most trackable
        window as at the start; None, or the lost result saying why it cannot start."""
        n = int(self.params["window"])
        try:
            self.rect = ssd_window(image, n)
            self.tracker = SsdTracker(image, self.rect, settings_of(self.params))
        except ValueError as err:
            c = self.tracker.centre.copy()
            return SsdResult(False, f"the video began again and {err}", c, np.eye(2),
                             math.nan, c)  # fmt: skip
        self.restarts += 1
        self.template_k = 0  # the first frame's again
        return None

    def step(self) -> Frame:
        """The next frame of the video, tracked (a lost window stays lost: the loop stops)."""
        self.k += 1
        image, restarted = next_frame(self.feed, self.k)
        failed = self._restart(image) if restarted else None
        r = failed if failed is not None else self.tracker.update(image)
        if not r.ok:
            self.losses += 1
        self.last = Frame(self.k, image, None, None, r, restarted, None)
        return self.last
