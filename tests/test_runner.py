"""The real-time runner: commands from other threads, coalescing, pacing, determinism, faults.

No browser and no viser here: the runner is what a browser tab drives.
"""

from __future__ import annotations

import dataclasses
import threading
import time

import numpy as np
import pytest
import tabs

from app.course.lesson import ParamError, get_lesson
from app.course.runner import LessonRunner, RateMeter, Snapshot

LESSON = get_lesson("5d-resolved-rate")
IDEAL = {"robot": "ideal"}  # fast and exact: the runner's logic is under test, not the arm


def wait_for(predicate, timeout: float = 30.0, what: str = "condition") -> None:
    tabs.wait_for(predicate, timeout, what, tolerate=(IndexError,))  # IndexError: no snapshot yet


class Sink:
    """Collects snapshots (called from the runner's thread)."""

    def __init__(self):
        self.snaps: list[Snapshot] = []
        self.lock = threading.Lock()

    def __call__(self, snap: Snapshot) -> None:
        with self.lock:
            self.snaps.append(snap)

    @property
    def last(self) -> Snapshot:
        with self.lock:
            return self.snaps[-1]


@pytest.fixture
def runner():
    made = []

    def make(values=None, lesson=LESSON, **kw):
        sink = Sink()
        r = LessonRunner(lesson, {**IDEAL, **(values or {})}, sink=sink, **kw)
        r.test_sink = sink
        made.append(r)
        return r

    yield make
    for r in made:
        r.close()
        assert not r.alive, "the runner's thread outlived close()"


def test_a_full_run_equals_the_headless_run(runner) -> None:
    """Same parameters, same trace: the browser sees exactly what `vservo run` computes."""
    r = runner()
    r.set_speed(4.0)
    r.play()
    wait_for(lambda: r.loop.stopped, 60, "the run to stop")
    live = r.loop.trace()
    headless = LESSON.run(IDEAL)
    assert live.stop_reason == headless.stop_reason == "converged"
    assert len(live) == len(headless)
    np.testing.assert_array_equal(live.T_cam_target, headless.T_cam_target)
    np.testing.assert_array_equal(live.velocity_cam, headless.velocity_cam)


def test_step_takes_exactly_one_sample_and_pauses(runner) -> None:
    r = runner()
    wait_for(lambda: r.test_sink.snaps, what="the first snapshot")
    for expected in (1, 2, 3):
        r.step_once()
        wait_for(lambda k=expected: r.test_sink.last.k == k, what=f"sample {expected}")
    time.sleep(0.2)
    assert r.loop.k == 3 and not r.playing


def test_real_time_pacing_scales_with_speed(runner) -> None:
    """At speed s the loop takes s / T samples per wall-clock second, never more."""
    r = runner({"max_steps": 20000, "tolerance_px": 1e-6, "period": 0.02})
    r.set_speed(2.0)
    r.play()
    wait_for(lambda: r.loop.k >= 2, what="the run to start")
    k0, t0 = r.loop.k, time.monotonic()
    time.sleep(1.0)
    rate = (r.loop.k - k0) / (time.monotonic() - t0)  # [samples/s]
    expected = 2.0 / 0.02  # 100 samples/s
    assert rate <= expected * 1.1 + 2, f"faster than real time x2: {rate:.1f}/s"
    assert rate >= expected * 0.3, f"far slower than real time x2: {rate:.1f}/s"


def test_a_live_change_acts_at_the_next_tick(runner) -> None:
    """Doubling the gain doubles the very next command (u = K J+ e, eq 55)."""
    r = runner()
    r.step_once()
    wait_for(lambda: r.loop.k == 1)
    r.set_param("gain", 1.0)
    r.step_once()
    wait_for(lambda: r.loop.k == 2)
    r.set_param("gain", 2.0)
    r.step_once()
    wait_for(lambda: r.loop.k == 3)
    trace = r.loop.trace()
    assert r.test_sink.last.revision == 1, "a live change must not restart the run"
    # The command of sample 2 (gain 2) is twice what gain 1 gives at the same state.
    reference = LESSON.build(LESSON.resolve({**IDEAL, "gain": 1.0})).controller
    n = trace.depth.shape[1]
    at_gain_1 = reference.command(trace.features_px[2].reshape(n, 2), trace.depth[2])
    np.testing.assert_allclose(trace.velocity_cam[2], 2.0 * at_gain_1, rtol=1e-12, atol=1e-15)
    assert r.loop.controller.settings.gain == 2.0


def test_a_slider_storm_coalesces_to_the_latest_value(runner) -> None:
    calls = []

    def counting_configure(loop, params):
        calls.append(params["gain"])
        LESSON.configure(loop, params)

    lesson = dataclasses.replace(LESSON, configure=counting_configure)
    r = runner(lesson=lesson)
    wait_for(lambda: r.test_sink.snaps)
    calls.clear()
    values = np.linspace(0.1, 3.0, 2000)
    for gain in values:
        r.set_param("gain", float(gain))
    wait_for(lambda: calls and calls[-1] == 3.0, what="the last value to arrive")
    assert len(calls) < 200, f"{len(calls)} reconfigurations for 2000 events"
    assert r.params["gain"] == 3.0 and r.loop.controller.settings.gain == 3.0


def test_a_start_change_restarts_and_a_bad_one_is_refused(runner) -> None:
    r = runner()
    r.step_once()
    wait_for(lambda: r.test_sink.last.k == 1)
    r.set_param("side", 0.3)
    wait_for(lambda: r.test_sink.last.revision == 2, what="a new run")
    assert r.test_sink.last.k == 0 and r.params["side"] == 0.3
    old_loop = r.loop
    r.set_param("goal", "0,0,0.02,0,0,0")  # the target does not fit in the image there
    wait_for(lambda: r.test_sink.last.notice, what="the refusal")
    snap = r.test_sink.last
    assert "not applied" in snap.notice and "goal" in snap.notice
    assert any(s.reverted == {"goal": "0,0,0.75,0,0,0"} for s in r.test_sink.snaps)
    assert r.params["goal"] == "0,0,0.75,0,0,0" and r.loop is old_loop


def test_bad_values_are_refused_before_they_reach_the_loop(runner) -> None:
    r = runner()
    with pytest.raises(ParamError, match="out of range"):
        r.set_param("gain", 50.0)
    with pytest.raises(ParamError, match="no parameter"):
        r.set_param("gian", 1.0)
    with pytest.raises(ParamError):
        r.set_param("start", "1,2,3")
    with pytest.raises(ParamError):
        r.set_speed(10.0)


def test_a_diverging_run_stops_with_its_reason_and_reset_recovers(runner) -> None:
    """The 180 deg start with the current Jacobian retreats until J is singular (V-D)."""
    r = runner({"start": "0,0,0.75,0,0,180", "gain": 2.0})
    r.set_speed(4.0)
    r.play()
    wait_for(lambda: r.test_sink.last.stop_reason is not None, 60, "the run to stop")
    snap = r.test_sink.last
    assert "singular" in snap.stop_reason and not snap.converged
    assert "stopped: " in snap.status()
    (panel,) = snap.view.images
    assert panel.image_rgb.shape == (480, 640, 3) and panel.image_rgb.dtype.name == "uint8"
    first_run = r.loop.trace()
    r.reset()
    wait_for(lambda: r.test_sink.last.revision == 2, what="the reset")
    assert r.test_sink.last.stop_reason is None and r.playing, "reset keeps playing"
    wait_for(lambda: r.loop.k >= 3)
    np.testing.assert_array_equal(r.loop.trace().T_cam_target[:3], first_run.T_cam_target[:3])


def test_play_after_the_end_starts_a_new_run(runner) -> None:
    r = runner({"max_steps": 5})
    r.set_speed(4.0)
    r.play()
    wait_for(lambda: r.test_sink.last.stop_reason is not None, what="max_steps")
    assert "max_steps" in r.test_sink.last.stop_reason
    r.play()
    wait_for(lambda: r.test_sink.last.revision == 2, what="a new run")


def test_a_failing_view_does_not_stop_the_loop(runner) -> None:
    calls = []

    def broken(snap):
        calls.append(snap.k)
        raise RuntimeError("the tab went away")

    r = LessonRunner(LESSON, IDEAL, sink=broken)
    try:
        r.set_speed(4.0)
        r.play()
        wait_for(lambda: r.loop.k > 20, what="the loop to go on")
        assert len(calls) > 1
    finally:
        r.close()
    assert not r.alive


def test_guided_step_ticks_when_its_condition_is_met(runner) -> None:
    """Step 1 of 5d asks to play to convergence; it ticks then, steps 2 and 3 (which ask
    for a fixed depth and a doubled gain) do not."""
    r = runner()
    r.set_speed(4.0)
    r.play()
    wait_for(lambda: r.test_sink.last.steps_done[0], what="step 1 to tick")
    assert not any(r.test_sink.last.steps_done[1:3])
    r.set_step(1)  # depth = fixed and converged
    r.set_param("depth", "fixed")
    r.set_param("depth_value", 2.0)
    r.reset()
    wait_for(lambda: r.test_sink.last.steps_done[1], 60, "step 2 to tick")


def test_the_trace_downloads_as_csv_while_running(runner) -> None:
    r = runner()
    r.set_speed(4.0)
    r.play()
    wait_for(lambda: r.loop.k > 5)
    text = r.trace_csv()
    header, *rows = [line for line in text.strip().splitlines() if not line.startswith("#")]
    assert header.split(",")[0] == "t" and len(rows) >= 5


def test_a_change_ticks_the_current_step_without_playing() -> None:
    """A scene lesson has no time: moving what a step asks is enough (2a, step 1: move q1)."""
    sink = Sink()
    r = LessonRunner(get_lesson("2a-transforms"), sink=sink)
    try:
        wait_for(lambda: sink.snaps, what="the first snapshot")
        assert not sink.last.steps_done[0]
        r.set_param("q1", 30.0)
        wait_for(lambda: sink.last.steps_done[0], what="step 1 to tick")
        assert not r.playing and r.loop.k == 0
    finally:
        r.close()


def test_a_lesson_that_raises_stops_its_run_and_the_runner_goes_on(runner) -> None:
    def broken_configure(loop, params):
        LESSON.configure(loop, params)
        if params["gain"] > 5.0:  # a bug that only shows in a step
            loop.controller.command = lambda *_: (_ for _ in ()).throw(RuntimeError("boom"))

    r = runner(lesson=dataclasses.replace(LESSON, configure=broken_configure))
    r.set_param("gain", 6.0)
    r.step_once()
    wait_for(lambda: r.test_sink.last.stop_reason is not None, what="the stop")
    assert "the lesson failed: RuntimeError: boom" in r.test_sink.last.stop_reason
    assert r.alive
    r.set_param("gain", 1.0)
    r.reset()
    r.step_once()
    wait_for(lambda: r.test_sink.last.k == 1 and r.test_sink.last.stop_reason is None)


def test_latest_is_the_value_handed_over_before_the_worker_applies_it(runner) -> None:
    r = runner()
    assert r.latest("gain") == 0.5
    with r._cv:  # the worker cannot take the inbox meanwhile
        r._pending["gain"] = 3.0
        assert r.params["gain"] == 0.5
    assert r.latest("gain") == 3.0, "a change handed over is what the loop will use"
    wait_for(lambda: r.params["gain"] == 3.0, what="the change to be applied")
    assert r.latest("gain") == 3.0


def test_a_later_step_ticks_while_the_guide_shows_an_earlier_one() -> None:
    """A student who reads ahead and does step 3 from step 1 keeps the tick of step 3."""
    lesson = get_lesson("5d-resolved-rate")
    runner = LessonRunner(lesson, {"robot": "ideal"})
    try:
        runner.set_step(0)
        runner.set_param("gain", 1.0)  # step 3: double the gain and let it converge
        runner.set_speed(4.0)
        runner.play()
        end = time.monotonic() + 60
        while not runner.steps_done[2] and time.monotonic() < end:
            time.sleep(0.05)
        assert runner.current_step == 0 and runner.steps_done[2]
    finally:
        runner.close()


# --- speed: honoured where the machine allows, said when it is not ------------------------


def _slowed(step_s: float = 0.0, view_s: float = 0.0, lesson=LESSON):
    """``lesson`` whose loops sleep ``step_s`` [s] in each sample and ``view_s`` in each view
    (a sleep costs no CPU: the figures hold on a busy machine)."""

    def build(params):
        loop = lesson.build(params)
        step, view = loop.step, loop.view

        def slow_step():
            time.sleep(step_s)
            return step()

        def slow_view():
            time.sleep(view_s)
            return view()

        loop.step, loop.view = slow_step, slow_view
        return loop

    return dataclasses.replace(lesson, build=build)


LONG = {"tolerance_px": 1e-6, "max_steps": 20000}  # no convergence within a test


def test_rate_meter_measures_simulated_over_wall_time() -> None:
    meter = RateMeter(window=2.0, min_span=1.0)
    assert meter.speed() is None
    for i in range(31):  # 3 s of wall time at 0.1 s, 0.25 s of simulated time each
        meter.add(10.0 + 0.1 * i, 0.25 * i)
        if i == 5:
            assert meter.speed() is None, "0.5 s of wall time is too short to tell"
    assert meter.speed() == pytest.approx(2.5)
    assert meter.points[-1][0] - meter.points[0][0] <= 2.0 + 0.1, "only the window is kept"
    meter.restart()
    assert meter.speed() is None


def test_a_machine_too_slow_for_the_speed_says_so_in_the_status(runner) -> None:
    """Samples of 50 ms allow x0.8 of a 40 ms period at most: x4 is not kept and the status
    says how fast the run goes; x0.25 (6 samples/s) is kept and the status says nothing of
    speed, nor does it once paused."""
    r = runner(LONG, lesson=_slowed(step_s=0.05))
    r.set_speed(4.0)
    r.play()
    wait_for(lambda: r.test_sink.last.too_slow, 10, "the status to say the run is slow")
    snap = r.test_sink.last
    assert 0.1 < snap.achieved < 1.0, f"x{snap.achieved:.2f}: 50 ms samples give under x0.8"
    status = snap.status()
    assert f"running at x{snap.achieved:.1f} of x4 asked" in status, status
    assert "(this machine is too slow for x4)" in status
    r.set_speed(0.25)
    wait_for(lambda: r.test_sink.last.speed == 0.25, what="the new speed")
    wait_for(lambda: r.test_sink.last.achieved is not None, 10, "a measured speed")
    wait_for(lambda: not r.test_sink.last.too_slow, 10, "the run to keep x0.25")
    snap = r.test_sink.last
    assert snap.achieved > 0.2 and "asked" not in snap.status(), snap.status()
    r.pause()
    wait_for(lambda: not r.test_sink.last.playing, what="the pause")
    assert r.test_sink.last.achieved is None and "asked" not in r.test_sink.last.status()


def test_slow_views_are_rationed_so_that_the_samples_keep_the_speed(runner) -> None:
    """Views of 40 ms at up to 30 per second would leave no time for x4 (100 samples/s):
    behind schedule a pass takes every sample due, and views take at most a third of the
    time (before, one view followed every sample and the run kept about x1)."""
    sink_views = []
    r = runner(LONG, lesson=_slowed(view_s=0.04))
    r.sink = lambda snap: sink_views.append(snap.k)
    r.set_speed(4.0)
    r.play()
    wait_for(lambda: r.loop.k > 10, what="the run to start")
    k0, views0, t0 = r.loop.k, len(sink_views), time.monotonic()
    time.sleep(2.0)
    samples, views = r.loop.k - k0, len(sink_views) - views0
    wall = time.monotonic() - t0
    achieved = samples * r.loop.settings.period / wall
    assert samples >= 4 * views, f"{samples} samples for {views} views"
    assert views >= 2, "views are rationed, never stopped"
    assert achieved > 2.0, f"x{achieved:.2f} of x4 with views of 40 ms"


def test_the_snapshot_after_a_step_carries_the_new_sample(runner) -> None:
    """After each Step the sink gets the new sample, in the status and in the view: its
    count, its plots, and the image and ||e|| of the pose the arm has now, as the 3D view
    shows it (the image of the sample just taken would lag the arm by one sample)."""
    r = runner()
    wait_for(lambda: r.test_sink.snaps, what="the first snapshot")
    previous = r.test_sink.last
    for n in (1, 2, 3):
        r.step_once()
        wait_for(lambda n=n: r.test_sink.last.k == n, what=f"sample {n}")
        time.sleep(0.1)  # anything published late would come now
        snap = r.test_sink.last
        assert snap.k == n and f"sample {n} " in snap.status(), snap.status()
        trace = r.loop.trace()
        error_plot = snap.view.plots[0]
        assert len(error_plot.x) == n and error_plot.x[-1] == trace.t[-1]
        with r.lock:  # the status and the image are of the pose the arm has now
            proj = r.loop.world.observe().projection
            now = float(np.linalg.norm(r.loop.law.controller.desired_px - proj.px))
        assert f"‖e‖ = {now:.2f} px" in snap.status()
        (panel,) = snap.view.images
        before = previous.view.images[0].image_rgb
        assert not np.array_equal(panel.image_rgb, before), "the image moves at every Step"
        previous = snap
