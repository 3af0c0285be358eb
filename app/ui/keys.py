"""Keyboard: space plays and pauses, the right arrow takes one step.

Commands of viser's command palette, registered once for a tab's client, so they also show in
its palette (Ctrl+K) with their keys. viser's client ignores a hotkey typed into an input or
text field, so a space typed into a parameter's field does not toggle the run; on a focused
button the key does not also press the button (the client prevents the key's default). The
right arrow also turns viser's 3D view a little (its keyboard camera control listens to it).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable

__all__ = ["RunKeys"]


class RunKeys:
    """The two commands in ``gui``: ``toggle()`` on space, ``step()`` on the right arrow.

    :attr:`pressed` counts each command's triggers in the order the browser sent them
    (counted in viser's event loop, before the action runs in its thread pool): what tests
    and logs read to know which keys reached the server.
    """

    def __init__(self, gui, toggle: Callable[[], None], step: Callable[[], None]):
        self.pressed: Counter[str] = Counter()
        self.play_pause = self._add(gui, "Play / pause", "space", toggle,
                                    "run the lesson in real time, or pause it")  # fmt: skip
        self.step = self._add(gui, "Step", "arrowright", step, "pause and take one sample")

    def _add(self, gui, label: str, key: str, action: Callable[[], None], description: str):
        command = gui.add_command(label, description=description, hotkey=key)

        async def count(_event) -> None:
            self.pressed[key] += 1

        command.on_trigger(count)
        command.on_trigger(lambda _event: action())
        return command

    def enable(self, on: bool) -> None:
        """On for a lesson that runs in time, off for a static one (it has no run controls)."""
        for command in (self.play_pause, self.step):
            if command.disabled == on:
                command.disabled = not on
