"""GUI inputs generated from a lesson's :class:`~app.lesson.Param` declarations.

float / int: a slider with the unit in its label (a number field when the range has too many
steps for a slider: seeds, sample counts); choice: a dropdown; bool: a checkbox; pose: a text
field ``x,y,z,rx,ry,rz`` (m, deg). The help text, the range and whether a change resets the
run are in the input's hint.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from app.lesson import Param

__all__ = ["add_param_input", "param_label", "to_widget_value"]

MAX_SLIDER_STEPS = 2000  # beyond this many steps a number field is easier to use


def param_label(param: Param) -> str:
    """The label a student sees: the parameter's name (its CLI key) and unit."""
    return f"{param.name} [{param.unit}]" if param.unit else param.name


def _hint(param: Param) -> str:
    effect = "acts on the running loop" if param.live else "restarts the run"
    return f"{param.help}. Range: {param.describe_range()}; {effect}."


def _use_slider(param: Param) -> bool:
    span = (param.high - param.low) / param.step
    on_grid = abs(param.low / param.step - round(param.low / param.step)) < 1e-9
    return span <= MAX_SLIDER_STEPS and on_grid


def to_widget_value(param: Param, value: Any) -> Any:
    """A parameter value as its input holds it."""
    if param.kind == "int":
        return int(value)
    if param.kind == "float":
        return float(value)
    return value


def add_param_input(gui, param: Param, value: Any, on_change: Callable[[Param, Any], None]):
    """Add the input for ``param`` showing ``value``; ``on_change(param, new_value)``."""
    label, hint = param_label(param), _hint(param)
    if param.kind in ("float", "int"):
        cast = int if param.kind == "int" else float
        low, high, step = cast(param.low), cast(param.high), cast(param.step)
        add = gui.add_slider if _use_slider(param) else gui.add_number
        if add is gui.add_slider:
            handle = add(label, min=low, max=high, step=step, initial_value=cast(value), hint=hint)
        else:
            handle = add(label, initial_value=cast(value), min=low, max=high, step=step, hint=hint)
    elif param.kind == "choice":
        handle = gui.add_dropdown(label, options=param.choices, initial_value=value, hint=hint)
    elif param.kind == "bool":
        handle = gui.add_checkbox(label, initial_value=bool(value), hint=hint)
    else:
        handle = gui.add_text(label, initial_value=str(value), hint=hint)
    handle.on_update(lambda event: on_change(param, event.target.value))
    return handle
