"""Two servo loops stepped together: one object with the runner's face (see app/course/runner.py).

Each tick steps every loop that is still running, so both runs share one clock (the first
loop's ``settings.period``; the lesson keeps the two periods equal). The pair stops when both
have stopped; it has converged when both have. ``draw(pair) -> View`` makes what the browser
shows; the record is a :class:`PairTrace` of the two traces.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["PairTrace", "SideBySide"]


@dataclass
class PairTrace:
    """The traces of two loops run side by side, each under its label."""

    labels: tuple[str, str]
    first: object
    second: object

    def __len__(self) -> int:
        return max(len(self.first), len(self.second))

    def metrics(self) -> dict:
        """Both runs' metrics, keys prefixed by the label (``"IBVS converged"``)."""
        out: dict = {}
        for label, trace in zip(self.labels, (self.first, self.second), strict=True):
            out.update({f"{label} {key}": value for key, value in trace.metrics().items()})
        return out

    def to_csv(self) -> str:
        """Both traces' CSV, each under a ``# label`` line (a run without samples: that line)."""
        return "".join(
            f"# {label}\n{trace.to_csv() if len(trace) else ''}"
            for label, trace in zip(self.labels, (self.first, self.second), strict=True)
        )

    def save(self, path: str | Path) -> Path:
        """Write both traces to one file: ``.csv`` (each under a ``# label`` line, as
        :meth:`SideBySide.csv`) or ``.npz`` (each array under ``<label>/<name>``)."""
        path = Path(path)
        pairs = list(zip(self.labels, (self.first, self.second), strict=True))
        if path.suffix == ".csv":
            path.write_text(self.to_csv())
        elif path.suffix == ".npz":
            arrays = {f"{label}/{k}": v for label, t in pairs for k, v in t._npz_dict().items()}
            with open(path, "wb") as fh:
                np.savez_compressed(fh, **arrays)
        else:
            raise ValueError(f"a trace is saved as .npz or .csv, not {path.suffix or path.name!r}")
        return path


class SideBySide:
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

    def run(self) -> PairTrace:
        while self.step():
            pass
        return self.trace()

    def trace(self) -> PairTrace:
        return PairTrace(self.labels, self.first.trace(), self.second.trace())

    def csv(self) -> str:
        """Both runs so far as CSV (:meth:`PairTrace.to_csv`)."""
        return self.trace().to_csv()

    def view(self) -> Any:
        return self.draw(self)
