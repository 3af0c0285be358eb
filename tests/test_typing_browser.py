"""Typing into the Parameters tab in a real browser (Debian's chromium, Playwright): a number
typed into a slider's box is read whole once the typing stops, used or refused with the value
in use before the typing kept and shown; letters in a text field say "not a number, kept X".

Keys are pressed 150 ms apart, as a student types; software WebGL starves this browser (its
keystrokes have reached the server up to 3 s apart on a busy machine), so the typing pause is
longer here than the course's :data:`~app.ui.param_inputs.TYPING_PAUSE`.
"""

from __future__ import annotations

import os
import time

import pytest

from app.course.lesson import get_lesson
from app.ui import param_inputs
from app.ui.server import Course
from tools.chromium import CHROMIUM, launch

TIMEOUT_MS = 60_000
KEY_DELAY_MS = 150  # between two keystrokes
PAUSE = 4.0  # [s] the typing pause here (see the module docstring)

if not CHROMIUM.exists():
    if os.environ.get("VSERVO_REQUIRE_BROWSER") == "1":
        raise RuntimeError(f"{CHROMIUM} is missing: .ci/run installs it with apt-get")
    pytest.skip(f"{CHROMIUM} is not installed (apt-get install chromium)", allow_module_level=True)

from playwright.sync_api import expect, sync_playwright  # noqa: E402


def poll(predicate, what: str, page, timeout_s: float = 60.0) -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return
        page.wait_for_timeout(100)
    raise AssertionError(f"timed out waiting for {what}")


def slider_box(page, label: str):
    row = page.get_by_text(label, exact=True).locator(
        "xpath=ancestor::div[.//*[@role='slider']][1]"
    )
    return row.locator("input:not([type=hidden])")


def type_into(field, text: str) -> None:
    field.click()
    field.press("Control+a")
    field.press_sequentially(text, delay=KEY_DELAY_MS)


def test_typing_into_a_slider_box_and_a_text_field(monkeypatch, tmp_path) -> None:
    monkeypatch.setattr(param_inputs, "TYPING_PAUSE", PAUSE)
    lessons = {lid: get_lesson(lid) for lid in ("2a-transforms", "5d-resolved-rate")}
    course = Course(port=0, lessons=lessons, lesson_id="2a-transforms")
    try:
        with sync_playwright() as p:
            context = launch(p, tmp_path / "profile")
            try:
                page = context.pages[0] if context.pages else context.new_page()
                page.set_default_timeout(TIMEOUT_MS)
                page.goto(course.url)
                page.get_by_text("Step 1 of", exact=False).wait_for()
                poll(lambda: len(course.sessions) == 1, "the tab's session", page)
                session = next(iter(course.sessions.values()))
                page.get_by_role("tab", name="Parameters").click()

                # 2a q1, range -166 to 166: "200" is refused whole, and 0 (in use before the
                # typing) is kept, not its prefix 20; the box shows 0; said twice.
                said = "q1: 200 is out of range -166 to 166 deg; kept 0"
                type_into(slider_box(page, "q1 [deg]"), "200")
                poll(lambda: session.inputs.notice == said, "the refusal of 200", page)
                assert session.runner.latest("q1") == 0.0
                expect(slider_box(page, "q1 [deg]")).to_have_value("0")
                expect(page.get_by_text(said, exact=False)).to_have_count(2)  # input, status
                page.screenshot(path=str(tmp_path / "q1-refused.png"))

                # 5d gain: "1.5" is used whole; no warning is left.
                session.open("5d-resolved-rate")
                poll(lambda: session.lesson.id == "5d-resolved-rate", "lesson 5d", page)
                # The old lesson's panel is hidden, then removed (app.ui.retire): click the new
                # lesson's Parameters tab, not the old one that may still be on the page.
                page.get_by_text(
                    f"Step 1 of {len(lessons['5d-resolved-rate'].steps)}", exact=False
                ).wait_for()
                expect(page.get_by_role("tab", name="Parameters")).to_have_count(1)
                page.get_by_role("tab", name="Parameters").click()
                type_into(slider_box(page, "gain [1/s]"), "1.5")
                poll(lambda: session.runner.params["gain"] == 1.5, "gain 1.5", page)
                assert session.inputs.notice == ""
                expect(slider_box(page, "gain [1/s]")).to_have_value("1.5")

                # A text field with letters: not a number, the value in use is shown.
                field = (
                    page.get_by_text("tolerance_px [px]", exact=True)
                    .locator("xpath=ancestor::div[.//input][1]")
                    .locator("input")
                    .first
                )
                said = "tolerance_px: 'abc' is not a number; kept 0.5"
                type_into(field, "abc")
                poll(lambda: session.inputs.notice == said, "the refusal of abc", page)
                expect(field).to_have_value("0.5")
                expect(page.get_by_text(said, exact=False)).to_have_count(2)
                assert session.runner.params["tolerance_px"] == 0.5
                page.screenshot(path=str(tmp_path / "abc-refused.png"))
            finally:
                context.close()
    finally:
        course.stop()
    print(f"screenshots in {tmp_path}")
