"""What a value sent by a browser input means for the loop: used, rounded aloud, or refused
with one line that names the parameter, the fault and the value the loop keeps."""

from __future__ import annotations

import math

import pytest

from app.course.lesson import Param, get_lesson
from app.ui.widgets import BOX_DECIMALS, is_text_input, read_input, to_widget_value

LESSON = get_lesson("5d-resolved-rate")
GAIN = LESSON.param("gain")  # float 0..10 1/s, a slider
DELAY = LESSON.param("delay_frames")  # int 0..10 samples, a slider
TOLERANCE = LESSON.param("tolerance_px")  # float, too many steps: a text field
SEED = LESSON.param("seed")  # int, a text field
START = LESSON.param("start")  # a pose, a text field


def test_the_inputs_are_the_ones_measured_in_the_browser() -> None:
    assert not is_text_input(GAIN) and not is_text_input(DELAY)
    assert is_text_input(TOLERANCE) and is_text_input(SEED) and is_text_input(START)
    # Number inputs hold floats (viser casts what arrives to that type: an int would truncate
    # 2.5 before it could be said); text fields hold text.
    assert to_widget_value(DELAY, 3) == 3.0 and isinstance(to_widget_value(DELAY, 3), float)
    assert to_widget_value(SEED, 7) == "7" and to_widget_value(TOLERANCE, 0.5) == "0.5"


def test_a_range_that_spans_three_decades_is_typed_as_text() -> None:
    """The slider's box drops the e of 1e-3: where such values are useful, a text field."""
    three = get_lesson("3-architectures")
    assert is_text_input(three.param("tolerance_px"))  # 0.01 to 20: 2000 steps, 3.3 decades
    assert not is_text_input(three.param("joint_rate_hz"))  # 100 to 10000: two decades
    assert not is_text_input(three.param("gain"))  # from 0: no decades to span


class FakeGui:
    """Records the inputs made (the part of viser's GUI API that add_param_input uses)."""

    def __init__(self):
        self.made: list[tuple[str, str, dict]] = []

    def _add(self, kind, label, **kwargs):
        handle = type("Handle", (), {"on_update": lambda self, f: None})()
        handle.kind, handle.label, handle.kwargs = kind, label, kwargs
        self.made.append(handle)
        return handle

    def add_slider(self, label, **kw):
        return self._add("slider", label, **kw)

    def add_text(self, label, **kw):
        return self._add("text", label, **kw)


def test_a_sliders_box_takes_decimals_and_its_hint_says_how_typing_is_read() -> None:
    """viser gives a 1-degree slider's box no decimals ("12.7" would arrive as 127)."""
    from app.ui.widgets import add_param_input

    gui = FakeGui()
    q1 = get_lesson("2a-transforms").param("q1")
    slider = add_param_input(gui, q1, 0.0, lambda p, v: None)
    assert slider.kind == "slider" and slider.precision == BOX_DECIMALS >= 3
    assert add_param_input(gui, DELAY, 0, lambda p, v: None).precision == BOX_DECIMALS
    assert "read whole once you stop typing" in slider.kwargs["hint"]
    assert "no 1e3" in slider.kwargs["hint"]
    text = add_param_input(gui, TOLERANCE, 0.5, lambda p, v: None)
    assert text.kind == "text" and "1e-3 works" in text.kwargs["hint"]
    assert (
        "1e-3" not in add_param_input(gui, START, "0,0,1,0,0,0", lambda p, v: None).kwargs["hint"]
    )


@pytest.mark.parametrize("raw", [0.0, 0.55, 10.0, 3])
def test_a_legal_number_is_used_as_it_is(raw) -> None:
    reading = read_input(GAIN, raw, 0.5)
    assert reading.value == float(raw) and reading.notice == "" and not reading.refused


@pytest.mark.parametrize(
    ("raw", "shown"), [(-5.0, "-5"), (19.0, "19"), (1e9, "1000000000"), (12.75, "12.75")]
)
def test_a_number_out_of_range_is_refused_and_says_what_is_kept(raw, shown) -> None:
    """The number is quoted as its box showed it (decimal, as typed)."""
    reading = read_input(GAIN, raw, 0.5)
    assert reading.refused
    assert reading.notice == f"gain: {shown} is out of range 0 to 10 1/s; kept 0.5"


@pytest.mark.parametrize("raw", [math.nan, math.inf, -math.inf])
def test_a_number_that_is_not_finite_is_refused(raw) -> None:
    reading = read_input(GAIN, raw, 2.0)
    assert reading.refused and reading.notice.endswith("is not a finite number; kept 2")


def test_a_fraction_for_an_int_is_rounded_and_said() -> None:
    reading = read_input(DELAY, 2.5, 0)
    assert reading.value == 2 and isinstance(reading.value, int)  # halves to even
    assert reading.notice == "delay_frames: 2.5 is not a whole number; used 2"
    assert read_input(DELAY, 2.7, 0).value == 3
    assert read_input(DELAY, 4.0, 0) == read_input(DELAY, 4, 0)
    assert read_input(DELAY, 4.0, 0).notice == ""
    over = read_input(DELAY, 10.6, 1)  # rounds to 11: out of range, refused
    assert over.refused and over.notice.endswith("out of range 0 to 10 samples; kept 1")


@pytest.mark.parametrize(
    ("text", "notice"),
    [
        ("abc", "tolerance_px: 'abc' is not a number; kept 0.5"),
        ("", "tolerance_px: the field is empty; kept 0.5"),
        ("   ", "tolerance_px: the field is empty; kept 0.5"),
        ("0.5.5", "tolerance_px: '0.5.5' is not a number; kept 0.5"),
        ("1e9", "tolerance_px: 1e9 is out of range 1e-06 to 20 px; kept 0.5"),
        ("nan", "tolerance_px: nan is not a finite number; kept 0.5"),
    ],
)
def test_text_that_is_not_a_legal_number_is_refused_like_the_cli(text, notice) -> None:
    reading = read_input(TOLERANCE, text, 0.5)
    assert reading.refused and reading.notice == notice


def test_a_number_typed_as_text_is_read() -> None:
    assert read_input(TOLERANCE, " 2 ", 0.5).value == 2.0
    assert read_input(SEED, "42", 0).value == 42
    rounded = read_input(SEED, "2.5", 0)
    assert rounded.value == 2 and rounded.notice == "seed: 2.5 is not a whole number; used 2"


@pytest.mark.parametrize(
    ("text", "why"),
    [
        ("1,2", "'1,2' is 2 numbers, a pose is 6"),
        ("0.5", "'0.5' is 1 number, a pose is 6"),
        ("abc", "'abc' is not a number"),
        ("a,b,c,d,e,f", "'a' in 'a,b,c,d,e,f' is not a number"),
        ("0,0,1,0,x0,0", "'x0' in '0,0,1,0,x0,0' is not a number"),
        ("0,0,1,0,0,inf", "'0,0,1,0,0,inf' is not finite"),
        ("", "the field is empty"),
        ("  ", "the field is empty"),
    ],
)
def test_a_pose_that_is_not_one_is_refused(text, why) -> None:
    kept = "0.15,-0.1,1.0,10,-10,50"
    reading = read_input(START, text, kept)
    assert reading.refused and reading.notice == f"start: {why}; kept {kept}"


def test_a_pose_is_used_and_long_text_is_shortened_in_the_notice() -> None:
    assert read_input(START, "0,0,1,0,0,5", "x").value == "0,0,1,0,0,5"
    reading = read_input(START, "9" * 200, "0,0,1,0,0,0")
    assert reading.refused and len(reading.notice) < 100 and "…" in reading.notice
    assert reading.notice.endswith("is 1 number, a pose is 6; kept 0,0,1,0,0,0")


def test_choices_and_bools_are_validated() -> None:
    robot = LESSON.param("robot")
    assert read_input(robot, "ideal", "panda").value == "ideal"
    flag = Param.bool("flag", False, help="a flag")
    assert read_input(flag, True, False).value is True


def test_a_choice_shows_its_labels_and_hands_the_loop_its_key() -> None:
    """The dropdown shows "calibrated (2e)"; the loop gets (and compares) the key."""
    from app.course.runs.ibvs import PARAMS, EstimatedCamera

    param = next(p for p in PARAMS if p.name == "estimated_camera")
    assert to_widget_value(param, EstimatedCamera.CALIBRATED) == "calibrated (2e)"
    reading = read_input(param, "calibrated (2e)", EstimatedCamera.ERROR_SLIDERS)
    assert reading.value is EstimatedCamera.CALIBRATED and not reading.notice
    assert param.parse("calibrated") is param.parse("calibrated (2e)") is EstimatedCamera.CALIBRATED
    assert param.describe_range() == "one of error sliders | calibrated"
