"""Guided steps that set themselves up: a step's set-up is valid, "Set up this step" applies it
(the rest at the defaults) and starts a new run, and the guide says when the settings differ."""

from __future__ import annotations

import time

import pytest

from app.course.lesson import all_lessons, get_lesson
from app.course.runner import LessonRunner
from app.ui.guide import setup_line, step_markdown

STEPS = [
    pytest.param(lesson, i, id=f"{lesson.id}/step{i + 1}")
    for lesson in all_lessons().values()
    for i, step in enumerate(lesson.steps)
    if step.setup is not None
]


def _wait(condition, what: str, seconds: float = 30.0) -> None:
    end = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < end, f"timed out waiting for {what}"
        time.sleep(0.01)


def test_every_step_declares_its_set_up_and_its_tries() -> None:
    """The issue asks each step to declare the settings it needs; its "try this" as data."""
    lessons = all_lessons().values()
    undeclared = [
        f"{lesson.id} step {i + 1}"
        for lesson in lessons
        for i, step in enumerate(lesson.steps)
        if step.setup is None or step.tries is None
    ]
    assert not undeclared
    assert len(STEPS) == sum(len(lesson.steps) for lesson in lessons) >= 110


@pytest.mark.parametrize(("lesson", "index"), STEPS)
def test_every_set_up_is_a_valid_setting(lesson, index) -> None:
    step = lesson.steps[index]
    params = lesson.resolve(step.setup)  # a bad name or value raises ParamError here
    assert step.differences(lesson, params) == {}
    assert "this step's" in setup_line(lesson, index, params)
    tried = step.tried(lesson)  # the tries on top of the set-up: valid values too
    for name, value in step.tries.items():
        assert tried[name] == lesson.param(name).validate(value)


def test_what_the_try_this_changes_is_not_a_difference_from_the_set_up() -> None:
    """After the try, the guide does not ask for the set-up back (5d step 2: depth = fixed)."""
    lesson = get_lesson("5d-resolved-rate")
    step = lesson.steps[1]
    assert step.tries == {"depth": "fixed", "depth_value": 2.0}
    tried = step.tried(lesson)
    assert tried["depth"] == "fixed" and step.differences(lesson, tried) == {}
    assert "this step's" in setup_line(lesson, 1, tried)
    off = {**tried, "gain": 2.0}  # a value the step does not try is still one
    assert step.differences(lesson, off) == {"gain": 0.5}


def test_set_up_this_step_applies_it_and_starts_a_new_run() -> None:
    """3-architectures in order: step 2 leaves joint_damping = 0.3, with which the direct loop
    of step 4 is stable (|pole| 0.961), against its text; its set-up puts 0.7 back."""
    lesson = get_lesson("3-architectures")
    snapshots = []
    runner = LessonRunner(lesson, {"joint_damping": 0.3}, sink=snapshots.append)
    try:
        revision = runner.revision
        step4 = lesson.steps[3]
        assert step4.differences(lesson, runner.params) == {"joint_damping": 0.7}
        line = step_markdown(lesson, 3, tuple(runner.steps_done), runner.params)
        assert "This step assumes joint\\_damping = 0.7" in line and "Set up this step" in line
        runner.set_up_step(3)
        _wait(lambda: runner.revision > revision, "a new run")
        assert runner.params == lesson.defaults() and runner.loop.k == 0
        _wait(lambda: any(s.inputs.get("joint_damping") == 0.7 for s in snapshots), "inputs")
        runner.set_param("structure", "direct")  # step 4's "try this", then play
        runner.set_speed(4.0)
        runner.play()
        _wait(lambda: runner.steps_done[3], "step 4's tick", 60.0)
        assert runner.loop.stopped and not runner.loop.converged
    finally:
        runner.close()


def test_reset_parameters_puts_every_default_back() -> None:
    lesson = get_lesson("5d-resolved-rate")
    runner = LessonRunner(lesson, {"robot": "ideal", "gain": 3.0, "depth": "fixed"})
    try:
        revision = runner.revision
        runner.reset_params()
        _wait(lambda: runner.revision > revision, "a new run")
        assert runner.params == lesson.defaults()
    finally:
        runner.close()
