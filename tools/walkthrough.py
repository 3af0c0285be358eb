"""Walk a lesson's guided steps in headless chromium and take a screenshot of each.

For each step, as a student following the guide would: open the step, press "Set up this step"
(when it has one), set the values its "try this" asks for (``Step.tries``), play at x4 until
the step ticks or the run stops, pause, and save the page at 1400 x 900. It prints one line per
step: ticked or not, the run's time and stop reason, the screenshot. Run it with
``.venv/bin/python -m tools.walkthrough LESSON_ID [OUT_DIR]``; it needs /usr/bin/chromium.
The session is driven on the server (clicks in software WebGL lag by seconds).
"""

from __future__ import annotations

import contextlib
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

from playwright.sync_api import Error as PlaywrightError
from playwright.sync_api import sync_playwright

from app.ui.guide import NEXT
from app.ui.server import Course
from tools.chromium import launch

SPEED = 4.0  # multiple of real time the runs are played at
RUN_TIMEOUT = 120.0  # [s] of wall time a step's run may take
SETTLE_MS = 2500  # [ms] for software WebGL to draw the paused scene


def _wait(condition, timeout: float = 30.0) -> None:
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            raise TimeoutError("the runner did not take the step's values")
        time.sleep(0.02)


def _set_up_and_try(session, index: int) -> None:
    """Press step ``index``'s "Set up this step" (when it has one), then set its tries."""
    runner, step = session.runner, session.lesson.steps[index]
    if step.setup is not None:
        revision = runner.revision
        session._set_up_step(index)
        _wait(lambda: runner.revision > revision)  # first: a set-up resets values handed over
    tried = {n: session.lesson.param(n).validate(v) for n, v in (step.tries or {}).items()}
    for name, value in tried.items():
        runner.set_param(name, value)
    _wait(lambda: all(runner.params[n] == v for n, v in tried.items()))


def walk(lesson_id: str, out: Path) -> list[str]:
    """Walk ``lesson_id``; screenshots in ``out``; one report line per step."""
    out.mkdir(parents=True, exist_ok=True)
    course = Course(port=0, lesson_id=lesson_id)
    lines = []
    try:
        with sync_playwright() as p:
            context = launch(p, tempfile.mkdtemp(), viewport={"width": 1400, "height": 900})
            page = context.pages[0] if context.pages else context.new_page()
            page.set_default_timeout(90_000)
            page.goto(course.url)
            page.get_by_text("Step 1 of", exact=False).wait_for()
            for button in page.locator(".mantine-Notification-root button").all():
                with contextlib.suppress(PlaywrightError):
                    button.click(timeout=2000)  # the software-WebGL notice
            session = next(iter(course.sessions.values()))
            for i, step in enumerate(session.lesson.steps):
                if i:
                    session.guide._clicked(SimpleNamespace(target=SimpleNamespace(value=NEXT)))
                page.get_by_text(f"Step {i + 1} of", exact=False).wait_for()
                runner = session.runner
                _set_up_and_try(session, i)
                end = time.monotonic() + RUN_TIMEOUT
                if getattr(runner.loop, "animated", True):
                    runner.set_speed(SPEED)
                    runner.play()
                while time.monotonic() < end and not (runner.steps_done[i] or runner.loop.stopped):
                    time.sleep(0.1)
                runner.pause()
                page.wait_for_timeout(SETTLE_MS)
                shot = out / f"step{i + 1:02d}.png"
                page.screenshot(path=str(shot))
                lines.append(
                    f"step {i + 1} {step.title!r}: ticked={runner.steps_done[i]} "
                    f"t={runner.loop.t:.2f} s stop={runner.loop.stop_reason!r} -> {shot}"
                )
                print(lines[-1], flush=True)
            context.close()
    finally:
        course.stop()
    return lines


if __name__ == "__main__":  # guarded: a lesson's sweep starts worker processes
    if any(arg in ("-h", "--help") for arg in sys.argv[1:]):
        sys.exit(__doc__)
    lesson = sys.argv[1] if len(sys.argv) > 1 else "5d-resolved-rate"
    walk(lesson, Path(sys.argv[2] if len(sys.argv) > 2 else f"walkthrough/{lesson}"))
