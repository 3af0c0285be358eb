"""Per-tab sessions, in-process and without a browser: independence, freeing, bad input.

A tab is faked at the protocol level (tests/tabs.py): a websocket that reports a viewer camera
(viser counts a client as connected from its first camera message) and drains what the server
sends.
"""

from __future__ import annotations

import dataclasses
import html

import pytest
from tabs import FakeTab, wait_for

from app.course.lesson import get_lesson
from app.ui.param_inputs import note_markdown
from app.ui.server import Course

LESSON = get_lesson("5d-resolved-rate")
SECOND = dataclasses.replace(LESSON, id="5d-copy", title="A second lesson for the picker")


@pytest.fixture
def course():
    c = Course(port=0, lessons={LESSON.id: LESSON, SECOND.id: SECOND})
    yield c
    c.stop()


def test_two_tabs_have_independent_loops_and_a_closed_tab_frees_its_session(course) -> None:
    a, b = FakeTab(course.port), FakeTab(course.port)
    wait_for(lambda: len(course.sessions) == 2, what="two sessions")
    sa, sb = course.sessions.values()
    assert sa.runner is not sb.runner and sa.runner.loop is not sb.runner.loop
    assert sa.runner.alive and sb.runner.alive and sa.runner._thread is not sb.runner._thread

    sa.runner.set_param("gain", 2.0)
    sa.runner.set_param("robot", "ideal")
    sa.runner.set_speed(4.0)
    sa.runner.play()
    wait_for(lambda: sa.runner.loop.k > 20, what="tab A to run")
    assert sb.runner.loop.k == 0 and sb.runner.params["gain"] == 0.5
    assert sb.runner.params["robot"] == "panda"
    wait_for(lambda: sa.frames_sent > 5, what="camera images for tab A")

    a.close()
    wait_for(lambda: len(course.sessions) == 1, what="tab A's session to go")
    (gone,) = [s for s in (sa, sb) if s not in course.sessions.values()]
    (kept,) = course.sessions.values()
    wait_for(lambda: not gone.runner.alive, 30, "the closed tab's runner thread to end")
    assert kept.runner.alive
    b.close()
    wait_for(lambda: not course.sessions, what="tab B's session to go")
    wait_for(lambda: not kept.runner.alive, 30, "the last runner thread to end")


def test_switching_lesson_replaces_the_runner(course) -> None:
    tab = FakeTab(course.port)
    try:
        wait_for(lambda: course.sessions, what="a session")
        (session,) = course.sessions.values()
        first = session.runner
        session.picker.value = "V-D · 5d-copy · A second lesson for the picker"
        wait_for(lambda: session.lesson.id == "5d-copy", what="the switch")
        assert session.runner is not first and not first.alive and session.runner.alive
        assert set(session.inputs.handles) == {p.name for p in SECOND.params}
    finally:
        tab.close()


def test_bad_input_in_a_field_is_refused_and_shown(course) -> None:
    tab = FakeTab(course.port)
    try:
        wait_for(lambda: course.sessions, what="a session")
        (session,) = course.sessions.values()
        start = session.inputs.handles["start"]
        default = LESSON.param("start").default
        start.value = "<b>1,2</b>"  # as if typed: the callback runs
        assert start.value == "<b>1,2</b>", "not put back while the student may still type"
        wait_for(lambda: start.value == default, 10, "the field to be put back")
        wait_for(lambda: "kept" in session.status.content, what="the notice")
        assert "<b>" not in session.status.content, "user text must reach markdown escaped"
        assert "&lt;b&gt;1,2&lt;/b&gt;" in session.status.content
        note = session.inputs._notes["start"]
        assert "&lt;b&gt;" in note.content and "<b>" not in note.content
        assert note.order > start.order, "the notice sits under its field, in its folder"
        assert session.runner.params["start"] == default
        start.value = "0,0,0.8,0,0,10"  # a good pose: used once the typing stops, notice gone
        wait_for(lambda: session.runner.params["start"] == "0,0,0.8,0,0,10", 10, "the new start")
        wait_for(lambda: "kept" not in session.status.content, what="the notice to go")
        assert note.content == note_markdown("") and note.visible, "empty, its line kept"
    finally:
        tab.close()


def test_what_the_browser_sends_is_put_back_and_said_when_refused_or_rounded(course) -> None:
    """Values as viser's client sends them over the websocket (measured in chromium: its number
    box sends "-5" as -5, "1e9" as 1 then 19, and a fraction in an int's box as it is). What
    the track cannot send is typed: read once the typing stops, then used or put back."""
    tab = FakeTab(course.port)
    try:
        wait_for(lambda: course.sessions, what="a session")
        (session,) = course.sessions.values()
        runner, gain, delay = (
            session.runner,
            session.inputs.handles["gain"],
            session.inputs.handles["delay_frames"],
        )
        wait_for(lambda: session.views_shown > 0, what="the first view")
        tab.type_into(gain, 19)
        said = html.escape("gain: 19 is out of range 0 to 10 1/s; kept 0.5")
        wait_for(lambda: said in session.status.content, what="the out-of-range notice")
        assert gain.value == 0.5 and runner.latest("gain") == 0.5, "the field shows what is used"
        assert "kept 0.5" in session.inputs._notes["gain"].content
        tab.type_into(gain, 2.0)  # a good value clears the notice
        wait_for(lambda: runner.params["gain"] == 2.0, what="gain 2")
        wait_for(lambda: "kept" not in session.status.content, what="the notice to go")
        tab.type_into(delay, 2.5)
        said = html.escape("delay_frames: 2.5 is not a whole number; used 2")
        wait_for(lambda: said in session.status.content, what="the rounding notice")
        assert runner.latest("delay_frames") == 2 and delay.value == 2.0
        wait_for(lambda: runner.params["delay_frames"] == 2, what="delay 2 applied")
        tab.type_into(delay, -1)
        wait_for(lambda: "kept 2" in session.status.content, what="the refusal")
        assert delay.value == 2.0 and runner.params["delay_frames"] == 2
    finally:
        tab.close()


def test_a_diverging_run_is_shown_and_reset_works(course) -> None:
    tab = FakeTab(course.port)
    try:
        wait_for(lambda: course.sessions, what="a session")
        (session,) = course.sessions.values()
        runner = session.runner
        session.inputs.handles["robot"].value = "ideal"
        session.inputs.handles["start"].value = "0,0,0.75,0,0,180"
        session.inputs.handles["gain"].value = 2.0
        wait_for(lambda: runner.params["start"] == "0,0,0.75,0,0,180", what="the typed start")
        session._set_speed("x4")
        session._run_command("Play")
        wait_for(lambda: "stopped:" in session.status.content, what="the stop")
        assert "singular" in session.status.content
        session._run_command("Pause")
        revision = runner.revision
        session._run_command("Reset")
        wait_for(lambda: "paused" in session.status.content, what="the reset")
        assert runner.alive and runner.loop.k == 0 and runner.revision == revision + 1
    finally:
        tab.close()


def test_a_closed_tab_leaves_nothing_behind(course) -> None:
    """No thread, and no session, runner or loop object once the tab is gone."""
    import gc
    import weakref

    tab = FakeTab(course.port)
    wait_for(lambda: course.sessions, what="a session")
    session = next(iter(course.sessions.values()))
    thread = session.runner._thread
    refs = [weakref.ref(o) for o in (session, session.runner, session.runner.loop)]
    session.runner.play()
    loop = refs[2]
    wait_for(lambda: loop().k > 3, what="the loop to run")
    del session
    tab.close()
    wait_for(lambda: not course.sessions, what="the session to go")
    wait_for(lambda: not thread.is_alive(), 30, "the runner thread to end")
    gc.collect()
    assert all(ref() is None for ref in refs), "a closed tab's objects are still referenced"


def _toggle_lesson():
    """A minimal scene lesson whose bool parameter adds and removes a panel, a plot, a frame."""
    import numpy as np

    from app.course.lesson import Check, CheckResult, Equation, Lesson, Param, Step
    from app.course.scene_loop import SceneLoop
    from app.course.view import Frame, ImagePanel, Plot, View

    def draw(loop):
        extra = loop.params["extra"]
        image = np.zeros((48, 64, 3), np.uint8)
        return View(
            frames=[Frame("a", np.eye(4))] + ([Frame("b", np.eye(4))] if extra else []),
            images=[ImagePanel("first", image)] + ([ImagePanel("second", image)] if extra else []),
            plots=[Plot("p", np.arange(3.0), (("y", np.arange(3.0)),))] if extra else [],
        )

    return Lesson(
        id="0-toggle", section="test", title="toggle", summary="a test lesson",
        equations=(Equation("1", "x"),), params=(Param.bool("extra", False, help="add items"),),
        steps=(Step("only", "text"),),
        build=lambda p: SceneLoop(p, draw),
        configure=lambda loop, p: loop.params.update(p),
        checks=(Check("none", "none", lambda: CheckResult(True, "")),),
    )  # fmt: skip


def test_view_items_that_come_and_go_are_added_and_removed() -> None:
    lesson = _toggle_lesson()
    course = Course(port=0, lessons={lesson.id: lesson})
    tab = FakeTab(course.port)
    try:
        wait_for(lambda: course.sessions, what="a session")
        (session,) = course.sessions.values()
        wait_for(lambda: session.views_shown > 0, what="the first view")
        assert set(session.figures.images) == {"first"} and session.plots is None
        assert len([n for n in session.scene.handles if n.startswith("/frame/")]) == 1
        session.inputs.handles["extra"].value = True
        wait_for(
            lambda: set(session.figures.images) == {"first", "second"}, what="the second panel"
        )
        wait_for(lambda: "/frame/b" in session.scene.handles, what="the second frame")
        wait_for(lambda: session.plots is not None and "p" in session.plots.charts, what="a plot")
        session.inputs.handles["extra"].value = False
        wait_for(lambda: set(session.figures.images) == {"first"}, what="the panel to go")
        wait_for(lambda: "/frame/b" not in session.scene.handles, what="the frame to go")
        wait_for(lambda: not session.plots.charts, what="the plot to go")
    finally:
        tab.close()
        course.stop()


def test_set_up_this_step_and_reset_parameters_in_a_tab(course) -> None:
    """The guide's button applies the step's set-up and the inputs show it; Reset parameters
    puts the defaults back in the loop and in the inputs."""
    tab = FakeTab(course.port)
    try:
        wait_for(lambda: course.sessions, what="a session")
        (session,) = course.sessions.values()
        wait_for(lambda: session.views_shown > 0, what="the first view")
        runner = session.runner
        tab.type_into(session.inputs.handles["gain"], 3.0)
        wait_for(lambda: runner.params["gain"] == 3.0, what="the typed gain")
        step = next(i for i, s in enumerate(LESSON.steps) if s.setup is not None)
        session.guide.index = step  # the student has gone to that step
        session.guide._set_up_clicked(None)
        wait_for(lambda: runner.params["gain"] == 0.5, what="the set-up")
        wait_for(lambda: session.inputs.handles["gain"].value == 0.5, what="the input to show it")
        tab.type_into(session.inputs.handles["noise_px"], 1.0)
        wait_for(lambda: runner.params["noise_px"] == 1.0, what="the typed noise")
        revision = runner.revision
        session._reset_params()
        wait_for(lambda: runner.params == LESSON.defaults(), what="the defaults")
        wait_for(
            lambda: session.inputs.handles["noise_px"].value == 0.0, what="the input to show it"
        )
        assert runner.revision > revision, "Reset parameters starts a new run"
        assert session.inputs.handles["gain"].value == 0.5 and runner.loop.k == 0
    finally:
        tab.close()


def test_a_teachers_preset_opens_every_new_tab_with_its_values() -> None:
    """``vservo serve --lesson ID --set KEY=VALUE``: each tab's run and inputs start there."""
    course = Course(port=0, lessons={LESSON.id: LESSON}, lesson_id=LESSON.id,
                    values={"gain": 2.0, "robot": "ideal"})  # fmt: skip
    tabs = []
    try:
        tabs = [FakeTab(course.port), FakeTab(course.port)]
        wait_for(lambda: len(course.sessions) == 2, what="two sessions")
        for session in course.sessions.values():
            wait_for(lambda s=session: s.views_shown > 0, what="the first view")
            assert (
                session.runner.params["gain"] == 2.0 and session.runner.params["robot"] == "ideal"
            )
            assert session.inputs.handles["gain"].value == 2.0
            assert session.inputs.handles["robot"].value == "ideal"
    finally:
        for tab in tabs:
            tab.close()
        course.stop()


def test_a_preset_that_no_longer_builds_opens_the_lesson_at_its_defaults() -> None:
    """A teacher's preset whose start cannot be built any more (``--set images=video`` and
    the video file deleted since): the tab still gets the lesson, at its defaults."""
    import dataclasses

    from app.course.lesson import ParamError

    def refuse_the_preset(params):
        if params["gain"] == 2.0:
            raise ParamError("images: the video file is gone")
        return LESSON.build(params)

    lesson = dataclasses.replace(LESSON, build=refuse_the_preset)
    course = Course(port=0, lessons={lesson.id: lesson}, lesson_id=lesson.id,
                    values={"gain": 2.0})  # fmt: skip
    tab = None
    try:
        tab = FakeTab(course.port)
        wait_for(lambda: course.sessions, what="a session")
        (session,) = course.sessions.values()
        wait_for(lambda: session.views_shown > 0, what="the first view")
        assert session.runner.params["gain"] == 0.5
    finally:
        if tab is not None:
            tab.close()
        course.stop()


def test_the_checks_tab_runs_the_lessons_checks_with_their_figures(course) -> None:
    tab = FakeTab(course.port)
    try:
        wait_for(lambda: course.sessions, what="a session")
        (session,) = course.sessions.values()
        wait_for(lambda: session.views_shown > 0, what="the first view")
        panel = session.checks
        assert f"{len(LESSON.checks)} checks" in panel.results.content
        panel.start()
        assert panel.done.wait(120), "the checks should finish"
        text = panel.results.content
        assert f"{len(LESSON.checks)} of {len(LESSON.checks)} checks pass" in text
        assert "visp\\-191\\-iterations" in text and "191" in text  # names escaped, figures
        assert not panel.button.disabled
    finally:
        tab.close()
