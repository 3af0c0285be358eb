"""Every guided step of sections VI and VII, walked in order as a student does: "Set up this
step", its "try this", then Step presses in the runner until it ticks (tests/walk_steps.py)."""

from __future__ import annotations

import pytest

from app.course.lesson import all_lessons
from tests.walk_steps import assert_walks

LESSONS = [
    lesson for lesson in all_lessons().values() if lesson.section.split("-")[0] in ("VI", "VII")
]


@pytest.mark.parametrize("lesson", LESSONS, ids=lambda lesson: lesson.id)
def test_every_step_ticks_when_walked_in_order(lesson) -> None:
    assert_walks(lesson)
