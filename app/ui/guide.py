"""The guided steps of a lesson: one step at a time, back / next, progress and ticks.

A step's text and "try this" are the lesson's own markdown (trusted literals from
``lessons/``); a tick appears when the runner finds the step's condition met.
"""

from __future__ import annotations

from collections.abc import Callable

from app.course.lesson import Lesson
from app.ui.text import escape

__all__ = ["GuidePanel", "step_markdown"]

BACK, NEXT = "◀ Back", "Next ▶"


def step_markdown(lesson: Lesson, index: int, done: tuple[bool, ...]) -> str:
    """The markdown of step ``index``: progress dots, title, text, try-this, its state."""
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
        f"{step.text}{try_this}\n\n{state}"
    )


class GuidePanel:
    """The steps of ``lesson`` in ``gui``; ``on_step(index)`` when the student moves."""

    def __init__(self, gui, lesson: Lesson, on_step: Callable[[int], None]):
        self.lesson = lesson
        self.index = 0
        self.done = tuple(False for _ in lesson.steps)
        self.on_step = on_step
        self.text = gui.add_markdown(step_markdown(lesson, 0, self.done))
        self.nav = gui.add_button_group("Step", options=(BACK, NEXT))
        self.nav.on_click(self._clicked)
        self.handles = (self.text, self.nav)

    def _clicked(self, event) -> None:
        delta = -1 if event.target.value == BACK else 1
        index = max(0, min(self.index + delta, len(self.lesson.steps) - 1))
        if index != self.index:
            self.index = index
            self.text.content = step_markdown(self.lesson, index, self.done)
            self.on_step(index)

    def show(self, done: tuple[bool, ...]) -> None:
        """Redraw if the ticks changed."""
        if done != self.done:
            self.done = done
            self.text.content = step_markdown(self.lesson, self.index, done)

    def remove(self) -> None:
        for handle in self.handles:
            handle.remove()
