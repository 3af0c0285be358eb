"""The Parameters tab's inputs for one lesson: made from its declarations, and what each value a
student sends means for the running loop.

An input's value goes to the runner, or is refused and put back (the input shows the value in
use); a notice says why, under the input and on the status line. A slider's moves are used at
once; what is typed, in its box (:mod:`app.ui.box_typing`) or in a text field, is read whole
once the typing stops (:data:`TYPING_PAUSE`), and a refused typed value keeps the value in use
before the typing began. The runner's snapshots put back the values it set itself (a step's
set-up, the defaults).

Each folder's notice line sits at the folder's end and keeps its height, one line, whether it
says something or not: a line that came and went under an input would move the inputs below
it under a resting pointer, and chromium then shows two fields' hints at once, one beside the
wrong field (measured in 5c: hovering b3 while a line appeared under b1 left b3's hint open
beside b2, over b2's own).
"""

from __future__ import annotations

import html
import threading
import time
from typing import Any

from app.course.lesson import Lesson, Param, ParamError
from app.course.runner import LessonRunner, Snapshot
from app.ui.box_typing import BoxTyping, Heard
from app.ui.widgets import (
    Quiet,
    Reading,
    add_param_input,
    format_value,
    is_text_input,
    read_input,
    to_widget_value,
)

__all__ = ["TYPING_PAUSE", "ParamInputs", "note_markdown"]

TYPING_PAUSE = 1.0  # [s] without a keystroke before what was typed is read
_IN_USE = object()  # "the value the loop uses when the typing is read"
_NOTE_STYLE = (
    "height: 1.5em; overflow: hidden; white-space: nowrap; text-overflow: ellipsis;"
    " font-size: 0.8em"
)


def note_markdown(notice: str) -> str:
    """A notice line of fixed height: one line, cut with an ellipsis (the status line has it
    whole, and so has the line's own tooltip); "" for no notice.

    Raw HTML, so the text is HTML-escaped, not markdown-escaped: markdown is not read inside
    an HTML block (a backslash would show), and the block cannot end early (no line breaks).
    """
    text = html.escape(" ".join(notice.split()), quote=True)
    shown = f"⚠ {text}" if text else ""
    return f'<div style="{_NOTE_STYLE}" title="{text}">{shown}</div>'


class ParamInputs:
    """The inputs of ``lesson`` in the current GUI container, driving ``runner``.

    Made inside the Parameters tab: its handles go when the tab does. :attr:`notice` is the last
    line said about an input, for the status line; :attr:`pause` is :data:`TYPING_PAUSE`.
    """

    def __init__(self, gui, lesson: Lesson, runner: LessonRunner, pause: float | None = None):
        self.lesson = lesson
        self.runner = runner
        self.pause = TYPING_PAUSE if pause is None else pause  # [s]
        self.handles: dict[str, Any] = {}
        self.notice = ""  # why an input was refused or altered, for the status line
        self._notes: dict[str, Any] = {}  # parameter -> the notice line of its folder
        self._note_lines: list[Any] = []  # those lines, one per folder
        self._boxes: dict[str, BoxTyping] = {}  # slider -> what its numbers are
        self._quiet = Quiet()  # on while the panel itself writes an input
        self._typing = threading.RLock()  # one input's value read and put back at a time
        self._settle: dict[str, threading.Timer] = {}  # typing waiting to be read
        self._closed = False
        folders: dict[str, list[Param]] = {}
        for p in sorted(lesson.params, key=lambda p: not p.live):  # stable: declared order
            kind = "Live" if p.live else "Start (restarts the run)"
            title = f"{kind}: {p.group}" if p.group else kind
            folders.setdefault(title, []).append(p)
        for title, params in folders.items():
            with gui.add_folder(title):
                for p in params:
                    self.handles[p.name] = add_param_input(
                        gui, p, runner.params[p.name], self._changed
                    )
                    if p.kind in ("float", "int") and not is_text_input(p):
                        self._boxes[p.name] = BoxTyping(p.low, p.high, p.step, self.pause)
                note = gui.add_markdown(note_markdown(""))
                self._notes.update(dict.fromkeys((p.name for p in params), note))
                self._note_lines.append(note)

    # --- what an input sent (viser's threads) ------------------------------------------
    def _changed(self, param: Param, raw: Any) -> None:
        """What an input sent: used now, held until the typing stops, or refused and put back,
        and said why (one line)."""
        if self._quiet.on or self._closed:
            return
        with self._typing:
            name = param.name
            if is_text_input(param) and isinstance(raw, str):
                self._read_later(param, raw, _IN_USE)  # every keystroke's text: wait
                return
            box = self._boxes.get(name)
            if box is None or isinstance(raw, bool) or not isinstance(raw, (int, float)):
                self._stop_timer(name)
                self._read(param, raw, self.runner.latest(name))
                return
            heard, arrival = box.hear(raw, time.monotonic(), self.runner.latest(name))
            if heard is Heard.TYPED:
                self._read_later(param, raw, arrival.before)
                return
            self._stop_timer(name)  # moved, or the box was left: what it holds is read now
            self._read(param, arrival.value, arrival.before)

    def _read(self, param: Param, raw: Any, before: Any) -> None:
        """Read ``raw`` whole; refused, the loop keeps (or gets back) ``before``."""
        self._take(param, read_input(param, raw, before), before)

    def _take(self, param: Param, reading: Reading, before: Any) -> None:
        runner, name = self.runner, param.name
        notice, refused = reading.notice, reading.refused
        if not refused:
            try:
                runner.set_param(name, reading.value)
            except ParamError as err:
                notice, refused = f"{err}; kept {format_value(param, before)}", True
        if refused and runner.latest(name) != before:  # a first keystroke was used: undo it
            runner.set_param(name, before)
        if notice:  # refused or altered: the input shows what the loop uses
            used = to_widget_value(param, runner.latest(name))
            handle = self.handles.get(name)
            if handle is not None and handle.value != used:
                with self._quiet():
                    handle.value = used
        self._say(name, notice)
        runner.refresh()

    def _say(self, name: str, notice: str, status: bool = True) -> None:
        """``notice`` in the line under input ``name`` (every other line emptied) and
        (``status``) on the status line; "": no notice anywhere."""
        if status:
            self.notice = notice
        own = self._notes.get(name)
        for note in self._note_lines:
            content = note_markdown(notice if note is own else "")
            if note.content != content:
                note.content = content

    def _read_later(self, param: Param, raw: Any, before: Any) -> None:
        """Read ``raw`` once the input has had no keystroke for :attr:`pause`: "1,2" on the
        way to "1,2,3,0,0,0" is no pose to refuse, nor 20 on the way to 200 a value to use."""
        self._stop_timer(param.name)
        timer = threading.Timer(self.pause, self._settled, args=(param, raw, before))
        timer.daemon = True
        self._settle[param.name] = timer
        timer.start()

    def _settled(self, param: Param, raw: Any, before: Any) -> None:
        with self._typing:
            if self._settle.get(param.name) is not threading.current_thread():
                return  # a keystroke came since
            del self._settle[param.name]
            handle = self.handles.get(param.name)
            if self._closed or handle is None or handle.value != raw:
                return
            self._read(param, raw, self.runner.latest(param.name) if before is _IN_USE else before)

    def _stop_timer(self, name: str) -> None:
        timer = self._settle.pop(name, None)
        if timer is not None:
            timer.cancel()

    def cancel_settling(self, name: str | None = None) -> None:
        """Forget the typing not yet read (of ``name``, or of every input): the runner is about
        to set values itself."""
        with self._typing:
            for n in list(self._settle) if name is None else [name]:
                self._stop_timer(n)
            for n in list(self._boxes) if name is None else [name]:
                if n in self._boxes:
                    self._boxes[n].forget()

    # --- what the runner set (its thread) ------------------------------------------------
    def show(self, snap: Snapshot) -> None:
        """Put into the inputs the values the runner set itself, and those the loop refused."""
        for name, value in snap.inputs.items():  # set by the runner (a set-up, defaults)
            if name in self._boxes:
                with self._typing:
                    self._boxes[name].forget()  # what comes next starts a typing of its own
            handle = self.handles.get(name)
            shown = to_widget_value(self.lesson.param(name), value)
            if handle is not None and handle.value != shown:
                with self._typing, self._quiet():
                    handle.value = shown
                    self._say(name, "")  # a value set for the student: no old warning stays
        for name, value in snap.reverted.items():  # refused by the loop itself (its notice)
            with self._typing, self._quiet():
                self.handles[name].value = to_widget_value(self.lesson.param(name), value)
                self._say(name, snap.notice, status=False)

    def close(self) -> None:
        """No more reading: the lesson is going (its handles go with the session's)."""
        with self._typing:
            self._closed = True
        self.cancel_settling()
