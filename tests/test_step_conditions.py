"""A guided step's condition never raises: on a fresh run, after a few samples, and after the
run stops (a condition that raises is reported to the student as the lesson's bug)."""

from __future__ import annotations

import pytest

from app.course.lesson import all_lessons
from app.course.runner import LessonRunner

LESSONS = list(all_lessons().values())


@pytest.mark.parametrize("lesson", LESSONS, ids=lambda lesson: lesson.id)
def test_no_step_condition_raises(lesson) -> None:
    params = lesson.defaults()
    loop = lesson.start(params)
    for stage in ("fresh", "after 5 samples", "stopped"):
        if stage == "after 5 samples":
            for _ in range(5):
                loop.step()
        if stage == "stopped":
            if isinstance(getattr(type(loop), "stop_reason", None), property):
                continue  # a pair of runs stops when both do: not settable
            loop.stop_reason = loop.stop_reason or "stopped by the test"
        for i, step in enumerate(lesson.steps):
            if step.done is not None:
                try:
                    step.done(loop, params)
                except Exception as err:  # pragma: no cover - the failure message
                    pytest.fail(f"{lesson.id} step {i + 1} ({stage}): {type(err).__name__}: {err}")


def test_a_condition_that_raises_is_reported(monkeypatch) -> None:
    lesson = all_lessons()["5d-resolved-rate"]
    broken = [s.__class__(s.title, s.text, s.try_this, lambda loop, p: 1 / 0) for s in lesson.steps]
    snapshots = []
    runner = LessonRunner(lesson.__class__(**{**vars(lesson), "steps": tuple(broken)}),
                          sink=snapshots.append)  # fmt: skip
    try:
        runner.refresh()
        for _ in range(200):
            if any("could not be checked" in s.notice for s in snapshots):
                break
            runner._thread.join(0.01)
        notices = [s.notice for s in snapshots if s.notice]
        assert (
            notices and "step 1's condition could not be checked: ZeroDivisionError" in notices[-1]
        )
    finally:
        runner.close()
