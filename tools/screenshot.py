"""Take the README's screenshot (assets/course.png) in headless Debian chromium.

Starts the course in-process, plays the first lesson for a few seconds at x1, pauses with
the dots half-way to their rings, opens the Plots tab and saves the page. Run it with
``.venv/bin/python -m tools.screenshot [OUT.png]``; it needs /usr/bin/chromium.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from playwright.sync_api import sync_playwright

from app.ui.server import Course
from tools.chromium import launch

PLAY_SECONDS = 3.0  # [s] simulated time played before the picture (at x1, wall = simulated)


def main(out: str = "assets/course.png") -> Path:
    course = Course(port=0, lesson_id="5d-resolved-rate")
    try:
        with sync_playwright() as p:
            context = launch(p, tempfile.mkdtemp(), viewport={"width": 1500, "height": 920})
            page = context.pages[0] if context.pages else context.new_page()
            page.set_default_timeout(60_000)
            page.goto(course.url)
            page.get_by_text("Step 1 of", exact=False).wait_for()
            page.wait_for_timeout(3000)  # meshes and first frames
            session = next(iter(course.sessions.values()))
            runner = session.runner
            runner.play()  # driven on the server: clicks in software WebGL lag by seconds
            end = time.monotonic() + 30
            while runner.loop.t < PLAY_SECONDS and time.monotonic() < end:
                time.sleep(0.005)
            runner.pause()
            page.get_by_role("tab", name="Plots").click()
            page.locator(".mantine-Notification-root button").first.click()  # the WebGL notice
            page.wait_for_timeout(4000)  # let software WebGL draw the paused scene
            path = Path(out)
            path.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(path))
            context.close()
    finally:
        course.stop()
    return path


if __name__ == "__main__":
    print(main(*sys.argv[1:]))
