"""The course map: the lessons by part of the tutorial, their one-line summaries, and which
steps this tab has done.

A runner is made anew for each lesson a tab opens, so the ticks a tab has earned are kept
here (:class:`StepsDone`), lesson by lesson, for as long as the tab lives.
"""

from __future__ import annotations

from collections.abc import Mapping

from app.course.lesson import Lesson
from app.ui.text import escape

__all__ = [
    "PARTS",
    "CourseMap",
    "StepsDone",
    "course_map_markdown",
    "next_lesson_id",
    "part_of",
    "step_marks",
]

# The tutorial's sections, by their numeral (a lesson's section is "II-A", "V-A, V-B", "III").
PARTS = {
    "II": "Background and definitions",
    "III": "Servoing architectures",
    "IV": "Position-based visual servo control",
    "V": "Image-based control",
    "VI": "Image feature extraction and tracking",
    "VII": "Discussion",
}


def part_of(section: str) -> str:
    """The tutorial section's numeral of a lesson's ``section`` ("V-A, V-B" -> "V")."""
    return section.split(",")[0].split("-")[0].strip()


def next_lesson_id(lessons: Mapping[str, Lesson], lesson_id: str) -> str | None:
    """The lesson after ``lesson_id`` in the catalogue's order; None after the last."""
    ids = list(lessons)
    index = ids.index(lesson_id)
    return ids[index + 1] if index + 1 < len(ids) else None


class StepsDone:
    """The steps a tab has done, per lesson: a tick once earned stays, across lesson switches
    (each switch makes a new runner, whose ticks start from none)."""

    def __init__(self):
        self._done: dict[str, tuple[bool, ...]] = {}

    def merge(self, lesson_id: str, done: tuple[bool, ...]) -> tuple[bool, ...]:
        """Add a runner's ticks ``done`` for ``lesson_id``; every tick earned so far."""
        before = self._done.get(lesson_id, (False,) * len(done))
        merged = tuple(a or b for a, b in zip(before, done, strict=True))
        self._done[lesson_id] = merged
        return merged

    def of(self, lesson_id: str) -> tuple[bool, ...] | None:
        """The ticks earned in ``lesson_id``; None for a lesson not opened yet."""
        return self._done.get(lesson_id)

    def as_dict(self) -> dict[str, tuple[bool, ...]]:
        return dict(self._done)


def step_marks(lesson: Lesson, done: tuple[bool, ...] | None) -> str:
    """One mark per step: ✓ done, ○ to do, · a step to read (it has no condition)."""
    done = done or (False,) * len(lesson.steps)
    return "".join(
        "·" if step.done is None else ("✓" if ticked else "○")
        for step, ticked in zip(lesson.steps, done, strict=True)
    )


def _progress(lesson: Lesson, done: tuple[bool, ...] | None) -> str:
    if done is None:
        return f"{len(lesson.steps)} steps"
    doable = sum(step.done is not None for step in lesson.steps)
    return f"{step_marks(lesson, done)} {sum(done)} of {doable} done"


def course_map_markdown(
    lessons: Mapping[str, Lesson], current_id: str, done: Mapping[str, tuple[bool, ...]]
) -> str:
    """The map: under each part of the tutorial its lessons (section, title, the steps done in
    this tab from ``done``: lesson id -> ticks, and the one-line summary), the current lesson
    marked; above, what this tab has done in all."""
    ticked = {lid: sum(marks) for lid, marks in done.items() if lid in lessons and any(marks)}
    total = f"{sum(ticked.values())} steps done in {len(ticked)} of {len(lessons)} lessons"
    parts: dict[str, list[str]] = {}  # numeral -> its lessons' lines, in catalogue order
    for lesson in lessons.values():
        here = " ◀ **you are here**" if lesson.id == current_id else ""
        parts.setdefault(part_of(lesson.section), []).append(
            f"- {escape(lesson.section)} · *{escape(lesson.title)}* · "
            f"{escape(_progress(lesson, done.get(lesson.id)))}{here}<br>"
            f"<small>{escape(lesson.summary)}</small>"
        )
    blocks = [f"This tab: {total}. Open a lesson with **Lesson** at the top."]
    for numeral, items in parts.items():
        name = f"{numeral}. {PARTS[numeral]}" if numeral in PARTS else numeral
        blocks.append(f"**{escape(name)}**\n\n" + "\n".join(items))  # a tight list
    return "\n\n".join(blocks)


class CourseMap:
    """The map as a markdown in the current GUI container of ``gui``; :meth:`show` redraws it
    when the current lesson or the ticks change."""

    def __init__(self, gui, lessons: Mapping[str, Lesson], current_id: str, steps: StepsDone):
        self.lessons = lessons
        self.current_id = current_id
        self.steps = steps
        self._drawn = steps.as_dict()
        self.text = gui.add_markdown(course_map_markdown(lessons, current_id, self._drawn))

    def show(self) -> None:
        done = self.steps.as_dict()
        if done != self._drawn:
            self._drawn = done
            self.text.content = course_map_markdown(self.lessons, self.current_id, done)
