"""Stage 2 from the camera image: the features a tracker finds in what the camera saw
(tutorial VI; VI-D's first method for dots: threshold and moments).

The sense stage gives the true pose of the target; this stage renders the true camera's image
of it (``picture``: a BGR image, or None when the target is behind the camera), applies the
image conditions (light, blur, an occluder, sensor noise drawn from the run's seeded
generator: :mod:`app.imaging.conditions`) and lets a :class:`~app.tracking.blobs.DotTracker`
find every point of every point set in its search window. The windows start on the true
projections of the first sample (the hand-placed windows of VI: "initial positioning of each
window typically presupposes an automated or human-supplied solution"); each sample then
searches around the dot's last position, VI-C's simplest predictor. A dot the tracker loses
stops the run with the tracker's reason, naming the dot.

With ``coast_samples > 0``, each dot has VI-D's observer
(:class:`~app.tracking.observer.Observer`): it predicts the dot from its observed motion
(``predictor``: an alpha-beta filter by default), centres the dot's window on the prediction,
and when the dot disappears (covered, or outside its window) the prediction stands in for the
measurement for up to ``coast_samples`` samples; then the run stops, naming the dot. While a
dot is measured, the feature is the measurement itself (the filter only predicts), so a run
that never loses a dot has the same features with or without the observer (to rounding: its
windows sit on the predictions, and a dot wholly inside either window gives the same moments).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from app.core.fault import ServoFault
from app.imaging.conditions import ImageConditions, apply_conditions, to_grey
from app.sim.pipeline import LoopSettings, Seen
from app.tracking.blobs import DotSettings, DotsResult, DotTracker
from app.tracking.observer import Observer, TrackState
from app.tracking.predict import PredictorKind

__all__ = ["TrackedDots"]


class TrackedDots:
    """The measured features: dots tracked in the rendered, conditioned camera image.

    ``picture(seen) -> BGR image | None`` renders what the true camera sees. ``settings``
    (the tracker's) and ``conditions`` may be replaced between two ticks. After each sample,
    ``image`` is the grey image the tracker worked on, ``result`` what it found, ``features``
    what the law was given (found, or predicted for the dots in ``coasting``).
    """

    def __init__(
        self,
        picture: Callable[[Seen], np.ndarray | None],
        settings: DotSettings | None = None,
        conditions: ImageConditions | None = None,
    ):
        self.picture = picture
        self.settings = settings or DotSettings()
        self.conditions = conditions or ImageConditions()
        self.tracker: DotTracker | None = None
        self.image: np.ndarray | None = None
        self.result: DotsResult | None = None
        self.coast_samples = 0  # samples a lost dot is predicted before the run stops (0: none)
        self.predictor = PredictorKind.ALPHA_BETA  # the observers' (when coast_samples > 0)
        self.observers: list[Observer] | None = None
        self.coasting: tuple[int, ...] = ()  # the dots predicted, not measured, this sample
        self.coasted = 0  # dot-samples predicted instead of measured, over the run
        self.features: np.ndarray | None = None  # (N,2) what this sample gave the law [px]

    def extract(
        self, seen: Seen, rng: np.random.Generator, settings: LoopSettings
    ) -> dict[str, np.ndarray]:
        bgr = self.picture(seen)
        if bgr is None:
            raise ServoFault("the target is (partly) behind the camera: there is no image")
        self.image = image = apply_conditions(to_grey(bgr), self.conditions, rng)
        if self.tracker is None:
            truth = np.concatenate([p.px for p in seen.projections.values()])
            try:
                self.tracker = DotTracker(image, truth, self.settings)
            except ValueError as err:
                raise ServoFault(f"the tracker could not start: {err}") from None
        self.tracker.settings = self.settings
        if self.coast_samples > 0:
            centres = self._observed(image, settings.period)
        else:
            self.observers, self.coasting = None, ()
            self.result = result = self.tracker.update(image)
            if not result.ok:
                raise ServoFault(f"the tracker lost a dot in the image: {result.reason}")
            centres = result.centres
        self.features = centres
        out, start = {}, 0
        for name, proj in seen.projections.items():
            n = len(proj.px)
            out[name] = centres[start : start + n].copy()
            start += n
        return out

    def _observed(self, image: np.ndarray, period_s: float) -> np.ndarray:
        """The dots through their observers: measured where found, predicted where not."""
        if self.observers is None:  # started at the dots' last positions
            gate = self.settings.window_px / 2.0
            self.observers = [
                Observer.of(self.predictor, c, period_s, self.coast_samples, gate, f"dot {i}")
                for i, c in enumerate(self.tracker.centres)
            ]
        for o in self.observers:
            o.max_coast = self.coast_samples
        predicted = np.array([o.predict() for o in self.observers])
        self.result = result = self.tracker.update(image, predicted)
        centres, coasting = result.centres.copy(), []
        for i, o in enumerate(self.observers):
            found = i not in result.lost
            seen = o.update(result.centres[i] if found else None, result.reasons.get(i, ""))
            if not seen.ok:
                raise ServoFault(f"the tracker lost a dot in the image: {seen.reason}")
            if seen.state == TrackState.COASTING:
                centres[i] = seen.position
                coasting.append(i)
        self.coasting = tuple(coasting)
        self.coasted += len(coasting)
        return centres
