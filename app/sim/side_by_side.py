"""Two servo loops stepped together: one object with the runner's face (see app/course/runner.py).

Each tick steps every loop that is still running, so both runs share one clock (the first
loop's ``settings.period``; the lesson keeps the two periods equal). The pair stops when both
have stopped; it has converged when both have. ``draw(pair) -> View`` makes what the browser
shows; the record is one :class:`~app.sim.trace.Trace` of both runs
(:func:`~app.sim.trace.pair_trace`: each column under ``label/name``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from app.sim.pipeline import RunState
from app.sim.trace import Trace, pair_trace

__all__ = ["SideBySide"]


class SideBySide(RunState):
    """Loops ``first`` and ``second`` (labelled ``labels``) advanced by one ``step()``."""

    def __init__(self, first, second, labels: tuple[str, str], draw: Callable[[SideBySide], Any]):
        self.first = first
        self.second = second
        self.labels = labels
        self.draw = draw

    @property
    def loops(self) -> tuple:
        return (self.first, self.second)

    @property
    def settings(self):
        return self.first.settings

    @property
    def k(self) -> int:
        """Ticks taken (the longer run's samples)."""
        return max(loop.k for loop in self.loops)

    @property
    def t(self) -> float:
        """Time of the next tick [s]."""
        return self.k * self.settings.period

    @property
    def stopped(self) -> bool:
        return all(loop.stopped for loop in self.loops)

    @property
    def converged(self) -> bool:
        return all(loop.converged for loop in self.loops)

    @property
    def stop_reason(self) -> str | None:
        """None while either runs; "converged" if both did; else each run's reason."""
        if not self.stopped:
            return None
        if self.converged:
            return "converged"
        return "; ".join(
            f"{label}: {loop.stop_reason}"
            for label, loop in zip(self.labels, self.loops, strict=True)
        )

    def step(self) -> bool:
        """Step each loop still running; False once both have stopped."""
        for loop in self.loops:
            if not loop.stopped:
                loop.step()
        return not self.stopped

    def run(self) -> Trace:
        while self.step():
            pass
        return self.trace()

    def trace(self) -> Trace:
        """Both records so far as one trace (``trace.part(label)`` gives each back)."""
        return pair_trace(self.labels, self.first.trace(), self.second.trace())

    def csv(self) -> str:
        """Both runs so far as CSV."""
        return self.trace().to_csv()

    def metrics(self) -> dict:
        return self.trace().metrics()

    def view(self) -> Any:
        return self.draw(self)
