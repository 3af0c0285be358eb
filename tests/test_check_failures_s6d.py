"""The checks of lesson 6d can fail: each is fed a plausible bug in what it relies on and must
fail, naming the sub-claim that breaks (the fixture ``check_fails`` of tests/conftest.py)."""

from __future__ import annotations

import numpy as np

from app.course.lesson import get_lesson
from app.course.runs import opening
from app.tracking import blobs, edges, opening_methods
from app.tracking.observer import Observer

LESSON = get_lesson("6d-choosing-a-tracker")


def test_steady_fails_on_biased_moments(monkeypatch, check_fails) -> None:
    """First moments taken a fifth of a pixel off (an off-by-0.2 pixel-centre convention)."""
    moments = blobs.moments_centroid

    def biased(weights):
        c, m00, second = moments(weights)
        return c + 0.2, m00, second

    monkeypatch.setattr(blobs, "moments_centroid", biased)
    check_fails(LESSON, "steady-regime", "moments-max-px")


def test_steady_fails_when_the_box_is_the_centre(monkeypatch, check_fails) -> None:
    """Method 3 started on the opening's centre: it would then find the centre."""
    monkeypatch.setattr(opening, "SELECTION_DIRECTION", np.zeros(2))
    check_fails(LESSON, "steady-regime", "ssd-first-image-is-the-box-not-the-centre-px")


def test_light_fails_without_normalisation(monkeypatch, check_fails) -> None:
    """Method 2 without its brightness and contrast normalisation."""
    settings = opening_methods.SsdSettings
    monkeypatch.setattr(opening_methods, "SsdSettings",
                        lambda **kw: settings(**{**kw, "normalise": "none"}))  # fmt: skip
    check_fails(LESSON, "light-changes", "ssd-normalised-held")


def test_background_fails_without_sub_pixel_edges(monkeypatch, check_fails) -> None:
    """Method 4's edge windows with their peaks at whole pixels (no parabola, VI-A)."""
    peaks = edges._peaks
    monkeypatch.setattr(
        edges, "_peaks", lambda rows, zero: [(round(p), v) for p, v in peaks(rows, zero)]
    )
    check_fails(LESSON, "background-changes", "edges-ellipse-max-px")


def _gives_up_at_once(monkeypatch) -> None:
    """An observer that ignores its max_coast: it gives up at the first frame unseen."""
    missed = Observer._missed

    def at_once(self, why):
        self.max_coast = 0
        return missed(self, why)

    monkeypatch.setattr(Observer, "_missed", at_once)


def test_observer_fails_when_it_does_not_coast(monkeypatch, check_fails) -> None:
    _gives_up_at_once(monkeypatch)
    check_fails(LESSON, "observer-through-occlusion", "with-observer-held")


def test_servo_occlusion_fails_when_the_observer_does_not_coast(monkeypatch, check_fails) -> None:
    _gives_up_at_once(monkeypatch)
    check_fails(LESSON, "servo-through-occlusion", "with-observer-converges")
