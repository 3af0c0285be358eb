"""Every lesson's loop is a LessonLoop, records into one Trace that round-trips through
.npz and .csv, and resets to its start."""

from __future__ import annotations

import numpy as np
import pytest

from app.course.lesson import LessonLoop, all_lessons
from app.sim.trace import Trace, load

LESSONS = list(all_lessons().values())
SAMPLES = 3  # steps taken before saving (a scene without time ignores them)


def _played(lesson):
    loop = lesson.start(lesson.defaults())
    for _ in range(SAMPLES):
        if not loop.step():
            break
    return loop


def _assert_same(a: Trace, b: Trace) -> None:
    assert (a.kind, a.stop_reason, a.meta) == (b.kind, b.stop_reason, b.meta)
    np.testing.assert_array_equal(a.t, b.t)
    assert list(a.columns) == list(b.columns)
    for name, column in a.columns.items():
        assert column.shape == b.columns[name].shape, name
        assert column.dtype == b.columns[name].dtype, name
        np.testing.assert_array_equal(column, b.columns[name], err_msg=name)


@pytest.mark.parametrize("lesson", LESSONS, ids=lambda lesson: lesson.id)
def test_every_loop_is_a_lesson_loop_with_one_trace(lesson, tmp_path) -> None:
    loop = _played(lesson)
    assert isinstance(loop, LessonLoop)
    assert loop.settings.period > 0 and loop.t >= 0
    trace = loop.trace()
    assert isinstance(trace, Trace) and trace.meta.get("lesson", lesson.id) == lesson.id
    for suffix in (".npz", ".csv"):
        _assert_same(trace, load(trace.save(tmp_path / f"run{suffix}")))
    assert isinstance(loop.metrics(), dict)
    assert loop.view() is not None


@pytest.mark.parametrize("lesson", LESSONS, ids=lambda lesson: lesson.id)
def test_reset_starts_the_same_run_again(lesson) -> None:
    loop = _played(lesson)
    first = loop.trace()
    loop.reset()
    assert loop.k == 0 and loop.stop_reason is None
    for _ in range(SAMPLES):
        if not loop.step():
            break
    _assert_same(first, loop.trace())
