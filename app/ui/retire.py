"""Removing GUI elements that were being updated, without the browser losing an update.

viser 1.1.1's client applies the GUI property updates of a batch of messages after the batch's
removals (client/src/MessageHandler.tsx), so an update sent shortly before a removal can land on
an element already gone ("Tried to update non-existent component" in the console, about a
hundred over a few lesson switches). :func:`retire` hides the elements at once and removes them
:data:`RETIRE_DELAY` later, in a batch of their own.
"""

from __future__ import annotations

import threading
from collections.abc import Iterable
from typing import Any

__all__ = ["RETIRE_DELAY", "retire"]

RETIRE_DELAY = 2.0  # [s] between hiding an element and removing it (a slow client's batches)


def retire(handles: Iterable[Any], delay: float = RETIRE_DELAY) -> threading.Timer | None:
    """Hide ``handles`` now and remove them (last first) after ``delay``; the timer, or None
    when there is nothing to remove. Hidden handles stop drawing; nothing may write to them."""
    handles = list(handles)
    if not handles:
        return None
    for handle in handles:
        if getattr(handle, "visible", False):
            handle.visible = False

    def remove() -> None:
        for handle in reversed(handles):
            if not getattr(getattr(handle, "_impl", None), "removed", False):
                handle.remove()

    timer = threading.Timer(delay, remove)
    timer.daemon = True
    timer.start()
    return timer
