"""A tab's course, in-process without a browser: the ticks it keeps across lesson switches and
shows on its course map, the next-lesson button under the last step, the panels a switch
removes, and the keyboard's commands (off in a lesson without run controls).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from tabs import FakeTab, wait_for

from app.course.lesson import Check, CheckResult, Equation, Lesson, Param, Step
from app.course.scene_loop import SceneLoop
from app.course.view import ImagePanel, Plot, View
from app.ui.figures import NO_PLOT_YET
from app.ui.guide import NEXT
from app.ui.server import Course
from app.ui.session import lesson_label


def _lesson(lesson_id: str, title: str, images: int, animated: bool) -> Lesson:
    """A scene (static, or one that runs in time) whose second step ticks when its ``done``
    parameter is set."""
    advance = (lambda loop, dt: None) if animated else None

    def draw(loop):
        image = np.zeros((48, 64, 3), np.uint8)
        x = np.arange(loop.k + 1.0)  # one point per sample: a chart from the second on
        return View(
            images=[ImagePanel(f"image {i}", image) for i in range(images)],
            plots=[Plot("p", x, (("y", x),))] if animated else [],
        )

    return Lesson(
        id=lesson_id, section="V-Z", title=title, summary=f"the summary of {title}",
        equations=(Equation("1", "x = 1"),), params=(Param.bool("done", False, help="tick"),),
        steps=(Step("read", "text"), Step("do", "text", done=lambda loop, p: p["done"])),
        build=lambda p: SceneLoop(p, draw, advance),
        configure=lambda loop, p: loop.params.update(p),
        checks=(Check("none", "none", lambda: CheckResult(True, "")),),
    )  # fmt: skip


FIRST = _lesson("9a-first", "First", images=1, animated=False)
SECOND = _lesson("9b-second", "Second", images=3, animated=True)


@pytest.fixture
def tab_session():
    course = Course(port=0, lessons={FIRST.id: FIRST, SECOND.id: SECOND})
    tab = FakeTab(course.port)
    try:
        wait_for(lambda: course.sessions, what="a session")
        (session,) = course.sessions.values()
        wait_for(lambda: session.views_shown > 0, what="the first view")
        yield session
    finally:
        tab.close()
        course.stop()


def test_ticks_stay_across_lessons_and_the_last_step_opens_the_next(tab_session) -> None:
    session = tab_session
    session.inputs.handles["done"].value = True  # the student does step 2 of the first lesson
    wait_for(lambda: session.guide.done == (False, True), what="the tick")
    wait_for(lambda: "·✓ 1 of 1 done" in session.course_map.text.content, what="the map")
    first_figures = session.figures

    guide = session.guide
    assert not guide.next_lesson.visible, "the next-lesson button waits under the last step"
    guide._clicked(SimpleNamespace(target=SimpleNamespace(value=NEXT)))  # the student: Next ▶
    assert guide.index == 1 and guide.next_lesson.visible
    assert SECOND.title in guide.next_lesson.label
    guide._next_lesson_clicked(None)
    wait_for(lambda: session.lesson.id == SECOND.id, what="the next lesson")
    wait_for(lambda: session.views_shown > 0, what="its first view")
    assert session.picker.value == lesson_label(SECOND)
    assert not first_figures.panel.visible, "the first lesson's figure column is hidden at once"
    wait_for(lambda: first_figures.panel._impl.removed, what="the old column to be removed")
    assert len(session.client.gui._panel_handle_from_uuid) == 1, "one figure column, no more"
    assert set(session.figures.images) == {"image 0", "image 1", "image 2"}
    assert session.guide.next_lesson is None, "the last lesson has no next"
    md = session.course_map.text.content
    assert "·✓ 1 of 1 done" in md and "·○ 0 of 1 done ◀ **you are here**" in md
    assert not session.keys.play_pause.disabled, "a lesson that runs: space plays"
    waiting = session.figures._no_plot_yet
    assert session.plots is not None and waiting.content == NO_PLOT_YET and waiting.visible
    session._toggle_play()
    wait_for(lambda: session.runner.playing, what="space to play")
    wait_for(lambda: "p" in session.plots.charts, what="the chart, from its second sample")
    wait_for(lambda: not waiting.visible, what="the folder's waiting line to go")
    session._toggle_play()
    wait_for(lambda: not session.runner.playing, what="space to pause")

    session.picker.value = lesson_label(FIRST)  # back: a new runner, the tick is still there
    wait_for(lambda: session.lesson.id == FIRST.id, what="the switch back")
    wait_for(lambda: session.views_shown > 0, what="its view")
    assert session.runner.steps_done == [False, False], "a new runner starts without ticks"
    assert session.guide.done == (False, True), "the guide shows the tick the tab earned"
    assert session.keys.play_pause.disabled, "a static lesson: no run, no keys"


def test_the_keys_are_off_in_a_lesson_without_run_controls(tab_session) -> None:
    session = tab_session
    assert session.keys.play_pause.disabled and session.keys.step.disabled
    assert session.keys.play_pause.hotkey == "space" and session.keys.step.hotkey == "arrowright"
    session._toggle_play()  # a static scene: space does nothing
    session.runner.refresh()
    wait_for(lambda: session.views_shown > 1, what="another view")
    assert not session.runner.playing
