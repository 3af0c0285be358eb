"""Every guided step of section V, walked in order as a student does: "Set up this step", its
"try this", then Step presses in the runner until it ticks (tests/walk_steps.py)."""

from __future__ import annotations

import pytest

from app.course.lesson import all_lessons
from tests.walk_steps import assert_walks

LESSONS = [lesson for lesson in all_lessons().values() if lesson.section.split("-")[0] == "V"]


def test_the_two_files_walk_every_lesson() -> None:
    """test_walk_steps_s2_s4.py walks II-IV and test_walk_steps_s6.py VI and VII: no lesson is
    left."""
    sections = {lesson.section.split("-")[0] for lesson in all_lessons().values()}
    assert LESSONS and sections <= {"II", "III", "IV", "V", "VI", "VII"}


@pytest.mark.parametrize("lesson", LESSONS, ids=lambda lesson: lesson.id)
def test_every_step_ticks_when_walked_in_order(lesson) -> None:
    assert_walks(lesson)
