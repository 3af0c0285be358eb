"""Lesson 5e-stereo-point: each guided step can be done, and the stacked law is what (56) says."""

from __future__ import annotations

import numpy as np
import pytest

from app.core import geometry as geo
from app.course.lesson import ParamError
from app.sim.stereo_point_loop import control, epipolar_residual, image_points, stacked_jacobian
from lessons.s5e1_stereo_point import FEATURE_ROWS, LESSON, START, Features, make_rig

TRY_THIS = [  # what each step asks, then how many samples to play
    ({"features": "all 4"}, 300),
    ({"goal_z": 0.5}, 20),
    ({"features": "drop one v"}, 300),
]


@pytest.mark.parametrize("index", range(len(LESSON.steps)))
def test_each_step_is_done_by_its_try_this(index, follow_try_this) -> None:
    before, after, loop = follow_try_this(LESSON, index, *TRY_THIS[index])
    assert not before, "done before the student acts"
    assert after, f"not done after {loop.k} samples: {loop.stop_reason}"


def test_the_goal_sits_on_the_epipolar_line_of_camera_1() -> None:
    """Step 2's claim: the moved goal's pair satisfies x2^T E x1 = 0."""
    loop = LESSON.build(LESSON.resolve({"goal_z": 0.5}))
    servo = loop.state["servo"]
    assert abs(epipolar_residual(servo.rig, servo.f_goal)) < 1e-12


def test_full_screw_law_moves_the_point_as_the_translation_law() -> None:
    """J6 = J3 A(P) (14): the point velocity A(P) J6^+ e equals J3^+ e."""
    rig = make_rig()
    P, goal = START, np.array([0.55, -0.08, 0.38])
    J6 = stacked_jacobian(rig, P)
    e = image_points(rig, goal) - image_points(rig, P)
    np.testing.assert_allclose(J6, J6[:, :3] @ geo.A_of_point(P), atol=1e-15)
    v_point = geo.A_of_point(P) @ np.linalg.pinv(J6) @ e
    v_law = control(rig, P, image_points(rig, goal), 1.0, FEATURE_ROWS[Features.ALL_4])
    np.testing.assert_allclose(v_point, v_law, rtol=1e-9)


def test_dropping_v2_leaves_a_square_invertible_law() -> None:
    rig = make_rig()
    J3 = stacked_jacobian(rig, START)[[0, 1, 2], :3]
    assert np.linalg.cond(J3) < 1e3


def test_a_goal_outside_the_images_is_a_clear_error() -> None:
    with pytest.raises(ParamError, match="outside a camera's image"):
        LESSON.build(LESSON.resolve({"goal_z": 0.7, "goal_x": 0.3, "goal_y": 0.3}))


def test_a_point_outside_an_image_stops_the_run_and_is_shown() -> None:
    loop = LESSON.build(LESSON.defaults())
    loop.state["servo"].P = np.array([0.42, 1.5, 0.55])  # far to the side: out of both images
    assert not loop.step()
    assert "left a camera's image" in loop.stop_reason
    assert "outside a camera's image" in loop.view().readout
