"""The course map's content, the ticks a tab keeps across lessons, the next lesson, and the
width of the figure column: pure functions, no server."""

from __future__ import annotations

import dataclasses
import re

import pytest

from app.course.lesson import all_lessons, get_lesson
from app.ui.course_map import (
    PARTS,
    StepsDone,
    course_map_markdown,
    next_lesson_id,
    part_of,
    step_marks,
)
from app.ui.layout import (
    FIGURE_COLUMN_MAX,
    FIGURE_COLUMN_MIN,
    FIGURE_HEIGHT,
    IMAGE_CHROME,
    figure_column_width,
)
from app.ui.text import escape

LESSONS = all_lessons()
CAMERA = (480, 640, 3)  # a camera image's array shape
ROMAN = ("I", "II", "III", "IV", "V", "VI", "VII", "VIII")


def test_the_map_lists_every_lesson_under_its_part_in_catalogue_order() -> None:
    md = course_map_markdown(LESSONS, "5d-resolved-rate", {})
    headers = re.findall(r"^\*\*([IVX]+)\. (.+)\*\*$", md, flags=re.M)
    assert [numeral for numeral, _ in headers] == sorted(
        {lesson.section.split("-")[0] for lesson in LESSONS.values()}, key=ROMAN.index
    )
    assert all(name == escape(PARTS[numeral]) for numeral, name in headers)
    under: dict[str, str] = {}  # the lesson line -> the part it is listed under
    part = None
    for line in md.splitlines():
        header = re.match(r"^\*\*([IVX]+)\. ", line)
        if header:
            part = header.group(1)
        elif line.startswith("- "):
            under[line] = part
    assert len(under) == len(LESSONS)
    for line, lesson in zip(under, LESSONS.values(), strict=True):  # in the catalogue's order
        assert line.startswith(f"- {escape(lesson.section)} · *{escape(lesson.title)}* · ")
        assert line.endswith(f"<small>{escape(lesson.summary)}</small>")
        assert under[line] == part_of(lesson.section)
    (here,) = [line for line in under if "you are here" in line]
    assert escape(get_lesson("5d-resolved-rate").title) in here


def test_the_map_shows_the_steps_done_in_this_tab() -> None:
    lesson = get_lesson("5d-resolved-rate")
    ticks = (True, False, True) + (False,) * (len(lesson.steps) - 3)
    md = course_map_markdown(LESSONS, "2a-transforms", {lesson.id: ticks})
    line = next(li for li in md.splitlines() if escape(lesson.title) in li)
    assert f"✓○✓{'○' * (len(lesson.steps) - 3)} 2 of {len(lesson.steps)} done" in line
    other = get_lesson("5f-ibvs-vs-pbvs")
    line = next(li for li in md.splitlines() if escape(other.title) in li)
    assert f"{len(other.steps)} steps" in line and "done" not in line, "a lesson not opened"
    assert md.startswith(f"This tab: 2 steps done in 1 of {len(LESSONS)} lessons.")


def test_a_step_to_read_is_marked_apart() -> None:
    lesson = get_lesson("2c-projection")  # one step without a condition (read and go on)
    marks = step_marks(lesson, (False,) * len(lesson.steps))
    reads = [i for i, step in enumerate(lesson.steps) if step.done is None]
    assert reads and [i for i, m in enumerate(marks) if m == "·"] == reads
    md = course_map_markdown(LESSONS, lesson.id, {lesson.id: (False,) * len(lesson.steps)})
    assert f"0 of {len(lesson.steps) - len(reads)} done" in md


def test_user_text_in_a_lesson_reaches_the_map_escaped() -> None:
    lesson = get_lesson("5d-resolved-rate")
    hostile = dataclasses.replace(lesson, title="<img src=x onerror=alert(1)>", summary="**x**")
    md = course_map_markdown({lesson.id: hostile}, lesson.id, {})
    assert "<img" not in md and "&lt;img" in md and "\\*\\*x\\*\\*" in md


def test_ticks_stay_across_lesson_switches() -> None:
    """A new runner starts with no ticks: what the tab earned before stays."""
    steps = StepsDone()
    assert steps.of("5d") is None
    assert steps.merge("5d", (True, False, False)) == (True, False, False)
    assert steps.merge("2a", (False, True)) == (False, True)
    assert steps.merge("5d", (False, False, False)) == (True, False, False), "a new runner"
    assert steps.merge("5d", (False, False, True)) == (True, False, True)
    assert steps.as_dict() == {"5d": (True, False, True), "2a": (False, True)}
    with pytest.raises(ValueError):
        steps.merge("5d", (True,))  # another lesson's ticks: a bug, not silently cut


def test_the_next_lesson_is_the_next_in_the_catalogue() -> None:
    ids = list(LESSONS)
    assert next_lesson_id(LESSONS, ids[0]) == ids[1]
    assert next_lesson_id(LESSONS, "5d-resolved-rate") == "5e-stereo-point"
    assert next_lesson_id(LESSONS, ids[-1]) is None


@pytest.mark.parametrize(
    ("section", "numeral"), [("II-A", "II"), ("III", "III"), ("V-A, V-B", "V"), ("V-E-2", "V")]
)
def test_part_of_a_section(section, numeral) -> None:
    assert part_of(section) == numeral


def test_the_figure_column_is_as_wide_as_its_images_fit() -> None:
    pad, caption = IMAGE_CHROME
    assert figure_column_width([CAMERA]) == FIGURE_COLUMN_MAX, "one camera image: the widest"
    assert figure_column_width([CAMERA] * 2) == FIGURE_COLUMN_MAX  # two stacked still fit
    three = figure_column_width([CAMERA] * 3)
    assert FIGURE_COLUMN_MIN < three < FIGURE_COLUMN_MAX
    stacked = 3 * ((three - pad) * 0.75 + caption)
    assert stacked == pytest.approx(FIGURE_HEIGHT, abs=3), "three stacked fill the height"
    assert figure_column_width([CAMERA] * 4) == FIGURE_COLUMN_MIN, "four: the column scrolls"
    assert figure_column_width([(300, 400, 3)]) == 400 + pad, "no wider than its pixels"
    assert figure_column_width([(100, 200, 3)]) == FIGURE_COLUMN_MIN
    assert figure_column_width([]) == FIGURE_COLUMN_MIN, "a readout only"


def test_a_viewpoint_moves_back_along_its_line_of_sight_for_the_narrow_3d_view() -> None:
    import numpy as np

    from app.ui.layout import VIEW_PULLBACK, framed_between_columns

    eye, target = (0.15, -1.75, 1.3), (0.75, 0.05, 0.6)
    far, same = framed_between_columns(eye, target)
    assert same == target
    near_gap, far_gap = np.subtract(eye, target), np.subtract(far, target)
    assert np.allclose(far_gap, VIEW_PULLBACK * near_gap)  # same direction, farther
