"""What the numbers a slider sends mean: its track moved (use the number at once) or a student
is typing in the box beside it (hold the number, read it whole once the typing stops).

Measured in headless chromium (viser 1.1.1, Mantine 9): the box sends a number at every
keystroke that leaves a number in it ("200" arrives as 2, 20, 200; "1.5" as 1, 1.5; "1e3" as 1,
13: the box drops letters, "e" included), and nothing for a box emptied or holding only "-",
nothing on Enter and nothing on leaving the box, except that leaving a box that holds a number
out of range sends it clamped to the range (200 in -166..166 sends 166). The track sends numbers
on its grid and in its range: at each step of a drag, at a click, at each arrow key. A drag and
typing come through the same message; these are the marks that tell them apart:

- a number out of the range or off the grid: only the box sends it, so it is typed;
- a number whose decimal text extends or shortens the text of a typed number, or of a number
  that came on its own (nothing for a moment, :attr:`BoxTyping.pause`, before it), sent a
  moment before: a keystroke ("20" after "2", "1.55" after "1.5"). Within a drag the samples
  come one after the other, so a sample that happens to extend the one before (0.55 after 0.5)
  is a move, except a drag's second sample that extends its first (held until the third);
- a number that is exactly the range's end, right after a typed number beyond that end: the
  box clamping as it is left (it is the typed number that is read, not the clamp);
- anything else moved the track, or is the first keystroke of a typing (which looks like a
  click on the track): used at once, so that a drag reaches the image without delay.

A typed number that is refused puts back the value in use before the typing began (its first
keystroke, used at once, included).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Any

__all__ = ["BoxTyping", "Heard", "box_text"]

GRID_TOLERANCE = 1e-6  # [steps] a number this close to the grid came from the track


def box_text(number: float) -> str:
    """``number`` as the box shows it: decimal, no exponent, no trailing zeros."""
    return f"{number:.6f}".rstrip("0").rstrip(".")  # -0.0 stays "-0", as typed


class Heard(Enum):
    """What one number from a slider is."""

    MOVED = "moved"  # the track moved (or a first keystroke): use it now
    TYPED = "typed"  # a keystroke: hold it, read it whole once the typing stops
    LEFT = "left"  # the box clamped a typed number as it was left: read the typed one now


@dataclass(frozen=True)
class Arrival:
    """One number an input sent: when, what was in use before its typing began, and whether
    it was typed."""

    value: float
    at: float  # [s] monotonic clock
    before: Any  # the value in use before the typing (or the move) that sent it
    typed: bool
    alone: bool  # nothing came for a pause before it (a click, or a first keystroke)


class BoxTyping:
    """Tells the moves of one slider from typing in its box (see the module docstring)."""

    def __init__(self, low: float, high: float, step: float, pause: float):
        self.low, self.high, self.step = float(low), float(high), float(step)
        self.pause = pause  # [s] without a keystroke: the typing has stopped
        self._last: Arrival | None = None

    def on_track(self, value: float) -> bool:
        """True if the track itself can send ``value`` (in the range, on the grid)."""
        if not self.low <= value <= self.high:
            return False
        steps = (value - self.low) / self.step
        return abs(steps - round(steps)) < GRID_TOLERANCE or value == self.high

    def _clamped(self, value: float, typed: float) -> bool:
        """True if ``value`` is the range's end that ``typed`` lies beyond."""
        above = typed > self.high and value == self.high
        return above or (typed < self.low and value == self.low)

    def hear(self, value: float, now: float, in_use: Any) -> tuple[Heard, Arrival]:
        """What ``value``, sent at ``now`` [s] while the loop uses ``in_use``, is; and the
        arrival to read (for LEFT: the typed number, not the clamp)."""
        value = float(value)
        last = self._last
        since = float("inf") if last is None else now - last.at
        # Leaving the box: the typed number is read now, or was just read and put back.
        if (
            last is not None
            and last.typed
            and since <= 2 * self.pause
            and self._clamped(value, last.value)
        ):
            return Heard.LEFT, last
        recent = last is not None and since <= self.pause
        edit = recent and _edits(value, last.value)
        keystroke = edit and (last.typed or last.alone)
        before = last.before if recent and (last.typed or edit) else in_use
        typed = keystroke or not self.on_track(value)
        arrival = Arrival(value, now, before, typed=typed, alone=not recent)
        self._last = arrival
        return (Heard.TYPED if arrival.typed else Heard.MOVED), arrival

    def forget(self) -> None:
        """No typing is going on (the runner set the value itself)."""
        self._last = None


def _edits(value: float, previous: float) -> bool:
    """True if ``value``'s text is ``previous``'s with characters added or taken at its end."""
    new, old = box_text(value), box_text(previous)
    return new != old and (new.startswith(old) or old.startswith(new))
