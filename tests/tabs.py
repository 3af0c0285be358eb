"""Test helpers: polling for a condition, and a browser tab faked at viser's protocol level.

A fake tab is a websocket that reports a viewer camera (viser counts a client as connected
from its first camera message), reads what the server sends in a thread of its own, and sends
what a browser sends when the student changes an input. ``tests/`` is on sys.path (pytest
prepends it), so tests import this module as ``tabs``.
"""

from __future__ import annotations

import threading
import time

import msgspec
import viser
from websockets.sync.client import connect

__all__ = ["CAMERA", "FakeTab", "wait_for"]

CAMERA = {
    "type": "ViewerCameraMessage",
    "wxyz": [1.0, 0.0, 0.0, 0.0],
    "position": [0.0, -2.0, 1.0],
    "fov": 1.0,
    "near": 0.01,
    "far": 100.0,
    "image_height": 800,
    "image_width": 1200,
    "look_at": [0.0, 0.0, 0.0],
    "up_direction": [0.0, 0.0, 1.0],
}


def wait_for(
    predicate, timeout: float = 60.0, what: str = "condition", tolerate: tuple = ()
) -> None:
    """Poll ``predicate`` until it is true (exceptions of the ``tolerate`` types count as
    not yet), or fail after ``timeout`` [s] naming ``what``."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            if predicate():
                return
        except tolerate:
            pass
        time.sleep(0.01)
    raise AssertionError(f"timed out waiting for {what}")


class FakeTab:
    """A browser tab on the viser server at ``port``; :meth:`frame` sees every websocket
    frame the server sends (here: counted in :attr:`bytes_received`)."""

    def __init__(self, port: int):
        self.ws = connect(
            f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"], max_size=None
        )
        self.ws.send(msgspec.msgpack.encode(CAMERA))
        self.bytes_received = 0
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        try:
            for raw in self.ws:
                self.frame(raw)
        except Exception:  # the connection closed under the reader
            pass

    def frame(self, raw: bytes) -> None:
        self.bytes_received += len(raw)

    def type_into(self, handle, value) -> None:
        """What the browser sends when the student changes an input (as viser 1.1's client)."""
        message = {
            "type": "GuiUpdateMessage",
            "uuid": handle._impl.uuid,
            "updates": {"value": value},
        }
        self.ws.send(msgspec.msgpack.encode(message))

    def click(self, button) -> None:
        """What the browser sends when the student clicks ``button``."""
        self.type_into(button, True)

    def close(self) -> None:
        self.ws.close()
        self._reader.join(5)
