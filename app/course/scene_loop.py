"""The loop of a lesson that has no servo law: a scene the student changes and watches.

It has the face the runner drives (``step``, ``k``, ``t``, ``settings.period``, ``stopped``,
``converged``, ``stop_reason``, ``view``, ``csv``), like :class:`~app.sim.servo_loop.ServoLoop`. The
lesson gives ``draw(loop) -> View`` and, if its scene moves with time, ``advance(loop, dt)``;
``configure`` changes ``loop.params`` (live parameters act at the next view); a static scene
may give ``measure(loop) -> dict``, recorded at the start and after every change (and its
headless metrics). Whatever is recorded with :meth:`SceneLoop.record` is the run's
:class:`~app.sim.trace.Trace` (kind ``scene``, one column per recorded name).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from app.course.view import View
from app.sim.pipeline import LoopSettings, RunState
from app.sim.trace import Trace

__all__ = ["SceneLoop"]


class SceneLoop(RunState):
    """A lesson's scene in time. ``params``: the lesson's parameter values (kept up to date)."""

    def __init__(
        self,
        params: Mapping[str, Any],
        draw: Callable[[SceneLoop], View],
        advance: Callable[[SceneLoop, float], None] | None = None,
        period: float = 0.04,  # [s]
        max_steps: int = 100_000,
        run_steps: int = 1,
        metrics: Callable[[SceneLoop], dict] | None = None,
        measure: Callable[[SceneLoop], dict] | None = None,
    ):
        self.params = dict(params)
        self.draw = draw
        self.advance = advance
        self.run_steps = run_steps  # what a headless run (`vservo run`) takes
        self._metrics = metrics
        self.settings = LoopSettings(period=period, max_steps=max_steps)
        self.state: dict[str, Any] = {}  # the lesson's own state
        self.rows: list[dict[str, float]] = []
        self.meta: dict[str, Any] = {}  # the trace's metadata (its params come from self.params)
        self.k = 0
        self.stop_reason: str | None = None
        self._measure = measure  # numbers of the current setting: a record row per change
        if measure is not None:
            self._metrics = self._metrics or measure
            self.record(**measure(self))

    @property
    def animated(self) -> bool:
        """Whether time changes the scene (else the browser shows no run controls)."""
        return self.advance is not None

    def configure(self, params: Mapping[str, Any]) -> None:
        """New parameter values (live: the next view uses them); with ``measure``, a row."""
        self.params.update(params)
        if self._measure is not None:
            self.record(**self._measure(self))

    def stop(self, reason: str) -> None:
        """End the run (e.g. "converged", or why it cannot go on)."""
        self._stop(reason)

    def step(self) -> bool:
        """Advance one period; False once stopped."""
        if self.stopped:
            return False
        if self.k >= self.settings.max_steps:
            self.stop(f"max_steps ({self.settings.max_steps}) reached")
            return False
        if self.advance is not None:
            self.advance(self, self.settings.period)
        self.k += 1
        return not self.stopped

    def run(self) -> SceneLoop:
        """Headless: take ``run_steps`` steps (fewer if the run stops); the loop itself. A
        scene in time that ran them all ends "done" (in the browser it would go on)."""
        for _ in range(self.run_steps):
            if not self.step():
                break
        if self.animated and not self.stopped:
            self.stop(f"done: the headless run's {self.k} samples ({self.t:g} s)")
        return self

    def metrics(self) -> dict:
        """What ``vservo run`` prints: the lesson's metrics, else the last recorded row; a
        scene in time adds its ``stop_reason`` ("running" if it has not stopped), as a servo
        loop's trace does."""
        if self._metrics is not None:
            out = dict(self._metrics(self))
        else:
            out = dict(self.rows[-1]) if self.rows else {}
        if self.animated:
            out.setdefault("stop_reason", self.stop_reason or "running")
        return out

    def save(self, path) -> Path:
        """Write the record as ``.npz`` or ``.csv`` (see :meth:`trace`)."""
        return self.trace().save(path)

    def record(self, **values: float) -> None:
        """One row of the run's record (the time is added)."""
        self.rows.append({"t": self.t, **{name: float(v) for name, v in values.items()}})

    def view(self) -> View:
        return self.draw(self)

    def trace(self) -> Trace:
        """The recorded rows as one trace: a column per name, in order of first appearance,
        NaN in a row that did not record it; the stop reason ("running" while a scene in time
        goes on, "static" for a scene without time)."""
        names: list[str] = []
        for row in self.rows:
            names += [name for name in row if name != "t" and name not in names]
        t = np.array([row["t"] for row in self.rows], dtype=float)
        columns = {
            name: np.array([row.get(name, np.nan) for row in self.rows], dtype=float)
            for name in names
        }
        reason = self.stop_reason or ("running" if self.animated else "static")
        return Trace(t, columns, reason, {**self.meta, "params": dict(self.params)}, "scene")

    def csv(self) -> str:
        """The record as CSV (:meth:`Trace.to_csv`)."""
        return self.trace().to_csv()
