"""The lesson template (lessons/_template.py) is a real lesson, as a newcomer would use it: copied
under a visible name into a ``lessons`` package of its own, the registry finds it; it runs
headless (trace, metrics, a check that passes and fails on a broken law), its trace saves and
loads back, and it runs in real time (the runner) and in a browser tab's session (faked at the
protocol level, as in tests/test_sessions.py).

The course's own registry is never disturbed: the copy is registered with ``lessons`` and its
modules out of ``sys.modules`` and a temporary directory first on ``sys.path``, and both are
put back before any test of this module runs (the lesson object lives on without them).
"""

from __future__ import annotations

import importlib
import shutil
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from tabs import FakeTab, wait_for  # tests/ is on sys.path (pytest prepends it)

from app.control import ibvs
from app.control.ibvs import JacobianAt
from app.course.lesson import Lesson, LessonLoop, all_lessons
from app.course.runner import LessonRunner
from app.sim.trace import Trace, load
from app.ui.server import Course
from tests import walk_steps

TEMPLATE = Path(__file__).resolve().parents[1] / "lessons" / "_template.py"
COPY = "s9_my_lesson"  # the name a newcomer copies it to: no underscore, so it is found
ID = "template-ibvs"


def _lesson_modules() -> dict:
    return {n: m for n, m in sys.modules.items() if n == "lessons" or n.startswith("lessons.")}


def register_copy(root: Path) -> dict[str, Lesson]:
    """``all_lessons()`` over ``root/lessons``, a package holding only a copy of the template;
    ``sys.modules`` and ``sys.path`` are exactly as they were when it returns."""
    package = root / "lessons"
    package.mkdir()
    (package / "__init__.py").write_text('"""A lessons package of one lesson, for a test."""\n')
    shutil.copy(TEMPLATE, package / f"{COPY}.py")
    saved, path = _lesson_modules(), list(sys.path)
    for name in saved:
        del sys.modules[name]
    sys.path.insert(0, str(root))
    importlib.invalidate_caches()
    try:
        return all_lessons()
    finally:
        for name in _lesson_modules():
            del sys.modules[name]
        sys.modules.update(saved)
        sys.path[:] = path
        importlib.invalidate_caches()


@pytest.fixture(scope="module")
def copied(tmp_path_factory) -> dict[str, Lesson]:
    return register_copy(tmp_path_factory.mktemp("course"))


@pytest.fixture(scope="module")
def lesson(copied) -> Lesson:
    return copied[ID]


def test_the_registry_finds_the_copy_and_the_course_is_untouched(copied) -> None:
    assert list(copied) == [ID]
    assert copied[ID].build.__module__ == f"lessons.{COPY}"
    real = sys.modules["lessons"]
    assert Path(real.__file__).resolve().parent == TEMPLATE.parent, "the course's package"
    assert f"lessons.{COPY}" not in sys.modules
    course = all_lessons()
    assert "5d-resolved-rate" in course and ID not in course, "the underscore hides the template"


def test_it_runs_headless_and_its_trace_loads_back(lesson, tmp_path) -> None:
    loop = lesson.start(lesson.defaults())
    assert isinstance(loop, LessonLoop) and loop.settings.period == 0.04
    assert loop.view() is not None, "drawn before the first sample"
    trace = loop.run()
    m = loop.metrics()
    assert trace.stop_reason == "converged" and m["converged"] and m["samples_to_converge"] > 0
    assert m["final_position_error_mm"] < 1.0 and trace.meta["lesson"] == ID
    assert trace.meta["params"]["jacobian"] == "current"
    assert len(loop.view().images) == 1
    for suffix in (".npz", ".csv"):
        back = load(trace.save(tmp_path / f"run{suffix}"))
        assert isinstance(back, Trace) and back.kind == "ibvs" and back.meta == trace.meta
        assert list(back.columns) == list(trace.columns)
        for name, column in trace.columns.items():
            np.testing.assert_array_equal(back.columns[name], column, err_msg=name)
    loop.reset()
    assert loop.k == 0 and loop.stop_reason is None
    np.testing.assert_array_equal(loop.run().velocity_cam, trace.velocity_cam)


def test_its_params_are_declared_by_keyword(lesson) -> None:
    kinds = {p.name: (p.kind, p.live) for p in lesson.params}
    assert kinds["gain"] == ("float", True) and kinds["delay_frames"] == ("int", True)
    assert kinds["start"] == ("pose", False)
    jacobian = lesson.param("jacobian")
    assert jacobian.choice_type is not None
    assert jacobian.choice_values == ("current", "desired", "mean")
    assert jacobian.choice_from_label("desired") is JacobianAt.DESIRED


def test_its_steps_tick_when_walked_as_a_student_does(lesson) -> None:
    """Each step's set-up, then its tries, then Step presses in the runner: it ticks."""
    runs = walk_steps.walk(lesson)
    assert [run.done_at_setup for run in runs] == [False, False]
    assert [run.ticked for run in runs] == [True, True], [run.stop_reason for run in runs]
    assert runs[0].stop_reason == "converged"


def test_its_check_passes(lesson) -> None:
    (check,) = lesson.checks
    result = check.run()
    assert result.ok, result.detail
    names = {c.name for c in result.claims}
    assert names == {"K0.5-ratio", "K0.5-samples", "K2-ratio", "K2-samples"}


def _sign_flipped(command):
    """Eq (55) applied with (47)'s sign: the camera moves the wrong way (DESIGN.md)."""
    return lambda self, px, z: -command(self, px, z)


def _gain_dropped(command):
    """``u = J+ e``: the gain forgotten."""
    return lambda self, px, z: command(self, px, z) / self.settings.gain


@pytest.mark.parametrize("broken", [_sign_flipped, _gain_dropped])
def test_a_broken_law_fails_its_check(lesson, broken, monkeypatch, check_fails) -> None:
    monkeypatch.setattr(ibvs.ResolvedRateIbvs, "command", broken(ibvs.ResolvedRateIbvs.command))
    check_fails(lesson, "error-decays-as-1-minus-KT", "K0.5-ratio", "K2-ratio", "K2-samples")


class Sink:
    """Collects the runner's snapshots (called from its thread)."""

    def __init__(self):
        self.snaps, self.lock = [], threading.Lock()

    def __call__(self, snap) -> None:
        with self.lock:
            self.snaps.append(snap)

    @property
    def last(self):
        with self.lock:
            return self.snaps[-1]


def test_it_runs_in_real_time_with_live_changes_and_reset(lesson) -> None:
    sink = Sink()
    r = LessonRunner(lesson, sink=sink)
    try:
        wait_for(lambda: sink.snaps, what="the first snapshot")
        r.set_speed(4.0)
        r.play()
        wait_for(lambda: r.loop.k > 5, what="the run to start")
        r.set_param("gain", 2.0)  # live: the same run, the new gain at the next tick
        wait_for(lambda: r.loop.law.controller.settings.gain == 2.0, what="the live gain")
        wait_for(lambda: sink.last.converged, 60, "the run to converge")
        assert sink.last.revision == 1, "a live change must not restart the run"
        r.set_param("start", "0.1,0,0.9,0,0,20")  # a start param: a new run
        wait_for(lambda: sink.last.revision == 2, what="a new run")
        r.reset()
        wait_for(lambda: sink.last.revision == 3, what="the reset")
        assert r.params["start"] == "0.1,0,0.9,0,0,20" and r.params["gain"] == 2.0
        assert "‖e‖" in sink.last.status()
    finally:
        r.close()
    assert not r.alive


def test_it_runs_in_a_browser_tabs_session(lesson) -> None:
    course = Course(port=0, lessons={lesson.id: lesson})
    tab = FakeTab(course.port)
    try:
        wait_for(lambda: course.sessions, what="a session")
        (session,) = course.sessions.values()
        wait_for(lambda: session.views_shown > 0, what="the first view")
        assert set(session.inputs.handles) == {p.name for p in lesson.params}
        runner = session.runner
        session.inputs.handles["jacobian"].value = "mean"  # the dropdown sends what it shows
        session.inputs.handles["gain"].value = 2.0
        wait_for(lambda: runner.params["gain"] == 2.0, what="the gain")
        assert runner.params["jacobian"] == "mean" and runner.revision == 1
        session._set_speed("x4")
        session._run_command("Play")
        wait_for(lambda: "converged" in session.status.content, 60, "the run to converge")
        assert session.frames_sent > 0
        session._run_command("Pause")
        session._run_command("Reset")
        wait_for(lambda: "paused" in session.status.content, what="the reset")
        assert runner.revision == 2 and runner.loop.k == 0 and runner.params["gain"] == 2.0
    finally:
        tab.close()
        course.stop()
