"""The Parameters tab's reading of what its inputs send, without a browser: numbers arrive as
viser's client sends them (measured: a number per keystroke of a slider's box, the whole text
per keystroke of a text field) into a real runner, and the inputs, their notice lines and the
status notice say what the loop uses."""

from __future__ import annotations

import contextlib
import time

import pytest
import tabs

from app.course.lesson import get_lesson
from app.course.runner import LessonRunner
from app.ui.param_inputs import ParamInputs, note_markdown

PAUSE = 0.3  # [s] the typing pause in these tests (the course's is TYPING_PAUSE)


class FakeHandle:
    """A viser input as the panel sees it: writing ``value`` calls the callbacks when it
    changes (viser does, synchronously), and :meth:`send` is the browser sending a value."""

    def __init__(self, kind: str, label: str, value=None, **kwargs):
        self.kind, self.label, self.kwargs = kind, label, kwargs
        self._value, self._callbacks, self.content = value, [], kwargs.get("content")

    @property
    def value(self):
        return self._value

    @value.setter
    def value(self, value) -> None:
        if value != self._value:
            self._value = value
            self._fire()

    def on_update(self, callback) -> None:
        self._callbacks.append(callback)

    def send(self, value) -> None:
        self._value = value
        self._fire()

    def _fire(self) -> None:
        event = type("Event", (), {"target": self})()
        for callback in self._callbacks:
            callback(event)


class FakeGui:
    def __init__(self):
        self.inputs: dict[str, FakeHandle] = {}
        self.notes: list[FakeHandle] = []

    @contextlib.contextmanager
    def add_folder(self, title):
        yield

    def add_markdown(self, content, **kwargs):
        note = FakeHandle("markdown", "", content=content)
        self.notes.append(note)
        return note

    def _input(self, kind, label, initial_value, **kwargs):
        handle = self.inputs[label.split(" ")[0]] = FakeHandle(kind, label, initial_value)
        return handle

    def add_slider(self, label, *, initial_value, **kwargs):
        return self._input("slider", label, initial_value)

    def add_text(self, label, *, initial_value, **kwargs):
        return self._input("text", label, initial_value)

    def add_dropdown(self, label, *, initial_value, **kwargs):
        return self._input("dropdown", label, initial_value)

    def add_checkbox(self, label, *, initial_value, **kwargs):
        return self._input("checkbox", label, initial_value)


def wait_for(predicate, what: str, timeout: float = 10.0) -> None:
    tabs.wait_for(predicate, timeout, what)


@pytest.fixture
def tab(request):
    """(gui, inputs, runner) of the lesson named by the test's parameter."""
    runner = LessonRunner(get_lesson(request.param))
    gui = FakeGui()
    inputs = ParamInputs(gui, runner.lesson, runner, pause=PAUSE)
    runner.sink = inputs.show  # what the session does with every snapshot, for the inputs
    yield gui, inputs, runner
    inputs.close()
    runner.close()


def typed(handle: FakeHandle, numbers, gap: float = 0.05) -> None:
    """The numbers a box sends as a student types, ``gap`` s apart."""
    for number in numbers:
        handle.send(float(number))
        time.sleep(gap)


def shown_notes(gui: FakeGui) -> list[str]:
    return [n.content for n in gui.notes if n.content != note_markdown("")]


@pytest.mark.parametrize("tab", ["2a-transforms"], indirect=True)
def test_200_typed_into_q1_is_refused_whole_and_keeps_the_value_before_the_typing(tab) -> None:
    gui, inputs, runner = tab
    q1 = gui.inputs["q1"]
    typed(q1, [2, 20, 200])
    assert runner.latest("q1") == 2.0, "the first keystroke looks like a click: used"
    assert q1.value == 200.0, "nothing is put back while the student types"
    wait_for(lambda: inputs.notice, "the refusal")
    assert inputs.notice == "q1: 200 is out of range -166 to 166 deg; kept 0"
    assert runner.latest("q1") == 0.0 and q1.value == 0.0, "back to the value before typing"
    assert shown_notes(gui) == [note_markdown(inputs.notice)]
    q1.send(30.0)  # a drag: used at once, and no old warning stays
    assert runner.latest("q1") == 30.0 and inputs.notice == "" and shown_notes(gui) == []


@pytest.mark.parametrize("tab", ["2a-transforms"], indirect=True)
def test_leaving_the_box_reads_what_was_typed_not_the_clamp(tab) -> None:
    """Mantine clamps 200 to 166 as the box loses focus: 166 is not what was typed."""
    gui, inputs, runner = tab
    q1 = gui.inputs["q1"]
    typed(q1, [2, 20, 200])
    q1.send(166.0)
    assert inputs.notice == "q1: 200 is out of range -166 to 166 deg; kept 0", "read at once"
    assert runner.latest("q1") == 0.0 and q1.value == 0.0
    time.sleep(2 * PAUSE)
    assert runner.latest("q1") == 0.0 and inputs.notice.startswith("q1: 200")


@pytest.mark.parametrize("tab", ["5d-resolved-rate"], indirect=True)
def test_a_typed_value_is_used_whole_once_the_typing_stops(tab) -> None:
    gui, inputs, runner = tab
    gain = gui.inputs["gain"]
    typed(gain, [1, 1.5])
    assert runner.latest("gain") == 1.0  # the first keystroke
    wait_for(lambda: runner.latest("gain") == 1.5, "gain 1.5, whole")
    assert inputs.notice == "" and gain.value == 1.5
    typed(gain, [1, 12])  # 12 is out of range: kept 1.5 (not 1, its first keystroke)
    wait_for(lambda: inputs.notice, "the refusal")
    assert inputs.notice == "gain: 12 is out of range 0 to 10 1/s; kept 1.5"
    assert runner.latest("gain") == 1.5 and gain.value == 1.5


@pytest.mark.parametrize("tab", ["5d-resolved-rate"], indirect=True)
def test_a_drag_reaches_the_loop_at_once(tab) -> None:
    gui, inputs, runner = tab
    gain = gui.inputs["gain"]
    for value in (0.15, 0.35, 0.65, 0.9):
        gain.send(value)
        assert runner.latest("gain") == value
    assert not inputs._settle, "nothing held"


@pytest.mark.parametrize("tab", ["5d-resolved-rate"], indirect=True)
def test_a_fraction_for_an_int_is_read_whole_and_rounded_aloud(tab) -> None:
    gui, inputs, runner = tab
    delay = gui.inputs["delay_frames"]
    typed(delay, [2, 2.5])
    wait_for(lambda: inputs.notice, "the rounding")
    assert inputs.notice == "delay_frames: 2.5 is not a whole number; used 2"
    assert runner.latest("delay_frames") == 2 and delay.value == 2.0


@pytest.mark.parametrize("tab", ["5d-resolved-rate"], indirect=True)
@pytest.mark.parametrize(
    ("name", "text", "notice", "shown"),
    [
        ("tolerance_px", "abc", "tolerance_px: 'abc' is not a number; kept 0.5", "0.5"),
        ("tolerance_px", "", "tolerance_px: the field is empty; kept 0.5", "0.5"),
        ("start", "abc", "start: 'abc' is not a number; kept 0.15,-0.1,1.0,10,-10,50", None),
    ],
)
def test_letters_or_nothing_in_a_text_field_say_not_a_number_and_show_the_value_in_use(
    tab, name, text, notice, shown
) -> None:
    gui, inputs, runner = tab
    field = gui.inputs[name]
    before = runner.latest(name)
    for end in range(1, len(text) + 1) if text else [0]:  # the text at each keystroke
        field.send(text[:end])
    assert field.value == text, "not put back while the student may still type"
    wait_for(lambda: inputs.notice, "the refusal")
    assert inputs.notice == notice
    assert field.value == (shown or before) and runner.latest(name) == before
    assert shown_notes(gui) == [note_markdown(notice)]


@pytest.mark.parametrize("tab", ["5d-resolved-rate"], indirect=True)
def test_scientific_notation_in_a_text_field_is_read(tab) -> None:
    gui, inputs, runner = tab
    field = gui.inputs["tolerance_px"]
    for text in ("1", "1e", "1e-", "1e-3"):
        field.send(text)
    wait_for(lambda: runner.latest("tolerance_px") == 1e-3, "1e-3")
    assert inputs.notice == ""


@pytest.mark.parametrize("tab", ["5d-resolved-rate"], indirect=True)
def test_reset_parameters_ends_the_typing_and_the_old_warning(tab) -> None:
    gui, inputs, runner = tab
    gain = gui.inputs["gain"]
    gain.send(3.0)  # a click on the track
    time.sleep(1.5 * PAUSE)
    typed(gain, [30])  # a while later a 0 typed after it: held, then refused (3 kept)
    wait_for(lambda: inputs.notice, "the refusal")
    assert inputs.notice.endswith("kept 3") and gain.value == 3.0
    inputs.cancel_settling()
    runner.reset_params()
    wait_for(lambda: gain.value == 0.5, "the default shown")
    assert inputs.notice == "" and shown_notes(gui) == []
    gain.send(5.0)  # long after: "5" is no keystroke of "0.5"'s typing
    assert runner.latest("gain") == 5.0


def test_a_notice_line_keeps_its_height_and_its_text_is_inert() -> None:
    empty, said = note_markdown(""), note_markdown("start: '<b>1,2</b>' is 2 numbers\n\nx")
    style = empty.split(">", 1)[0].split('title="')[0]
    assert said.startswith(style) and "height: 1.5em" in style and "nowrap" in style
    assert "<b>" not in said and "&lt;b&gt;" in said and "\n" not in said
