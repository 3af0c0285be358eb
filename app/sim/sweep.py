"""Many headless runs over a range of values, on every core, with progress (tutorial IV-D).

``Sweep(task, values)`` runs ``task(value)`` for each value in worker processes (a
``forkserver`` pool: safe beside the browser server's threads) and returns at once; the
results arrive in the background and can be read at any time, in the order of ``values``.
``task`` must be a module-level function (it is pickled) returning a dict of numbers; a task
that raises gives ``{"error": message}`` in its place instead of stopping the sweep.
:func:`run_sweep` is the blocking form, with an optional progress callback (the CLI draws a
bar with it). Results are deterministic: the same task and values give the same numbers
whatever the number of workers.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any

__all__ = ["Sweep", "run_sweep"]


def _context():
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


def _guarded(task: Callable[[Any], dict], value: Any) -> dict:
    try:
        return dict(task(value))
    except Exception as err:  # a failed point is data, not the end of the sweep
        return {"error": f"{type(err).__name__}: {err}"}


class Sweep:
    """``task(value)`` for every value, in the background on ``workers`` processes."""

    def __init__(self, task: Callable[[Any], dict], values: Sequence, workers: int | None = None):
        self.values = list(values)
        self.total = len(self.values)
        self.workers = max(1, min(workers or os.cpu_count() or 1, max(1, self.total)))
        self._results: list[dict | None] = [None] * self.total
        self._lock = threading.Lock()
        self._done = threading.Event()
        self._finished = 0
        if not self.values:
            self._done.set()
            self._pool = None
            return
        self._pool = ProcessPoolExecutor(self.workers, mp_context=_context())
        for i, value in enumerate(self.values):
            future = self._pool.submit(_guarded, task, value)
            future.add_done_callback(lambda f, i=i: self._arrived(i, f))

    def _arrived(self, index: int, future: Future) -> None:
        if future.cancelled():
            result = {"error": "cancelled"}
        elif future.exception() is not None:  # the worker itself died
            result = {"error": f"the worker failed: {future.exception()}"}
        else:
            result = future.result()
        with self._lock:
            self._results[index] = result
            self._finished += 1
            finished = self._finished == self.total
        if finished:
            self._done.set()

    @property
    def done(self) -> int:
        """How many points have arrived."""
        with self._lock:
            return self._finished

    @property
    def finished(self) -> bool:
        return self._done.is_set()

    def results(self) -> list[dict | None]:
        """One entry per value, in order; None for those still running."""
        with self._lock:
            return list(self._results)

    def wait(self, timeout: float | None = None) -> bool:
        """Block until every point has arrived (or ``timeout`` [s]); whether it finished."""
        return self._done.wait(timeout)

    def close(self) -> None:
        """Cancel what has not started and let the workers go (no wait for running points)."""
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)


def run_sweep(
    task: Callable[[Any], dict],
    values: Sequence,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict]:
    """Run the sweep to the end; ``progress(done, total)`` after each point arrives."""
    sweep = Sweep(task, values, workers)
    try:
        last = -1
        while not sweep.wait(0.05):
            if progress is not None and sweep.done != last:
                last = sweep.done
                progress(last, sweep.total)
        if progress is not None:
            progress(sweep.total, sweep.total)
        return [r if r is not None else {"error": "missing"} for r in sweep.results()]
    finally:
        sweep.close()
