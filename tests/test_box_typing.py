"""Telling a slider's moves from typing in its box, on the sequences measured in chromium
(viser 1.1.1): typing "200" sends 2, 20, 200; "1e3" sends 1, 13; leaving a box that holds 200
in -166..166 sends 166; a drag sends the grid values it passes."""

from __future__ import annotations

import pytest

from app.ui.box_typing import BoxTyping, Heard, box_text

PAUSE = 1.0  # [s]


def q1() -> BoxTyping:
    return BoxTyping(-166, 166, 1, PAUSE)  # 2a's first joint [deg]


def gain() -> BoxTyping:
    return BoxTyping(0, 10, 0.05, PAUSE)  # 5d's gain [1/s]


def hear_all(box: BoxTyping, values, in_use, gap: float = 0.2):
    """What each of ``values``, sent ``gap`` s apart while the loop uses ``in_use``, is."""
    return [box.hear(v, i * gap, in_use) for i, v in enumerate(values)]


@pytest.mark.parametrize(
    ("number", "text"),
    [(20.0, "20"), (1.5, "1.5"), (1.55, "1.55"), (0.1 + 0.2, "0.3"), (-0.0, "-0"), (-3, "-3")],
)
def test_a_number_reads_as_its_box_shows_it(number, text) -> None:
    assert box_text(number) == text


def test_typing_200_uses_the_first_keystroke_and_holds_the_rest_keeping_the_start() -> None:
    heard = hear_all(q1(), [2, 20, 200], in_use=0.0)
    assert [h for h, _ in heard] == [Heard.MOVED, Heard.TYPED, Heard.TYPED]
    assert [a.before for _, a in heard] == [0.0, 0.0, 0.0], "a refusal keeps 0, not 20"


def test_a_number_the_track_cannot_send_is_typed() -> None:
    assert q1().hear(12.5, 0.0, 0.0)[0] is Heard.TYPED  # off the 1-degree grid
    assert q1().hear(-200, 0.0, 0.0)[0] is Heard.TYPED  # out of range
    assert gain().hear(1.57, 0.0, 0.5)[0] is Heard.TYPED
    assert gain().hear(10.0, 0.0, 0.5)[0] is Heard.MOVED  # the range's end is on the track


def test_1e3_arrives_as_13_and_is_held_as_typed() -> None:
    heard = hear_all(gain(), [1, 13], in_use=0.5)
    assert [h for h, _ in heard] == [Heard.MOVED, Heard.TYPED] and heard[1][1].before == 0.5


def test_a_deleted_digit_is_a_keystroke() -> None:
    heard = hear_all(q1(), [2, 20, 200, 20, 2], in_use=7.0)
    assert [h for h, _ in heard] == [Heard.MOVED] + [Heard.TYPED] * 4
    assert {a.before for _, a in heard} == {7.0}


def test_leaving_the_box_sends_the_clamp_which_reads_what_was_typed() -> None:
    box = q1()
    hear_all(box, [2, 20, 200], in_use=0.0)
    heard, arrival = box.hear(166, 0.5, 2.0)  # Mantine clamps 200 as the box loses focus
    assert heard is Heard.LEFT and arrival.value == 200 and arrival.before == 0.0
    # Just after the typing was read and put back (the clamp may still come): the same.
    assert box.hear(166, 0.4 + 1.5 * PAUSE, 0.0)[0] is Heard.LEFT
    # Long after, 166 is the track's end reached by a drag.
    assert box.hear(166, 0.4 + 3 * PAUSE, 0.0)[0] is Heard.MOVED
    below = q1()
    hear_all(below, [-9, -99, -999], in_use=0.0)
    assert below.hear(-166, 0.5, -9.0)[0] is Heard.LEFT
    assert below.hear(166, 0.6, -9.0)[0] is not Heard.LEFT, "the other end is no clamp"


def test_a_slow_typist_starts_a_typing_at_each_pause() -> None:
    """Keystrokes more than a pause apart: each one before is read (and used) on its own."""
    box = q1()
    assert box.hear(2, 0.0, 0.0)[0] is Heard.MOVED
    assert box.hear(20, 1.5 * PAUSE, 2.0)[0] is Heard.MOVED
    heard, arrival = box.hear(200, 3 * PAUSE, 20.0)
    assert heard is Heard.TYPED and arrival.before == 20.0, "20 was in use: kept 20"


def test_a_drag_is_used_at_once_but_for_a_second_sample_that_extends_the_first() -> None:
    """Drag samples come one after the other: 1.05 after 1 is a move there, though it would
    be a keystroke after a number that came on its own (the drag's first sample)."""
    heard = hear_all(q1(), range(0, 40), in_use=0.0, gap=0.05)
    assert all(h is Heard.MOVED for h, _ in heard)
    drag = [round(0.35 + 0.05 * k, 2) for k in range(34)]  # to 2.0: 0.45, 1.05... extend
    heard = hear_all(gain(), drag, in_use=0.5, gap=0.05)
    assert all(h is Heard.MOVED for h, _ in heard)
    heard = hear_all(gain(), [0.5, 0.55, 0.6, 0.65], in_use=0.3, gap=0.05)
    assert [h for h, _ in heard] == [Heard.MOVED, Heard.TYPED, Heard.MOVED, Heard.MOVED]


def test_typing_1_55_holds_each_keystroke_after_the_first() -> None:
    heard = hear_all(gain(), [1, 1.5, 1.55], in_use=0.5)
    assert [h for h, _ in heard] == [Heard.MOVED, Heard.TYPED, Heard.TYPED]


def test_a_new_number_after_typing_is_used_and_a_refusal_still_keeps_the_start() -> None:
    """Select all and type again: the first keystroke of the new number is used at once."""
    box = gain()
    hear_all(box, [1, 12], in_use=0.5)  # 12: held (out of range)
    heard, arrival = box.hear(3, 0.5, 1.0)
    assert heard is Heard.MOVED and arrival.before == 0.5
    heard, arrival = box.hear(30, 0.7, 3.0)
    assert heard is Heard.TYPED and arrival.before == 0.5


def test_forget_ends_the_typing() -> None:
    """After the runner set the value itself, the next number is no keystroke of before."""
    box = q1()
    box.hear(2, 0.0, 0.0)
    box.forget()
    assert box.hear(20, 0.1, 5.0) == (Heard.MOVED, box._last) and box._last.before == 5.0
