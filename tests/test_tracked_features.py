"""Features tracked in the rendered camera image inside the servo loop (app/sim/stages/tracked.py,
app/imaging/conditions.py, app/course/runs/tracked_image.py): the image conditions, the
tracker's faults, and the observer that leaves a run that never loses a dot unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from app.course.lesson import get_lesson
from app.imaging.conditions import OCCLUDER_GREY, ImageConditions, apply_conditions

LESSON = get_lesson("5d-resolved-rate")


def test_conditions_leave_an_image_as_rendered_by_default() -> None:
    grey = np.arange(48, dtype=np.uint8).reshape(6, 8) * 5
    assert np.array_equal(apply_conditions(grey, ImageConditions()), grey)


def test_light_blur_occluder_and_noise_act_in_order() -> None:
    grey = np.full((20, 30), 100, np.uint8)
    lit = apply_conditions(grey, ImageConditions(contrast=1.5, brightness=-20.0))
    assert np.all(lit == 130)
    bar = apply_conditions(grey, ImageConditions(occluder_width_px=10, occluder_x_px=15))
    assert np.all(bar[:, 10:20] == OCCLUDER_GREY) and np.all(bar[:, :10] == 100)
    assert np.all(bar[:, 20:] == 100)
    clipped = apply_conditions(grey, ImageConditions(contrast=3.0))
    assert np.all(clipped == 255)
    noisy = ImageConditions(sensor_noise=5.0)
    a = apply_conditions(grey, noisy, np.random.default_rng(3))
    b = apply_conditions(grey, noisy, np.random.default_rng(3))
    assert np.array_equal(a, b) and 3.0 < float(a.std()) < 7.0
    with pytest.raises(ValueError, match="random generator"):
        apply_conditions(grey, noisy)


def test_a_lost_dot_stops_the_run_naming_it() -> None:
    trace = LESSON.run(robot="ideal", features="tracked", occluder_width_px=30.0,
                       occluder_x_px=380.0)  # fmt: skip
    assert trace.stop_reason.startswith("the tracker lost a dot in the image: dot 0 ")
    assert 0 < len(trace) < 30


def test_a_tracker_that_cannot_start_says_so() -> None:
    trace = LESSON.run(robot="ideal", features="tracked", occluder_width_px=40.0,
                       occluder_x_px=430.0)  # the bar on dot 2 before the first sample  # fmt: skip
    assert len(trace) == 0 and "the tracker could not start" in trace.stop_reason


def test_the_observer_changes_nothing_while_every_dot_is_measured() -> None:
    plain = LESSON.run(robot="ideal", features="tracked")
    observed = LESSON.run(robot="ideal", features="tracked", coast_samples=20)
    assert plain.stop_reason == observed.stop_reason == "converged"
    # The windows sit on the predictions instead of the last positions: the same dots, the
    # same pixels summed in another order.
    assert np.abs(plain.features_px - observed.features_px).max() < 1e-9


def test_the_camera_image_shows_what_the_tracker_saw_and_its_windows() -> None:
    loop = LESSON.build(LESSON.resolve({"robot": "ideal", "features": "tracked",
                                        "contrast": 0.5}))  # fmt: skip
    for _ in range(3):
        loop.step()
    stage = loop.extract
    image = loop.view().images[0].image_rgb
    assert image.shape == (480, 640, 3)
    x, y, w, h = stage.result.windows[0]
    grey = stage.image.astype(int)
    assert grey.max() <= int(0.5 * 255) + 1  # the contrast halved the rendered image
    ring = image[y, x + 2 : x + w - 2]  # the window's top edge is drawn (light blue)
    assert np.all(ring[:, 2] > ring[:, 0])
