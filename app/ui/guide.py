"""The guided steps of a lesson: one step at a time, back / next, progress and ticks, and under
the last step a button that opens the next lesson of the catalogue.

A step's text and "try this" are the lesson's own markdown (trusted literals from
``lessons/``); a tick appears when the runner finds the step's condition met.
"""

from __future__ import annotations

from collections.abc import Callable

from app.course.lesson import Lesson
from app.ui.text import escape

__all__ = ["NEXT_LESSON", "GuidePanel", "setup_line", "step_markdown"]

BACK, NEXT = "◀ Back", "Next ▶"
SET_UP = "Set up this step"
NEXT_LESSON = "Next lesson: {section} · {title} ▶"


def step_markdown(
    lesson: Lesson, index: int, done: tuple[bool, ...], params: dict | None = None
) -> str:
    """The markdown of step ``index``: progress dots, title, text, try-this, its state, and,
    for a step with a set-up, whether the settings in force (``params``) are its own."""
    step = lesson.steps[index]
    dots = " ".join(
        "✓" if done[i] else ("●" if i == index else "○") for i in range(len(lesson.steps))
    )
    if step.done is None:
        state = "*Read, then go on.*"
    elif done[index]:
        state = "✓ **Done**: you did what this step asks."
    else:
        state = "*This step ticks itself when you have done it.*"
    try_this = f"\n\n> **Try this:** {step.try_this}" if step.try_this else ""
    return (
        f"{dots}\n\n"
        f"#### Step {index + 1} of {len(lesson.steps)}: {escape(step.title)}\n\n"
        f"{step.text}{try_this}\n\n{state}{setup_line(lesson, index, params)}"
    )


def setup_line(lesson: Lesson, index: int, params: dict | None) -> str:
    """One line on the step's set-up: the settings that differ from it (with the value the
    step expects), or that they are its own; empty for a step without a set-up."""
    step = lesson.steps[index]
    if step.setup is None or params is None:
        return ""
    differ = step.differences(lesson, params)
    if not differ:
        return "\n\n*The settings are this step's.*"
    shown = ", ".join(
        f"{escape(name)} = {escape(lesson.param(name).choice_label(value))}"
        if lesson.param(name).kind == "choice"
        else f"{escape(name)} = {escape(str(value))}"
        for name, value in list(differ.items())[:4]
    )
    more = f" and {len(differ) - 4} more" if len(differ) > 4 else ""
    return f"\n\n⚠ *This step assumes {shown}{more}: press **Set up this step**.*"


class GuidePanel:
    """The steps of ``lesson`` in ``gui``; ``on_step(index)`` when the student moves,
    ``on_set_up(index)`` when they ask for the step's set-up, ``on_next_lesson()`` when they
    press the button under the last step that opens ``next_lesson`` (None: the last lesson,
    no button). ``done``: the ticks the tab earned before."""

    def __init__(
        self,
        gui,
        lesson: Lesson,
        on_step: Callable[[int], None],
        on_set_up: Callable[[int], None] | None = None,
        next_lesson: Lesson | None = None,
        on_next_lesson: Callable[[], None] | None = None,
        done: tuple[bool, ...] | None = None,
    ):
        self.lesson = lesson
        self.index = 0
        self.done = done or tuple(False for _ in lesson.steps)
        self.params: dict | None = None
        self.on_step = on_step
        self.on_set_up = on_set_up
        self.on_next_lesson = on_next_lesson
        self.text = gui.add_markdown(step_markdown(lesson, 0, self.done))
        self.nav = gui.add_button_group("Step", options=(BACK, NEXT))
        self.nav.on_click(self._clicked)
        self.set_up = gui.add_button(
            SET_UP,
            hint="the settings this step's text assumes (the rest at the lesson's defaults), "
            "then a new run",
            visible=self._has_setup(0),
        )
        self.set_up.on_click(self._set_up_clicked)
        self.next_lesson = None
        if next_lesson is not None:
            self.next_lesson = gui.add_button(
                NEXT_LESSON.format(section=next_lesson.section, title=next_lesson.title),
                hint=f"the lesson after this one: {next_lesson.summary}",
                color="green",
                visible=self._is_last(0),
            )
            self.next_lesson.on_click(self._next_lesson_clicked)
        self.handles = tuple(h for h in (self.text, self.nav, self.set_up, self.next_lesson) if h)

    def _has_setup(self, index: int) -> bool:
        return self.lesson.steps[index].setup is not None

    def _is_last(self, index: int) -> bool:
        return index == len(self.lesson.steps) - 1

    def _clicked(self, event) -> None:
        delta = -1 if event.target.value == BACK else 1
        index = max(0, min(self.index + delta, len(self.lesson.steps) - 1))
        if index != self.index:
            self.index = index
            self._redraw()
            self.set_up.visible = self._has_setup(index)
            if self.next_lesson is not None:
                self.next_lesson.visible = self._is_last(index)
            self.on_step(index)

    def _set_up_clicked(self, _event) -> None:
        if self.on_set_up is not None:
            self.on_set_up(self.index)

    def _next_lesson_clicked(self, _event) -> None:
        if self.on_next_lesson is not None:
            self.on_next_lesson()

    def _redraw(self) -> None:
        self.text.content = step_markdown(self.lesson, self.index, self.done, self.params)

    def show(self, done: tuple[bool, ...], params: dict | None = None) -> None:
        """Redraw if the ticks, or whether the settings are the step's set-up, changed."""
        if done == self.done and params == self.params:
            return
        before = setup_line(self.lesson, self.index, self.params)
        after = setup_line(self.lesson, self.index, params)
        self.params = params
        if done != self.done or before != after:
            self.done = done
            self._redraw()

    def remove(self) -> None:
        for handle in self.handles:
            handle.remove()
