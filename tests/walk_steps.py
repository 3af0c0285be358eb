"""Walking a lesson's guided steps in order, as a student does, through the runner's public face.

For step i: "Set up this step" (:meth:`~app.course.runner.LessonRunner.set_up_step`), then
each of the step's tries (:meth:`~app.course.runner.LessonRunner.set_param`), then Step
presses (:meth:`~app.course.runner.LessonRunner.step_once`) sent in batches, until the step
ticks or the run stops. The state is read from the snapshots the runner publishes after it
has applied a change and evaluated the steps' conditions (never by sleeping a fixed time).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from app.course.lesson import Lesson
from app.course.runner import LessonRunner, Snapshot
from app.course.view import Plot
from app.ui.plots import flat_as_said

__all__ = ["StepRun", "uplot_draws_nothing", "walk"]

BATCH = 25  # Step presses sent at once
MAX_SAMPLES = 4000  # a step that has not ticked by then has failed
TIMEOUT_S = 120.0  # [s] wall clock for one snapshot to come (2 shared cores, generous)


@dataclass
class StepRun:
    """What walking one step gave: whether its condition held before any sample of its set-up
    run and at the end of its own run, the samples taken, the stop reason, the notices."""

    index: int
    done_at_setup: bool | None  # None: a step without a condition
    ticked: bool | None
    samples: int
    stop_reason: str | None
    notices: tuple[str, ...]
    blank_plots: tuple[str, ...]  # plots of the last view the browser would leave blank
    seconds: float  # [s] of CPU (this process) the step took


def uplot_draws_nothing(plot: Plot) -> bool:
    """Whether the browser's chart of ``plot`` stays blank: an auto-ranged linear y axis with
    a series whose first value is NaN. uPlot 1.6 (viser's client) starts a series' range at
    its first non-null value, and NaN is not null: the range, and the chart, become NaN (a
    log axis skips it: only positive values count there)."""
    plot = flat_as_said(plot)
    if plot.log_y or plot.y_range is not None or len(plot.x) < 2:
        return False
    return any(np.isnan(np.asarray(values, dtype=float)[0]) for _, values, *_ in plot.series)


class _Snapshots:
    """The runner's sink: keeps the latest snapshot and wakes whoever waits for one."""

    def __init__(self) -> None:
        self.cv = threading.Condition()
        self.latest: Snapshot | None = None
        self.notices: list[str] = []

    def __call__(self, snapshot: Snapshot) -> None:
        with self.cv:
            self.latest = snapshot
            if snapshot.notice:
                self.notices.append(snapshot.notice)
            self.cv.notify_all()

    def wait(self, condition, what: str) -> Snapshot:
        end = time.monotonic() + TIMEOUT_S
        with self.cv:
            while self.latest is None or not condition(self.latest):
                left = end - time.monotonic()
                assert left > 0, f"timed out waiting for {what}"
                self.cv.wait(left)
            return self.latest


def _condition_now(runner: LessonRunner, index: int) -> bool:
    step = runner.lesson.steps[index]
    with runner.lock:
        return bool(step.done(runner.loop, runner.params))


def walk_step(runner: LessonRunner, sink: _Snapshots, index: int) -> StepRun:
    """Set up step ``index``, apply its tries and press Step until it ticks or the run stops."""
    started = time.process_time()
    step = runner.lesson.steps[index]
    first_notice = len(sink.notices)
    before = sink.wait(lambda s: True, "a snapshot")
    ticked_before = bool(before.steps_done[index])  # by an earlier step's run
    if step.setup is not None:
        runner.set_up_step(index)
        sink.wait(lambda s: s.revision > before.revision, "the set-up's new run")
    has_condition = step.done is not None
    done_at_setup = _condition_now(runner, index) if has_condition else None
    for name, value in (step.tries or {}).items():
        runner.set_param(name, value)
    wanted = step.tried(runner.lesson) if step.setup is not None else None
    snap = sink.wait(
        lambda s: wanted is None or all(s.params[n] == wanted[n] for n in step.tries or {}),
        "the tries applied",
    )
    ticked = None
    if has_condition:
        samples = 0
        k0 = snap.k

        def ticked_now(s: Snapshot) -> bool:
            if ticked_before or done_at_setup:  # the runner does not look at it again
                return _condition_now(runner, index)
            return s.steps_done[index]

        ticked = ticked_now(snap)
        limit = MAX_SAMPLES if snap.animated else BATCH  # a still scene: one press is plenty
        while not ticked and snap.stop_reason is None and samples < limit:
            samples += BATCH
            for _ in range(BATCH):
                runner.step_once()
            snap = sink.wait(
                lambda s, n=k0 + samples: (
                    s.k >= n
                    or s.stop_reason is not None
                    or (s.steps_done[index] and not (ticked_before or done_at_setup))
                ),
                f"step {index + 1}'s {samples} samples",
            )
            ticked = ticked_now(snap)
    last = sink.wait(lambda s: True, "the last snapshot")
    return StepRun(
        index=index,
        done_at_setup=done_at_setup,
        ticked=ticked,
        samples=last.k,
        stop_reason=last.stop_reason,
        notices=tuple(sink.notices[first_notice:]),
        blank_plots=tuple(p.name for p in last.view.plots if uplot_draws_nothing(p)),
        seconds=time.process_time() - started,
    )


def walk(lesson: Lesson) -> list[StepRun]:
    """Every step of ``lesson`` in order, in one runner (as one browser tab)."""
    sink = _Snapshots()
    runner = LessonRunner(lesson, sink=sink)
    try:
        runner.refresh()
        return [walk_step(runner, sink, i) for i in range(len(lesson.steps))]
    finally:
        runner.close()


FAULTS = ("not applied", "could not", "the lesson failed")  # notices and stops that are bugs


def assert_walks(lesson: Lesson) -> list[StepRun]:
    """Walk ``lesson`` and assert what every step promises: it declares its set-up and its
    tries; the set-up applies without a refusal and does not tick the step by itself; a step
    with a condition ticks on its own run (a condition says the claim of its text, so the
    tick is the claim); no run fails; no plot of the last view is one the browser leaves
    blank. The runs, for more assertions."""
    for i, step in enumerate(lesson.steps):
        assert step.setup is not None, f"{lesson.id} step {i + 1} declares no set-up"
        assert step.tries is not None, f"{lesson.id} step {i + 1} declares no tries"
    runs = walk(lesson)
    for run, step in zip(runs, lesson.steps, strict=True):
        where = f"{lesson.id} step {run.index + 1} ({step.title})"
        faults = [n for n in run.notices if n.startswith(FAULTS)]
        assert not faults, f"{where}: {faults}"
        assert not (run.stop_reason or "").startswith(FAULTS), f"{where}: {run.stop_reason}"
        assert not run.blank_plots, f"{where}: the browser draws nothing in {run.blank_plots}"
        if step.done is None:
            continue
        assert run.done_at_setup is False, f"{where}: done by its set-up alone"
        assert run.ticked, (
            f"{where}: not ticked after {run.samples} samples ({run.stop_reason or 'running'})"
        )
    return runs
