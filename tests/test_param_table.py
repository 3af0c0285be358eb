"""A run's parameter table (app/course/lesson.py: resolve_params, borrow_param), resolved and
borrowed from as a lesson's is."""

from __future__ import annotations

import pytest

from app.course.lesson import ParamError, borrow_param, find_param, get_lesson, resolve_params
from app.course.runs import ibvs as ibvs_run
from app.course.runs import pbvs as pbvs_run


def test_resolve_is_the_lessons_resolve() -> None:
    """Lesson 5d shows exactly the IBVS run's table: both resolve a value the same way."""
    lesson = get_lesson("5d-resolved-rate")
    values = {"gain": 2, "robot": "ideal", "max_steps": 10.0}
    assert resolve_params(ibvs_run.PARAMS, "run", values) == lesson.resolve(values)
    resolved = resolve_params(ibvs_run.PARAMS, "run", values)
    assert type(resolved["gain"]) is float and type(resolved["max_steps"]) is int
    assert list(resolved) == [p.name for p in ibvs_run.PARAMS]  # the table's order


def test_resolve_refuses_what_the_parameter_refuses() -> None:
    with pytest.raises(ParamError, match="out of range"):
        resolve_params(ibvs_run.PARAMS, "run", {"gain": 11.0})
    with pytest.raises(ParamError):
        resolve_params(pbvs_run.PARAMS, "run", {"setup": "somewhere"})
    with pytest.raises(ParamError, match="did you mean gain"):
        resolve_params(ibvs_run.PARAMS, "run", {"gian": 1.0})


def test_borrow_keeps_range_and_unit() -> None:
    mine = borrow_param(ibvs_run.PARAMS, "max_steps", default=1500)
    theirs = find_param(ibvs_run.PARAMS, "max_steps", "run")
    assert mine.default == 1500 and theirs.default == 1000
    assert (mine.low, mine.high, mine.unit, mine.help) == (
        theirs.low,
        theirs.high,
        theirs.unit,
        theirs.help,
    )
    assert find_param(pbvs_run.PARAMS, "max_steps", "run") == mine  # lesson 4b's borrows it so
