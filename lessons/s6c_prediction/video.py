"""Lesson 6c on the server's video (``vservo serve --video PATH``, ``images = video``): the
same dot tracker, predictors and observers as the rendered scene, on frames with no truth.

Frame ``k`` is the feed's (:mod:`app.course.frame_feed`: ``k mod count`` for a file, the
latest frame for a camera). On frame 0 the dots are seeded by
:func:`app.tracking.auto_init.dark_blobs`: the largest compact dark regions, as many as it
finds up to the card's three (largest first: dot 0 is the largest). Each frame after it runs
as :meth:`lessons.s6c_prediction.scene.Tracking.step` does: every dot's observer predicts
where to search, the tracker measures in a window centred there, the observer takes the
measurement or coasts (VI-D), and gives up after ``max_coast`` frames unseen. Where a file
starts again (:meth:`~app.course.frame_feed.Feed.restarts`) the jump from its last frame to
its first is no motion: the dots are seeded afresh on that frame and the filters start again.

What only the rendered scene has is ignored here (:data:`IGNORED`: the card's motion, its
speed and the occluding card), and ``predictor = commanded`` has no command to use (the
video's motion is not commanded): its windows stay at the last position, as with none. The
image noise and the centroid jitter act on the video as on the rendered scene. There is no
truth: a :class:`~lessons.s6c_prediction.scene.Frame`'s ``truth``, ``true_velocity`` and
``true_accel`` are NaN, and what the tracker can see of its own miss is the innovation,
measured - predicted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from app.course.lesson import ParamError
from app.tracking.auto_init import dark_blobs
from app.tracking.blobs import DotSettings, DotTracker
from app.tracking.observer import Observer, TrackState
from lessons.s6c_prediction.scene import OFFSETS_PX, PERIOD, Frame, Prediction, new_predictor

__all__ = ["IGNORED", "MOST_DOTS", "FeedStats", "VideoTracking", "find_seeds", "video_predictor"]

MOST_DOTS = len(OFFSETS_PX)  # the card's three dots: at most as many on a video
IGNORED = ("motion", "speed_px", "occluder", "occlusion_frames")  # the rendered scene's only
CAMERA_RUN_STEPS = 250  # a headless run on a camera: 10 s of frames


def find_seeds(image, most: int = MOST_DOTS) -> np.ndarray:
    """The centroids (n, 2) [px] of the largest compact dark regions of ``image`` (largest
    first), as many as :func:`~app.tracking.auto_init.dark_blobs` finds, up to ``most``;
    ``ValueError`` (its one line, for one dot) if it finds none."""
    if int(most) < 1:
        raise ValueError(f"no dots asked for (most = {most})")
    for n in range(int(most), 1, -1):
        try:
            return dark_blobs(image, n)
        except ValueError:
            pass
    return dark_blobs(image, 1)


def video_predictor(params):
    """``x0 -> Predictor`` (None: hold the last position) for a video: the lesson's, except
    ``commanded``, which has no command here and holds like none."""
    if params["predictor"] == Prediction.COMMANDED:
        return lambda x0: None
    return new_predictor(params)


class VideoTracking:
    """The dots of the server's video, their tracker and their observers, frame by frame; the
    face :class:`~lessons.s6c_prediction.scene.Tracking` shows the loop and the view
    (``params``, ``k``, ``image``, ``tracker``, ``observers``, ``last``, :meth:`step`,
    :meth:`configure`, :meth:`set_window`), plus ``feed`` and ``radius_px`` (the dots'
    radius from their areas on the frame they were seeded on: the largest, sqrt(area / pi)).
    :class:`~app.course.lesson.ParamError` (one line) if frame 0 has no dot or a dot does not
    fit its window; ``ValueError`` for unstable gains, as on the rendered scene."""

    def __init__(self, params, feed):
        self.params = dict(params)
        self.feed = feed
        self.settings = DotSettings(window_px=int(params["window_px"]))
        self.k = 0
        self.restarts = 0
        video_predictor(params)(np.zeros(2))  # the gains: ValueError as on the rendered scene
        clean = feed.frame(0)
        self.image = self._noisy(clean, 0)
        try:
            self._seed(clean, ())
        except ValueError as err:
            raise ParamError(f"images=video: {err}") from None

    # --- the frames ------------------------------------------------------------------------
    def _noisy(self, clean: np.ndarray, k: int) -> np.ndarray:
        """The frame with the lesson's image noise (seeded by the frame), or as it is."""
        std = float(self.params["noise"])
        if std <= 0.0:
            return clean
        rng = np.random.default_rng((int(self.params["seed"]), k, 2))
        return np.clip(clean + std * rng.standard_normal(clean.shape), 0.0, 255.0)

    def _seed(self, clean: np.ndarray, events: tuple[str, ...]) -> Frame:
        """Seed the dots on this frame (``clean``: as read; ``self.image``: what the tracker
        sees), with fresh observers: the record of this frame (no prediction was used: the
        windows are where the dots were found)."""
        seeds = find_seeds(clean)
        tracker = DotTracker(self.image, seeds, self.settings)  # ValueError: a seed's window
        first = tracker.update(self.image)
        self.tracker = tracker
        self.radius_px = float(math.sqrt(np.nanmax(first.areas) / math.pi))
        make = video_predictor(self.params)
        max_coast = int(self.params["max_coast"])
        self.observers = [
            Observer(make, c, max_coast, name=f"dot {i}", period_s=PERIOD)
            for i, c in enumerate(tracker.centres)
        ]
        n = len(seeds)
        centres = tracker.centres.copy()
        nan2 = np.full(2, np.nan)
        self.last = Frame(self.k, self.k * PERIOD, np.full((n, 2), np.nan), centres.copy(),
                          centres.copy(), centres.copy(), np.zeros((n, 2)), nan2, nan2.copy(),
                          tuple(o.state for o in self.observers), (0,) * n, np.zeros(n, bool),
                          events, (), first.windows.copy())  # fmt: skip
        return self.last

    # --- the lesson's face -----------------------------------------------------------------
    def configure(self, params) -> None:
        """The live parameters: window, image noise, jitter, max_coast (the rendered scene's
        are ignored)."""
        self.params.update(params)
        self.set_window(params["window_px"])
        for obs in self.observers:
            obs.max_coast = int(params["max_coast"])

    def set_window(self, window_px: int) -> None:
        """A new search window size (live: the next frame uses it)."""
        self.settings = DotSettings(window_px=int(window_px))
        self.tracker.settings = self.settings

    def step(self) -> Frame:
        """The next frame: predict, read, measure, observe; or, where the file starts again,
        seed the dots afresh on it."""
        self.k += 1
        k, t = self.k, self.k * PERIOD
        clean = self.feed.frame(k)
        self.image = self._noisy(clean, k)
        note: tuple[str, ...] = ()
        if self.feed.restarts(k):
            self.restarts += 1
            try:
                return self._seed(clean, (
                    f"the video started again (its frame {self.feed.index(k)}): the dots "
                    "seeded afresh on it and the filters restarted, since the jump from its "
                    "last frame is no motion",
                ))  # fmt: skip
            except ValueError as err:
                note = (f"the video started again, but the dots could not be seeded afresh "
                        f"({err}): tracked on across the jump",)  # fmt: skip
        predicted = np.array([obs.predict() for obs in self.observers])
        result = self.tracker.update(self.image, predicted)
        measured = result.centres.copy()
        jitter = float(self.params["jitter_px"])
        if jitter > 0:  # a poorer feature: noise on every measured centroid, seeded by frame
            rng = np.random.default_rng((int(self.params["seed"]), k, 1))
            measured = measured + jitter * rng.standard_normal(measured.shape)
        events, reasons = list(note), []
        for i, obs in enumerate(self.observers):
            z, why = measured[i], ""
            if i in result.lost:
                z, why = None, result.reasons.get(i, "not found")
            o = obs.update(z, why)
            if o.event:
                events.append(o.event)
            if o.reason:
                reasons.append(o.reason)
        n = len(self.observers)
        nan2 = np.full(2, np.nan)
        self.last = Frame(
            k, t, np.full((n, 2), np.nan), predicted, measured,
            np.array([obs.position for obs in self.observers]),
            np.array([obs.velocity for obs in self.observers]),
            nan2, nan2.copy(),
            tuple(obs.state for obs in self.observers),
            tuple(obs.coasted for obs in self.observers), np.zeros(n, bool),
            tuple(events), tuple(reasons), result.windows.copy(),
        )  # fmt: skip
        return self.last


def innovation_px(f: Frame) -> np.ndarray:
    """|measured - predicted| [px] of each dot (NaN where not measured): the miss the tracker
    sees of its own window, with no truth."""
    return np.linalg.norm(f.measured - f.predicted, axis=1)


@dataclass
class FeedStats:
    """What a run on the video has shown so far (the readout and the metrics read it)."""

    frames: int = 0
    measured: int = 0  # dot-frames measured
    unmeasured: int = 0  # dot-frames coasted or given up
    worst_innovation_px: float = 0.0  # |measured - predicted| over the measured dot-frames
    restarts: int = 0  # frames where the video started again
    reacquired: int = 0
    gave_up: int = 0
    events: list[tuple[int, str]] = field(default_factory=list)

    def add(self, f: Frame) -> None:
        self.frames += 1
        for state in f.states:
            if state == TrackState.TRACKING:
                self.measured += 1
            else:
                self.unmeasured += 1
        innov = innovation_px(f)
        if np.isfinite(innov).any():
            self.worst_innovation_px = max(self.worst_innovation_px, float(np.nanmax(innov)))
        for e in f.events:
            self.events.append((f.k, e))
            if e.startswith("the video started again"):
                self.restarts += 1
            if "re-acquired" in e:
                self.reacquired += 1
            if "gave up" in e:
                self.gave_up += 1
