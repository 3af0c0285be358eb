"""Retired GUI elements are hidden at once and removed later, last first."""

from __future__ import annotations

from types import SimpleNamespace

from app.ui.retire import retire


class FakeHandle:
    def __init__(self, name: str, log: list[str]):
        self.name, self.log, self.visible = name, log, True
        self._impl = SimpleNamespace(removed=False)

    def remove(self) -> None:
        self._impl.removed = True
        self.log.append(self.name)


def test_hidden_now_removed_later_last_first() -> None:
    log: list[str] = []
    handles = [FakeHandle("tabs", log), FakeHandle("status", log)]
    timer = retire(handles, delay=0.05)
    assert timer is not None and all(not h.visible for h in handles) and log == []
    timer.join(2.0)
    assert log == ["status", "tabs"]


def test_an_element_removed_meanwhile_is_not_removed_twice() -> None:
    log: list[str] = []
    first, second = FakeHandle("a", log), FakeHandle("b", log)
    timer = retire([first, second], delay=0.05)
    first.remove()  # e.g. by its parent's cascade
    timer.join(2.0)
    assert log == ["a", "b"]


def test_nothing_to_retire() -> None:
    assert retire([]) is None
