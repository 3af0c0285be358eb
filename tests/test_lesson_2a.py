"""Lesson 2a-transforms: its scene is consistent and each guided step can be done."""

from __future__ import annotations

import numpy as np

from app.core import geometry as geo
from lessons.s2a_transforms import LESSON, point_coordinates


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


def _hand_rpy_deg(params) -> np.ndarray:
    """The roll, pitch, yaw of ^0x_e as the readout prints them [deg]."""
    readout = LESSON.build(params).view().readout
    shown = readout.split("roll pitch yaw [", 1)[1].split("]", 1)[0]
    return np.array([float(v) for v in shown.split()])


def test_the_start_pose_is_not_the_degenerate_one_step_4_sets_that_up() -> None:
    """Issue 12: the hand started at pitch -90 deg, where roll and yaw are not unique, before
    step 4 explains that case. It starts at pitch -60 deg now; step 4's set-up (the Panda's
    home, q7 = 45) puts it at -90, as the step's text says."""
    start = _hand_rpy_deg(LESSON.defaults())
    assert abs(abs(start[1]) - 90.0) >= 20.0, start
    step4 = LESSON.steps[3]
    assert "pitch −90°" in step4.text
    assert _hand_rpy_deg(LESSON.resolve(step4.setup))[1] == -90.0
    for step in LESSON.steps[:3]:  # the steps before it start where the lesson starts
        assert abs(abs(_hand_rpy_deg(LESSON.resolve(step.setup))[1]) - 90.0) >= 20.0
