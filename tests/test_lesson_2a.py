"""Lesson 2a-transforms: its scene is consistent and each guided step can be done."""

from __future__ import annotations

import numpy as np
import pytest

from app.core import geometry as geo
from lessons.s2a_transforms import LESSON, point_coordinates

# What each step's "try this" asks, as parameter changes (in order).
TRY_THIS = [
    {"q1": 30.0},
    {"P_x": 0.12},
    {"q4": -120.0, "q6": 160.0},
    {"target_pitch": 90.0, "target_roll": -60.0, "target_yaw": -60.0},
    {"target_x": 2.0},
]


@pytest.mark.parametrize("index", range(len(LESSON.steps)))
def test_each_step_is_done_by_its_try_this(index) -> None:
    step = LESSON.steps[index]
    params = LESSON.defaults()
    loop = LESSON.build(params)
    assert not step.done(loop, params), "a step must not be done before the student acts"
    params = LESSON.resolve({**params, **TRY_THIS[index]})
    LESSON.configure(loop, params)
    assert step.done(loop, params)


def test_at_pitch_90_equal_raises_of_roll_and_yaw_leave_the_target_still() -> None:
    """Step 4's claim, on the lesson's own target pose."""
    base = LESSON.resolve({"target_pitch": 90.0})
    turned = LESSON.resolve({"target_pitch": 90.0, "target_roll": -60.0, "target_yaw": -60.0})
    a, b = LESSON.build(base), LESSON.build(turned)
    np.testing.assert_allclose(point_coordinates(a)["0"], point_coordinates(b)["0"], atol=1e-12)


def test_moving_P_along_t_x_changes_its_target_coordinates_by_as_much() -> None:
    loop = LESSON.build(LESSON.defaults())
    before = point_coordinates(loop)
    LESSON.configure(loop, LESSON.resolve({"P_x": 0.15}))
    after = point_coordinates(loop)
    np.testing.assert_allclose(after["t"] - before["t"], [0.10, 0.0, 0.0], atol=1e-12)
    T_0_t = geo.make_pose(geo.rpy_to_rotation(*np.radians([-90.0, 0.0, -90.0])), [1.15, 0, 0.85])
    np.testing.assert_allclose(after["0"] - before["0"], T_0_t[:3, 0] * 0.10, atol=1e-12)


def test_the_view_shows_the_four_frames_P_and_the_camera_image() -> None:
    view = LESSON.build(LESSON.defaults()).view()
    assert {f.label for f in view.frames} == {"0", "e", "c", "t"}
    assert view.points[0].points_world.shape == (1, 3)
    assert view.arrows[0].starts_world.shape == (4, 3)
    assert view.images[0].image_rgb.shape == (480, 640, 3)
    assert view.arm_q is not None and view.arm_q.shape == (7,)
    assert "(7)-(8)" in view.readout and "coordinates of P" in view.readout
