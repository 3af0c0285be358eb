"""A real browser on the course: Debian's chromium driven by Playwright (never a downloaded one).

The page loads with its 3D canvas and the lesson panel; Play runs the loop; the gain typed
into its slider's field reaches the running controller; Reset starts a new run; the lesson
picker switches lesson; the trace downloads as CSV; a screenshot is saved. At 1400 x 900 the
camera image, the status line, the run buttons and the current step are all in the window;
space plays and pauses (not when typed into a field), the right arrow steps, and the button
under the last step opens the next lesson. State is read on the server (the course runs
in-process) and on the page, always by polling.

Without /usr/bin/chromium the test is skipped, unless VSERVO_REQUIRE_BROWSER=1 (set by
.ci/run), where a missing browser is a failure.
"""

from __future__ import annotations

import dataclasses
import os
import time

import pytest

from app.course.lesson import get_lesson
from app.ui.guide import NEXT, NEXT_LESSON
from app.ui.server import Course
from app.ui.session import RUN_BUTTONS, lesson_label
from app.ui.widgets import param_label
from tools.chromium import CHROMIUM, launch

TIMEOUT_MS = 60_000  # software WebGL is slow: generous, and every wait polls
WINDOW = {"width": 1400, "height": 900}  # [px] the window the layout is made for

if not CHROMIUM.exists():
    if os.environ.get("VSERVO_REQUIRE_BROWSER") == "1":
        raise RuntimeError(f"{CHROMIUM} is missing: .ci/run installs it with apt-get")
    pytest.skip(f"{CHROMIUM} is not installed (apt-get install chromium)", allow_module_level=True)

from playwright.sync_api import expect, sync_playwright  # noqa: E402

LESSON = get_lesson("5d-resolved-rate")
SECOND = dataclasses.replace(LESSON, id="5d-copy", title="The same lesson, for the picker")


def poll(predicate, what: str, timeout_s: float = 60.0, page=None) -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return
        if page is not None:
            page.wait_for_timeout(100)
        else:
            time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.fixture(scope="module")
def course():
    c = Course(port=0, lessons={LESSON.id: LESSON, SECOND.id: SECOND})
    yield c
    c.stop()


@pytest.fixture(scope="module")
def playwright():
    """One Playwright per module: its sync API cannot be started twice in one thread."""
    with sync_playwright() as p:
        yield p


@pytest.fixture(scope="module")
def page(playwright, course, tmp_path_factory):
    profile = tmp_path_factory.mktemp("chromium-profile")
    context = launch(playwright, profile, accept_downloads=True, viewport=WINDOW)
    page = context.pages[0] if context.pages else context.new_page()
    page.set_default_timeout(TIMEOUT_MS)
    page.goto(course.url)
    yield page
    context.close()


def session_of(course):
    poll(lambda: len(course.sessions) == 1, "the tab's session")
    return next(iter(course.sessions.values()))


def inside_window(locator) -> bool:
    """Whether ``locator``'s element is wholly inside the window, as laid out (no scrolling)."""
    box = locator.bounding_box()
    return (
        box is not None
        and box["x"] >= 0
        and box["y"] >= 0
        and box["x"] + box["width"] <= WINDOW["width"]
        and box["y"] + box["height"] <= WINDOW["height"]
    )


def test_the_course_in_a_browser(course, page, tmp_path) -> None:
    page.locator("canvas").first.wait_for(state="visible")
    page.get_by_text(f"Step 1 of {len(LESSON.steps)}", exact=False).wait_for()
    session = session_of(course)
    runner = session.runner
    poll(lambda: session.frames_sent >= 1, "the first camera image", page=page)

    # Seen together at 1400 x 900, none scrolled away: the camera image (large enough to read
    # its marks), the status line, the run buttons and the current step.
    image = page.get_by_text("camera image", exact=True).locator("xpath=following-sibling::*")
    image = image.locator("img")
    status = page.get_by_text("· sample 0 ·", exact=False)
    step = [
        page.get_by_text(text, exact=False)
        for text in (f"Step 1 of {len(LESSON.steps)}", "Try this:")
    ]
    buttons = [page.get_by_role("button", name=name, exact=True) for name in RUN_BUTTONS]
    for what in (image, status, *buttons, *step):
        assert inside_window(what), f"{what} is outside the 1400 x 900 window"
    assert image.bounding_box()["width"] >= 400, "the camera image is shrunk"

    # Space plays and pauses; the right arrow takes one sample.
    page.keyboard.press("Space")
    poll(lambda: runner.playing and runner.loop.k > 0, "space to play", page=page)
    page.keyboard.press("Space")
    poll(lambda: not runner.playing, "space to pause", page=page)
    k = runner.loop.k
    page.keyboard.press("ArrowRight")
    poll(lambda: runner.loop.k == k + 1, "the right arrow to step", page=page)
    assert not runner.playing

    # Play: the loop runs and the status line says so.
    page.get_by_role("button", name="Play").click()
    poll(lambda: runner.loop.k > k + 5, "the loop to run", page=page)
    expect(page.get_by_text("· running", exact=False)).to_be_visible()

    # The gain typed into its slider's number field reaches the running controller.
    page.get_by_role("tab", name="Parameters").click()
    row = page.get_by_text("gain [1/s]", exact=True).locator(
        "xpath=ancestor::div[.//*[@role='slider']][1]"
    )
    field = row.locator("input:not([type=hidden])")
    field.fill("2")
    field.press("Enter")
    poll(lambda: runner.loop.controller.settings.gain == 2.0, "the loop to use gain 2", page=page)
    assert runner.revision == 1, "a gain change acts on the running loop, it does not restart"

    # Reset: a new run from the start.
    page.get_by_role("button", name="Pause").click()
    page.get_by_role("button", name="Reset", exact=True).click()
    poll(lambda: runner.revision == 2 and runner.loop.k == 0, "the reset", page=page)
    expect(page.get_by_text("sample 0 ·", exact=False)).to_be_visible()

    # The trace downloads as CSV.
    page.get_by_role("button", name="Step").click()
    poll(lambda: runner.loop.k == 1, "one step", page=page)
    with page.expect_download() as download:
        page.get_by_role("button", name="Download trace (.csv)").click()
    saved = tmp_path / "trace.csv"
    download.value.save_as(saved)
    rows = [line for line in saved.read_text().splitlines() if not line.startswith("#")]
    assert rows[0].startswith("t,") and len(rows) == 2

    # A space typed into a text field is text, not Play (the keys count what reached us).
    start = page.get_by_text(param_label(LESSON.param("start")), exact=True)
    start = start.locator("xpath=ancestor::div[.//input][1]").locator("input").first
    start.click()
    start.press("End")
    start.press("Space")
    start.evaluate("element => element.blur()")
    page.keyboard.press("ArrowRight")
    poll(lambda: session.keys.pressed["arrowright"] == 2, "the right arrow, again", page=page)
    assert session.keys.pressed["space"] == 2, "the space typed into a field toggled the run"
    assert not runner.playing

    page.get_by_role("tab", name="Guide").click()
    page.screenshot(path=str(tmp_path / "course.png"))
    assert (tmp_path / "course.png").stat().st_size > 50_000

    # Under the last step a button opens the next lesson: a new runner and a new panel, and
    # the old lesson's figure column is gone.
    for index in range(1, len(LESSON.steps)):
        page.get_by_role("button", name=NEXT).click()
        poll(lambda i=index: session.guide.index == i, f"step {index + 1}", page=page)
    next_lesson = NEXT_LESSON.format(section=SECOND.section, title=SECOND.title)
    page.get_by_role("button", name=next_lesson).click()
    poll(lambda: session.lesson.id == SECOND.id, "the next lesson", page=page)
    expect(page.get_by_text(SECOND.title, exact=False).first).to_be_visible()
    expect(page.get_by_text(f"Step 1 of {len(LESSON.steps)}", exact=False)).to_be_visible()
    expect(page.get_by_text("camera image", exact=True)).to_have_count(1)
    assert not runner.alive and session.runner.alive

    # The picker switches lesson: back to the first.
    second = session.runner
    page.get_by_text("Lesson", exact=True).locator("xpath=ancestor::div[.//input][1]").locator(
        "input"
    ).first.click()
    page.get_by_role("option", name=lesson_label(LESSON)).click()
    poll(lambda: session.lesson.id == LESSON.id, "the lesson switch", page=page)
    expect(page.get_by_text(LESSON.title, exact=False).first).to_be_visible()
    assert not second.alive and session.runner.alive
    page.screenshot(path=str(tmp_path / "switched.png"))
    print(f"screenshots in {tmp_path}")


def test_every_lesson_opens_in_the_browser(playwright, tmp_path_factory) -> None:
    """The real catalogue: each lesson is picked, shows its title and first step, and draws."""
    from app.course.lesson import all_lessons

    lessons = all_lessons()
    course = Course(port=0, lessons=lessons)
    shots = tmp_path_factory.mktemp("lessons")
    context = launch(playwright, tmp_path_factory.mktemp("chromium-profile-lessons"))
    try:
        page = context.pages[0] if context.pages else context.new_page()
        page.set_default_timeout(TIMEOUT_MS)
        page.goto(course.url)
        page.get_by_text("Step 1 of", exact=False).wait_for()
        session = session_of(course)
        picker = page.get_by_text("Lesson", exact=True).locator("xpath=ancestor::div[.//input][1]")
        for lesson in lessons.values():
            if session.lesson.id != lesson.id:
                picker.locator("input").first.click()
                page.get_by_role("option", name=lesson_label(lesson)).click()
            poll(lambda lid=lesson.id: session.lesson.id == lid, lesson.id, page=page)
            expect(page.get_by_text(lesson.title, exact=False).first).to_be_visible()
            first_step = page.get_by_text(f"Step 1 of {len(lesson.steps)}", exact=False)
            expect(first_step).to_be_visible()
            poll(lambda: session.views_shown > 0, f"a view of {lesson.id}", page=page)
            page.screenshot(path=str(shots / f"{lesson.id}.png"))  # as far as WebGL has drawn
    finally:
        context.close()
        course.stop()
    taken = sorted(path.stem for path in shots.glob("*.png"))
    assert taken == sorted(lessons), f"screenshots of {taken}, lessons {sorted(lessons)}"
    print(f"lesson screenshots in {shots}")
