"""The page's "Record video" and "Plots as PNG" against a real viser server: a tab (a websocket
that decodes what the server sends) clicks the buttons, a real runner feeds the recorder, and
the files the tab receives are opened as a video and an image."""

from __future__ import annotations

import cv2
import msgspec
import numpy as np
import pytest
import viser
import zstandard
from tabs import FakeTab, wait_for

from app.course.lesson import get_lesson
from app.course.runner import LessonRunner
from app.course.view import View
from app.imaging.slide import plots_layout
from app.ui.recorder import RECORD_LABEL, STOP_LABEL, Recorder

LESSON = get_lesson("5d-resolved-rate")


def _messages(raw: bytes) -> list[dict]:
    """The messages of one websocket frame of viser 1.1 (two sizes, zstd msgpack, buffers)."""
    size = int.from_bytes(raw[:8], "little")
    compressed = int.from_bytes(raw[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(raw[16 : 16 + compressed], size)
    return msgspec.msgpack.decode(inner)["messages"]


class Tab(FakeTab):
    """A browser tab as the server sees it, keeping the files it is sent (name -> bytes)."""

    def __init__(self, port: int):
        self.files: dict[str, bytes] = {}
        self._transfers: dict[str, dict] = {}
        super().__init__(port)

    def frame(self, raw: bytes) -> None:
        for message in _messages(raw):
            self._take(message)

    def _take(self, message: dict) -> None:
        kind = message.get("type")
        if kind == "FileTransferStartDownload":
            self._transfers[message["transfer_uuid"]] = {**message, "parts": {}}
        elif kind == "FileTransferPart" and message["transfer_uuid"] in self._transfers:
            transfer = self._transfers[message["transfer_uuid"]]
            transfer["parts"][message["part_index"]] = message["content"]
            if len(transfer["parts"]) == transfer["part_count"]:
                data = b"".join(transfer["parts"][i] for i in range(transfer["part_count"]))
                assert len(data) == transfer["size_bytes"]
                self.files[transfer["filename"]] = data


@pytest.fixture
def page():
    """A viser server, a tab on it, a 5d runner feeding a Recorder (ideal device, a gain so
    low that the run goes on for minutes: snapshots keep coming however slow the machine)."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    tab = Tab(server.get_port())
    runners, recorders = [], []

    def make(max_seconds: float = 300.0):
        wait_for(lambda: server.get_clients(), what="the tab to connect")
        (client,) = server.get_clients().values()
        recorder = Recorder(client.gui, LESSON, max_seconds=max_seconds)
        recorders.append(recorder)
        runner = LessonRunner(LESSON, {"robot": "ideal", "gain": 0.05}, sink=recorder.show)
        runners.append(runner)
        wait_for(lambda: recorder._latest is not None, what="the first snapshot")
        return recorder, runner

    yield tab, make
    for runner in runners:
        runner.close()
    for recorder in recorders:  # a test that failed mid-recording leaves no file behind
        recorder.drop()
    tab.close()
    server.stop()


def _video(data: bytes, tmp_path) -> tuple[int, tuple[int, int], int]:
    """Frame count (the container's), size and the frames actually decoded, of an .mp4."""
    path = tmp_path / "received.mp4"
    path.write_bytes(data)
    capture = cv2.VideoCapture(str(path))
    assert capture.isOpened()
    count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
    size = (int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)), int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT)))
    decoded = 0
    while capture.read()[0]:
        decoded += 1
    capture.release()
    return count, size, decoded


def test_record_then_stop_sends_the_video_and_removes_its_file(page, tmp_path) -> None:
    tab, make = page
    recorder, runner = make()
    tab.click(recorder.record_button)
    wait_for(lambda: recorder.recording is not None, what="the recording to start")
    recording = recorder.recording
    wait_for(lambda: recorder.record_button.label == STOP_LABEL, 10, "the button to say Stop")
    runner.play()
    wait_for(lambda: recording.frames >= 10, what="10 frames")
    assert recording.path.is_file(), "frames go into a temporary file as they come"
    tab.click(recorder.record_button)
    wait_for(lambda: recording.name in tab.files, what="the video to reach the tab")
    wait_for(lambda: not recording.folder.exists(), 10, "the temporary file to be removed")
    assert recorder.recording is None and recorder.record_button.label == RECORD_LABEL
    count, size, decoded = _video(tab.files[recording.name], tmp_path)
    assert count == decoded == recording.frames >= 10
    assert size == recording.video.size_px
    said = f"sent {recording.name}"
    wait_for(lambda: said in recorder.note.content.replace("\\", ""), what="the note")


def test_a_recording_stops_at_its_limit_and_says_so_even_while_paused(page, tmp_path) -> None:
    tab, make = page
    recorder, _ = make(max_seconds=1.0)
    tab.click(recorder.record_button)
    wait_for(lambda: recorder.recording is not None, what="the recording to start")
    recording = recorder.recording
    wait_for(lambda: recording.name in tab.files, what="the capped video to arrive")
    wait_for(lambda: "limit" in recorder.note.content, what="the note to say why it stopped")
    assert recorder.recording is None
    wait_for(lambda: not recording.folder.exists(), 10, "the temporary file to be removed")
    count, _, decoded = _video(tab.files[recording.name], tmp_path)
    assert count == decoded == recording.frames > 0


def test_a_closed_tab_drops_the_recording_and_a_lesson_switch_sends_it(page, tmp_path) -> None:
    tab, make = page
    recorder, runner = make()
    runner.play()
    tab.click(recorder.record_button)
    wait_for(lambda: recorder.recording is not None, what="the recording to start")
    wait_for(lambda: recorder.recording.frames > 3, what="frames")
    dropped = recorder.recording
    recorder.drop()
    assert not dropped.folder.exists() and recorder.last_sent is None
    assert not dropped.video._process.is_alive(), "the video process has ended"

    second, runner = make()
    runner.play()
    tab.click(second.record_button)
    wait_for(lambda: second.recording is not None and second.recording.frames > 3, what="frames")
    kept = second.recording
    second.close()  # the lesson changes: what was recorded is sent
    wait_for(lambda: kept.name in tab.files, what="the video of the lesson left")
    assert not kept.folder.exists()
    count, _, _ = _video(tab.files[kept.name], tmp_path)
    assert count == kept.frames


def test_plots_as_png_sends_the_plots_the_tab_shows(page) -> None:
    tab, make = page
    recorder, runner = make()
    runner.play()
    wait_for(lambda: recorder._latest.k > 10, what="10 samples")
    tab.click(recorder.plots_button)
    wait_for(lambda: recorder.last_sent is not None, what="the PNG to be sent")
    name = recorder.last_sent[0]
    wait_for(lambda: name in tab.files, what="the PNG to reach the tab")
    assert name.startswith("vservo-5d-resolved-rate-plots-t") and name.endswith(".png")
    image = cv2.imdecode(np.frombuffer(tab.files.pop(name), np.uint8), cv2.IMREAD_COLOR)
    assert image.shape[1::-1] == plots_layout(3).size_px, "5d's three plots"

    runner.pause()
    wait_for(lambda: not recorder._latest.playing, what="the pause to be shown")
    shown = recorder._latest
    one_plot = View(plots=shown.view.plots[:1])  # what the tab drew: e.g. with a ghost
    recorder.show(shown, one_plot)
    recorder.last_sent = None
    tab.click(recorder.plots_button)
    wait_for(lambda: recorder.last_sent is not None, what="the second PNG to be sent")
    second = recorder.last_sent[0]
    wait_for(lambda: second in tab.files, what="the second PNG to reach the tab")
    image = cv2.imdecode(np.frombuffer(tab.files[second], np.uint8), cv2.IMREAD_COLOR)
    assert image.shape[1::-1] == plots_layout(1).size_px, "the view the tab drew"
