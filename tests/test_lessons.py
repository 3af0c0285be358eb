"""Every lesson's checks, run headless: each asserts a claim the lesson teaches."""

from __future__ import annotations

import pytest

from app.course.lesson import Lesson, all_lessons

CHECKS = [
    pytest.param(lesson, check, id=f"{lesson.id}/{check.name}")
    for lesson in all_lessons().values()
    for check in lesson.checks
]


@pytest.mark.parametrize(("lesson", "check"), CHECKS)
def test_lesson_check(lesson: Lesson, check) -> None:
    result = check.run()
    failed = "; ".join(c.describe() for c in result.failed)
    assert result.ok, f"{lesson.id}/{check.name}: {check.claim}\n  {result.detail}\n  {failed}"
    assert result.claims, f"{lesson.id}/{check.name}: a check is made of named sub-claims"
    assert result.ok == all(c.ok for c in result.claims)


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
    from app.course.lesson import Param

    with pytest.raises(ValueError, match="low, high and step"):
        Param(name="gain", kind="float", default=1.0, help="no range, no step")
    with pytest.raises(ValueError, match="choices"):
        Param(name="mode", kind="choice", default="a", help="no choices")


# The catalogue's fixed ids, in the tutorial's order (/work/shared/LESSONS.md).
CATALOGUE = (
    "2a-transforms", "2b-velocity", "2c-projection", "2d-features", "2e-configurations",
    "3-architectures", "4a-point-to-point", "4a-point-to-line", "4b-pose-based",
    "4c-estimation", "4d-calibration-sensitivity", "5a-image-jacobian",
    "5c-inverse-and-null-space", "5d-resolved-rate", "5e-stereo-point", "5e-stereo-line",
    "5f-ibvs-vs-pbvs", "6a-edge-tracking", "6b-ssd-tracking", "6c-prediction",
    "6d-choosing-a-tracker", "7-dynamics", "7-moving-targets", "7-open-problems",
)  # fmt: skip


def test_the_lessons_are_the_catalogues_in_its_order() -> None:
    """The picker and `vservo lessons` follow the tutorial: every id is the catalogue's, and
    they come in the catalogue's order (within a section, by module file name)."""
    ids = list(all_lessons())
    assert set(ids) <= set(CATALOGUE), set(ids) - set(CATALOGUE)
    assert ids == [i for i in CATALOGUE if i in ids]
