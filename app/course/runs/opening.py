"""Lesson 6d's run: VI-D's four methods tracking a circular opening on the same frames, against
the exact truth, with the first method's observer through an occlusion (VI-D, VI-C).

:class:`OpeningRun` renders frame ``k`` (:class:`~app.imaging.opening_scene.OpeningScene`),
lets each method that still has the opening update, and keeps, per method, the centre error
against the truth [px] (NaN once lost) and the sentence it lost the opening with. Method 1's
observer (``coast_samples > 0``): when the dark region cannot be measured (covered, cut by its
window), an alpha-beta filter's prediction stands in for it and the window moves on with it
(:class:`~app.tracking.observer.Observer`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from app.core.feature_params import Ellipse
from app.course.frame_feed import Feed
from app.course.lesson import ParamError
from app.imaging.opening_scene import OpeningConditions, OpeningScene
from app.tracking.auto_init import dark_ellipse
from app.tracking.observer import Observer, TrackState
from app.tracking.opening_methods import Estimate, Method, Moments, make_methods
from app.tracking.predict import PredictorKind

__all__ = ["METHODS", "Frame", "OpeningRun"]

METHODS = tuple(Method)
SELECTION_DIRECTION = np.array([0.77, -0.64])  # where the student's box is off the centre


@dataclass
class Frame:
    """One frame of the run: its time [s], image, the truth, each method's estimate."""

    t: float
    image: np.ndarray
    truth: Ellipse | None  # None on the server's video: no truth
    estimates: dict[Method, Estimate]
    coasting: bool = False  # method 1's observer predicted instead of measuring


@dataclass
class OpeningRun:
    """The four methods on the opening's frames (module doc).

    ``conditions`` and ``coast_samples`` may change between two frames; ``methods`` limits
    which methods run (a check that needs two runs two). ``feed``: frames from the server's
    video (:mod:`app.course.frame_feed`) instead of the rendered scene: no truth (the errors
    are NaN, the conditions do not apply), the opening found in the first frame by
    :func:`~app.tracking.auto_init.dark_ellipse`, and found again where the video restarts.
    """

    conditions: OpeningConditions = field(default_factory=OpeningConditions)
    selection_offset_px: float = 7.8  # how far the student's box is off the centre (method 3)
    coast_samples: int = 0  # method 1's observer: frames predicted before it gives up (0: none)
    period_s: float = 0.04  # [s] between frames
    methods: tuple[Method, ...] = METHODS
    seed: int = 0
    feed: Feed | None = None

    def __post_init__(self):
        self.scene = OpeningScene(self.seed)
        self.k = 0
        self.errors: dict[Method, list[float]] = {m: [] for m in self.methods}
        if self.feed is None:
            self._start(self.scene.image(0.0, self.conditions, 0),
                        self.scene.truth(0.0, self.conditions))  # fmt: skip
        else:
            self._start_on_video(0)
        self.coasted = 0  # frames method 1's observer predicted
        self.reacquired = 0  # times it measured the opening again after coasting
        self.last: Frame | None = None

    def _start(self, image: np.ndarray, start: Ellipse) -> None:
        """The methods started on ``image`` with the opening at ``start``."""
        offset = self.selection_offset_px * SELECTION_DIRECTION
        made = make_methods(image, start, offset)
        self.trackers = {m: made[m] for m in self.methods}
        self.lost: dict[Method, tuple[int, str]] = {
            m: (self.k, f"could not start: {t}")
            for m, t in self.trackers.items()
            if isinstance(t, str)
        }
        self.observer: Observer | None = None

    def _start_on_video(self, k: int) -> None:
        """The methods started on the video's frame ``k``, the opening found in it."""
        image = self.feed.frame(k)
        try:
            start = dark_ellipse(image)
        except ValueError as err:
            raise ParamError(f"images: in frame {k} of the video, {err}") from None
        self._start(image, start)

    @property
    def t(self) -> float:
        return self.k * self.period_s

    def step(self) -> Frame:
        """Render the next frame and run every method that still has the opening."""
        self.k += 1
        t = self.t
        if self.feed is None:
            image = self.scene.image(t, self.conditions, self.k)
            truth = self.scene.truth(t, self.conditions)
        else:
            image, truth = self.feed.frame(self.k), None
            if self.feed.restarts(self.k):  # the video begins again: not a motion
                self._start_on_video(self.k)
        estimates, coasting = {}, False
        for method, tracker in self.trackers.items():
            if method in self.lost:
                estimates[method] = Estimate(np.full(2, np.nan), False, self.lost[method][1])
                continue
            if method == Method.MOMENTS and self.coast_samples > 0:
                est, coasting = self._observed(tracker, image)
            else:
                est = tracker.update(image)
            estimates[method] = est
            if not est.ok:
                self.lost[method] = (self.k, est.reason)
        for method in self.methods:
            e = estimates[method]
            known = e.ok and truth is not None
            err = float(np.linalg.norm(e.centre - truth.centre)) if known else np.nan
            self.errors[method].append(err)
        self.last = Frame(t, image, truth, estimates, coasting)
        return self.last

    def _observed(self, tracker: Moments, image: np.ndarray) -> tuple[Estimate, bool]:
        """Method 1 through its observer: measured, or predicted while it cannot measure."""
        if self.observer is None:
            self.observer = Observer.of(
                PredictorKind.ALPHA_BETA, tracker.tracker.centres[0], self.period_s,
                self.coast_samples, tracker.settings.window_px / 2.0, "the opening",
            )  # fmt: skip
        o = self.observer
        o.max_coast = self.coast_samples
        predicted = o.predict()
        est = tracker.update(image, predicted)
        seen = o.update(est.centre if est.ok else None, est.reason)
        if seen.event.startswith("the opening re-acquired"):
            self.reacquired += 1
        if not seen.ok:
            return Estimate(np.full(2, np.nan), False, seen.reason), False
        if seen.state == TrackState.COASTING:
            self.coasted += 1
            est = Estimate(seen.position, True, "coasting on its prediction: " + est.reason,
                           outline=est.outline)  # fmt: skip
            return est, True
        return est, False

    def error_summary(self, method: Method, frames: slice = slice(None)) -> dict:
        """A method's errors over ``frames``: max and mean [px] while it had the opening,
        and the frame it lost it at (None if it did not)."""
        e = np.array(self.errors[method][frames], dtype=float)
        held = e[np.isfinite(e)]
        lost = self.lost.get(method)
        return {
            "max_px": float(held.max()) if held.size else np.nan,
            "mean_px": float(held.mean()) if held.size else np.nan,
            "lost_at": lost[0] if lost else None,
            "reason": lost[1] if lost else "",
        }
