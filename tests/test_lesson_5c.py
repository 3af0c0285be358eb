"""Lesson 5c-inverse-and-null-space beyond its checks: the steps' "try this", live changes."""

from __future__ import annotations

import numpy as np
import pytest

from app.course.lesson import ParamError, get_lesson

LESSON = get_lesson("5c-inverse-and-null-space")


def _follow(changes, steps=0, loop=None, base=None):
    """Apply ``changes`` live to ``loop`` (or a fresh default run) and take ``steps`` steps."""
    params = LESSON.resolve({**(base or {}), **changes})
    if loop is None:
        loop = LESSON.build(params)
    LESSON.configure(loop, params)
    for _ in range(steps):
        loop.step()
    return loop, params


def _done(i, loop, params) -> bool:
    return LESSON.steps[i].done(loop, params)


def test_step_1_one_point_request() -> None:
    loop, p = _follow({"fdot_u_px": 40.0})
    assert _done(0, loop, p)
    assert "residual" in loop.view().readout


def test_step_2_free_vector_changes_r_dot_not_the_image() -> None:
    loop, p = _follow({"b1": 0.5})
    assert _done(1, loop, p)
    from lessons.s5c_inverse_and_null_space.model import solve

    sol, sol0 = solve(p), solve(LESSON.defaults())
    assert np.linalg.norm(sol["r_dot"]) > np.linalg.norm(sol0["r_dot"])
    np.testing.assert_allclose(sol["J"] @ sol["r_dot"], sol["f_dot"], atol=1e-15)


def test_step_3_moving_along_n3_leaves_the_point_still() -> None:
    loop, p = _follow({"vector": "n3"}, steps=30)
    assert _done(2, loop, p)
    assert loop.state["drift_px"] < 1e-9
    assert np.linalg.norm(loop.state["T_world_cam"][:3, 3] - [0.0, 0.0, 0.6]) > 0.05  # moved


def test_step_4_printed_n4_moves_the_point() -> None:
    loop, p = _follow({"vector": "n4 printed"}, steps=30)
    assert _done(3, loop, p)
    assert loop.state["drift_px"] > 10.0
    loop, p = _follow({"vector": "n4"}, steps=30, loop=loop)  # the corrected one: still
    assert loop.state["drift_px"] < 1e-9


def test_step_5_mix_drifts_with_amount_squared() -> None:
    loop, p = _follow({"vector": "n1 + n3", "amount": 0.2}, steps=30)
    assert _done(4, loop, p)
    full = loop.state["drift_px"]
    loop, p = _follow({"vector": "n1 + n3", "amount": 0.1}, steps=30, loop=loop)
    assert full / loop.state["drift_px"] == pytest.approx(4.0, rel=0.1)


def test_step_6_to_8_point_counts_and_feddema() -> None:
    loop, p = _follow({"n_points": 3, "vector": "none"})
    assert _done(5, loop, p) and "k = m = 6" in loop.view().readout
    loop, p = _follow({"n_points": 4, "fdot_noise_px": 10.0}, loop=loop)
    assert _done(6, loop, p) and "least squares" in loop.view().readout
    c_small = _follow({"n_points": 3, "spread": 0.05}, loop=loop)[0].view().metric
    loop, p = _follow({"n_points": 3, "spread": 0.3}, loop=loop)
    assert _done(7, loop, p)
    cond = [float(m.split("=")[1].split("·")[0]) for m in (c_small, loop.view().metric)]
    assert cond[0] > 4 * cond[1]


def test_every_view_draws_for_every_count_and_vector() -> None:
    for n in (1, 2, 3, 4):
        for vector in ("none", "(I - J+J) b", "n2"):
            loop, _ = _follow({"n_points": n, "vector": vector, "b2": 0.3}, steps=2)
            view = loop.view()
            assert view.images[0].image_rgb.shape == (480, 640, 3)
            assert view.cameras and view.readout


def test_null_space_motion_is_zero_when_k_is_at_least_m() -> None:
    loop, _ = _follow({"n_points": 3, "vector": "(I - J+J) b", "b1": 0.5}, steps=30)
    np.testing.assert_allclose(loop.state["T_world_cam"][:3, 3], [0.0, 0.0, 0.6], atol=1e-9)


def test_bad_values_are_refused_clearly() -> None:
    with pytest.raises(ParamError, match="n_points"):
        LESSON.resolve({"n_points": 5})
    with pytest.raises(ParamError, match="vector"):
        LESSON.resolve({"vector": "n5"})
