"""A lesson running in real time: its loop in a worker thread, driven from any other thread.

The UI (or a test) only hands values to the runner: :meth:`LessonRunner.set_param`, and
typed commands (:class:`Control`, :class:`SetSpeed`, :class:`ShowStep`, :class:`SetParams`)
through :meth:`~LessonRunner.play`, :meth:`~LessonRunner.pause`,
:meth:`~LessonRunner.step_once`, :meth:`~LessonRunner.reset`, :meth:`~LessonRunner.set_speed`,
:meth:`~LessonRunner.set_step`, :meth:`~LessonRunner.reset_params` and
:meth:`~LessonRunner.set_up_step`. The worker applies them before its next tick: live
parameters through the lesson's ``configure``, the others (those that define the start) by
building a new run. A storm of slider events therefore coalesces to the latest value, and no
callback ever runs the simulation.

The worker ticks at the loop's sample period divided by ``speed`` (wall clock), and after a
tick (at most ``max_fps`` times a second) or any change it hands a :class:`Snapshot` to the
``sink``. Nothing here imports viser: the same runner serves a browser tab or a test. It
drives any :class:`~app.course.lesson.LessonLoop`.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from app.course.lesson import Lesson, ParamError
from app.course.view import View

__all__ = [
    "SPEEDS",
    "Control",
    "LessonRunner",
    "SetParams",
    "SetSpeed",
    "ShowStep",
    "Snapshot",
]

log = logging.getLogger(__name__)

SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0)  # multiples of real time offered to the student
STEP_CHECK_PERIOD = 0.25  # [s] how often the guided steps' conditions are evaluated
MAX_CATCH_UP = 0.25  # [s] after a stall longer than this the schedule restarts from now


class Control(Enum):
    """A run control pressed in the UI."""

    PLAY = "play"  # run in real time (a stopped run starts again from its start)
    PAUSE = "pause"
    STEP = "step"  # pause and take exactly one sample
    RESET = "reset"  # a new run from the start with the current parameters
    REFRESH = "refresh"  # publish a snapshot now


@dataclass(frozen=True)
class SetSpeed:
    """Run at ``speed`` times real time."""

    speed: float


@dataclass(frozen=True)
class ShowStep:
    """The guided step the student is on."""

    index: int


@dataclass(frozen=True)
class SetParams:
    """Every parameter at the lesson's default but ``values``, then a new run: "Reset
    parameters" (no values) and "Set up this step" (the step's set-up)."""

    values: dict[str, Any]


Command = Control | SetSpeed | ShowStep | SetParams


@dataclass
class Snapshot:
    """A running lesson between two ticks: the run's state and what it shows."""

    lesson_id: str
    revision: int  # counts the runs of this runner: a new value means a new run (reset)
    k: int  # samples taken
    t: float  # [s] time of the next sample
    period: float  # [s] sample period T
    speed: float  # multiple of real time
    playing: bool
    stop_reason: str | None  # None while the run goes on
    view: View
    animated: bool  # False: a scene that only the parameters change (no time, no run controls)
    current_step: int
    steps_done: tuple[bool, ...]
    notice: str = ""  # a message for the student (e.g. why a change was refused)
    reverted: dict[str, Any] = field(default_factory=dict)  # params put back to these values
    params: dict[str, Any] = field(default_factory=dict)  # the values the loop uses
    inputs: dict[str, Any] = field(default_factory=dict)  # values the runner set: show them

    @property
    def converged(self) -> bool:
        return self.stop_reason == "converged"

    def status(self) -> str:
        """One line: time, samples, the view's metric, and running / converged / the reason."""
        if not self.animated:
            return self.view.metric
        if self.stop_reason is None:
            state = "running" if self.playing else "paused"
        elif self.converged:
            state = "converged"
        else:
            state = f"stopped: {self.stop_reason}"
        metric = f"{self.view.metric} · " if self.view.metric else ""
        return f"t = {self.t:.2f} s · sample {self.k} · {metric}{state}"


class LessonRunner:
    """One lesson's run, stepped in real time by its own thread; see the module docstring.

    ``values``: initial parameter values (the rest are the lesson's defaults); a bad value
    raises :class:`~app.course.lesson.ParamError` here, before any thread starts.
    ``sink(snapshot)`` is called from the worker thread.
    """

    def __init__(
        self,
        lesson: Lesson,
        values: Mapping[str, Any] | None = None,
        sink: Callable[[Snapshot], None] | None = None,
        max_fps: float = 30.0,
    ):
        self.lesson = lesson
        self.params = lesson.resolve(values)
        self.loop = lesson.start(self.params)
        self.sink = sink
        self.max_fps = max_fps
        self.speed = 1.0
        self.playing = False
        self.revision = 0
        self.current_step = 0
        self.steps_done = [False] * len(lesson.steps)
        self.lock = threading.Lock()  # held while the worker changes the loop
        self._cv = threading.Condition()
        self._pending: dict[str, Any] = {}  # parameter values handed over (the latest wins)
        self._commands: list[Command] = []  # in the order they came
        self._closed = False
        self._notice = ""
        self._reverted: dict[str, Any] = {}
        self._inputs: dict[str, Any] = {}  # values set by SetParams, for the inputs to show
        self._new_run()
        self._thread = threading.Thread(
            target=self._work, name=f"vservo-runner-{lesson.id}", daemon=True
        )
        self._thread.start()

    # --- commands (any thread) -----------------------------------------------------------
    def set_param(self, name: str, value: Any) -> None:
        """Hand a new value to the loop (validated now, applied before the next tick)."""
        value = self.lesson.param(name).validate(value)
        with self._cv:
            self._pending[name] = value
            self._cv.notify()

    def latest(self, name: str) -> Any:
        """The value of parameter ``name`` the loop uses, or will use from its next tick (a
        change handed over but not yet applied); what an input refused is put back to."""
        with self._cv:
            if name in self._pending:
                return self._pending[name]
            return self.params[name]

    def play(self) -> None:
        """Run in real time (a stopped run starts again from its start)."""
        self.send(Control.PLAY)

    def pause(self) -> None:
        self.send(Control.PAUSE)

    def step_once(self) -> None:
        """Pause and take exactly one sample."""
        self.send(Control.STEP)

    def reset(self) -> None:
        """A new run from the start with the current parameters (keeps play/pause)."""
        self.send(Control.RESET)

    def reset_params(self) -> None:
        """Every parameter back to the lesson's default, and a new run."""
        self.send(SetParams({}))

    def set_up_step(self, index: int) -> None:
        """Step ``index``'s set-up (its values on top of the defaults), and a new run."""
        step = self.lesson.steps[index]
        self.send(SetParams(dict(step.setup or {})))

    def set_speed(self, speed: float) -> None:
        if not SPEEDS[0] <= float(speed) <= SPEEDS[-1]:
            raise ParamError(f"speed must be between x{SPEEDS[0]:g} and x{SPEEDS[-1]:g}")
        self.send(SetSpeed(float(speed)))

    def set_step(self, index: int) -> None:
        """The guided step the student is on (every step's condition is evaluated)."""
        self.send(ShowStep(max(0, min(int(index), len(self.lesson.steps) - 1))))

    def refresh(self) -> None:
        """Ask for a snapshot now (e.g. for a view that has just been drawn)."""
        self.send(Control.REFRESH)

    def close(self, timeout: float = 5.0) -> None:
        """Stop the worker thread and wait for it."""
        with self._cv:
            self._closed = True
            self._cv.notify()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def trace_csv(self) -> str:
        """The run so far as CSV text (safe from any thread)."""
        with self.lock:
            return self.loop.trace().to_csv()

    def send(self, command: Command) -> None:
        """Hand a command to the worker (applied, in order, before its next tick)."""
        with self._cv:
            self._commands.append(command)
            self._cv.notify()

    # --- the worker ----------------------------------------------------------------------
    def _work(self) -> None:
        deadline = time.monotonic()
        last_publish = -1.0
        last_step_check = -1.0
        self._publish()
        while True:
            with self._cv:
                running = self.playing and not self.loop.stopped
                if not (self._pending or self._commands or self._closed):
                    timeout = max(0.0, deadline - time.monotonic()) if running else None
                    if timeout is None or timeout > 0:
                        self._cv.wait(timeout)
                if self._closed:
                    return
                pending, self._pending = self._pending, {}
                commands, self._commands = self._commands, []
            changed = bool(pending or commands)
            ticks = self._apply(pending, commands)
            now = time.monotonic()
            if self.playing and not self.loop.stopped:
                if now >= deadline:
                    ticks += 1
                    step = self.loop.settings.period / self.speed
                    deadline = deadline + step if now - deadline < MAX_CATCH_UP else now + step
            else:
                deadline = now
            for _ in range(ticks):
                with self.lock:
                    self._step()
            stopped_now = ticks > 0 and self.loop.stopped
            due = ticks and (now - last_step_check >= STEP_CHECK_PERIOD or stopped_now)
            if due or changed:  # a change can do what a step asks, even while paused
                changed |= self._check_step()
                last_step_check = now
            if changed or stopped_now or (ticks and now - last_publish >= 1.0 / self.max_fps):
                self._publish()
                last_publish = now

    def _step(self) -> None:
        """One tick; a lesson that raises stops its run with the reason, the thread goes on."""
        try:
            self.loop.step()
        except Exception as err:
            log.exception("a step of %s failed", self.lesson.id)
            self.loop.stop_reason = f"the lesson failed: {type(err).__name__}: {err}"

    def _apply(self, pending: dict[str, Any], commands: list[Command]) -> int:
        """Apply the inbox; the number of single steps asked for."""
        controls: list[Control] = []
        for command in commands:
            if isinstance(command, SetSpeed):
                self.speed = command.speed
            elif isinstance(command, ShowStep):
                self.current_step = command.index
            elif isinstance(command, SetParams):
                pending.clear()  # the set-up wins over values handed over before it
                try:
                    values = self.lesson.resolve(command.values)
                except ParamError as err:
                    self._notice = f"not applied: {err}"
                    continue
                self._inputs.update(values)
                self.params = values
                controls.append(Control.RESET)
            else:
                controls.append(command)
        ticks = 0
        fresh = False  # a new run was built in this pass (a reset after it changes nothing)
        if pending:
            old = dict(self.params)
            self.params.update(pending)
            starts_anew = any(not self.lesson.param(n).live for n in pending)
            try:
                if starts_anew:
                    self._rebuild()
                    fresh = True
                else:
                    with self.lock:
                        self.lesson.configure(self.loop, self.params)
            except (ParamError, ValueError) as err:
                self._reverted = {n: old[n] for n in pending}
                self.params = old
                self._notice = f"not applied: {err}"
        for control in controls:  # in the order they came: Reset then Step steps the new run
            new_run = control is Control.RESET or (control is Control.PLAY and self.loop.stopped)
            if new_run and not fresh:
                fresh = self._try_rebuild()
            if control is Control.PLAY:
                self.playing = True
            elif control is Control.PAUSE:
                self.playing = False
            elif control is Control.STEP:
                self.playing = False
                if self.loop.stopped:
                    self._notice = "the run has stopped: press Reset (or Play) to run again"
                else:
                    ticks += 1
                    fresh = False
        return ticks

    def _try_rebuild(self) -> bool:
        try:
            self._rebuild()
            return True
        except (ParamError, ValueError) as err:
            self._notice = f"could not start a new run: {err}"
            return False

    def _rebuild(self) -> None:
        loop = self.lesson.start(self.params)  # may raise ParamError: the old run stays
        with self.lock:
            self.loop = loop
        self._new_run()

    def _new_run(self) -> None:
        self.revision += 1
        self._notice = ""

    def _check_step(self) -> bool:
        """Evaluate the condition of every guided step not yet done, whichever the guide
        shows (a student who reads ahead and does a later step gets its tick); True if a
        step ticked or a notice changed."""
        changed = False
        reported = False  # the first condition that raises is the one the notice names
        for i, step in enumerate(self.lesson.steps):
            if step.done is None or self.steps_done[i]:
                continue
            try:
                met = bool(step.done(self.loop, self.params))
            except Exception as err:  # a broken condition is the lesson's bug: say so, once
                if not reported:
                    log.exception("the condition of step %d of %s raised", i + 1, self.lesson.id)
                    notice = f"step {i + 1}'s condition could not be checked: "
                    notice += f"{type(err).__name__}: {err}"
                    changed |= notice != self._notice
                    self._notice = notice
                    reported = True
                continue
            self.steps_done[i] = met
            changed |= met
        return changed

    def _publish(self) -> None:
        if self.sink is None:
            return
        try:
            snapshot = self.snapshot()
            self._reverted = {}
            self._inputs = {}
            self.sink(snapshot)
        except Exception:  # a view that fails must not stop the loop
            log.exception("publishing a snapshot of %s failed", self.lesson.id)

    # --- snapshots -----------------------------------------------------------------------
    def snapshot(self) -> Snapshot:
        """The state of the run now (call from the worker, or hold :attr:`lock`)."""
        loop = self.loop
        return Snapshot(
            lesson_id=self.lesson.id,
            revision=self.revision,
            k=loop.k,
            t=loop.t,
            period=loop.settings.period,
            speed=self.speed,
            playing=self.playing,
            stop_reason=loop.stop_reason,
            view=loop.view(),
            animated=getattr(loop, "animated", True),
            current_step=self.current_step,
            steps_done=tuple(self.steps_done),
            notice=self._notice,
            reverted=dict(self._reverted),
            params=dict(self.params),
            inputs=dict(self._inputs),
        )
