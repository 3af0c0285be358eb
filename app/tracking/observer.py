"""An observer that coasts on its prediction when a feature disappears (tutorial VI-D, VI-C).

VI-D: "Solutions to [occlusion] include intelligent observers that note the disappearance of
features and continue to predict their locations based on previously observed motion." An
:class:`Observer` wraps one feature's :class:`~app.tracking.predict.Predictor`. Each period:

1. :meth:`Observer.predict` says where to search (the centre of the search window);
2. the tracker measures there, or fails;
3. :meth:`Observer.update` takes the measurement, or None (with the tracker's reason).

States (:class:`TrackState`): ``tracking`` (measured this period); ``coasting`` (no measurement
for 1 to ``max_coast`` periods: the prediction stands for the measurement and the window keeps
moving with it); ``lost`` (more than ``max_coast`` periods without one: the observer *gives
up*, says why, and holds the window at the last prediction, since an extrapolation that long is
no longer trusted). A measurement in ``coasting`` is a re-acquisition (the filter corrects as
usual); one in ``lost`` re-acquires with a fresh predictor started at it (its velocity is not
known). ``gate`` [unit]: a measurement farther than this from the prediction is refused as a
wrong match (a covered dot's remnant, a distractor), as if there were none.

Coasting a constant-velocity target: after ``k`` periods the prediction's error is
``e_x + k T e_v`` (the estimate's errors when the feature disappeared), of std
:func:`~app.tracking.predict.coast_std` ``(P, T, k)`` for a steady alpha-beta filter whose
covariance ``P`` is :func:`~app.tracking.predict.alpha_beta_covariance`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from app.core.choice import Choice
from app.tracking.predict import Predictor, make_predictor

__all__ = ["Hold", "Observation", "Observer", "TrackState"]


class TrackState(Choice):
    TRACKING = "tracking"  # measured this period
    COASTING = "coasting"  # no measurement: the prediction stands in for it
    LOST = "lost"  # given up after max_coast periods without a measurement


@dataclass(frozen=True)
class Observation:
    """One period of an :class:`Observer`: its ``state``, the ``position`` it believes
    (filtered when measured, predicted when coasting, held when lost), the ``predicted`` centre
    of this period's search window, the periods ``coasted`` without a measurement so far,
    ``event`` (one sentence when the state changed this period, else empty) and ``reason``
    (why it is not tracking; empty when it is)."""

    state: TrackState
    position: np.ndarray
    predicted: np.ndarray
    coasted: int
    event: str = ""
    reason: str = ""

    @property
    def ok(self) -> bool:
        """Whether the observer still has the feature (tracking or coasting)."""
        return self.state != TrackState.LOST


class Hold:
    """The predictor of "no prediction": the window stays at the last position."""

    kind = "none"

    def __init__(self, x0, period_s: float = 1.0):
        self.position = np.array(x0, dtype=float).reshape(-1)
        self.velocity = np.zeros_like(self.position)
        self.period_s = period_s
        self.coasted = 0

    def predict(self) -> np.ndarray:
        return self.position.copy()

    def correct(self, measured) -> np.ndarray:
        self.position = np.array(measured, dtype=float).reshape(-1)
        self.coasted = 0
        return self.position.copy()

    def coast(self) -> None:
        self.coasted += 1


class Observer:
    """One feature's observer (module docstring). ``new_predictor(x0)`` makes the predictor
    (at the start, and again on a re-acquisition after giving up; None: :class:`Hold`);
    ``x0`` the first measured position; ``max_coast`` the periods it predicts without a
    measurement before it gives up; ``name`` names the feature in its sentences."""

    def __init__(
        self,
        new_predictor: Callable[[np.ndarray], Predictor | None],
        x0,
        max_coast: int,
        gate: float = np.inf,
        name: str = "the feature",
        period_s: float = 1.0,
    ):
        if int(max_coast) != max_coast or max_coast < 0:
            raise ValueError(f"max_coast must be a whole number >= 0, got {max_coast!r}")
        if not gate > 0:
            raise ValueError(f"gate must be positive, got {gate!r}")
        self._new = new_predictor
        self.max_coast = int(max_coast)
        self.gate = float(gate)
        self.name = name
        self.period_s = float(period_s)
        self.predictor = self._make(np.asarray(x0, dtype=float))
        self.state = TrackState.TRACKING
        self.coasted = 0
        self.predicted = self.predictor.position.copy()
        self.lost_at_period = 0  # how many periods were coasted when it gave up
        self.reason = ""

    def _make(self, x0: np.ndarray) -> Predictor:
        p = self._new(x0)
        return Hold(x0, self.period_s) if p is None else p

    @classmethod
    def of(
        cls,
        kind,
        x0,
        period_s: float,
        max_coast: int,
        gate: float = np.inf,
        name: str = "the feature",
        **tuning,
    ) -> Observer:
        """An observer on :func:`~app.tracking.predict.make_predictor` ``(kind, ...)``."""
        return cls(
            lambda x: make_predictor(kind, x, period_s, **tuning), x0, max_coast, gate, name,
            period_s,
        )  # fmt: skip

    @property
    def position(self) -> np.ndarray:
        return self.predictor.position.copy()

    @property
    def velocity(self) -> np.ndarray:
        return self.predictor.velocity.copy()

    def predict(self) -> np.ndarray:
        """Advance one period; where to search (lost: the held last prediction)."""
        if self.state != TrackState.LOST:
            self.predicted = self.predictor.predict()
        return self.predicted.copy()

    def update(self, measured=None, why: str = "") -> Observation:
        """This period's measurement (None, or NaN: the tracker found nothing; ``why`` says
        why)."""
        if measured is not None:
            z = np.asarray(measured, dtype=float).reshape(-1)
            if not np.all(np.isfinite(z)):
                measured, why = None, why or "no finite measurement"
            else:
                miss = float(np.linalg.norm(z - self.predicted))
                if miss > self.gate:
                    measured = None
                    why = (
                        f"measured {miss:.1f} px from its prediction, beyond the {self.gate:g} gate"
                    )
        if measured is not None:
            return self._measured(z)
        return self._missed(why or "no measurement")

    def _measured(self, z: np.ndarray) -> Observation:
        event = ""
        if self.state == TrackState.LOST:
            event = (
                f"{self.name} re-acquired after {self.coasted} periods unseen "
                f"(gave up at {self.lost_at_period}); its filter starts again"
            )
            self.predictor = self._make(z)
            self.predicted = z.copy()
        else:
            if self.state == TrackState.COASTING:
                event = f"{self.name} re-acquired after coasting {self.coasted} periods"
            self.predictor.correct(z)
        self.state = TrackState.TRACKING
        self.coasted = 0
        self.reason = ""
        return Observation(self.state, self.position, self.predicted.copy(), 0, event)

    def _missed(self, why: str) -> Observation:
        self.coasted += 1
        event = ""
        if self.state == TrackState.TRACKING:
            self.state = TrackState.COASTING
            event = f"{self.name} disappeared ({why}): coasting on its prediction"
        if self.state == TrackState.COASTING:
            self.predictor.coast()
            if self.coasted > self.max_coast:
                self.state = TrackState.LOST
                self.lost_at_period = self.coasted
                self.reason = (
                    f"{self.name} gave up: {self.coasted} periods without a measurement, more "
                    f"than max_coast = {self.max_coast} (last: {why})"
                )
                event = self.reason
            else:
                self.reason = f"{self.name} coasting for {self.coasted} periods ({why})"
        held = self.predicted.copy()
        if self.state == TrackState.COASTING:
            held = self.position
        return Observation(self.state, held, self.predicted.copy(), self.coasted, event,
                           self.reason)  # fmt: skip

    def reacquire(self, position) -> None:
        """Start again at ``position`` (a new detection from elsewhere)."""
        z = np.asarray(position, dtype=float).reshape(-1)
        self.predictor = self._make(z)
        self.predicted = z.copy()
        self.state = TrackState.TRACKING
        self.coasted = 0
        self.reason = ""
