"""GUI inputs generated from a lesson's :class:`~app.course.lesson.Param` declarations, and what a
value typed into them means for the loop.

float / int: a slider with the unit in its label and a number box beside it (a text field when
the range has too many steps for a slider, or spans three decades or more: tolerances, seeds,
sample counts); choice: a dropdown; bool: a checkbox; pose: a text field ``x,y,z,rx,ry,rz``
(m, deg). The help text, the range, whether a change resets the run and how typing is read
are in the input's hint.

What the browser sends (viser 1.1.1, measured in headless chromium): a slider's number box is a
Mantine NumberInput that sends a number at every keystroke, out of range included, drops
letters ("1e3" arrives as 1 then 13) and sends nothing for an empty or letters-only box, nor on
Enter; leaving it clamps a number out of range to the range. It keeps at most the slider's
``precision`` decimals (viser derives it from the step: 12.7 typed into a 1-degree slider would
arrive as 127), so every box here takes :data:`BOX_DECIMALS`. :mod:`app.ui.box_typing` tells its
keystrokes from the track's moves. A text field sends its whole text at every keystroke, and
is read once the typing stops (scientific notation included). Every number input holds a float
(viser casts what arrives to the type of the input's value: an int input would turn 2.5 into 2
before anyone could say so), so that :func:`read_input` sees 2.5 and says it used 2.
"""

from __future__ import annotations

import contextlib
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.core import geometry as geo
from app.course.lesson import Param
from app.ui.box_typing import box_text

__all__ = [
    "BOX_DECIMALS",
    "Reading",
    "add_param_input",
    "format_value",
    "is_text_input",
    "param_label",
    "read_input",
    "to_widget_value",
]

MAX_SLIDER_STEPS = 2000  # beyond this many steps a text field is easier to use
DECADES_RATIO = 1000.0  # a positive range whose high is this many times its low: a text field
BOX_DECIMALS = 6  # decimals a slider's box takes (the rest of a typed number is dropped)
SHOWN_CHARS = 32  # of a student's text quoted in a notice (one short line)


def param_label(param: Param) -> str:
    """The label a student sees: the parameter's name (its CLI key) and unit."""
    return f"{param.name} [{param.unit}]" if param.unit else param.name


def _hint(param: Param) -> str:
    effect = "acts on the running loop" if param.live else "restarts the run"
    hint = f"{param.help}. Range: {param.describe_range()}; {effect}."
    if param.kind in ("float", "int") and not is_text_input(param):
        return hint + (
            " Typed in the box, a number is read whole once you stop typing; the box takes"
            " digits, - and . only (no 1e3), and an empty box changes nothing."
        )
    if is_text_input(param):
        return (
            hint
            + " Read once you stop typing"
            + (" (1e-3 works)." if param.kind in ("float", "int") else ".")
        )
    return hint


def _use_slider(param: Param) -> bool:
    span = (param.high - param.low) / param.step
    on_grid = abs(param.low / param.step - round(param.low / param.step)) < 1e-9
    decades = param.low > 0 and param.high >= DECADES_RATIO * param.low
    return span <= MAX_SLIDER_STEPS and on_grid and not decades


def is_text_input(param: Param) -> bool:
    """True when ``param``'s input is a text field (it sends every keystroke's text)."""
    return param.kind == "pose" or (param.kind in ("float", "int") and not _use_slider(param))


def format_value(param: Param, value: Any) -> str:
    """A parameter value as a student reads it (and types it)."""
    if param.kind == "float":
        return f"{float(value):g}"
    if param.kind == "bool":
        return "true" if value else "false"
    return str(value)


def to_widget_value(param: Param, value: Any) -> Any:
    """A parameter value as its input holds it (a number input always holds a float)."""
    if is_text_input(param):
        return format_value(param, value)
    if param.kind in ("float", "int"):
        return float(value)
    if param.kind == "bool":
        return bool(value)
    if param.kind == "choice":
        return param.choice_label(value)  # a dropdown shows (and sends) labels
    return value


class Quiet:
    """Says, per thread, that the UI itself is writing an input, whose callback must then not
    hand the value back: ``with quiet():`` around the write, ``if quiet.on:`` in the callback."""

    def __init__(self) -> None:
        self._local = threading.local()

    @property
    def on(self) -> bool:
        return getattr(self._local, "on", False)

    @contextlib.contextmanager
    def __call__(self):
        self._local.on = True
        try:
            yield
        finally:
            self._local.on = False


@dataclass(frozen=True)
class Reading:
    """What one value sent by an input means for the loop.

    ``value``: the parameter value to hand to the loop, or None when the input is refused (the
    loop keeps the value it has). ``notice``: one line for the student when the input was
    refused or altered (rounded), empty when it is used as it is.
    """

    value: Any
    notice: str = ""

    @property
    def refused(self) -> bool:
        return self.value is None


def _quote(text: str) -> str:
    text = str(text).strip()
    return repr(text if len(text) <= SHOWN_CHARS else text[: SHOWN_CHARS - 1] + "…")


def _shown(number: float) -> str:
    """A number as its box showed it (decimal), or short (``g``) when that is not exact."""
    text = box_text(number)
    return text if len(text) <= 12 and float(text) == number else f"{number:g}"


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_input(param: Param, raw: Any, current: Any) -> Reading:
    """What ``raw`` (a number from a slider or its box, or a text field's text) means for
    ``param``, whose loop now uses ``current``.

    Refused: text that is not a number or not a pose, a number out of range or not finite.
    Altered: a fraction for an int is rounded to the nearest whole number (halves to even, as
    Python rounds). The notice names the parameter, says what was wrong and what the loop uses,
    e.g. ``gain: 19 is out of range 0 to 10 1/s; kept 0.5``. Choices and bools come from a
    dropdown or a checkbox, which send only legal values: they are only validated.
    """
    kept = f"kept {format_value(param, current)}"
    if param.kind in ("float", "int"):
        if isinstance(raw, str):
            text = raw.strip()
            if not text:
                return Reading(None, f"{param.name}: the field is empty; {kept}")
            try:
                number = float(text)
            except ValueError:
                return Reading(None, f"{param.name}: {_quote(text)} is not a number; {kept}")
            shown = text if len(text) <= SHOWN_CHARS else _shown(number)
        elif isinstance(raw, bool) or not isinstance(raw, (int, float, np.number)):
            return Reading(None, f"{param.name}: {_quote(str(raw))} is not a number; {kept}")
        else:
            number = float(raw)
            shown = _shown(number)
        if not math.isfinite(number):
            return Reading(None, f"{param.name}: {shown} is not a finite number; {kept}")
        note = ""
        if param.kind == "int":
            whole = round(number)
            if whole != number:
                note = f"{param.name}: {shown} is not a whole number; used {whole}"
                shown = f"{shown} (rounded to {whole})"
            number = whole
        if not param.low <= number <= param.high:
            unit = f" {param.unit}" if param.unit else ""
            return Reading(
                None,
                f"{param.name}: {shown} is out of range {param.low:g} to {param.high:g}{unit}; "
                f"{kept}",
            )
        return Reading(int(number) if param.kind == "int" else float(number), note)
    if param.kind == "pose":
        text = str(raw).strip()
        if not text:
            return Reading(None, f"{param.name}: the field is empty; {kept}")
        parts = [part.strip() for part in text.replace(";", ",").split(",")]
        bad = next((part for part in parts if not _is_number(part)), None)
        if bad is not None:
            what = _quote(bad) if len(parts) == 1 else f"{_quote(bad)} in {_quote(text)}"
            return Reading(None, f"{param.name}: {what} is not a number; {kept}")
        if len(parts) != 6:
            count = f"{len(parts)} number" + ("" if len(parts) == 1 else "s")
            why = f"is {count}, a pose is 6"
            return Reading(None, f"{param.name}: {_quote(text)} {why}; {kept}")
        try:
            geo.parse_pose(text)
        except ValueError:
            return Reading(None, f"{param.name}: {_quote(text)} is not finite; {kept}")
        return Reading(text)
    if param.kind == "choice":
        return Reading(param.choice_from_label(str(raw)))
    return Reading(param.validate(raw))


def add_param_input(gui, param: Param, value: Any, on_change: Callable[[Param, Any], None]):
    """Add the input for ``param`` showing ``value``; ``on_change(param, raw)`` gets what the
    input sends (for :func:`read_input`)."""
    label, hint = param_label(param), _hint(param)
    initial = to_widget_value(param, value)
    if param.kind in ("float", "int") and not is_text_input(param):
        low, high, step = float(param.low), float(param.high), float(param.step)
        handle = gui.add_slider(
            label, min=low, max=high, step=step, initial_value=initial, hint=hint
        )
        handle.precision = BOX_DECIMALS  # "12.7" must not arrive as 127, nor "2.5" as 25
    elif param.kind == "choice":
        options = [param.choice_label(v) for v in param.choice_values]
        handle = gui.add_dropdown(label, options=options, initial_value=initial, hint=hint)
    elif param.kind == "bool":
        handle = gui.add_checkbox(label, initial_value=initial, hint=hint)
    else:
        handle = gui.add_text(label, initial_value=initial, hint=hint)
    handle.on_update(lambda event: on_change(param, event.target.value))
    return handle
