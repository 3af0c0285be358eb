"""The Parameters tab's inputs for one lesson: made from its declarations, and what each value a
student sends means for the running loop.

An input's value goes to the runner (or is refused and put back); a notice says why, right under
the input and on the status line. Text fields are read once typing stops (:data:`TEXT_SETTLE`).
The runner's snapshots put back the values it set itself (a step's set-up, the defaults).
"""

from __future__ import annotations

import contextlib
import threading
from typing import Any

from app.course.lesson import Lesson, Param, ParamError
from app.course.runner import LessonRunner, Snapshot
from app.ui.text import escape
from app.ui.widgets import (
    Reading,
    add_param_input,
    format_value,
    is_text_input,
    read_input,
    to_widget_value,
)

__all__ = ["TEXT_SETTLE", "ParamInputs"]

TEXT_SETTLE = 0.8  # [s] without a keystroke before a text field's text is read


class ParamInputs:
    """The inputs of ``lesson`` in the current GUI container, driving ``runner``.

    Made inside the Parameters tab: its handles go when the tab does. :attr:`notice` is the last
    line said about an input, for the status line.
    """

    def __init__(self, gui, lesson: Lesson, runner: LessonRunner):
        self.lesson = lesson
        self.runner = runner
        self.handles: dict[str, Any] = {}
        self.notice = ""  # why an input was refused or altered, for the status line
        self._notes: dict[str, Any] = {}  # parameter -> the notice line of its folder
        self._note_lines: list[Any] = []  # those lines, one per folder
        self._quiet = threading.local()  # set while the panel itself writes an input
        self._typing = threading.RLock()  # one input's value read and put back at a time
        self._settle: dict[str, threading.Timer] = {}  # text fields waiting for typing to stop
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
                # Why an input was refused, moved right under it: the status line is out of
                # sight once the panel is scrolled down to the inputs.
                note = gui.add_markdown("", visible=False)
                self._notes.update(dict.fromkeys((p.name for p in params), note))
                self._note_lines.append(note)

    # --- what an input sent (viser's threads) ------------------------------------------
    @contextlib.contextmanager
    def _quietly(self):
        """Inside: the panel writes inputs itself, so their callbacks must not echo back."""
        self._quiet.on = True
        try:
            yield
        finally:
            self._quiet.on = False

    def _changed(self, param: Param, raw: Any) -> None:
        """What an input sent: used, or refused and put back, and said why (one line)."""
        if getattr(self._quiet, "on", False) or self._closed:
            return
        with self._typing:
            if is_text_input(param) and isinstance(raw, str):
                self._settle_later(param, raw)  # read once the typing stops
                return
            self.cancel_settling(param.name)
            self._take(param, read_input(param, raw, self.runner.latest(param.name)))

    def _take(self, param: Param, reading: Reading) -> None:
        runner = self.runner
        notice = reading.notice
        if not reading.refused:
            try:
                runner.set_param(param.name, reading.value)
            except ParamError as err:
                notice = f"{err}; kept {format_value(param, runner.latest(param.name))}"
        if notice:  # refused or altered: the input shows what the loop uses
            used = to_widget_value(param, runner.latest(param.name))
            handle = self.handles.get(param.name)
            if handle is not None and handle.value != used:
                with self._quietly():
                    handle.value = used
        self._say(param.name, notice)
        runner.refresh()

    def _say(self, name: str, notice: str, status: bool = True) -> None:
        """``notice`` under input ``name`` and (``status``) on the status line; "": clear."""
        if status:
            self.notice = notice
        for note in self._note_lines:
            if note.visible and note is not self._notes.get(name):
                note.visible = False
        note, handle = self._notes.get(name), self.handles.get(name)
        if note is None or handle is None:
            return
        if notice:
            note.order = handle.order + 0.5  # orders are whole numbers: right after the input
            note.content = f"⚠ {escape(notice)}"
        note.visible = bool(notice)

    def _settle_later(self, param: Param, raw: str) -> None:
        """Read ``raw`` once the field has had no keystroke for TEXT_SETTLE: a text field sends
        every keystroke, and "1,2" on the way to "1,2,3,0,0,0" is no pose to refuse (nor "1"
        on the way to "1e9" a value to run)."""
        self.cancel_settling(param.name)
        timer = threading.Timer(TEXT_SETTLE, self._settled, args=(param, raw))
        timer.daemon = True
        self._settle[param.name] = timer
        timer.start()

    def _settled(self, param: Param, raw: str) -> None:
        with self._typing:
            if self._settle.get(param.name) is not threading.current_thread():
                return  # a keystroke came since
            del self._settle[param.name]
            handle = self.handles.get(param.name)
            if self._closed or handle is None or handle.value != raw:
                return
            self._take(param, read_input(param, raw, self.runner.latest(param.name)))

    def cancel_settling(self, name: str | None = None) -> None:
        """Forget the typing not yet read (of ``name``, or of every field)."""
        with self._typing:
            names = list(self._settle) if name is None else [name]
            for n in names:
                timer = self._settle.pop(n, None)
                if timer is not None:
                    timer.cancel()

    # --- what the runner set (its thread) ------------------------------------------------
    def show(self, snap: Snapshot) -> None:
        """Put into the inputs the values the runner set itself, and those the loop refused."""
        for name, value in snap.inputs.items():  # set by the runner (a set-up, defaults)
            handle = self.handles.get(name)
            shown = to_widget_value(self.lesson.param(name), value)
            if handle is not None and handle.value != shown:
                with self._typing, self._quietly():
                    handle.value = shown
                    self._say(name, "", status=False)
        for name, value in snap.reverted.items():  # refused by the loop itself (its notice)
            with self._typing, self._quietly():
                self.handles[name].value = to_widget_value(self.lesson.param(name), value)
                self._say(name, snap.notice, status=False)

    def close(self) -> None:
        """No more reading: the lesson is going (its handles go with the session's)."""
        with self._typing:
            self._closed = True
        self.cancel_settling()
