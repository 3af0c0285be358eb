"""Take the README's screenshot (assets/course.png), or one of any lesson, in headless chromium.

Starts the course in-process at a 1400 x 900 window (the size the layout is made for), plays
the lesson for a few seconds of simulated time at x1 (a lesson that runs in time), pauses with
the dots half-way to their rings, opens a tab if asked and saves the page. Run it with
``.venv/bin/python -m tools.screenshot [OUT.png] [--lesson ID] [--set KEY=VALUE ...] [--tab NAME]
[--play SECONDS]`` (``--set`` as ``vservo serve --lesson ID --set``); it needs /usr/bin/chromium.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from playwright.sync_api import sync_playwright

from app.ui.server import Course
from tools.chromium import launch

WINDOW = {"width": 1400, "height": 900}  # [px] the browser window the layout is made for
PLAY_SECONDS = 3.0  # [s] simulated time played before the picture (at x1, wall = simulated)


def main(
    out: str = "assets/course.png",
    lesson_id: str = "5d-resolved-rate",
    tab: str | None = None,
    play_s: float = PLAY_SECONDS,
    values: dict | None = None,
) -> Path:
    course = Course(port=0, lesson_id=lesson_id, values=values)
    try:
        with sync_playwright() as p:
            context = launch(p, tempfile.mkdtemp(), viewport=WINDOW)
            page = context.pages[0] if context.pages else context.new_page()
            page.set_default_timeout(60_000)
            page.goto(course.url)
            page.get_by_text("Step 1 of", exact=False).wait_for()
            page.wait_for_timeout(3000)  # meshes and first frames
            session = next(iter(course.sessions.values()))
            runner = session.runner
            if play_s > 0 and getattr(runner.loop, "animated", True):
                runner.play()  # driven on the server: clicks in software WebGL lag by seconds
                end = time.monotonic() + 30
                while runner.loop.t < play_s and time.monotonic() < end:
                    time.sleep(0.005)
                runner.pause()
            if tab:
                page.get_by_role("tab", name=tab).click()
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
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", nargs="?", default="assets/course.png")
    parser.add_argument("--lesson", default="5d-resolved-rate", help="the lesson id")
    parser.add_argument("--tab", help="a tab of the main panel to open (Parameters, Course, ...)")
    parser.add_argument("--play", type=float, default=PLAY_SECONDS, help="simulated seconds")
    parser.add_argument("--set", dest="settings", action="append", default=[],
                        metavar="KEY=VALUE", help="a parameter the tab opens with")  # fmt: skip
    args = parser.parse_args()
    values = None
    if args.settings:
        from app.cli import _lesson, _parse_settings

        values = _parse_settings(_lesson(args.lesson), args.settings)
    print(main(args.out, args.lesson, args.tab, args.play, values))
