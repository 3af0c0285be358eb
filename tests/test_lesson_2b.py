"""Lesson 2b-velocity: each guided step can be done, and what it shows is the physics."""

from __future__ import annotations

import numpy as np

from lessons.s2b_velocity import LESSON


def test_pure_translation_moves_every_point_alike() -> None:
    view = LESSON.build(LESSON.resolve({"Tz": 0.05})).view()
    np.testing.assert_allclose(view.arrows[0].vectors_world, [[0, 0, 0.05]] * 9, atol=1e-15)


def test_rotation_about_the_base_z_axis_keeps_the_radius_and_is_tangent() -> None:
    loop = LESSON.build(LESSON.resolve({"robot": "ideal", "wz": 30.0}))
    radius0 = np.hypot(*loop.view().points[0].points_world[:, :2].T)
    for _ in range(25):
        loop.step()
    view = loop.view()
    P, v = view.points[0].points_world, view.arrows[0].vectors_world
    np.testing.assert_allclose(np.hypot(*P[:, :2].T), radius0, rtol=1e-12)
    np.testing.assert_allclose(np.sum(P[:, :2] * v[:, :2], axis=1), 0.0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), np.radians(30) * radius0, rtol=1e-12)


def test_the_panda_follows_the_screw_until_its_limits() -> None:
    """The Panda realises the base-frame screw closely while far from its limits."""
    loop = LESSON.build(LESSON.resolve({"Tx": 0.05}))
    start = loop.view().points[0].points_world[0]
    for _ in range(10):
        loop.step()
    moved = loop.view().points[0].points_world[0] - start
    np.testing.assert_allclose(moved, [0.05 * 0.4, 0.0, 0.0], atol=2e-4)


def test_a_hand_held_by_its_joint_limits_ends_the_run_and_says_why() -> None:
    """Issue 12: at a joint limit the run said "running" for ever while the fingertip stood."""
    loop = LESSON.start(LESSON.resolve({"Tz": 0.2}))  # straight up, out of the arm's reach
    while loop.step():
        assert loop.t < 10.0, "the run should stop once the limits hold the hand"
    assert loop.stop_reason.startswith("held by the joint limits: the fingertip moves at")
    free = LESSON.start(LESSON.resolve({"wz": 30.0}))  # a turn the arm can follow
    for _ in range(100):
        assert free.step()
