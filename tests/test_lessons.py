"""Every lesson's checks, run headless: each asserts a claim the lesson teaches."""

from __future__ import annotations

import pytest

from app.lesson import Lesson, all_lessons

CHECKS = [
    pytest.param(lesson, check, id=f"{lesson.id}/{check.name}")
    for lesson in all_lessons().values()
    for check in lesson.checks
]


@pytest.mark.parametrize(("lesson", "check"), CHECKS)
def test_lesson_check(lesson: Lesson, check) -> None:
    result = check.run()
    assert result.ok, f"{lesson.id}/{check.name}: {check.claim}\n  {result.detail}"


def test_every_lesson_is_complete() -> None:
    """A lesson declares equations with numbers, parameters, guided steps and checks."""
    lessons = all_lessons()
    assert "5d-resolved-rate" in lessons
    for lesson in lessons.values():
        assert lesson.equations and all(eq.number and eq.latex for eq in lesson.equations)
        assert lesson.params and lesson.steps and lesson.checks
        names = [p.name for p in lesson.params]
        assert len(names) == len(set(names)), f"{lesson.id}: duplicate parameter names"
        loop = lesson.build(lesson.defaults())
        assert loop.step(), f"{lesson.id}: the default run cannot take one step"


def test_a_declaration_missing_what_its_input_needs_is_refused() -> None:
    from app.lesson import Param

    with pytest.raises(ValueError, match="low, high and step"):
        Param("gain", "float", 1.0, "no range, no step")
    with pytest.raises(ValueError, match="choices"):
        Param("mode", "choice", "a", "no choices")
