"""One browser tab: its own lesson runner, 3D scene and panels, all made from the declaration.

The layout (:mod:`app.ui.layout`): the lesson's images, readout and live plots in a column
docked left (:class:`~app.ui.figures.FigureColumn`), the 3D view in the middle, and the main
panel docked right: lesson picker and summary, the status line, run controls and speed, then
tabs (Guide, Parameters, Equations, Checks, Course) and the trace download. Space plays and
pauses, the right arrow steps (:class:`~app.ui.keys.RunKeys`). The steps a tab has done are
kept across lesson switches (:class:`~app.ui.course_map.StepsDone`) for its guide and course
map. GUI callbacks only hand values to the :class:`~app.course.runner.LessonRunner`; the
runner's thread calls :meth:`Session.show` with snapshots, at most 30 times a second.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any

from app.course.lesson import Lesson, ParamError
from app.course.runner import SPEEDS, LessonRunner, Snapshot
from app.ui.arm3d import panda_visual
from app.ui.checks_panel import ChecksPanel
from app.ui.course_map import CourseMap, StepsDone, next_lesson_id
from app.ui.figures import FigureColumn
from app.ui.ghost import RunGhost
from app.ui.guide import GuidePanel
from app.ui.keys import RunKeys
from app.ui.layout import framed_between_columns, place_main_panel
from app.ui.param_inputs import ParamInputs, note_markdown
from app.ui.plots import LivePlots
from app.ui.recorder import Recorder
from app.ui.retire import retire
from app.ui.scene3d import VIEWPOINT, SceneView
from app.ui.text import equation_markdown, escape
from app.ui.widgets import Quiet

__all__ = ["RUN_BUTTONS", "Session", "lesson_label"]

log = logging.getLogger(__name__)

RUN_BUTTONS = ("Play", "Pause", "Step", "Reset")
SPEED_LABELS = tuple(f"x{s:g}" for s in SPEEDS)
PLOT_PERIOD = 0.2  # [s] between two plot updates


def lesson_label(lesson: Lesson) -> str:
    """How the picker lists a lesson: tutorial section, id, title."""
    return f"{lesson.section} · {lesson.id} · {lesson.title}"


class Session:
    """The course in one tab of ``client``; :meth:`close` when the tab goes away."""

    def __init__(
        self,
        client,
        lessons: dict[str, Lesson],
        lesson_id: str,
        presets: dict[str, dict[str, Any]] | None = None,
    ):
        self.client = client
        self.lessons = lessons
        self.presets = presets or {}  # lesson id -> the values a tab opens it with
        self.runner: LessonRunner | None = None
        self.lesson: Lesson | None = None
        self.frames_sent = 0  # camera images sent to the panel, for benchmarks
        self.views_shown = 0  # views of the current lesson drawn in full (tests poll it)
        self._switch = threading.Lock()  # one lesson change at a time
        self._quiet = Quiet()  # on while the session itself writes the picker
        self._handles: list[Any] = []
        self.inputs: ParamInputs | None = None  # the Parameters tab of the current lesson
        self.figures: FigureColumn | None = None  # the current lesson's images, readout, plots
        self.recorder: Recorder | None = None  # "Record video" and "Plots as PNG"
        self.steps_done = StepsDone()  # the ticks this tab has earned, lesson by lesson
        self._closed = False
        gui = client.gui
        gui.configure_theme(control_width="large", show_logo=False, show_share_button=False)
        place_main_panel(gui)
        self.keys = RunKeys(gui, self._toggle_play, lambda: self._run_command("Step"))
        self._labels = {lesson_label(lesson): lesson_id for lesson_id, lesson in lessons.items()}
        self.picker = gui.add_dropdown(
            "Lesson",
            options=tuple(self._labels),
            initial_value=lesson_label(lessons[lesson_id]),
            hint="the lessons, in the order of the tutorial's sections",
        )
        self.picker.on_update(self._picked)
        self.scene = SceneView(client, panda_visual())
        self.ghost = RunGhost()  # the previous run, drawn faded beside the current one
        self.open(lesson_id)

    # --- building a lesson's panel -----------------------------------------------------
    def open(self, lesson_id: str) -> None:
        """Show lesson ``lesson_id``: a fresh runner and its generated panel."""
        with self._switch:
            if self._closed or (self.lesson is not None and self.lesson.id == lesson_id):
                return
            self._drop_lesson()
            lesson = self.lessons[lesson_id]
            try:
                runner = LessonRunner(lesson, self.presets.get(lesson_id))
            except ParamError:  # a preset that no longer builds (a video file gone since)
                runner = LessonRunner(lesson, None)
            self.views_shown = 0
            self._build_panel(lesson, runner)
            eye, target = lesson.viewpoint or (VIEWPOINT["position"], VIEWPOINT["look_at"])
            eye, target = framed_between_columns(eye, target)
            self.client.camera.position, self.client.camera.look_at = eye, target
            self.runner = runner
            self.lesson = lesson  # last: whoever sees the new lesson also sees its runner
            runner.sink = self.show
            runner.refresh()
            label = lesson_label(lesson)
            if self.picker.value != label:
                with self._quiet():
                    self.picker.value = label

    def _drop_lesson(self) -> None:
        if self.recorder is not None:
            self.recorder.close()  # what was recorded is sent, the buttons removed
            self.recorder = None
        if self.runner is not None:
            self.runner.close()
            self.runner = None
        retire(self._handles)  # hidden now, removed once the browser has drawn their last
        self._handles.clear()
        if self.figures is not None:
            self.figures.remove()
            self.figures = None
        if self.inputs is not None:
            self.inputs.close()
            self.inputs = None

    @property
    def plots(self) -> LivePlots | None:
        """The live plots of the current lesson (in the figure column), None before any."""
        return self.figures.plots if self.figures is not None else None

    def _add(self, handle):
        self._handles.append(handle)
        return handle

    def _build_panel(self, lesson: Lesson, runner: LessonRunner) -> None:
        gui = self.client.gui
        add = self._add
        first = runner.loop.view()
        self.figures = FigureColumn(gui, first)
        add(gui.add_markdown(f"**{escape(lesson.title)}** · {escape(lesson.summary)}"))
        self.status = add(gui.add_markdown("starting…"))
        animated = getattr(runner.loop, "animated", True)  # a static scene has no time to run
        self.keys.enable(animated)
        if animated:
            run = add(gui.add_button_group("Run", options=RUN_BUTTONS))
            run.on_click(lambda event: self._run_command(event.target.value))
            speed = add(
                gui.add_dropdown(
                    "speed", options=SPEED_LABELS, initial_value="x1", hint="multiple of real time"
                )
            )
            speed.on_update(lambda event: self._set_speed(event.target.value))
        tabs = add(gui.add_tab_group())
        following = next_lesson_id(self.lessons, lesson.id)
        earned = self.steps_done.merge(lesson.id, (False,) * len(lesson.steps))  # so far
        with tabs.add_tab("Guide"):
            self.guide = GuidePanel(
                gui,
                lesson,
                self._step_changed,
                self._set_up_step,
                next_lesson=self.lessons[following] if following else None,
                on_next_lesson=(lambda: self.open(following)) if following else None,
                done=earned,
            )
        with tabs.add_tab("Parameters"):
            reset = gui.add_button(
                "Reset parameters", hint="every parameter back to the lesson's default, and a "
                "new run"
            )  # fmt: skip
            reset.on_click(lambda _event: self._reset_params())
            self.inputs = ParamInputs(gui, lesson, runner)
        with tabs.add_tab("Equations"):
            for eq in lesson.equations:
                gui.add_markdown(equation_markdown(eq))
        with tabs.add_tab("Checks"):
            self.checks = ChecksPanel(gui, lesson)
        with tabs.add_tab("Course"):
            self.course_map = CourseMap(gui, self.lessons, lesson.id, self.steps_done)
        download = add(
            gui.add_button("Download trace (.csv)", hint="the run so far, one row per sample")
        )
        download.on_click(self._download)
        self.recorder = Recorder(gui, lesson, video=animated)  # video, plots as PNG, their note
        self._next_plot = 0.0

    # --- callbacks (viser's threads): hand values to the runner ------------------------
    def _picked(self, event) -> None:
        if not self._quiet.on:
            self.open(self._labels[event.target.value])

    def _run_command(self, name: str) -> None:
        runner = self.runner
        if runner is None:
            return
        {
            "Play": runner.play,
            "Pause": runner.pause,
            "Step": runner.step_once,
            "Reset": runner.reset,
        }[name]()

    def _toggle_play(self) -> None:
        """Space: pause a run that goes on, play one that is paused or has stopped (read from
        the runner itself: a snapshot may be a frame late)."""
        runner = self.runner
        if runner is None or not getattr(runner.loop, "animated", True):
            return
        going = runner.playing and not runner.loop.stopped
        self._run_command("Pause" if going else "Play")

    def _set_speed(self, label: str) -> None:
        if self.runner is not None:
            self.runner.set_speed(SPEEDS[SPEED_LABELS.index(label)])

    def _step_changed(self, index: int) -> None:
        if self.runner is not None:
            self.runner.set_step(index)

    def _set_up_step(self, index: int) -> None:
        if self.runner is not None:
            self.inputs.cancel_settling()  # a half-typed value must not land after the set-up
            self.runner.set_up_step(index)

    def _reset_params(self) -> None:
        if self.runner is not None:
            self.inputs.cancel_settling()
            self.runner.reset_params()

    def _download(self, event) -> None:
        runner = self.runner
        if runner is None or event.client is None:
            return
        event.client.send_file_download(
            f"vservo-{runner.lesson.id}.csv", runner.trace_csv().encode(), save_immediately=True
        )

    # --- the runner's thread: draw a snapshot --------------------------------------------
    def show(self, snap: Snapshot) -> None:
        """Draw ``snap`` (called by the runner's thread)."""
        if self._closed or self.lesson is None or snap.lesson_id != self.lesson.id:
            return
        if self.figures is None:  # between two lessons (a runner that outlived its close)
            return
        now = time.monotonic()
        view = self.ghost.show(snap)
        self.figures.update(view)
        if view.images:
            self.frames_sent += 1
        # The notice keeps its line, said or not: a line that came and went would move the
        # tabs under a resting pointer (chromium then shows two fields' hints at once).
        notices = " · ".join(dict.fromkeys(n for n in (snap.notice, self.inputs.notice) if n))
        status = f"**{escape(snap.status())}**\n\n{note_markdown(notices)}"
        if status != self.status.content:
            self.status.content = status
        self.scene.update(view, run=(snap.lesson_id, snap.revision))
        if self.plots is not None and (
            now >= self._next_plot or snap.stop_reason is not None or not snap.playing
        ):
            self.figures.show_plots(view.plots)
            self._next_plot = now + PLOT_PERIOD
        self.guide.show(self.steps_done.merge(snap.lesson_id, snap.steps_done), snap.params)
        self.course_map.show()
        self.inputs.show(snap)
        self.recorder.show(snap, view)
        self.views_shown += 1  # counted once drawn: a test that sees it sees the whole view

    def close(self) -> None:
        """Stop the runner (the tab is gone: its GUI went with it)."""
        with self._switch:
            self._closed = True
            if self.recorder is not None:
                self.recorder.drop()  # the tab is gone: the file deleted, nothing sent
            if self.inputs is not None:
                self.inputs.close()
            if self.runner is not None:
                self.runner.close()
