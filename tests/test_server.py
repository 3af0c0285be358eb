"""``vservo serve`` as a user runs it: a real server process, seen from outside.

Proves that the printed URL serves the course (HTTP 200, HTML), that the server listens on
127.0.0.1 only (read from /proc/net/tcp and tcp6), that SIGINT and SIGTERM stop it cleanly
(exit 0, ``vservo: stopped``, no traceback), that a busy port moves on to a free one and the
URL says which, and that bad input (an unknown lesson, a port out of range) exits 2 before
anything starts. Every server started here is killed at the end of its test, whatever happens.
"""

from __future__ import annotations

import queue
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
URL_LINE = re.compile(r"^vservo: the course is at (http://(\S+):(\d+))  \(Ctrl-C stops it\)$")
START_TIMEOUT = 60.0
STOP_TIMEOUT = 20.0
LISTEN = "0A"
LOOPBACK = {
    "0100007F",  # 127.0.0.1 in /proc/net/tcp
    "00000000000000000000000001000000",  # ::1 in /proc/net/tcp6
    "0000000000000000FFFF00000100007F",  # ::ffff:127.0.0.1
}


class Server:
    """A ``vservo serve`` subprocess whose stdout and stderr are drained by threads."""

    def __init__(self, *args: str):
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "app", "serve", "--no-browser", *args],
            cwd=ROOT,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            encoding="utf-8",
            errors="replace",
        )
        self.out: list[str] = []
        self.err: list[str] = []
        self._lines: queue.Queue[str | None] = queue.Queue()
        self._readers = [
            threading.Thread(target=self._drain, args=(self.proc.stdout, self.out, True)),
            threading.Thread(target=self._drain, args=(self.proc.stderr, self.err, False)),
        ]
        for reader in self._readers:
            reader.daemon = True
            reader.start()

    def _drain(self, stream, lines: list[str], notify: bool) -> None:
        for line in stream:
            lines.append(line)
            if notify:
                self._lines.put(line)
        if notify:
            self._lines.put(None)  # end of stdout

    @property
    def stdout(self) -> str:
        return "".join(self.out)

    @property
    def stderr(self) -> str:
        return "".join(self.err)

    def url(self, timeout: float = START_TIMEOUT) -> tuple[str, str, int]:
        """Wait for the URL line; return (url, host, port)."""
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                pytest.fail(f"no URL line within {timeout:.0f} s\n{self.report()}")
            try:
                line = self._lines.get(timeout=left)
            except queue.Empty:
                continue
            if line is None:
                self.proc.wait(timeout=STOP_TIMEOUT)
                pytest.fail(f"serve ended before printing its URL\n{self.report()}")
            match = URL_LINE.match(line.rstrip("\n"))
            if match:
                return match[1], match[2], int(match[3])

    def finish(self, timeout: float = STOP_TIMEOUT) -> int:
        """Wait for the process to exit and for its output to be read; return the exit code."""
        code = self.proc.wait(timeout=timeout)
        for reader in self._readers:
            reader.join(timeout=5)
        return code

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        try:
            self.proc.wait(timeout=10)
        finally:
            for reader in self._readers:
                reader.join(timeout=5)
            for stream in (self.proc.stdout, self.proc.stderr):
                if stream is not None:
                    stream.close()

    def report(self) -> str:
        return f"exit: {self.proc.poll()}\nstdout:\n{self.stdout}\nstderr:\n{self.stderr}"


@pytest.fixture
def serve():
    """Start ``vservo serve --no-browser ARGS``; every server started is killed afterwards."""
    started: list[Server] = []

    def start(*args: str) -> Server:
        server = Server(*args)
        started.append(server)
        return server

    yield start
    for server in started:
        server.kill()


def get(url: str) -> tuple[int, str, str]:
    with urllib.request.urlopen(url, timeout=20) as response:
        body = response.read().decode("utf-8", errors="replace")
        return response.status, response.headers.get("Content-Type", ""), body


def listeners(port: int) -> list[tuple[str, str]]:
    """(file, local address hex) of every LISTEN socket on ``port``, from /proc/net/tcp{,6}."""
    found = []
    for name in ("tcp", "tcp6"):
        path = Path("/proc/net") / name
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            address, _, port_hex = fields[1].partition(":")
            if fields[3] == LISTEN and int(port_hex, 16) == port:
                found.append((name, address.upper()))
    return found


def test_serve_prints_a_url_that_serves_html_on_loopback_only(serve) -> None:
    server = serve("--port", "0")
    url, host, port = server.url()
    assert host == "127.0.0.1" and port > 0, url
    status, content_type, body = get(url)
    assert status == 200
    assert "text/html" in content_type, content_type
    assert "<html" in body.lower()

    if not Path("/proc/net/tcp").exists():
        pytest.skip("no /proc/net/tcp to read the listening sockets from")
    found = listeners(port)
    assert ("tcp", "0100007F") in found, found
    assert all(address in LOOPBACK for _, address in found), f"non-loopback listener: {found}"


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_serve_stops_cleanly_on_a_signal(serve, signum) -> None:
    server = serve("--port", "0")
    url, _, _ = server.url()
    assert get(url)[0] == 200
    server.proc.send_signal(signum)
    try:
        code = server.finish()
    except subprocess.TimeoutExpired:
        pytest.fail(f"still running {STOP_TIMEOUT:.0f} s after {signum.name}\n{server.report()}")
    assert code == 0, server.report()
    assert "vservo: stopped" in server.stdout.splitlines(), server.report()
    assert "Traceback" not in server.stderr, server.report()


def test_a_busy_port_moves_on_to_a_free_one(serve) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        taken = busy.getsockname()[1]
        server = serve("--port", str(taken))
        url, host, port = server.url()
        assert host == "127.0.0.1"
        assert port != taken, f"{url} is the busy port"
        assert get(url)[0] == 200


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--lesson", "nope"], ["nope"]),
        (["--port", "70000"], ["70000"]),
    ],
    ids=["unknown-lesson", "port-out-of-range"],
)
def test_bad_input_is_one_line_and_exit_2(args, words) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "app", "serve", "--no-browser", *args],
        cwd=ROOT,
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("vservo: "), lines
    assert all(word in lines[0] for word in words), lines
    assert "Traceback" not in done.stderr
    assert "course is at" not in done.stdout


@pytest.mark.parametrize(
    ("host", "shown"), [("127.0.0.1", "127.0.0.1"), ("::1", "[::1]"), ("::", "[::1]")]
)
def test_the_printed_url_can_be_opened_for_ipv6_hosts_too(host, shown) -> None:
    from app.ui.server import Course

    course = Course(host=host, port=0)
    try:
        assert course.url == f"http://{shown}:{course.port}"
        with urllib.request.urlopen(course.url, timeout=30) as response:
            assert response.status == 200
    finally:
        course.stop()
