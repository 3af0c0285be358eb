"""The servo loop as the tutorial draws it: one pipeline of swappable stages (Sections III, VII).

One tick at sample period ``T`` (dynamic look-and-move, Fig. 4):

1. **sense** (:class:`Sense`): the true world gives what the true camera sees: projections
   of the target's points (or, in a stage to come, a rendered image);
2. **extract** (:class:`Extract`): the measured features (true pixels + seeded noise, or a
   tracker's);
3. **estimate** (:class:`Estimate`): what the controller believes beyond the features
   (nothing, a pose by PnP, a filter); calibration errors live in the believed models of
   stages 3-5, never in the world;
4. **law** (:class:`Law`): a velocity screw, with the frame it is expressed in, and the
   columns the law records (its error, its Jacobian's condition);
5. **act** (:class:`Act`): the screw passes the latency line (whole samples and a fraction,
   :class:`~app.sim.latency.LatencyLine`) and the device realises it over the period.

A new capability is a new stage, never a new loop. A run is a pure function of the world, the
stages, the settings and the seed. It never raises on a bad state: any stage may raise
:class:`~app.core.fault.ServoFault`, whose message becomes the run's ``stop_reason``.
Everything is recorded into one :class:`~app.sim.trace.Trace`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from app.core.camera import Projection
from app.core.fault import ServoFault, command_fault
from app.sim.latency import LatencyLine
from app.sim.trace import Trace, TraceRecorder

__all__ = [
    "Act",
    "Command",
    "Estimate",
    "Extract",
    "Law",
    "LoopSettings",
    "Pipeline",
    "RunState",
    "Seen",
    "Sense",
]


@dataclass
class LoopSettings:
    """The loop's own knobs; the UI may change any of them between two ticks."""

    period: float = 0.04  # T [s]
    delay_frames: float = 0.0  # latency between the image and the applied command [samples]
    noise_px: float = 0.0  # std of the Gaussian noise on each measured coordinate [px]
    max_steps: int = 1000  # samples recorded before the run gives up
    tolerance_px: float = 0.5  # converged when ||f_d - f|| falls below this [px] (noise-free)
    stop_on_convergence: bool = True

    def take(self, params) -> None:
        """Set the knobs that the parameter values ``params`` name (the rest stay)."""
        for name in ("period", "delay_frames", "noise_px", "tolerance_px", "max_steps"):
            if name in params:
                setattr(self, name, params[name])

    def effective_tolerance(self, n_coordinates: int) -> float:
        """The convergence threshold [px]: ``tolerance_px``, or 3 sigma of the noise floor.

        With noise of std ``s`` on each of ``n`` coordinates, a perfect pose still shows
        ``||e|| ~ s sqrt(n)``; the threshold is raised to ``3 s sqrt(n)``.
        """
        return max(self.tolerance_px, 3.0 * self.noise_px * math.sqrt(n_coordinates))


class RunState:
    """What every lesson loop shares (the state the runner and the UI read):

    ``k`` samples taken, ``t`` [s] the time of the next sample, ``stop_reason`` (None while
    the run goes on), ``stopped``, ``converged``; ``view()`` through the ``draw`` the course
    gives; ``reset()`` through the ``restart`` the course gives (see
    :meth:`app.course.lesson.Lesson.start`).
    """

    k: int
    stop_reason: str | None
    settings: LoopSettings
    draw: Callable[[Any], Any] | None = None  # what the course shows of the loop: loop -> View
    restart: Callable[[], Any] | None = None  # a new loop from the same start and settings

    @property
    def t(self) -> float:
        """Time of the next sample [s]."""
        return self.k * self.settings.period

    @property
    def stopped(self) -> bool:
        return self.stop_reason is not None

    @property
    def converged(self) -> bool:
        return self.stop_reason == "converged"

    def _stop(self, reason: str) -> bool:
        """End the run with ``reason``; False, for ``return self._stop(...)`` in ``step``."""
        self.stop_reason = reason
        return False

    def view(self) -> Any:
        """What the browser shows of this loop now: its ``draw(loop)`` (None without one)."""
        return None if self.draw is None else self.draw(self)

    def reset(self) -> None:
        """Back to the start of the run with the parameters in force: this object becomes a
        fresh build of itself (``restart()``), so whoever holds it sees the new run."""
        if self.restart is None:
            raise RuntimeError(f"this {type(self).__name__} was not built with a restart")
        fresh = self.restart()
        vars(self).clear()
        vars(self).update(vars(fresh))

    def metrics(self) -> dict:
        """What the run achieved (``vservo run`` prints it): its trace's metrics."""
        return self.trace().metrics()


# --- what flows between the stages -------------------------------------------------------


@dataclass
class Seen:
    """What the true camera gave at one sample (stage 1).

    ``projections``: named point sets (e.g. ``"target"``, ``"marker"``), in the order the
    controller uses them; ``T_cam_target``: the true target pose; ``extra``: anything else a
    later stage or the record needs (``T_world_cam``, ``T_cam_marker``).
    """

    T_cam_target: np.ndarray
    projections: dict[str, Projection]
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def depth(self) -> np.ndarray:
        """The true depths of every point used [m], in order."""
        return np.concatenate([p.depth for p in self.projections.values()])


@dataclass
class Command:
    """What the law decided at one sample (stage 4).

    ``screw``: ``[T; Omega]`` [m/s, rad/s] in the frame the act stage resolves it in;
    ``columns``: this sample's values of the law's record columns (``velocity_cam``,
    ``features_desired_px``, ``error_norm``, ``condition`` and any extra); ``converged``:
    the law's own criterion is met (the run stops before acting); ``stop``: a reason to end
    the run after recording this sample (a diverging error, a time limit).
    """

    screw: np.ndarray
    columns: dict[str, Any]
    converged: bool = False
    stop: str | None = None  # the law ends the run here (recorded, not acted on)


class Sense(Protocol):
    def sense(self, world) -> Seen:
        """What the true camera sees of ``world`` now; :class:`ServoFault` if it cannot be
        used (a point behind the camera, a feature out of the image, a runaway camera)."""


class Extract(Protocol):
    def extract(
        self, seen: Seen, rng: np.random.Generator, settings: LoopSettings
    ) -> dict[str, np.ndarray]:
        """The measured features [px] of each point set of ``seen``, by name."""


class Estimate(Protocol):
    def estimate(self, seen: Seen, features: dict[str, np.ndarray]) -> Any:
        """What the controller believes beyond the features (None: nothing);
        :class:`ServoFault` if it cannot be had."""


class Law(Protocol):
    def meta(self, settings: LoopSettings) -> dict:
        """What the record's metadata says of the law now (its tolerances)."""

    def command(
        self, seen: Seen, features: dict[str, np.ndarray], belief: Any, settings: LoopSettings
    ) -> Command:
        """The command of this sample."""


class Act(Protocol):
    def act(self, world, screw: np.ndarray, duration: float) -> bool:
        """Realise ``screw`` on the world's device for ``duration`` [s]; True if a joint
        velocity or position limit was hit."""


class NoEstimate:
    """Stage 3 for a law that works on the features alone (IBVS)."""

    def estimate(self, seen: Seen, features: dict[str, np.ndarray]) -> None:
        return None


class Pipeline(RunState):
    """The servo loop: ``world`` and the five stages, ticked by :meth:`step` (the UI) or
    :meth:`run` (headless).

    ``columns``: the record's columns and their sample shapes
    (:func:`~app.sim.trace.servo_columns` for a servo loop's). The pipeline fills ``t``,
    ``T_cam_target``, ``features_px`` (the measured features), ``depth`` (true), ``q`` (the
    device's joints) and ``limited`` (set after acting) where the schema has them; the law's
    :attr:`Command.columns` give the rest. ``kind`` names the trace's metrics.
    ``command_width``: the size of a command (6 for a screw), for the latency line's rest.
    """

    def __init__(
        self,
        world,
        sense: Sense,
        extract: Extract,
        estimate: Estimate,
        law: Law,
        act: Act,
        settings: LoopSettings,
        columns: dict[str, tuple[int, ...]],
        seed: int = 0,
        meta: dict | None = None,
        draw: Callable[[Any], Any] | None = None,
        kind: str = "ibvs",
        command_width: int = 6,
    ):
        self.world = world
        self.sense, self.extract, self.estimate = sense, extract, estimate
        self.law, self.act = law, act
        self.settings = settings
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.latency = LatencyLine(settings.delay_frames, command_width)
        self.draw = draw
        self.k = 0  # samples taken
        self.stop_reason: str | None = None
        self.recorder = TraceRecorder(dict(meta or {}), columns, kind)
        for key, value in law.meta(settings).items():  # a record made before any sample
            self.recorder.meta.setdefault(key, value)
        self.belief: Any = None  # the latest estimate (stage 3), for the view

    def step(self) -> bool:
        """Take one sample and act on it; False once the run has stopped."""
        if self.stopped:
            return False
        s = self.settings
        if self.k >= s.max_steps:
            return self._stop(f"max_steps ({s.max_steps}) reached without converging")
        self.latency.set_delay(s.delay_frames)
        self.recorder.meta.update(self.law.meta(s))
        try:
            seen = self.sense.sense(self.world)  # 1
            features = self.extract.extract(seen, self.rng, s)  # 2
            belief = self.estimate.estimate(seen, features)  # 3
            self.belief = belief
            command = self.law.command(seen, features, belief, s)  # 4
        except ServoFault as fault:
            return self._stop(str(fault))
        except np.linalg.LinAlgError as err:
            return self._stop(f"the control law failed: {err}")
        fault = command_fault(command.screw)
        if fault is not None:
            return self._stop(fault)

        self.recorder.append(**self._row(seen, features, command))
        self.k += 1
        if command.stop is not None:
            return self._stop(command.stop)
        if s.stop_on_convergence and command.converged:
            return self._stop("converged")

        limited = False  # 5
        for piece, fraction in self.latency.push(command.screw):
            limited |= self.act.act(self.world, piece, fraction * s.period)
        if "limited" in self.recorder.rows:
            self.recorder.rows["limited"][-1] = limited
        self.acted()
        return not self.stopped  # acted() may end the run on what the act stage did

    def acted(self) -> None:
        """After stage 5 of a sample: a loop whose act stage decides part of the sample's
        record (e.g. the joint command it applied) completes the row here; nothing here."""

    def _row(self, seen: Seen, features: dict[str, np.ndarray], command: Command) -> dict:
        """This sample's record: what the pipeline knows, then the law's columns."""
        shapes = self.recorder.shapes
        row: dict[str, Any] = {"t": self.t}
        if "T_cam_target" in shapes:
            row["T_cam_target"] = seen.T_cam_target
        if "features_px" in shapes:
            row["features_px"] = np.concatenate(list(features.values())).reshape(-1)
        if "depth" in shapes:
            row["depth"] = seen.depth
        if "limited" in shapes:
            row["limited"] = False
        if "q" in shapes:
            row["q"] = self.world.device.q.copy()
        row.update(command.columns)
        return row

    @property
    def meta(self) -> dict:
        """The record's metadata (lesson, parameters, seed, beliefs)."""
        return self.recorder.meta

    def run(self) -> Trace:
        """Step until the run stops; the trace of the whole run."""
        while self.step():
            pass
        return self.trace()

    def trace(self) -> Trace:
        """The record so far (``stop_reason`` is "running" until the run stops)."""
        return self.recorder.finish(self.stop_reason or "running")

    def csv(self) -> str:
        """The run so far as CSV (the trace's columns)."""
        return self.trace().to_csv()
