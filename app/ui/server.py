"""The course server: a viser server with one :class:`~app.ui.session.Session` per tab.

Bound to 127.0.0.1 unless told otherwise (viser's own default is every interface). A busy
port moves to the next free one (viser does this); :attr:`Course.url` says which.
"""

from __future__ import annotations

import logging
import threading
import warnings
from typing import Any

import viser

from app.course.lesson import Lesson, all_lessons
from app.ui.layout import framed_between_columns
from app.ui.scene3d import VIEWPOINT
from app.ui.session import Session

__all__ = ["Course"]

log = logging.getLogger(__name__)

# A tab can close while its runner is drawing a frame: the last updates then go nowhere, which
# is expected (the session is closed right after), not a fault worth a warning per message.
warnings.filterwarnings(
    "ignore", message=r"Queued a \w+ on a closed connection", category=UserWarning
)


class Course:
    """Serves every lesson in ``lessons`` (all declared ones by default) to each browser tab."""

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 8080,
        lesson_id: str | None = None,
        lessons: dict[str, Lesson] | None = None,
        values: dict[str, Any] | None = None,
    ):
        self.lessons = lessons or all_lessons()
        self.first_lesson = lesson_id or next(iter(self.lessons))
        # A teacher's preset: every new tab opens the first lesson with these values.
        self.presets = {self.first_lesson: dict(values)} if values else {}
        self.sessions: dict[int, Session] = {}
        self._lock = threading.Lock()
        self._gone: set[int] = set()  # tabs that closed while their session was being built
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        camera = self.server.initial_camera
        eye, target = framed_between_columns(VIEWPOINT["position"], VIEWPOINT["look_at"])
        camera.position, camera.look_at, camera.up = eye, target, VIEWPOINT["up"]
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)

    @property
    def host(self) -> str:
        return self.server.get_host()

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        host = self.host
        if host in ("0.0.0.0", ""):  # every IPv4 interface: loopback is one of them
            host = "127.0.0.1"
        elif host == "::":  # every IPv6 interface (not IPv4: asyncio binds v6-only)
            host = "::1"
        if ":" in host:
            host = f"[{host}]"  # an IPv6 literal in a URL
        return f"http://{host}:{self.port}"

    def _connect(self, client) -> None:
        try:
            session = Session(client, self.lessons, self.first_lesson, self.presets)
        except Exception:
            log.exception("could not open a session for client %s", client.client_id)
            return
        with self._lock:
            gone = client.client_id in self._gone
            self._gone.discard(client.client_id)
            if not gone:
                self.sessions[client.client_id] = session
        if gone:
            session.close()

    def _disconnect(self, client) -> None:
        with self._lock:
            session = self.sessions.pop(client.client_id, None)
            if session is None:
                self._gone.add(client.client_id)
        if session is not None:
            session.close()

    def stop(self) -> None:
        """Close every session and stop the server."""
        with self._lock:
            sessions = list(self.sessions.values())
            self.sessions.clear()
        for session in sessions:
            session.close()
        self.server.stop()
