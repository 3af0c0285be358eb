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

The worker takes a sample every sample period divided by ``speed`` (wall clock), and after
samples (at most ``max_fps`` times a second) or any change it hands a :class:`Snapshot` to the
``sink``. A machine too slow for the speed asked gets as close to it as it can: a pass takes
every sample due before it publishes a view (views, the snapshot and the sink, cost far more
than a sample in most lessons), and while the schedule has lately been behind
(``BEHIND_TIMES`` passes within ``BEHIND_MEMORY``: one stall of a busy machine does not count),
views are rationed to ``VIEW_SHARE`` of the time (between ``MIN_VIEW_FPS`` and ``max_fps``):
no view is drawn that the samples would have to wait for. The speed achieved (simulated over
wall time, :class:`RateMeter`) is in the snapshot, whose status line says when it falls short
of the speed asked. The guided steps' conditions are evaluated every ``STEP_CHECK_PERIOD`` of
wall time, however many samples a pass takes.
Nothing here imports viser: the same runner serves a browser tab or a test. It drives any
:class:`~app.course.lesson.LessonLoop`.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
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
    "RateMeter",
    "SetParams",
    "SetSpeed",
    "ShowStep",
    "Snapshot",
]

log = logging.getLogger(__name__)

SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0)  # multiples of real time offered to the student
STEP_CHECK_PERIOD = 0.25  # [s] how often the guided steps' conditions are evaluated
MAX_CATCH_UP = 0.25  # [s] after a stall longer than this the schedule restarts from now
VIEW_SHARE = 0.3  # behind schedule, views (snapshot + sink) take at most this share of time
MIN_VIEW_FPS = 1.0  # [1/s] however slow a view is, at least this many are published
BEHIND_MEMORY = 2.0  # [s] views are rationed while, within this much time, ...
BEHIND_TIMES = 3  # ... this many passes ended behind schedule (one stall is not a slow machine)
COST_SMOOTHING = 0.3  # weight of the latest publication in the smoothed cost of one
RATE_WINDOW = 2.0  # [s] of wall time over which the achieved speed is measured
RATE_MIN_SPAN = 1.0  # [s] the achieved speed is known once the window spans this much
SLOW_BELOW = 0.85  # the status says "too slow" once the achieved speed is under this x asked
FAST_AGAIN = 0.95  # ... and stops saying it once it is back over this x asked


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
    achieved: float | None = None  # multiple of real time the run keeps (None: not measured)
    too_slow: bool = False  # playing below the speed asked (see RateMeter, SLOW_BELOW)

    @property
    def converged(self) -> bool:
        return self.stop_reason == "converged"

    def status(self) -> str:
        """One line: time, samples, the view's metric, and running / converged / the reason;
        a run that falls short of its speed says how fast it goes (nothing when it keeps up)."""
        if not self.animated:
            return self.view.metric
        if self.stop_reason is None:
            state = "running" if self.playing else "paused"
            if self.playing and self.too_slow and self.achieved is not None:
                asked = f"x{self.speed:g}"
                state += (
                    f" at x{self.achieved:.1f} of {asked} asked (this machine is too slow"
                    f" for {asked})"
                )
        elif self.converged:
            state = "converged"
        else:
            state = f"stopped: {self.stop_reason}"
        metric = f"{self.view.metric} · " if self.view.metric else ""
        return f"t = {self.t:.2f} s · sample {self.k} · {metric}{state}"


class RateMeter:
    """The speed a run keeps: simulated seconds per wall second over the last ``window`` [s].

    :meth:`add` the wall time and the simulated time advanced so far at each pass;
    :meth:`speed` is None until the kept points span ``min_span`` [s] of wall time.
    :meth:`restart` when the run's pace changes (play, pause, speed, a new run).
    """

    def __init__(self, window: float = RATE_WINDOW, min_span: float = RATE_MIN_SPAN):
        self.window = window
        self.min_span = min_span
        self.points: deque[tuple[float, float]] = deque()  # (wall [s], simulated [s])

    def restart(self) -> None:
        self.points.clear()

    def add(self, wall: float, simulated: float) -> None:
        points = self.points
        points.append((wall, simulated))
        while len(points) > 2 and wall - points[1][0] >= self.window:
            points.popleft()  # the oldest kept spans the window: older points are not needed

    def speed(self) -> float | None:
        if len(self.points) < 2:
            return None
        (wall0, sim0), (wall1, sim1) = self.points[0], self.points[-1]
        if wall1 - wall0 < self.min_span:
            return None
        return (sim1 - sim0) / (wall1 - wall0)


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
        self.rate = RateMeter()
        self._simulated = 0.0  # [s] simulated time advanced while playing (for the meter)
        self._too_slow = False
        self._publish_cost = 0.0  # [s] a snapshot + the sink's wall time, smoothed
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
        deadline = time.monotonic()  # [s] wall time at which the next sample is due
        last_publish = -1.0
        last_step_check = -1.0
        behind: deque[float] = deque()  # [s] when passes ended behind schedule, lately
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
            pace = (self.playing, self.speed, self.revision)
            ticks = self._apply(pending, commands)
            pace_changed = pace != (self.playing, self.speed, self.revision)
            if pace_changed:
                self.rate.restart()  # the meter measures one pace only
            for _ in range(ticks):
                with self.lock:
                    self._step()
            now = time.monotonic()
            longest_gap = self._rationed_interval()
            if self.playing and not self.loop.stopped:
                forgiven = now - deadline >= MAX_CATCH_UP and not pace_changed
                if now - deadline >= MAX_CATCH_UP:
                    deadline = now  # just played, or a stall: no burst to catch up
                # Every sample due, until caught up or a command comes; views wait, but
                # never longer than the rationed interval.
                while now >= deadline and not self.loop.stopped:
                    t_before = self.loop.t
                    with self.lock:
                        self._step()
                    self._simulated += max(0.0, self.loop.t - t_before)
                    ticks += 1
                    deadline += self.loop.settings.period / self.speed
                    now = time.monotonic()
                    if now - last_publish >= longest_gap or self._pending or self._commands:
                        break
                if now - deadline >= MAX_CATCH_UP:
                    deadline = now  # a machine too slow for the speed: its debt is forgiven
                    forgiven = True
                if forgiven or now >= deadline:  # views took time the samples needed
                    behind.append(now)
                self.rate.add(now, self._simulated)
            else:
                deadline = now
                behind.clear()
            stopped_now = ticks > 0 and self.loop.stopped
            if stopped_now:
                self.rate.restart()
            due = ticks and (now - last_step_check >= STEP_CHECK_PERIOD or stopped_now)
            if due or changed:  # a change can do what a step asks, even while paused
                changed |= self._check_step()
                last_step_check = now
            changed |= self._judge_speed()
            while behind and now - behind[0] > BEHIND_MEMORY:
                behind.popleft()
            interval = longest_gap if len(behind) >= BEHIND_TIMES else 1.0 / self.max_fps
            if changed or stopped_now or (ticks and now - last_publish >= interval):
                self._publish()
                last_publish = now

    def _rationed_interval(self) -> float:
        """[s] between two views when the schedule is behind: long enough for views (the
        snapshot and the sink) to take at most ``VIEW_SHARE`` of the time, at least
        ``1 / max_fps``, at most ``1 / MIN_VIEW_FPS``."""
        rationed = min(self._publish_cost / VIEW_SHARE, 1.0 / MIN_VIEW_FPS)
        return max(1.0 / self.max_fps, rationed)

    def _judge_speed(self) -> bool:
        """Update whether the run falls short of the speed asked (with hysteresis, so that
        the status does not flicker); True if that changed."""
        achieved = self.rate.speed() if self.playing and not self.loop.stopped else None
        if achieved is None:
            slow = False
        elif self._too_slow:
            slow = achieved < FAST_AGAIN * self.speed
        else:
            slow = achieved < SLOW_BELOW * self.speed
        changed = slow != self._too_slow
        self._too_slow = slow
        return changed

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
        start = time.monotonic()
        try:
            snapshot = self.snapshot()
            self._reverted = {}
            self._inputs = {}
            self.sink(snapshot)
        except Exception:  # a view that fails must not stop the loop
            log.exception("publishing a snapshot of %s failed", self.lesson.id)
        cost = time.monotonic() - start
        self._publish_cost += COST_SMOOTHING * (cost - self._publish_cost)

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
            achieved=self.rate.speed() if self.playing else None,
            too_slow=self._too_slow and self.playing,
        )
