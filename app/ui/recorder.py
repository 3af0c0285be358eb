"""The page's "Record video" toggle and "Plots as PNG" button: slides of the current run.

Record video: from the click on, what the tab shows becomes the frames of an .mp4 in a
temporary file (each frame as ``vservo run --video`` draws it: the images with their
captions, the plots beside them, the title and status line); the second click sends the file
to the browser and removes it. A recording stops by itself after :data:`MAX_SECONDS` (and
says so), when the lesson changes (the file is sent), or when the tab closes (the file is
removed).

The frames follow the page in real time: every 1/fps seconds the latest snapshot becomes a
frame, the video plays at fps (:data:`MAX_FPS` at most), and a pause is cut out (no new
snapshot, no frame). The runner only hands its latest snapshot over (:meth:`Recorder.show`);
a thread of the recording passes it on to a process that draws and encodes it
(:class:`~app.course.video_worker.VideoWorker`, at a lower priority), one frame at a time,
so the servo loop never waits for the video: on a busy machine the video gets fewer frames
(and plays faster than the page) rather than the loop slowing down.
"""

from __future__ import annotations

import dataclasses
import logging
import shutil
import tempfile
import threading
import time
from pathlib import Path

import viser

from app.course.lesson import Lesson
from app.course.runner import Snapshot
from app.course.video import default_fps, plots_frame, run_title
from app.course.video_worker import VideoWorker
from app.course.view import View
from app.imaging.slide import png_bytes
from app.ui.retire import retire
from app.ui.text import escape

__all__ = ["MAX_SECONDS", "Recorder"]

log = logging.getLogger(__name__)

MAX_SECONDS = 300.0  # [s] the longest recording (wall clock)
MAX_FPS = 12.5  # frames a second a recording takes at most
BUSY_POLL = 0.05  # [s] between two looks at a video process still drawing a frame
CLOSE_WAIT = 60.0  # [s] for the video process to finish a frame
NOTE_PERIOD = 1.0  # [s] between two updates of the recording's note
RECORD_LABEL, STOP_LABEL = "Record video", "Stop recording"


def _minutes(seconds: float) -> str:
    return f"{int(seconds) // 60}:{int(seconds) % 60:02d}"


class _Recording:
    """One recording: its temporary .mp4, the process that draws it, and the thread that
    hands it the latest snapshot at the video's pace. ``on_end(recording, why)`` is called
    from that thread when it stops by itself (the time limit, an error); ``say(text)`` shows
    its progress."""

    def __init__(
        self, lesson: Lesson, client, first: Snapshot | None, max_seconds: float, say, on_end
    ):
        self.lesson = lesson
        self.client = client
        self.max_seconds = max_seconds
        self.say = say  # say(text): the note under the buttons
        self.on_end = on_end
        self.name = f"vservo-{lesson.id}-{time.strftime('%Y%m%d-%H%M%S')}.mp4"
        self.folder = Path(tempfile.mkdtemp(prefix="vservo-recording-"))
        self.path = self.folder / self.name
        period = first.period if first is not None else 0.04  # [s] the run's sample period
        self.fps = min(MAX_FPS, default_fps(period))
        try:
            self.video = VideoWorker(self.path, self.fps)
        except BaseException:
            self.remove()
            raise
        self.started = time.monotonic()
        self._slot: Snapshot | None = first
        self._stopping = False
        self._cv = threading.Condition()
        self._thread = threading.Thread(target=self._work, name="vservo-recorder", daemon=True)
        self._thread.start()

    @property
    def frames(self) -> int:
        """Frames the video has (once stopped: all of them)."""
        return self.video.frames

    @property
    def error(self) -> str:
        return f"the recording failed: {self.video.error}" if self.video.error else ""

    @property
    def seconds(self) -> float:
        """[s] since the recording started."""
        return time.monotonic() - self.started

    def offer(self, snap: Snapshot) -> None:
        """The latest snapshot (any thread): the next frame, unless a later one comes first."""
        with self._cv:
            self._slot = snap
            self._cv.notify()

    def _next(self, not_before: float) -> Snapshot | None:
        """The latest snapshot, once there is one, the time ``not_before`` has come and the
        video process is ready for it (or has failed); None when stopping with nothing left
        to hand over, or at the time limit (paused or not)."""
        deadline = self.started + self.max_seconds
        while True:
            with self._cv:
                while not self._stopping:
                    now = time.monotonic()
                    if now >= deadline:
                        return None
                    if self._slot is not None and now >= not_before:
                        break
                    wake = deadline if self._slot is None else min(deadline, not_before)
                    self._cv.wait(wake - now)
                if self._stopping or self.video.idle() or self.video.error:
                    snap, self._slot = self._slot, None
                    return snap
            self.video.idle(BUSY_POLL)  # still drawing the frame before: wait a little

    def _work(self) -> None:
        next_frame = next_note = 0.0
        while (snap := self._next(next_frame)) is not None:
            if self.video.error or not self.video.idle(CLOSE_WAIT):  # stopping: the frame
                if not self._stopping:  # before may still be drawn
                    self.on_end(self, self.error or "the video process does not answer")
                return
            start = time.monotonic()
            self.video.send(snap.view, snap.status(), run_title(self.lesson, snap.params))
            period = 1.0 / self.fps  # [s] frames on a fixed grid, unless a slot was lost
            next_frame = next_frame + period if start - next_frame < period else start + period
            if start >= next_note:
                next_note = start + NOTE_PERIOD
                self.say(f"● recording {_minutes(self.seconds)} · {self.frames} frames")
        if not self._stopping:  # the time limit
            self.on_end(self, f"stopped at the {_minutes(self.max_seconds)} limit")

    def stop(self, complete: bool = True) -> None:
        """Stop taking frames (the last one handed over is drawn) and complete the file;
        ``complete=False``: end the video process now, the file left unfinished."""
        with self._cv:
            self._stopping = True
            self._cv.notify()
        if not complete:
            self.video.abandon()
        if threading.current_thread() is not self._thread:
            self._thread.join()
        self.video.close()

    def remove(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)

    def ms_per_frame(self) -> float:
        """[ms] the video process spends drawing and encoding one frame, on average."""
        return 1000.0 * self.video.seconds / max(1, self.frames)


class Recorder:
    """The two buttons and their note, in the current GUI container of ``gui`` (a tab's),
    for ``lesson``'s panel. The session hands it every snapshot it draws (:meth:`show`),
    and calls :meth:`close` when the lesson goes (a recording is sent) or :meth:`drop` when
    the tab goes (a recording is removed). ``max_seconds``: the longest recording;
    ``video``: False for a scene without time (no run to record, as ``vservo run --video``
    says; the plots can still be saved)."""

    def __init__(self, gui, lesson: Lesson, max_seconds: float = MAX_SECONDS, video: bool = True):
        self.lesson = lesson
        self.max_seconds = max_seconds
        self.record_button = gui.add_button(
            RECORD_LABEL,
            icon=viser.Icon.PLAYER_RECORD,
            hint=f"record what this tab shows as an .mp4 (at most {_minutes(max_seconds)}); "
            "click again to stop and download it",
            visible=video,
        )
        self.plots_button = gui.add_button(
            "Plots as PNG", icon=viser.Icon.PHOTO_DOWN, hint="download the plots as they are now"
        )
        self.note = gui.add_markdown("", visible=False)
        self.record_button.on_click(self._toggle)
        self.plots_button.on_click(self._send_plots)
        self.last_sent: tuple[str, int] | None = None  # (file name, bytes) of the last download
        self._lock = threading.Lock()  # guards the recording's start and end
        self._latest: Snapshot | None = None
        self._recording: _Recording | None = None
        self._closed = False

    @property
    def recording(self) -> _Recording | None:
        return self._recording

    def show(self, snap: Snapshot, view: View | None = None) -> None:
        """The snapshot the tab draws now (the runner's thread: it is only handed over);
        ``view``: what the tab drew of it, if not ``snap.view`` (e.g. with the ghost of the
        previous run)."""
        if view is not None and view is not snap.view:
            snap = dataclasses.replace(snap, view=view)
        self._latest = snap
        recording = self._recording
        if recording is not None:
            recording.offer(snap)

    # --- the buttons (viser's threads) ---------------------------------------------------
    def _toggle(self, event) -> None:
        with self._lock:
            recording, self._recording = self._recording, None
            if recording is None:
                self._start(event.client)
                return
        self._finish(recording, "")

    def _start(self, client) -> None:
        """A new recording (holding the lock), its first frame the view shown now."""
        if self._closed or client is None:
            return
        try:
            self._recording = _Recording(
                self.lesson, client, self._latest, self.max_seconds, self._say, self._ended
            )
        except (OSError, RuntimeError) as err:  # no temporary file, no process
            self._say(f"cannot record: {err}")
            return
        self.record_button.label = STOP_LABEL
        self.record_button.icon = viser.Icon.PLAYER_STOP
        self.record_button.color = "red"
        self._say(f"● recording 0:00 (stops by itself after {_minutes(self.max_seconds)})")

    def _ended(self, recording: _Recording, why: str) -> None:
        """A recording stopped by itself (its thread): sent with the reason."""
        with self._lock:
            if self._recording is not recording:
                return  # already being finished by a click or a close
            self._recording = None
        self._finish(recording, why)

    def _finish(self, recording: _Recording, why: str, send: bool = True) -> None:
        """Stop ``recording``, send its file (unless ``send`` is false) and remove it."""
        try:
            recording.stop(complete=send)
            if not send:
                return
            self._reset_button()
            if recording.error:
                self._say(recording.error)
            elif recording.frames == 0:
                self._say(f"{why + ': ' if why else ''}nothing was recorded (no frame came)")
            else:
                data = recording.path.read_bytes()
                recording.client.send_file_download(recording.name, data, save_immediately=True)
                self.last_sent = (recording.name, len(data))
                self._say(
                    f"{why + ': ' if why else ''}sent {recording.name} ({recording.frames} "
                    f"frames at {recording.fps:g} fps, {_minutes(recording.seconds)} of the "
                    f"page, {len(data) / 1e6:.1f} MB)"
                )
        except Exception:  # a tab that went away mid-send: nothing to tell it
            log.exception("finishing a recording of %s failed", self.lesson.id)
        finally:
            recording.remove()

    def _send_plots(self, event) -> None:
        snap = self._latest
        if snap is None or event.client is None:
            return
        if not snap.view.plots:
            self._say("this view has no plots (yet)")
            return
        image = plots_frame(snap.view, run_title(self.lesson, snap.params), snap.status())
        name = f"vservo-{self.lesson.id}-plots-t{snap.t:.2f}s.png"
        data = png_bytes(image)
        event.client.send_file_download(name, data, save_immediately=True)
        self.last_sent = (name, len(data))
        self._say(f"sent {name}")

    def _reset_button(self) -> None:
        self.record_button.label = RECORD_LABEL
        self.record_button.icon = viser.Icon.PLAYER_RECORD
        self.record_button.color = None

    def _say(self, text: str) -> None:
        self.note.content = escape(text)
        self.note.visible = True

    # --- the session -----------------------------------------------------------------------
    def close(self) -> None:
        """The lesson goes: a recording is stopped and sent, the buttons removed."""
        with self._lock:
            self._closed = True
            recording, self._recording = self._recording, None
        if recording is not None:
            self._finish(recording, "the lesson changed")
        retire((self.record_button, self.plots_button, self.note))

    def drop(self) -> None:
        """The tab goes: a recording is stopped and its file removed, nothing is sent."""
        with self._lock:
            self._closed = True
            recording, self._recording = self._recording, None
        if recording is not None:
            self._finish(recording, "", send=False)
